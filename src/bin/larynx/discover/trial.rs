//! Measured trials and clinical observations: the input of `larynx
//! discover`, and the output of `larynx synth`.
//!
//! # A trial
//! `<stem>.csv`, in the style of the FMI cross-check files: a header row,
//! `time` [s] first and strictly increasing, `blade_force` [N], then any of
//! the observed outputs [`OBSERVABLES`] (`view` [m],
//! `blade_tip_displacement` [m], `blade_angle` [rad]) under their FMU names,
//! so that a trial recorded from the FMU (fmpy's `simulate_fmu` result
//! written with `write_csv`) is valid input. Other columns are ignored and
//! listed. A value may be quoted. An empty cell of an observed column is a
//! missing sample (not fitted); a missing `time` or `blade_force` cell, a
//! non-numeric cell or NaN/±∞ is an error naming the file, row and column.
//!
//! `<stem>.json` beside it: `prosthesis_thickness` [m] (required; 0 for the
//! easy case), optionally `patient_file` (a file relative to the trial, or a
//! built-in patient name), optionally `noise` (observed column → standard
//! deviation in that column's unit), optionally `role` (`"fit"`, the
//! default, or `"holdout"`: not fitted, scored as held-out).
//!
//! # Clinical observations
//! `observations.json` in the same folder (optional): a list of scalar
//! observations `{ "name", "prosthesis_thickness" [m], "force" [N], "view"
//! [m], "sigma" [m] }`: the view reached at the peak of the paper's 17-s load
//! curve scaled to `force`, as the paper's easy and difficult cases.

use crate::error::{CliError, CliResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An output of the model that a trial may observe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observable {
    /// `view`, m.
    View,
    /// `blade_tip_displacement`, m.
    BladeTipDisplacement,
    /// `blade_angle`, rad.
    BladeAngle,
}

/// Every observable, in column order.
pub const OBSERVABLES: [Observable; 3] = [
    Observable::View,
    Observable::BladeTipDisplacement,
    Observable::BladeAngle,
];

impl Observable {
    /// The FMU variable (and CSV column) name.
    pub fn name(self) -> &'static str {
        match self {
            Observable::View => "view",
            Observable::BladeTipDisplacement => "blade_tip_displacement",
            Observable::BladeAngle => "blade_angle",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Observable::BladeAngle => "rad",
            _ => "m",
        }
    }

    /// The factor and unit in which reports show it (cm, deg).
    pub fn display(self) -> (f64, &'static str) {
        match self {
            Observable::BladeAngle => (180.0 / std::f64::consts::PI, "deg"),
            _ => (100.0, "cm"),
        }
    }

    /// The observable of a column name.
    pub fn from_name(name: &str) -> Option<Self> {
        OBSERVABLES.into_iter().find(|o| o.name() == name)
    }

    /// Its value in the model's outputs.
    pub fn of(self, o: &laryngoscopy::model::Outputs) -> f64 {
        match self {
            Observable::View => o.view_m,
            Observable::BladeTipDisplacement => o.blade_tip_displacement_m,
            Observable::BladeAngle => o.blade_angle_rad,
        }
    }
}

/// Whether a trial is fitted or held out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Fitted.
    #[default]
    Fit,
    /// Not fitted; its error is reported as the held-out error.
    Holdout,
}

/// The sidecar `<stem>.json` of a trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// Thickness of the prosthesis on the upper incisors, m (0: easy case).
    pub prosthesis_thickness: f64,
    /// Patient file (relative to the trial's folder) or built-in name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patient_file: Option<String>,
    /// Standard deviation of the measurement noise per observed column,
    /// in the column's unit.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub noise: BTreeMap<String, f64>,
    /// Fitted or held out.
    #[serde(default)]
    pub role: Role,
    /// What made the trial (written by `larynx synth`; not read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<serde_json::Value>,
}

/// One measured trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The file stem.
    pub name: String,
    /// The CSV file it was read from (for messages).
    pub path: PathBuf,
    /// Sample times, s, strictly increasing, ≥ 0.
    pub time: Vec<f64>,
    /// Blade load at each sample, N (linear between samples).
    pub force: Vec<f64>,
    /// Observed columns: samples (None: missing) per observable.
    pub observed: BTreeMap<Observable, Vec<Option<f64>>>,
    /// The sidecar.
    pub sidecar: Sidecar,
    /// Columns of the CSV that were not used.
    pub ignored_columns: Vec<String>,
}

/// A scalar clinical observation: the view at the peak of the paper's curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClinicalObservation {
    /// Name (e.g. "easy", "difficult").
    pub name: String,
    /// Prosthesis thickness, m.
    pub prosthesis_thickness: f64,
    /// Peak force of the paper's 17-s curve, N.
    pub force: f64,
    /// The observed view, m.
    pub view: f64,
    /// Its standard deviation, m.
    pub sigma: f64,
    /// Patient file or built-in name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patient_file: Option<String>,
}

/// Everything in a data folder.
#[derive(Debug, Clone, Default)]
pub struct DataSet {
    /// The trials, sorted by name.
    pub trials: Vec<Trial>,
    /// The clinical observations.
    pub observations: Vec<ClinicalObservation>,
}

fn data_err(
    file: &Path,
    row: Option<usize>,
    column: Option<&str>,
    reason: impl Into<String>,
) -> CliError {
    CliError::Data {
        file: file.to_path_buf(),
        row,
        column: column.map(str::to_string),
        reason: reason.into(),
    }
}

/// Parses one cell: a finite number (empty → None).
fn cell(s: &str, file: &Path, row: usize, column: &str, required: bool) -> CliResult<Option<f64>> {
    let s = s.trim();
    if s.is_empty() {
        return if required {
            Err(data_err(file, Some(row), Some(column), "empty cell"))
        } else {
            Ok(None)
        };
    }
    let v: f64 = s.parse().map_err(|_| {
        data_err(
            file,
            Some(row),
            Some(column),
            format!("\"{s}\" is not a number"),
        )
    })?;
    if !v.is_finite() {
        return Err(data_err(
            file,
            Some(row),
            Some(column),
            format!("{s} is not finite"),
        ));
    }
    Ok(Some(v))
}

impl Trial {
    /// Reads `<stem>.csv` and its sidecar `<stem>.json`.
    pub fn read(csv_path: &Path) -> CliResult<Trial> {
        let name = csv_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let json_path = csv_path.with_extension("json");
        let text = std::fs::read_to_string(&json_path).map_err(|e| {
            data_err(
                &json_path,
                None,
                None,
                format!("the trial's sidecar cannot be read: {e}"),
            )
        })?;
        let sidecar: Sidecar = serde_json::from_str(&text)
            .map_err(|e| data_err(&json_path, Some(e.line()), None, format!("{e}")))?;
        sidecar.check(&json_path)?;
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_path(csv_path)
            .map_err(|e| data_err(csv_path, None, None, format!("{e}")))?;
        let header: Vec<String> = rd
            .headers()
            .map_err(|e| data_err(csv_path, Some(1), None, format!("{e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        if header.first().map(String::as_str) != Some("time") {
            return Err(data_err(
                csv_path,
                Some(1),
                header.first().map(String::as_str),
                "the first column must be `time` [s]",
            ));
        }
        let force_col = header
            .iter()
            .position(|h| h == "blade_force")
            .ok_or_else(|| {
                data_err(
                    csv_path,
                    Some(1),
                    Some("blade_force"),
                    "missing column `blade_force` [N]",
                )
            })?;
        let mut obs_cols = vec![];
        let mut ignored = vec![];
        for (k, h) in header.iter().enumerate().skip(1) {
            if k == force_col {
                continue;
            }
            match Observable::from_name(h) {
                Some(o) if obs_cols.iter().any(|&(_, p)| p == o) => {
                    return Err(data_err(csv_path, Some(1), Some(h), "duplicate column"))
                }
                Some(o) => obs_cols.push((k, o)),
                None => ignored.push(h.clone()),
            }
        }
        if obs_cols.is_empty() {
            return Err(data_err(
                csv_path,
                Some(1),
                None,
                "no observed column: give at least one of view [m], blade_tip_displacement [m], \
                 blade_angle [rad]",
            ));
        }
        for key in sidecar.noise.keys() {
            if !obs_cols.iter().any(|&(_, o)| o.name() == key) {
                return Err(data_err(
                    &json_path,
                    None,
                    Some(key),
                    "noise given for a column the trial does not observe",
                ));
            }
        }
        let mut time = vec![];
        let mut force = vec![];
        let mut observed: BTreeMap<Observable, Vec<Option<f64>>> =
            obs_cols.iter().map(|&(_, o)| (o, vec![])).collect();
        for (i, rec) in rd.records().enumerate() {
            let row = i + 2; // 1-based, the header is row 1
            let rec = rec.map_err(|e| data_err(csv_path, Some(row), None, format!("{e}")))?;
            if rec.len() != header.len() {
                return Err(data_err(
                    csv_path,
                    Some(row),
                    None,
                    format!("{} cells, the header has {}", rec.len(), header.len()),
                ));
            }
            let t = cell(&rec[0], csv_path, row, "time", true)?.unwrap_or_default();
            if t < 0.0 {
                return Err(data_err(csv_path, Some(row), Some("time"), "negative time"));
            }
            if let Some(&last) = time.last() {
                if !(t > last) {
                    return Err(data_err(
                        csv_path,
                        Some(row),
                        Some("time"),
                        format!("time {t} does not increase (previous row: {last})"),
                    ));
                }
            }
            let f = cell(&rec[force_col], csv_path, row, "blade_force", true)?.unwrap_or_default();
            if !(0.0..=1e4).contains(&f) {
                return Err(data_err(
                    csv_path,
                    Some(row),
                    Some("blade_force"),
                    format!("{f} N is outside [0, 1e4] N"),
                ));
            }
            time.push(t);
            force.push(f);
            for &(k, o) in &obs_cols {
                let v = cell(&rec[k], csv_path, row, o.name(), false)?;
                observed.get_mut(&o).expect("column").push(v);
            }
        }
        if time.len() < 2 {
            return Err(data_err(
                csv_path,
                None,
                None,
                format!("{} data rows; a trial needs at least 2", time.len()),
            ));
        }
        Ok(Trial {
            name,
            path: csv_path.to_path_buf(),
            time,
            force,
            observed,
            sidecar,
            ignored_columns: ignored,
        })
    }

    /// Writes `<dir>/<name>.csv` and `<dir>/<name>.json`.
    pub fn write(&self, dir: &Path) -> CliResult<()> {
        let csv_path = dir.join(format!("{}.csv", self.name));
        let mut w = csv::Writer::from_path(&csv_path).map_err(crate::error::csv_err(&csv_path))?;
        let mut header = vec!["time".to_string(), "blade_force".to_string()];
        header.extend(self.observed.keys().map(|o| o.name().to_string()));
        w.write_record(&header)
            .map_err(crate::error::csv_err(&csv_path))?;
        for i in 0..self.time.len() {
            let mut rec = vec![format!("{}", self.time[i]), format!("{}", self.force[i])];
            for col in self.observed.values() {
                rec.push(col[i].map(|v| format!("{v:e}")).unwrap_or_default());
            }
            w.write_record(&rec)
                .map_err(crate::error::csv_err(&csv_path))?;
        }
        w.flush().map_err(crate::error::io_err(&csv_path))?;
        let json_path = dir.join(format!("{}.json", self.name));
        let text = serde_json::to_string_pretty(&self.sidecar).expect("a sidecar serialises");
        std::fs::write(&json_path, text + "\n").map_err(crate::error::io_err(&json_path))
    }

    /// The noise σ of an observed column given in the sidecar.
    pub fn given_noise(&self, o: Observable) -> Option<f64> {
        self.sidecar.noise.get(o.name()).copied()
    }

    /// Number of observed samples.
    pub fn samples(&self) -> usize {
        self.observed
            .values()
            .map(|c| c.iter().filter(|v| v.is_some()).count())
            .sum()
    }
}

impl Sidecar {
    fn check(&self, path: &Path) -> CliResult<()> {
        let t = self.prosthesis_thickness;
        if !(0.0..=0.05).contains(&t) {
            return Err(data_err(
                path,
                None,
                Some("prosthesis_thickness"),
                format!("{t} m is outside [0, 0.05] m"),
            ));
        }
        for (k, &s) in &self.noise {
            if Observable::from_name(k).is_none() {
                return Err(data_err(
                    path,
                    None,
                    Some(k),
                    "noise of an unknown column (allowed: view, blade_tip_displacement, \
                     blade_angle)",
                ));
            }
            if !(s > 0.0 && s.is_finite()) {
                return Err(data_err(
                    path,
                    None,
                    Some(k),
                    format!("noise {s} must be a finite standard deviation > 0"),
                ));
            }
        }
        Ok(())
    }
}

impl ClinicalObservation {
    fn check(&self, path: &Path) -> CliResult<()> {
        let bad = |field: &str, v: f64, allowed: &str| {
            data_err(
                path,
                None,
                Some(field),
                format!("{}: {v} (allowed: {allowed})", self.name),
            )
        };
        if !(0.0..=0.05).contains(&self.prosthesis_thickness) {
            return Err(bad(
                "prosthesis_thickness",
                self.prosthesis_thickness,
                "[0, 0.05] m",
            ));
        }
        if !(self.force > 0.0 && self.force <= 1e3) {
            return Err(bad("force", self.force, "(0, 1000] N"));
        }
        if !self.view.is_finite() || self.view.abs() > 1.0 {
            return Err(bad("view", self.view, "[-1, 1] m"));
        }
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return Err(bad("sigma", self.sigma, "> 0 m"));
        }
        Ok(())
    }
}

impl DataSet {
    /// Reads every `*.csv` of `dir` (with its sidecar) and
    /// `observations.json` if present.
    pub fn read(dir: &Path) -> CliResult<DataSet> {
        let entries = std::fs::read_dir(dir).map_err(crate::error::io_err(dir))?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .collect();
        paths.sort();
        let trials = paths
            .iter()
            .map(|p| Trial::read(p))
            .collect::<CliResult<Vec<_>>>()?;
        let obs_path = dir.join("observations.json");
        let observations = if obs_path.exists() {
            let text =
                std::fs::read_to_string(&obs_path).map_err(crate::error::io_err(&obs_path))?;
            let obs: Vec<ClinicalObservation> = serde_json::from_str(&text)
                .map_err(|e| data_err(&obs_path, Some(e.line()), None, format!("{e}")))?;
            for o in &obs {
                o.check(&obs_path)?;
            }
            obs
        } else {
            vec![]
        };
        if trials.is_empty() && observations.is_empty() {
            return Err(data_err(
                dir,
                None,
                None,
                "no trial (<stem>.csv with <stem>.json) and no observations.json",
            ));
        }
        Ok(DataSet {
            trials,
            observations,
        })
    }

    /// Resolves a trial's `patient_file` (relative to its folder, or a built-in name).
    pub fn patient_path(trial: &Trial) -> Option<PathBuf> {
        trial.sidecar.patient_file.as_ref().map(|p| {
            let rel = trial.path.parent().unwrap_or(Path::new(".")).join(p);
            if rel.exists() {
                rel
            } else {
                PathBuf::from(p)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, stem: &str, csv: &str, json: &str) -> PathBuf {
        let p = dir.join(format!("{stem}.csv"));
        std::fs::write(&p, csv).unwrap();
        std::fs::write(dir.join(format!("{stem}.json")), json).unwrap();
        p
    }

    fn message(r: CliResult<Trial>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn a_good_trial_is_read_with_quotes_missing_samples_and_ignored_columns() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "t1",
            "\"time\",\"blade_force\",\"view\",\"contact_force\",\"blade_angle\"\n\
             0,0,-0.017,0,0\n1,2.5,,1.0,0.01\n2,5,-0.016,2,0.02\n",
            r#"{"prosthesis_thickness": 0.0, "noise": {"view": 0.001}}"#,
        );
        let t = Trial::read(&p).unwrap();
        assert_eq!(t.time, vec![0.0, 1.0, 2.0]);
        assert_eq!(t.force, vec![0.0, 2.5, 5.0]);
        assert_eq!(t.observed[&Observable::View][1], None);
        assert_eq!(t.observed[&Observable::BladeAngle][2], Some(0.02));
        assert_eq!(t.ignored_columns, vec!["contact_force".to_string()]);
        assert_eq!(t.given_noise(Observable::View), Some(0.001));
        assert_eq!(t.samples(), 5);
        // round trip
        let d2 = tempfile::tempdir().unwrap();
        t.write(d2.path()).unwrap();
        let back = Trial::read(&d2.path().join("t1.csv")).unwrap();
        assert_eq!(back.time, t.time);
        assert_eq!(back.observed, t.observed);
    }

    #[test]
    fn bad_files_name_file_row_and_column() {
        let d = tempfile::tempdir().unwrap();
        let json = r#"{"prosthesis_thickness": 0.0}"#;
        let cases = [
            ("t,blade_force,view\n0,0,0\n1,1,0\n", "row 1", "column `t`"),
            ("time,view\n0,0\n1,0\n", "row 1", "column `blade_force`"),
            (
                "time,blade_force\n0,0\n1,0\n",
                "row 1",
                "no observed column",
            ),
            (
                "time,blade_force,view\n0,0,0\n1,x,0\n",
                "row 3",
                "column `blade_force`",
            ),
            (
                "time,blade_force,view\n0,0,0\n1,1,NaN\n",
                "row 3",
                "column `view`",
            ),
            (
                "time,blade_force,view\n0,0,0\n0,1,0\n",
                "row 3",
                "does not increase",
            ),
            (
                "time,blade_force,view\n0,0,0\n1,,0\n",
                "row 3",
                "empty cell",
            ),
            ("time,blade_force,view\n0,0,0\n1,1\n", "row 3", "cells"),
            ("time,blade_force,view\n0,0,0\n1,-1,0\n", "row 3", "outside"),
        ];
        for (k, (csv, row, what)) in cases.iter().enumerate() {
            let p = write(d.path(), &format!("bad{k}"), csv, json);
            let m = message(Trial::read(&p));
            assert!(m.contains(&format!("bad{k}.csv")), "{m}");
            assert!(m.contains(row), "{m}");
            assert!(m.contains(what), "case {k}: {m}");
        }
        let p = write(
            d.path(),
            "side",
            "time,blade_force,view\n0,0,0\n1,1,0\n",
            r#"{"prosthesis_thickness": 0.2}"#,
        );
        let m = message(Trial::read(&p));
        assert!(
            m.contains("side.json") && m.contains("prosthesis_thickness"),
            "{m}"
        );
        let p = write(
            d.path(),
            "noise",
            "time,blade_force,view\n0,0,0\n1,1,0\n",
            r#"{"prosthesis_thickness": 0.0, "noise": {"blade_angle": 0.01}}"#,
        );
        let m = message(Trial::read(&p));
        assert!(
            m.contains("blade_angle") && m.contains("does not observe"),
            "{m}"
        );
    }
}
