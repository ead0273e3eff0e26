//! Integer keys that also accept integral floats (`links = 10.0`, common
//! from numpy), refusing a fraction in plain words.

use super::*;

/// The text of a refused integer: "must be an integer, not 10.5".
fn not_integer(shown: &str) -> String {
    format!("must be an integer, not {shown}")
}

/// An integral float as an integer, or the reason it is not one (a
/// fraction, infinite or NaN, or beyond ±2⁶³).
pub fn integral_float(v: f64) -> Result<i64, String> {
    // 2⁶³ is exactly representable; every float below it in magnitude
    // with no fraction converts exactly.
    const LIMIT: f64 = 9_223_372_036_854_775_808.0;
    if v.is_finite() && v.fract() == 0.0 && v.abs() < LIMIT {
        Ok(v as i64)
    } else {
        Err(not_integer(&fmt_f64(v)))
    }
}

struct IntegerVisitor;

impl serde::de::Visitor<'_> for IntegerVisitor {
    type Value = i64;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an integer")
    }

    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<i64, E> {
        Ok(v)
    }

    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<i64, E> {
        i64::try_from(v).map_err(|_| E::custom(format!("{v} is too large")))
    }

    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<i64, E> {
        integral_float(v).map_err(E::custom)
    }

    fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<i64, E> {
        Err(E::custom(not_integer(&v.to_string())))
    }

    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<i64, E> {
        Err(E::custom(not_integer(&format!("the string \"{v}\""))))
    }
}

/// Serde helper for an integer key (i64): an integer, or a float with no
/// fractional part (`10.0` reads as 10); `10.5` is refused with "must be
/// an integer, not 10.5".
pub fn integer<'de, D: serde::Deserializer<'de>>(d: D) -> Result<i64, D::Error> {
    d.deserialize_any(IntegerVisitor)
}

/// [`integer`] for an optional key (present: `Some`).
pub fn optional_integer<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<i64>, D::Error> {
    integer(d).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_floats_convert_and_fractions_do_not() {
        assert_eq!(integral_float(10.0), Ok(10));
        assert_eq!(integral_float(-3.0), Ok(-3));
        assert_eq!(integral_float(-0.0), Ok(0));
        assert_eq!(
            integral_float(10.5),
            Err("must be an integer, not 10.5".to_string())
        );
        assert!(integral_float(f64::NAN).is_err());
        assert!(integral_float(f64::INFINITY).is_err());
        assert!(integral_float(1e19).is_err());
        assert_eq!(integral_float(2f64.powi(62)), Ok(1 << 62));
    }
}
