//! Where the model and the data disagree: residual summaries by trial, by
//! phase of the load (loading, peak, hold, unloading, rest), against force
//! and time; the whiteness of the residuals (Ljung-Box); the reduced χ²;
//! the noise level estimated from the data when it is not given.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Phase of the load at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The force rises.
    Loading,
    /// Within 5 % of the trial's largest force and not held.
    Peak,
    /// The force is held above 10 % of the peak: it changes by less than 1 %
    /// of the peak per second at the sample and its neighbours.
    Hold,
    /// The force falls.
    Unloading,
    /// Below 2 % of the peak force.
    Rest,
}

/// All phases, in report order.
pub const PHASES: [Phase; 5] = [
    Phase::Loading,
    Phase::Peak,
    Phase::Hold,
    Phase::Unloading,
    Phase::Rest,
];

impl Phase {
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Loading => "loading",
            Phase::Peak => "peak",
            Phase::Hold => "hold",
            Phase::Unloading => "unloading",
            Phase::Rest => "rest",
        }
    }
}

/// The phase of each sample of a force history (central differences of
/// the force; see [`Phase`] for the thresholds).
pub fn phases(time: &[f64], force: &[f64]) -> Vec<Phase> {
    let n = time.len();
    let fmax = force.iter().cloned().fold(0.0, f64::max);
    let rate: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if b > a {
                (force[b] - force[a]) / (time[b] - time[a])
            } else {
                0.0
            }
        })
        .collect();
    let slow = |i: usize| rate[i].abs() < 0.01 * fmax;
    (0..n)
        .map(|i| {
            let f = force[i];
            if fmax == 0.0 || f < 0.02 * fmax {
                Phase::Rest
            } else if f > 0.1 * fmax && (i.saturating_sub(1)..=(i + 1).min(n - 1)).all(slow) {
                Phase::Hold
            } else if f >= 0.95 * fmax {
                Phase::Peak
            } else if rate[i] > 0.0 {
                Phase::Loading
            } else {
                Phase::Unloading
            }
        })
        .collect()
}

/// The Ljung-Box test of the first `lags` autocorrelations of a residual
/// series: Q = n(n + 2) Σₖ ρ̂ₖ²/(n − k), χ²(lags) under white noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LjungBox {
    /// The statistic.
    pub q: f64,
    /// Lags used.
    pub lags: usize,
    /// P(χ²(lags) ≥ Q): small means correlated residuals (a missing effect).
    pub p_value: f64,
}

/// Ljung-Box on `r` with `lags` lags (at most n/4; None for fewer than 8
/// samples or a constant series).
pub fn ljung_box(r: &[f64], lags: usize) -> Option<LjungBox> {
    let n = r.len();
    if n < 8 {
        return None;
    }
    let lags = lags.min(n / 4).max(1);
    let mean = r.iter().sum::<f64>() / n as f64;
    let c0: f64 = r.iter().map(|x| (x - mean).powi(2)).sum();
    if !(c0 > 0.0) {
        return None;
    }
    let mut q = 0.0;
    for k in 1..=lags {
        let ck: f64 = (k..n).map(|i| (r[i] - mean) * (r[i - k] - mean)).sum();
        let rho = ck / c0;
        q += rho * rho / (n - k) as f64;
    }
    q *= (n * (n + 2)) as f64;
    Some(LjungBox {
        q,
        lags,
        p_value: chi2_sf(q, lags as f64),
    })
}

/// P(χ²(dof) ≥ x).
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    match ChiSquared::new(dof) {
        Ok(d) => 1.0 - d.cdf(x.max(0.0)),
        Err(_) => f64::NAN,
    }
}

/// The noise σ of a sampled signal, estimated from its second differences
/// (a smooth response has negligible second differences at the sampling
/// rate): for white noise Var(y_{i+1} − 2y_i + y_{i−1}) = 6σ², and the
/// median absolute deviation makes it robust: σ̂ = 1.4826 MAD(Δ²y)/√6.
/// None for fewer than 5 samples.
pub fn estimate_noise(y: &[f64]) -> Option<f64> {
    if y.len() < 5 {
        return None;
    }
    let mut d: Vec<f64> = y.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
    let med = crate::bench::median(d.clone());
    for x in &mut d {
        *x = (*x - med).abs();
    }
    Some(1.4826 * crate::bench::median(d) / 6f64.sqrt())
}

/// Mean, RMS, largest magnitude and count of a set of residuals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Summary {
    /// Count.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest |r|.
    pub max_abs: f64,
}

/// The summary of `r`.
pub fn summarize<'a>(r: impl IntoIterator<Item = &'a f64>) -> Summary {
    let (mut n, mut s, mut s2, mut m) = (0usize, 0.0, 0.0, 0.0f64);
    for &x in r {
        n += 1;
        s += x;
        s2 += x * x;
        m = m.max(x.abs());
    }
    if n == 0 {
        return Summary::default();
    }
    Summary {
        n,
        mean: s / n as f64,
        rms: (s2 / n as f64).sqrt(),
        max_abs: m,
    }
}

/// Residual summaries in `bins` equal bins of `x` (force or time).
pub fn binned(x: &[f64], r: &[f64], bins: usize) -> Vec<(f64, Summary)> {
    let lo = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !(hi > lo) || bins == 0 {
        return vec![];
    }
    let w = (hi - lo) / bins as f64;
    (0..bins)
        .map(|b| {
            let (a, c) = (lo + b as f64 * w, lo + (b + 1) as f64 * w);
            let sel: Vec<f64> = x
                .iter()
                .zip(r)
                .filter(|(&xi, _)| xi >= a && (xi < c || (b + 1 == bins && xi <= c)))
                .map(|(_, &ri)| ri)
                .collect();
            (0.5 * (a + c), summarize(&sel))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-normal sequence (Box-Muller on an LCG).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos())
            .collect()
    }

    #[test]
    fn phases_of_a_ramp_hold_release() {
        let t: Vec<f64> = (0..=30).map(|i| i as f64).collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t <= 10.0 {
                    3.0 * t
                } else if t <= 20.0 {
                    30.0
                } else if t <= 25.0 {
                    30.0 - 6.0 * (t - 20.0)
                } else {
                    0.0
                }
            })
            .collect();
        let p = phases(&t, &f);
        assert_eq!(p[0], Phase::Rest);
        assert_eq!(p[5], Phase::Loading);
        assert_eq!(p[15], Phase::Hold);
        assert_eq!(p[22], Phase::Unloading);
        assert_eq!(p[28], Phase::Rest);
        // a smooth single peak has a peak phase at its top
        let t: Vec<f64> = (0..=34).map(|i| i as f64 * 0.5).collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&t| 35.0 * (std::f64::consts::PI * t / 17.0).sin().powi(2))
            .collect();
        let p = phases(&t, &f);
        assert_eq!(p[17], Phase::Peak);
        assert_eq!(p[5], Phase::Loading);
        assert_eq!(p[28], Phase::Unloading);
    }

    /// White noise passes Ljung-Box (p > 0.01 for these seeds) and an AR(1)
    /// series with φ = 0.8 fails it (p < 1e-6); the χ² tail matches a known
    /// value: P(χ²(10) ≥ 18.307) = 0.05.
    #[test]
    fn ljung_box_tells_white_from_correlated() {
        assert!((chi2_sf(18.307, 10.0) - 0.05).abs() < 1e-4);
        for seed in 1..6 {
            let w = noise(400, seed);
            let lb = ljung_box(&w, 10).unwrap();
            assert!(lb.p_value > 0.01, "seed {seed}: {lb:?}");
            let mut ar = vec![0.0; 400];
            for i in 1..400 {
                ar[i] = 0.8 * ar[i - 1] + w[i];
            }
            assert!(ljung_box(&ar, 10).unwrap().p_value < 1e-6);
        }
        assert!(ljung_box(&[1.0; 20], 5).is_none());
    }

    /// On a smooth signal plus white noise of σ = 0.01 the second-difference
    /// estimate is within 15 % of σ (2000 samples).
    #[test]
    fn noise_estimate_recovers_sigma() {
        let w = noise(2000, 7);
        let y: Vec<f64> = (0..2000)
            .map(|i| (i as f64 * 0.01).sin() + 0.01 * w[i])
            .collect();
        let s = estimate_noise(&y).unwrap();
        assert!((s / 0.01 - 1.0).abs() < 0.15, "{s}");
    }

    #[test]
    fn summaries_and_bins() {
        let s = summarize(&[1.0, -1.0, 3.0]);
        assert_eq!(s.n, 3);
        assert!((s.mean - 1.0).abs() < 1e-15);
        assert!((s.rms - (11.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.max_abs, 3.0);
        let b = binned(&[0.0, 1.0, 2.0, 3.0], &[1.0, 1.0, 2.0, 2.0], 2);
        assert_eq!(b.len(), 2);
        assert_eq!(b[0].1.n, 2);
        assert_eq!(b[1].1.mean, 2.0);
    }
}
