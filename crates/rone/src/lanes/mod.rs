//! Lanes: `f64` values computed together, one per episode, for lockstep episodes; and
//! the processor's vector instruction sets they run on.
//!
//! Every operation on [`Lanes`] is the scalar IEEE 754 operation applied to each lane on
//! its own, so a lane that goes through the same operations in the same order as scalar
//! code gives exactly the scalar code's bits (Rust never fuses `a*b+c` into one rounding
//! unless asked, and neither do the instructions used here). The operations come from a
//! [`Simd`] backend, one per instruction set ([`Isa`]): AVX-512 (16 lanes in two
//! registers of eight), AVX2 (8 lanes in two registers of four) and a portable one (8
//! lanes in a plain array, for any processor). Work written once over any backend ([`Kernel`]) is compiled for each and
//! run on the widest the processor has ([`Isa::widest`]); which one runs never changes a
//! bit, only the speed (tested on every backend the test machine has).
//!
//! The backends are written on `core::arch`'s intrinsics rather than a SIMD crate's types,
//! for reasons measured against the crates: `wide` picks its instructions when it is
//! compiled (one binary could not use AVX-512 where it exists and AVX2 elsewhere); the
//! compiler's auto-vectorisation of lane loops left most of the work in scalar or
//! half-width instructions (4× slower).
//!
//! [`libm`] holds lane-wise ports of the `libm` functions an episode calls.

pub mod libm;
mod portable;
#[cfg(target_arch = "x86_64")]
mod x86;

pub use portable::Portable;
#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512, Ymm, Zmm};

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The most lanes of any backend.
pub const MAX_LANES: usize = 16;

/// A mask as bits, lane i in bit i.
pub type Bits = u16;

/// The lane-wise operations of one instruction set. A value of a backend's type is the
/// proof that the processor has its instructions: only [`Isa::run`] makes one, after
/// checking.
pub trait LaneOps: Copy + Send + Sync + 'static {
    /// The lanes: several `f64` values.
    type F: Copy;
    /// A true or false per lane.
    type M: Copy;

    /// Every lane `x`.
    fn splat(self, x: f64) -> Self::F;
    /// `a + b` lane by lane.
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a − b` lane by lane.
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a · b` lane by lane.
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a / b` lane by lane.
    fn div(self, a: Self::F, b: Self::F) -> Self::F;
    /// `−a` lane by lane (the sign bit flipped).
    fn neg(self, a: Self::F) -> Self::F;
    /// `|a|` lane by lane (the sign bit cleared).
    fn abs(self, a: Self::F) -> Self::F;
    /// `a.trunc()` lane by lane.
    fn trunc(self, a: Self::F) -> Self::F;
    /// `a as f32 as f64` lane by lane.
    fn through_f32(self, a: Self::F) -> Self::F;
    /// The bits of each lane shifted left by 52 (as `u64`).
    fn shift_left_52(self, a: Self::F) -> Self::F;
    /// `a < b` lane by lane.
    fn lt(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a <= b` lane by lane.
    fn le(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a > b` lane by lane.
    fn gt(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a == b` lane by lane.
    fn eq(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a != b` lane by lane (true for NaN).
    fn ne(self, a: Self::F, b: Self::F) -> Self::M;
    /// `!(a < b)` lane by lane (true for NaN).
    fn nlt(self, a: Self::F, b: Self::F) -> Self::M;
    /// `!(a <= b)` lane by lane (true for NaN).
    fn nle(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a.is_sign_negative()` lane by lane.
    fn sign_negative(self, a: Self::F) -> Self::M;
    /// `if m { a } else { b }` lane by lane.
    fn select(self, m: Self::M, a: Self::F, b: Self::F) -> Self::F;
    /// `a && b` lane by lane.
    fn and(self, a: Self::M, b: Self::M) -> Self::M;
    /// `a || b` lane by lane.
    fn or(self, a: Self::M, b: Self::M) -> Self::M;
    /// `!a` lane by lane.
    fn not(self, a: Self::M) -> Self::M;
}

/// A backend whose lanes hold episodes: their number, and the lanes as an array and as
/// bits.
pub trait Simd: LaneOps {
    /// Number of lanes, at most [`MAX_LANES`]: enough registers' worth that a step has
    /// several independent chains of dependent instructions in flight, few enough that
    /// the values of a step mostly stay in registers.
    const LANES: usize;
    /// `[f64; LANES]`.
    type Array: Copy + AsRef<[f64]> + AsMut<[f64]>;

    /// An array of `LANES` copies of `x`.
    fn array(self, x: f64) -> Self::Array;
    /// The lanes of `values`, in order.
    fn load_array(self, values: Self::Array) -> Self::F;
    /// The lanes as an array.
    fn to_array(self, v: Self::F) -> Self::Array;
    /// The mask as bits, lane i in bit i.
    fn bits(self, m: Self::M) -> Bits;
    /// The mask whose lane i is bit i of `bits`.
    fn mask_from_bits(self, bits: Bits) -> Self::M;
}

/// Two lanes of backend `S` computed as one: each operation is S's twice over, so that
/// two independent computations (two poles, two neurons) interleave instruction by
/// instruction and the processor overlaps their latencies.
#[derive(Clone, Copy, Debug)]
pub struct Pair<S>(S);

impl<S: LaneOps> LaneOps for Pair<S> {
    type F = (S::F, S::F);
    type M = (S::M, S::M);

    #[inline(always)]
    fn splat(self, x: f64) -> Self::F {
        let v = self.0.splat(x);
        (v, v)
    }
    #[inline(always)]
    fn add(self, a: Self::F, b: Self::F) -> Self::F {
        (self.0.add(a.0, b.0), self.0.add(a.1, b.1))
    }
    #[inline(always)]
    fn sub(self, a: Self::F, b: Self::F) -> Self::F {
        (self.0.sub(a.0, b.0), self.0.sub(a.1, b.1))
    }
    #[inline(always)]
    fn mul(self, a: Self::F, b: Self::F) -> Self::F {
        (self.0.mul(a.0, b.0), self.0.mul(a.1, b.1))
    }
    #[inline(always)]
    fn div(self, a: Self::F, b: Self::F) -> Self::F {
        (self.0.div(a.0, b.0), self.0.div(a.1, b.1))
    }
    #[inline(always)]
    fn neg(self, a: Self::F) -> Self::F {
        (self.0.neg(a.0), self.0.neg(a.1))
    }
    #[inline(always)]
    fn abs(self, a: Self::F) -> Self::F {
        (self.0.abs(a.0), self.0.abs(a.1))
    }
    #[inline(always)]
    fn trunc(self, a: Self::F) -> Self::F {
        (self.0.trunc(a.0), self.0.trunc(a.1))
    }
    #[inline(always)]
    fn through_f32(self, a: Self::F) -> Self::F {
        (self.0.through_f32(a.0), self.0.through_f32(a.1))
    }
    #[inline(always)]
    fn shift_left_52(self, a: Self::F) -> Self::F {
        (self.0.shift_left_52(a.0), self.0.shift_left_52(a.1))
    }
    #[inline(always)]
    fn lt(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.lt(a.0, b.0), self.0.lt(a.1, b.1))
    }
    #[inline(always)]
    fn le(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.le(a.0, b.0), self.0.le(a.1, b.1))
    }
    #[inline(always)]
    fn gt(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.gt(a.0, b.0), self.0.gt(a.1, b.1))
    }
    #[inline(always)]
    fn eq(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.eq(a.0, b.0), self.0.eq(a.1, b.1))
    }
    #[inline(always)]
    fn ne(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.ne(a.0, b.0), self.0.ne(a.1, b.1))
    }
    #[inline(always)]
    fn nlt(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.nlt(a.0, b.0), self.0.nlt(a.1, b.1))
    }
    #[inline(always)]
    fn nle(self, a: Self::F, b: Self::F) -> Self::M {
        (self.0.nle(a.0, b.0), self.0.nle(a.1, b.1))
    }
    #[inline(always)]
    fn sign_negative(self, a: Self::F) -> Self::M {
        (self.0.sign_negative(a.0), self.0.sign_negative(a.1))
    }
    #[inline(always)]
    fn select(self, m: Self::M, a: Self::F, b: Self::F) -> Self::F {
        (self.0.select(m.0, a.0, b.0), self.0.select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn and(self, a: Self::M, b: Self::M) -> Self::M {
        (self.0.and(a.0, b.0), self.0.and(a.1, b.1))
    }
    #[inline(always)]
    fn or(self, a: Self::M, b: Self::M) -> Self::M {
        (self.0.or(a.0, b.0), self.0.or(a.1, b.1))
    }
    #[inline(always)]
    fn not(self, a: Self::M) -> Self::M {
        (self.0.not(a.0), self.0.not(a.1))
    }
}

/// `f64` lanes of backend `S`.
#[derive(Clone, Copy)]
pub struct Lanes<S: LaneOps> {
    simd: S,
    v: S::F,
}

/// A per-lane condition of backend `S`.
#[derive(Clone, Copy)]
pub struct Mask<S: LaneOps> {
    simd: S,
    m: S::M,
}

impl<S: Simd> Lanes<S> {
    /// The lanes of `values`.
    #[inline(always)]
    pub fn from_array(simd: S, values: S::Array) -> Self {
        Lanes {
            simd,
            v: simd.load_array(values),
        }
    }

    /// The backend.
    #[inline(always)]
    pub fn simd(self) -> S {
        self.simd
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> S::Array {
        self.simd.to_array(self.v)
    }

    /// Lane `lane`.
    #[inline(always)]
    pub fn get(self, lane: usize) -> f64 {
        self.to_array().as_ref()[lane]
    }

    /// Sets lane `lane` to `value`.
    #[inline(always)]
    pub fn set(&mut self, lane: usize, value: f64) {
        let mut values = self.to_array();
        values.as_mut()[lane] = value;
        *self = Lanes::from_array(self.simd, values);
    }

    /// `f` applied to every lane (scalar code, for what has no lane-wise version).
    #[inline(always)]
    pub fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        let mut values = self.to_array();
        for v in values.as_mut() {
            *v = f(*v);
        }
        Lanes::from_array(self.simd, values)
    }
}

impl<S: LaneOps> Lanes<S> {
    /// Every lane `value`.
    #[inline(always)]
    pub fn splat(simd: S, value: f64) -> Self {
        Lanes {
            simd,
            v: simd.splat(value),
        }
    }

    /// Two lanes as one, computed together ([`Pair`]).
    #[inline(always)]
    pub fn join(self, other: Self) -> Lanes<Pair<S>> {
        Lanes {
            simd: Pair(self.simd),
            v: (self.v, other.v),
        }
    }

    #[inline(always)]
    fn with(self, v: S::F) -> Self {
        Lanes { simd: self.simd, v }
    }

    #[inline(always)]
    fn mask(self, m: S::M) -> Mask<S> {
        Mask { simd: self.simd, m }
    }

    #[inline(always)]
    fn other(self, other: impl Into<f64>) -> S::F {
        self.simd.splat(other.into())
    }

    /// |x| of every lane (the sign bit cleared).
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.with(self.simd.abs(self.v))
    }

    /// Every lane rounded toward zero to an integer.
    #[inline(always)]
    pub fn trunc(self) -> Self {
        self.with(self.simd.trunc(self.v))
    }

    /// Every lane rounded to `f32` and back, as `x as f32 as f64`.
    #[inline(always)]
    pub fn through_f32(self) -> Self {
        self.with(self.simd.through_f32(self.v))
    }

    /// 2^k for every lane k, an integer from −1022 to 1023 (other lanes get an unspecified
    /// value): adding 2^52 + 1023 puts k + 1023 in the low bits of the mantissa, and the
    /// shift moves them into the exponent.
    #[inline(always)]
    pub fn pow2(self) -> Self {
        const TWO_52: f64 = 4_503_599_627_370_496.0;
        let biased = self + (TWO_52 + 1023.0);
        self.with(self.simd.shift_left_52(biased.v))
    }

    /// Lanes whose value is below `other`.
    #[inline(always)]
    pub fn lt(self, other: f64) -> Mask<S> {
        self.mask(self.simd.lt(self.v, self.other(other)))
    }

    /// Lanes whose value is above `other`.
    #[inline(always)]
    pub fn gt(self, other: f64) -> Mask<S> {
        self.mask(self.simd.gt(self.v, self.other(other)))
    }

    /// Lanes whose value is at most `other`.
    #[inline(always)]
    pub fn le(self, other: f64) -> Mask<S> {
        self.mask(self.simd.le(self.v, self.other(other)))
    }

    /// Lanes whose value equals `other`.
    #[inline(always)]
    pub fn eq(self, other: f64) -> Mask<S> {
        self.mask(self.simd.eq(self.v, self.other(other)))
    }

    /// Lanes whose value is not below `other`: at least `other`, or NaN.
    #[inline(always)]
    pub fn not_lt(self, other: f64) -> Mask<S> {
        self.mask(self.simd.nlt(self.v, self.other(other)))
    }

    /// Lanes whose value is not at most `other`: above `other`, or NaN.
    #[inline(always)]
    pub fn not_le(self, other: f64) -> Mask<S> {
        self.mask(self.simd.nle(self.v, self.other(other)))
    }

    /// Lanes that are NaN.
    #[inline(always)]
    pub fn is_nan(self) -> Mask<S> {
        self.mask(self.simd.ne(self.v, self.v))
    }

    /// Lanes whose sign bit is set (−0 and negative NaNs included).
    #[inline(always)]
    pub fn is_sign_negative(self) -> Mask<S> {
        self.mask(self.simd.sign_negative(self.v))
    }
}

impl<S: LaneOps> Lanes<Pair<S>> {
    /// The two lanes joined by [`Lanes::join`].
    #[inline(always)]
    pub fn split(self) -> (Lanes<S>, Lanes<S>) {
        let simd = self.simd.0;
        (Lanes { simd, v: self.v.0 }, Lanes { simd, v: self.v.1 })
    }
}

impl<S: LaneOps> Mask<Pair<S>> {
    /// The two masks of a [`Pair`].
    #[inline(always)]
    pub fn split(self) -> (Mask<S>, Mask<S>) {
        let simd = self.simd.0;
        (Mask { simd, m: self.m.0 }, Mask { simd, m: self.m.1 })
    }
}

macro_rules! lane_operator {
    ($trait:ident, $method:ident) => {
        impl<S: LaneOps> $trait for Lanes<S> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                self.with(self.simd.$method(self.v, other.v))
            }
        }

        impl<S: LaneOps> $trait<f64> for Lanes<S> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: f64) -> Self {
                self.with(self.simd.$method(self.v, self.simd.splat(other)))
            }
        }

        impl<S: LaneOps> $trait<Lanes<S>> for f64 {
            type Output = Lanes<S>;
            #[inline(always)]
            fn $method(self, other: Lanes<S>) -> Lanes<S> {
                other.with(other.simd.$method(other.simd.splat(self), other.v))
            }
        }
    };
}

lane_operator!(Add, add);
lane_operator!(Sub, sub);
lane_operator!(Mul, mul);
lane_operator!(Div, div);

impl<S: LaneOps> Neg for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.with(self.simd.neg(self.v))
    }
}

/// Something a lane can be chosen from: lanes, or one value for every lane.
pub trait Choice<S: LaneOps> {
    /// As lanes of `simd`.
    fn lanes(self, simd: S) -> S::F;
}

impl<S: LaneOps> Choice<S> for Lanes<S> {
    #[inline(always)]
    fn lanes(self, _: S) -> S::F {
        self.v
    }
}

impl<S: LaneOps> Choice<S> for f64 {
    #[inline(always)]
    fn lanes(self, simd: S) -> S::F {
        simd.splat(self)
    }
}

impl<S: Simd> Mask<S> {
    /// The mask whose lane i is `f(i)`.
    #[inline(always)]
    pub fn from_fn(simd: S, mut f: impl FnMut(usize) -> bool) -> Self {
        let bits = (0..S::LANES).fold(0, |bits: Bits, lane| bits | (Bits::from(f(lane)) << lane));
        Mask {
            simd,
            m: simd.mask_from_bits(bits),
        }
    }

    /// Whether lane `lane` is set.
    #[inline(always)]
    pub fn test(self, lane: usize) -> bool {
        self.simd.bits(self.m) >> lane & 1 == 1
    }

    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.simd.bits(self.m) != 0
    }

    /// Whether every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.simd.bits(self.m) == Bits::MAX >> (MAX_LANES - S::LANES)
    }
}

impl<S: LaneOps> Mask<S> {
    /// Per lane, `if_true` where the mask is set and `if_false` elsewhere.
    #[inline(always)]
    pub fn select(self, if_true: impl Choice<S>, if_false: impl Choice<S>) -> Lanes<S> {
        let simd = self.simd;
        Lanes {
            simd,
            v: simd.select(self.m, if_true.lanes(simd), if_false.lanes(simd)),
        }
    }
}

impl<S: LaneOps> Not for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Mask {
            simd: self.simd,
            m: self.simd.not(self.m),
        }
    }
}

impl<S: LaneOps> BitAnd for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, other: Self) -> Self {
        Mask {
            simd: self.simd,
            m: self.simd.and(self.m, other.m),
        }
    }
}

impl<S: LaneOps> BitOr for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, other: Self) -> Self {
        Mask {
            simd: self.simd,
            m: self.simd.or(self.m, other.m),
        }
    }
}

/// Work written once for every backend.
pub trait Kernel {
    /// What the work returns.
    type Output;

    /// How many lanes the work can keep busy (its episodes, say): [`Isa::run`] chooses
    /// the narrow backend of an instruction set for work that would leave the wide one
    /// idle much of the time. Unbounded unless said.
    fn lanes_of_work(&self) -> usize {
        usize::MAX
    }

    /// Does the work on `simd`'s lanes. Implementations mark it `#[inline(always)]`, so
    /// that it is compiled inside [`Isa::run`]'s function for the backend's instructions.
    fn run<S: Simd>(self, simd: S) -> Self::Output;
}

/// Which of an instruction set's backends to run on: AVX-512 has eight lanes in one
/// register ([`Zmm`]) and sixteen in two ([`Avx512`]); the others have one width, which
/// both name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// The fewer lanes.
    Narrow,
    /// The more lanes.
    Wide,
}

/// A processor's vector instruction set, as lockstep episodes use it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// x86-64 AVX-512 (F, DQ, VL, BW): 16 lanes in two registers ([`Avx512`]), or 8 in
    /// one ([`Zmm`]).
    Avx512,
    /// x86-64 AVX2: 8 lanes in two registers ([`Avx2`]).
    Avx2,
    /// 8 lanes in a plain array, whatever the compilation target guarantees
    /// ([`Portable`]).
    Portable,
}

impl Isa {
    /// Every instruction set, widest first.
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Portable];

    /// The widest instruction set this processor has.
    pub fn widest() -> Isa {
        Isa::ALL
            .into_iter()
            .find(|isa| isa.is_available())
            .unwrap_or(Isa::Portable)
    }

    /// The instruction sets this processor has, widest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL
            .into_iter()
            .filter(|isa| isa.is_available())
            .collect()
    }

    /// Whether this processor has the instruction set.
    pub fn is_available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => x86::has_avx512(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => x86::has_avx2(),
            Isa::Portable => true,
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name in reports: `avx512`, `avx2` or `portable`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Portable => "portable",
        }
    }

    /// Runs `kernel` on this instruction set's backend of the width that suits the work
    /// ([`Kernel::lanes_of_work`]): AVX-512's eight lanes ([`Zmm`]) for fewer than
    /// [`Isa::WIDE_FROM`] lanes of work, its sixteen ([`Avx512`]) from there on; one
    /// width for the others. Every width gives the same bits.
    ///
    /// # Panics
    /// If the processor lacks the instruction set (a programming error: choose among
    /// [`Isa::available`]).
    pub fn run<K: Kernel>(self, kernel: K) -> K::Output {
        let width = if kernel.lanes_of_work() < Isa::WIDE_FROM {
            Width::Narrow
        } else {
            Width::Wide
        };
        self.run_at(width, kernel)
    }

    /// Below this many lanes of work, [`Isa::run`] uses a narrow backend. Measured with
    /// the evolved double-pole controller (blocks of 20 episodes: 7.7 M steps/s on eight
    /// AVX-512 lanes against 6.2 M on sixteen; blocks of 50: the same on both).
    pub const WIDE_FROM: usize = 48;

    /// The widths whose backends differ: both for AVX-512, one for the others.
    pub fn widths(self) -> &'static [Width] {
        match self {
            Isa::Avx512 => &[Width::Narrow, Width::Wide],
            _ => &[Width::Wide],
        }
    }

    /// Runs `kernel` on this instruction set's backend of width `width`.
    ///
    /// # Panics
    /// If the processor lacks the instruction set (a programming error: choose among
    /// [`Isa::available`]).
    pub fn run_at<K: Kernel>(self, width: Width, kernel: K) -> K::Output {
        assert!(self.is_available(), "{} is not available here", self.name());
        match self {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the processor has the instructions (checked above).
            Isa::Avx512 => unsafe { x86::run_avx512(kernel, width == Width::Narrow) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Isa::Avx2 => unsafe { x86::run_avx2(kernel) },
            _ => kernel.run(Portable),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Applies the checks of [`every_backend_computes_as_scalar_code`] on one backend.
    struct Check;

    impl Kernel for Check {
        type Output = ();

        #[inline(always)]
        fn run<S: Simd>(self, simd: S) {
            assert!(S::LANES <= MAX_LANES);
            for k in -1022..=1023 {
                let got = Lanes::splat(simd, f64::from(k)).pow2().get(3);
                assert_eq!(got, 2f64.powi(k), "2^{k}");
            }
            let pattern = [
                0.1,
                -1.0 / 3.0,
                1e-40,
                -1e-45,
                3.5e38,
                f64::INFINITY,
                f64::NAN,
                -0.0,
            ];
            let mut values = simd.array(0.0);
            for (i, v) in values.as_mut().iter_mut().enumerate() {
                *v = pattern[i % 8] * (i + 1) as f64;
            }
            let lanes = Lanes::from_array(simd, values);
            for (got, &v) in lanes
                .through_f32()
                .to_array()
                .as_ref()
                .iter()
                .zip(values.as_ref())
            {
                assert_eq!(got.to_bits(), f64::from(v as f32).to_bits(), "{v}");
            }
            for (got, &v) in lanes
                .trunc()
                .to_array()
                .as_ref()
                .iter()
                .zip(values.as_ref())
            {
                assert_eq!(got.to_bits(), v.trunc().to_bits(), "{v}");
            }
            let pattern = [1.0, -2.0, f64::NAN, 0.0, -0.0, 5.0, -7.5, 2.0];
            let mut values = simd.array(0.0);
            for (i, v) in values.as_mut().iter_mut().enumerate() {
                *v = pattern[i % 8];
            }
            let a = Lanes::from_array(simd, values);
            let negative = a.lt(0.0);
            for lane in 0..S::LANES {
                assert_eq!(
                    negative.test(lane),
                    lane % 8 == 1 || lane % 8 == 6,
                    "lane {lane}"
                );
            }
            assert!(a.is_nan().test(2) && !a.is_nan().test(0));
            assert!(a.is_sign_negative().test(4) && !a.is_sign_negative().test(3));
            let picked = (negative | a.is_nan()).select(-1.0, a).to_array();
            assert_eq!(picked.as_ref()[..3], [1.0, -1.0, -1.0]);
            assert!(a.not_lt(0.0).test(2) && a.not_le(0.0).test(0) && !a.not_le(0.0).test(3));
            assert!((!negative).any() && !negative.all() && (negative | !negative).all());
            assert!(!(negative & !negative).any());
            let mask = Mask::from_fn(simd, |i| i % 3 == 0);
            assert!((0..S::LANES).all(|i| mask.test(i) == (i % 3 == 0)));
            let mut b = a.abs() * 2.0 - 1.0;
            b.set(5, 0.25);
            assert_eq!(b.get(5), 0.25);
            assert_eq!((-b).get(0), -1.0);
            assert_eq!((1.0 / b).get(1), 1.0 / 3.0);
            assert_eq!(a.map(|x| x + 1.0).get(6), -6.5);
        }
    }

    #[test]
    fn every_backend_computes_as_scalar_code() {
        for isa in Isa::available() {
            for &width in isa.widths() {
                isa.run_at(width, Check);
            }
        }
        assert!(Isa::available().contains(&Isa::widest()));
    }
}
