//! xNES, the exponential natural evolution strategy.
//!
//! Reference: D. Wierstra, T. Schaul, T. Glasmachers, Y. Sun, J. Peters, J. Schmidhuber,
//! "Natural Evolution Strategies", JMLR 15:949–980 (2014), Algorithm 5 (xNES), with the
//! default learning rates of its Table 1. Lines tagged `[A5.n]` follow line n of
//! Algorithm 5 as printed.
//!
//! The search distribution is N(μ, σ²BBᵀ) with det B = 1; candidates are
//! `z_k = μ + σ B s_k`, `s_k ~ N(0, I)`.

use crate::optim::Optimizer;
use crate::optim::shaping::{nes_utilities, ranking};
use crate::seed::Rng;
use faer::{Mat, Side};
use rand::RngExt as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The static parameters of xNES.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct XnesParams {
    /// Population size λ; default `4 + ⌊3 ln d⌋` (Table 1).
    pub population: usize,
    /// Learning rate of the mean η_μ; default 1 (Table 1).
    pub eta_mu: f64,
    /// Learning rate of the step size η_σ; default `3(3 + ln d)/(5 d √d)` (Table 1).
    pub eta_sigma: f64,
    /// Learning rate of the shape η_B; default the same as η_σ (Table 1).
    pub eta_b: f64,
    /// Initial step size σ; default 1 (the paper: "the step-size can be set to 1.0").
    pub sigma0: f64,
}

impl XnesParams {
    /// The defaults for dimension `d`.
    pub fn defaults(d: usize) -> Self {
        let dim = d as f64;
        let eta = 3.0 * (3.0 + dim.ln()) / (5.0 * dim * dim.sqrt());
        XnesParams {
            population: 4 + (3.0 * dim.ln()).floor() as usize,
            eta_mu: 1.0,
            eta_sigma: eta,
            eta_b: eta,
            sigma0: 1.0,
        }
    }
}

/// The state of an xNES search; it serialises, so a checkpoint is this struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Xnes {
    /// The static parameters.
    pub params: XnesParams,
    /// The mean μ.
    pub mean: Vec<f64>,
    /// The step size σ.
    pub sigma: f64,
    /// The shape matrix B (d×d, row-major), det B = 1.
    pub b: Vec<f64>,
    /// The standard-normal samples s_k of the last ask, awaiting their fitness.
    samples: Vec<Vec<f64>>,
    /// The utilities u_k for ranks 1…λ.
    utilities: Vec<f64>,
}

impl Xnes {
    /// A search from `mean` with `params`; B starts as the identity [A5.1].
    pub fn new(mean: Vec<f64>, params: XnesParams) -> Self {
        let d = mean.len();
        let mut b = vec![0.0; d * d];
        for i in 0..d {
            b[i * d + i] = 1.0;
        }
        let utilities = nes_utilities(params.population);
        Xnes {
            sigma: params.sigma0,
            params,
            mean,
            b,
            samples: Vec::new(),
            utilities,
        }
    }

    fn dim(&self) -> usize {
        self.mean.len()
    }
}

impl Optimizer for Xnes {
    fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        let d = self.dim();
        self.samples = (0..self.params.population)
            .map(|_| (0..d).map(|_| rng.sample(StandardNormal)).collect())
            .collect();
        // [A5.4-5] s_k ~ N(0, I), z_k = μ + σ B s_k
        self.samples
            .iter()
            .map(|s: &Vec<f64>| {
                (0..d)
                    .map(|i| {
                        let row = &self.b[i * d..(i + 1) * d];
                        self.mean[i]
                            + self.sigma * row.iter().zip(s).map(|(b, s)| b * s).sum::<f64>()
                    })
                    .collect()
            })
            .collect()
    }

    fn tell(&mut self, fitness: &[f64]) {
        assert_eq!(
            fitness.len(),
            self.samples.len(),
            "tell needs one fitness per candidate of the last ask"
        );
        let d = self.dim();
        // [A5.7] sort by fitness, best first; u_k goes to the k-th best
        let order = ranking(fitness);
        // [A5.8-9] G_δ = Σ u_k s_k, G_M = Σ u_k (s_k s_kᵀ − I)
        let mut g_delta = vec![0.0; d];
        let mut g_m = Mat::<f64>::zeros(d, d);
        for (&u, &k) in self.utilities.iter().zip(&order) {
            let s = &self.samples[k];
            for i in 0..d {
                g_delta[i] += u * s[i];
                for j in 0..=i {
                    g_m[(i, j)] += u * (s[i] * s[j] - if i == j { 1.0 } else { 0.0 });
                }
            }
        }
        for i in 0..d {
            for j in 0..i {
                g_m[(j, i)] = g_m[(i, j)];
            }
        }
        // [A5.10-11] G_σ = tr(G_M)/d, G_B = G_M − G_σ I
        let g_sigma = (0..d).map(|i| g_m[(i, i)]).sum::<f64>() / d as f64;
        // [A5.12] μ ← μ + η_μ σ B G_δ
        for i in 0..d {
            let row = &self.b[i * d..(i + 1) * d];
            let step: f64 = row.iter().zip(&g_delta).map(|(b, g)| b * g).sum();
            self.mean[i] += self.params.eta_mu * self.sigma * step;
        }
        // [A5.13] σ ← σ exp(η_σ/2 · G_σ)
        self.sigma *= (0.5 * self.params.eta_sigma * g_sigma).exp();
        // [A5.14] B ← B expm(η_B/2 · G_B); expm of a symmetric matrix by its eigenvectors
        let scale = 0.5 * self.params.eta_b;
        let exponent = Mat::from_fn(d, d, |i, j| {
            scale * (g_m[(i, j)] - if i == j { g_sigma } else { 0.0 })
        });
        if let Ok(eigen) = exponent.self_adjoint_eigen(Side::Lower) {
            let (u, values) = (eigen.U(), eigen.S().column_vector());
            let scaled = Mat::from_fn(d, d, |i, j| u[(i, j)] * values[j].exp());
            let expm = &scaled * u.transpose();
            let b = Mat::from_fn(d, d, |i, j| self.b[i * d + j]);
            let product = &b * &expm;
            for i in 0..d {
                for j in 0..d {
                    self.b[i * d + j] = product[(i, j)];
                }
            }
        }
        // A failed eigendecomposition (only possible with non-finite samples) leaves B
        // unchanged rather than corrupting it.
        self.samples.clear();
    }

    fn step_size(&self) -> f64 {
        self.sigma
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed::stream;

    #[test]
    fn defaults_follow_table_1() {
        let p = XnesParams::defaults(165);
        assert_eq!(p.population, 4 + 15);
        let expected = 3.0 * (3.0 + 165f64.ln()) / (5.0 * 165.0 * 165f64.sqrt());
        assert!((p.eta_sigma - expected).abs() < 1e-15 && p.eta_b == p.eta_sigma);
        assert_eq!(XnesParams::defaults(10).population, 10);
    }

    #[test]
    fn shape_keeps_unit_determinant() {
        let d = 5;
        let mut xnes = Xnes::new(vec![1.0; d], XnesParams::defaults(d));
        for g in 0..50 {
            let pop = xnes.ask(&mut stream(1, "ask", g));
            let fitness: Vec<f64> = pop
                .iter()
                .map(|x| {
                    -x.iter()
                        .enumerate()
                        .map(|(i, v)| (i + 1) as f64 * v * v)
                        .sum::<f64>()
                })
                .collect();
            xnes.tell(&fitness);
        }
        let b = Mat::from_fn(d, d, |i, j| xnes.b[i * d + j]);
        let det = b.determinant();
        assert!((det - 1.0).abs() < 1e-9, "det B = {det}");
    }

    #[test]
    fn serialised_state_continues_identically() {
        let d = 4;
        let sphere = |pop: &[Vec<f64>]| -> Vec<f64> {
            pop.iter()
                .map(|x| -x.iter().map(|v| v * v).sum::<f64>())
                .collect()
        };
        let mut a = Xnes::new(vec![0.5; d], XnesParams::defaults(d));
        for g in 0..10 {
            let pop = a.ask(&mut stream(2, "ask", g));
            a.tell(&sphere(&pop));
        }
        let mut b: Xnes = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        for g in 10..20 {
            let (pa, pb) = (
                a.ask(&mut stream(2, "ask", g)),
                b.ask(&mut stream(2, "ask", g)),
            );
            assert_eq!(pa, pb);
            a.tell(&sphere(&pa));
            b.tell(&sphere(&pb));
        }
        assert_eq!(a, b);
    }
}
