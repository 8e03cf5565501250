//! CMA-ES, the covariance matrix adaptation evolution strategy.
//!
//! Reference: N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772
//! (2016). Lines tagged `(n)` implement the tutorial's equation (n); the defaults are its
//! Table 1 with α_cov = 2 and c_m = 1. With `active = true` the negative weights of
//! equation (53) are used (active CMA), otherwise only the μ positive ones. The
//! eigendecomposition of C is lazy: it is refreshed once more than
//! `1/(10 n (c_1 + c_μ))` generations have passed since the last one (the tutorial's
//! advice; Hansen's purecma and pycma wait five times longer, `eigen_interval` sets it),
//! which keeps a generation O(n²) on average.
//!
//! The search distribution is N(m, σ²C) with C = B D² Bᵀ; candidates are
//! `x_k = m + σ B (D ⊙ z_k)`, `z_k ~ N(0, I)`.
//!
//! **The lab variant** (`variant = "lab"`) is the CMA-ES of the paper's lab code (after
//! PyBrain): the weights `ln(μ+1) − ln i` ([`lab_weights`]); c_c = 4/(n+4);
//! c_σ = (μ_eff+2)/(n+μ_eff+3); one rate
//! `c_cov = (1/μ_eff)·2/(n+1.4)² + (1−1/μ_eff)(2μ_eff−1)/((n+2)²+2μ_eff)` split as
//! c_1 = c_cov/μ_eff, c_μ = c_cov(1 − 1/μ_eff); a rank-μ term built from the steps
//! `x_i − m` not divided by σ; h_σ without the (1−(1−c_σ)^{2(g+1)}) correction (the lab
//! drives its exponent by the episode-step counter, which makes it 1 at once); an
//! eigendecomposition every generation; and a restart of C, the paths and σ when
//! σ ≥ 10, `Σ|C_ij|/n ≥ 100`, or σ ≥ 5 with `Σ|C_ij|/n ≥ 20`.

use crate::key_group;
use crate::keys::{Choice, Count, KeyDoc, KeyGroup, Keys, POSITIVE, RATE};
use crate::optim::linalg::{View, add_product, identity, product, symmetric_eigen};
use crate::optim::restarts::{
    RestartParams, RestartPoint, RestartStateError, RestartStrategy, Restartable, Restarting,
};
use crate::optim::shaping::{lab_weights, ranking};
use crate::optim::{AlgorithmEntry, Centred, MaybeRestarting};
use crate::optim::{Optimizer, Variant, default_population, standard_normal_matrix};
use crate::seed::Rng;
use crate::validate::ConfigError;
use serde::{Deserialize, Serialize};

key_group! {
    /// The static parameters of CMA-ES. The defaults of the rates are those of
    /// [`CmaesParams::for_population`].
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct CmaesParams for n {
        /// `textbook` (the tutorial) or `lab` (the paper's lab code, see the module docs).
        variant: Variant = Variant::Textbook; Choice;
        /// Population size λ; default `4 + ⌊3 ln n⌋`.
        population: usize = default_population(n); Count(2);
        /// Parents μ, the candidates with positive weights; default ⌊λ/2⌋.
        parents: usize = population / 2; Count(1);
        /// Initial step size σ0; default 0.5 (as in the lab code).
        sigma0: f64 = 0.5; POSITIVE;
        /// Cumulation rate of the step-size path c_σ.
        c_sigma: f64 = CmaesParams::for_population(n, variant, population, parents).c_sigma; RATE;
        /// Damping of the step size d_σ.
        d_sigma: f64 = CmaesParams::for_population(n, variant, population, parents).d_sigma; POSITIVE;
        /// Cumulation rate of the covariance path c_c.
        c_c: f64 = CmaesParams::for_population(n, variant, population, parents).c_c; RATE;
        /// Learning rate of the rank-one update c_1.
        c_1: f64 = CmaesParams::for_population(n, variant, population, parents).c_1; RATE;
        /// Learning rate of the rank-μ update c_μ.
        c_mu: f64 = CmaesParams::for_population(n, variant, population, parents).c_mu; RATE;
        /// Active CMA: the worst candidates get negative weights, equation (53); not with
        /// the lab variant.
        active: bool = false; Choice;
        /// Generations between eigendecompositions of C.
        eigen_interval: u64 =
            CmaesParams::for_population(n, variant, population, parents).eigen_interval; Count(1);
        /// Whether the mean m is evaluated with the samples, on the same conditions, to be
        /// the generation's best when it beats them (the lab code's `evalCenter`); it is
        /// never told. Default false (the tutorial's CMA-ES evaluates samples only).
        evaluate_centre: bool = false; Choice, serde(default, skip_serializing_if = "std::ops::Not::not");
    }
}

/// The keys of CMA-ES that depend on λ, which each run of a restarting search takes for
/// its own population.
const PER_RUN_KEYS: &[&str] = &[
    "parents",
    "c_sigma",
    "d_sigma",
    "c_c",
    "c_1",
    "c_mu",
    "eigen_interval",
];

/// The settings of CMA-ES: its parameters (of the first run, with restarts), the initial
/// mean's range, and the restarts, if any.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CmaesSettings {
    /// The parameters and the initial mean's range.
    #[serde(flatten)]
    pub centred: Centred<CmaesParams>,
    /// The restarts, if any.
    #[serde(flatten)]
    pub restarts: Option<RestartParams>,
}

impl KeyGroup for CmaesSettings {
    /// With restarts, the keys that depend on λ may not be set; without, the restart
    /// keys may not.
    fn take_keys(keys: &mut Keys) -> Result<Self, ConfigError> {
        let strategy: RestartStrategy = keys.peek("restarts")?.unwrap_or_default();
        let restart_keys = RestartParams::key_docs();
        let restart_keys = restart_keys
            .iter()
            .map(|k| k.key)
            .filter(|&k| k != "restarts");
        let restarts = if strategy == RestartStrategy::None {
            if let Some(key) = restart_keys.clone().find(|key| keys.contains(key)) {
                return Err(keys.invalid(
                    key,
                    "set",
                    "left out without restarts (set algorithm.restarts = \"ipop\" or \"bipop\")",
                ));
            }
            keys.take::<RestartStrategy>("restarts")?;
            None
        } else {
            if let Some(key) = PER_RUN_KEYS.iter().find(|key| keys.contains(key)) {
                return Err(keys.invalid(
                    key,
                    "set",
                    "left out with restarts: each run takes the default for its own population",
                ));
            }
            Some(RestartParams::take_keys(keys)?)
        };
        let centred = Centred::<CmaesParams>::take_keys(keys)?;
        let params = &centred.params;
        if params.parents > params.population {
            return Err(keys.invalid(
                "parents",
                params.parents,
                &format!("at most the population λ = {}", params.population),
            ));
        }
        if params.active && params.variant == Variant::Lab {
            return Err(keys.invalid(
                "active",
                true,
                "false with variant = \"lab\" (the lab code has no active update)",
            ));
        }
        Ok(CmaesSettings { centred, restarts })
    }

    fn key_docs() -> Vec<KeyDoc> {
        let mut docs = Centred::<CmaesParams>::key_docs();
        docs.extend(RestartParams::key_docs());
        docs
    }
}

impl AlgorithmEntry for Cmaes {
    const NAME: &'static str = "cmaes";
    const SUMMARY: &'static str = "CMA-ES, optionally active, with IPOP or BIPOP restarts \
                                   (Hansen, The CMA Evolution Strategy: A Tutorial, 2016)";
    type Settings = CmaesSettings;
    type Search = MaybeRestarting<Cmaes>;
    const FULL_COVARIANCE: bool = true;

    fn candidates_per_generation(settings: &CmaesSettings) -> usize {
        let params = &settings.centred.params;
        params.population + usize::from(params.evaluate_centre)
    }

    fn search(
        settings: &CmaesSettings,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
    ) -> MaybeRestarting<Cmaes> {
        let centred = &settings.centred;
        let first = Cmaes::new(centred.centre(d, start, rng), centred.params.clone());
        match &settings.restarts {
            None => MaybeRestarting::Once(first),
            Some(restarts) => {
                let start = match start {
                    Some(x0) => RestartPoint::Fixed(x0.to_vec()),
                    None => RestartPoint::Uniform(centred.init_range),
                };
                MaybeRestarting::Restarting(Box::new(Restarting::new(
                    first,
                    restarts.clone(),
                    start,
                )))
            }
        }
    }

    fn unwritten_keys(settings: &CmaesSettings) -> &'static [&'static str] {
        if settings.restarts.is_some() {
            PER_RUN_KEYS
        } else {
            &[]
        }
    }
}

/// μ_eff = (Σw)²/Σw² of the positive weights.
fn effective_mass(weights: &[f64]) -> f64 {
    let positive = weights.iter().filter(|&&w| w > 0.0);
    let (sum, squares) = positive.fold((0.0, 0.0), |(s, q), w| (s + w, q + w * w));
    sum * sum / squares
}

/// The raw weights w'_i of equation (49) for ranks i = 1…λ: `ln((λ+1)/2) − ln i`, with
/// the first μ positive (for μ above λ/2, from `ln(μ + ½)`) and the rest never positive.
fn raw_weights(lambda: usize, mu: usize) -> Vec<f64> {
    let half = libm::log((lambda + 1) as f64 / 2.0);
    let top = libm::log((mu as f64 + 0.5).max((lambda + 1) as f64 / 2.0));
    (1..=lambda)
        .map(|i| {
            let ln_i = libm::log(i as f64);
            if i <= mu {
                top - ln_i
            } else {
                (half - ln_i).min(0.0)
            }
        })
        .collect()
}

impl CmaesParams {
    /// The defaults of `variant` for dimension `n`.
    pub fn defaults(n: usize, variant: Variant) -> Self {
        let population = default_population(n);
        Self::for_population(n, variant, population, population / 2)
    }

    /// The defaults for dimension `n` with λ = `population` and μ = `parents`.
    pub fn for_population(n: usize, variant: Variant, population: usize, parents: usize) -> Self {
        let dim = n as f64;
        let weights = match variant {
            Variant::Textbook => raw_weights(population, parents),
            Variant::Lab => lab_weights(population, parents),
        };
        let mu_eff = effective_mass(&weights);
        let (c_sigma, c_c, c_1, c_mu) = match variant {
            Variant::Textbook => {
                // Table 1 of the tutorial, α_cov = 2.
                let c_1 = 2.0 / ((dim + 1.3).powi(2) + mu_eff);
                let c_mu = (1.0 - c_1)
                    .min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((dim + 2.0).powi(2) + mu_eff));
                (
                    (mu_eff + 2.0) / (dim + mu_eff + 5.0),
                    (4.0 + mu_eff / dim) / (dim + 4.0 + 2.0 * mu_eff / dim),
                    c_1,
                    c_mu,
                )
            }
            Variant::Lab => {
                let c_cov = (1.0 / mu_eff) * 2.0 / (dim + 1.4).powi(2)
                    + (1.0 - 1.0 / mu_eff)
                        * ((2.0 * mu_eff - 1.0) / ((dim + 2.0).powi(2) + 2.0 * mu_eff));
                (
                    (mu_eff + 2.0) / (dim + mu_eff + 3.0),
                    4.0 / (dim + 4.0),
                    c_cov / mu_eff,
                    c_cov * (1.0 - 1.0 / mu_eff),
                )
            }
        };
        let eigen_interval = match variant {
            Variant::Textbook => (1.0 / (10.0 * dim * (c_1 + c_mu))).floor() as u64 + 1,
            Variant::Lab => 1,
        };
        CmaesParams {
            variant,
            population,
            parents,
            sigma0: 0.5,
            c_sigma,
            d_sigma: 1.0 + 2.0 * (((mu_eff - 1.0) / (dim + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma,
            c_c,
            c_1,
            c_mu,
            active: false,
            eigen_interval,
            evaluate_centre: false,
        }
    }
}

/// The state of a CMA-ES search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cmaes {
    /// The static parameters.
    pub params: CmaesParams,
    /// The recombination weights for ranks 1…λ (negative ones only when active).
    weights: Vec<f64>,
    /// μ_eff of the positive weights.
    mu_eff: f64,
    /// The mean m.
    pub mean: Vec<f64>,
    /// The step size σ.
    pub sigma: f64,
    /// The covariance matrix C (n×n, column-major).
    pub covariance: Vec<f64>,
    /// The eigenvectors of C at the last decomposition (columns, column-major).
    b: Vec<f64>,
    /// The square roots of the eigenvalues at the last decomposition.
    d: Vec<f64>,
    /// The step-size evolution path p_σ.
    p_sigma: Vec<f64>,
    /// The covariance evolution path p_c.
    p_c: Vec<f64>,
    /// Updates done, g.
    generation: u64,
    /// The value of g at the last eigendecomposition.
    decomposed_at: u64,
    /// The z_k of the last ask (n×λ, column-major).
    z: Vec<f64>,
    /// The y_k = B (D ⊙ z_k) of the last ask (n×λ, column-major).
    y: Vec<f64>,
}

impl Cmaes {
    /// A search from `mean` with `params`: C = I, p_σ = p_c = 0.
    pub fn new(mean: Vec<f64>, params: CmaesParams) -> Self {
        let n = mean.len();
        let (lambda, mu) = (params.population, params.parents);
        let (weights, mu_eff) = match params.variant {
            Variant::Lab => {
                let w = lab_weights(lambda, mu);
                let mu_eff = effective_mass(&w);
                (w, mu_eff)
            }
            Variant::Textbook => {
                let raw = raw_weights(lambda, mu);
                let mu_eff = effective_mass(&raw);
                let positive: f64 = raw.iter().filter(|&&w| w > 0.0).sum();
                let negative: f64 = -raw.iter().filter(|&&w| w < 0.0).sum::<f64>();
                // (53): negative weights scaled by min(α_μ⁻, α_μeff⁻, α_posdef⁻)/Σ|w'⁻|
                let negative_scale = if params.active && negative > 0.0 {
                    let minus: Vec<f64> = raw.iter().map(|w| -w.min(0.0)).collect();
                    let mu_eff_minus = effective_mass(&minus);
                    let alpha_mu = 1.0 + params.c_1 / params.c_mu;
                    let alpha_mu_eff = 1.0 + 2.0 * mu_eff_minus / (mu_eff + 2.0);
                    let alpha_posdef = (1.0 - params.c_1 - params.c_mu) / (n as f64 * params.c_mu);
                    alpha_mu.min(alpha_mu_eff).min(alpha_posdef) / negative
                } else {
                    0.0
                };
                let w = raw
                    .iter()
                    .map(|&w| {
                        if w >= 0.0 {
                            w / positive
                        } else {
                            w * negative_scale
                        }
                    })
                    .collect();
                (w, mu_eff)
            }
        };
        Cmaes {
            sigma: params.sigma0,
            params,
            weights,
            mu_eff,
            covariance: identity(n),
            b: identity(n),
            d: vec![1.0; n],
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            generation: 0,
            decomposed_at: 0,
            z: Vec::new(),
            y: Vec::new(),
            mean,
        }
    }

    fn dim(&self) -> usize {
        self.mean.len()
    }

    /// C = B D² Bᵀ from the current C (made exactly symmetric first).
    fn decompose(&mut self) {
        let n = self.dim();
        for j in 0..n {
            for i in j + 1..n {
                let v = 0.5 * (self.covariance[j * n + i] + self.covariance[i * n + j]);
                self.covariance[j * n + i] = v;
                self.covariance[i * n + j] = v;
            }
        }
        // A failed decomposition (a non-finite C) keeps the last good one.
        if let Some((values, vectors)) = symmetric_eigen(&self.covariance, n) {
            self.d = values.iter().map(|v| v.max(0.0).sqrt()).collect();
            self.b = vectors;
        }
        self.decomposed_at = self.generation;
    }

    /// The lab variant's restart when σ or C diverges.
    fn restart_if_diverged(&mut self) {
        let n = self.dim();
        let size = self.covariance.iter().map(|c| c.abs()).sum::<f64>() / n as f64;
        let sigma = self.sigma;
        if sigma >= 10.0 || size >= 100.0 || (sigma >= 5.0 && size >= 20.0) || !size.is_finite() {
            self.sigma = self.params.sigma0;
            self.covariance = identity(n);
            self.b = identity(n);
            self.d = vec![1.0; n];
            self.p_sigma = vec![0.0; n];
            self.p_c = vec![0.0; n];
        }
    }
}

impl Optimizer for Cmaes {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let (n, lambda) = (self.dim(), self.params.population);
        // (38) z_k ~ N(0, I), y_k = B D z_k, x_k = m + σ y_k
        self.z = standard_normal_matrix(rng, n, lambda);
        let mut scaled = self.z.clone();
        for column in scaled.chunks_mut(n) {
            column.iter_mut().zip(&self.d).for_each(|(z, d)| *z *= d);
        }
        self.y = product(View::new(&self.b, n, n), View::new(&scaled, n, lambda));
        self.y
            .chunks(n)
            .map(|y| {
                y.iter()
                    .zip(&self.mean)
                    .map(|(y, m)| m + self.sigma * y)
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, fitness: &[f64]) {
        let n = self.dim();
        assert_eq!(
            fitness.len() * n,
            self.z.len(),
            "tell needs one fitness per candidate of the last ask"
        );
        let p = &self.params;
        let order = ranking(fitness);
        let column = |m: &[f64], k: usize| m[k * n..(k + 1) * n].to_vec();
        // (39) ⟨y⟩_w = Σ_{i≤μ} w_i y_{i:λ}, and the same sum of the z
        let mut y_w = vec![0.0; n];
        let mut z_w = vec![0.0; n];
        for (&w, &k) in self.weights.iter().zip(&order).filter(|(w, _)| **w > 0.0) {
            for i in 0..n {
                y_w[i] += w * self.y[k * n + i];
                z_w[i] += w * self.z[k * n + i];
            }
        }
        // (41) m ← m + c_m σ ⟨y⟩_w, c_m = 1
        for (m, y) in self.mean.iter_mut().zip(&y_w) {
            *m += self.sigma * y;
        }
        // (43) p_σ ← (1−c_σ) p_σ + √(c_σ(2−c_σ)μ_eff) C^{-1/2} ⟨y⟩_w, C^{-1/2} ⟨y⟩_w = B z_w
        let b_z_w = product(View::new(&self.b, n, n), View::new(&z_w, n, 1));
        let sigma_rate = (p.c_sigma * (2.0 - p.c_sigma) * self.mu_eff).sqrt();
        for (path, step) in self.p_sigma.iter_mut().zip(&b_z_w) {
            *path = (1.0 - p.c_sigma) * *path + sigma_rate * step;
        }
        let dim = n as f64;
        let expected_norm = dim.sqrt() * (1.0 - 1.0 / (4.0 * dim) + 1.0 / (21.0 * dim * dim));
        let p_sigma_norm = self.p_sigma.iter().map(|v| v * v).sum::<f64>().sqrt();
        // h_σ (the paragraph after (45)), g counted from 0
        let correction = match p.variant {
            Variant::Textbook => {
                (1.0 - libm::pow(1.0 - p.c_sigma, 2.0 * (self.generation + 1) as f64)).sqrt()
            }
            Variant::Lab => 1.0,
        };
        let h_sigma = p_sigma_norm / correction < (1.4 + 2.0 / (dim + 1.0)) * expected_norm;
        let h = if h_sigma { 1.0 } else { 0.0 };
        // (45) p_c ← (1−c_c) p_c + h_σ √(c_c(2−c_c)μ_eff) ⟨y⟩_w
        let c_rate = h * (p.c_c * (2.0 - p.c_c) * self.mu_eff).sqrt();
        for (path, step) in self.p_c.iter_mut().zip(&y_w) {
            *path = (1.0 - p.c_c) * *path + c_rate * step;
        }
        // (46) w°_i = w_i for w_i ≥ 0, else w_i n / ‖C^{-1/2} y_i‖² = w_i n / ‖z_i‖²;
        // the lab variant's steps are σ y_i.
        let step_scale = match p.variant {
            Variant::Textbook => 1.0,
            Variant::Lab => self.sigma,
        };
        let mut selected = Vec::new();
        let mut weighted = Vec::new();
        for (&w, &k) in self.weights.iter().zip(&order).filter(|(w, _)| **w != 0.0) {
            let w_circ = if w > 0.0 {
                w
            } else {
                let z = column(&self.z, k);
                w * dim / z.iter().map(|v| v * v).sum::<f64>()
            };
            let y: Vec<f64> = column(&self.y, k).iter().map(|v| v * step_scale).collect();
            let c_mu_w = p.c_mu * w_circ;
            weighted.extend(y.iter().map(|v| c_mu_w * v));
            selected.extend(y);
        }
        // (47) C ← (1 + c_1 δ(h_σ) − c_1 − c_μ Σ w_j) C + c_1 p_c p_cᵀ + c_μ Σ w°_i y_i y_iᵀ
        let delta = (1.0 - h) * p.c_c * (2.0 - p.c_c);
        let weight_sum: f64 = self.weights.iter().sum();
        let keep = 1.0 + p.c_1 * delta - p.c_1 - p.c_mu * weight_sum;
        for j in 0..n {
            for i in 0..n {
                let c = &mut self.covariance[j * n + i];
                *c = keep * *c + p.c_1 * self.p_c[i] * self.p_c[j];
            }
        }
        let count = selected.len() / n;
        add_product(
            &mut self.covariance,
            View::new(&weighted, n, count),
            View::new(&selected, n, count).t(),
        );
        // (44) σ ← σ exp(c_σ/d_σ (‖p_σ‖/E‖N(0,I)‖ − 1))
        self.sigma *= libm::exp(p.c_sigma / p.d_sigma * (p_sigma_norm / expected_norm - 1.0));
        self.generation += 1;
        if self.generation - self.decomposed_at >= self.params.eigen_interval {
            self.decompose();
        }
        if self.params.variant == Variant::Lab {
            self.restart_if_diverged();
        }
        self.z.clear();
        self.y.clear();
    }

    fn step_size(&self) -> f64 {
        self.sigma
    }

    fn centre(&self) -> Option<&[f64]> {
        Some(&self.mean)
    }

    fn extra_candidate(&self) -> Option<Vec<f64>> {
        self.params.evaluate_centre.then(|| self.mean.clone())
    }
}

/// What the restart criteria read: m, D and B of the last decomposition, C's diagonal
/// and p_c; a restart keeps the variant and `active`, with the rates of its own λ.
impl Restartable for Cmaes {
    fn fresh(&self, mean: Vec<f64>, population: usize, sigma0: f64) -> Self {
        let p = &self.params;
        let mut params =
            CmaesParams::for_population(mean.len(), p.variant, population, population / 2);
        params.sigma0 = sigma0;
        params.active = p.active;
        params.evaluate_centre = p.evaluate_centre;
        Cmaes::new(mean, params)
    }

    fn population(&self) -> usize {
        self.params.population
    }

    fn initial_step_size(&self) -> f64 {
        self.params.sigma0
    }

    fn mean(&self) -> &[f64] {
        &self.mean
    }

    fn axis_lengths(&self) -> &[f64] {
        &self.d
    }

    fn axis(&self, i: usize) -> &[f64] {
        let n = self.dim();
        &self.b[i * n..(i + 1) * n]
    }

    fn coordinate_deviations(&self) -> Vec<f64> {
        let n = self.dim();
        (0..n)
            .map(|i| self.sigma * self.covariance[i * n + i].max(0.0).sqrt())
            .collect()
    }

    fn scaled_path(&self) -> Option<Vec<f64>> {
        Some(self.p_c.iter().map(|p| self.sigma * p).collect())
    }

    fn check_shape(&self, n: usize) -> Result<(), RestartStateError> {
        let lambda = self.params.population;
        let sizes = [
            (self.mean.len(), n),
            (self.covariance.len(), n * n),
            (self.b.len(), n * n),
            (self.d.len(), n),
            (self.p_sigma.len(), n),
            (self.p_c.len(), n),
            (self.weights.len(), lambda),
        ];
        let asked = |m: &[f64]| m.is_empty() || m.len() == n * lambda;
        let parents_fit = (1..=lambda).contains(&self.params.parents);
        if sizes.iter().all(|(a, b)| a == b) && asked(&self.z) && asked(&self.y) && parents_fit {
            Ok(())
        } else {
            Err(RestartStateError::Shape {
                algorithm: "CMA-ES",
                dimension: n,
                population: lambda,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_table_1() {
        let p = CmaesParams::defaults(10, Variant::Textbook);
        assert_eq!((p.population, p.parents), (10, 5));
        let w: Vec<f64> = (1..=5)
            .map(|i| libm::log(5.5) - libm::log(i as f64))
            .collect();
        let total: f64 = w.iter().sum();
        let mu_eff = total * total / w.iter().map(|x| x * x).sum::<f64>();
        assert!((p.c_sigma - (mu_eff + 2.0) / (10.0 + mu_eff + 5.0)).abs() < 1e-15);
        assert!((p.c_1 - 2.0 / (11.3f64.powi(2) + mu_eff)).abs() < 1e-15);
        // 1/(10 n (c_1 + c_μ)) is below 1 at n = 10: decompose every generation.
        assert_eq!(p.eigen_interval, 1);
        let big = CmaesParams::defaults(1000, Variant::Textbook);
        assert!(big.eigen_interval > 5, "{}", big.eigen_interval);
    }

    #[test]
    fn lab_constants_follow_the_lab_code() {
        let n = 165;
        let p = CmaesParams::defaults(n, Variant::Lab);
        let w = lab_weights(19, 9);
        let mu_eff = w.iter().sum::<f64>().powi(2) / w.iter().map(|x| x * x).sum::<f64>();
        let dim = n as f64;
        let c_cov = (1.0 / mu_eff) * 2.0 / (dim + 1.4).powi(2)
            + (1.0 - 1.0 / mu_eff) * ((2.0 * mu_eff - 1.0) / ((dim + 2.0).powi(2) + 2.0 * mu_eff));
        assert_eq!(p.c_c, 4.0 / (dim + 4.0));
        assert!((p.c_sigma - (mu_eff + 2.0) / (dim + mu_eff + 3.0)).abs() < 1e-15);
        assert!((p.c_1 + p.c_mu - c_cov).abs() < 1e-15);
        assert!((p.c_1 - c_cov / mu_eff).abs() < 1e-15);
        assert_eq!((p.eigen_interval, p.sigma0), (1, 0.5));
    }

    #[test]
    fn an_evaluated_centre_is_the_mean_and_is_not_told() {
        use crate::optim::restarts::{RestartParams, RestartPoint, RestartStrategy, Restarting};
        use crate::seed::stream;
        let n = 6;
        let mut params = CmaesParams::defaults(n, Variant::Textbook);
        assert_eq!(
            Cmaes::new(vec![0.5; n], params.clone()).extra_candidate(),
            None
        );
        params.evaluate_centre = true;
        let mut cma = Cmaes::new(vec![0.5; n], params.clone());
        let sphere = |x: &Vec<f64>| -x.iter().map(|v| v * v).sum::<f64>();
        for generation in 0..5 {
            let candidates = cma.ask(&mut stream(1, "ask", generation));
            assert_eq!(candidates.len(), params.population);
            assert_eq!(cma.extra_candidate(), Some(cma.mean.clone()));
            // The same update as without the centre: only the samples are told.
            let mut twin = cma.clone();
            twin.params.evaluate_centre = false;
            let fitness: Vec<f64> = candidates.iter().map(sphere).collect();
            cma.tell(&fitness);
            twin.tell(&fitness);
            assert_eq!(cma.mean, twin.mean);
            assert_eq!(cma.sigma, twin.sigma);
        }
        // A restarting search evaluates the centre of its current run.
        let restarting = Restarting::new(
            cma.clone(),
            RestartParams::defaults(RestartStrategy::Ipop),
            RestartPoint::Fixed(vec![0.5; n]),
        );
        assert_eq!(restarting.extra_candidate(), Some(cma.mean.clone()));
    }

    #[test]
    fn active_weights_sum_below_one_and_keep_the_positive_ones() {
        let n = 10;
        let mut params = CmaesParams::defaults(n, Variant::Textbook);
        params.active = true;
        let cma = Cmaes::new(vec![0.0; n], params);
        let positive: f64 = cma.weights.iter().filter(|&&w| w > 0.0).sum();
        assert!((positive - 1.0).abs() < 1e-12);
        assert!(cma.weights[9] < 0.0 && cma.weights.iter().sum::<f64>() < 1.0);
    }
}
