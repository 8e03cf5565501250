//! The `[algorithm]` section: which optimizer, with which parameters. Every key is
//! optional; the defaults are each reference's, computed for the network's dimension d
//! (see each optimizer's docs), and the resolved values are written to a run's
//! `config.toml`.
//!
//! `init_range` (distribution methods): the initial centre is uniform in ±init_range
//! (default 1, the paper's section 2.4: "initialized in the range [−1.0, 1.0]"), the
//! weights unbounded. SSS and NEAT initialise and bound their weights by their
//! `weight_range` (8).
//!
//! NEAT (`name = "neat"`) evolves its own networks, so an experiment with NEAT has no
//! `[controller]` section.

use super::{ConfigError, deserialize_section, parse_value, take_name};
use crate::neat::genome::{GenomeParams, WeightScheme};
use crate::neat::population::{Neat, NeatParams};
use crate::net::NetworkSpec;
use crate::optim::restarts::RestartPoint;
use crate::optim::{
    Cmaes, CmaesParams, Mutation, OpenAiEs, OpenAiEsParams, Optimizer, RestartParams,
    RestartStrategy, Restarting, Snes, SnesParams, Sss, SssParams, Termination, Variant, Xnes,
    XnesParams,
};
use crate::search::{AnySearch, Encoding};
use crate::seed::Rng;
use rand::RngExt as _;
use serde::{Deserialize, Serialize};

/// The `[algorithm]` section as written, chosen by `algorithm.name`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum AlgorithmConfig {
    /// xNES (`xnes`, the default).
    Xnes(XnesConfig),
    /// sNES (`snes`).
    Snes(SnesConfig),
    /// CMA-ES (`cmaes`).
    Cmaes(CmaesConfig),
    /// The stochastic steady state (μ+μ) strategy (`sss`).
    Sss(SssConfig),
    /// OpenAI-ES (`openai-es`).
    #[serde(rename = "openai-es")]
    OpenAiEs(OpenAiEsConfig),
    /// NEAT (`neat`).
    Neat(NeatConfig),
}

impl Default for AlgorithmConfig {
    fn default() -> Self {
        AlgorithmConfig::Xnes(XnesConfig::default())
    }
}

/// xNES keys: each is the field of the same name in [`XnesParams`], where its meaning
/// and default are given (`init_range`: see the module docs); left out, a key takes its
/// default. The other sections follow the same rule.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XnesConfig {
    /// `textbook` (Algorithm 5) or `lab` (the paper's lab code, see the module docs).
    pub variant: Option<Variant>,
    /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
    pub population: Option<i64>,
    /// Learning rate of the mean η_μ; default 1 (Table 1).
    pub eta_mu: Option<f64>,
    /// Learning rate of the step size η_σ; default `3(3 + ln d)/(5 d √d)` (Table 1), or
    /// `min(1/d, 1/4)` for the lab variant.
    pub eta_sigma: Option<f64>,
    /// Learning rate of the shape η_B; default the same as η_σ.
    pub eta_b: Option<f64>,
    /// Initial step size σ; default 1 (the paper: "the step-size can be set to 1.0").
    pub sigma0: Option<f64>,
    /// Half-width of the initial centre's uniform range (1; see the module docs).
    pub init_range: Option<f64>,
}

/// sNES keys, as the fields of [`SnesParams`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SnesConfig {
    /// `textbook` (Algorithm 6) or `lab` (the paper's lab code, see the module docs).
    pub variant: Option<Variant>,
    /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
    pub population: Option<i64>,
    /// Learning rate of the mean η_μ; default 1.
    pub eta_mu: Option<f64>,
    /// Learning rate of the step sizes η_σ; default `(3 + ln d)/(5√d)` (Table 1).
    pub eta_sigma: Option<f64>,
    /// Initial step size of every coordinate; default 1.
    pub sigma0: Option<f64>,
    /// Half-width of the initial centre's uniform range (1; see the module docs).
    pub init_range: Option<f64>,
}

/// CMA-ES keys, as the fields of [`CmaesParams`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CmaesConfig {
    /// `textbook` (the tutorial) or `lab` (the paper's lab code, see the module docs).
    pub variant: Option<Variant>,
    /// Population size λ; default `4 + ⌊3 ln n⌋`.
    pub population: Option<i64>,
    /// Parents μ, the candidates with positive weights; default ⌊λ/2⌋.
    pub parents: Option<i64>,
    /// Initial step size σ0; default 0.5 (as in the lab code).
    pub sigma0: Option<f64>,
    /// Cumulation rate of the step-size path c_σ.
    pub c_sigma: Option<f64>,
    /// Damping of the step size d_σ.
    pub d_sigma: Option<f64>,
    /// Cumulation rate of the covariance path c_c.
    pub c_c: Option<f64>,
    /// Learning rate of the rank-one update c_1.
    pub c_1: Option<f64>,
    /// Learning rate of the rank-μ update c_μ.
    pub c_mu: Option<f64>,
    /// Active CMA: the worst candidates get negative weights, equation (53).
    pub active: Option<bool>,
    /// Generations between eigendecompositions of C.
    pub eigen_interval: Option<i64>,
    /// Whether the mean is evaluated each generation and may be the generation's best
    /// (the lab code's `evalCenter`); default false.
    pub evaluate_centre: Option<bool>,
    /// Half-width of the initial centre's uniform range (1; see the module docs).
    pub init_range: Option<f64>,
    /// Restarts when a termination criterion ends a run: `none` (the default, the
    /// paper's), `ipop` or `bipop` ([`crate::optim::restarts`]). With restarts, the keys
    /// that depend on λ (`parents`, `c_sigma`, `d_sigma`, `c_c`, `c_1`, `c_mu`,
    /// `eigen_interval`) take each run's defaults and may not be set.
    pub restarts: Option<RestartStrategy>,
    /// The most large-population restarts (9, pycma's); with restarts only, as the
    /// keys below.
    pub max_restarts: Option<i64>,
    /// The factor by which a large restart multiplies the population (2).
    pub population_increase: Option<f64>,
    /// TolFun (1e-11; 0 turns a tolerance off).
    pub tol_fun: Option<f64>,
    /// TolFunHist (1e-12).
    pub tol_fun_hist: Option<f64>,
    /// TolX (1e-11).
    pub tol_x: Option<f64>,
    /// TolUpSigma (1e20).
    pub tol_up_sigma: Option<f64>,
    /// ConditionCov: the largest condition number of C (1e14).
    pub tol_condition_cov: Option<f64>,
    /// Stagnation's shortest history in generations (default 120 + 30n/λ of each run;
    /// 0 turns it off).
    pub tol_stagnation: Option<i64>,
    /// The most generations of a run (default 100 + ⌊150(n+3)²/√λ⌋ of each run).
    pub max_generations: Option<i64>,
    /// NoEffectAxis (true).
    pub no_effect_axis: Option<bool>,
    /// NoEffectCoord (true).
    pub no_effect_coord: Option<bool>,
}

/// SSS keys, as the fields of [`SssParams`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SssConfig {
    /// μ, parents (and offspring) per generation; default 20.
    pub parents: Option<i64>,
    /// Probability that a gene mutates; default 0.03.
    pub mutation_rate: Option<f64>,
    /// Probability that a mutated gene is replaced rather than perturbed; default 0.5.
    pub replace_probability: Option<f64>,
    /// The perturbation's distribution; default uniform.
    pub perturbation: Option<Mutation>,
    /// The perturbation's half-width (uniform) or standard deviation (Gaussian); 0.1.
    pub perturbation_size: Option<f64>,
    /// Genes are initialised in and bounded to ±this; default 8 (the paper).
    pub weight_range: Option<f64>,
    /// Relative fitness noise ν; default 0 (off).
    pub fitness_noise: Option<f64>,
}

/// OpenAI-ES keys, as the fields of [`OpenAiEsParams`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpenAiEsConfig {
    /// Mirrored pairs per generation (`sampleSize`); default 20, so λ = 40.
    pub samples: Option<i64>,
    /// The noise standard deviation σ (`noiseStdDev`); default 0.02.
    pub noise_std: Option<f64>,
    /// Adam's step size α; default 0.01.
    pub step: Option<f64>,
    /// Adam's β₁; default 0.9.
    pub beta1: Option<f64>,
    /// Adam's β₂; default 0.999.
    pub beta2: Option<f64>,
    /// Adam's ε; default 1e-8.
    pub epsilon: Option<f64>,
    /// Weight decay; default 0 (off); the lab's value when on is 0.005.
    pub weight_decay: Option<f64>,
    /// Whether the centre is evaluated each generation; default true.
    pub evaluate_centre: Option<bool>,
    /// Half-width of the initial centre's uniform range (1; see the module docs).
    pub init_range: Option<f64>,
}

/// NEAT keys, as the fields of [`NeatParams`] and of its [`GenomeParams`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeatConfig {
    /// Genomes per generation (150).
    pub population: Option<i64>,
    /// Compatibility coefficient of excess genes c1 (1.0).
    pub c1: Option<f64>,
    /// Compatibility coefficient of disjoint genes c2 (1.0).
    pub c2: Option<f64>,
    /// Compatibility coefficient of the mean weight difference c3 (0.4).
    pub c3: Option<f64>,
    /// Compatibility threshold δt (3.0).
    pub threshold: Option<f64>,
    /// A species whose best fitness has not improved for this many generations has no
    /// offspring, unless it holds the population's best genome (15).
    pub stagnation: Option<i64>,
    /// The champion of a species with more than this many members is copied unchanged (5).
    pub elitism_size: Option<i64>,
    /// Parents are drawn from this best fraction of each species (0.2).
    pub survival: Option<f64>,
    /// Probability that an offspring's weights are mutated (0.8).
    pub weight_mutation: Option<f64>,
    /// Fraction of offspring made by mutation without crossover (0.25).
    pub mutation_only: Option<f64>,
    /// Probability that a crossover takes its second parent from another species (0.001).
    pub interspecies: Option<f64>,
    /// Probability of an add-node mutation (0.03).
    pub add_node: Option<f64>,
    /// Probability of an add-connection mutation (0.05).
    pub add_connection: Option<f64>,
    /// Weights are kept to ±this (8, the paper).
    pub weight_range: Option<f64>,
    /// Every new weight (of an initial genome, a new connection, a replaced weight) is
    /// uniform in ±this (8, the paper's "initialised in that range"; the NEAT reference
    /// code starts its genomes in ±1).
    pub init_range: Option<f64>,
    /// Per weight, the probability of a uniform perturbation rather than a new value (0.9).
    pub perturb_probability: Option<f64>,
    /// The perturbation's half-width (2.5, as in the NEAT reference code).
    pub perturbation: Option<f64>,
    /// Whether add-connection may make recurrent connections (true: the non-Markovian
    /// double pole needs them).
    pub recurrent: Option<bool>,
    /// How a weight mutation treats each weight: `independent` (section 4.1) or
    /// `reference` (the NEAT reference code's) (independent).
    pub weight_scheme: Option<WeightScheme>,
    /// The bias unit's constant value (1.0).
    pub bias_input: Option<f64>,
    /// The factor on a stagnant species' fitness: 0 (section 4.1) gives it no
    /// offspring unless it holds the population's best genome; the NEAT reference
    /// code's 0.01 shrinks every stagnant species instead (0).
    pub stagnation_penalty: Option<f64>,
    /// Delta coding after this many generations without a new population best (the
    /// NEAT reference code: 20); 0 never (0).
    pub delta_coding: Option<i64>,
    /// Probability that a crossover averages matching genes' weights (the NEAT
    /// reference code: 0.4) (0).
    pub mate_average: Option<f64>,
}

/// An optimizer with every parameter resolved. It serialises (tagged by `name`, the
/// parameters flattened) to exactly the keys of its [`AlgorithmConfig`].
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum Algorithm {
    /// xNES, its centre uniform in ±`init_range`.
    Xnes {
        /// The parameters.
        #[serde(flatten)]
        params: XnesParams,
        /// Half-width of the initial centre's range.
        init_range: f64,
    },
    /// sNES, its centre uniform in ±`init_range`.
    Snes {
        /// The parameters.
        #[serde(flatten)]
        params: SnesParams,
        /// Half-width of the initial centre's range.
        init_range: f64,
    },
    /// CMA-ES, its mean uniform in ±`init_range`.
    Cmaes {
        /// The parameters (of the first run, with restarts).
        #[serde(flatten)]
        params: CmaesParams,
        /// Half-width of the initial mean's range.
        init_range: f64,
        /// The restarts, if any.
        #[serde(flatten)]
        restarts: Option<RestartParams>,
    },
    /// SSS, its parents uniform in ±`weight_range`.
    Sss {
        /// The parameters.
        #[serde(flatten)]
        params: SssParams,
    },
    /// OpenAI-ES, its centre uniform in ±`init_range`.
    #[serde(rename = "openai-es")]
    OpenAiEs {
        /// The parameters.
        #[serde(flatten)]
        params: OpenAiEsParams,
        /// Half-width of the initial centre's range.
        init_range: f64,
    },
    /// NEAT.
    Neat {
        /// The parameters.
        #[serde(flatten)]
        params: NeatParams,
    },
}

/// Checks values against their allowed ranges, naming `algorithm.<key>` on failure.
struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn invalid(&self, key: &str, value: impl std::fmt::Display, expected: &str) -> ConfigError {
        ConfigError::Invalid {
            origin: self.origin.into(),
            key: format!("algorithm.{key}"),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// A count of at least `min`.
    fn count(
        &self,
        key: &str,
        value: Option<i64>,
        default: usize,
        min: i64,
    ) -> Result<usize, ConfigError> {
        match value {
            Some(v) if v < min || v > MAX_COUNT => {
                Err(self.invalid(key, v, &format!("an integer from {min} to {MAX_COUNT}")))
            }
            Some(v) => Ok(v as usize),
            None => Ok(default),
        }
    }

    /// A finite number in `low..high` (each end open or closed as `closed` says).
    fn number(
        &self,
        key: &str,
        value: Option<f64>,
        default: f64,
        (low, high): (f64, f64),
        (low_closed, high_closed): (bool, bool),
    ) -> Result<f64, ConfigError> {
        let v = value.unwrap_or(default);
        let above = if low_closed { v >= low } else { v > low };
        let below = if high_closed { v <= high } else { v < high };
        if v.is_finite() && above && below {
            return Ok(v);
        }
        let expected = match (low, high.is_finite()) {
            (0.0, false) if !low_closed => "a positive number".to_string(),
            (0.0, false) => "a number ≥ 0".to_string(),
            _ => format!(
                "a number in {}{low}, {high}{}",
                if low_closed { "[" } else { "(" },
                if high_closed { "]" } else { ")" }
            ),
        };
        Err(self.invalid(key, v, &expected))
    }

    fn positive(&self, key: &str, value: Option<f64>, default: f64) -> Result<f64, ConfigError> {
        self.number(key, value, default, (0.0, f64::INFINITY), (false, false))
    }

    fn non_negative(
        &self,
        key: &str,
        value: Option<f64>,
        default: f64,
    ) -> Result<f64, ConfigError> {
        self.number(key, value, default, (0.0, f64::INFINITY), (true, false))
    }

    fn probability(&self, key: &str, value: Option<f64>, default: f64) -> Result<f64, ConfigError> {
        self.number(key, value, default, (0.0, 1.0), (true, true))
    }

    fn rate(&self, key: &str, value: Option<f64>, default: f64) -> Result<f64, ConfigError> {
        self.number(key, value, default, (0.0, 1.0), (false, true))
    }

    fn finite(&self, key: &str, value: Option<f64>, default: f64) -> Result<f64, ConfigError> {
        match value {
            Some(v) if !v.is_finite() => Err(self.invalid(key, v, "a finite number")),
            Some(v) => Ok(v),
            None => Ok(default),
        }
    }

    fn init_range(&self, value: Option<f64>) -> Result<f64, ConfigError> {
        self.non_negative("init_range", value, 1.0)
    }
}

impl AlgorithmConfig {
    /// Validates the section and resolves its defaults for dimension `d`; a generation of
    /// more than [`NetworkSpec::MAX_PARAMETERS`] numbers (λ·d) is refused.
    pub fn resolve(&self, d: usize, origin: &str) -> Result<Algorithm, ConfigError> {
        let algorithm = self.resolve_defaults(d, origin)?;
        let lambda = algorithm.candidates_per_generation();
        if lambda.saturating_mul(d) > NetworkSpec::MAX_PARAMETERS {
            return Err(ConfigError::invalid(
                origin,
                "algorithm.population",
                &lambda,
                &format!(
                    "fewer candidates or parameters: {lambda} candidates of {d} parameters are \
                     more than {} numbers a generation",
                    NetworkSpec::MAX_PARAMETERS
                ),
            ));
        }
        Ok(algorithm)
    }

    /// [`AlgorithmConfig::resolve`] without the check of a generation's size.
    fn resolve_defaults(&self, d: usize, origin: &str) -> Result<Algorithm, ConfigError> {
        let check = Check { origin };
        if matches!(self, AlgorithmConfig::Xnes(_) | AlgorithmConfig::Cmaes(_))
            && d > MAX_FULL_COVARIANCE
        {
            return Err(ConfigError::Invalid {
                origin: origin.into(),
                key: "algorithm.name".into(),
                value: format!(
                    "{} for {d} parameters",
                    if matches!(self, AlgorithmConfig::Xnes(_)) {
                        "\"xnes\""
                    } else {
                        "\"cmaes\""
                    }
                ),
                expected: format!(
                    "at most {MAX_FULL_COVARIANCE} parameters for an algorithm that keeps a d×d \
                     matrix (xnes, cmaes); snes, sss and openai-es scale to more"
                ),
            });
        }
        Ok(match self {
            AlgorithmConfig::Xnes(x) => {
                let variant = x.variant.unwrap_or_default();
                let default = XnesParams::defaults(d, variant);
                Algorithm::Xnes {
                    params: XnesParams {
                        variant,
                        population: check.count(
                            "population",
                            x.population,
                            default.population,
                            2,
                        )?,
                        eta_mu: check.positive("eta_mu", x.eta_mu, default.eta_mu)?,
                        eta_sigma: check.positive("eta_sigma", x.eta_sigma, default.eta_sigma)?,
                        eta_b: check.positive("eta_b", x.eta_b, default.eta_b)?,
                        sigma0: check.positive("sigma0", x.sigma0, default.sigma0)?,
                    },
                    init_range: check.init_range(x.init_range)?,
                }
            }
            AlgorithmConfig::Snes(x) => {
                let variant = x.variant.unwrap_or_default();
                let default = SnesParams::defaults(d, variant);
                Algorithm::Snes {
                    params: SnesParams {
                        variant,
                        population: check.count(
                            "population",
                            x.population,
                            default.population,
                            2,
                        )?,
                        eta_mu: check.positive("eta_mu", x.eta_mu, default.eta_mu)?,
                        eta_sigma: check.positive("eta_sigma", x.eta_sigma, default.eta_sigma)?,
                        sigma0: check.positive("sigma0", x.sigma0, default.sigma0)?,
                    },
                    init_range: check.init_range(x.init_range)?,
                }
            }
            AlgorithmConfig::Cmaes(x) => {
                let variant = x.variant.unwrap_or_default();
                let lambda_default = CmaesParams::defaults(d, variant).population;
                let population = check.count("population", x.population, lambda_default, 2)?;
                let parents = check.count("parents", x.parents, population / 2, 1)?;
                if parents > population {
                    return Err(check.invalid(
                        "parents",
                        parents,
                        &format!("at most the population λ = {population}"),
                    ));
                }
                let default = CmaesParams::for_population(d, variant, population, parents);
                let active = x.active.unwrap_or(false);
                if active && variant == Variant::Lab {
                    return Err(check.invalid(
                        "active",
                        active,
                        "false with variant = \"lab\" (the lab code has no active update)",
                    ));
                }
                let eigen_interval = check.count(
                    "eigen_interval",
                    x.eigen_interval,
                    default.eigen_interval as usize,
                    1,
                )? as u64;
                let restarts = resolve_restarts(x, &check)?;
                Algorithm::Cmaes {
                    restarts,
                    params: CmaesParams {
                        variant,
                        population,
                        parents,
                        sigma0: check.positive("sigma0", x.sigma0, default.sigma0)?,
                        c_sigma: check.rate("c_sigma", x.c_sigma, default.c_sigma)?,
                        d_sigma: check.positive("d_sigma", x.d_sigma, default.d_sigma)?,
                        c_c: check.rate("c_c", x.c_c, default.c_c)?,
                        c_1: check.rate("c_1", x.c_1, default.c_1)?,
                        c_mu: check.rate("c_mu", x.c_mu, default.c_mu)?,
                        active,
                        eigen_interval,
                        evaluate_centre: x.evaluate_centre.unwrap_or(default.evaluate_centre),
                    },
                    init_range: check.init_range(x.init_range)?,
                }
            }
            AlgorithmConfig::Sss(x) => {
                let default = SssParams::default();
                Algorithm::Sss {
                    params: SssParams {
                        parents: check.count("parents", x.parents, default.parents, 1)?,
                        mutation_rate: check.probability(
                            "mutation_rate",
                            x.mutation_rate,
                            default.mutation_rate,
                        )?,
                        replace_probability: check.probability(
                            "replace_probability",
                            x.replace_probability,
                            default.replace_probability,
                        )?,
                        perturbation: x.perturbation.unwrap_or(default.perturbation),
                        perturbation_size: check.non_negative(
                            "perturbation_size",
                            x.perturbation_size,
                            default.perturbation_size,
                        )?,
                        weight_range: check.positive(
                            "weight_range",
                            x.weight_range,
                            default.weight_range,
                        )?,
                        fitness_noise: check.non_negative(
                            "fitness_noise",
                            x.fitness_noise,
                            default.fitness_noise,
                        )?,
                    },
                }
            }
            AlgorithmConfig::OpenAiEs(x) => {
                let default = OpenAiEsParams::default();
                let beta = |key, value, default| {
                    check.number(key, value, default, (0.0, 1.0), (true, false))
                };
                Algorithm::OpenAiEs {
                    params: OpenAiEsParams {
                        samples: check.count("samples", x.samples, default.samples, 1)?,
                        noise_std: check.positive("noise_std", x.noise_std, default.noise_std)?,
                        step: check.positive("step", x.step, default.step)?,
                        beta1: beta("beta1", x.beta1, default.beta1)?,
                        beta2: beta("beta2", x.beta2, default.beta2)?,
                        epsilon: check.positive("epsilon", x.epsilon, default.epsilon)?,
                        weight_decay: check.non_negative(
                            "weight_decay",
                            x.weight_decay,
                            default.weight_decay,
                        )?,
                        evaluate_centre: x.evaluate_centre.unwrap_or(default.evaluate_centre),
                    },
                    init_range: check.init_range(x.init_range)?,
                }
            }
            AlgorithmConfig::Neat(x) => {
                let default = NeatParams::default();
                let g = &default.genome;
                // Left out, init_range follows a smaller weight_range.
                let weight_range =
                    check.positive("weight_range", x.weight_range, g.weight_range)?;
                let init_range =
                    check.positive("init_range", x.init_range, g.init_range.min(weight_range))?;
                if init_range > weight_range {
                    return Err(check.invalid(
                        "init_range",
                        init_range,
                        &format!("at most weight_range = {weight_range}"),
                    ));
                }
                Algorithm::Neat {
                    params: NeatParams {
                        population: check.count(
                            "population",
                            x.population,
                            default.population,
                            2,
                        )?,
                        c1: check.non_negative("c1", x.c1, default.c1)?,
                        c2: check.non_negative("c2", x.c2, default.c2)?,
                        c3: check.non_negative("c3", x.c3, default.c3)?,
                        threshold: check.positive("threshold", x.threshold, default.threshold)?,
                        stagnation: check.count(
                            "stagnation",
                            x.stagnation,
                            default.stagnation as usize,
                            1,
                        )? as u64,
                        elitism_size: check.count(
                            "elitism_size",
                            x.elitism_size,
                            default.elitism_size,
                            0,
                        )?,
                        survival: check.rate("survival", x.survival, default.survival)?,
                        weight_mutation: check.probability(
                            "weight_mutation",
                            x.weight_mutation,
                            default.weight_mutation,
                        )?,
                        mutation_only: check.probability(
                            "mutation_only",
                            x.mutation_only,
                            default.mutation_only,
                        )?,
                        interspecies: check.probability(
                            "interspecies",
                            x.interspecies,
                            default.interspecies,
                        )?,
                        add_node: check.probability("add_node", x.add_node, default.add_node)?,
                        add_connection: check.probability(
                            "add_connection",
                            x.add_connection,
                            default.add_connection,
                        )?,
                        genome: GenomeParams {
                            weight_range,
                            init_range,
                            perturb_probability: check.probability(
                                "perturb_probability",
                                x.perturb_probability,
                                g.perturb_probability,
                            )?,
                            perturbation: check.non_negative(
                                "perturbation",
                                x.perturbation,
                                g.perturbation,
                            )?,
                            recurrent: x.recurrent.unwrap_or(g.recurrent),
                            weight_scheme: x.weight_scheme.unwrap_or(g.weight_scheme),
                        },
                        bias_input: check.finite("bias_input", x.bias_input, default.bias_input)?,
                        stagnation_penalty: check.probability(
                            "stagnation_penalty",
                            x.stagnation_penalty,
                            default.stagnation_penalty,
                        )?,
                        delta_coding: check.count(
                            "delta_coding",
                            x.delta_coding,
                            default.delta_coding as usize,
                            0,
                        )? as u64,
                        mate_average: check.probability(
                            "mate_average",
                            x.mate_average,
                            default.mate_average,
                        )?,
                    },
                }
            }
        })
    }
}

impl Algorithm {
    /// Candidates evaluated per generation (an evaluated centre included).
    pub fn candidates_per_generation(&self) -> usize {
        match self {
            Algorithm::Xnes { params, .. } => params.population,
            Algorithm::Snes { params, .. } => params.population,
            Algorithm::Cmaes { params, .. } => {
                params.population + usize::from(params.evaluate_centre)
            }
            Algorithm::Sss { params } => 2 * params.parents,
            Algorithm::OpenAiEs { params, .. } => {
                2 * params.samples + usize::from(params.evaluate_centre)
            }
            Algorithm::Neat { params } => params.population,
        }
    }

    /// Whether the algorithm evolves its own networks (NEAT) rather than the parameter
    /// vector of a fixed one.
    pub fn evolves_topology(&self) -> bool {
        matches!(self, Algorithm::Neat { .. })
    }

    /// The `[algorithm]` section with every value filled in.
    pub fn to_config(&self) -> AlgorithmConfig {
        let value = serde_json::to_value(self).expect("an algorithm always serialises");
        let mut config: AlgorithmConfig =
            serde_json::from_value(value).expect("resolved parameters carry the section's keys");
        // With restarts, the keys that depend on λ are each run's own, not the section's.
        if let AlgorithmConfig::Cmaes(c) = &mut config
            && c.restarts.is_some_and(|r| r != RestartStrategy::None)
        {
            c.take_per_run_keys();
        }
        config
    }

    /// The search for controllers of `encoding` (which
    /// [`Experiment`](super::Experiment) derives from this algorithm), its initial
    /// state drawn from `rng`.
    ///
    /// # Panics
    /// If NEAT is given a fixed network's encoding, or a vector optimizer NEAT's.
    pub fn search(&self, encoding: &Encoding, rng: &mut Rng) -> AnySearch {
        match (self, encoding) {
            (Algorithm::Neat { params }, Encoding::Neat(spec)) => {
                AnySearch::Neat(Neat::new(spec.inputs, spec.outputs, params.clone(), rng))
            }
            (_, Encoding::Network(spec)) => self
                .vector_search(spec.parameter_count(), None, rng)
                .expect("a vector optimizer for a fixed network"),
            _ => panic!("a vector optimizer for NEAT's networks"),
        }
    }

    /// The vector optimizer for `d` parameters starting at `start` (the centre of a
    /// distribution, or every SSS parent), or, without it, initialised from `rng`;
    /// none for NEAT, which searches genomes.
    pub fn optimizer_from(
        &self,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
    ) -> Option<Box<dyn Optimizer>> {
        Some(match self.vector_search(d, start, rng)? {
            AnySearch::Xnes(o) => Box::new(o),
            AnySearch::Snes(o) => Box::new(o),
            AnySearch::Cmaes(o) => Box::new(o),
            AnySearch::RestartingCmaes(o) => o,
            AnySearch::Sss(o) => Box::new(o),
            AnySearch::OpenAiEs(o) => Box::new(o),
            AnySearch::Neat(_) => unreachable!("a vector search is not NEAT"),
        })
    }

    /// [`Algorithm::optimizer_from`] as a search, which serialises (the Python
    /// package's optimizers hold it); none for NEAT.
    pub fn vector_search(
        &self,
        d: usize,
        start: Option<&[f64]>,
        rng: &mut Rng,
    ) -> Option<AnySearch> {
        if let (Algorithm::Sss { params }, Some(start)) = (self, start) {
            let parents = vec![start.to_vec(); params.parents];
            return Some(AnySearch::Sss(Sss::from_parents(parents, params.clone())));
        }
        let mut centre = |range: f64| -> Vec<f64> {
            match start {
                Some(start) => start.to_vec(),
                None => (0..d)
                    .map(|_| range * rng.random_range(-1.0..=1.0))
                    .collect(),
            }
        };
        Some(match self {
            Algorithm::Xnes { params, init_range } => {
                AnySearch::Xnes(Xnes::new(centre(*init_range), params.clone()))
            }
            Algorithm::Snes { params, init_range } => {
                AnySearch::Snes(Snes::new(centre(*init_range), params.clone()))
            }
            Algorithm::Cmaes {
                params,
                init_range,
                restarts,
            } => {
                let first = Cmaes::new(centre(*init_range), params.clone());
                match restarts {
                    None => AnySearch::Cmaes(first),
                    Some(restarts) => {
                        let start = match start {
                            Some(x0) => RestartPoint::Fixed(x0.to_vec()),
                            None => RestartPoint::Uniform(*init_range),
                        };
                        AnySearch::RestartingCmaes(Box::new(Restarting::new(
                            first,
                            restarts.clone(),
                            start,
                        )))
                    }
                }
            }
            Algorithm::OpenAiEs { params, init_range } => {
                AnySearch::OpenAiEs(OpenAiEs::new(centre(*init_range), params.clone()))
            }
            Algorithm::Sss { params } => AnySearch::Sss(Sss::new(d, params.clone(), rng)),
            Algorithm::Neat { .. } => return None,
        })
    }
}

impl CmaesConfig {
    /// Clears the keys that depend on λ (`parents`, `c_sigma`, `d_sigma`, `c_c`, `c_1`,
    /// `c_mu`, `eigen_interval`), which each run of a restarting CMA-ES takes for its own
    /// population; the first of them that was set, if any.
    fn take_per_run_keys(&mut self) -> Option<&'static str> {
        let set = [
            ("parents", self.parents.take().is_some()),
            ("c_sigma", self.c_sigma.take().is_some()),
            ("d_sigma", self.d_sigma.take().is_some()),
            ("c_c", self.c_c.take().is_some()),
            ("c_1", self.c_1.take().is_some()),
            ("c_mu", self.c_mu.take().is_some()),
            ("eigen_interval", self.eigen_interval.take().is_some()),
        ];
        set.into_iter().find(|(_, set)| *set).map(|(key, _)| key)
    }
}

/// The restart settings of a CMA-ES section, none without restarts; the keys that
/// depend on λ are refused with restarts, and the restart keys without.
fn resolve_restarts(x: &CmaesConfig, check: &Check) -> Result<Option<RestartParams>, ConfigError> {
    let strategy = x.restarts.unwrap_or_default();
    let restart_keys = [
        ("max_restarts", x.max_restarts.is_some()),
        ("population_increase", x.population_increase.is_some()),
        ("tol_fun", x.tol_fun.is_some()),
        ("tol_fun_hist", x.tol_fun_hist.is_some()),
        ("tol_x", x.tol_x.is_some()),
        ("tol_up_sigma", x.tol_up_sigma.is_some()),
        ("tol_condition_cov", x.tol_condition_cov.is_some()),
        ("tol_stagnation", x.tol_stagnation.is_some()),
        ("max_generations", x.max_generations.is_some()),
        ("no_effect_axis", x.no_effect_axis.is_some()),
        ("no_effect_coord", x.no_effect_coord.is_some()),
    ];
    if strategy == RestartStrategy::None {
        if let Some((key, _)) = restart_keys.iter().find(|(_, set)| *set) {
            return Err(check.invalid(
                key,
                "set",
                "left out without restarts (set algorithm.restarts = \"ipop\" or \"bipop\")",
            ));
        }
        return Ok(None);
    }
    if let Some(key) = x.clone().take_per_run_keys() {
        return Err(check.invalid(
            key,
            "set",
            "left out with restarts: each run takes the default for its own population",
        ));
    }
    let defaults = RestartParams::defaults(strategy);
    let default = &defaults.termination;
    let tolerance = |key, value, default| check.non_negative(key, value, default);
    let generations = |key, value: Option<i64>, min| -> Result<Option<u64>, ConfigError> {
        value
            .map(|v| check.count(key, Some(v), 0, min).map(|v| v as u64))
            .transpose()
    };
    let increase = check.positive(
        "population_increase",
        x.population_increase,
        defaults.population_increase,
    )?;
    if increase < 1.0 {
        return Err(check.invalid("population_increase", increase, "a number ≥ 1"));
    }
    Ok(Some(RestartParams {
        restarts: strategy,
        max_restarts: check.count(
            "max_restarts",
            x.max_restarts,
            defaults.max_restarts as usize,
            0,
        )? as u64,
        population_increase: increase,
        termination: Termination {
            tol_fun: tolerance("tol_fun", x.tol_fun, default.tol_fun)?,
            tol_fun_hist: tolerance("tol_fun_hist", x.tol_fun_hist, default.tol_fun_hist)?,
            tol_x: tolerance("tol_x", x.tol_x, default.tol_x)?,
            tol_up_sigma: tolerance("tol_up_sigma", x.tol_up_sigma, default.tol_up_sigma)?,
            tol_condition_cov: tolerance(
                "tol_condition_cov",
                x.tol_condition_cov,
                default.tol_condition_cov,
            )?,
            tol_stagnation: generations("tol_stagnation", x.tol_stagnation, 0)?,
            max_generations: generations("max_generations", x.max_generations, 1)?,
            no_effect_axis: x.no_effect_axis.unwrap_or(default.no_effect_axis),
            no_effect_coord: x.no_effect_coord.unwrap_or(default.no_effect_coord),
        },
    }))
}

/// The most any count of an `[algorithm]` section (a population, parents, samples) may
/// be.
pub const MAX_COUNT: i64 = 1_000_000;

/// The most parameters xNES and CMA-ES may search: each keeps d×d matrices (800 MB each
/// at this size).
pub const MAX_FULL_COVARIANCE: usize = 10_000;

impl AlgorithmConfig {
    /// The names of the algorithms.
    pub const NAMES: [&'static str; 6] = ["xnes", "snes", "cmaes", "sss", "openai-es", "neat"];

    /// The `[algorithm]` section from its TOML table (its `name` and its keys).
    pub fn from_table(mut table: toml::Table, origin: &str) -> Result<Self, ConfigError> {
        let name = take_name(&mut table, "algorithm", "xnes", origin)?;
        let body = toml::Value::Table(table);
        let prefix = "algorithm.";
        Ok(match name.as_str() {
            "xnes" => AlgorithmConfig::Xnes(deserialize_section(body, prefix, origin)?),
            "snes" => AlgorithmConfig::Snes(deserialize_section(body, prefix, origin)?),
            "cmaes" => AlgorithmConfig::Cmaes(deserialize_section(body, prefix, origin)?),
            "sss" => AlgorithmConfig::Sss(deserialize_section(body, prefix, origin)?),
            "openai-es" => AlgorithmConfig::OpenAiEs(deserialize_section(body, prefix, origin)?),
            "neat" => AlgorithmConfig::Neat(deserialize_section(body, prefix, origin)?),
            other => {
                return Err(ConfigError::Invalid {
                    origin: origin.into(),
                    key: "algorithm.name".into(),
                    value: format!("{other:?}"),
                    expected: format!("one of {}", Self::NAMES.join(", ")),
                });
            }
        })
    }

    /// The section `name = "<name>"` with `settings` of the form `key=value` (keys of the
    /// section, with or without the `algorithm.` prefix), as `rone functions` takes them;
    /// `origin` names where they came from in errors.
    pub fn from_settings(
        name: &str,
        settings: &[String],
        origin: &str,
    ) -> Result<Self, ConfigError> {
        let mut table = toml::Table::new();
        table.insert("name".into(), toml::Value::String(name.into()));
        for text in settings {
            let (key, value) = text.split_once('=').ok_or_else(|| ConfigError::Override {
                text: text.clone(),
                message: "expected key=value".into(),
            })?;
            let key = key.trim();
            let key = key.strip_prefix("algorithm.").unwrap_or(key);
            table.insert(key.into(), parse_value(value.trim()));
        }
        Self::from_table(table, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Experiment;
    use crate::config::tests::error;
    use crate::search::NeatSpec;

    #[test]
    fn every_algorithm_resolves_and_reloads_to_the_same_experiment() {
        for settings in [
            &["algorithm.name=xnes", "algorithm.variant=lab"][..],
            &["algorithm.name=snes"],
            &["algorithm.name=snes", "algorithm.variant=lab"],
            &["algorithm.name=cmaes"],
            &["algorithm.name=cmaes", "algorithm.active=true"],
            &["algorithm.name=cmaes", "algorithm.variant=lab"],
            &["algorithm.name=cmaes", "algorithm.evaluate_centre=true"],
            &["algorithm.name=sss", "algorithm.perturbation=gaussian"],
            &["algorithm.name=openai-es", "algorithm.weight_decay=0.005"],
            &["algorithm.name=openai-es", "controller.kind=lstm"],
            &["algorithm.name=neat", "algorithm.recurrent=false"],
        ] {
            let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
            let e = Experiment::load("", "t", &settings).unwrap();
            let again = Experiment::load(&e.to_toml(), "config.toml", &[]).unwrap();
            assert_eq!(e, again, "{settings:?}");
        }
        let e = Experiment::load("", "t", &["algorithm.name=cmaes".into()]).unwrap();
        let toml = e.to_toml();
        for key in [
            "c_sigma",
            "d_sigma",
            "c_c",
            "c_1",
            "c_mu",
            "eigen_interval",
            "active = false",
        ] {
            assert!(toml.contains(key), "config.toml lacks {key}:\n{toml}");
        }
        // Off, the centre's key stays out of config.toml (runs from before it read the
        // same); on, the centre is one more candidate a generation.
        assert!(!toml.contains("evaluate_centre"), "{toml}");
        let lambda = e.algorithm.candidates_per_generation();
        let settings = [
            "algorithm.name=cmaes".into(),
            "algorithm.evaluate_centre=true".into(),
        ];
        let centre = Experiment::load("", "t", &settings).unwrap();
        assert!(centre.to_toml().contains("evaluate_centre = true"));
        assert_eq!(centre.algorithm.candidates_per_generation(), lambda + 1);
    }

    #[test]
    fn neat_has_the_paper_defaults_and_no_controller_section() {
        let e = Experiment::load("[algorithm]\nname = \"neat\"\n", "t", &[]).unwrap();
        let Algorithm::Neat { params } = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(*params, crate::neat::population::NeatParams::default());
        assert_eq!(
            e.encoding,
            Encoding::Neat(NeatSpec {
                inputs: 3,
                outputs: 1,
                bias_input: 1.0
            })
        );
        let toml = e.to_toml();
        assert!(!toml.contains("[controller]"), "{toml}");
        for key in [
            "c3 = 0.4",
            "threshold = 3.0",
            "stagnation = 15",
            "weight_range = 8.0",
        ] {
            assert!(toml.contains(key), "config.toml lacks {key}:\n{toml}");
        }
        // Left out, init_range follows a smaller weight_range.
        let e = Experiment::load(
            "[algorithm]\nname = \"neat\"\nweight_range = 4.0\n",
            "t",
            &[],
        )
        .unwrap();
        let Algorithm::Neat { params } = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(params.genome.init_range, 4.0);
        let e = error(
            "[algorithm]\nname = \"neat\"\n[controller]\nhidden = 5\n",
            &[],
        );
        assert!(e.contains("NEAT") && e.contains("[controller]"), "{e}");
    }

    #[test]
    fn neat_reference_details_are_keys_left_out_of_config_toml_when_off() {
        let default = Experiment::load("[algorithm]\nname = \"neat\"\n", "t", &[]).unwrap();
        let toml = default.to_toml();
        for key in [
            "weight_scheme",
            "mate_average",
            "delta_coding",
            "stagnation_penalty",
        ] {
            assert!(!toml.contains(key), "{key} written while off:\n{toml}");
        }
        let text = "[algorithm]\nname = \"neat\"\nweight_scheme = \"reference\"\n\
                    mate_average = 0.4\ndelta_coding = 20\nstagnation_penalty = 0.01\n";
        let e = Experiment::load(text, "t", &[]).unwrap();
        let Algorithm::Neat { params } = &e.algorithm else {
            panic!("{:?}", e.algorithm)
        };
        assert_eq!(params.genome.weight_scheme, WeightScheme::Reference);
        assert_eq!(
            (
                params.mate_average,
                params.delta_coding,
                params.stagnation_penalty
            ),
            (0.4, 20, 0.01)
        );
        let toml = e.to_toml();
        assert!(toml.contains("weight_scheme = \"reference\""), "{toml}");
        assert_eq!(Experiment::load(&toml, "t", &[]).unwrap(), e);
        let message = error(
            "[algorithm]\nname = \"neat\"\nweight_scheme = \"cold\"\n",
            &[],
        );
        assert!(
            message.contains("weight_scheme") && message.contains("reference"),
            "{message}"
        );
    }

    #[test]
    fn bad_algorithm_parameters_name_the_key_and_the_range() {
        for (settings, key, expected) in [
            (
                &["algorithm.population=1"][..],
                "algorithm.population",
                "from 2 to 1000000",
            ),
            (
                &[
                    "algorithm.name=cmaes",
                    "algorithm.population=10",
                    "algorithm.parents=11",
                ],
                "algorithm.parents",
                "at most the population λ = 10",
            ),
            (
                &["algorithm.sigma0=0"],
                "algorithm.sigma0",
                "a positive number",
            ),
            (
                &["algorithm.name=cmaes", "algorithm.sigma0=-1"],
                "algorithm.sigma0",
                "a positive number",
            ),
            (
                &["algorithm.name=sss", "algorithm.mutation_rate=1.5"],
                "algorithm.mutation_rate",
                "[0, 1]",
            ),
            (
                &["algorithm.name=sss", "algorithm.mutation_rate=-0.1"],
                "algorithm.mutation_rate",
                "[0, 1]",
            ),
            (
                &["algorithm.name=sss", "algorithm.parents=0"],
                "algorithm.parents",
                "from 1 to 1000000",
            ),
            (
                &["algorithm.name=openai-es", "algorithm.beta2=1.0"],
                "algorithm.beta2",
                "[0, 1)",
            ),
            (
                &[
                    "algorithm.name=cmaes",
                    "algorithm.variant=lab",
                    "algorithm.active=true",
                ],
                "algorithm.active",
                "lab",
            ),
            (
                &["algorithm.name=cmaes", "algorithm.c_1=2"],
                "algorithm.c_1",
                "(0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.population=1"],
                "algorithm.population",
                "from 2 to 1000000",
            ),
            (
                &["algorithm.name=neat", "algorithm.threshold=0"],
                "algorithm.threshold",
                "a positive number",
            ),
            (
                &["algorithm.name=neat", "algorithm.c3=-0.4"],
                "algorithm.c3",
                "≥ 0",
            ),
            (
                &["algorithm.name=neat", "algorithm.add_node=1.5"],
                "algorithm.add_node",
                "[0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.survival=0"],
                "algorithm.survival",
                "(0, 1]",
            ),
            (
                &["algorithm.name=neat", "algorithm.stagnation=0"],
                "algorithm.stagnation",
                "from 1 to 1000000",
            ),
            (
                &["algorithm.name=neat", "algorithm.weight_range=-8"],
                "algorithm.weight_range",
                "a positive number",
            ),
            (
                &["algorithm.name=neat", "algorithm.init_range=9"],
                "algorithm.init_range",
                "at most weight_range = 8",
            ),
            (
                &["algorithm.name=neat", "algorithm.bias_input=inf"],
                "algorithm.bias_input",
                "a finite number",
            ),
        ] {
            let e = error("", settings);
            assert!(e.contains(key) && e.contains(expected), "{settings:?}: {e}");
        }
        let e = error("", &["algorithm.variant=pybrain"]);
        assert!(
            e.contains("algorithm.variant")
                && e.contains("pybrain")
                && e.contains("textbook")
                && e.contains("lab"),
            "{e}"
        );
        let e = error("", &["algorithm.name=sss", "algorithm.sigma0=1"]);
        assert!(e.contains("sigma0") && e.contains("mutation_rate"), "{e}");
        let e = error("", &["algorithm.name=neat", "algorithm.delta=3"]);
        assert!(
            e.contains("algorithm.delta") && e.contains("threshold"),
            "{e}"
        );
    }
}
