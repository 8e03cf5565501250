//! The dense linear algebra of the matrix-adapting optimizers (CMA-ES and xNES): products,
//! the thin QR decomposition and the symmetric eigendecomposition, on column-major
//! matrices stored as plain `Vec<f64>` so that an optimizer's state serialises as it is.
//!
//! Every result rounds the same on every processor. Each element of a product is one
//! fixed sequence of IEEE 754 operations, `c ← c + a·b` over the inner index in
//! ascending order, each multiplication and addition rounded on its own (Rust never
//! fuses them); only how many elements run side by side changes with the vector
//! instructions, so the kernels run on the widest instruction set the processor has
//! ([`Isa`]: AVX-512, AVX2 or the compilation target's) and give the same bits on all.
//! The decompositions are loops of the same kind (every sum in a fixed order, dispatched
//! the same way), their square roots exact (IEEE 754) and their `hypot` the `libm`
//! crate's, which is the same code everywhere.

use crate::lanes::{Isa, Kernel, Simd};

/// The `n×n` identity, column-major.
pub fn identity(n: usize) -> Vec<f64> {
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

/// A read-only view of a column-major `rows×cols` matrix, or of its transpose.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    data: &'a [f64],
    rows: usize,
    cols: usize,
    transposed: bool,
}

impl<'a> View<'a> {
    /// The column-major `rows×cols` matrix `data`.
    ///
    /// # Panics
    /// If `data` does not hold `rows·cols` values.
    pub fn new(data: &'a [f64], rows: usize, cols: usize) -> Self {
        assert_eq!(data.len(), rows * cols, "a {rows}×{cols} matrix");
        View {
            data,
            rows,
            cols,
            transposed: false,
        }
    }

    /// The transpose, without copying.
    pub fn t(self) -> Self {
        View {
            rows: self.cols,
            cols: self.rows,
            transposed: !self.transposed,
            ..self
        }
    }

    /// The element in row `i`, column `j`.
    fn at(&self, i: usize, j: usize) -> f64 {
        if self.transposed {
            self.data[i * self.cols + j]
        } else {
            self.data[j * self.rows + i]
        }
    }
}

/// `lhs·rhs`, column-major; `lhs` is a matrix as stored (not a transpose).
///
/// # Panics
/// If the shapes do not match, or `lhs` is a transpose.
pub fn product(lhs: View<'_>, rhs: View<'_>) -> Vec<f64> {
    let mut out = vec![0.0; lhs.rows * rhs.cols];
    add_product(&mut out, lhs, rhs);
    out
}

/// `dst ← dst + lhs·rhs` for the column-major `dst`, each element accumulating its
/// products in place in ascending order of the inner index.
///
/// # Panics
/// If the shapes do not match, or `lhs` is a transpose.
pub fn add_product(dst: &mut [f64], lhs: View<'_>, rhs: View<'_>) {
    add_product_on(Isa::widest(), dst, lhs, rhs);
}

/// [`add_product`] on the instruction set `isa`, which the processor must have.
fn add_product_on(isa: Isa, dst: &mut [f64], lhs: View<'_>, rhs: View<'_>) {
    assert!(!lhs.transposed, "the left factor is a matrix as stored");
    assert_eq!(lhs.cols, rhs.rows, "the inner dimensions");
    assert_eq!(dst.len(), lhs.rows * rhs.cols, "the product's shape");
    isa.run(Accumulate { dst, lhs, rhs });
}

/// [`accumulate`] as a [`Kernel`], compiled for each instruction set: tiles of 16×4 on
/// AVX-512's sixteen lanes (two registers a column, eight independent chains of
/// additions), of 8×4 on the others.
struct Accumulate<'d, 'm> {
    dst: &'d mut [f64],
    lhs: View<'m>,
    rhs: View<'m>,
}

impl Kernel for Accumulate<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<S: Simd>(self, _: S) {
        if S::LANES >= 16 {
            accumulate::<16, 4>(self.dst, self.lhs, self.rhs)
        } else {
            accumulate::<8, 4>(self.dst, self.lhs, self.rhs)
        }
    }
}

/// `dst ← dst + lhs·rhs` in tiles of `R×C` elements, each held in registers while the
/// inner index runs: every element is the same sequence of operations as in the plain
/// triple loop, whatever the tile's shape. The last rows and columns fill a tile padded
/// with zeros, whose padding is computed and dropped.
#[inline(always)]
fn accumulate<const R: usize, const C: usize>(dst: &mut [f64], lhs: View<'_>, rhs: View<'_>) {
    let (m, inner, n) = (lhs.rows, lhs.cols, rhs.cols);
    let a = lhs.data;
    let full_rows = m - m % R;
    let tail_rows = m - full_rows;
    // The last rows of `lhs`, column by column, padded to R: `a_tail[p·R + r]`.
    let a_tail: Vec<f64> = (0..inner)
        .flat_map(|p| (0..R).map(move |r| (p, r)))
        .map(|(p, r)| {
            if r < tail_rows {
                a[p * m + full_rows + r]
            } else {
                0.0
            }
        })
        .collect();
    // The tile's columns of `rhs`, row by row: `b[p·C + c]` (zero past the last).
    let mut b = vec![0.0; inner * C];
    for j0 in (0..n).step_by(C) {
        let cols = (n - j0).min(C);
        for p in 0..inner {
            for c in 0..C {
                b[p * C + c] = if c < cols { rhs.at(p, j0 + c) } else { 0.0 };
            }
        }
        let place = Place { m, j0, cols };
        for i0 in (0..full_rows).step_by(R) {
            tile::<R, C>(dst, place, i0, R, |p| &a[p * m + i0..][..R], &b);
        }
        if tail_rows > 0 {
            tile::<R, C>(
                dst,
                place,
                full_rows,
                tail_rows,
                |p| &a_tail[p * R..][..R],
                &b,
            );
        }
    }
}

/// Where a column block of tiles goes in the `m`-row destination: from column `j0`, its
/// `cols` columns (at most C).
#[derive(Clone, Copy)]
struct Place {
    m: usize,
    j0: usize,
    cols: usize,
}

/// One tile: `rows` destination rows from `i0` (at most R), `a_column(p)` the R values
/// of `lhs`'s column p on them, `b` the block's rows of `rhs`.
#[inline(always)]
fn tile<'a, const R: usize, const C: usize>(
    dst: &mut [f64],
    place: Place,
    i0: usize,
    rows: usize,
    a_column: impl Fn(usize) -> &'a [f64],
    b: &[f64],
) {
    let Place { m, j0, cols } = place;
    let mut tile = [[0.0; R]; C];
    for (c, column) in tile.iter_mut().enumerate().take(cols) {
        column[..rows].copy_from_slice(&dst[(j0 + c) * m + i0..][..rows]);
    }
    for (p, b_row) in b.chunks_exact(C).enumerate() {
        let a: &[f64; R] = a_column(p).try_into().expect("a tile's rows");
        for (column, &b) in tile.iter_mut().zip(b_row) {
            for (t, &a) in column.iter_mut().zip(a) {
                *t += a * b;
            }
        }
    }
    for (c, column) in tile.iter().enumerate().take(cols) {
        dst[(j0 + c) * m + i0..][..rows].copy_from_slice(&column[..rows]);
    }
}

/// `Σ xᵢ yᵢ` in a fixed order: eight partial sums (the terms i ≡ l mod 8 in ascending
/// order into sum l), combined pairwise, then the last `len mod 8` terms in ascending
/// order. Eight independent chains keep the additions' latency hidden and the compiler
/// vectorises them; the order is the same whatever the vector width.
#[inline(always)]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len());
    let mut partial = [0.0; 8];
    let (x_body, x_tail) = x.split_at(x.len() - x.len() % 8);
    let (y_body, y_tail) = y.split_at(x_body.len());
    for (x, y) in x_body.chunks_exact(8).zip(y_body.chunks_exact(8)) {
        for l in 0..8 {
            partial[l] += x[l] * y[l];
        }
    }
    let [p0, p1, p2, p3, p4, p5, p6, p7] = partial;
    let mut sum = ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7));
    for (x, y) in x_tail.iter().zip(y_tail) {
        sum += x * y;
    }
    sum
}

/// `y ← y + a·x`.
#[inline(always)]
fn add_scaled(y: &mut [f64], a: f64, x: &[f64]) {
    y.iter_mut().zip(x).for_each(|(y, x)| *y += a * x);
}

/// The eigendecomposition of the symmetric `n×n` matrix `a` (its lower half is read):
/// eigenvalues in nondecreasing order and the unit eigenvectors as the columns of a
/// column-major matrix. `None` if `a` holds a non-finite value or the iteration does not
/// converge.
///
/// Householder's reduction to tridiagonal form, then the implicit QL iteration on it
/// (EISPACK's `tred2` and `tql2`: Martin, Reinsch & Wilkinson 1968; Bowdler, Martin,
/// Reinsch & Wilkinson 1968, Handbook for Automatic Computation II.2 and II.3), as
/// Hansen's C CMA-ES decomposes its covariance.
pub fn symmetric_eigen(a: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    assert_eq!(a.len(), n * n, "an {n}×{n} matrix");
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    if n == 0 {
        return Some((Vec::new(), Vec::new()));
    }
    // v[j·n + k] is element (k, j); the lower half is copied into the upper one.
    let mut v = a.to_vec();
    for j in 0..n {
        for k in j + 1..n {
            v[k * n + j] = v[j * n + k];
        }
    }
    let mut d = vec![0.0; n];
    decompose_on(Isa::widest(), &mut v, &mut d, n)?;
    // Nondecreasing eigenvalues, their vectors with them (a stable order for ties).
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| d[x].total_cmp(&d[y]));
    let values = order.iter().map(|&j| d[j]).collect();
    let vectors = order
        .iter()
        .flat_map(|&j| v[j * n..(j + 1) * n].iter().copied())
        .collect();
    Some((values, vectors))
}

/// The eigenvalues of the symmetric matrix in `v` (column-major, both halves) into `d`
/// and its eigenvectors into `v`'s columns, in no order, on the instruction set `isa`
/// (which the processor must have; every one gives the same bits).
fn decompose_on(isa: Isa, v: &mut [f64], d: &mut [f64], n: usize) -> Option<()> {
    isa.run(Decompose { v, d, n })
}

/// [`tridiagonalise`] then [`ql_iterate`], as a [`Kernel`] compiled for each instruction
/// set.
struct Decompose<'a> {
    v: &'a mut [f64],
    d: &'a mut [f64],
    n: usize,
}

impl Kernel for Decompose<'_> {
    type Output = Option<()>;

    #[inline(always)]
    fn run<S: Simd>(self, _: S) -> Option<()> {
        let mut e = tridiagonalise(self.v, self.d, self.n);
        ql_iterate(self.d, &mut e, self.v, self.n)
    }
}

/// `tred2`: reduces the symmetric matrix in `v` (column-major, both halves) to the
/// tridiagonal `T = Qᵀ A Q`, leaving Q in `v` and T's diagonal in `d`; returns its
/// subdiagonal (`e[i]` is T's element (i, i−1); `e[0] = 0`).
#[inline(always)]
fn tridiagonalise(v: &mut [f64], d: &mut [f64], n: usize) -> Vec<f64> {
    let at = |k: usize, j: usize| j * n + k;
    for (j, d) in d.iter_mut().enumerate() {
        *d = v[at(n - 1, j)];
    }
    let mut e = vec![0.0; n];
    for i in (1..n).rev() {
        // The Householder reflection that zeroes row i left of its subdiagonal, scaled
        // against under- and overflow.
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = v[at(i - 1, j)];
                v[at(i, j)] = 0.0;
                v[at(j, i)] = 0.0;
            }
        } else {
            for x in &mut d[..i] {
                *x /= scale;
                h += *x * *x;
            }
            let f = d[i - 1];
            let g = if f > 0.0 { -h.sqrt() } else { h.sqrt() };
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            e[..i].fill(0.0);
            // The similarity transformation of the remaining columns.
            for j in 0..i {
                let f = d[j];
                v[at(j, i)] = f;
                let below = &v[at(j + 1, j)..at(i, j)];
                e[j] += v[at(j, j)] * f + dot(below, &d[j + 1..i]);
                add_scaled(&mut e[j + 1..i], f, below);
            }
            e[..i].iter_mut().for_each(|x| *x /= h);
            let hh = dot(&e[..i], &d[..i]) / (h + h);
            add_scaled(&mut e[..i], -hh, &d[..i]);
            for j in 0..i {
                let (f, g) = (d[j], e[j]);
                let column = &mut v[at(j, j)..at(i, j)];
                for ((x, e), d) in column.iter_mut().zip(&e[j..i]).zip(&d[j..i]) {
                    *x -= f * e + g * d;
                }
                d[j] = v[at(i - 1, j)];
                v[at(i, j)] = 0.0;
            }
        }
        d[i] = h;
    }
    // Accumulate the reflections into Q.
    for i in 0..n - 1 {
        v[at(n - 1, i)] = v[at(i, i)];
        v[at(i, i)] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = v[at(k, i + 1)] / h;
            }
            let (left, right) = v.split_at_mut(at(0, i + 1));
            let next = &right[..=i];
            for column in left.chunks_exact_mut(n) {
                let g = dot(next, &column[..=i]);
                add_scaled(&mut column[..=i], -g, &d[..=i]);
            }
        }
        for k in 0..=i {
            v[at(k, i + 1)] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = v[at(n - 1, j)];
        v[at(n - 1, j)] = 0.0;
    }
    v[at(n - 1, n - 1)] = 1.0;
    e[0] = 0.0;
    e
}

/// `tql2`: the eigenvalues of the tridiagonal matrix (diagonal `d`, subdiagonal `e` as
/// [`tridiagonalise`] leaves them) into `d`, by the QL iteration with implicit shifts,
/// its rotations applied to the columns of `v`. `None` if an eigenvalue takes more than
/// 30 iterations (EISPACK's limit), which finite input does not reach in practice.
#[inline(always)]
fn ql_iterate(d: &mut [f64], e: &mut [f64], v: &mut [f64], n: usize) -> Option<()> {
    e.copy_within(1.., 0);
    e[n - 1] = 0.0;
    let mut shift = 0.0;
    let mut norm: f64 = 0.0;
    let mut rotations = Vec::with_capacity(n);
    for l in 0..n {
        norm = norm.max(d[l].abs() + e[l].abs());
        // The first negligible subdiagonal element at or after l (e[n−1] = 0 is one).
        let m = (l..n)
            .find(|&m| e[m].abs() <= f64::EPSILON * norm)
            .unwrap_or(n - 1);
        let mut iterations = 0;
        while m > l && e[l].abs() > f64::EPSILON * norm {
            iterations += 1;
            if iterations > 30 {
                return None;
            }
            // The implicit shift, from the leading 2×2 block.
            let g = d[l];
            let p = (d[l + 1] - g) / (2.0 * e[l]);
            let r = libm::hypot(p, 1.0).copysign(p);
            d[l] = e[l] / (p + r);
            d[l + 1] = e[l] * (p + r);
            let dl1 = d[l + 1];
            let h = g - d[l];
            d[l + 2..].iter_mut().for_each(|x| *x -= h);
            shift += h;
            // The QL sweep from m up to l; its plane rotations, in order, then applied to
            // v's columns.
            let mut p = d[m];
            let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
            let el1 = e[l + 1];
            let (mut s, mut s2) = (0.0, 0.0);
            for i in (l..m).rev() {
                c3 = c2;
                c2 = c;
                s2 = s;
                let g = c * e[i];
                let h = c * p;
                let r = libm::hypot(p, e[i]);
                e[i + 1] = s * r;
                s = e[i] / r;
                c = p / r;
                p = c * d[i] - s * g;
                d[i + 1] = h + s * (c * g + s * d[i]);
                rotations.push((i, c, s));
            }
            rotate_columns(v, n, &rotations);
            rotations.clear();
            let p = -s * s2 * c3 * el1 * e[l] / dl1;
            e[l] = s * p;
            d[l] = c * p;
        }
        d[l] += shift;
        e[l] = 0.0;
    }
    Some(())
}

/// Applies the plane rotations `(i, c, s)` of one QL sweep, in order (i descending by
/// one from the first), to the columns i and i + 1 of the column-major `v`
/// (`x_i ← c x_i − s x_{i+1}`, `x_{i+1} ← s x_i + c x_{i+1}`). Each row meets the same
/// rotations in the same order as when they are applied one at a time to whole columns,
/// so the bits are the same; but a block of rows goes through the whole sweep at once,
/// the column that two consecutive rotations share held in registers.
#[inline(always)]
fn rotate_columns(v: &mut [f64], n: usize, rotations: &[(usize, f64, f64)]) {
    const ROWS: usize = 32;
    debug_assert!(rotations.windows(2).all(|w| w[1].0 + 1 == w[0].0));
    let full_rows = n - n % ROWS;
    for r0 in (0..full_rows).step_by(ROWS) {
        sweep_rows::<ROWS>(v, n, r0, rotations);
    }
    for r in full_rows..n {
        sweep_rows::<1>(v, n, r, rotations);
    }
}

/// [`rotate_columns`] on the `R` rows from `r0`.
#[inline(always)]
fn sweep_rows<const R: usize>(v: &mut [f64], n: usize, r0: usize, rotations: &[(usize, f64, f64)]) {
    let Some(&(first, _, _)) = rotations.first() else {
        return;
    };
    // `carry` is the shared column: x_{i+1} before rotation i, x_i after it.
    let mut carry: [f64; R] = v[(first + 1) * n + r0..][..R].try_into().expect("R rows");
    for &(i, c, s) in rotations {
        let (left, right) = v.split_at_mut((i + 1) * n);
        let x: &[f64; R] = left[i * n + r0..][..R].try_into().expect("R rows");
        let next: &mut [f64; R] = (&mut right[r0..r0 + R]).try_into().expect("R rows");
        for r in 0..R {
            let h = carry[r];
            next[r] = s * x[r] + c * h;
            carry[r] = c * x[r] - s * h;
        }
    }
    let last = rotations[rotations.len() - 1].0;
    v[last * n + r0..][..R].copy_from_slice(&carry);
}

/// `expm(a)` of the symmetric `n×n` matrix `a`, by its eigendecomposition
/// `U diag(exp λ) Uᵀ`; `None` if the decomposition fails ([`symmetric_eigen`]).
pub fn symmetric_expm(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let (values, vectors) = symmetric_eigen(a, n)?;
    let mut scaled = vectors.clone();
    for (j, value) in values.iter().enumerate() {
        let e = libm::exp(*value);
        scaled[j * n..(j + 1) * n].iter_mut().for_each(|v| *v *= e);
    }
    Some(product(
        View::new(&scaled, n, n),
        View::new(&vectors, n, n).t(),
    ))
}

/// The thin QR decomposition of the `m×n` matrix `a` by Householder reflections: Q
/// (`m×s`, orthonormal columns) and R (`s×n`, upper trapezoidal), s = min(m, n), both
/// column-major.
pub(crate) fn thin_qr(a: View<'_>) -> (Vec<f64>, Vec<f64>) {
    let (m, n) = (a.rows, a.cols);
    let size = m.min(n);
    let mut r: Vec<f64> = (0..n)
        .flat_map(|j| (0..m).map(move |i| a.at(i, j)))
        .collect();
    // The reflections H_j = I − β_j v_j v_jᵀ acting on rows j..m.
    let mut reflections: Vec<(Vec<f64>, f64)> = Vec::with_capacity(size);
    for j in 0..size {
        let mut v = r[j * m + j..(j + 1) * m].to_vec();
        let norm = dot(&v, &v).sqrt();
        // v = x − α e₁ with α = −sign(x₁)‖x‖, so that nothing cancels.
        v[0] += norm.copysign(v[0]);
        let length = dot(&v, &v);
        let beta = if length == 0.0 { 0.0 } else { 2.0 / length };
        for column in r[j * m..].chunks_exact_mut(m) {
            reflect(&mut column[j..], &v, beta);
        }
        reflections.push((v, beta));
    }
    // Q = H_0 H_1 ⋯ H_{s−1} [I; 0], accumulated from the last reflection back.
    let mut q = vec![0.0; m * size];
    for j in 0..size {
        q[j * m + j] = 1.0;
    }
    for (j, (v, beta)) in reflections.iter().enumerate().rev() {
        for column in q[j * m..].chunks_exact_mut(m) {
            reflect(&mut column[j..], v, *beta);
        }
    }
    let upper = (0..n)
        .flat_map(|j| (0..size).map(move |i| (i, j)))
        .map(|(i, j)| if i <= j { r[j * m + i] } else { 0.0 })
        .collect();
    (q, upper)
}

/// `x ← (I − β v vᵀ) x`.
fn reflect(x: &mut [f64], v: &[f64], beta: f64) {
    add_scaled(x, -(beta * dot(x, v)), v);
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
    let (q, r) = thin_qr(View::new(s, n, k));
    let rank = n.min(k);
    let mut r_scaled = r.clone();
    for (column, m) in r_scaled.chunks_exact_mut(rank).zip(m) {
        column.iter_mut().for_each(|v| *v *= m);
    }
    let t = product(View::new(&r_scaled, rank, k), View::new(&r, rank, k).t());
    let mut e = symmetric_expm(&t, rank)?;
    for i in 0..rank {
        e[i * rank + i] -= 1.0;
    }
    let q = View::new(&q, n, rank);
    let bq = product(View::new(b, n, n), q);
    let w = product(View::new(&bq, n, rank), View::new(&e, rank, rank));
    let mut out = b.to_vec();
    add_product(&mut out, View::new(&w, n, rank), q.t());
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt as _;

    fn random(seed: u64, len: usize) -> Vec<f64> {
        let mut rng = crate::seed::stream(seed, "test", 0);
        (0..len).map(|_| rng.random_range(-2.0..2.0)).collect()
    }

    /// `lhs·rhs` by the plain triple loop, each element from 0 in ascending order.
    fn plain_product(lhs: View<'_>, rhs: View<'_>) -> Vec<f64> {
        let mut out = vec![0.0; lhs.rows * rhs.cols];
        for j in 0..rhs.cols {
            for i in 0..lhs.rows {
                for p in 0..lhs.cols {
                    out[j * lhs.rows + i] += lhs.at(i, p) * rhs.at(p, j);
                }
            }
        }
        out
    }

    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn every_instruction_set_gives_the_plain_loops_bits() {
        // Shapes with and without tails of rows and columns, plain and transposed right
        // factors, the optimizers' own among them (d = 165, λ = 19).
        let shapes = [
            (165, 165, 19),
            (165, 19, 165),
            (17, 5, 3),
            (8, 1, 4),
            (1, 7, 1),
        ];
        for (m, inner, n) in shapes {
            let a = random(1, m * inner);
            let b = random(2, inner * n);
            let bt = random(3, n * inner);
            let start = random(4, m * n);
            let lhs = View::new(&a, m, inner);
            for rhs in [View::new(&b, inner, n), View::new(&bt, n, inner).t()] {
                let want = plain_product(lhs, rhs);
                let mut want_added = start.clone();
                for (w, p) in want_added.iter_mut().zip(&want) {
                    *w += p;
                }
                for isa in Isa::available() {
                    let mut got = vec![0.0; m * n];
                    add_product_on(isa, &mut got, lhs, rhs);
                    assert_eq!(bits(&got), bits(&want), "{} {m}×{inner}×{n}", isa.name());
                    // Accumulating onto a matrix adds each product in place, in order.
                    let mut added = start.clone();
                    add_product_on(isa, &mut added, lhs, rhs);
                    let mut in_place = start.clone();
                    for j in 0..n {
                        for i in 0..m {
                            for p in 0..inner {
                                in_place[j * m + i] += lhs.at(i, p) * rhs.at(p, j);
                            }
                        }
                    }
                    assert_eq!(bits(&added), bits(&in_place), "{}", isa.name());
                    assert!(
                        added
                            .iter()
                            .zip(&want_added)
                            .all(|(x, y)| (x - y).abs() < 1e-12)
                    );
                }
            }
        }
    }

    #[test]
    fn thin_qr_factors_with_orthonormal_columns() {
        for (m, n) in [(165, 19), (19, 19), (10, 19), (1, 4), (40, 3)] {
            let a = random(5, m * n);
            let (q, r) = thin_qr(View::new(&a, m, n));
            let s = m.min(n);
            let qt: Vec<f64> = (0..m)
                .flat_map(|j| (0..s).map(move |i| (i, j)))
                .map(|(i, j)| q[i * m + j])
                .collect();
            let qtq = product(View::new(&qt, s, m), View::new(&q, m, s));
            for (k, x) in qtq.iter().enumerate() {
                let want = if k % s == k / s { 1.0 } else { 0.0 };
                assert!((x - want).abs() < 1e-13, "QᵀQ {m}×{n}");
            }
            for j in 0..n {
                for i in j + 1..s {
                    assert_eq!(r[j * s + i], 0.0, "R is upper");
                }
            }
            let qr = product(View::new(&q, m, s), View::new(&r, s, n));
            assert!(
                qr.iter().zip(&a).all(|(x, y)| (x - y).abs() < 1e-13),
                "QR = A {m}×{n}"
            );
        }
        // A zero column needs no reflection.
        let (q, r) = thin_qr(View::new(&[0.0, 0.0, 1.0, 2.0], 2, 2));
        assert_eq!((q[0], q[1]), (1.0, 0.0));
        assert_eq!(r[0], 0.0);
    }

    #[test]
    fn expm_of_a_diagonal_and_a_rotation_generator() {
        let n = 2;
        let e = symmetric_expm(&[1.0, 0.0, 0.0, -2.0], n).unwrap();
        for (got, want) in e.iter().zip([libm::exp(1.0), 0.0, 0.0, libm::exp(-2.0)]) {
            assert!((got - want).abs() < 1e-12);
        }
        // expm([[0, t], [t, 0]]) = [[cosh t, sinh t], [sinh t, cosh t]]
        let t: f64 = 0.7;
        let e = symmetric_expm(&[0.0, t, t, 0.0], n).unwrap();
        let (cosh, sinh) = (libm::cosh(t), libm::sinh(t));
        for (got, want) in e.iter().zip([cosh, sinh, sinh, cosh]) {
            assert!((got - want).abs() < 1e-12);
        }
        assert!(symmetric_expm(&[f64::NAN, 0.0, 0.0, 1.0], n).is_none());
    }

    #[test]
    fn low_rank_expm_matches_the_full_one() {
        for (n, k) in [(6, 3), (5, 5), (3, 7)] {
            let b = random(6, n * n);
            let s = random(7, n * k);
            let m: Vec<f64> = random(8, k).iter().map(|v| v / 4.0).collect();
            // S diag(m) Sᵀ in full, then B·expm of it.
            let mut x = vec![0.0; n * n];
            for j in 0..n {
                for i in 0..n {
                    x[j * n + i] = (0..k).map(|c| s[c * n + i] * m[c] * s[c * n + j]).sum();
                }
            }
            let e = symmetric_expm(&x, n).unwrap();
            let full = product(View::new(&b, n, n), View::new(&e, n, n));
            let low = times_expm_low_rank(&b, n, &s, k, &m).unwrap();
            for (a, b) in full.iter().zip(&low) {
                assert!((a - b).abs() < 1e-12, "n={n} k={k}: {a} vs {b}");
            }
        }
    }

    /// Checks that `vectors` are orthonormal, reconstruct `a` with `values`, and that the
    /// values do not decrease.
    fn check_decomposition(a: &[f64], n: usize, values: &[f64], vectors: &[f64], tolerance: f64) {
        assert!(values.windows(2).all(|w| w[0] <= w[1]), "{values:?}");
        for i in 0..n {
            for j in 0..n {
                let sum: f64 = (0..n)
                    .map(|k| vectors[k * n + i] * values[k] * vectors[k * n + j])
                    .sum();
                assert!(
                    (sum - a[j * n + i]).abs() < tolerance,
                    "U Λ Uᵀ = A at ({i}, {j})"
                );
                let dot: f64 = (0..n)
                    .map(|k| vectors[i * n + k] * vectors[j * n + k])
                    .sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < tolerance, "UᵀU = I at ({i}, {j})");
            }
        }
    }

    #[test]
    fn eigenvectors_reconstruct_the_matrix() {
        let n = 3;
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let (values, vectors) = symmetric_eigen(&a, n).unwrap();
        check_decomposition(&a, n, &values, &vectors, 1e-12);
        // A random symmetric matrix of the optimizers' size, and one of rank 2.
        for n in [1, 2, 19, 165] {
            let x = random(9, n * n);
            let a: Vec<f64> = (0..n * n).map(|k| x[k] + x[(k % n) * n + k / n]).collect();
            let (values, vectors) = symmetric_eigen(&a, n).unwrap();
            check_decomposition(&a, n, &values, &vectors, 1e-11);
        }
        let u = random(10, 10);
        let a: Vec<f64> = (0..25)
            .map(|k| u[k % 5] * u[k / 5] - u[5 + k % 5] * u[5 + k / 5])
            .collect();
        let (values, vectors) = symmetric_eigen(&a, 5).unwrap();
        check_decomposition(&a, 5, &values, &vectors, 1e-12);
        assert!(values[1..4].iter().all(|v| v.abs() < 1e-12), "{values:?}");
    }

    #[test]
    fn every_instruction_set_decomposes_to_the_same_bits() {
        for n in [1, 7, 19, 165] {
            let x = random(11, n * n);
            let a: Vec<f64> = (0..n * n).map(|k| x[k] + x[(k % n) * n + k / n]).collect();
            let runs: Vec<(Vec<u64>, Vec<u64>)> = Isa::available()
                .into_iter()
                .map(|isa| {
                    let (mut v, mut d) = (a.clone(), vec![0.0; n]);
                    decompose_on(isa, &mut v, &mut d, n).unwrap();
                    (bits(&d), bits(&v))
                })
                .collect();
            assert!(runs.windows(2).all(|w| w[0] == w[1]), "n = {n}");
        }
    }

    #[test]
    fn a_sweep_of_rotations_is_the_rotations_one_at_a_time() {
        // Whole blocks of rows and a tail (n = 70), a sweep over part of the columns.
        let n = 70;
        let start = random(12, n * n);
        let angles = random(13, 40);
        let rotations: Vec<(usize, f64, f64)> = (0..40)
            .map(|k| (55 - k, libm::cos(angles[k]), libm::sin(angles[k])))
            .collect();
        let mut swept = start.clone();
        rotate_columns(&mut swept, n, &rotations);
        let mut one_at_a_time = start;
        for &(i, c, s) in &rotations {
            for k in 0..n {
                let (x, y) = (one_at_a_time[i * n + k], one_at_a_time[(i + 1) * n + k]);
                one_at_a_time[(i + 1) * n + k] = s * x + c * y;
                one_at_a_time[i * n + k] = c * x - s * y;
            }
        }
        assert_eq!(bits(&swept), bits(&one_at_a_time));
    }

    #[test]
    fn eigenvalues_of_known_matrices() {
        // Diagonal (out of order), the zero matrix, repeated eigenvalues.
        let (values, vectors) =
            symmetric_eigen(&[3.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 2.0], 3).unwrap();
        assert_eq!(values, [-1.0, 2.0, 3.0]);
        assert_eq!(
            vectors[0..3].iter().map(|v| v.abs()).collect::<Vec<_>>(),
            [0.0, 1.0, 0.0]
        );
        assert_eq!(symmetric_eigen(&[0.0; 4], 2).unwrap().0, [0.0, 0.0]);
        let (values, _) = symmetric_eigen(&identity(4), 4).unwrap();
        assert_eq!(values, [1.0; 4]);
        // [[2, 1], [1, 2]]: 1 and 3.
        let (values, vectors) = symmetric_eigen(&[2.0, 1.0, 1.0, 2.0], 2).unwrap();
        assert!((values[0] - 1.0).abs() < 1e-15 && (values[1] - 3.0).abs() < 1e-15);
        check_decomposition(&[2.0, 1.0, 1.0, 2.0], 2, &values, &vectors, 1e-15);
        assert!(symmetric_eigen(&[1.0, f64::INFINITY, f64::INFINITY, 1.0], 2).is_none());
        assert_eq!(symmetric_eigen(&[], 0), Some((vec![], vec![])));
    }
}
