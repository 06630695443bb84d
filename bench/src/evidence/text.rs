//! The number text of `signals.csv`: what `format!("{v}")` writes for an `f64` (the shortest
//! digits that read back to the same value, no exponent, `-0`, `NaN`, `inf`), at a fraction of
//! its cost.
//!
//! Why: a run writes 26 values every 10 ms, and core's `Display` (Grisu with a Dragon fallback,
//! through `fmt::write`) cost about 680 instructions a value, more than the plant's step per
//! recorded row. Integral values (states, flags, zeros: about half of a row) are written from an
//! integer; the others take ryu's shortest digits, re-laid out without an exponent when ryu chose
//! one. The text is `Display`'s byte for byte but in one case: when the value lies exactly halfway
//! between two shortest digit strings (it happens for some values above 10¹⁴ with few binary
//! fractional digits), ryu and core may pick different last digits; both read back to the value.
//! ECE-15's signals.csv is byte-identical with the two.

use dbc::candump::push_decimal;

/// Integral magnitudes below this are exact in an `f64` and written as integers.
const EXACT_INTEGER: f64 = 9_007_199_254_740_992.0; // 2^53

/// Appends `v` as `Display` writes it.
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    if !v.is_finite() {
        out.extend_from_slice(if v.is_nan() {
            b"NaN"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if v.is_sign_negative() {
        out.push(b'-');
    }
    let a = v.abs();
    if a < EXACT_INTEGER && a.fract() == 0.0 {
        push_decimal(out, a as u64);
        return;
    }
    let mut buf = ryu::Buffer::new();
    let s = buf.format_finite(a).as_bytes();
    match s.iter().position(|&c| c == b'e') {
        // ryu writes large integral values as `9007199254740992.0`; Display has no `.0`.
        None => out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s)),
        Some(e) => push_plain(out, &s[..e], &s[e + 1..]),
    }
}

/// Lays out ryu's `d[.ddd]e±x` without an exponent, as `Display` does.
fn push_plain(out: &mut Vec<u8>, mantissa: &[u8], exponent: &[u8]) {
    let (neg, digits_of_exp) = match exponent.first() {
        Some(b'-') => (true, &exponent[1..]),
        _ => (false, exponent),
    };
    let exp = digits_of_exp.iter().fold(0usize, |e, &c| e * 10 + usize::from(c - b'0'));
    let mut digits = [0u8; 24];
    let mut n = 0;
    for &c in mantissa.iter().filter(|c| c.is_ascii_digit()) {
        if n < digits.len() {
            digits[n] = c;
            n += 1;
        }
    }
    let digits = &digits[..n];
    if neg {
        // 0.000ddd: the first digit sits `exp` places after the point.
        out.extend_from_slice(b"0.");
        out.resize(out.len() + exp - 1, b'0');
        out.extend_from_slice(digits);
    } else if digits.len() > exp + 1 {
        out.extend_from_slice(&digits[..=exp]);
        out.push(b'.');
        out.extend_from_slice(&digits[exp + 1..]);
    } else {
        out.extend_from_slice(digits);
        out.resize(out.len() + exp + 1 - digits.len(), b'0');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).expect("ASCII")
    }

    #[test]
    fn edge_values_read_as_display_writes_them() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -3.0,
            0.1,
            1e-7,
            -2.5e-12,
            1.5e16,
            1e21,
            123_456_789.125,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            EXACT_INTEGER,
            EXACT_INTEGER - 1.0,
            30.475_986_277_873_073,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(text(v), format!("{v}"), "{v:e}");
        }
    }

    /// The text reads back to `v` and is Display's, or differs from it only in the last digit, by
    /// one, where both are shortest (an exact tie between two digit strings).
    fn same_as_display(v: f64) -> Result<(), proptest::test_runner::TestCaseError> {
        let (got, want) = (text(v), format!("{v}"));
        if got == want {
            return Ok(());
        }
        proptest::prop_assert_eq!(got.parse::<f64>().ok().map(f64::to_bits), Some(v.to_bits()), "{}", got);
        proptest::prop_assert_eq!(got.len(), want.len(), "{} vs {}", got, want);
        let split = got.len() - 1;
        proptest::prop_assert_eq!(&got[..split], &want[..split], "{} vs {}", got, want);
        let (a, b) = (got.as_bytes()[split], want.as_bytes()[split]);
        proptest::prop_assert!(a.abs_diff(b) == 1, "{} vs {}", got, want);
        Ok(())
    }

    #[test]
    fn an_exact_tie_may_end_on_another_digit_but_reads_back() {
        // 189658421844392.625 exactly: .62 and .63 are equally near and both shortest.
        let v = f64::from_bits(4_820_417_071_158_080_788);
        same_as_display(v).unwrap();
    }

    proptest::proptest! {
        #[test]
        fn any_bit_pattern_reads_as_display_writes_it(bits in proptest::num::u64::ANY) {
            same_as_display(f64::from_bits(bits))?;
        }

        #[test]
        fn values_of_every_magnitude_read_as_display_writes_them(m in -1.0f64..1.0, e in -30i32..30) {
            same_as_display(m * 10f64.powi(e))?;
        }

        #[test]
        fn values_with_few_decimals_read_as_display_writes_them(cents in -10_000_000_000i64..10_000_000_000) {
            same_as_display(cents as f64 / 100.0)?;
        }
    }
}
