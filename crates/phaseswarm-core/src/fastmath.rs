//! Fast `exp` and `atan2` for the opt-in [`crate::config::Numerics::Fast`] option (docs/fast-math.md).
//!
//! Not the default: a run with `numerics = "fast"` gives different bits (and, through the
//! model's chaos, different trajectories) from the platform maths library the default uses.
//! Both functions are written so that the common case is one straight line of arithmetic with a
//! single, almost never taken branch to a cold function for the special inputs; they are
//! `#[inline]`, so a call costs no call, no register spills and no PLT jump.
//!
//! # `exp`: a 256-entry table and a degree-4 polynomial
//! `x = (256 k + j) ln 2 / 256 + r` with `k, j` integers, `0 ≤ j < 256`, `|r| ≤ ln 2 / 512`
//! (`256 k + j` is `x · 256 / ln 2` rounded to the nearest integer by the usual `1.5 · 2^52`
//! shift; `r` is computed with `ln 2 / 256` split in two, the high part with 33 significant
//! bits so `kd · hi` is exact for every `|x| ≤ 746`). Then `e^x = 2^k · 2^{j/256} · e^r`:
//! `2^{j/256}` is `EXP_TABLE` (each entry the correctly rounded double, generated in decimal
//! arithmetic, stored minus `j << 44` so that adding `(256 k + j) << 44` puts `k` into the
//! exponent field), `e^r − 1 ≈ r + r²/2 + r³/6 + r⁴/24` (truncation ≤ `r⁵/120 ≈ 3.8e-17`
//! relative). Error: table entry ≤ 0.5 ulp, final rounding ≤ 0.5 ulp, polynomial and reduction
//! ≤ 0.2 ulp: **≤ 1.2 ulp of the exact value** and, against the platform `exp` (within 0.51 ulp
//! itself), ≤ 2 ulp, tested over dense grids ([`EXP_MAX_ULPS`]). Outside `|x| ≤ 708`, where
//! the result is normal and `2^k` is a normal double, the cold path handles NaN (NaN), ±∞
//! (∞, 0), overflow (∞ above ln(MAX) ≈ 709.78), underflow (0 below ≈ −745.13) and subnormal
//! results (the scale `2^k` is built with an exponent bias and applied in one last
//! multiplication, so the result is rounded once, to the subnormal grid).
//!
//! # `atan2`: one division and a degree-21 odd polynomial
//! With `a = min(|x|,|y|)`, `b = max(|x|,|y|)`: `t = a/b ∈ [0, 1]`; for `t > tan(π/8)` the
//! identity `atan t = π/4 + atan((t−1)/(t+1))` brings the argument to `|u| ≤ tan(π/8)`, computed
//! as `u = (a−b)/(a+b)` (so one division either way). `atan u = u + u s P(s)`, `s = u²`, `P` of
//! degree 9 interpolating `(atan √s/√s − 1)/s` at Chebyshev nodes of `[0, tan²(π/8)]` (near
//! minimax; approximation error ≤ 8e-17 rad, checked in decimal arithmetic). The octant and
//! quadrant are put back with `π/2 − θ`, `π − θ` and the sign of `y`. Error: **≤ 5e-16 rad
//! absolute** against the platform `atan2` ([`ATAN2_MAX_ABS`], tested). Zeros, infinities,
//! NaN and magnitudes ≥ 2^1000 (where `a + b` could overflow) take the cold path, which follows
//! IEEE 754 / C99 `atan2` for every special case (signed zeros, `±π`, `±π/4`, `±3π/4`).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// The largest error of [`exp`] against `f64::exp`, in units in the last place (tested).
pub const EXP_MAX_ULPS: u64 = 2;

/// The largest absolute error of [`atan2`] against `f64::atan2`, in radians (tested).
pub const ATAN2_MAX_ABS: f64 = 5e-16;

/// `1.5 · 2^52`: adding it rounds a double of magnitude below 2^51 to an integer, which is then
/// in the low bits of the sum.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `256 / ln 2`.
const INV_LN2_N: f64 = 369.329_930_467_574_6;
/// `ln 2 / 256`, high part (33 significant bits) …
const LN2_HI_N: f64 = 0.002_707_606_173_771_637_3;
/// … and the rest.
const LN2_LO_N: f64 = 2.906_491_058_598_592_5e-13;
const C2: f64 = 0.5;
const C3: f64 = 1.0 / 6.0;
const C4: f64 = 1.0 / 24.0;

/// `bits(2^{j/256}) − (j << 44)`, `j = 0..256`: the correctly rounded `2^{j/256}` (generated in
/// 70-digit decimal arithmetic; `exp_table_is_two_to_the_j_over_256` checks it against
/// `f64::exp2`), minus the index so that adding the whole reduced integer `(256 k + j) << 44`
/// adds `k` to the exponent.
#[rustfmt::skip]
const EXP_TABLE: [u64; 256] = [
    0x3ff0000000000000, 0x3feffb1afa5abcbf, 0x3feff63da9fb3335, 0x3feff168143b0281,
    0x3fefec9a3e778061, 0x3fefe7d42e11bbcc, 0x3fefe315e86e7f85, 0x3fefde5f72f654b1,
    0x3fefd9b0d3158574, 0x3fefd50a0e3c1f89, 0x3fefd06b29ddf6de, 0x3fefcbd42b72a836,
    0x3fefc74518759bc8, 0x3fefc2bdf66607e0, 0x3fefbe3ecac6f383, 0x3fefb9c79b1f3919,
    0x3fefb5586cf9890f, 0x3fefb0f145e46c85, 0x3fefac922b7247f7, 0x3fefa83b23395dec,
    0x3fefa3ec32d3d1a2, 0x3fef9fa55fdfa9c5, 0x3fef9b66affed31b, 0x3fef973028d7233e,
    0x3fef9301d0125b51, 0x3fef8edbab5e2ab6, 0x3fef8abdc06c31cc, 0x3fef86a814f204ab,
    0x3fef829aaea92de0, 0x3fef7e95934f312e, 0x3fef7a98c8a58e51, 0x3fef76a45471c3c2,
    0x3fef72b83c7d517b, 0x3fef6ed48695bbc0, 0x3fef6af9388c8dea, 0x3fef672658375d2f,
    0x3fef635beb6fcb75, 0x3fef5f99f8138a1c, 0x3fef5be084045cd4, 0x3fef582f95281c6b,
    0x3fef54873168b9aa, 0x3fef50e75eb44027, 0x3fef4d5022fcd91d, 0x3fef49c18438ce4d,
    0x3fef463b88628cd6, 0x3fef42be3578a819, 0x3fef3f49917ddc96, 0x3fef3bdda27912d1,
    0x3fef387a6e756238, 0x3fef351ffb82140a, 0x3fef31ce4fb2a63f, 0x3fef2e85711ece75,
    0x3fef2b4565e27cdd, 0x3fef280e341ddf29, 0x3fef24dfe1f56381, 0x3fef21ba7591bb70,
    0x3fef1e9df51fdee1, 0x3fef1b8a66d10f13, 0x3fef187fd0dad990, 0x3fef157e39771b2f,
    0x3fef1285a6e4030b, 0x3fef0f961f641589, 0x3fef0cafa93e2f56, 0x3fef09d24abd886b,
    0x3fef06fe0a31b715, 0x3fef0432edeeb2fd, 0x3fef0170fc4cd831, 0x3feefeb83ba8ea32,
    0x3feefc08b26416ff, 0x3feef96266e3fa2d, 0x3feef6c55f929ff1, 0x3feef431a2de883b,
    0x3feef1a7373aa9cb, 0x3feeef26231e754a, 0x3feeecae6d05d866, 0x3feeea401b7140ef,
    0x3feee7db34e59ff7, 0x3feee57fbfec6cf4, 0x3feee32dc313a8e5, 0x3feee0e544ede173,
    0x3feedea64c123422, 0x3feedc70df1c5175, 0x3feeda4504ac801c, 0x3feed822c367a024,
    0x3feed60a21f72e2a, 0x3feed3fb2709468a, 0x3feed1f5d950a897, 0x3feecffa3f84b9d4,
    0x3feece086061892d, 0x3feecc2042a7d232, 0x3feeca41ed1d0057, 0x3feec86d668b3237,
    0x3feec6a2b5c13cd0, 0x3feec4e1e192aed2, 0x3feec32af0d7d3de, 0x3feec17dea6db7d7,
    0x3feebfdad5362a27, 0x3feebe41b817c114, 0x3feebcb299fddd0d, 0x3feebb2d81d8abff,
    0x3feeb9b2769d2ca7, 0x3feeb8417f4531ee, 0x3feeb6daa2cf6642, 0x3feeb57de83f4eef,
    0x3feeb42b569d4f82, 0x3feeb2e2f4f6ad27, 0x3feeb1a4ca5d920f, 0x3feeb070dde910d2,
    0x3feeaf4736b527da, 0x3feeae27dbe2c4cf, 0x3feead12d497c7fd, 0x3feeac0827ff07cc,
    0x3feeab07dd485429, 0x3feeaa11fba87a03, 0x3feea9268a5946b7, 0x3feea84590998b93,
    0x3feea76f15ad2148, 0x3feea6a320dceb71, 0x3feea5e1b976dc09, 0x3feea52ae6cdf6f4,
    0x3feea47eb03a5585, 0x3feea3dd1d1929fd, 0x3feea34634ccc320, 0x3feea2b9febc8fb7,
    0x3feea23882552225, 0x3feea1c1c70833f6, 0x3feea155d44ca973, 0x3feea0f4b19e9538,
    0x3feea09e667f3bcd, 0x3feea052fa75173e, 0x3feea012750bdabf, 0x3fee9fdcddd47645,
    0x3fee9fb23c651a2f, 0x3fee9f9298593ae5, 0x3fee9f7df9519484, 0x3fee9f7466f42e87,
    0x3fee9f75e8ec5f74, 0x3fee9f8286ead08a, 0x3fee9f9a48a58174, 0x3fee9fbd35d7cbfd,
    0x3fee9feb564267c9, 0x3feea024b1ab6e09, 0x3feea0694fde5d3f, 0x3feea0b938ac1cf6,
    0x3feea11473eb0187, 0x3feea17b0976cfdb, 0x3feea1ed0130c132, 0x3feea26a62ff86f0,
    0x3feea2f336cf4e62, 0x3feea3878491c491, 0x3feea427543e1a12, 0x3feea4d2add106d9,
    0x3feea589994cce13, 0x3feea64c1eb941f7, 0x3feea71a4623c7ad, 0x3feea7f4179f5b21,
    0x3feea8d99b4492ed, 0x3feea9cad931a436, 0x3feeaac7d98a6699, 0x3feeabd0a478580f,
    0x3feeace5422aa0db, 0x3feeae05bad61778, 0x3feeaf3216b5448c, 0x3feeb06a5e0866d9,
    0x3feeb1ae99157736, 0x3feeb2fed0282c8a, 0x3feeb45b0b91ffc6, 0x3feeb5c353aa2fe2,
    0x3feeb737b0cdc5e5, 0x3feeb8b82b5f98e5, 0x3feeba44cbc8520f, 0x3feebbdd9a7670b3,
    0x3feebd829fde4e50, 0x3feebf33e47a22a2, 0x3feec0f170ca07ba, 0x3feec2bb4d53fe0d,
    0x3feec49182a3f090, 0x3feec674194bb8d5, 0x3feec86319e32323, 0x3feeca5e8d07f29e,
    0x3feecc667b5de565, 0x3feece7aed8eb8bb, 0x3feed09bec4a2d33, 0x3feed2c980460ad8,
    0x3feed503b23e255d, 0x3feed74a8af46052, 0x3feed99e1330b358, 0x3feedbfe53c12e59,
    0x3feede6b5579fdbf, 0x3feee0e521356eba, 0x3feee36bbfd3f37a, 0x3feee5ff3a3c2774,
    0x3feee89f995ad3ad, 0x3feeeb4ce622f2ff, 0x3feeee07298db666, 0x3feef0ce6c9a8952,
    0x3feef3a2b84f15fb, 0x3feef68415b749b1, 0x3feef9728de5593a, 0x3feefc6e29f1c52a,
    0x3feeff76f2fb5e47, 0x3fef028cf22749e4, 0x3fef05b030a1064a, 0x3fef08e0b79a6f1f,
    0x3fef0c1e904bc1d2, 0x3fef0f69c3f3a207, 0x3fef12c25bd71e09, 0x3fef16286141b33d,
    0x3fef199bdd85529c, 0x3fef1d1cd9fa652c, 0x3fef20ab5fffd07a, 0x3fef244778fafb22,
    0x3fef27f12e57d14b, 0x3fef2ba88988c933, 0x3fef2f6d9406e7b5, 0x3fef33405751c4db,
    0x3fef3720dcef9069, 0x3fef3b0f2e6d1675, 0x3fef3f0b555dc3fa, 0x3fef43155b5bab74,
    0x3fef472d4a07897c, 0x3fef4b532b08c968, 0x3fef4f87080d89f2, 0x3fef53c8eacaa1d6,
    0x3fef5818dcfba487, 0x3fef5c76e862e6d3, 0x3fef60e316c98398, 0x3fef655d71ff6075,
    0x3fef69e603db3285, 0x3fef6e7cd63a8315, 0x3fef7321f301b460, 0x3fef77d5641c0658,
    0x3fef7c97337b9b5f, 0x3fef81676b197d17, 0x3fef864614f5a129, 0x3fef8b333b16ee12,
    0x3fef902ee78b3ff6, 0x3fef953924676d76, 0x3fef9a51fbc74c83, 0x3fef9f7977cdb740,
    0x3fefa4afa2a490da, 0x3fefa9f4867cca6e, 0x3fefaf482d8e67f1, 0x3fefb4aaa2188510,
    0x3fefba1bee615a27, 0x3fefbf9c1cb6412a, 0x3fefc52b376bba97, 0x3fefcac948dd7274,
    0x3fefd0765b6e4540, 0x3fefd632798844f8, 0x3fefdbfdad9cbe14, 0x3fefe1d802243c89,
    0x3fefe7c1819e90d8, 0x3fefedba3692d514, 0x3feff3c22b8f71f1, 0x3feff9d96b2a23d9,
];

/// `e^{x}` with the scale `2^{k + bias}`: the result times `2^{-bias}` is `e^x`. `bias` moves
/// the scale into the normal range for results that overflow or are subnormal.
#[inline(always)]
fn exp_scaled(x: f64, bias: i64) -> f64 {
    let z = x * INV_LN2_N + SHIFT;
    let ki = z.to_bits(); // low 20 bits: 256 k + j (two's complement)
    let kd = z - SHIFT;
    let r = x - kd * LN2_HI_N - kd * LN2_LO_N;
    let j = (ki & 255) as usize;
    let sbits = EXP_TABLE[j]
        .wrapping_add(ki << 44)
        .wrapping_add((bias as u64) << 52);
    let s = f64::from_bits(sbits);
    let r2 = r * r;
    let p = r + r2 * (C2 + r * C3 + r2 * C4);
    s + s * p
}

/// `e^x`, within [`EXP_MAX_ULPS`] of `f64::exp` for every `x` (NaN gives NaN, ∞ gives ∞, −∞
/// gives 0, overflow ∞, underflow 0, subnormal results rounded once). See the module docs.
#[inline]
pub fn exp(x: f64) -> f64 {
    if x.abs() <= 708.0 {
        exp_scaled(x, 0)
    } else {
        exp_special(x)
    }
}

/// [`exp`] outside `|x| ≤ 708` (and NaN).
#[cold]
#[inline(never)]
fn exp_special(x: f64) -> f64 {
    if x.is_nan() {
        x
    } else if x > 710.0 {
        f64::INFINITY
    } else if x < -746.0 {
        0.0
    } else if x > 0.0 {
        // 2^{k−1009} is normal for k ≤ 1024; the product overflows to ∞ exactly when e^x does.
        exp_scaled(x, -1009) * f64::from_bits((1023 + 1009) << 52)
    } else {
        // 2^{k+1000} is normal for k ≥ −1076; one multiplication rounds to the subnormal grid.
        exp_scaled(x, 1000) * f64::from_bits((1023 - 1000) << 52)
    }
}

/// `tan(π/8) = √2 − 1`.
const TAN_PI_8: f64 = 0.414_213_562_373_095_03;
/// `P(s)` of `atan u = u + u s P(s)`, lowest degree first.
const ATAN_P: [f64; 10] = [
    -0.3333333333333325,
    0.19999999999897977,
    -0.1428571426602319,
    0.11111109631754096,
    -0.09090852402392093,
    0.07691052361250458,
    -0.066495841679067,
    0.057361513535040716,
    -0.04482739889921362,
    0.022742403291044978,
];

/// `atan u` for `|u| ≤ tan(π/8)` (slightly beyond is fine: rounding of `u`).
#[inline(always)]
fn atan_reduced(u: f64) -> f64 {
    let s = u * u;
    let mut p = ATAN_P[9];
    for c in ATAN_P[..9].iter().rev() {
        p = p * s + c;
    }
    u + u * (s * p)
}

/// The four-quadrant arctangent of `y/x`, in `[−π, π]`, within [`ATAN2_MAX_ABS`] of
/// `f64::atan2`; special values (zeros of either sign, infinities, NaN) as `f64::atan2`. See
/// the module docs.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (a, b) = if swap { (ax, ay) } else { (ay, ax) };
    // b is NaN, 0, ∞ or huge: the cold path (a NaN `a` propagates to the result here).
    if !(b > 0.0 && b < BIG) {
        return atan2_special(y, x);
    }
    let far = a > TAN_PI_8 * b;
    let (num, den, base) = if far {
        (a - b, a + b, FRAC_PI_4)
    } else {
        (a, b, 0.0)
    };
    let t = base + atan_reduced(num / den); // atan(a/b) ∈ [0, π/4]
    let t = if swap { FRAC_PI_2 - t } else { t };
    let t = if x < 0.0 { PI - t } else { t };
    t.copysign(y)
}

/// `2^1000`: below it `a + b` cannot overflow.
const BIG: f64 = f64::from_bits((1023 + 1000) << 52);

/// [`atan2`] when `max(|x|, |y|)` is 0, ∞, NaN or ≥ 2^1000.
#[cold]
#[inline(never)]
fn atan2_special(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let negative_x = x.is_sign_negative();
    let t = if x.is_nan() || y.is_nan() {
        return x + y;
    } else if ax == f64::INFINITY && ay == f64::INFINITY {
        if negative_x {
            3.0 * FRAC_PI_4
        } else {
            FRAC_PI_4
        }
    } else if ax == f64::INFINITY || (ax == 0.0 && ay == 0.0) {
        // atan2(±y, +∞) = ±0, atan2(±y, −∞) = ±π; the same for zeros: atan2(±0, ±0).
        if negative_x { PI } else { 0.0 }
    } else if ay == f64::INFINITY {
        FRAC_PI_2
    } else {
        // Both finite, the larger ≥ 2^1000: scale down (exactly, or into negligible underflow).
        let scale = f64::from_bits((1023 - 100) << 52);
        return atan2(y * scale, x * scale);
    };
    t.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two non-negative doubles (the subnormal
    /// spacing below 2^-1022; ∞ is one ulp above MAX).
    fn ulps(a: f64, b: f64) -> u64 {
        assert!(a >= 0.0 && b >= 0.0, "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// A reproducible stream of arbitrary bit patterns (splitmix64).
    fn patterns(n: usize) -> impl Iterator<Item = f64> {
        (0..n as u64).map(|i| f64::from_bits(crate::hash::splitmix64(i ^ 0x5eed)))
    }

    fn worst_exp(xs: impl Iterator<Item = f64>) -> (u64, f64) {
        let mut worst = (0, f64::NAN);
        for x in xs {
            let (fast, std) = (exp(x), x.exp());
            if std.is_nan() {
                assert!(fast.is_nan(), "exp({x:e}) = {fast:e}, expected NaN");
                continue;
            }
            let d = ulps(fast, std);
            if d > worst.0 || worst.1.is_nan() {
                worst = (d.max(worst.0), x);
            }
        }
        worst
    }

    #[test]
    fn exp_table_is_two_to_the_j_over_256() {
        for (j, &t) in EXP_TABLE.iter().enumerate() {
            let v = f64::from_bits(t.wrapping_add((j as u64) << 44));
            assert!(ulps(v, (j as f64 / 256.0).exp2()) <= 1, "entry {j}: {v}");
        }
        assert_eq!(f64::from_bits(EXP_TABLE[0]), 1.0);
        // The split of ln 2 / 256: the high part's product with any |kd| < 2^19 is exact.
        assert_eq!(LN2_HI_N.to_bits() & ((1 << 20) - 1), 0);
        assert!((LN2_HI_N + LN2_LO_N - std::f64::consts::LN_2 / 256.0).abs() < 1e-30);
    }

    #[test]
    fn exp_within_two_ulps_over_dense_grids() {
        // Every result range: overflow, normal, subnormal, underflow (step ≈ 1.5e-4).
        let n = 10_000_000;
        let grid = (0..=n).map(|i| -746.0 + 1456.0 * i as f64 / n as f64);
        let (d, x) = worst_exp(grid);
        assert!(d <= EXP_MAX_ULPS, "{d} ulps at x = {x:e}");
        // Where the model calls it: −r with r ∈ [0, 8] (r_v / r_c and beyond), step 8e-7.
        let (d, x) = worst_exp((0..=10_000_000).map(|i| -(i as f64) * 8e-7));
        assert!(d <= EXP_MAX_ULPS, "{d} ulps at x = {x:e}");
        // Tiny arguments of both signs, down to the smallest subnormal.
        let tiny = (0..1075).flat_map(|e| {
            let v = f64::from_bits(1) * (e as f64).exp2();
            [v, -v, v * 1.7, -v * 1.3]
        });
        assert_eq!(worst_exp(tiny).0, 0);
        // Arbitrary bit patterns (most are huge or tiny; NaNs are checked to stay NaN).
        let (d, x) = worst_exp(patterns(2_000_000));
        assert!(d <= EXP_MAX_ULPS, "{d} ulps at x = {x:e}");
        // Near the branch points of the reduction: multiples of ln 2 / 512.
        let near = (-140_000..140_000).flat_map(|k| {
            let x = k as f64 * (std::f64::consts::LN_2 / 512.0);
            [
                x,
                f64::from_bits(x.to_bits() + 1),
                f64::from_bits(x.to_bits() - 1),
            ]
        });
        let (d, x) = worst_exp(near.filter(|x| x.is_finite()));
        assert!(d <= EXP_MAX_ULPS, "{d} ulps at x = {x:e}");
    }

    #[test]
    fn exp_special_values_and_result_ranges() {
        assert!(exp(f64::NAN).is_nan());
        assert!(exp(-f64::NAN).is_nan());
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY).to_bits(), 0);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        assert_eq!(exp(f64::MAX), f64::INFINITY);
        assert_eq!(exp(f64::MIN).to_bits(), 0);
        // ln(MAX) ≈ 709.782712893384: just below is finite, just above overflows.
        assert!(exp(709.782).is_finite() && exp(709.782) > 1.79e308);
        assert_eq!(exp(709.783), f64::INFINITY);
        // The smallest subnormal, and the last x that rounds to it.
        assert_eq!(exp(-745.13).to_bits(), 1);
        assert_eq!(exp(-745.14).to_bits(), 0);
        let sub = exp(-720.0);
        assert!(sub > 0.0 && sub < f64::MIN_POSITIVE);
        assert!(ulps(sub, (-720.0f64).exp()) <= 1);
        // Just inside and outside the fast path agree with each other's neighbourhood.
        for x in [
            708.0,
            -708.0,
            708.000_000_000_1,
            -708.000_000_000_1,
            708.5,
            -708.5,
        ] {
            assert!(ulps(exp(x), x.exp()) <= EXP_MAX_ULPS, "x = {x}");
        }
    }

    fn check_atan2(y: f64, x: f64) -> f64 {
        let (fast, std) = (atan2(y, x), y.atan2(x));
        if std.is_nan() {
            assert!(fast.is_nan(), "atan2({y:e}, {x:e}) = {fast}, expected NaN");
            return 0.0;
        }
        // The sign is exact: atan2 carries the sign of y, also for zeros.
        assert_eq!(
            fast.is_sign_negative(),
            std.is_sign_negative(),
            "atan2({y:e}, {x:e}) = {fast:e}, std {std:e}"
        );
        (fast - std).abs()
    }

    #[test]
    fn atan2_within_bound_over_dense_grids() {
        let mut worst: f64 = 0.0;
        // Every direction (4M angles) at magnitudes from subnormal to beyond 2^1000.
        let n = 4_000_000;
        for i in 0..n {
            let theta = -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64;
            let (s, c) = theta.sin_cos();
            let r = [1.0, 1e-310, 3e-200, 1e-5, 7e4, 2e300][i % 6];
            worst = worst.max(check_atan2(s * r, c * r));
        }
        // Ratios y/x over many decades in every quadrant, and both magnitudes wildly apart.
        for e in -1100..1100 {
            for m in [
                1.0,
                1.25,
                1.999,
                0.414_213_562_373_095,
                0.414_213_562_373_096,
            ] {
                let q = m * (e as f64 / 4.0).exp2();
                for (y, x) in [
                    (q, 1.0),
                    (-q, 1.0),
                    (q, -1.0),
                    (-q, -1.0),
                    (1.0, q),
                    (-1.0, -q),
                ] {
                    worst = worst.max(check_atan2(y, x));
                }
            }
        }
        // Arbitrary bit patterns (pairs).
        let bits: Vec<f64> = patterns(2_000_000).collect();
        for p in bits.chunks(2) {
            worst = worst.max(check_atan2(p[0], p[1]));
        }
        // Near the octant boundaries |y| = |x| and |y| = tan(π/8) |x|.
        for k in 0..200_000 {
            let x = 1.0 + k as f64 * 1e-5;
            for y in [
                x,
                f64::from_bits(x.to_bits() + 1),
                TAN_PI_8 * x,
                TAN_PI_8 * x * (1.0 + 1e-15),
            ] {
                worst = worst.max(check_atan2(y, x)).max(check_atan2(-y, -x));
            }
        }
        assert!(worst <= ATAN2_MAX_ABS, "worst absolute error {worst:e}");
    }

    #[test]
    fn atan2_special_values_match_std_bit_for_bit() {
        let v = [
            0.0,
            -0.0,
            f64::from_bits(1),
            -f64::from_bits(1),
            1.0,
            -1.0,
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for &y in &v {
            for &x in &v {
                let (fast, std) = (atan2(y, x), y.atan2(x));
                if std.is_nan() {
                    assert!(fast.is_nan(), "atan2({y}, {x})");
                } else if y.is_infinite() || x.is_infinite() || y == 0.0 || x == 0.0 {
                    assert_eq!(fast.to_bits(), std.to_bits(), "atan2({y}, {x})");
                } else {
                    assert!((fast - std).abs() <= ATAN2_MAX_ABS, "atan2({y}, {x})");
                }
            }
        }
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(1.0, 1.0), FRAC_PI_4);
    }
}
