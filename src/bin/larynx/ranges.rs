//! Range checks of the command line, done by clap while parsing: a value
//! outside its range is refused with a message that names the flag and the
//! allowed range, exit code 2, before anything runs or is written.
//!
//! Integers use clap's own ranged parsers ([`int`]); finite `f64` ranges
//! with open or closed ends use [`real`].

use clap::builder::TypedValueParser;

/// One end of a real range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The end value is allowed (`[` or `]`).
    Closed(f64),
    /// The end value is not allowed (`(` or `)`); ±∞ for no bound.
    Open(f64),
}

/// A finite `f64` in a range (the parser of [`real`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealRange {
    lo: End,
    hi: End,
}

impl RealRange {
    /// Whether `v` is finite and inside the range.
    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.lo {
            End::Closed(a) => v >= a,
            End::Open(a) => v > a,
        };
        let hi = match self.hi {
            End::Closed(b) => v <= b,
            End::Open(b) => v < b,
        };
        v.is_finite() && lo && hi
    }

    /// The range in words: `a finite number in (0, 1e10]`.
    pub fn describe(&self) -> String {
        let (l, a) = match self.lo {
            End::Closed(a) => ("[", a),
            End::Open(a) => ("(", a),
        };
        let (r, b) = match self.hi {
            End::Closed(b) => ("]", b),
            End::Open(b) => (")", b),
        };
        let num = |x: f64| {
            if x.is_infinite() {
                if x > 0.0 { "∞" } else { "-∞" }.to_string()
            } else {
                x.to_string()
            }
        };
        format!("a finite number in {l}{}, {}{r}", num(a), num(b))
    }

    fn check(&self, text: &str) -> Result<f64, String> {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| format!("not a number (allowed: {})", self.describe()))?;
        if self.contains(v) {
            Ok(v)
        } else {
            Err(format!("allowed: {}", self.describe()))
        }
    }
}

impl TypedValueParser for RealRange {
    type Value = f64;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<f64, clap::Error> {
        let text = value.to_string_lossy();
        self.check(&text).map_err(|why| {
            let flag = arg.map_or_else(|| "...".to_string(), |a| a.to_string());
            clap::Error::raw(
                clap::error::ErrorKind::ValueValidation,
                format!("invalid value '{text}' for '{flag}': {why}\n"),
            )
            .with_cmd(cmd)
        })
    }
}

/// A finite `f64` between `lo` and `hi`.
pub fn real(lo: End, hi: End) -> RealRange {
    RealRange { lo, hi }
}

/// A `usize` in `range` (clap's ranged `u64` parser, whose message names the
/// flag and the range: `0 is not in 1..=6`).
pub fn int(range: impl std::ops::RangeBounds<u64>) -> impl TypedValueParser<Value = usize> {
    clap::value_parser!(u64)
        .range(range)
        .map(|v| usize::try_from(v).expect("the ranges fit in usize"))
}

#[cfg(test)]
mod tests {
    use super::End::{Closed, Open};
    use super::*;

    #[test]
    fn ends_are_open_or_closed_and_values_finite() {
        let r = real(Open(0.0), Closed(1e10));
        assert!(!r.contains(0.0) && r.contains(1e-300) && r.contains(1e10));
        assert!(!r.contains(1.0000001e10) && !r.contains(f64::NAN));
        let r = real(Closed(0.0), Open(f64::INFINITY));
        assert!(r.contains(0.0) && r.contains(1e300) && !r.contains(f64::INFINITY));
        assert_eq!(r.describe(), "a finite number in [0, ∞)");
        assert_eq!(
            real(Open(-1.0), Open(0.5)).describe(),
            "a finite number in (-1, 0.5)"
        );
        assert!(real(Closed(1e-3), Closed(17.0)).check("1e-3").is_ok());
        assert!(real(Closed(1e-3), Closed(17.0)).check("x").is_err());
    }
}
