//! The lane-wise ports of libm's sincos, tanh and exp against `libm` itself, bit for bit, on
//! every instruction set this processor has, at each of its widths: 10⁷ inputs each over the range episodes
//! reach (pole angles within ±π/4 and beyond, network net inputs from 10⁻³⁰⁸ to 10³ of
//! either sign), and the edges (±0, subnormals, the branch thresholds and their
//! neighbours, ±π/4, huge values, NaN, ±∞).

use rone::lanes::{Isa, Kernel, Lanes, Simd, libm};
use rone::seed::stream;

/// Bits, with every NaN the same (IEEE 754 leaves a NaN's payload open).
fn bits(x: f64) -> u64 {
    if x.is_nan() {
        f64::NAN.to_bits()
    } else {
        x.to_bits()
    }
}

/// Which function a [`Compare`] checks.
#[derive(Clone, Copy, Debug)]
enum Function {
    Sin,
    Cos,
    Tanh,
    Exp,
}

/// Computes `function` of `inputs` lane-wise and returns the first input whose result
/// differs from libm's, with both results.
struct Compare<'a> {
    function: Function,
    inputs: &'a [f64],
}

impl Kernel for Compare<'_> {
    type Output = Option<(f64, f64, f64)>;

    #[inline(always)]
    fn run<S: Simd>(self, simd: S) -> Self::Output {
        for chunk in self.inputs.chunks(S::LANES) {
            let mut values = simd.array(0.0);
            values.as_mut()[..chunk.len()].copy_from_slice(chunk);
            let x = Lanes::from_array(simd, values);
            let got = match self.function {
                Function::Sin => libm::sincos(x).0,
                Function::Cos => libm::sincos(x).1,
                Function::Tanh => libm::tanh(x),
                Function::Exp => libm::exp(x),
            };
            for (&input, &got) in chunk.iter().zip(got.to_array().as_ref()) {
                let want = match self.function {
                    Function::Sin => ::libm::sincos(input).0,
                    Function::Cos => ::libm::sincos(input).1,
                    Function::Tanh => ::libm::tanh(input),
                    Function::Exp => ::libm::exp(input),
                };
                if bits(got) != bits(want) {
                    return Some((input, got, want));
                }
            }
        }
        None
    }
}

fn check(function: Function, inputs: &[f64]) {
    for isa in Isa::available() {
        for &width in isa.widths() {
            if let Some((x, got, want)) = isa.run_at(width, Compare { function, inputs }) {
                panic!(
                    "{function:?}({x:e} = {:#018x}) on {} {width:?}: {got:e}, libm {want:e}",
                    x.to_bits(),
                    isa.name()
                );
            }
        }
    }
}

/// `count` inputs uniform in ±`range`.
fn uniform(count: usize, range: f64, seed: u64) -> Vec<f64> {
    let mut rng = stream(seed, "lanes-test", 0);
    (0..count)
        .map(|_| rand::RngExt::random_range(&mut rng, -range..range))
        .collect()
}

/// `count` inputs of either sign with magnitudes spread evenly in log scale from
/// 10^`low` to 10^`high`.
fn log_spread(count: usize, low: f64, high: f64, seed: u64) -> Vec<f64> {
    let mut rng = stream(seed, "lanes-test", 1);
    (0..count)
        .map(|_| {
            let magnitude = ::libm::pow(10.0, rand::RngExt::random_range(&mut rng, low..high));
            if rand::RngExt::random(&mut rng) {
                magnitude
            } else {
                -magnitude
            }
        })
        .collect()
}

/// Every value whose high word is near one of `words` (libm's branch thresholds), with
/// low words 0, 1 and all ones, both signs.
fn around(words: &[u32]) -> Vec<f64> {
    let mut values = Vec::new();
    for &word in words {
        for w in word.saturating_sub(2)..=word.saturating_add(2) {
            for low in [0, 1, 0x8000_0000, u32::MAX] {
                let v = f64::from_bits(u64::from(w) << 32 | u64::from(low));
                values.extend([v, -v]);
            }
        }
    }
    values
}

fn edges() -> Vec<f64> {
    let mut values = vec![
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        f64::MIN_POSITIVE / 3.0,
        f64::from_bits(1),
        -f64::from_bits(1),
        std::f64::consts::FRAC_PI_4,
        -std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_4.next_up(),
        std::f64::consts::FRAC_PI_4.next_down(),
        0.628329,
        -0.628329,
        1e300,
        -1e300,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::NAN,
        20.0,
        -20.0,
        709.0,
    ];
    for k in -60..=60 {
        values.push(f64::from(k) * std::f64::consts::LN_2 / 2.0);
    }
    values
}

const MILLIONS: usize = 1_000_000;

#[test]
fn sin_and_cos_match_libm() {
    // libm's thresholds: π/4 (no reduction below), 2^-27·√2 (x, 1 below).
    let mut inputs = uniform(6 * MILLIONS, 0.8, 1);
    inputs.extend(uniform(2 * MILLIONS, 4.0, 2));
    inputs.extend(log_spread(2 * MILLIONS, -310.0, 3.0, 3));
    inputs.extend(around(&[0x3fe921fb, 0x3e46a09e, 0x7ff00000, 0x00100000]));
    inputs.extend(edges());
    check(Function::Sin, &inputs);
    check(Function::Cos, &inputs);
}

#[test]
fn tanh_matches_libm() {
    // libm's thresholds: 20, log(3)/2, log(5/3)/2, 2^-1022 for tanh; 56·ln2, 0.5·ln2,
    // 1.5·ln2 and 2^-54 for the expm1 of 2|x| it calls (halved here: tanh's x).
    let mut inputs = uniform(4 * MILLIONS, 3.0, 4);
    inputs.extend(uniform(2 * MILLIONS, 25.0, 5));
    inputs.extend(log_spread(4 * MILLIONS, -310.0, 3.0, 6));
    inputs.extend(around(&[
        0x40340000, 0x3fe193ea, 0x3fd058ae, 0x00100000, 0x4033687a, 0x3fc62e42, 0x3fe0a2b2,
        0x3c800000, 0x7ff00000,
    ]));
    inputs.extend(edges());
    check(Function::Tanh, &inputs);
}

#[test]
#[allow(clippy::excessive_precision)] // libm's thresholds digit for digit
fn exp_matches_libm() {
    // libm's thresholds: 0.5·ln2 and 1.5·ln2 (the reductions), 2^-28 (1 + x below),
    // 708.39 (the special cases above), 709.78 (overflow), −745.13 (0 below); the
    // results from 2^-1074 (k = −1075) to near the largest double (k = 1024).
    let mut inputs = uniform(4 * MILLIONS, 3.0, 7);
    inputs.extend(uniform(2 * MILLIONS, 800.0, 8));
    inputs.extend(log_spread(4 * MILLIONS, -310.0, 3.0, 9));
    inputs.extend(around(&[
        0x3fd62e42, 0x3ff0a2b2, 0x3e300000, 0x4086232b, 0x7ff00000,
    ]));
    for edge in [
        709.782712893383973096,
        -708.39641853226410622,
        -745.13321910194110842,
    ] {
        let bits = f64::to_bits(edge);
        inputs.extend((bits - 4..=bits + 4).map(f64::from_bits));
    }
    inputs.extend(edges());
    check(Function::Exp, &inputs);
}
