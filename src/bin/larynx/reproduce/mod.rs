//! `larynx reproduce`: the paper's study, its stiffness ranges, its figures
//! and the comparison of every result with the paper's (REPRODUCTION.md).
//!
//! * [`grid`] — the configurations (data, one line each), cases, stiffnesses,
//!   forces and the `--quick` and full designs;
//! * [`runner`] — the runs on a rayon pool with a progress bar, one record
//!   (a CSV row) per run, failures recorded;
//! * [`analysis`] — the ranges and the findings with their criteria (pure
//!   functions, unit-tested on synthetic tables);
//! * [`report`] — REPRODUCTION.md;
//! * [`snapshots`] — the deformation snapshots of Figs. 19–21 (the Fig. 19
//!   point run again for the study's patient, drawn at 2, 7 and 11 s);
//! * the figures — `crate::figures::reproduce` and
//!   `crate::figures::snapshots`.
//!
//! Everything is written into a staging folder inside `--out` and moved
//! into place at the end; invalid arguments are refused before anything is
//! created.

pub mod analysis;
pub mod causes;
pub mod grid;
pub mod report;
pub mod runner;
pub mod snapshots;

use crate::error::{io_err, CliResult};
use crate::ranges::{int, real, End::Closed, End::Open};
use grid::{configuration, Block, Case, Design, CONFIGURATIONS};
use laryngoscopy::error::Error;
use std::path::PathBuf;

/// Arguments of `larynx reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// The quick subset (CI: the five paper models, stiffness 2e6–10e6 dyn/cm² in 1e6 steps, 28/35/44/52 N).
    #[arg(long)]
    pub quick: bool,
    /// Output folder: runs.csv, REPRODUCTION.md, figures/*.png (created; the files are replaced only at the end).
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: the available cores).
    #[arg(long, value_parser = int(1..=1024))]
    pub threads: Option<usize>,
    /// Only these configurations (comma separated names; with --stiffnesses and --forces: a custom grid).
    #[arg(long, value_delimiter = ',')]
    pub configs: Vec<String>,
    /// Custom grid: stiffnesses, dyn/cm² (comma separated).
    #[arg(long, value_delimiter = ',', value_parser = real(Open(0.0), Closed(1e10)))]
    pub stiffnesses: Vec<f64>,
    /// Custom grid: peak forces, N (comma separated).
    #[arg(long, value_delimiter = ',', value_parser = real(Open(0.0), Closed(1000.0)))]
    pub forces: Vec<f64>,
    /// Patient file (JSON; default: the embedded paper subject).
    #[arg(long)]
    pub patient: Option<PathBuf>,
    /// Do not draw a progress bar (it is drawn only on a terminal anyway).
    #[arg(long)]
    pub no_progress: bool,
    /// Run nothing: analyse the runs.csv of an earlier `larynx reproduce` (the ranges, figures and report again).
    #[arg(long, conflicts_with_all = ["quick", "configs", "stiffnesses", "forces", "threads", "patient"])]
    pub from_csv: Option<PathBuf>,
}

/// Reads the records of an earlier study's `runs.csv`.
fn read_records(path: &std::path::Path) -> CliResult<Vec<runner::Record>> {
    let mut r = csv::Reader::from_path(path).map_err(crate::error::csv_err(path))?;
    let recs: Vec<runner::Record> = r
        .deserialize()
        .collect::<Result<_, _>>()
        .map_err(crate::error::csv_err(path))?;
    if recs.is_empty() {
        return Err(Error::invalid("--from-csv", path.display(), "a runs.csv with runs").into());
    }
    Ok(recs)
}

/// The design the arguments ask for (checked: nothing has run yet).
pub fn design(a: &ReproduceArgs) -> laryngoscopy::error::Result<Design> {
    for c in &a.configs {
        grid::configuration_for("--configs", c)?;
    }
    let custom = !a.stiffnesses.is_empty() || !a.forces.is_empty();
    if custom {
        if a.quick {
            return Err(Error::invalid(
                "--quick",
                "with --stiffnesses/--forces",
                "either --quick or a custom grid",
            ));
        }
        if a.stiffnesses.is_empty() || a.forces.is_empty() {
            return Err(Error::invalid(
                "--stiffnesses/--forces",
                "only one of them",
                "both, for a custom grid",
            ));
        }
    }
    let mut d = if custom {
        let configs: Vec<&'static str> = if a.configs.is_empty() {
            CONFIGURATIONS.iter().map(|c| c.name).collect()
        } else {
            a.configs
                .iter()
                .filter_map(|c| configuration(c))
                .map(|c| c.name)
                .collect()
        };
        Design::custom(Block {
            configs,
            cases: Case::ALL.to_vec(),
            stiffnesses_dyn: a.stiffnesses.clone(),
            forces_n: a.forces.clone(),
        })
    } else if a.quick {
        Design::quick()
    } else {
        Design::full()
    };
    if !custom && !a.configs.is_empty() {
        let keep: Vec<&'static str> = a
            .configs
            .iter()
            .filter_map(|c| configuration(c))
            .map(|c| c.name)
            .collect();
        for b in &mut d.blocks {
            b.configs.retain(|c| keep.contains(c));
        }
        d.description = format!("{} (only {})", d.description, keep.join(", "));
    }
    if d.runs().is_empty() {
        return Err(Error::invalid(
            "--configs",
            a.configs.join(","),
            "a selection with runs",
        ));
    }
    Ok(d)
}

/// `larynx reproduce`.
pub fn reproduce(a: &ReproduceArgs) -> CliResult<()> {
    let out = &a.out;
    let patient = match &a.patient {
        Some(p) => laryngoscopy::model::anatomy::Patient::from_file_or_builtin(p)?,
        None => laryngoscopy::model::anatomy::Patient::default(),
    };
    let patient_label = a
        .patient
        .as_ref()
        .map_or_else(|| "default".to_string(), |p| p.display().to_string());
    let (design, outcome) = if let Some(csv) = &a.from_csv {
        let records = read_records(csv)?;
        if out.exists() && !out.is_dir() {
            return Err(Error::invalid("--out", out.display(), "a folder (it is a file)").into());
        }
        let d = Design {
            name: "from-csv",
            description: format!("{} runs read from {}", records.len(), csv.display()),
            blocks: vec![],
        };
        let o = runner::Outcome {
            records,
            wall_s: f64::NAN,
            threads: 0,
        };
        (d, o)
    } else {
        let design = design(a)?;
        let base = laryngoscopy::model::ModelParameters::default();
        let threads = a
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let runs = design.runs();
        // Check the output folder can be made before the study runs.
        if out.exists() && !out.is_dir() {
            return Err(Error::invalid("--out", out.display(), "a folder (it is a file)").into());
        }
        eprintln!(
            "larynx reproduce: {} on {threads} threads",
            design.description
        );
        let outcome = runner::run_all(&runs, &patient, &base, threads, !a.no_progress)
            .map_err(|e| Error::Definition(format!("thread pool: {e}")))?;
        (design, outcome)
    };
    let table = analysis::Table::new(outcome.records.clone());
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let stage = out.join(format!(".staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir_all(stage.join("figures")).map_err(io_err(&stage))?;
    let mut command = String::from("larynx reproduce");
    if let Some(p) = &a.from_csv {
        command.push_str(&format!(" --from-csv {}", p.display()));
    }
    if a.quick {
        command.push_str(" --quick");
    }
    if !a.configs.is_empty() {
        command.push_str(&format!(" --configs {}", a.configs.join(",")));
    }
    if !a.stiffnesses.is_empty() {
        let s: Vec<String> = a.stiffnesses.iter().map(|s| format!("{s:e}")).collect();
        command.push_str(&format!(" --stiffnesses {}", s.join(",")));
    }
    if !a.forces.is_empty() {
        let s: Vec<String> = a.forces.iter().map(|s| s.to_string()).collect();
        command.push_str(&format!(" --forces {}", s.join(",")));
    }
    let write = || -> CliResult<Vec<String>> {
        let csv = crate::cli::csv_bytes(outcome.records.iter())?;
        let p = stage.join("runs.csv");
        std::fs::write(&p, csv).map_err(io_err(&p))?;
        let mut figs = crate::figures::reproduce_figures(&table, &stage.join("figures"))?;
        // Figs. 19–21: the Fig. 19 point run again for the study's patient
        // (not from a CSV, which holds no patient and no states)
        if a.from_csv.is_none() {
            let run = snapshots::SnapshotRun::fig19();
            match snapshots::write_snapshots(&run, &patient, &patient_label, &stage.join("figures"))
            {
                Ok(f) => figs.extend(f),
                Err(e) => eprintln!("larynx reproduce: no deformation snapshots: {e}"),
            }
        }
        let names: Vec<String> = figs.iter().map(|f| format!("figures/{f}")).collect();
        let md = report::markdown(&design, &table, &outcome, &names, &command);
        let p = stage.join("REPRODUCTION.md");
        std::fs::write(&p, md).map_err(io_err(&p))?;
        Ok(names)
    };
    let names = match write() {
        Ok(n) => n,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e);
        }
    };
    for name in ["runs.csv", "REPRODUCTION.md", "figures"] {
        let src = stage.join(name);
        let dst = out.join(name);
        if dst.is_dir() {
            std::fs::remove_dir_all(&dst).map_err(io_err(&dst))?;
        }
        std::fs::rename(&src, &dst).map_err(io_err(&dst))?;
    }
    let _ = std::fs::remove_dir_all(&stage);
    let f = analysis::findings(&table, &analysis::Reading::default_reading());
    let (agree, counted, missing) = analysis::count(&f);
    if outcome.wall_s.is_finite() {
        println!(
            "{} runs, {} failed, wall time {:.1} s on {} threads, median run {:.3} s",
            outcome.records.len(),
            outcome.failures(),
            outcome.wall_s,
            outcome.threads,
            outcome.median_run_s()
        );
    } else {
        println!(
            "{} runs read, {} failed",
            outcome.records.len(),
            outcome.failures()
        );
    }
    println!("{agree} of {counted} findings that are not inputs agree ({missing} not evaluable on this grid)");
    println!(
        "wrote {}, {}, {} figures in {}",
        out.join("runs.csv").display(),
        out.join("REPRODUCTION.md").display(),
        names.len(),
        out.join("figures").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(args: &[&str]) -> i32 {
        crate::cli::main_with_args(
            std::iter::once("larynx")
                .chain(args.iter().copied())
                .map(std::ffi::OsString::from),
        )
    }

    /// A tiny grid end to end: the CSV, the figures and the report are
    /// written; invalid arguments write nothing.
    #[test]
    fn reproduce_tiny_grid_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("repro");
        let o = out.to_str().unwrap();
        let code = run(&[
            "reproduce",
            "--out",
            o,
            "--configs",
            "linear,mooney-rivlin",
            "--stiffnesses",
            "3e6,4e6",
            "--forces",
            "35",
            "--threads",
            "2",
            "--no-progress",
        ]);
        assert_eq!(code, 0);
        let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        for c in [
            "config",
            "case",
            "stiffness_dyn_cm2",
            "peak_force_n",
            "view_cm",
            "blade_angle_deg",
            "status",
            "reason",
            "run_time_s",
        ] {
            assert!(header.iter().any(|h| h == c), "column {c} in {header:?}");
        }
        let rows: Vec<runner::Record> = r.deserialize().collect::<Result<_, _>>().unwrap();
        assert_eq!(rows.len(), 2 * 2 * 2);
        assert!(rows
            .iter()
            .all(|r| ["converged", "collapsed", "failed"].contains(&r.status.as_str())));
        let md = std::fs::read_to_string(out.join("REPRODUCTION.md")).unwrap();
        assert!(md.contains("findings that are not inputs agree"), "{md}");
        assert!(md.contains("INPUT"));
        assert!(md.contains("median run"));
        let figs: Vec<_> = std::fs::read_dir(out.join("figures"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert!(figs.len() >= 5, "{figs:?}");
        // the deformation snapshots of Figs. 19-21, listed in the report
        for f in [
            "snapshot_lateral.png",
            "snapshot_throat.png",
            "snapshot_inline.png",
        ] {
            assert!(figs.iter().any(|p| p.ends_with(f)), "{f} in {figs:?}");
            assert!(md.contains(&format!("figures/{f}")), "{f} in the report");
        }
        for f in &figs {
            assert_eq!(f.extension().and_then(|e| e.to_str()), Some("png"));
            let img = image::open(f).unwrap();
            assert!(img.width() > 100 && img.height() > 100);
        }
        // no staging folder left behind
        assert!(std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".staging")));

        // invalid arguments: exit 2 and nothing written
        let bad = dir.path().join("bad");
        let b = bad.to_str().unwrap();
        assert_eq!(run(&["reproduce", "--out", b, "--threads", "0"]), 2);
        assert_eq!(run(&["reproduce", "--out", b, "--configs", "granite"]), 2);
        assert_eq!(
            run(&[
                "reproduce",
                "--out",
                b,
                "--stiffnesses",
                "0,3e6",
                "--forces",
                "35"
            ]),
            2
        );
        assert_eq!(run(&["reproduce", "--out", b, "--stiffnesses", "3e6"]), 2);
        assert_eq!(
            run(&[
                "reproduce",
                "--out",
                b,
                "--quick",
                "--forces",
                "35",
                "--stiffnesses",
                "3e6"
            ]),
            2
        );
        assert!(!bad.exists());
        // the same runs analysed again from the CSV: the same findings
        let again = dir.path().join("again");
        let ag = again.to_str().unwrap();
        let csv_path = out.join("runs.csv");
        assert_eq!(
            run(&[
                "reproduce",
                "--out",
                ag,
                "--from-csv",
                csv_path.to_str().unwrap()
            ]),
            0
        );
        let md2 = std::fs::read_to_string(again.join("REPRODUCTION.md")).unwrap();
        let count = |m: &str| {
            m.lines()
                .find(|l| l.contains("findings that are not inputs agree"))
                .map(String::from)
        };
        assert_eq!(count(&md), count(&md2));
        assert!(md2.contains("read from"));
        assert_eq!(
            run(&[
                "reproduce",
                "--out",
                b,
                "--from-csv",
                csv_path.to_str().unwrap(),
                "--quick"
            ]),
            2
        );
        assert!(!bad.exists());
        // and an existing output is not touched by a refused run
        let before = std::fs::read(out.join("runs.csv")).unwrap();
        assert_eq!(run(&["reproduce", "--out", o, "--configs", "granite"]), 2);
        assert_eq!(std::fs::read(out.join("runs.csv")).unwrap(), before);
    }
}
