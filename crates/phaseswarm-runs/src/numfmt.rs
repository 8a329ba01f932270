//! Fast CSV number formatting: the shortest decimal that round-trips, laid out as Python's
//! `repr` lays out a float — plain (as Rust's `{}` writes it: `0.00012`, `1234500`, `1.5`, `-0`)
//! when the decimal exponent is from −4 to 15, and in exponent form beyond that (`1e-05`,
//! `2.5e-08`, `-3.7e-310`, `1e+16`), so a tiny or subnormal value is a short cell instead of
//! hundreds of zeros. Every CSV file phaseswarm writes uses it.
//!
//! Going through `core::fmt` costs about a thousand instructions per number (Grisu plus the
//! formatting machinery), the largest single cost of writing `trajectories.csv`. Here the
//! shortest digits come from `zmij` (Schubfach: shortest, correctly rounded, ties to even at the
//! interval ends, the same specification Rust's Grisu/Dragon implementation meets), and are then
//! re-laid out. The one difference from `core::fmt`'s digits is the exact tie: when `v` lies
//! exactly halfway between the two closest shortest candidates, zmij rounds to even and
//! `core::fmt` rounds up (away from zero); see `tie_rounds_up`. We keep `core::fmt`'s digits.
//! `tests::matches_reference_*` check the text against `format!("{}")` (plain range) and
//! `format!("{:e}")` (exponent range) on edge cases and millions of random values, and that it
//! parses back to the same bits.

/// Decimal exponents (of the leading digit) written without an exponent: Python's `repr` range.
const PLAIN_EXP: std::ops::RangeInclusive<i32> = -4..=15;

/// Append `v` to `out` in its shortest round-trip form (see the module documentation; `inf`,
/// `-inf` and `NaN` as `core::fmt` spells them).
#[inline]
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    // The common case: no possible tie, and zmij writes its plain decimal form, which is
    // `Display`'s layout but for the `.0` zmij puts after an integer. zmij writes the plain
    // form when the shortest decimal's leading digit is at 10^-5 to 10^15. For
    // 1e-4 ≤ |v| < 1e15 it is, and in the plain range: the shortest decimal rounds to v, and
    // rounding is monotone, so it lies in [10^-4, 10^15) as v does (1e-4 is the double nearest
    // 10^-4, which is also the shortest decimal of that double; 1e15 is exact). Everything else,
    // out of line.
    if (1e-4..1e15).contains(&v.abs()) && !may_be_tie(v) {
        let mut buf = zmij::Buffer::new();
        let s = buf.format_finite(v).as_bytes();
        out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
    } else {
        push_f64_other(out, v);
    }
}

/// `-?D[.DDD]e±XX`, the exponent with a sign and at least two digits (Python's layout).
fn push_exponent_form(out: &mut Vec<u8>, neg: bool, lead: u8, frac: &[u8], exp: i32) {
    if neg {
        out.push(b'-');
    }
    out.push(lead);
    if !frac.is_empty() {
        out.push(b'.');
        out.extend_from_slice(frac);
    }
    out.push(b'e');
    out.push(if exp < 0 { b'-' } else { b'+' });
    let a = exp.unsigned_abs();
    if a < 10 {
        out.push(b'0');
    }
    push_usize(out, a as usize);
}

/// [`push_f64`] for the values its fast path leaves: non-finite, exponent form, possible ties.
#[inline(never)]
fn push_f64_other(out: &mut Vec<u8>, v: f64) {
    if !v.is_finite() {
        // Rare: let core::fmt spell `inf`/`NaN`.
        out.extend_from_slice(format!("{v}").as_bytes());
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(v).as_bytes();
    if !may_be_tie(v) {
        // An exponent is at most `e-324`: look for the `e` among the last five bytes only.
        let e_at = (s.len().saturating_sub(5)..s.len()).find(|&k| s[k] == b'e');
        match e_at {
            // zmij's plain form in our plain range (1e15 ≤ |v| < 1e16, or zero).
            None if v == 0.0 || v.abs() >= 1e-4 => {
                out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
                return;
            }
            // Its plain form at 10^-5 ≤ |v| < 10^-4: ours is the exponent form (general path).
            None => {}
            Some(k) if push_zmij_exponent(out, &s[..k], &s[k + 1..]) => return,
            Some(_) => {}
        }
    }
    push_general(out, v, s);
}

/// zmij's exponent form `-?D[.DDD]e±XX` (|v| < 1e-5 or ≥ 1e16, outside the plain range) in
/// ours, the fraction's trailing zeros dropped; false when it is not that form (never seen).
fn push_zmij_exponent(out: &mut Vec<u8>, m: &[u8], exp: &[u8]) -> bool {
    let (neg, mant) = match m.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, m),
    };
    let frac = mant.get(2..).unwrap_or(&[]);
    let mut nz = frac.len();
    while nz > 0 && frac[nz - 1] == b'0' {
        nz -= 1;
    }
    let exp = parse_exp(exp);
    if mant.first().is_some_and(|&c| c != b'0') && !PLAIN_EXP.contains(&exp) {
        push_exponent_form(out, neg, mant[0], &frac[..nz], exp);
        return true;
    }
    false
}

/// The general layout from zmij's text `s` of `v`, with `core::fmt`'s choice at exact ties.
fn push_general(out: &mut Vec<u8>, v: f64, s: &[u8]) {
    // zmij writes `-?D[.DDD][e±XX]` or a plain decimal `-?DDD.DDD` (always with a point).
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    // Split off the exponent.
    let (mant, exp10) = match s.iter().position(|&c| c == b'e') {
        Some(k) => (&s[..k], parse_exp(&s[k + 1..])),
        None => (s, 0),
    };
    // Digits without the point; `point` = digits before the point in `mant`.
    let mut digits = [0u8; 32];
    let mut n = 0;
    let mut point = mant.len();
    for (k, &c) in mant.iter().enumerate() {
        if c == b'.' {
            point = k;
        } else {
            digits[n] = c;
            n += 1;
        }
    }
    // Value = 0.d1 d2 … dn × 10^e with d1 ≠ 0: strip leading zeros (moving the point) and
    // trailing zeros (which do not move it).
    let mut e = point as i32 + exp10;
    let mut first = 0;
    while first < n && digits[first] == b'0' {
        first += 1;
        e -= 1;
    }
    while n > first && digits[n - 1] == b'0' {
        n -= 1;
    }
    if n > first {
        match tie_rounds_up(v, &digits[first..n], e) {
            // The tie is at the last digit, which is even (zmij chose the even neighbour):
            // adding 1 never carries.
            Some(0) => digits[n - 1] += 1,
            // The tie is `shift` digits further (zmij's trailing zeros were dropped): the upper
            // neighbour is the digits, shift − 1 zeros and a 1.
            Some(shift) => {
                let shift = shift as usize;
                digits[n..n + shift - 1].fill(b'0');
                digits[n + shift - 1] = b'1';
                n += shift;
            }
            None => {}
        }
    }
    if neg {
        out.push(b'-');
    }
    let d = &digits[first..n];
    if d.is_empty() {
        // ±0.
        out.push(b'0');
        return;
    }
    if !PLAIN_EXP.contains(&(e - 1)) {
        push_exponent_form(out, false, d[0], &d[1..], e - 1);
        return;
    }
    // The layout of core::fmt's `to_shortest_str` with no minimum of fractional digits.
    if e <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-e) as usize, b'0');
        out.extend_from_slice(d);
    } else if (e as usize) < d.len() {
        out.extend_from_slice(&d[..e as usize]);
        out.push(b'.');
        out.extend_from_slice(&d[e as usize..]);
    } else {
        out.extend_from_slice(d);
        out.resize(out.len() + (e as usize - d.len()), b'0');
    }
}

/// `v = m · 2^q` with `m` odd (`None` for zero).
#[inline]
fn odd_significand(v: f64) -> Option<(u64, i32)> {
    let bits = v.to_bits();
    let (exp_bits, frac) = (((bits >> 52) & 0x7ff) as i32, bits & ((1u64 << 52) - 1));
    let (m, q) = if exp_bits == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp_bits - 1075)
    };
    if m == 0 {
        return None;
    }
    let tz = m.trailing_zeros();
    Some((m >> tz, q + tz as i32))
}

/// A cheap necessary condition for [`tie_rounds_up`] (see there): with `E = q + 1`, a tie needs
/// `m · 5^(−E) = 2D + 1 < 2 · 10^17` (D has at most 17 digits), so `E ≥ −25`, or
/// `5^E ≤ m < 2^53`, so `E ≤ 22`. Typical values (53 significant bits) fail it at once.
#[inline]
fn may_be_tie(v: f64) -> bool {
    odd_significand(v).is_some_and(|(_, q)| (-25..=22).contains(&(q + 1)))
}

/// Whether `|v|` is exactly halfway between the decimal `0.d × 10^e` (zmij's choice, with its
/// last digit even) and the next decimal at some digit position, in which case `core::fmt`
/// prints the upper one; returns that position as the number of digits after `d`'s last one.
///
/// Write `|v| = m · 2^q` with `m` odd. The tie value at digit position `10^E` is
/// `(D + ½) · 10^E = (2D + 1) · 5^E · 2^(E − 1)` with `2D + 1` odd, so it can equal `v` only for
/// `E = q + 1`, and then `m = (2D + 1) · 5^E` (`E ≥ 0`) or `m · 5^(−E) = 2D + 1` (`E < 0`),
/// where `D` is the digits scaled to that position (which must be whole: zmij's digits end at or
/// before it). Exact integer arithmetic; a product that overflows cannot be equal.
fn tie_rounds_up(v: f64, d: &[u8], e: i32) -> Option<i32> {
    let (m, q) = odd_significand(v)?;
    let big_e = q + 1;
    // D = digits × 10^(e − len − E): whole only if the exponent is ≥ 0.
    let shift = e - d.len() as i32 - big_e;
    // `core::fmt` would print D + 1, which as a shortest representation has at most 17 digits.
    if shift < 0 || d.len() as i32 + shift > 17 {
        return None;
    }
    let last_even = (d[d.len() - 1] - b'0') % 2 == 0;
    if shift == 0 && !last_even {
        return None;
    }
    let big_d = d
        .iter()
        .try_fold(0u128, |acc, &c| {
            acc.checked_mul(10)?.checked_add(u128::from(c - b'0'))
        })?
        .checked_mul(10u128.pow(shift as u32))?;
    let odd = big_d.checked_mul(2)?.checked_add(1)?;
    let tie = if big_e >= 0 {
        odd.checked_mul(5u128.checked_pow(big_e as u32)?)? == u128::from(m)
    } else {
        5u128
            .checked_pow((-big_e) as u32)?
            .checked_mul(u128::from(m))?
            == odd
    };
    tie.then_some(shift)
}

/// The exponent after `e` in zmij's output (`+07`, `-123`, `5`).
fn parse_exp(s: &[u8]) -> i32 {
    let (sign, digits) = match s.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, s),
    };
    sign * digits
        .iter()
        .fold(0i32, |acc, &c| acc * 10 + i32::from(c - b'0'))
}

/// A CSV cell: [`push_f64`] for finite values, nothing for `inf`/`NaN` (an empty cell).
#[inline]
pub fn push_cell(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        push_f64(out, v);
    }
}

/// Append an unsigned integer in decimal (as `{}` writes it).
#[inline]
pub fn push_usize(out: &mut Vec<u8>, mut v: usize) {
    let mut tmp = [0u8; 20];
    let mut k = tmp.len();
    loop {
        k -= 1;
        tmp[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&tmp[k..]);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fast(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).unwrap()
    }

    /// The reference text: `format!("{}")` in the plain range, `format!("{:e}")` (the same
    /// shortest digits) with Python's exponent layout beyond it.
    fn reference(v: f64) -> String {
        let sci = format!("{v:e}");
        let Some((mant, exp)) = sci.split_once('e') else {
            return format!("{v}"); // inf, NaN
        };
        let exp: i32 = exp.parse().unwrap();
        if v == 0.0 || PLAIN_EXP.contains(&exp) {
            format!("{v}")
        } else {
            format!("{mant}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
        }
    }

    fn check(v: f64) {
        let text = fast(v);
        assert_eq!(text, reference(v), "bits {:#018x}", v.to_bits());
        if v.is_finite() {
            // The exact round trip, in Rust and in the form every CSV reader accepts.
            let back: f64 = text.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{text} does not parse back");
        }
    }

    #[test]
    fn exponent_form_beyond_the_plain_range() {
        for (v, text) in [
            (1e-5, "1e-05"),
            (-2.5e-8, "-2.5e-08"),
            (5e-324, "5e-324"),
            (1.2345e-310, "1.2345e-310"),
            (1e16, "1e+16"),
            (1.5e300, "1.5e+300"),
            (123456789012345680.0, "1.2345678901234568e+17"),
            (9.999999999999999e-5, "9.999999999999999e-05"),
            // The plain range keeps its text.
            (1e-4, "0.0001"),
            (0.00012, "0.00012"),
            (1e15, "1000000000000000"),
            (9007199254740992.0, "9007199254740992"),
            (0.30000000000000004, "0.30000000000000004"),
            (-0.0, "-0"),
            (0.0, "0"),
        ] {
            assert_eq!(fast(v), text);
        }
        // A subnormal velocity is a short cell, not hundreds of zeros.
        assert!(fast(f64::from_bits(0x000F_FFFF_FFFF_FFFF)).len() < 26);
    }

    #[test]
    fn matches_reference_on_edge_cases() {
        let cases = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.2 + 0.1,
            1.5,
            10.0,
            100.0,
            1e7,
            1e15,
            1e16,
            1e17,
            1.2345e21,
            1e22,
            1e23,
            123456789012345680.0,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::from_bits(0x000F_FFFF_FFFF_FFFF), // largest subnormal
            1e-5,
            1e-7,
            0.000123,
            9.999999999999999e-5,
            std::f64::consts::PI,
            -std::f64::consts::E,
            0.02,
            199.98,
            0.30000000000000004,
            4.35,
            2.5e-8,
            f64::EPSILON,
            9007199254740992.0,
            9007199254740994.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for v in cases {
            check(v);
        }
        for k in -330..=310 {
            check(10f64.powi(k));
            check(-1.7 * 10f64.powi(k));
            check(2f64.powi(k.clamp(-1074, 1023)));
        }
    }

    /// A small deterministic generator (SplitMix64).
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn matches_reference_on_random_bit_patterns() {
        let mut st = 1u64;
        for _ in 0..300_000 {
            check(f64::from_bits(next(&mut st)));
        }
    }

    /// Doubles with few significant bits: exactly representable in few decimal digits, where
    /// ties between two shortest candidates occur.
    #[test]
    fn matches_reference_on_short_mantissas() {
        let mut st = 3u64;
        for _ in 0..400_000 {
            let bits = 1 + next(&mut st) % 53;
            let m = (next(&mut st) >> (64 - bits)) | 1;
            let q = (next(&mut st) % 200) as i32 - 120;
            let v = m as f64 * 2f64.powi(q);
            check(v);
            check(-v);
        }
    }

    /// The long version of the randomized checks (`cargo test --release -- --ignored numfmt`).
    #[test]
    #[ignore = "long: 40 million values"]
    fn matches_reference_on_many_values() {
        let mut st = 4u64;
        for _ in 0..10_000_000 {
            check(f64::from_bits(next(&mut st)));
            let bits = 1 + next(&mut st) % 53;
            let m = (next(&mut st) >> (64 - bits)) | 1;
            let q = (next(&mut st) % 1100) as i32 - 1074;
            let v = m as f64 * 2f64.powi(q);
            check(v);
            let u = (next(&mut st) >> 11) as f64 / (1u64 << 53) as f64;
            check(u * 32.0 - 16.0);
            check((u - 0.5) * 1e-3);
        }
    }

    /// Values like those a run writes: positions, velocities, phases, inputs, times.
    #[test]
    fn matches_reference_on_simulation_like_values() {
        let mut st = 2u64;
        for k in 0..300_000u64 {
            let u = (next(&mut st) >> 11) as f64 / (1u64 << 53) as f64;
            let scale = [1e-9, 1e-3, 0.1, 1.0, 16.0, 250.0, 1e6][(k % 7) as usize];
            check((u - 0.5) * scale);
            // Times k·Tc, as series.csv writes them.
            check(k as f64 * 0.02);
        }
    }

    #[test]
    fn cells_and_integers() {
        let mut out = Vec::new();
        push_cell(&mut out, f64::INFINITY);
        push_cell(&mut out, f64::NAN);
        assert!(out.is_empty());
        push_cell(&mut out, 0.5);
        out.push(b',');
        for v in [0usize, 7, 10, 19, 123_456, usize::MAX] {
            push_usize(&mut out, v);
            out.push(b',');
        }
        assert_eq!(
            String::from_utf8(out).unwrap(),
            format!("0.5,0,7,10,19,123456,{},", usize::MAX)
        );
    }
}
