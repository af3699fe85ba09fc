//! The deformation snapshots of the paper's Figs. 19–21: one run of a study
//! configuration (by default the Fig. 19 point: Mooney-Rivlin, 35 N,
//! 3e6 dyn/cm², easy case), its states at increments 2, 7 and 11 (the
//! paper's increments are 1 s on its load curve: t = 2, 7, 11 s), drawn in
//! the three views of `crate::figures::snapshots`.
//!
//! `larynx reproduce` draws them for its patient into its figures folder;
//! `larynx figures snapshots` draws them alone.

use super::grid::{configuration, configuration_for, Case, Configuration};
use crate::error::{io_err, CliResult};
use crate::ranges::{real, End::Closed, End::Open};
use laryngoscopy::error::{Error, Result};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{DeformationSnapshot, Model, ModelParameters};
use std::path::{Path, PathBuf};

/// The paper's Fig. 19 point: configuration.
pub const FIG19_CONFIG: &str = "mooney-rivlin";
/// The paper's Fig. 19 point: stiffness, dyn/cm².
pub const FIG19_STIFFNESS_DYN: f64 = 3e6;
/// The paper's Fig. 19 point: peak force, N.
pub const FIG19_FORCE_N: f64 = 35.0;
/// The paper's increments 2, 7 and 11 of Figs. 19–21 (1 s each), s.
pub const FIG19_TIMES_S: [f64; 3] = [2.0, 7.0, 11.0];

/// Arguments of `larynx figures snapshots`.
#[derive(Debug, clap::Args)]
pub struct SnapshotArgs {
    /// Output folder: snapshot_lateral.png, snapshot_throat.png, snapshot_inline.png (created; the files are replaced only once all three are drawn).
    #[arg(long)]
    pub out: PathBuf,
    /// Patient file or built-in name (default: the embedded default patient).
    #[arg(long)]
    pub patient: Option<PathBuf>,
    /// Study configuration (as `larynx reproduce --configs`).
    #[arg(long, default_value = FIG19_CONFIG)]
    pub config: String,
    /// Tongue stiffness, dyn/cm² (the paper's unit), in (0, 1e10].
    #[arg(long, default_value_t = FIG19_STIFFNESS_DYN, value_parser = real(Open(0.0), Closed(1e10)))]
    pub stiffness: f64,
    /// Peak blade force at 11 s, N, in (0, 1000].
    #[arg(long, default_value_t = FIG19_FORCE_N, value_parser = real(Open(0.0), Closed(1000.0)))]
    pub peak_force: f64,
    /// Easy or difficult (1.5 cm prosthesis) case.
    #[arg(long, value_enum, default_value_t = crate::cli::Case::Easy)]
    pub case: crate::cli::Case,
    /// Times of the panels, s, in (0, 17] (comma separated, 1 to 6; default: the paper's increments 2, 7, 11).
    #[arg(long, value_delimiter = ',', value_parser = real(Open(0.0), Closed(17.0)), default_values_t = FIG19_TIMES_S.to_vec())]
    pub times: Vec<f64>,
}

/// The run whose states are drawn.
#[derive(Debug, Clone)]
pub struct SnapshotRun {
    /// The configuration.
    pub config: &'static Configuration,
    /// The case.
    pub case: Case,
    /// Tongue stiffness, dyn/cm².
    pub stiffness_dyn: f64,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// Times of the snapshots, s, increasing.
    pub times_s: Vec<f64>,
}

impl SnapshotRun {
    /// The paper's Fig. 19 point at increments 2, 7, 11.
    pub fn fig19() -> Self {
        SnapshotRun {
            config: configuration(FIG19_CONFIG).expect("a configuration of the grid"),
            case: Case::Easy,
            stiffness_dyn: FIG19_STIFFNESS_DYN,
            peak_force_n: FIG19_FORCE_N,
            times_s: FIG19_TIMES_S.to_vec(),
        }
    }

    /// The figure's subtitle.
    pub fn describe(&self, patient: &str) -> String {
        format!(
            "{}, {:.3e} dyn/cm\u{b2}, {} N peak, {} case, patient {patient}",
            self.config.label,
            self.stiffness_dyn,
            self.peak_force_n,
            self.case.name()
        )
    }

    /// Runs the model on the paper's load curve through the configuration's
    /// steps (1-s steps up to 11 s, then on to 17 s) and every snapshot
    /// time, and returns the states at the snapshot times.
    pub fn simulate(
        &self,
        patient: &Patient,
        base: &ModelParameters,
    ) -> Result<Vec<DeformationSnapshot>> {
        let params = self.config.parameters(base, self.case, self.stiffness_dyn);
        params.validate()?;
        let curve = paper_curve(self.peak_force_n, 20)?;
        let mut model = Model::new(patient.clone(), params)?;
        let mut times: Vec<f64> = self.config.steps.times();
        times.extend((12..=17).map(f64::from));
        times.retain(|&t| t <= self.times_s.iter().copied().fold(0.0, f64::max) + 1e-12);
        times.extend(&self.times_s);
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let mut out = vec![];
        for t in times {
            model.step(t, curve.eval(t))?;
            if self.times_s.iter().any(|&s| (s - t).abs() < 1e-9) {
                out.push(model.deformation_snapshot()?);
            }
        }
        Ok(out)
    }
}

/// Draws the snapshots of `run` for `patient` (labelled `patient_label`)
/// into `dir`; returns the file names. Nothing is written if the run fails.
pub fn write_snapshots(
    run: &SnapshotRun,
    patient: &Patient,
    patient_label: &str,
    dir: &Path,
) -> CliResult<Vec<String>> {
    let snaps = run.simulate(patient, &ModelParameters::default())?;
    Ok(crate::figures::snapshot_pngs(
        &snaps,
        &run.describe(patient_label),
        dir,
    )?)
}

/// `larynx figures snapshots`: checks everything, runs, draws into a
/// staging folder inside `--out` and moves the three files into place.
pub fn snapshots_command(a: &SnapshotArgs) -> CliResult<()> {
    let config = configuration_for("--config", &a.config)?;
    if a.times.is_empty() || a.times.len() > 6 {
        return Err(Error::invalid("--times", a.times.len(), "1 to 6 times").into());
    }
    let mut times = a.times.clone();
    times.sort_by(f64::total_cmp);
    if times.windows(2).any(|w| w[1] - w[0] < 1e-9) {
        return Err(Error::invalid("--times", format!("{times:?}"), "distinct times").into());
    }
    if a.out.exists() && !a.out.is_dir() {
        return Err(Error::invalid("--out", a.out.display(), "a folder (it is a file)").into());
    }
    let (patient, label) = match &a.patient {
        Some(p) => (Patient::from_file_or_builtin(p)?, p.display().to_string()),
        None => (Patient::default(), "default".to_string()),
    };
    let run = SnapshotRun {
        config,
        case: match a.case {
            crate::cli::Case::Easy => Case::Easy,
            crate::cli::Case::Difficult => Case::Difficult,
        },
        stiffness_dyn: a.stiffness,
        peak_force_n: a.peak_force,
        times_s: times,
    };
    let snaps = run.simulate(&patient, &ModelParameters::default())?;
    std::fs::create_dir_all(&a.out).map_err(io_err(&a.out))?;
    let stage = a
        .out
        .join(format!(".staging-snapshots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    let names = match crate::figures::snapshot_pngs(&snaps, &run.describe(&label), &stage) {
        Ok(n) => n,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e.into());
        }
    };
    for n in &names {
        let dst = a.out.join(n);
        std::fs::rename(stage.join(n), &dst).map_err(io_err(&dst))?;
    }
    let _ = std::fs::remove_dir_all(&stage);
    for s in &snaps {
        let o = &s.outputs;
        let hi = s
            .element_max_principal_pa
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let lo = s
            .element_max_principal_pa
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        println!(
            "t = {} s: F = {:.2} N, blade {:.3}\u{b0}, view {:.3} cm, element \u{3c3}\u{2081} {:.4e} .. {:.4e} dyn/cm\u{b2}",
            o.time_s,
            o.blade_force_n,
            o.blade_angle_rad.to_degrees(),
            o.view_m * 100.0,
            lo * 10.0,
            hi * 10.0
        );
    }
    for n in &names {
        println!("figure: {}", a.out.join(n).display());
    }
    Ok(())
}
