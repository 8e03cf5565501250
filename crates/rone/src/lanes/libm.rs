//! Lane-wise ports of the `libm` crate's (0.2, a port of FreeBSD's msun through musl)
//! `sincos`, `tanh` (with the `expm1` it calls) and `exp`: the same operations in the
//! same order, with each branch turned into a selection among lanes, so that every lane
//! gives exactly the bits `libm` gives (tested against it over 10⁷ inputs each and the
//! edges).
//!
//! libm's branches test the high 32 bits of |x| against constants; for a non-negative
//! double, comparing the bits as integers orders them as comparing the values does, so
//! each test is a comparison of |x| with the double whose high word is that constant
//! (`high_word_below` and the like); NaN, whose bits exceed every such constant, is
//! above it, as in libm.
//!
//! `sincos` computes its kernel only for |x| ≲ π/4, the range where libm needs no
//! argument reduction and the only range a balancing pole reaches; lanes outside it
//! (and NaN and ±∞) are handed to `libm::sincos` one by one.
//!
//! The polynomial coefficients are libm's decimal literals digit for digit (more digits
//! than an `f64` holds), so that they can be checked against its source at a glance.
#![allow(clippy::excessive_precision)]

use super::{LaneOps, Lanes, Mask, Pair, Simd};

/// Lanes of `abs` (a non-negative value or NaN) whose high word is at most `word`.
#[inline(always)]
fn high_word_at_most<S: LaneOps>(abs: Lanes<S>, word: u32) -> Mask<S> {
    abs.lt(f64::from_bits((u64::from(word) + 1) << 32))
}

/// Lanes of `abs` (a non-negative value or NaN) whose high word is below `word`.
#[inline(always)]
fn high_word_below<S: LaneOps>(abs: Lanes<S>, word: u32) -> Mask<S> {
    abs.lt(f64::from_bits(u64::from(word) << 32))
}

/// Lanes of `abs` (a non-negative value or NaN) whose high word is above `word`.
#[inline(always)]
fn high_word_above<S: LaneOps>(abs: Lanes<S>, word: u32) -> Mask<S> {
    abs.not_lt(f64::from_bits((u64::from(word) + 1) << 32))
}

/// Lanes of `abs` (a non-negative value or NaN) whose high word is at least `word`.
#[inline(always)]
fn high_word_at_least<S: LaneOps>(abs: Lanes<S>, word: u32) -> Mask<S> {
    abs.not_lt(f64::from_bits(u64::from(word) << 32))
}

// libm's k_sin.rs.
const S1: f64 = -1.66666666666666324348e-01;
const S2: f64 = 8.33333333332248946124e-03;
const S3: f64 = -1.98412698298579493134e-04;
const S4: f64 = 2.75573137070700676789e-06;
const S5: f64 = -2.50507602534068634195e-08;
const S6: f64 = 1.58969099521155010221e-10;
// libm's k_cos.rs.
const C1: f64 = 4.16666666666666019037e-02;
const C2: f64 = -1.38888888888741095749e-03;
const C3: f64 = 2.48015872894767294178e-05;
const C4: f64 = -2.75573143513906633035e-07;
const C5: f64 = 2.08757232129817482790e-09;
const C6: f64 = -1.13596475577881948265e-11;

/// `(sin x, cos x)` of every lane, as `libm::sincos`.
#[inline(always)]
pub fn sincos<S: Simd>(x: Lanes<S>) -> (Lanes<S>, Lanes<S>) {
    let (sin, cos, unreduced) = sincos_unreduced(x);
    reduced_by_libm(x, unreduced, sin, cos)
}

/// [`sincos`] of the two lanes of a [`Pair`], computed together.
#[inline(always)]
pub fn sincos_pair<S: Simd>(x: Lanes<Pair<S>>) -> (Lanes<Pair<S>>, Lanes<Pair<S>>) {
    let (sin, cos, unreduced) = sincos_unreduced(x);
    let ((x0, x1), (sin0, sin1), (cos0, cos1)) = (x.split(), sin.split(), cos.split());
    let (unreduced0, unreduced1) = unreduced.split();
    let (sin0, cos0) = reduced_by_libm(x0, unreduced0, sin0, cos0);
    let (sin1, cos1) = reduced_by_libm(x1, unreduced1, sin1, cos1);
    (sin0.join(sin1), cos0.join(cos1))
}

/// libm's `sincos` of every lane where it needs no argument reduction, |x| ≲ π/4, and
/// those lanes; the others get unspecified values.
#[inline(always)]
fn sincos_unreduced<S: LaneOps>(x: Lanes<S>) -> (Lanes<S>, Lanes<S>, Mask<S>) {
    let ax = x.abs();
    // libm: |x| ~< π/4 needs no reduction; below 2^-27·√2, (x, 1).
    let unreduced = high_word_at_most(ax, 0x3fe921fb);
    let tiny = high_word_below(ax, 0x3e46a09e);
    // k_sin(x, 0, 0) and k_cos(x, 0), which compute z and w alike.
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    let sin = x + v * (S1 + z * r);
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    // libm's `z·r − x·y` with y = 0: x·0 is ±0, and z·r, positive and normal for
    // 2^-27·√2 ≤ |x| ≤ π/4 (the tiny lanes take (x, 1) below), is left as it is by
    // subtracting a zero of either sign.
    let cos = w + (((1.0 - w) - hz) + z * r);
    (tiny.select(x, sin), tiny.select(1.0, cos), unreduced)
}

/// `sin` and `cos` with the lanes outside `unreduced` replaced by `libm::sincos` of
/// theirs, one by one (a pole beyond 45°, NaN, ±∞: rare).
#[inline(always)]
fn reduced_by_libm<S: Simd>(
    x: Lanes<S>,
    unreduced: Mask<S>,
    sin: Lanes<S>,
    cos: Lanes<S>,
) -> (Lanes<S>, Lanes<S>) {
    if unreduced.all() {
        return (sin, cos);
    }
    let (mut sines, mut cosines) = (sin.to_array(), cos.to_array());
    for (lane, &x) in x.to_array().as_ref().iter().enumerate() {
        if !unreduced.test(lane) {
            (sines.as_mut()[lane], cosines.as_mut()[lane]) = ::libm::sincos(x);
        }
    }
    let simd = x.simd();
    (
        Lanes::from_array(simd, sines),
        Lanes::from_array(simd, cosines),
    )
}

// libm's expm1.rs.
const LN2_HI: f64 = 6.93147180369123816490e-01;
const LN2_LO: f64 = 1.90821492927058770002e-10;
/// libm writes it 1.44269504088896338700e+00: the same double.
const INVLN2: f64 = std::f64::consts::LOG2_E;
const Q1: f64 = -3.33333333333331316428e-02;
const Q2: f64 = 1.58730158725481460165e-03;
const Q3: f64 = -7.93650757867487942473e-05;
const Q4: f64 = 4.00821782732936239552e-06;
const Q5: f64 = -2.01099218183624371326e-07;

/// libm's `expm1` of the arguments libm's `tanh` passes it, in every lane: `2x` where
/// `positive`, else `−2x`, with x = |tanh's argument|, and only where tanh uses the
/// result (x ≤ 20; `−2x` only for x ≤ log(5/3)/2 ≈ 0.2554); other lanes get an
/// unspecified value.
///
/// On these arguments libm's special cases (NaN, ±∞, below −56·ln2, overflow) never
/// occur, nor does k = 1024 or, for k = 1, a reduced argument below −0.25 (2x >
/// 0.5108 leaves it above −0.183); k is 0 (|arg| ≤ 0.5·ln2), ±1 (below 1.5·ln2, −1 only
/// for −2x) or trunc(arg/ln2 + 0.5) from 2 to 58. libm computes `hi = x ∓ LN2_HI`,
/// `lo = ±LN2_LO` for k = ±1 and `hi = x − k·LN2_HI`, `lo = k·LN2_LO` otherwise: the
/// same numbers, so one formula serves every k, and k = 0 leaves x as it is.
#[inline(always)]
fn expm1_of_doubled<S: LaneOps>(x: Lanes<S>, positive: Mask<S>) -> Lanes<S> {
    let doubled = x + x;
    let arg = positive.select(doubled, -doubled);
    // |arg| = 2x: libm's branches on |arg|'s high word.
    let reduced = high_word_above(doubled, 0x3fd62e42);
    let near = high_word_below(doubled, 0x3ff0a2b2);
    let tiny = high_word_below(doubled, 0x3c900000);
    let rounded = (INVLN2 * arg + 0.5).trunc();
    let k = reduced.select(near.select(positive.select(1.0, -1.0), rounded), 0.0);
    let hi = arg - k * LN2_HI;
    let lo = k * LN2_LO;
    // libm's x from here on: the reduced argument.
    let x = hi - lo;
    let c = (hi - x) - lo;

    let hfx = 0.5 * x;
    let hxs = x * hfx;
    let r1 = 1.0 + hxs * (Q1 + hxs * (Q2 + hxs * (Q3 + hxs * (Q4 + hxs * Q5))));
    let t = 3.0 - r1 * hfx;
    let e = hxs * ((r1 - t) / (6.0 - x * t));
    let k_zero = x - (x * e - hxs);
    let e = x * (e - c) - c;
    let e = e - hxs;
    let x_minus_e = x - e;
    let k_minus_one = 0.5 * x_minus_e - 0.5;
    let k_one = 1.0 + 2.0 * x_minus_e;
    let twopk = k.pow2();
    let uf = (-k).pow2();
    let far = (x_minus_e + 1.0) * twopk - 1.0;
    let below_20 = (x_minus_e + (1.0 - uf)) * twopk;
    let from_20 = (x - (e + uf) + 1.0) * twopk;

    let from_2 = k.gt(56.0).select(far, k.lt(20.0).select(below_20, from_20));
    let reduced_result = near.select(positive.select(k_one, k_minus_one), from_2);
    reduced.select(reduced_result, tiny.select(arg, k_zero))
}

/// tanh of every lane, as `libm::tanh`. One `expm1` serves libm's three middle
/// branches (of 2|x| above log(5/3)/2, of −2|x| below it), and one division serves
/// all four branches that divide: each lane divides the numerator and denominator its
/// branch divides, chosen first (division is the slowest lane operation).
#[inline(always)]
pub fn tanh<S: LaneOps>(x: Lanes<S>) -> Lanes<S> {
    let negative = x.is_sign_negative();
    let x = x.abs();
    let beyond_20 = high_word_above(x, 0x40340000);
    let above_log3_half = high_word_above(x, 0x3fe193ea);
    let above_log5_3_half = high_word_above(x, 0x3fd058ae);
    let normal = high_word_at_least(x, 0x00100000);
    let e = expm1_of_doubled(x, above_log5_3_half);
    // |x| > 20 or NaN: 1 − 0/x; above log(3)/2: 1 − 2/(e+2); above log(5/3)/2:
    // e/(e+2); normal: −e/(e+2); subnormal: x.
    let numerator = beyond_20.select(
        0.0,
        above_log3_half.select(2.0, above_log5_3_half.select(e, -e)),
    );
    let quotient = numerator / beyond_20.select(x, e + 2.0);
    let t = above_log3_half.select(1.0 - quotient, quotient);
    let t = normal.select(t, x);
    negative.select(-t, t)
}

// libm's exp.rs (its LN2HI, LN2LO and INVLN2 are expm1's LN2_HI, LN2_LO and INVLN2).
const P1: f64 = 1.66666666666666019037e-01;
const P2: f64 = -2.77777777770155933842e-03;
const P3: f64 = 6.61375632143793436117e-05;
const P4: f64 = -1.65339022054652515390e-06;
const P5: f64 = 4.13813679705723846039e-08;

/// e^x of every lane, as `libm::exp`.
///
/// libm's k is trunc(x/ln2 ± 0.5) for |x| ≥ 1.5·ln2, ±1 below it and 0 at or below
/// 0.5·ln2, and as in the port of `expm1` above, one formula for `hi` and `lo` serves
/// every k. Its `scalbn(y, k)` is y·2^k rounded once (its pre-scalings by powers of two
/// are exact), here y·2^h·2^(k−h) with h = trunc(k/2): both powers are normal for the k
/// from −1075 to 1024 that occur, and the first product is exact; k = 0 leaves y as it
/// is. Lanes of |x| at or
/// below 2^-28 are 1 + x; NaN stays NaN, above 709.78 is ∞ (libm's x·2^1023), below
/// −745.13 is 0.
#[inline(always)]
pub fn exp<S: LaneOps>(x: Lanes<S>) -> Lanes<S> {
    let negative = x.is_sign_negative();
    let ax = x.abs();
    let reduced = high_word_above(ax, 0x3fd62e42);
    let far = high_word_at_least(ax, 0x3ff0a2b2);
    let tiny = !high_word_above(ax, 0x3e300000);
    let rounded = (INVLN2 * x + negative.select(-0.5, 0.5)).trunc();
    let k = reduced.select(far.select(rounded, negative.select(-1.0, 1.0)), 0.0);
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    // libm's x from here on: the reduced argument.
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + (r * c / (2.0 - c) - lo + hi);
    let half = (0.5 * k).trunc();
    let scaled = y * half.pow2() * (k - half).pow2();
    let result = tiny.select(1.0 + x, scaled);
    let result = x.gt(709.782712893383973096).select(f64::INFINITY, result);
    let result = x.lt(-745.13321910194110842).select(0.0, result);
    x.is_nan().select(x, result)
}
