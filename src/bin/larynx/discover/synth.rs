//! `larynx synth`: measured trials made by the model with chosen effects
//! switched on (any FMU parameter, e.g. `relaxation_strength=0.3`), a chosen
//! protocol and Gaussian noise of a given seed, written in the format
//! `larynx discover` reads ([`super::trial`]).
//!
//! To avoid the inverse crime the trials are generated on a finer mesh
//! (default refinement 2) and with a finer time step (default 0.1 s) than
//! `discover` fits with (refinement 1, 0.5 s), and sampled every
//! `--sample` s.
//!
//! # Protocols
//! * `ramp-hold` (default): four trials of 25 s. `fast` and `slow` ramp to
//!   the peak force in 3 and 8 s, hold it 10 and 5 s, release over 3 and 8
//!   s, then rest; `fast-half` is `fast` to half the force; `paper` is the
//!   paper's 17-s curve (peak at 11 s) to the same peak force, then 8 s of
//!   rest, and is held out (scored, not fitted): a different load history
//!   within the fitted range of forces.
//! * `ramp-hold-wide-holdout`: the three fitted trials of `ramp-hold` and
//!   four held-out trials of 25 s (400 held-out residuals with the two
//!   observed columns sampled every 0.5 s): `paper`, the paper's curve at
//!   half the force (`paper-half`), a ramp-hold at three quarters of the
//!   force with 5-s ramps and a 7-s hold (`medium`), and `slow` to half the
//!   force (`slow-half`). With 100 held-out residuals (`ramp-hold`) a
//!   perfect model exceeds a held-out reduced χ² of 1.2 by noise alone with
//!   probability P(χ²₁₀₀ > 120) = 8.4 %; with 400, P(χ²₄₀₀ > 480) = 0.37 %.
//!   The held-out trials come after the fitted ones, so for the same seed
//!   the fitted trials and `paper` carry the same noise as under `ramp-hold`.
//! * `paper`: the paper's curve only, at the peak force.
//!
//! # An effect outside the library
//! `--breathing AMPLITUDE,PERIOD` adds a periodic motion of the head to the
//! measured blade angle (rad) and view (m, scaled by the trial's dview/dθ at
//! its peak): A sin(2π t/T). No candidate effect can produce it.

use super::simulate::simulate_trial;
use super::trial::{Observable, Role, Sidecar, Trial};
use crate::error::CliResult;
use crate::ranges::{int, real, End::Closed, End::Open};
use laryngoscopy::error::Error;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{ModelParameters, Scalar};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The protocols of `larynx synth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Protocol {
    /// Two rates with holds, half force, and the paper's curve held out.
    RampHold,
    /// `ramp-hold` with four held-out trials (400 held-out residuals).
    RampHoldWideHoldout,
    /// The paper's 17-s curve only.
    Paper,
}

/// Arguments of `larynx synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Output folder (created); its trials are replaced.
    #[arg(long)]
    pub out: PathBuf,
    /// The material (the base of the hidden effects).
    #[arg(long, value_enum, default_value_t = crate::cli::MaterialArg::Linear)]
    pub material: crate::cli::MaterialArg,
    /// Stiffness, Pa (SI).
    #[arg(long, default_value_t = 3.0e5, value_parser = real(Open(0.0), Closed(1e8)))]
    pub stiffness: f64,
    /// Hidden effects and any other FMU parameter: NAME=VALUE (SI), repeatable,
    /// e.g. --set relaxation_strength=0.3 --set relaxation_time=5.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// The protocol.
    #[arg(long, value_enum, default_value_t = Protocol::RampHold)]
    pub protocol: Protocol,
    /// Peak force of the ramps, N.
    #[arg(long, default_value_t = 30.0, value_parser = real(Open(0.0), Closed(60.0)))]
    pub peak_force: f64,
    /// Prosthesis thickness, m (0: the easy case).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(0.05)))]
    pub prosthesis: f64,
    /// Noise standard deviation of the blade angle, rad (0.1 deg = 1.75e-3).
    #[arg(long, default_value_t = 1.75e-3, value_parser = real(Closed(0.0), Closed(1.0)))]
    pub noise_angle: f64,
    /// Noise standard deviation of the view, m.
    #[arg(long, default_value_t = 5.0e-4, value_parser = real(Closed(0.0), Closed(1.0)))]
    pub noise_view: f64,
    /// Seed of the noise (the first seed with --seeds).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Noise realisations of the same simulation: with N > 1, N data sets
    /// into <out>/seed-<seed+k> (k = 0..N-1), simulated once.
    #[arg(long, default_value_t = 1, value_parser = int(1..=1000))]
    pub seeds: usize,
    /// Mesh refinement of the generating model.
    #[arg(long, default_value_t = 2, value_parser = int(1..=6))]
    pub refine: usize,
    /// Time step of the generating model, s.
    #[arg(long, default_value_t = 0.1, value_parser = real(Closed(0.01), Closed(5.0)))]
    pub dt: f64,
    /// Sampling interval of the written trials, s.
    #[arg(long, default_value_t = 0.5, value_parser = real(Closed(0.01), Closed(5.0)))]
    pub sample: f64,
    /// Patient file or built-in name.
    #[arg(long, default_value = "default")]
    pub patient: PathBuf,
    /// An effect outside the library: AMPLITUDE_RAD,PERIOD_S of a periodic
    /// head motion added to the measured angle (and view).
    #[arg(long, value_delimiter = ',', value_name = "AMPLITUDE,PERIOD")]
    pub breathing: Vec<f64>,
}

/// A force history: times and forces.
type History = (Vec<f64>, Vec<f64>);

/// Ramp to `f` in `ramp` s, hold `hold` s, release in `ramp` s, rest to `end`.
fn ramp_hold(f: f64, ramp: f64, hold: f64, end: f64, dt: f64) -> History {
    let n = (end / dt).round() as usize;
    let t: Vec<f64> = (1..=n).map(|i| i as f64 * dt).collect();
    let force = t
        .iter()
        .map(|&t| {
            if t <= ramp {
                f * t / ramp
            } else if t <= ramp + hold {
                f
            } else if t <= 2.0 * ramp + hold {
                f * (1.0 - (t - ramp - hold) / ramp)
            } else {
                0.0
            }
        })
        .collect();
    (t, force)
}

/// The trials of a protocol: name, force history, role.
pub fn protocol_trials(p: Protocol, peak: f64, dt: f64) -> CliResult<Vec<(String, History, Role)>> {
    let paper = |f: f64, end: f64| -> CliResult<History> {
        let c = paper_curve(f, 100)?;
        let n = (end / dt).round() as usize;
        let t: Vec<f64> = (1..=n).map(|i| i as f64 * dt).collect();
        let force = t.iter().map(|&t| c.eval(t)).collect();
        Ok((t, force))
    };
    let ramp_hold_trials = vec![
        (
            "fast".into(),
            ramp_hold(peak, 3.0, 10.0, 25.0, dt),
            Role::Fit,
        ),
        (
            "slow".into(),
            ramp_hold(peak, 8.0, 5.0, 25.0, dt),
            Role::Fit,
        ),
        (
            "fast-half".into(),
            ramp_hold(0.5 * peak, 3.0, 10.0, 25.0, dt),
            Role::Fit,
        ),
        ("paper".into(), paper(peak, 25.0)?, Role::Holdout),
    ];
    Ok(match p {
        Protocol::RampHold => ramp_hold_trials,
        Protocol::RampHoldWideHoldout => {
            let mut v = ramp_hold_trials;
            v.extend([
                ("paper-half".into(), paper(0.5 * peak, 25.0)?, Role::Holdout),
                (
                    "medium".into(),
                    ramp_hold(0.75 * peak, 5.0, 7.0, 25.0, dt),
                    Role::Holdout,
                ),
                (
                    "slow-half".into(),
                    ramp_hold(0.5 * peak, 8.0, 5.0, 25.0, dt),
                    Role::Holdout,
                ),
            ]);
            v
        }
        Protocol::Paper => vec![("paper".into(), paper(peak, 17.0)?, Role::Fit)],
    })
}

/// Sets NAME=VALUE on the parameters (Real, else Integer).
pub fn apply_set(p: &mut ModelParameters, s: &str) -> CliResult<()> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| Error::invalid("--set", s, "NAME=VALUE with an FMU parameter name"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| Error::invalid("--set", s, "a number after ="))?;
    let name = name.trim();
    let known = match p.set(name, &Scalar::Real(v)) {
        Ok(k) => k,
        Err(e) => {
            if v.fract() == 0.0 {
                p.set(name, &Scalar::Integer(v as i32)).map_err(|_| e)?
            } else {
                return Err(e.into());
            }
        }
    };
    if !known {
        return Err(Error::invalid("--set", name, "an FMU parameter of the model").into());
    }
    Ok(())
}

/// `larynx synth`.
pub fn run(a: &SynthArgs) -> CliResult<()> {
    let patient = Patient::from_file_or_builtin(&a.patient)?;
    let mut params = ModelParameters {
        material: crate::cli::material_kind(a.material),
        stiffness_pa: a.stiffness,
        mesh_refinement: a.refine,
        ..ModelParameters::default()
    };
    for s in &a.set {
        apply_set(&mut params, s)?;
    }
    params.validate()?;
    let every = (a.sample / a.dt).round().max(1.0) as usize;
    if ((every as f64) * a.dt - a.sample).abs() > 1e-9 * a.sample {
        return Err(Error::invalid(
            "--sample",
            a.sample,
            format!("a multiple of --dt = {}", a.dt),
        )
        .into());
    }
    let breathing = match a.breathing.as_slice() {
        [] => None,
        [amp, period] if *period > 0.0 => Some((*amp, *period)),
        _ => {
            return Err(Error::invalid(
                "--breathing",
                format!("{:?}", a.breathing),
                "AMPLITUDE_RAD,PERIOD_S with a period > 0",
            )
            .into())
        }
    };
    let mut trials = vec![];
    for (name, (time, force), role) in protocol_trials(a.protocol, a.peak_force, a.dt)? {
        let mut noise_map = BTreeMap::new();
        noise_map.insert(Observable::View.name().to_string(), a.noise_view.max(1e-9));
        noise_map.insert(
            Observable::BladeAngle.name().to_string(),
            a.noise_angle.max(1e-9),
        );
        let sidecar = Sidecar {
            prosthesis_thickness: a.prosthesis,
            patient_file: None,
            noise: noise_map,
            role,
            provenance: Some(serde_json::json!({
                "generator": "larynx synth",
                "material": format!("{:?}", params.material),
                "stiffness_pa": a.stiffness,
                "set": a.set,
                "refinement": a.refine,
                "dt_s": a.dt,
                "seed": a.seed,
                "breathing": a.breathing,
                "patient": a.patient.display().to_string(),
            })),
        };
        let fine = Trial {
            name: name.clone(),
            path: a.out.join(format!("{name}.csv")),
            time: time.clone(),
            force: force.clone(),
            observed: BTreeMap::new(),
            sidecar: sidecar.clone(),
            ignored_columns: vec![],
        };
        let out = simulate_trial(&params, &patient, &fine, a.dt)?;
        // the trial's sensitivity of the view to the angle at its peak (for breathing)
        let k_peak = force
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| k)
            .unwrap_or(0);
        let dview_dangle = if k_peak > 0 {
            let (a0, a1) = (out[0].blade_angle_rad, out[k_peak].blade_angle_rad);
            (out[k_peak].view_m - out[0].view_m) / (a1 - a0).max(1e-12)
        } else {
            0.0
        };
        let mut t_s = vec![];
        let mut f_s = vec![];
        let mut angle = vec![];
        let mut view = vec![];
        for (k, o) in out.iter().enumerate() {
            if (k + 1) % every != 0 {
                continue;
            }
            let b = breathing
                .map(|(amp, per)| amp * (2.0 * std::f64::consts::PI * time[k] / per).sin())
                .unwrap_or(0.0);
            t_s.push(time[k]);
            f_s.push(force[k]);
            angle.push(Some(o.blade_angle_rad + b));
            view.push(Some(o.view_m + b * dview_dangle));
        }
        let mut observed = BTreeMap::new();
        observed.insert(Observable::BladeAngle, angle);
        observed.insert(Observable::View, view);
        trials.push(Trial {
            time: t_s,
            force: f_s,
            observed,
            ..fine
        });
    }
    for k in 0..a.seeds {
        let seed = a.seed + k as u64;
        let dir = if a.seeds == 1 {
            a.out.clone()
        } else {
            a.out.join(format!("seed-{seed}"))
        };
        let noisy = with_noise(&trials, seed, a.noise_angle, a.noise_view);
        std::fs::create_dir_all(&dir).map_err(crate::error::io_err(&dir))?;
        for t in &noisy {
            t.write(&dir)?;
        }
    }
    eprintln!(
        "synth: {} trials x {} seeds into {} (refinement {}, dt {} s, sampled every {} s, seeds from {})",
        trials.len(),
        a.seeds,
        a.out.display(),
        a.refine,
        a.dt,
        a.sample,
        a.seed
    );
    Ok(())
}

/// The clean trials with Gaussian noise of the given σ (rad, m) drawn from
/// `seed` (rand's StdRng; the seed is written into each sidecar).
pub fn with_noise(clean: &[Trial], seed: u64, noise_angle: f64, noise_view: f64) -> Vec<Trial> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut draw = |sigma: f64| -> f64 {
        if sigma > 0.0 {
            Normal::new(0.0, sigma).expect("σ > 0").sample(&mut rng)
        } else {
            0.0
        }
    };
    clean
        .iter()
        .map(|t| {
            let mut t = t.clone();
            for (o, col) in t.observed.iter_mut() {
                let s = match o {
                    Observable::BladeAngle => noise_angle,
                    _ => noise_view,
                };
                for v in col.iter_mut().flatten() {
                    *v += draw(s);
                }
            }
            if let Some(serde_json::Value::Object(m)) = t.sidecar.provenance.as_mut() {
                m.insert("seed".into(), serde_json::json!(seed));
            }
            t
        })
        .collect()
}
