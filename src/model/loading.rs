//! Laryngoscopy load curves: the force on the blade as a function of time.
//!
//! # The paper's loading
//! Rodrigues, Gillies and Charters, section 4: "The duration of our
//! laryngoscopic experiments was close to 17 s with a peak force value
//! achieving the best possible view approximately at 11 s." The loading
//! curves combine "typical raw data of forces on the tongue" (Bucx et al. 1994)
//! with the peak forces of Bishop et al. (1992), Bucx et al. (1992, 1994),
//! Hastings et al. (1996) and McCoy et al. (1995) (its Fig. 6); Fig. 7 is "a
//! smoothed example of one of those loading curves, as measured by Bucx et
//! al."; "all the other loading curves are normalised so that the peak force
//! is at 11 s and the total time is 17 s". The view is read at the peak.
//!
//! # The shape used here — a model, not a digitisation
//! Fig. 7 is not available, so its *described* shape is modelled by a smooth
//! rise from 0 to the peak at t_p = 11 s and a smooth fall back to 0 at
//! t_e = 17 s ([`paper_shape`]):
//!
//! f(t) = cos²(π (t_p − t) / (2 t_p)) = sin²(π t / 22) for 0 ≤ t ≤ t_p,
//! f(t) = cos²(π (t − t_p) / (2 (t_e − t_p))) = cos²(π (t − 11) / 12) for
//! t_p ≤ t ≤ t_e, and f = 0 outside [0, t_e].
//!
//! f(t_p) = 1 exactly; f′(t) = (π / 22) sin(π t / 11) on the rise and
//! −(π / 12) sin(π (t − 11) / 6) on the fall, both 0 at t_p, at 0 and at
//! t_e, so f is C¹ everywhere, increasing on [0, t_p] and decreasing on
//! [t_p, t_e]. Its integral is t_p/2 + (t_e − t_p)/2 = 8.5 s, i.e. an impulse of
//! 8.5 s × peak: for Bucx 1992's 35 N peak that is 298 N s against their
//! measured mean impulse of 324 N s (mean force 20 N over 16.3 s): the real
//! curve is somewhat fuller than this model.

use crate::engine::problem::Curve;
use crate::error::{check_range, Error, Result};
use std::f64::consts::PI;
use std::path::Path;

/// Time of the peak force (and of the view), s.
pub const PEAK_TIME: f64 = 11.0;

/// Total duration of a laryngoscopy, s.
pub const DURATION: f64 = 17.0;

/// The viscoelastic analyses' load increments end at these times, s
/// (section 4.3: "Four loading increments are applied at time t=0, t=2.75,
/// t=5.50, t=8.25, and t=11 s" — five times bounding four increments).
pub const VISCO_INCREMENT_TIMES: [f64; 5] = [0.0, 2.75, 5.5, 8.25, 11.0];

/// A peak force of the paper's range and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakForce {
    /// The peak force, N.
    pub newtons: f64,
    /// Whether the paper's text names this value.
    pub named_in_paper: bool,
    /// The source.
    pub source: &'static str,
}

/// The peak forces of the paper's range (its Fig. 6 spans about 20 to 52 N),
/// with their sources. The paper's text names 28 N (Fig. 16), 35 N (Fig. 19),
/// 44 N (Fig. 14) and 52 N ("the top end of Figure 6", the difficult case);
/// the others are the published figures of the studies it cites (as collected
/// in `laryngoscopy-data.md`), chosen to fill the range.
pub const PAPER_PEAK_FORCES: &[PeakForce] = &[
    PeakForce {
        newtons: 20.0,
        named_in_paper: false,
        source: "bottom of the Fig. 6 range; Bucx et al. 1992 mean force 20 N \
                 (Russell et al. 2012 median peak 20 N, later than the paper)",
    },
    PeakForce {
        newtons: 24.6,
        named_in_paper: false,
        source: "Bishop et al. 1992, mean peak 24.6 N",
    },
    PeakForce {
        newtons: 28.0,
        named_in_paper: true,
        source: "paper, Fig. 16 (28 N at 4e6 dyn/cm^2)",
    },
    PeakForce {
        newtons: 35.0,
        named_in_paper: true,
        source: "paper, Fig. 19; Bucx et al. 1992 peak 35 (SD 12) N",
    },
    PeakForce {
        newtons: 38.0,
        named_in_paper: false,
        source: "Hastings et al. 1996, peak 38 N",
    },
    PeakForce {
        newtons: 44.0,
        named_in_paper: true,
        source: "paper, Fig. 14 (44 N at 7e6 dyn/cm^2)",
    },
    PeakForce {
        newtons: 47.6,
        named_in_paper: false,
        source: "Bishop et al. 1992, maximum 47.6 N",
    },
    PeakForce {
        newtons: 52.0,
        named_in_paper: true,
        source: "paper, top end of Fig. 6 (the difficult case)",
    },
];

/// The values of [`PAPER_PEAK_FORCES`], N, increasing.
pub const PAPER_PEAK_FORCES_N: &[f64] = &[20.0, 24.6, 28.0, 35.0, 38.0, 44.0, 47.6, 52.0];

/// The normalised load shape f(t) (module documentation): 0 at t ≤ 0, 1 at
/// [`PEAK_TIME`], 0 at t ≥ [`DURATION`], C¹.
pub fn paper_shape(t: f64) -> f64 {
    if !(t > 0.0 && t < DURATION) {
        0.0
    } else if t <= PEAK_TIME {
        (PI * (PEAK_TIME - t) / (2.0 * PEAK_TIME)).cos().powi(2)
    } else {
        (PI * (t - PEAK_TIME) / (2.0 * (DURATION - PEAK_TIME)))
            .cos()
            .powi(2)
    }
}

/// f′(t), the rate of [`paper_shape`], 1/s: (π/22) sin(π t/11) on the rise,
/// −(π/12) sin(π (t − 11)/6) on the fall, 0 outside (0, 17 s).
pub fn paper_shape_rate(t: f64) -> f64 {
    if !(t > 0.0 && t < DURATION) {
        0.0
    } else if t <= PEAK_TIME {
        PI / (2.0 * PEAK_TIME) * (PI * (PEAK_TIME - t) / PEAK_TIME).sin()
    } else {
        let fall = DURATION - PEAK_TIME;
        -PI / (2.0 * fall) * (PI * (t - PEAK_TIME) / fall).sin()
    }
}

/// The paper's load curve in newtons, peak_force × f(t), sampled every
/// 1/`samples_per_second` s from 0 to 17 s (so the peak is a sample, exactly
/// at 11 s) and interpolated linearly in between; the interpolation error is
/// at most max|f″| h²/8 = 0.017 h² × peak (h the sample spacing, s), 1.7e-4 ×
/// peak at 10 samples per second.
///
/// Errors: `peak_force` not finite and ≥ 0 (0: no load); `samples_per_second` not in
/// [1, 1000].
pub fn paper_curve(peak_force: f64, samples_per_second: usize) -> Result<Curve> {
    check_range("peak_force", peak_force, 0.0, f64::INFINITY, (false, false))?;
    if !(1..=1000).contains(&samples_per_second) {
        return Err(Error::invalid(
            "samples_per_second",
            samples_per_second,
            "an integer in [1, 1000]",
        ));
    }
    let n = DURATION as usize * samples_per_second;
    let points = (0..=n)
        .map(|k| {
            let t = k as f64 / samples_per_second as f64;
            (t, peak_force * paper_shape(t))
        })
        .collect();
    Curve::table(points)
}

/// `curve` rescaled so that its largest value is `peak`.
///
/// Errors: `peak` not finite and > 0; a `curve` whose largest value is not
/// positive.
pub fn scaled(curve: &Curve, peak: f64) -> Result<Curve> {
    check_range("peak", peak, 0.0, f64::INFINITY, (true, false))?;
    let max = curve
        .points
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max);
    if !(max > 0.0 && max.is_finite()) {
        return Err(Error::invalid(
            "curve",
            format!("largest value {max}"),
            "a curve whose largest value is positive and finite",
        ));
    }
    let factor = peak / max;
    Curve::table(
        curve
            .points
            .iter()
            .map(|&(t, v)| (t, if v == max { peak } else { v * factor }))
            .collect(),
    )
}

/// Reads a load curve from a CSV file ([`from_csv_str`] for the format);
/// errors name the file, the line and the column.
pub fn from_csv(path: impl AsRef<Path>) -> Result<Curve> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_csv(&text, &path.display().to_string())
}

/// Parses a load curve from CSV text: the header `time_s,force_n`, then one
/// `time,force` row per point (s, N), at least two rows; times finite and
/// strictly increasing, forces finite and ≥ 0. Blank lines and lines starting
/// with `#` are skipped; spaces around fields are allowed. Errors name the
/// line (1-based) and the column.
pub fn from_csv_str(text: &str) -> Result<Curve> {
    parse_csv(text, "CSV")
}

const HEADER: [&str; 2] = ["time_s", "force_n"];

fn parse_csv(text: &str, origin: &str) -> Result<Curve> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    match lines.next() {
        Some((_, l)) if fields(l) == HEADER => {}
        Some((n, l)) => {
            return Err(Error::invalid(
                format!("{origin} line {n} (header)"),
                format!("\"{l}\""),
                "the header \"time_s,force_n\"",
            ))
        }
        None => {
            return Err(Error::invalid(
                format!("{origin} header"),
                "empty input",
                "the header \"time_s,force_n\" followed by at least two rows",
            ))
        }
    }
    let mut points: Vec<(f64, f64)> = vec![];
    let mut previous_line = 0;
    for (n, l) in lines {
        let f = fields(l);
        if f.len() != 2 {
            return Err(Error::invalid(
                format!("{origin} line {n}"),
                format!("\"{l}\" ({} columns)", f.len()),
                "two comma-separated columns: time_s,force_n",
            ));
        }
        let number = |text: &str, column: &str| -> Result<f64> {
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(Error::invalid(
                    format!("{origin} line {n}, column {column}"),
                    format!("\"{text}\""),
                    "a finite number",
                )),
            }
        };
        let t = number(f[0], HEADER[0])?;
        let force = number(f[1], HEADER[1])?;
        if let Some(&(t_prev, _)) = points.last() {
            if !(t > t_prev) {
                return Err(Error::invalid(
                    format!("{origin} line {n}, column {}", HEADER[0]),
                    t,
                    format!("a time greater than {t_prev} (line {previous_line})"),
                ));
            }
        }
        if !(force >= 0.0) {
            return Err(Error::invalid(
                format!("{origin} line {n}, column {}", HEADER[1]),
                force,
                "a force >= 0",
            ));
        }
        points.push((t, force));
        previous_line = n;
    }
    if points.len() < 2 {
        return Err(Error::invalid(
            format!("{origin} rows"),
            format!("{} data rows", points.len()),
            "at least two rows after the header",
        ));
    }
    Curve::table(points)
}

fn fields(line: &str) -> Vec<&str> {
    line.split(',').map(str::trim).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: Error) -> String {
        match e {
            Error::InvalidParameter { field, .. } => field,
            other => panic!("expected InvalidParameter, got {other}"),
        }
    }

    #[test]
    fn shape_peaks_at_exactly_eleven_seconds_with_value_one() {
        assert_eq!(paper_shape(PEAK_TIME), 1.0);
        assert_eq!(paper_shape_rate(PEAK_TIME), 0.0);
        for k in 0..=17_000 {
            let t = k as f64 * 1e-3;
            assert!(paper_shape(t) <= 1.0);
            if t != PEAK_TIME {
                assert!(paper_shape(t) < 1.0, "f({t}) = {}", paper_shape(t));
            }
        }
    }

    #[test]
    fn shape_is_zero_at_the_start_and_the_end_and_outside() {
        assert_eq!(paper_shape(0.0), 0.0);
        assert_eq!(paper_shape(DURATION), 0.0);
        assert_eq!(paper_shape(-1.0), 0.0);
        assert_eq!(paper_shape(20.0), 0.0);
        assert_eq!(paper_shape(f64::NAN), 0.0);
        assert!(paper_shape(1e-6) < 1e-12);
        assert!(paper_shape(DURATION - 1e-6) < 1e-12);
    }

    #[test]
    fn shape_is_c1_at_the_peak_and_its_rate_matches_finite_differences() {
        let h = 1e-6;
        let left = (paper_shape(PEAK_TIME) - paper_shape(PEAK_TIME - h)) / h;
        let right = (paper_shape(PEAK_TIME + h) - paper_shape(PEAK_TIME)) / h;
        assert!(left.abs() < 1e-5 && right.abs() < 1e-5, "{left} {right}");
        for &t in &[0.5, 3.0, 7.0, 10.9, 11.1, 13.0, 16.5] {
            let fd = (paper_shape(t + h) - paper_shape(t - h)) / (2.0 * h);
            assert!((fd - paper_shape_rate(t)).abs() < 1e-8, "t = {t}");
        }
        // sin²(πt/22) and cos²(π(t−11)/12) in the forms of the docs.
        for &t in &[2.0, 6.0, 9.5] {
            let f = (PI * t / 22.0).sin().powi(2);
            assert!((paper_shape(t) - f).abs() < 1e-15);
        }
        for &t in &[12.0, 14.0, 16.0] {
            let f = (PI * (t - 11.0) / 12.0).cos().powi(2);
            assert!((paper_shape(t) - f).abs() < 1e-15);
        }
    }

    #[test]
    fn shape_rises_monotonically_then_falls_monotonically() {
        let mut prev = paper_shape(0.0);
        for k in 1..=1100 {
            let f = paper_shape(k as f64 * 0.01);
            assert!(f > prev, "rise at {}", k as f64 * 0.01);
            prev = f;
        }
        for k in 1101..=1700 {
            let f = paper_shape(k as f64 * 0.01);
            assert!(f < prev, "fall at {}", k as f64 * 0.01);
            prev = f;
        }
    }

    #[test]
    fn paper_curve_is_the_peak_force_at_eleven_seconds() {
        let c = paper_curve(35.0, 10).unwrap();
        assert_eq!(c.eval(PEAK_TIME), 35.0);
        assert_eq!(c.eval(0.0), 0.0);
        assert_eq!(c.eval(DURATION), 0.0);
        assert_eq!(c.points.len(), 171);
        assert_eq!(c.points.last().unwrap().0, DURATION);
        let max = c.points.iter().map(|p| p.1).fold(0.0, f64::max);
        assert_eq!(max, 35.0);
        for &t in &[1.234, 5.55, 10.01, 12.345, 16.2] {
            assert!((c.eval(t) - 35.0 * paper_shape(t)).abs() < 0.017 * 0.01 * 35.0);
        }
        for &n in &[1, 3, 7, 1000] {
            assert_eq!(paper_curve(52.0, n).unwrap().eval(PEAK_TIME), 52.0);
        }
    }

    #[test]
    fn paper_curve_rejects_bad_arguments() {
        assert_eq!(field_of(paper_curve(-1.0, 10).unwrap_err()), "peak_force");
        // a zero peak is no load
        assert_eq!(paper_curve(0.0, 10).unwrap().eval(PEAK_TIME), 0.0);
        assert_eq!(
            field_of(paper_curve(f64::NAN, 10).unwrap_err()),
            "peak_force"
        );
        assert_eq!(
            field_of(paper_curve(35.0, 0).unwrap_err()),
            "samples_per_second"
        );
        assert_eq!(
            field_of(paper_curve(35.0, 5000).unwrap_err()),
            "samples_per_second"
        );
    }

    #[test]
    fn the_peak_force_tables_agree_and_span_the_paper_range() {
        let values: Vec<f64> = PAPER_PEAK_FORCES.iter().map(|p| p.newtons).collect();
        assert_eq!(values, PAPER_PEAK_FORCES_N);
        assert!(values.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(values[0], 20.0);
        assert_eq!(*values.last().unwrap(), 52.0);
        let named: Vec<f64> = PAPER_PEAK_FORCES
            .iter()
            .filter(|p| p.named_in_paper)
            .map(|p| p.newtons)
            .collect();
        assert_eq!(named, [28.0, 35.0, 44.0, 52.0]);
        assert_eq!(VISCO_INCREMENT_TIMES[4], PEAK_TIME);
        assert!(VISCO_INCREMENT_TIMES
            .windows(2)
            .all(|w| (w[1] - w[0] - 2.75).abs() < 1e-15));
    }

    #[test]
    fn scaled_sets_the_peak_of_any_curve() {
        let c = Curve::table(vec![(0.0, 0.0), (2.0, 3.0), (5.0, 1.5), (6.0, 0.0)]).unwrap();
        let s = scaled(&c, 44.0).unwrap();
        assert_eq!(s.eval(2.0), 44.0);
        assert!((s.eval(5.0) - 22.0).abs() < 1e-12);
        assert_eq!(s.eval(6.0), 0.0);
        let p = scaled(&paper_curve(1.0, 4).unwrap(), 28.0).unwrap();
        assert_eq!(p.eval(PEAK_TIME), 28.0);
        assert_eq!(field_of(scaled(&c, -1.0).unwrap_err()), "peak");
        let zero = Curve::table(vec![(0.0, 0.0), (1.0, 0.0)]).unwrap();
        assert_eq!(field_of(scaled(&zero, 10.0).unwrap_err()), "curve");
    }

    #[test]
    fn csv_reads_a_good_file() {
        let text = "# a Bucx-like curve\ntime_s,force_n\n0,0\n\n 5.5 , 20\n11,35\r\n17,0\n";
        let c = from_csv_str(text).unwrap();
        assert_eq!(
            c.points,
            vec![(0.0, 0.0), (5.5, 20.0), (11.0, 35.0), (17.0, 0.0)]
        );
        assert_eq!(c.eval(8.25), 27.5);
        let dir = std::env::temp_dir().join(format!("larynx-loading-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("load.csv");
        std::fs::write(&path, text).unwrap();
        assert_eq!(from_csv(&path).unwrap(), c);
        std::fs::remove_file(&path).unwrap();
        match from_csv(dir.join("missing.csv")).unwrap_err() {
            Error::Io { path, .. } => assert!(path.ends_with("missing.csv")),
            other => panic!("expected Io, got {other}"),
        }
        std::fs::remove_dir(&dir).unwrap();
    }

    #[test]
    fn csv_errors_name_the_line_and_the_column() {
        let cases = [
            ("", "CSV header"),
            ("0,0\n1,1\n", "CSV line 1 (header)"),
            ("time,force\n0,0\n1,1\n", "CSV line 1 (header)"),
            ("time_s,force_n\n0,0\n", "CSV rows"),
            ("time_s,force_n\n0,0\n1,2,3\n", "CSV line 3"),
            ("time_s,force_n\n0,0\n1\n", "CSV line 3"),
            ("time_s,force_n\n0,0\nx,1\n", "CSV line 3, column time_s"),
            ("time_s,force_n\n0,0\n1,\n", "CSV line 3, column force_n"),
            ("time_s,force_n\n0,0\n1,inf\n", "CSV line 3, column force_n"),
            ("time_s,force_n\n0,0\nNaN,1\n", "CSV line 3, column time_s"),
            ("time_s,force_n\n0,0\n\n0,1\n", "CSV line 4, column time_s"),
            ("time_s,force_n\n1,0\n0.5,1\n", "CSV line 3, column time_s"),
            ("time_s,force_n\n0,0\n1,-2\n", "CSV line 3, column force_n"),
        ];
        for (text, field) in cases {
            let e = from_csv_str(text).unwrap_err();
            let msg = e.to_string();
            assert_eq!(field_of(e), field, "input {text:?}: {msg}");
        }
        let msg = from_csv_str("time_s,force_n\n2,0\n1,1\n")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("greater than 2 (line 2)"), "{msg}");
    }
}
