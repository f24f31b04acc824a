//! Numbers as trajectory.csv writes them, fast: exactly the text of Rust's
//! `Display` (`format!("{v}")`: the shortest digits that read back as the
//! same bits, never an exponent), from `ryu`'s shortest digits.
//!
//! `Display` of an `f64` cost about 200 ns here, most of a 10 000-vehicle
//! `sim`'s time; `ryu` finds the same shortest digits several times faster,
//! and only its layout differs (`1.0`, `-0.0`, `1e-7`, `1e16` against `1`,
//! `-0`, `0.0000001`, `10000000000000000`), which [`push_f64`] rewrites.
//!
//! They differ in one more way: when the value lies exactly half way between
//! two shortest candidates (`614348810519757.25`, say), `ryu` rounds to the
//! even digit and `Display` up. That needs a value whose exact decimal
//! expansion has at most 18 digits, one more than the shortest form: such a
//! value is written by `Display` itself. The tests compare the two on random
//! bit patterns, on ties and on every special case.

/// Appends `v` as `format!("{v}")` writes it.
pub(crate) fn push_f64(out: &mut Vec<u8>, v: f64) {
    let mut buf = ryu::Buffer::new();
    // NaN and the infinities: "NaN", "inf", "-inf", as Display writes them.
    let s = buf.format(v).as_bytes();
    if !v.is_finite() {
        out.extend_from_slice(s);
        return;
    }
    if exact_digits(v).is_some_and(|d| significant_digits(s) < d) {
        // Rounded from a short exact value: perhaps a tie (see above).
        use std::io::Write as _;
        let _ = write!(out, "{v}");
        return;
    }
    let (sign, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    if sign {
        out.push(b'-');
    }
    let Some(e) = s.iter().position(|&c| c == b'e') else {
        // "123.0" is "123"; anything else is Display's already.
        out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
        return;
    };
    let (mantissa, exponent) = (&s[..e], &s[e + 1..]);
    let exponent: i64 = std::str::from_utf8(exponent)
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(0);
    // The digits without their point, and where the point goes among them.
    let point = mantissa.iter().position(|&c| c == b'.');
    let int_len = point.unwrap_or(mantissa.len()) as i64;
    let digits = mantissa.iter().copied().filter(|&c| c != b'.');
    let digits: Vec<u8> = digits.collect();
    let at = int_len + exponent;
    let zeros = |out: &mut Vec<u8>, n: i64| out.extend(std::iter::repeat_n(b'0', n as usize));
    if at <= 0 {
        out.extend_from_slice(b"0.");
        zeros(out, -at);
        out.extend_from_slice(&digits);
    } else if at as usize >= digits.len() {
        out.extend_from_slice(&digits);
        zeros(out, at - digits.len() as i64);
    } else {
        let (int, frac) = digits.split_at(at as usize);
        out.extend_from_slice(int);
        out.push(b'.');
        out.extend_from_slice(frac);
    }
}

/// How many significant decimal digits `v`'s exact value has, if at most 18.
fn exact_digits(v: f64) -> Option<u32> {
    const LIMIT: u128 = 1_000_000_000_000_000_000;
    let bits = v.to_bits();
    let (exp_bits, frac) = ((bits >> 52) & 0x7ff, bits & ((1 << 52) - 1));
    let (mut m, mut e) = if exp_bits == 0 {
        (frac, -1074)
    } else {
        (frac | (1 << 52), exp_bits as i32 - 1075)
    };
    if m == 0 {
        return Some(1);
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    let mut n: u128 = if e >= 0 {
        if e > 60 {
            return None;
        }
        u128::from(m) << e
    } else {
        let k = e.unsigned_abs();
        if k > 27 {
            return None;
        }
        u128::from(m) * 5u128.pow(k)
    };
    if n >= LIMIT {
        return None;
    }
    while n.is_multiple_of(10) {
        n /= 10;
    }
    Some(n.checked_ilog10().unwrap_or(0) + 1)
}

/// The significant digits of `ryu`'s text of a finite number.
fn significant_digits(s: &[u8]) -> u32 {
    let end = s.iter().position(|&c| c == b'e').unwrap_or(s.len());
    // Among the digits (the point skipped): the first and last that are not 0.
    let (mut first, mut last, mut k) = (None, 0, 0);
    for &c in s[..end].iter().filter(|c| c.is_ascii_digit()) {
        if c != b'0' {
            first.get_or_insert(k);
            last = k;
        }
        k += 1;
    }
    first.map_or(1, |a| last - a + 1)
}

/// Appends `v` in decimal.
pub(crate) fn push_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn text(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).expect("ASCII")
    }

    #[test]
    fn special_values_are_written_as_display_writes_them() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.5,
            1e-5,
            1e-6,
            1e-7,
            1.5e-7,
            123_456.789,
            1e15,
            1e16,
            1.25e16,
            9_007_199_254_740_993.0,
            1e21,
            1e22,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            5e-324,
            -5e-324,
            std::f64::consts::PI,
            // Exactly half way between two shortest forms: Display rounds up.
            f64::from_bits(14051642028252735082),
            -(614_348_810_519_757.0 + 0.25),
            2f64.powi(50) + 0.375,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in values {
            assert_eq!(text(v), format!("{v}"), "{v:e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn any_bit_pattern_is_written_as_display_writes_it(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assert_eq!(text(v), format!("{v}"));
        }

        #[test]
        fn a_run_s_numbers_are_written_as_display_writes_them(v in -1e4f64..1e4, k in -12i32..4) {
            let v = v * 10f64.powi(k);
            prop_assert_eq!(text(v), format!("{v}"));
        }

        #[test]
        fn short_exact_values_and_their_ties_are_written_as_display_writes_them(
            a in 0u64..(1 << 53),
            j in 0i32..12,
        ) {
            let v = a as f64 * 2f64.powi(-j);
            prop_assert_eq!(text(v), format!("{v}"));
            prop_assert_eq!(text(-v), format!("{}", -v));
        }

        #[test]
        fn ids_are_written_as_display_writes_them(v in any::<u32>()) {
            let mut out = Vec::new();
            push_u32(&mut out, v);
            prop_assert_eq!(String::from_utf8(out).expect("ASCII"), v.to_string());
        }
    }
}
