//! Branch-light `log2`/`exp2`/`pow` in f64 for the per-pixel loops.
//!
//! Error bounds (proved from the truncated series, checked in the unit tests below):
//! [`log2`] is within 3·10⁻¹¹ (absolute) of the exact value for every positive normal
//! f64 (every positive f32 widened to f64 is one); [`exp2`] within 3·10⁻¹³ relative for
//! |y| ≤ 1000; so [`pow`] is within ~10⁻¹⁰ relative for the exponents and luminances of
//! tone mapping — five orders inside the 1e-5 of the operators' test vectors. No table.
//!
//! The f32 functions for the per-pixel loops take `fused`: their multiply-adds go through
//! [`madd`], one rounding each. With `fused` (the AVX2 and AVX-512 kernels, whose CPUs
//! all have FMA) that is the FMA instruction; without it (the SSE2 fallback) it is
//! [`fma_exact`], the same correctly rounded result from f64 arithmetic, so the output
//! bits are the same on every CPU. FMA shortens the power laws' dependent chains; the
//! fallback pays for the exactness (it serves only CPUs without AVX2). libm's `fmaf` would
//! have kept the bits as well, but its software form (for CPUs without FMA) switches the
//! rounding mode twice a call, which is far slower still. docs/performance.md has the
//! figures.

const SQRT2: f64 = std::f64::consts::SQRT_2;
/// 1.5·2^52: adding and subtracting it rounds an |y| < 2^51 to the nearest integer.
const ROUND_MAGIC: f64 = 6755399441055744.0;
/// 1.5·2^23, the f32 counterpart (|y| < 2^22).
const ROUND_MAGIC_F32: f32 = 12582912.0;

/// log2 of a positive, finite, normal `x` (callers handle x ≤ 0).
///
/// x = 2^e·m with m ∈ [√½, √2); ln m = 2·atanh(s), s = (m−1)/(m+1), |s| ≤ 0.1716,
/// summed to s¹¹: the first omitted term is 2·s¹³/13 < 1.7·10⁻¹¹ (·1/ln 2 < 2.5·10⁻¹¹).
#[inline(always)]
pub fn log2(x: f64) -> f64 {
    let bits = x.to_bits();
    let e0 = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m0 = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = m0 > SQRT2;
    let m = if big { 0.5 * m0 } else { m0 };
    let e = if big { e0 + 1 } else { e0 };
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    // 2·(s + s³/3 + … + s¹¹/11), Horner in s² (coefficients 2/11, 2/9, …, 2/1).
    let mut q = 2.0 / 11.0;
    q = q * s2 + 2.0 / 9.0;
    q = q * s2 + 2.0 / 7.0;
    q = q * s2 + 2.0 / 5.0;
    q = q * s2 + 2.0 / 3.0;
    q = q * s2 + 2.0;
    let p = s * q;
    e as f64 + p * std::f64::consts::LOG2_E
}

/// 2^y for |y| ≤ 1000 (clamped to the normal range outside ±1022).
///
/// y = n + f, n = round(y), |f| ≤ ½; e^(f·ln 2) by Taylor to degree 11: the first
/// omitted term is 0.3466¹²/12! < 2.8·10⁻¹⁵.
#[inline(always)]
pub fn exp2(y: f64) -> f64 {
    let y = y.clamp(-1022.0, 1023.0);
    // Round to nearest by the 1.5·2^52 trick: `f64::round` is a libm call without SSE4.1
    // (the baseline x86-64 target).
    let n = (y + ROUND_MAGIC) - ROUND_MAGIC;
    let t = (y - n) * std::f64::consts::LN_2;
    // Σ t^i/i!, i = 0..=11, Horner from the top (1/11!, 1/10!, …, 1).
    const C: [f64; 12] = [
        1.0 / 39916800.0,
        1.0 / 3628800.0,
        1.0 / 362880.0,
        1.0 / 40320.0,
        1.0 / 5040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        1.0 / 2.0,
        1.0,
        1.0,
    ];
    let mut p = C[0];
    for &c in &C[1..] {
        p = p * t + c;
    }
    f64::from_bits(((n as i64 + 1023) as u64) << 52) * p
}

/// `x^r` for x ≥ 0 (0 for x ≤ 0 and r > 0), as `exp2(r·log2 x)`.
#[inline(always)]
pub fn pow(x: f64, r: f64) -> f64 {
    if x > 0.0 {
        exp2(r * log2(x))
    } else {
        0.0
    }
}

/// log2 of `x` in f32 for the display-value loops: within 2·10⁻⁷ + 6·10⁻⁸·|log2 x|
/// (absolute; the second term is the f32 rounding of `e + p`) of the exact value for
/// every positive normal f32; `x < f32::MIN_POSITIVE` (0, subnormals,
/// negatives) gives −126 (callers treat such x as 0). Branch-free, so a row loop vectorises.
///
/// x = 2^e·m, m ∈ [√½, √2), by integer arithmetic on the bits (subtracting √½'s bits
/// borrows from the exponent exactly when m < √½), then log2 m = s·Q(s²),
/// s = (m−1)/(m+1), |s| ≤ 0.1716, Q a degree-2 Chebyshev fit (mpmath `chebyfit`) of
/// `2·atanh(s)/(s·ln 2)` on [0, 0.1716²]: fit error < 6·10⁻⁸, so f32 rounding (a few ulps
/// of |s·Q| ≤ 0.5) dominates: two Horner steps, and fewer compare-selects than an s⁹
/// series with a [1, 2) reduction would need.
#[inline(always)]
pub fn log2_f32(x: f32, fused: bool) -> f32 {
    const SQRT_HALF_BITS: u32 = 0x3f35_04f3;
    let x = if x > f32::MIN_POSITIVE {
        x
    } else {
        f32::MIN_POSITIVE
    };
    let u = x.to_bits().wrapping_sub(SQRT_HALF_BITS);
    let e = (u as i32) >> 23;
    let m = f32::from_bits((u & 0x007f_ffff).wrapping_add(SQRT_HALF_BITS));
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let q = madd(
        fused,
        madd(fused, 0.595_759_6, s2, 0.961_588_9),
        s2,
        2.885_390_4,
    );
    madd(fused, s, q, e as f32)
}

/// 2^y in f32, relative error < 3·10⁻⁷ for |y| ≤ 126; y is clamped to [−126, 126].
///
/// y = n + f, |f| ≤ ½, 2^f by a degree-5 Chebyshev fit (mpmath `chebyfit`, absolute fit
/// error < 8·10⁻⁸ on [−½, ½], i.e. < 1.2·10⁻⁷ relative) plus f32 rounding. Branch-free.
/// The polynomial goes in Estrin's form (three independent linear terms, then two steps
/// in f²), not Horner's: half the dependent chain, which is what limits these loops on a
/// CPU with a small scheduler (Zen 1). The last bits differ from Horner's; the bound is
/// the same (tested below).
#[inline(always)]
pub fn exp2_f32(y: f32, fused: bool) -> f32 {
    let y = if y > -126.0 { y } else { -126.0 };
    let y = if y < 126.0 { y } else { 126.0 };
    // z = 1.5·2^23 + n holds n (two's complement) in its low mantissa bits, so 2^n's bits
    // are z's bits + 127 shifted into the exponent field: `n as i32` instead is a
    // saturating conversion that LLVM scalarises on SSE2 (4× cvttss2si plus fix-ups per
    // vector).
    let z = y + ROUND_MAGIC_F32;
    let f = y - (z - ROUND_MAGIC_F32);
    let f2 = f * f;
    // The fit's 0.693147188 rounds to the same f32 as ln 2.
    let a = madd(fused, std::f32::consts::LN_2, f, 1.000_000_1);
    let b = madd(fused, 0.055_503_57, f, 0.240_221_07);
    let c = madd(fused, 0.001_339_086_3, f, 0.009_676_032);
    let p = madd(fused, madd(fused, c, f2, b), f2, a);
    f32::from_bits(z.to_bits().wrapping_add(127) << 23) * p
}

/// `a·b + c` rounded once: the FMA instruction when `fused` (callers pass it only where
/// the CPU has one, so `mul_add` compiles to it), else [`fma_exact`]. Both give the
/// correctly rounded result, so the bits do not depend on `fused`.
#[inline(always)]
pub fn madd(fused: bool, a: f32, b: f32, c: f32) -> f32 {
    if fused {
        a.mul_add(b, c)
    } else {
        fma_exact(a, b, c)
    }
}

/// `a·b + c` with one rounding, from f64 arithmetic and no rounding-mode switch: the
/// product of two f32 is exact in f64; the sum is rounded to odd (the nearest f64, moved
/// one ulp towards the exact sum when that one is even and inexact; the exact error from
/// Knuth's two-sum), and rounding a round-to-odd value with 29 spare bits to f32 is the
/// correct rounding of the exact value (Boldo & Melquiond 2008). Non-finite sums pass
/// through. Branch-free, so the SSE2 loops still vectorise.
#[inline(always)]
pub fn fma_exact(a: f32, b: f32, c: f32) -> f32 {
    let p = a as f64 * b as f64;
    let c = c as f64;
    let s = p + c;
    let bv = s - p;
    let err = (p - (s - bv)) + (c - bv);
    let bits = s.to_bits();
    // Away from zero (one more in the magnitude bits) when the error has the sum's sign.
    let away = (err > 0.0) == (s > 0.0);
    let moved = if away {
        bits.wrapping_add(1)
    } else {
        bits.wrapping_sub(1)
    };
    let odd = if (err != 0.0) & (bits & 1 == 0) & s.is_finite() {
        moved
    } else {
        bits
    };
    f64::from_bits(odd) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `fma_exact` against `f32::mul_add` (the FMA instruction, or libm's correctly
    /// rounded `fmaf`) on random bit patterns, near-cancellations, products that land on
    /// halfway cases, subnormal results and the special values.
    #[test]
    fn fma_exact_is_the_fused_multiply_add() {
        let mut state = 0x853c_49e6_748f_ea9bu64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            1e-45,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let check = |a: f32, b: f32, c: f32| {
            let (want, got) = (a.mul_add(b, c), fma_exact(a, b, c));
            assert!(
                want.to_bits() == got.to_bits() || (want.is_nan() && got.is_nan()),
                "fma({a:e}, {b:e}, {c:e}) = {want:e}, fma_exact gave {got:e}"
            );
        };
        for &a in &specials {
            for &b in &specials {
                for &c in &specials {
                    check(a, b, c);
                }
            }
        }
        for i in 0..2_000_000u32 {
            let r = next();
            let a = f32::from_bits(r as u32);
            let b = f32::from_bits((r >> 32) as u32);
            let c = match i % 4 {
                // Any bits.
                0 => f32::from_bits(next() as u32),
                // Nearly −a·b: the sum cancels to the product's low bits.
                1 => -(a * b) * (1.0 + ((next() % 9) as f32 - 4.0) * f32::EPSILON),
                // Short mantissas: exact sums, and halfway cases between two f32.
                2 => f32::from_bits((next() as u32) & 0xfff0_0000),
                // Magnitudes near a·b's, either sign.
                _ => (a * b) * f32::from_bits(0x3e80_0000 + (next() as u32 & 0x00ff_ffff)),
            };
            check(a, b, c);
            // Short mantissas for the product too, in tone mapping's magnitudes.
            let (a2, b2) = (
                f32::from_bits(0x3c00_0000 + (r as u32 & 0x03ff_f000)),
                f32::from_bits(0x3c00_0000 + ((r >> 32) as u32 & 0x03ff_f000)),
            );
            check(a2, b2, c);
            check(
                a2,
                -b2,
                f32::from_bits(0x3800_0000 + (next() as u32 & 0x07ff_ff00)),
            );
        }
    }

    #[test]
    fn f32_log2_exp2_within_bound() {
        for fused in [false, true] {
            let mut worst_l = 0.0f64;
            let mut x = f32::MIN_POSITIVE;
            while x < 3e38 {
                for k in 0..64 {
                    let v = x * (1.0 + k as f32 / 64.0);
                    let exact = (v as f64).log2();
                    let err = (log2_f32(v, fused) as f64 - exact).abs() - 6e-8 * exact.abs();
                    worst_l = worst_l.max(err);
                }
                x *= 1.37;
            }
            assert!(worst_l < 2e-7, "worst f32 log2 error {worst_l}");
            assert_eq!(log2_f32(0.0, fused), -126.0);
            let mut worst_e = 0.0f64;
            let mut y = -126.0f32;
            while y < 126.0 {
                let e = exp2_f32(y, fused) as f64 / (y as f64).exp2() - 1.0;
                worst_e = worst_e.max(e.abs());
                y += 0.00137;
            }
            assert!(worst_e < 3e-7, "worst f32 exp2 error {worst_e}");
        }
    }

    #[test]
    fn log2_within_bound() {
        let mut x = 1e-45f64;
        let mut worst = 0.0f64;
        while x < 1e38 {
            for k in 0..64 {
                let v = x * (1.0 + k as f64 / 64.0);
                worst = worst.max((log2(v) - v.log2()).abs());
            }
            x *= 1.37;
        }
        assert!(worst < 3e-11, "worst log2 error {worst}");
    }

    #[test]
    fn exp2_and_pow_within_bound() {
        let mut worst = 0.0f64;
        let mut y = -1000.0;
        while y < 1000.0 {
            worst = worst.max((exp2(y) / y.exp2() - 1.0).abs());
            y += 0.0137;
        }
        assert!(worst < 3e-13, "worst exp2 error {worst}");
        for &r in &[0.3, 0.8, 1.1, 1.6, 2.4] {
            let mut x = 1e-8;
            while x < 1e7 {
                let e = (pow(x, r) / x.powf(r) - 1.0).abs();
                assert!(e < 2e-10, "pow({x}, {r}) error {e}");
                x *= 1.11;
            }
        }
        assert_eq!(pow(0.0, 0.5), 0.0);
    }
}
