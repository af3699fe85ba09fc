//! Curve figures: the view of the cords of several `larynx simulate` runs
//! (formerly `scripts/plot_views.py`) and the tongue-block benchmark
//! (formerly `scripts/plot_block.py`).

use std::path::{Path, PathBuf};

use plotters::style::colors::BLACK;
use plotters::style::text_anchor::{HPos, VPos};
use serde::Deserialize;

use super::canvas::{
    auto_range, font_px, legend, legend_size, lw, opaque, rgb, rgba, Axes, Canvas, Handle,
    LineStyle, Marker, P,
};
use super::{read_err, FigureError};

/// matplotlib's default colour cycle (tab10).
const TAB10: [u32; 10] = [
    0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22,
    0x17becf,
];

/// These figures are 120 dpi (the lateral ones 130).
const FONT: f64 = 120.0 / 130.0;
/// Figure size: 11 × 4.2 in at 120 dpi.
pub(crate) const CURVES_SIZE: (u32, u32) = (1320, 504);

/// Reads the rows of a CSV file into `T` after checking that its header
/// has the `columns`.
fn read_csv<T: for<'de> Deserialize<'de>>(
    path: &Path,
    columns: &[&str],
) -> Result<Vec<T>, FigureError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| read_err(path, e))?;
    let headers = r.headers().map_err(|e| read_err(path, e))?.clone();
    for c in columns {
        if !headers.iter().any(|h| h.trim() == *c) {
            return Err(FigureError::MissingColumn {
                path: path.to_path_buf(),
                column: c.to_string(),
            });
        }
    }
    let rows = r
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|e| read_err(path, e))?;
    if rows.is_empty() {
        return Err(read_err(path, "no data rows"));
    }
    Ok(rows)
}

// ---------------------------------------------------------------------------
// views

/// The time series of one `larynx simulate` run (its `timeseries.csv`).
#[derive(Debug, Clone, Default)]
pub struct ViewRun {
    /// Run name (the legend label), e.g. the output folder's name.
    pub name: String,
    pub time_s: Vec<f64>,
    pub view_m: Vec<f64>,
    pub blade_force_n: Vec<f64>,
}

/// The best view of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSummary {
    pub run: String,
    pub best_view_cm: f64,
    pub at_time_s: f64,
    pub force_n: f64,
}

#[derive(Deserialize)]
struct ViewRow {
    time_s: f64,
    view_m: f64,
    blade_force_n: f64,
}

impl ViewRun {
    /// Reads `dir/timeseries.csv`; the run is named after `name`.
    pub fn read(path: &Path, name: &str) -> Result<Self, FigureError> {
        let rows: Vec<ViewRow> = read_csv(path, &["time_s", "view_m", "blade_force_n"])?;
        Ok(ViewRun {
            name: name.to_string(),
            time_s: rows.iter().map(|r| r.time_s).collect(),
            view_m: rows.iter().map(|r| r.view_m).collect(),
            blade_force_n: rows.iter().map(|r| r.blade_force_n).collect(),
        })
    }

    /// Index of the best (largest) view.
    fn best(&self) -> usize {
        (0..self.view_m.len())
            .max_by(|&a, &b| self.view_m[a].total_cmp(&self.view_m[b]))
            .unwrap_or(0)
    }
}

/// Reads `out/<run>/timeseries.csv` for each run.
pub fn read_views<S: AsRef<str>>(out: &Path, runs: &[S]) -> Result<Vec<ViewRun>, FigureError> {
    runs.iter()
        .map(|r| ViewRun::read(&out.join(r.as_ref()).join("timeseries.csv"), r.as_ref()))
        .collect()
}

fn check_lengths(path_hint: &str, cols: &[(&str, usize)]) -> Result<(), FigureError> {
    let n = cols[0].1;
    for (name, len) in cols {
        if *len != n {
            return Err(FigureError::InvalidField {
                field: format!("{path_hint}.{name}"),
                reason: format!("has {len} values, `{}` has {n}", cols[0].0),
            });
        }
        if *len == 0 {
            return Err(FigureError::MissingField {
                field: format!("{path_hint}.{name}"),
                reason: "no values".into(),
            });
        }
    }
    Ok(())
}

/// Two panels, view of the cords against time and against the blade force
/// (loading branch, up to the best view), into the PNG `path`; returns the
/// best view of each run.
pub fn views_png(runs: &[ViewRun], path: &Path) -> Result<Vec<ViewSummary>, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Empty("run"));
    }
    for r in runs {
        check_lengths(
            &r.name,
            &[
                ("time_s", r.time_s.len()),
                ("view_m", r.view_m.len()),
                ("blade_force_n", r.blade_force_n.len()),
            ],
        )?;
    }
    let cm = |r: &ViewRun| -> Vec<f64> { r.view_m.iter().map(|v| 100.0 * v).collect() };
    let summary: Vec<ViewSummary> = runs
        .iter()
        .map(|r| {
            let k = r.best();
            ViewSummary {
                run: r.name.clone(),
                best_view_cm: 100.0 * r.view_m[k],
                at_time_s: r.time_s[k],
                force_n: r.blade_force_n[k],
            }
        })
        .collect();
    let series_a: Vec<Vec<P>> = runs
        .iter()
        .map(|r| r.time_s.iter().copied().zip(cm(r)).collect())
        .collect();
    let series_b: Vec<Vec<P>> = runs
        .iter()
        .map(|r| {
            let k = r.best();
            r.blade_force_n[..=k].iter().copied().zip(cm(r)).collect()
        })
        .collect();
    let yr = auto_range(
        series_a
            .iter()
            .chain(&series_b)
            .flatten()
            .map(|p| p.1)
            .chain([0.0, 1.8]),
    );
    let (w, h) = CURVES_SIZE;
    let c = Canvas::new(path, w, h)?;
    let [a, b] = two_panels(w, h, false);
    let a = Axes {
        xr: auto_range(series_a.iter().flatten().map(|p| p.0)),
        yr,
        ..a
    };
    let b = Axes {
        xr: auto_range(series_b.iter().flatten().map(|p| p.0)),
        yr,
        ..b
    };
    for (ax, series) in [(&a, &series_a), (&b, &series_b)] {
        ax.grid(&c, 0.3)?;
        ax.hline(&c, 0.0, opaque(BLACK), lw(0.8) * FONT, LineStyle::Solid)?;
        ax.hline(
            &c,
            1.8,
            rgba(0x808080, 1.0),
            lw(0.8) * FONT,
            LineStyle::Dashed,
        )?;
        for (i, s) in series.iter().enumerate() {
            line_with_markers(&c, ax, s, TAB10[i % 10])?;
        }
        ax.frame(&c)?;
        ax.ylabel(&c, "view of the cords (cm)")?;
    }
    let fs8 = font_px(8.0 * FONT);
    c.text(
        "cords length 1.8 cm",
        a.px((0.2, 1.85)),
        fs8,
        rgba(0x808080, 1.0),
        HPos::Left,
        VPos::Bottom,
        false,
    )?;
    a.xlabel(&c, "time (s)")?;
    b.xlabel(&c, "blade force (N), loading branch")?;
    a.title(&c, &["View against time"], 12.0)?;
    b.title(&c, &["View against force"], 12.0)?;
    let entries: Vec<(Handle, String)> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (line_mark_handle(TAB10[i % 10]), r.name.clone()))
        .collect();
    let (lw_, _, _) = legend_size(&c, &entries, 1, 8.0 * FONT);
    legend(
        &c,
        &entries,
        1,
        8.0 * FONT,
        (a.x0 + a.w - lw_ - 12.0, a.y0 + 10.0),
        true,
    )?;
    c.finish()?;
    Ok(summary)
}

/// The command line of `larynx figures views` (formerly `scripts/plot_views.py`): `OUT RUN...`; reads
/// `OUT/<RUN>/timeseries.csv`, writes `OUT/views.png`, prints the table of
/// best views and returns the figure's path.
pub fn views_cli<S: AsRef<str>>(out: &Path, runs: &[S]) -> Result<PathBuf, FigureError> {
    let data = read_views(out, runs)?;
    let png = out.join("views.png");
    let summary = views_png(&data, &png)?;
    println!(
        "{:28} {:>15} {:>9} {:>10}",
        "run", "best view (cm)", "at t (s)", "force (N)"
    );
    for s in &summary {
        println!(
            "{:28} {:15.3} {:9.1} {:10.1}",
            s.run, s.best_view_cm, s.at_time_s, s.force_n
        );
    }
    println!("figure: {}", png.display());
    Ok(png)
}

// ---------------------------------------------------------------------------
// tongue block

/// One block run (a CSV written by `larynx block`).
#[derive(Debug, Clone, Default)]
pub struct BlockRun {
    /// Legend label.
    pub label: String,
    pub time_s: Vec<f64>,
    pub pressure_pa: Vec<f64>,
    pub uz_top_centre_m: Vec<f64>,
}

#[derive(Deserialize)]
struct BlockRow {
    #[serde(default)]
    time_s: f64,
    pressure_pa: f64,
    uz_top_centre_m: f64,
}

impl BlockRun {
    /// Reads a `larynx block` CSV (`pressure_pa`, `uz_top_centre_m`, and
    /// `time_s` for the viscoelastic run).
    pub fn read(path: &Path, label: &str, with_time: bool) -> Result<Self, FigureError> {
        let cols: &[&str] = if with_time {
            &["time_s", "pressure_pa", "uz_top_centre_m"]
        } else {
            &["pressure_pa", "uz_top_centre_m"]
        };
        let rows: Vec<BlockRow> = read_csv(path, cols)?;
        Ok(BlockRun {
            label: label.to_string(),
            time_s: rows.iter().map(|r| r.time_s).collect(),
            pressure_pa: rows.iter().map(|r| r.pressure_pa).collect(),
            uz_top_centre_m: rows.iter().map(|r| r.uz_top_centre_m).collect(),
        })
    }
}

/// The block benchmark's curves: elastic runs (displacement against
/// pressure) and the viscoelastic run (displacement and pressure against time).
#[derive(Debug, Clone, Default)]
pub struct BlockCurves {
    pub elastic: Vec<BlockRun>,
    pub viscoelastic: BlockRun,
}

/// The numbers `scripts/plot_block.py` printed.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockSummary {
    /// Label and final top-centre vertical displacement (mm) of each elastic run.
    pub elastic_final_mm: Vec<(String, f64)>,
    /// Viscoelastic displacement (mm) at the end of the ramp (the sample
    /// nearest 11 s) and at the end, with their times.
    pub visco_ramp_end: (f64, f64),
    pub visco_end: (f64, f64),
}

/// The files `scripts/run` writes into `out/block/`, with their labels.
pub const BLOCK_FILES: [(&str, &str); 3] = [
    ("neo-Hookean, follower", "neo_hookean_follower.csv"),
    ("neo-Hookean, dead", "neo_hookean_dead.csv"),
    (
        "Mooney-Rivlin C01/C10=0.5, follower",
        "mooney_rivlin_follower.csv",
    ),
];

/// Reads the block CSVs of `dir` ([`BLOCK_FILES`] and `viscoelastic.csv`).
pub fn read_block_dir(dir: &Path) -> Result<BlockCurves, FigureError> {
    let elastic = BLOCK_FILES
        .iter()
        .map(|(label, f)| BlockRun::read(&dir.join(f), label, false))
        .collect::<Result<Vec<_>, _>>()?;
    let viscoelastic = BlockRun::read(&dir.join("viscoelastic.csv"), "displacement", true)?;
    Ok(BlockCurves {
        elastic,
        viscoelastic,
    })
}

/// Two panels: the elastic runs' top-centre displacement against the
/// pressure, and the viscoelastic run's displacement and pressure (right
/// axis) against time, into the PNG `path`.
pub fn block_png(curves: &BlockCurves, path: &Path) -> Result<BlockSummary, FigureError> {
    let v = &curves.viscoelastic;
    for r in curves.elastic.iter() {
        check_lengths(
            &r.label,
            &[
                ("pressure_pa", r.pressure_pa.len()),
                ("uz_top_centre_m", r.uz_top_centre_m.len()),
            ],
        )?;
    }
    check_lengths(
        "viscoelastic",
        &[
            ("time_s", v.time_s.len()),
            ("pressure_pa", v.pressure_pa.len()),
            ("uz_top_centre_m", v.uz_top_centre_m.len()),
        ],
    )?;
    let mm = |u: &[f64]| -> Vec<f64> { u.iter().map(|u| -u * 1e3).collect() };
    let elastic: Vec<Vec<P>> = curves
        .elastic
        .iter()
        .map(|r| {
            r.pressure_pa
                .iter()
                .map(|p| p / 1e3)
                .zip(mm(&r.uz_top_centre_m))
                .collect()
        })
        .collect();
    let disp: Vec<P> = v
        .time_s
        .iter()
        .copied()
        .zip(mm(&v.uz_top_centre_m))
        .collect();
    let pres: Vec<P> = v
        .time_s
        .iter()
        .copied()
        .zip(v.pressure_pa.iter().map(|p| p / 1e3))
        .collect();
    let near = |t: f64| {
        (0..v.time_s.len())
            .min_by(|&a, &b| (v.time_s[a] - t).abs().total_cmp(&(v.time_s[b] - t).abs()))
            .unwrap_or(0)
    };
    let (k11, kend) = (near(11.0), v.time_s.len() - 1);
    let summary = BlockSummary {
        elastic_final_mm: curves
            .elastic
            .iter()
            .map(|r| {
                (
                    r.label.clone(),
                    r.uz_top_centre_m.last().map_or(f64::NAN, |u| u * 1e3),
                )
            })
            .collect(),
        visco_ramp_end: (v.time_s[k11], v.uz_top_centre_m[k11] * 1e3),
        visco_end: (v.time_s[kend], v.uz_top_centre_m[kend] * 1e3),
    };

    let (w, h) = CURVES_SIZE;
    let c = Canvas::new(path, w, h)?;
    let [a, b] = two_panels(w, h, true);
    let a = Axes {
        xr: auto_range(elastic.iter().flatten().map(|p| p.0)),
        yr: auto_range(elastic.iter().flatten().map(|p| p.1)),
        ..a
    };
    let b = Axes {
        xr: auto_range(disp.iter().map(|p| p.0)),
        yr: auto_range(disp.iter().map(|p| p.1)),
        ..b
    };
    let pr = auto_range(pres.iter().map(|p| p.1));
    a.grid(&c, 0.3)?;
    for (i, s) in elastic.iter().enumerate() {
        line_with_markers(&c, &a, s, TAB10[i % 10])?;
    }
    a.frame(&c)?;
    a.xlabel(&c, "top pressure (kPa)")?;
    a.ylabel(&c, "downward displacement of top centre (mm)")?;
    a.title(&c, &["Elastic tongue block, 280 hex8 Q1/P0"], 12.0)?;
    let entries: Vec<(Handle, String)> = curves
        .elastic
        .iter()
        .enumerate()
        .map(|(i, r)| (line_mark_handle(TAB10[i % 10]), r.label.clone()))
        .collect();
    legend(
        &c,
        &entries,
        1,
        8.0 * FONT,
        (a.x0 + 12.0, a.y0 + 10.0),
        true,
    )?;

    b.grid(&c, 0.3)?;
    // the pressure on the right axis: map its range onto b's
    let b2 = Axes { yr: pr, ..b };
    c.polyline(
        &b2.pxs(&pres),
        rgba(0x808080, 1.0),
        lw(1.5) * FONT,
        LineStyle::Dashed,
    )?;
    c.polyline(
        &b.pxs(&disp),
        opaque(rgb(TAB10[0])),
        lw(1.5) * FONT,
        LineStyle::Solid,
    )?;
    b.frame(&c)?;
    b.right_axis(&c, pr, "pressure (kPa)")?;
    b.xlabel(&c, "time (s)")?;
    b.ylabel(&c, "downward displacement of top centre (mm)")?;
    b.title(
        &c,
        &["Viscoelastic block: g\u{221e}=0.3, \u{3c4}=1, 11, 111 s"],
        12.0,
    )?;
    c.finish()?;
    Ok(summary)
}

/// The command line of `larynx figures block` (formerly `scripts/plot_block.py`): `[DIR]` (default
/// `out/block`); writes `DIR/tongue_block.png`, prints the displacements
/// and returns the figure's path.
pub fn block_cli(dir: &Path) -> Result<PathBuf, FigureError> {
    let curves = read_block_dir(dir)?;
    let png = dir.join("tongue_block.png");
    let s = block_png(&curves, &png)?;
    println!("tongue block, top-centre vertical displacement at 10 kPa:");
    for (label, mm) in &s.elastic_final_mm {
        println!("  {label:38} {mm:9.4} mm");
    }
    println!(
        "  viscoelastic at {} s / {} s: {:.4} / {:.4} mm (creep under held load)",
        super::canvas::fmt_g(s.visco_ramp_end.0),
        super::canvas::fmt_g(s.visco_end.0),
        s.visco_ramp_end.1,
        s.visco_end.1
    );
    println!("figure: {}", png.display());
    Ok(png)
}

// ---------------------------------------------------------------------------
// shared

/// Two side-by-side axes of a `w` × `h` figure (ranges to be set);
/// `twin`: room for a right axis on the second.
fn two_panels(w: u32, h: u32, twin: bool) -> [Axes; 2] {
    let (w, h) = (w as f64, h as f64);
    let (left, gap, right, top, bottom) = (85.0, 105.0, if twin { 80.0 } else { 20.0 }, 40.0, 58.0);
    let pw = (w - left - gap - right) / 2.0;
    let ax = |x0: f64| Axes {
        x0,
        y0: top,
        w: pw,
        h: h - top - bottom,
        xr: (0.0, 1.0),
        yr: (0.0, 1.0),
        font: FONT,
    };
    [ax(left), ax(left + pw + gap)]
}

fn line_mark_handle(color: u32) -> Handle {
    Handle::LineMark {
        color: opaque(rgb(color)),
        width: lw(1.5) * FONT,
        size: 4.5,
    }
}

/// matplotlib's "o-" with ms = 3.
fn line_with_markers(c: &Canvas, ax: &Axes, pts: &[P], color: u32) -> Result<(), FigureError> {
    let col = opaque(rgb(color));
    let p = ax.pxs(pts);
    c.polyline(&p, col, lw(1.5) * FONT, LineStyle::Solid)?;
    for q in p {
        c.marker(Marker::Circle, q, 4.5, col, col)?;
    }
    Ok(())
}
