//! Bounds on every input: a flag, a scenario key or a message field outside its range is
//! refused with an error that names the field, the value and the allowed range.
//!
//! Every range is closed, `[min, max]`: a bound that must stay clear of zero (a speed-up,
//! a timeout) has a small positive minimum rather than an open end, so that the message
//! can say exactly what is allowed. NaN is within no range.

use std::fmt;
use std::ops::RangeInclusive;

/// A value outside its allowed range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutOfRange {
    /// The field, as the user wrote it: `--speedup`, `arena.height`, `robot_id`.
    pub field: String,
    pub value: String,
    /// The allowed range, as `[min, max]`.
    pub allowed: String,
}

impl fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} is outside the allowed range {}",
            self.field, self.value, self.allowed
        )
    }
}

impl std::error::Error for OutOfRange {}

/// `value` if it lies in `range`, else the error naming `field`, the value and the range.
pub fn within<T>(field: &str, value: T, range: RangeInclusive<T>) -> Result<T, OutOfRange>
where
    T: PartialOrd + fmt::Display,
{
    if range.contains(&value) {
        Ok(value)
    } else {
        Err(OutOfRange {
            field: field.to_owned(),
            value: readable(value.to_string()),
            allowed: format!("[{}, {}]", range.start(), range.end()),
        })
    }
}

/// A number as written, or in exponent form when that is far shorter (1e300 has 301
/// digits written out).
fn readable(written: String) -> String {
    match written.parse::<f64>() {
        Ok(number) if written.len() > 16 && number.is_finite() => {
            let short = format!("{number:e}");
            if short.len() < written.len() {
                short
            } else {
                written
            }
        }
        _ => written,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_in_range_pass_and_the_rest_name_field_value_and_range() {
        assert_eq!(within("--speedup", 8.0, 0.01..=1000.0), Ok(8.0));
        assert_eq!(within("count", 0usize, 0..=5), Ok(0));
        let error = within("--speedup", 1e-30, 0.01..=1000.0).unwrap_err();
        assert_eq!(
            error.to_string(),
            "--speedup: 1e-30 is outside the allowed range [0.01, 1000]"
        );
        let error = within("arena.height", f32::NAN, 0.5..=1000.0).unwrap_err();
        assert_eq!(error.value, "NaN");
        assert_eq!(error.allowed, "[0.5, 1000]");
        assert!(within("n", 6u32, 1..=5).is_err());
        assert_eq!(within("s", 1e300, 0.0..=10.0).unwrap_err().value, "1e300");
        assert_eq!(within("n", 12345u64, 0..=5).unwrap_err().value, "12345");
    }
}
