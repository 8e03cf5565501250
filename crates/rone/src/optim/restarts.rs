//! Restarts of CMA-ES with a growing population: IPOP and BIPOP, and the termination
//! criteria that trigger them.
//!
//! References: A. Auger & N. Hansen, "A Restart CMA Evolution Strategy With Increasing
//! Population Size", CEC 2005 (IPOP); N. Hansen, "Benchmarking a BI-Population CMA-ES on
//! the BBOB-2009 Function Testbed", GECCO 2009 (BIPOP); the termination criteria are
//! those of Hansen's tutorial (arXiv:1604.00772, appendix B.3), with pycma's defaults
//! (pycma 4.x, `cma.CMAOptions`) where the tutorial gives none, and pycma's schedule of
//! population sizes (`cma.fmin`), which this module follows to the letter:
//!
//! - the first run has the λ₀ and σ₀ of the section (default λ₀ = 4 + ⌊3 ln n⌋);
//! - IPOP: restart k has λ = round(λ₀·q^k) (q = `population_increase`, 2) and σ₀;
//! - BIPOP: after the first run, each restart is *large* (the k-th: λ = round(λ₀·q^k),
//!   σ₀) unless the evaluations spent by the small runs (the first run counted among
//!   them) are fewer than those of the large ones, in which case it is *small*:
//!   σ = σ₀·0.01^U₁, λ = ⌊λ₀·(q^L)^(U₂²)⌋ with L the large runs so far, and at most
//!   ⌈½·(the large runs' evaluations)/λ⌉ generations, nor more than the first run's
//!   limit; U₁, U₂ uniform in [0, 1).
//!
//! pycma starts its doubling from the real 4 + 3 ln n (10.9 at n = 10, so its large
//! runs have 21, 43, 87, … there, against 20, 40, 80, … here, which the papers give),
//! and keeps the first run's generation limit for BIPOP's large runs, where each run
//! here has its own λ's.
//!
//! `max_restarts` counts the large restarts (every IPOP restart); BIPOP's small ones do
//! not count, as in pycma. When the last large run ends, the restarts are over, as in
//! pycma, and that run goes on without criteria until the budget ends it. A restart starts from the same point as the first run when one was given
//! (`rone functions --x0`), otherwise from a new point drawn as the first was (uniform
//! in ±`init_range`). The restart happens at the next ask and draws its randomness (U₁,
//! U₂, the new centre) from that generation's ask stream before the samples.
//!
//! The criteria (every one is checked after each update; a tolerance of 0 turns its
//! criterion off), with the fitness maximised:
//!
//! | key | fires when |
//! |---|---|
//! | `tol_fun` (1e-11) | the fitness range of this generation and of the best fitness of the last 10 + ⌈30n/λ⌉ generations are below it |
//! | `tol_fun_hist` (1e-12) | that history holds 10 generations or more and its range is below it |
//! | `tol_x` (1e-11) | σ√C_ii and \|σ p_c,i\| are below it for every i |
//! | `tol_up_sigma` (1e20) | σ/σ₀ > tol · max √eig(C) |
//! | `tol_condition_cov` (1e14) | the condition number of C exceeds it |
//! | `no_effect_axis` (true) | adding 0.1σ√λ_i b_i (i = g mod n) leaves the mean unchanged |
//! | `no_effect_coord` (true) | adding 0.2σ√C_ii to m_i leaves it unchanged, for some i |
//! | `tol_stagnation` (120 + 30n/λ) | over the last max(this, 20% of the generations) generations, at most 20,000, the median of the most recent 30% of the best and of the median fitness is no better than the median of the oldest 30% |
//! | `max_generations` (100 + ⌊150(n+3)²/√λ⌋) | the run has lasted this many generations |

use crate::key_group;
use crate::keys::{Choice, Count, Group, KeyGroup as _, NON_NEGATIVE, Number};
use crate::optim::Optimizer;
use crate::seed::Rng;
use rand::RngExt as _;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Which restart strategy a search follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartStrategy {
    /// No restarts (the paper's CMA-ES).
    #[default]
    None,
    /// IPOP: each restart doubles the population.
    Ipop,
    /// BIPOP: large-population restarts as IPOP, interleaved with small-population
    /// ones of smaller step sizes under a shared budget.
    Bipop,
}

key_group! {
    /// The termination criteria of one run within a restarting search (module docs);
    /// the defaults are pycma's.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Termination for n {
        /// TolFun (1e-11; 0 turns a tolerance off).
        tol_fun: f64 = 1e-11; NON_NEGATIVE;
        /// TolFunHist (1e-12).
        tol_fun_hist: f64 = 1e-12; NON_NEGATIVE;
        /// TolX (1e-11).
        tol_x: f64 = 1e-11; NON_NEGATIVE;
        /// TolUpSigma (1e20).
        tol_up_sigma: f64 = 1e20; NON_NEGATIVE;
        /// ConditionCov: the largest condition number of C (1e14).
        tol_condition_cov: f64 = 1e14; NON_NEGATIVE;
        /// Stagnation's shortest history, in generations; default 120 + 30n/λ for each
        /// run's λ; 0 turns it off.
        tol_stagnation: Option<u64> = None; Count(0), serde(default, skip_serializing_if = "Option::is_none");
        /// The most generations a run lasts; default 100 + ⌊150(n+3)²/√λ⌋ for each run's λ.
        max_generations: Option<u64> = None; Count(1), serde(default, skip_serializing_if = "Option::is_none");
        /// NoEffectAxis (true).
        no_effect_axis: bool = true; Choice;
        /// NoEffectCoord (true).
        no_effect_coord: bool = true; Choice;
    }
}

impl Default for Termination {
    /// pycma's defaults.
    fn default() -> Self {
        Self::with(1, &[])
    }
}

impl Termination {
    /// Stagnation's shortest history for a run of λ = `population` in dimension `n`.
    fn stagnation(&self, n: usize, population: usize) -> u64 {
        self.tol_stagnation
            .unwrap_or_else(|| (120.0 + 30.0 * n as f64 / population as f64).ceil() as u64)
    }

    /// The most generations of a run of λ = `population` in dimension `n`.
    fn generation_limit(&self, n: usize, population: usize) -> u64 {
        self.max_generations.unwrap_or_else(|| {
            100 + (150.0 * ((n + 3) as f64).powi(2) / (population as f64).sqrt()).floor() as u64
        })
    }
}

key_group! {
    /// The restart settings of a search.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct RestartParams for n {
        /// Restarts when a termination criterion ends a run: `none` (the default, the
        /// paper's), `ipop` or `bipop`. With restarts, the keys that depend on λ
        /// (`parents`, `c_sigma`, `d_sigma`, `c_c`, `c_1`, `c_mu`, `eigen_interval`) take
        /// each run's defaults and may not be set.
        restarts: RestartStrategy = RestartStrategy::None; Choice;
        /// The most large-population restarts (pycma's default, 9); with restarts only, as
        /// the keys below.
        max_restarts: u64 = 9; Count(0);
        /// The factor q by which a large restart multiplies the population (2, Auger &
        /// Hansen 2005).
        population_increase: f64 = 2.0; AT_LEAST_ONE;
        /// What ends a run.
        termination: Termination = unreachable!("a group reads its own keys"); Group, serde(flatten);
    }
}

/// A factor ≥ 1.
const AT_LEAST_ONE: Number = Number::new((1.0, f64::INFINITY), (true, false));

impl RestartParams {
    /// The references' settings for `restarts`: at most 9 large-population restarts
    /// (pycma's `restarts = 9`), the population doubled at each (Auger & Hansen 2005), and
    /// every criterion at its default.
    pub fn defaults(restarts: RestartStrategy) -> Self {
        Self::with(
            1,
            &[("restarts", toml::Value::try_from(restarts).expect("a name"))],
        )
    }
}

/// Why a run ended: the criterion's key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// TolFun.
    TolFun,
    /// TolFunHist.
    TolFunHist,
    /// TolX.
    TolX,
    /// TolUpSigma.
    TolUpSigma,
    /// ConditionCov.
    TolConditionCov,
    /// NoEffectAxis.
    NoEffectAxis,
    /// NoEffectCoord.
    NoEffectCoord,
    /// Stagnation.
    TolStagnation,
    /// The run's generation limit.
    MaxGenerations,
}

/// What the criteria read of a distribution-based search.
pub trait Restartable: Optimizer + Clone {
    /// A fresh search of the same kind and settings from `mean`, with λ = `population`
    /// (the rates that depend on λ recomputed) and σ₀ = `sigma0`.
    fn fresh(&self, mean: Vec<f64>, population: usize, sigma0: f64) -> Self;
    /// λ.
    fn population(&self) -> usize;
    /// σ₀ of this search.
    fn initial_step_size(&self) -> f64;
    /// The mean m.
    fn mean(&self) -> &[f64];
    /// The square roots of the eigenvalues of C (the shape, σ apart).
    fn axis_lengths(&self) -> &[f64];
    /// The unit eigenvector of C for [`Restartable::axis_lengths`]`[i]`.
    fn axis(&self, i: usize) -> &[f64];
    /// σ√C_ii for every coordinate.
    fn coordinate_deviations(&self) -> Vec<f64>;
    /// σ·p_c, the evolution path of C scaled as the steps, if the search keeps one.
    fn scaled_path(&self) -> Option<Vec<f64>>;
    /// Why the state is not one of dimension `n` with its own λ, if it is not
    /// ([`RestartStateError::Shape`]).
    fn check_shape(&self, n: usize) -> Result<(), RestartStateError>;
}

/// Why a restarting search's state (read from a checkpoint) cannot continue the search
/// the experiment starts ([`Restarting::check`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RestartStateError {
    /// Its restart settings or first population are not the experiment's.
    #[error("its restart settings are not the experiment's")]
    Settings,
    /// Its fixed restart point has another dimension.
    #[error("its restart point is not of the experiment's dimension")]
    Point,
    /// Its vectors and matrices are not of the dimension and its own λ.
    #[error(
        "its {algorithm} state is not one of {dimension} parameters and population {population}"
    )]
    Shape {
        /// The algorithm restarted.
        algorithm: &'static str,
        /// The experiment's dimension.
        dimension: usize,
        /// The state's own population λ.
        population: usize,
    },
}

/// Where a restart starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPoint {
    /// Always this point.
    Fixed(Vec<f64>),
    /// A new point uniform in ±this half-width.
    Uniform(f64),
}

/// Which of BIPOP's budgets a run is charged to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Regime {
    /// The first run, or a BIPOP small-population run.
    Small,
    /// An IPOP restart, or a BIPOP large-population one.
    Large,
}

/// One restart, for the record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Restart {
    /// Generations of the whole search before it.
    pub generation: u64,
    /// The criterion that ended the run before it.
    pub stop: Stop,
    /// Its population size λ.
    pub population: usize,
    /// Its initial step size.
    pub sigma0: f64,
}

/// The state of the criteria over one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Watch {
    /// Generations of this run.
    generations: u64,
    /// The best fitness of the last 10 + ⌈30n/λ⌉ generations, newest last.
    recent_best: VecDeque<f64>,
    /// The best fitness of each of the last generations (at most 20,000), newest last.
    best_history: VecDeque<f64>,
    /// The median fitness of the same generations.
    median_history: VecDeque<f64>,
}

/// The longest history Stagnation looks at.
const STAGNATION_HISTORY: usize = 20_000;

/// The range of the finite values, 0 if there are none.
fn range(values: impl IntoIterator<Item = f64> + Clone) -> f64 {
    let finite = values.into_iter().filter(|v| v.is_finite());
    let (low, high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if low <= high { high - low } else { 0.0 }
}

/// The median of `values` with NaN the lowest.
fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut sorted: Vec<f64> = values
        .map(|v| if v.is_nan() { f64::NEG_INFINITY } else { v })
        .collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

impl Watch {
    /// Records the fitness of the generation just told and says which criterion, if
    /// any, ends the run.
    fn check<O: Restartable>(
        &mut self,
        search: &O,
        fitness: &[f64],
        criteria: &Termination,
        generation_limit: u64,
    ) -> Option<Stop> {
        let n = search.mean().len();
        let lambda = search.population();
        self.generations += 1;
        let best = fitness
            .iter()
            .copied()
            .filter(|f| !f.is_nan())
            .fold(f64::NEG_INFINITY, f64::max);
        let recent = 10 + (30 * n).div_ceil(lambda);
        self.recent_best.push_back(best);
        if self.recent_best.len() > recent {
            self.recent_best.pop_front();
        }
        self.best_history.push_back(best);
        self.median_history
            .push_back(median(fitness.iter().copied()));
        if self.best_history.len() > STAGNATION_HISTORY {
            self.best_history.pop_front();
            self.median_history.pop_front();
        }

        let sigma = search.step_size();
        let mean = search.mean();
        let deviations = search.coordinate_deviations();
        let lengths = search.axis_lengths();
        let history_range = range(self.recent_best.iter().copied());
        let longest = lengths.iter().copied().fold(0.0, f64::max);
        let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
        let on = |tolerance: f64| tolerance > 0.0;
        let axis = (self.generations % n as u64) as usize;
        let checks = [
            (
                Stop::TolFun,
                on(criteria.tol_fun)
                    && range(fitness.iter().copied()) < criteria.tol_fun
                    && history_range < criteria.tol_fun,
            ),
            (
                Stop::TolFunHist,
                on(criteria.tol_fun_hist)
                    && self.recent_best.len() >= 10
                    && history_range < criteria.tol_fun_hist,
            ),
            (
                Stop::TolX,
                on(criteria.tol_x)
                    && deviations.iter().all(|d| *d < criteria.tol_x)
                    && search
                        .scaled_path()
                        .is_none_or(|p| p.iter().all(|v| v.abs() < criteria.tol_x)),
            ),
            (
                Stop::TolUpSigma,
                on(criteria.tol_up_sigma)
                    && sigma / search.initial_step_size() > criteria.tol_up_sigma * longest,
            ),
            (
                Stop::TolConditionCov,
                on(criteria.tol_condition_cov)
                    && longest > criteria.tol_condition_cov.sqrt() * shortest,
            ),
            (
                Stop::NoEffectAxis,
                criteria.no_effect_axis && {
                    let step = 0.1 * sigma * lengths[axis];
                    mean.iter()
                        .zip(search.axis(axis))
                        .all(|(m, b)| *m == m + step * b)
                },
            ),
            (
                Stop::NoEffectCoord,
                criteria.no_effect_coord
                    && mean.iter().zip(&deviations).any(|(m, d)| *m == m + 0.2 * d),
            ),
            (
                Stop::TolStagnation,
                self.stagnates(criteria.stagnation(n, lambda)),
            ),
            (Stop::MaxGenerations, self.generations >= generation_limit),
        ];
        checks.into_iter().find(|(_, fires)| *fires).map(|(s, _)| s)
    }

    /// Stagnation over a history of at least `shortest` generations (0: never).
    fn stagnates(&self, shortest: u64) -> bool {
        if shortest == 0 || self.generations < shortest {
            return false;
        }
        let window = (shortest as usize)
            .max((0.2 * self.generations as f64).ceil() as usize)
            .min(STAGNATION_HISTORY)
            .min(self.best_history.len());
        let part = (0.3 * window as f64).ceil() as usize;
        let no_better = |history: &VecDeque<f64>| {
            let start = history.len() - window;
            let oldest = median(history.range(start..start + part).copied());
            let newest = median(history.range(history.len() - part..).copied());
            newest <= oldest
        };
        no_better(&self.best_history) && no_better(&self.median_history)
    }
}

/// The search an algorithm that may restart starts: the optimizer alone, or in its
/// restart strategy.
#[derive(Clone, Debug, PartialEq)]
pub enum MaybeRestarting<O> {
    /// One run, never restarted.
    Once(O),
    /// Restarted by a strategy.
    Restarting(Box<Restarting<O>>),
}

/// A search that restarts when a criterion ends its run (module docs); it serialises,
/// so a checkpoint holds the schedule and the criteria's histories too.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Restarting<O> {
    /// The current run.
    pub search: O,
    /// The settings.
    pub params: RestartParams,
    /// Where restarts start.
    start: RestartPoint,
    /// λ₀ of the first run.
    first_population: usize,
    /// σ₀ of the first run.
    first_sigma0: f64,
    /// The criteria's state over the current run.
    watch: Watch,
    /// The budget the current run is charged to.
    regime: Regime,
    /// This run's generation limit.
    generation_limit: u64,
    /// Large restarts so far.
    large_runs: u64,
    /// Candidates evaluated by the runs charged to the small budget (the first
    /// included), the current one excepted.
    small_evaluations: u64,
    /// The same for the large budget.
    large_evaluations: u64,
    /// Candidates evaluated by the current run.
    run_evaluations: u64,
    /// Generations of the whole search.
    generation: u64,
    /// The criterion that ended the current run, if one did: it restarts at the next ask.
    pending: Option<Stop>,
    /// Whether the restarts are used up.
    exhausted: bool,
    /// Every restart so far.
    restarts: Vec<Restart>,
}

impl<O: Restartable> Restarting<O> {
    /// The search `first` (its first run), restarted as `params` says from `start`.
    pub fn new(first: O, params: RestartParams, start: RestartPoint) -> Self {
        let n = first.mean().len();
        let population = first.population();
        Restarting {
            generation_limit: params.termination.generation_limit(n, population),
            first_population: population,
            first_sigma0: first.initial_step_size(),
            search: first,
            params,
            start,
            watch: Watch::default(),
            regime: Regime::Small,
            large_runs: 0,
            small_evaluations: 0,
            large_evaluations: 0,
            run_evaluations: 0,
            generation: 0,
            pending: None,
            exhausted: false,
            restarts: Vec::new(),
        }
    }

    /// Why this state (read from a checkpoint) cannot continue the search `fresh`
    /// starts: other settings, or vectors and matrices of other sizes than its
    /// dimension and its current λ.
    pub fn check(&self, fresh: &Self) -> Result<(), RestartStateError> {
        if self.params != fresh.params || self.first_population != fresh.first_population {
            return Err(RestartStateError::Settings);
        }
        let n = fresh.search.mean().len();
        let start_fits = match &self.start {
            RestartPoint::Fixed(x0) => x0.len() == n,
            RestartPoint::Uniform(_) => true,
        };
        if !start_fits {
            return Err(RestartStateError::Point);
        }
        self.search.check_shape(n)
    }

    /// Ends the current run (ended by `stop`) and starts the next, drawing from `rng`.
    fn restart(&mut self, stop: Stop, rng: &mut Rng) {
        match self.regime {
            Regime::Small => self.small_evaluations += self.run_evaluations,
            Regime::Large => self.large_evaluations += self.run_evaluations,
        }
        self.run_evaluations = 0;
        if self.large_runs >= self.params.max_restarts {
            self.exhausted = true;
            return;
        }
        let small = self.params.restarts == RestartStrategy::Bipop
            && self.small_evaluations < self.large_evaluations.max(1);
        let q = self.params.population_increase;
        let n = self.search.mean().len();
        let lambda0 = self.first_population as f64;
        let (regime, population, sigma0) = if small {
            let u1: f64 = rng.random();
            let u2: f64 = rng.random();
            let growth = libm::pow(q, self.large_runs as f64);
            let population = (lambda0 * libm::pow(growth, u2 * u2)).floor() as usize;
            (
                Regime::Small,
                population,
                self.first_sigma0 * libm::pow(0.01, u1),
            )
        } else {
            self.large_runs += 1;
            let population = (lambda0 * libm::pow(q, self.large_runs as f64)).round() as usize;
            (Regime::Large, population, self.first_sigma0)
        };
        let population = population.max(2);
        let mean = match &self.start {
            RestartPoint::Fixed(x0) => x0.clone(),
            RestartPoint::Uniform(r) => (0..n).map(|_| r * rng.random_range(-1.0..=1.0)).collect(),
        };
        let first_limit = self
            .params
            .termination
            .generation_limit(n, self.first_population);
        self.generation_limit = match regime {
            Regime::Small => first_limit
                .min((0.5 * self.large_evaluations as f64 / population as f64).ceil() as u64),
            _ => self.params.termination.generation_limit(n, population),
        };
        self.search = self.search.fresh(mean, population, sigma0);
        self.regime = regime;
        self.watch = Watch::default();
        self.restarts.push(Restart {
            generation: self.generation,
            stop,
            population,
            sigma0,
        });
    }
}

impl<O: Restartable> Optimizer for Restarting<O> {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        if let Some(stop) = self.pending.take() {
            self.restart(stop, rng);
        }
        self.search.ask(rng)
    }

    fn tell(&mut self, fitness: &[f64]) {
        self.search.tell(fitness);
        self.run_evaluations += fitness.len() as u64;
        self.generation += 1;
        if !self.exhausted {
            self.pending = self.watch.check(
                &self.search,
                fitness,
                &self.params.termination,
                self.generation_limit,
            );
        }
    }

    fn step_size(&self) -> f64 {
        self.search.step_size()
    }

    fn extra_candidate(&self) -> Option<Vec<f64>> {
        self.search.extra_candidate()
    }

    fn restarts(&self) -> &[Restart] {
        &self.restarts
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(self.search.mean())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{Cmaes, CmaesParams, Variant};
    use crate::seed::stream;

    /// A distribution whose every quantity the criteria read is set by hand.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    struct Fixed {
        mean: Vec<f64>,
        sigma: f64,
        sigma0: f64,
        lengths: Vec<f64>,
        axes: Vec<f64>,
        deviations: Vec<f64>,
        path: Vec<f64>,
        population: usize,
    }

    impl Fixed {
        /// A healthy 2-D distribution: m = (1, 1), σ = σ₀ = 1, C = I, p_c = 0, λ = 6.
        fn healthy() -> Self {
            Fixed {
                mean: vec![1.0, 1.0],
                sigma: 1.0,
                sigma0: 1.0,
                lengths: vec![1.0, 1.0],
                axes: vec![1.0, 0.0, 0.0, 1.0],
                deviations: vec![1.0, 1.0],
                path: vec![0.0, 0.0],
                population: 6,
            }
        }
    }

    impl Optimizer for Fixed {
        fn ask(&mut self, _: &mut Rng) -> Vec<Vec<f64>> {
            vec![self.mean.clone(); self.population]
        }
        fn tell(&mut self, _: &[f64]) {}
        fn step_size(&self) -> f64 {
            self.sigma
        }
    }

    impl Restartable for Fixed {
        fn fresh(&self, mean: Vec<f64>, population: usize, sigma0: f64) -> Self {
            Fixed {
                mean,
                population,
                sigma: sigma0,
                sigma0,
                ..Fixed::healthy()
            }
        }
        fn population(&self) -> usize {
            self.population
        }
        fn initial_step_size(&self) -> f64 {
            self.sigma0
        }
        fn mean(&self) -> &[f64] {
            &self.mean
        }
        fn axis_lengths(&self) -> &[f64] {
            &self.lengths
        }
        fn axis(&self, i: usize) -> &[f64] {
            &self.axes[2 * i..2 * i + 2]
        }
        fn coordinate_deviations(&self) -> Vec<f64> {
            self.deviations.clone()
        }
        fn scaled_path(&self) -> Option<Vec<f64>> {
            Some(self.path.clone())
        }
        fn check_shape(&self, _: usize) -> Result<(), RestartStateError> {
            Ok(())
        }
    }

    /// Spread fitness without a trend: generation g's values are a fixed pattern moved
    /// up and down by a bounded wave.
    fn wavy(g: u64) -> Vec<f64> {
        let shift = libm::sin(g as f64 * 0.7);
        (0..6).map(|i| shift + i as f64).collect()
    }

    /// The generation (1-based) at which the first criterion fires on `fitness`, and
    /// which, within `generations`.
    fn first_stop(
        search: &Fixed,
        criteria: &Termination,
        generations: u64,
        fitness: impl Fn(u64) -> Vec<f64>,
    ) -> Option<(u64, Stop)> {
        let mut watch = Watch::default();
        (0..generations).find_map(|g| {
            watch
                .check(search, &fitness(g), criteria, u64::MAX)
                .map(|s| (g + 1, s))
        })
    }

    #[test]
    fn nothing_fires_on_a_healthy_run() {
        // CMA-ES on the sphere from 3·1 with σ0 = 2, 10-D: 100 generations of progress.
        let n = 10;
        let mut params = CmaesParams::defaults(n, Variant::Textbook);
        params.sigma0 = 2.0;
        let first = Cmaes::new(vec![3.0; n], params);
        let mut restarting = Restarting::new(
            first,
            RestartParams::defaults(RestartStrategy::Ipop),
            RestartPoint::Fixed(vec![3.0; n]),
        );
        for g in 0..100 {
            let x = restarting.ask(&mut stream(1, "ask", g));
            let f: Vec<f64> = x
                .iter()
                .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
                .collect();
            restarting.tell(&f);
            assert_eq!(restarting.pending, None, "generation {g}");
        }
        // And none on the hand-made healthy distribution with spread, wavy fitness
        // (Stagnation aside, which needs 120 + 30·2/6 = 130 generations).
        let healthy = Fixed::healthy();
        assert_eq!(
            first_stop(&healthy, &Termination::default(), 129, wavy),
            None
        );
    }

    #[test]
    fn each_criterion_fires_on_its_case() {
        let defaults = Termination::default();
        let healthy = Fixed::healthy();
        // TolFun: a flat generation with a flat history, at once.
        assert_eq!(
            first_stop(&healthy, &defaults, 5, |_| vec![0.5; 6]),
            Some((1, Stop::TolFun))
        );
        // TolFunHist: spread generations whose best is always the same, once 10 are in.
        let same_best = |_| (0..6).map(|i| -(i as f64)).collect();
        assert_eq!(
            first_stop(&healthy, &defaults, 20, same_best),
            Some((10, Stop::TolFunHist))
        );
        // TolX: every σ√C_ii and σp_c below 1e-11; not while p_c is larger.
        let tiny = Fixed {
            deviations: vec![1e-12, 5e-12],
            ..Fixed::healthy()
        };
        assert_eq!(first_stop(&tiny, &defaults, 1, wavy), Some((1, Stop::TolX)));
        let moving = Fixed {
            path: vec![0.0, 1e-9],
            ..tiny
        };
        assert_eq!(first_stop(&moving, &defaults, 1, wavy), None);
        // TolUpSigma: σ/σ0 = 1e21 against a largest axis of 1.
        let creeping = Fixed {
            sigma: 1e21,
            deviations: vec![1e21, 1e21],
            ..Fixed::healthy()
        };
        assert_eq!(
            first_stop(&creeping, &defaults, 1, wavy),
            Some((1, Stop::TolUpSigma))
        );
        // ConditionCov: axes 1 and 1e-8 (condition 1e16); not at 1e-6 (1e12).
        let flat = |short| Fixed {
            lengths: vec![1.0, short],
            ..Fixed::healthy()
        };
        assert_eq!(
            first_stop(&flat(1e-8), &defaults, 1, wavy),
            Some((1, Stop::TolConditionCov))
        );
        assert_eq!(first_stop(&flat(1e-6), &defaults, 1, wavy), None);
        // NoEffectAxis: a step of 0.1σ along axis g mod n too small to move m = 1e10;
        // checked from the first generation on axis 1 (g = 1).
        let off = Termination {
            tol_condition_cov: 0.0,
            ..defaults.clone()
        };
        let stuck_axis = Fixed {
            mean: vec![1e10, 1e10],
            lengths: vec![1.0, 1e-8],
            deviations: vec![1.0, 1.0],
            ..Fixed::healthy()
        };
        assert_eq!(
            first_stop(&stuck_axis, &off, 1, wavy),
            Some((1, Stop::NoEffectAxis))
        );
        let axis_off = Termination {
            no_effect_axis: false,
            ..off.clone()
        };
        assert_eq!(first_stop(&stuck_axis, &axis_off, 1, wavy), None);
        // NoEffectCoord: 0.2σ√C_22 does not move m_2 = 1e10.
        let stuck_coordinate = Fixed {
            mean: vec![1.0, 1e10],
            deviations: vec![1.0, 1e-8],
            ..Fixed::healthy()
        };
        assert_eq!(
            first_stop(&stuck_coordinate, &defaults, 1, wavy),
            Some((1, Stop::NoEffectCoord))
        );
        // Stagnation: wavy fitness slowly getting worse, after 120 + ⌈30·2/6⌉ = 130
        // generations; never while the fitness climbs.
        let sinking = |g: u64| wavy(g).iter().map(|f| f - 0.01 * g as f64).collect();
        assert_eq!(
            first_stop(&healthy, &defaults, 400, sinking),
            Some((130, Stop::TolStagnation))
        );
        let climbing = |g: u64| wavy(g).iter().map(|f| f + 0.01 * g as f64).collect();
        assert_eq!(first_stop(&healthy, &defaults, 2000, climbing), None);
        let no_stagnation = Termination {
            tol_stagnation: Some(0),
            ..defaults.clone()
        };
        assert_eq!(first_stop(&healthy, &no_stagnation, 400, sinking), None);
        // The generation limit, at exactly that many generations.
        let mut watch = Watch::default();
        let fired: Vec<Option<Stop>> = (0..3)
            .map(|g| watch.check(&healthy, &wavy(g), &no_stagnation, 3))
            .collect();
        assert_eq!(fired, [None, None, Some(Stop::MaxGenerations)]);
    }

    #[test]
    fn stagnation_compares_the_medians_of_a_window_s_ends() {
        // A hand computation. Generation G (from 1) has the best G − 1 up to 14 and 14
        // from then on, and the median 2.5 below. Up to G = 50 the window is
        // max(10, ⌈0.2 G⌉) = 10 generations and its ends 3 each: the oldest three's
        // median is min(G − 9, 14), the newest three's min(G − 2, 14); the second is
        // no better than the first from G − 9 = 14 on: G = 23.
        let criteria = Termination {
            tol_stagnation: Some(10),
            ..Termination::default()
        };
        let healthy = Fixed::healthy();
        let fitness = |g: u64| -> Vec<f64> {
            let level = g.min(14) as f64;
            (0..6).map(|i| level - i as f64).collect()
        };
        assert_eq!(
            first_stop(&healthy, &criteria, 40, fitness),
            Some((23, Stop::TolStagnation))
        );
    }

    #[test]
    fn a_state_of_another_dimension_or_other_settings_is_refused() {
        let make = |n: usize, strategy| {
            let first = Cmaes::new(vec![0.0; n], CmaesParams::defaults(n, Variant::Textbook));
            Restarting::new(
                first,
                RestartParams::defaults(strategy),
                RestartPoint::Uniform(1.0),
            )
        };
        // n = 21 and 22 have the same λ (13): only the shapes tell them apart.
        let state = make(21, RestartStrategy::Ipop);
        assert_eq!(state.check(&make(21, RestartStrategy::Ipop)), Ok(()));
        let e = state.check(&make(22, RestartStrategy::Ipop)).unwrap_err();
        let shape = RestartStateError::Shape {
            algorithm: "CMA-ES",
            dimension: 22,
            population: 13,
        };
        assert_eq!(e, shape);
        assert!(e.to_string().contains("not one of 22 parameters"), "{e}");
        let e = state.check(&make(21, RestartStrategy::Bipop)).unwrap_err();
        assert_eq!(e, RestartStateError::Settings);
        // After restarts the state has its own λ, which still checks.
        let mut grown = make(21, RestartStrategy::Ipop);
        grown.params.termination.max_generations = Some(2);
        let fresh = grown.clone();
        for g in 0..5 {
            let x = grown.ask(&mut stream(3, "ask", g));
            grown.tell(&vec![0.0; x.len()]);
        }
        assert!(grown.search.params.population > 13);
        assert_eq!(grown.check(&fresh), Ok(()));
    }

    /// A restarting search of `strategy` whose runs each last 5 generations.
    fn short_runs(strategy: RestartStrategy, max_restarts: u64) -> Restarting<Fixed> {
        let first = Fixed {
            population: 10,
            sigma0: 2.0,
            sigma: 2.0,
            ..Fixed::healthy()
        };
        let termination = Termination {
            max_generations: Some(5),
            ..Termination::default()
        };
        Restarting::new(
            first,
            RestartParams {
                max_restarts,
                termination,
                ..RestartParams::defaults(strategy)
            },
            RestartPoint::Uniform(1.0),
        )
    }

    /// Runs `search` for `generations`, telling wavy fitness; the population of each
    /// generation.
    fn drive(search: &mut Restarting<Fixed>, generations: u64) -> Vec<usize> {
        (0..generations)
            .map(|g| {
                let lambda = search.ask(&mut stream(7, "ask", g)).len();
                let f: Vec<f64> = (0..lambda)
                    .map(|i| i as f64 + libm::sin(g as f64))
                    .collect();
                search.tell(&f);
                lambda
            })
            .collect()
    }

    #[test]
    fn ipop_doubles_the_population_until_its_restarts_are_used() {
        let mut ipop = short_runs(RestartStrategy::Ipop, 3);
        let populations = drive(&mut ipop, 30);
        let expected: Vec<usize> = [10, 20, 40, 80]
            .iter()
            .flat_map(|&l| [l; 5])
            .chain([80; 10])
            .collect();
        assert_eq!(populations, expected);
        let restarts: Vec<(u64, usize, f64)> = ipop
            .restarts()
            .iter()
            .map(|r| (r.generation, r.population, r.sigma0))
            .collect();
        assert_eq!(restarts, [(5, 20, 2.0), (10, 40, 2.0), (15, 80, 2.0)]);
        assert!(
            ipop.restarts()
                .iter()
                .all(|r| r.stop == Stop::MaxGenerations)
        );
        // Each restart starts from a new point in ±1.
        assert!(ipop.search.mean.iter().all(|m| m.abs() <= 1.0));
    }

    #[test]
    fn bipop_interleaves_its_regimes_by_their_budgets() {
        let mut bipop = short_runs(RestartStrategy::Bipop, 3);
        let populations = drive(&mut bipop, 200);
        // Replay the rule by hand from the record: the first run (10 × 5) is charged to
        // the small budget; a restart is small while the small runs have spent less
        // than the large ones, and a small run lasts min(5, ⌈½·large/λ⌉) generations.
        let (mut small, mut large, mut large_runs) = (50u64, 0u64, 0u32);
        let mut at = 5u64;
        for (k, r) in bipop.restarts().iter().enumerate() {
            assert_eq!(r.generation, at, "restart {k}");
            let lambda = r.population as u64;
            let generations = if small < large.max(1) {
                let top = 10.0 * 2f64.powi(large_runs as i32);
                assert!(
                    (10..=top as usize).contains(&r.population),
                    "restart {k}: small λ {} outside [10, {top}]",
                    r.population
                );
                assert!(r.sigma0 > 0.02 && r.sigma0 <= 2.0, "restart {k}");
                let g = 5.min((0.5 * large as f64 / lambda as f64).ceil() as u64);
                small += g * lambda;
                g
            } else {
                large_runs += 1;
                assert_eq!(r.population, 10 << large_runs, "restart {k}");
                assert_eq!(r.sigma0, 2.0);
                large += 5 * lambda;
                5
            };
            assert!(
                populations[at as usize..(at + generations) as usize]
                    .iter()
                    .all(|&l| l as u64 == lambda)
            );
            at += generations;
        }
        // Three large restarts, and small ones between them; then no more restarts.
        assert_eq!(large_runs, 3);
        assert!(bipop.restarts().len() > 4);
        assert!(populations[at as usize..].iter().all(|&l| l == 80));
    }
}
