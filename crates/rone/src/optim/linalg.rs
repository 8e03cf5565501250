//! The dense linear algebra of the matrix-adapting optimizers (CMA-ES and xNES), on
//! column-major `n×n` matrices stored as plain `Vec<f64>` so that an optimizer's state
//! serialises as it is. The heavy operations go through faer, sequentially (`Par::Seq`,
//! never faer's global parallelism), so results are the same on every run.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// The `n×n` identity, column-major.
pub fn identity(n: usize) -> Vec<f64> {
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

/// A read-only faer view of a column-major `rows×cols` matrix.
pub fn view(data: &[f64], rows: usize, cols: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(data, rows, cols)
}

/// A mutable faer view of a column-major `rows×cols` matrix.
pub fn view_mut(data: &mut [f64], rows: usize, cols: usize) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_mut(data, rows, cols)
}

/// `alpha·lhs·rhs`, column-major.
pub fn product(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, alpha: f64) -> Vec<f64> {
    let (rows, cols) = (lhs.nrows(), rhs.ncols());
    let mut out = vec![0.0; rows * cols];
    matmul(
        view_mut(&mut out, rows, cols),
        Accum::Replace,
        lhs,
        rhs,
        alpha,
        Par::Seq,
    );
    out
}

/// `dst ← dst + alpha·lhs·rhs`.
pub fn add_product(dst: MatMut<'_, f64>, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, alpha: f64) {
    matmul(dst, Accum::Add, lhs, rhs, alpha, Par::Seq);
}

/// The eigendecomposition of the symmetric `n×n` matrix `a` (its lower half is read):
/// eigenvalues in nondecreasing order and the unit eigenvectors as the columns of a
/// column-major matrix. `None` if `a` holds a non-finite value.
pub fn symmetric_eigen(a: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    // faer's own `self_adjoint_eigen` runs on its global parallelism (rayon's pool):
    // sequential here, as the optimizers' products are, so that a run's linear algebra
    // never depends on, or waits for, a pool of threads.
    let (mut s, mut u) = (
        faer::diag::Diag::<f64>::zeros(n),
        faer::Mat::<f64>::zeros(n, n),
    );
    let scratch = evd::self_adjoint_evd_scratch::<f64>(
        n,
        evd::ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    );
    evd::self_adjoint_evd(
        view(a, n, n),
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .ok()?;
    let values = s.column_vector().iter().copied().collect();
    let mut vectors = vec![0.0; n * n];
    for j in 0..n {
        for i in 0..n {
            vectors[j * n + i] = u[(i, j)];
        }
    }
    Some((values, vectors))
}

/// `expm(a)` of the symmetric `n×n` matrix `a`, by its eigendecomposition
/// `U diag(exp λ) Uᵀ`; `None` if `a` holds a non-finite value.
pub fn symmetric_expm(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let (values, vectors) = symmetric_eigen(a, n)?;
    let mut scaled = vectors.clone();
    for (j, value) in values.iter().enumerate() {
        let e = value.exp();
        scaled[j * n..(j + 1) * n].iter_mut().for_each(|v| *v *= e);
    }
    let out = product(view(&scaled, n, n), view(&vectors, n, n).transpose(), 1.0);
    Some(out)
}

/// The thin QR decomposition of the `m×n` matrix `a`, sequentially: Q (`m×s`, orthonormal
/// columns) and R (`s×n`, upper trapezoidal), s = min(m, n). It is faer's `qr()`,
/// `compute_thin_Q()` and `thin_R()`, which run on faer's global parallelism.
fn thin_qr(a: MatRef<'_, f64>) -> (faer::Mat<f64>, faer::Mat<f64>) {
    use faer::linalg::householder;
    use faer::linalg::qr::no_pivoting::factor;
    use std::cmp::Ordering;
    let (m, n) = a.shape();
    let size = m.min(n);
    let block = factor::recommended_block_size::<f64>(m, n);
    let mut factors = a.to_owned();
    let mut coefficients = faer::Mat::<f64>::zeros(block, size);
    let scratch = factor::qr_in_place_scratch::<f64>(m, n, block, Par::Seq, Default::default());
    factor::qr_in_place(
        factors.as_mut(),
        coefficients.as_mut(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    );
    // R above the diagonal of the first s rows; the Householder vectors below it, each
    // with an implicit 1 on it.
    let r = faer::Mat::from_fn(size, n, |i, j| if i <= j { factors[(i, j)] } else { 0.0 });
    let basis = faer::Mat::from_fn(m, size, |i, j| match i.cmp(&j) {
        Ordering::Less => 0.0,
        Ordering::Equal => 1.0,
        Ordering::Greater => factors[(i, j)],
    });
    let mut q = faer::Mat::<f64>::identity(m, size);
    let scratch = householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
        m, block, size,
    );
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        basis.as_ref(),
        coefficients.as_ref(),
        faer::Conj::No,
        q.as_mut(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
    );
    (q, r)
}

/// `B·expm(S diag(m) Sᵀ)` for the `n×n` matrix `b` and the `n×k` matrix `s`, without
/// decomposing an `n×n` matrix: with the thin QR `S = QR`, `S diag(m) Sᵀ = Q T Qᵀ` where
/// `T = R diag(m) Rᵀ` is symmetric and at most k×k, and Q has orthonormal columns, so
/// `expm(Q T Qᵀ) = I + Q (expm(T) − I) Qᵀ` and the product is `B + (B Q)(expm(T) − I) Qᵀ`.
/// That is O(n²k) instead of the O(n³) of an eigendecomposition. `None` if a value is not
/// finite.
pub fn times_expm_low_rank(
    b: &[f64],
    n: usize,
    s: &[f64],
    k: usize,
    m: &[f64],
) -> Option<Vec<f64>> {
    if !s.iter().chain(m).all(|v| v.is_finite()) {
        return None;
    }
    let (q, r) = thin_qr(view(s, n, k));
    let rank = r.nrows();
    let r_scaled = faer::Mat::from_fn(rank, k, |i, j| r[(i, j)] * m[j]);
    let t = product(r_scaled.as_ref(), r.transpose(), 1.0);
    let mut e = symmetric_expm(&t, rank)?;
    for i in 0..rank {
        e[i * rank + i] -= 1.0;
    }
    let bq = product(view(b, n, n), q.as_ref(), 1.0);
    let w = product(view(&bq, n, rank), view(&e, rank, rank), 1.0);
    let mut out = b.to_vec();
    add_product(
        view_mut(&mut out, n, n),
        view(&w, n, rank),
        q.transpose(),
        1.0,
    );
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequential_thin_qr_is_faers() {
        use rand::RngExt as _;
        let mut rng = crate::seed::stream(3, "test", 0);
        for (m, n) in [(165, 19), (19, 19), (10, 19), (1, 4), (1000, 24)] {
            let a = faer::Mat::<f64>::from_fn(m, n, |_, _| rng.random_range(-2.0..2.0));
            let (q, r) = thin_qr(a.as_ref());
            let faers = a.qr();
            let bits = |x: MatRef<'_, f64>| -> Vec<u64> {
                (0..x.ncols())
                    .flat_map(|j| (0..x.nrows()).map(move |i| x[(i, j)].to_bits()))
                    .collect()
            };
            assert_eq!(
                bits(q.as_ref()),
                bits(faers.compute_thin_Q().as_ref()),
                "Q {m}×{n}"
            );
            assert_eq!(bits(r.as_ref()), bits(faers.thin_R()), "R {m}×{n}");
        }
    }

    #[test]
    fn expm_of_a_diagonal_and_a_rotation_generator() {
        let n = 2;
        let e = symmetric_expm(&[1.0, 0.0, 0.0, -2.0], n).unwrap();
        for (got, want) in e.iter().zip([1f64.exp(), 0.0, 0.0, (-2f64).exp()]) {
            assert!((got - want).abs() < 1e-12);
        }
        // expm([[0, t], [t, 0]]) = [[cosh t, sinh t], [sinh t, cosh t]]
        let t: f64 = 0.7;
        let e = symmetric_expm(&[0.0, t, t, 0.0], n).unwrap();
        for (got, want) in e.iter().zip([t.cosh(), t.sinh(), t.sinh(), t.cosh()]) {
            assert!((got - want).abs() < 1e-12);
        }
        assert!(symmetric_expm(&[f64::NAN, 0.0, 0.0, 1.0], n).is_none());
    }

    #[test]
    fn low_rank_expm_matches_the_full_one() {
        use rand::RngExt as _;
        let mut rng = crate::seed::stream(9, "test", 0);
        for (n, k) in [(6, 3), (5, 5), (3, 7)] {
            let b: Vec<f64> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let s: Vec<f64> = (0..n * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let m: Vec<f64> = (0..k).map(|_| rng.random_range(-0.5..0.5)).collect();
            // S diag(m) Sᵀ in full, then B·expm of it.
            let mut x = vec![0.0; n * n];
            for j in 0..n {
                for i in 0..n {
                    x[j * n + i] = (0..k).map(|c| s[c * n + i] * m[c] * s[c * n + j]).sum();
                }
            }
            let e = symmetric_expm(&x, n).unwrap();
            let full = product(view(&b, n, n), view(&e, n, n), 1.0);
            let low = times_expm_low_rank(&b, n, &s, k, &m).unwrap();
            for (a, b) in full.iter().zip(&low) {
                assert!((a - b).abs() < 1e-12, "n={n} k={k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn eigenvectors_reconstruct_the_matrix() {
        let n = 3;
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let (values, vectors) = symmetric_eigen(&a, n).unwrap();
        for i in 0..n {
            for j in 0..n {
                let sum: f64 = (0..n)
                    .map(|k| vectors[k * n + i] * values[k] * vectors[k * n + j])
                    .sum();
                assert!((sum - a[j * n + i]).abs() < 1e-12);
            }
        }
    }
}
