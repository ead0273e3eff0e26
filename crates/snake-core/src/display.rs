//! Numbers in messages: short, exact, and readable at any magnitude.

use std::fmt;

/// Displays an f64 as the shortest text that reads back to it, in plain
/// notation for moderate magnitudes (`60`, `0.01`, `41.150000000000006`) and
/// in scientific notation outside 1e-5 ≤ |v| < 1e16 (`1e300`,
/// `3.8650446943785614e-14`), where plain notation runs to hundreds of
/// digits; `nan`, `inf`, `-inf` as TOML spells them.
#[derive(Clone, Copy)]
pub struct Compact(pub f64);

impl fmt::Display for Compact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v.is_nan() {
            f.write_str("nan")
        } else if v.is_infinite() {
            f.write_str(if v > 0.0 { "inf" } else { "-inf" })
        } else if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// Displays a count computed in floating point (samples, steps): the
/// rounded integer up to 1e15, beyond that three significant digits
/// (`6.00e300`).
#[derive(Clone, Copy)]
pub struct Count(pub f64);

impl fmt::Display for Count {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_finite() && self.0.abs() < 1e15 {
            write!(f, "{:.0}", self.0)
        } else {
            write!(f, "{:.2e}", self.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_is_short_and_reads_back() {
        for (v, text) in [
            (60.0, "60"),
            (0.01, "0.01"),
            (-2.5, "-2.5"),
            (0.0, "0"),
            (1e300, "1e300"),
            (1e-300, "1e-300"),
            (3.8650446943785614e-14, "3.8650446943785614e-14"),
            (1e16, "1e16"),
            (123456789.0, "123456789"),
            (f64::NAN, "nan"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(Compact(v).to_string(), text);
        }
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..10_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = f64::from_bits(state);
            if v.is_finite() {
                let text = Compact(v).to_string();
                assert!(text.len() <= 24, "{text}");
                assert_eq!(
                    text.parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{text}"
                );
            }
        }
    }

    #[test]
    fn counts() {
        assert_eq!(Count(6001.0).to_string(), "6001");
        assert_eq!(Count(6e300).to_string(), "6.00e300");
    }
}
