//! The figures of `larynx reproduce` (analogues of the paper's Figs. 8–18),
//! drawn from the study's records: the model's lines, the paper's values as
//! black markers (and its stiffness ranges as black bars) beside them.
//! Axes in the paper's units: stiffness in 10⁶ dyn/cm², views in cm, forces in N.

use std::path::Path;

use plotters::style::colors::BLACK;

use super::canvas::{
    auto_range, font_px, legend, legend_size, lw, opaque, rgb, rgba, tick_label, viridis, Axes,
    Canvas, HPos, Handle, LineStyle, Marker, VPos, P,
};
use super::FigureError;
use crate::reproduce::analysis::{
    easy_band, Table, CORDS_CM, DIFFICULT_BAND_CM, DIFFICULT_FORCE_N, EASY_FORCE_N,
};
use crate::reproduce::grid::{Case, PaperModel, CONFIGURATIONS};
use crate::reproduce::runner::COLLAPSED;

const TAB10: [u32; 10] = [
    0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22,
    0x17becf,
];
const FONT: f64 = 120.0 / 130.0;
const SIZE1: (u32, u32) = (900, 560);
const SIZE2: (u32, u32) = (1500, 560);

/// A line of the model: (x, view or None for a failed run, collapsed).
struct Series {
    label: String,
    pts: Vec<(f64, Option<f64>, bool)>,
    color: RgbHex,
}

type RgbHex = u32;

/// A paper value: a black marker.
struct Mark {
    p: P,
}

/// A paper range of stiffness at a view: a black bar (with the model's
/// colour inside when several models share the panel).
struct Bar {
    x: (f64, f64),
    y: f64,
    color: Option<u32>,
}

#[derive(Default)]
struct Panel {
    title: String,
    xlabel: String,
    series: Vec<Series>,
    marks: Vec<Mark>,
    bars: Vec<Bar>,
    band: Option<(f64, f64)>,
}

fn panels(w: u32, h: u32, n: usize) -> Vec<Axes> {
    let (w, h) = (w as f64, h as f64);
    let (left, gap, right, top, bottom) = (80.0, 95.0, 20.0, 40.0, 58.0);
    let pw = (w - left - right - gap * (n as f64 - 1.0)) / n as f64;
    (0..n)
        .map(|k| Axes {
            x0: left + k as f64 * (pw + gap),
            y0: top,
            w: pw,
            h: h - top - bottom,
            xr: (0.0, 1.0),
            yr: (0.0, 1.0),
            font: FONT,
        })
        .collect()
}

fn draw(path: &Path, size: (u32, u32), ps: &[Panel]) -> Result<(), FigureError> {
    let c = Canvas::new(path, size.0, size.1)?;
    for (ax, p) in panels(size.0, size.1, ps.len()).into_iter().zip(ps) {
        let xs = p
            .series
            .iter()
            .flat_map(|s| s.pts.iter().map(|q| q.0))
            .chain(p.marks.iter().map(|m| m.p.0))
            .chain(p.bars.iter().flat_map(|b| [b.x.0, b.x.1]));
        let ys = p
            .series
            .iter()
            .flat_map(|s| s.pts.iter().filter_map(|q| q.1))
            .chain(p.marks.iter().map(|m| m.p.1))
            .chain(p.bars.iter().map(|b| b.y))
            .chain(p.band.map_or(vec![], |b| vec![b.0, b.1]))
            .chain([0.0]);
        let ax = Axes {
            xr: auto_range(xs),
            yr: auto_range(ys),
            ..ax
        };
        ax.grid(&c, 0.3)?;
        if let Some((lo, hi)) = p.band {
            let a = ax.px((ax.xr.0, hi));
            let b = ax.px((ax.xr.1, lo));
            c.rect(a, b, Some(rgba(0x2ca02c, 0.18)), None)?;
        }
        ax.hline(&c, 0.0, opaque(BLACK), lw(0.8) * FONT, LineStyle::Solid)?;
        if ax.yr.1 > CORDS_CM {
            ax.hline(
                &c,
                CORDS_CM,
                rgba(0x808080, 1.0),
                lw(0.8) * FONT,
                LineStyle::Dashed,
            )?;
        }
        for s in &p.series {
            let col = opaque(rgb(s.color));
            let mut piece: Vec<P> = vec![];
            let flush = |piece: &mut Vec<P>| -> Result<(), FigureError> {
                c.polyline(&ax.pxs(piece), col, lw(1.5) * FONT, LineStyle::Solid)?;
                piece.clear();
                Ok(())
            };
            for &(x, v, collapsed) in &s.pts {
                match v {
                    Some(v) => {
                        piece.push((x, v));
                        let kind = if collapsed {
                            Marker::Square
                        } else {
                            Marker::Circle
                        };
                        let face = if collapsed {
                            opaque(rgb(0xffffff))
                        } else {
                            col
                        };
                        c.marker(kind, ax.px((x, v)), 4.5, face, col)?;
                    }
                    None => flush(&mut piece)?,
                }
            }
            flush(&mut piece)?;
        }
        for b in &p.bars {
            let ends = [ax.px((b.x.0, b.y)), ax.px((b.x.1, b.y))];
            c.polyline_butt(&ends, opaque(BLACK), 7.0)?;
            if let Some(col) = b.color {
                c.polyline_butt(&ends, opaque(rgb(col)), 3.0)?;
            }
        }
        for m in &p.marks {
            c.marker(
                Marker::TriangleDown,
                ax.px(m.p),
                11.0,
                opaque(BLACK),
                opaque(BLACK),
            )?;
        }
        ax.frame(&c)?;
        ax.xlabel(&c, &p.xlabel)?;
        ax.ylabel(&c, "view of the cords (cm)")?;
        ax.title(&c, &[p.title.as_str()], 11.0)?;
        let mut entries: Vec<(Handle, String)> = p
            .series
            .iter()
            .map(|s| {
                (
                    Handle::LineMark {
                        color: opaque(rgb(s.color)),
                        width: lw(1.5) * FONT,
                        size: 4.5,
                    },
                    s.label.clone(),
                )
            })
            .collect();
        if !p.marks.is_empty() || !p.bars.is_empty() {
            entries.push((
                Handle::Mark {
                    kind: Marker::TriangleDown,
                    size: 10.0,
                    face: opaque(BLACK),
                    edge: opaque(BLACK),
                },
                "paper".into(),
            ));
        }
        let ncol = if entries.len() > 7 { 2 } else { 1 };
        let (lw_, _, _) = legend_size(&c, &entries, ncol, 7.0 * FONT);
        legend(
            &c,
            &entries,
            ncol,
            7.0 * FONT,
            (ax.x0 + ax.w - lw_ - 12.0, ax.y0 + 8.0),
            true,
        )?;
    }
    c.finish()
}

fn series_by_stiffness(
    t: &Table,
    config: &str,
    case: Case,
    force: f64,
    color: u32,
    label: String,
) -> Series {
    Series {
        label,
        pts: t
            .by_stiffness(config, case, force)
            .into_iter()
            .map(|(s, v)| {
                (
                    s / 1e6,
                    v,
                    t.status(config, case, force, s) == Some(COLLAPSED),
                )
            })
            .collect(),
        color,
    }
}

fn series_by_force(
    t: &Table,
    config: &str,
    case: Case,
    stiffness: f64,
    color: u32,
    label: String,
) -> Series {
    Series {
        label,
        pts: t
            .by_force(config, case, stiffness)
            .into_iter()
            .map(|(f, v)| {
                (
                    f,
                    v,
                    t.status(config, case, f, stiffness) == Some(COLLAPSED),
                )
            })
            .collect(),
        color,
    }
}

fn ramp(k: usize, n: usize) -> u32 {
    let c = viridis(if n <= 1 {
        0.0
    } else {
        k as f64 / (n - 1) as f64 * 0.9
    });
    ((c.0 as u32) << 16) | ((c.1 as u32) << 8) | c.2 as u32
}

/// A stiffness range of the paper, 10⁶ dyn/cm².
type PaperRange = Option<(f64, f64)>;

/// The paper's stiffness ranges (10⁶ dyn/cm²) of a model: (easy, difficult).
fn paper_ranges(m: PaperModel) -> (PaperRange, PaperRange) {
    match m {
        PaperModel::Linear => (Some((6.3, 6.7)), None),
        PaperModel::MooneyRivlin => (Some((4.3, 4.7)), Some((4.5, 5.2))),
        PaperModel::Ve11 => (Some((7.8, 8.35)), Some((7.9, 9.0))),
        _ => (None, None),
    }
}

/// The paper's single views: (model, case, force, stiffness 10⁶, view cm).
const PAPER_POINTS: &[(PaperModel, Case, f64, f64, f64)] = &[
    (PaperModel::Ve11, Case::Easy, 28.0, 4.0, 1.85),
    (PaperModel::Ve111, Case::Easy, 28.0, 4.0, 1.05),
    (PaperModel::Linear, Case::Easy, 28.0, 4.0, 0.97),
    (PaperModel::MooneyRivlin, Case::Easy, 28.0, 4.0, 0.10),
    (PaperModel::Ve11, Case::Easy, 44.0, 7.0, 1.5),
    (PaperModel::Ve111, Case::Easy, 44.0, 7.0, 0.79),
    (PaperModel::MooneyRivlin, Case::Easy, 35.0, 3.0, 1.59),
    (PaperModel::MooneyRivlin, Case::Easy, 52.0, 4.0, 2.0),
    (PaperModel::MooneyRivlin, Case::Difficult, 52.0, 4.0, 0.5),
];

/// Draws every figure into `dir`; returns the file names.
pub fn reproduce_figures(t: &Table, dir: &Path) -> Result<Vec<String>, FigureError> {
    let mut names = vec![];
    let stiff_label = "tongue stiffness (10\u{2076} dyn/cm\u{b2})".to_string();
    for cfg in CONFIGURATIONS.iter().filter(|c| t.has(c.name)) {
        // view against stiffness, one line per load curve (Figs. 8, 10, 12; 18)
        let mut ps = vec![];
        for case in Case::ALL {
            let forces = t.forces(cfg.name, case);
            let n = forces.len();
            let mut p = Panel {
                title: format!(
                    "{}, {} case: view against stiffness",
                    cfg.label,
                    case.name()
                ),
                xlabel: stiff_label.clone(),
                series: forces
                    .iter()
                    .enumerate()
                    .map(|(k, &f)| {
                        series_by_stiffness(t, cfg.name, case, f, ramp(k, n), format!("{f} N"))
                    })
                    .collect(),
                band: Some(match case {
                    Case::Easy => easy_band(),
                    Case::Difficult => DIFFICULT_BAND_CM,
                }),
                ..Panel::default()
            };
            let (e, d) = paper_ranges(cfg.model);
            match case {
                Case::Easy => p.bars.extend(e.map(|x| Bar {
                    x,
                    y: 1.6,
                    color: None,
                })),
                Case::Difficult => p.bars.extend(d.map(|x| Bar {
                    x,
                    y: -0.3,
                    color: None,
                })),
            }
            for &(m, c, f, s, v) in PAPER_POINTS {
                if m == cfg.model && c == case && forces.iter().any(|&g| (g - f).abs() < 1e-9) {
                    p.marks.push(Mark { p: (s, v) });
                }
            }
            ps.push(p);
        }
        let name = format!("view_vs_stiffness_{}.png", cfg.name);
        draw(&dir.join(&name), SIZE2, &ps)?;
        names.push(name);
        // view against force, one line per integer stiffness (Figs. 9, 11, 13)
        let mut ps = vec![];
        for case in Case::ALL {
            let stiff: Vec<f64> = t
                .stiffnesses(cfg.name)
                .into_iter()
                .filter(|s| {
                    (s / 1e6 - (s / 1e6).round()).abs() < 1e-9
                        && t.by_force(cfg.name, case, *s).len() > 1
                })
                .collect();
            let n = stiff.len();
            ps.push(Panel {
                title: format!(
                    "{}, {} case: view against peak force",
                    cfg.label,
                    case.name()
                ),
                xlabel: "peak force (N)".into(),
                series: stiff
                    .iter()
                    .enumerate()
                    .map(|(k, &s)| {
                        series_by_force(
                            t,
                            cfg.name,
                            case,
                            s,
                            ramp(k, n),
                            format!("{:.0}e6", s / 1e6),
                        )
                    })
                    .collect(),
                band: Some(match case {
                    Case::Easy => easy_band(),
                    Case::Difficult => DIFFICULT_BAND_CM,
                }),
                ..Panel::default()
            });
        }
        let name = format!("view_vs_force_{}.png", cfg.name);
        draw(&dir.join(&name), SIZE2, &ps)?;
        names.push(name);
    }
    let defaults: Vec<_> = CONFIGURATIONS
        .iter()
        .filter(|c| c.is_default_reading() && t.has(c.name))
        .collect();
    // Fig. 16: 28 N, 4e6, bars.
    {
        let name = "fig16_28N_4e6.png".to_string();
        bars(
            t,
            &dir.join(&name),
            28.0,
            4e6,
            "Fig. 16: easy case, 28 N, 4e6 dyn/cm\u{b2}",
        )?;
        names.push(name);
    }
    // Fig. 14: the relaxation times at 7e6, view against force, paper at 44 N.
    {
        let ves: Vec<_> = defaults
            .iter()
            .filter(|c| {
                matches!(
                    c.model,
                    PaperModel::Ve1 | PaperModel::Ve11 | PaperModel::Ve111
                )
            })
            .collect();
        let mut p = Panel {
            title: "Fig. 14: viscoelastic models, easy case, 7e6 dyn/cm\u{b2}".into(),
            xlabel: "peak force (N)".into(),
            series: ves
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    series_by_force(t, c.name, Case::Easy, 7e6, TAB10[k % 10], c.label.into())
                })
                .collect(),
            band: Some(easy_band()),
            ..Panel::default()
        };
        p.marks.push(Mark { p: (44.0, 1.5) });
        p.marks.push(Mark { p: (44.0, 0.79) });
        let name = "fig14_relaxation_7e6.png".to_string();
        draw(&dir.join(&name), SIZE1, &[p])?;
        names.push(name);
    }
    // Fig. 18: the difficult case at 52 N, every default model.
    {
        let mut p = Panel {
            title: format!("Fig. 18: difficult case, {DIFFICULT_FORCE_N} N"),
            xlabel: stiff_label.clone(),
            series: defaults
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    series_by_stiffness(
                        t,
                        c.name,
                        Case::Difficult,
                        DIFFICULT_FORCE_N,
                        TAB10[k % 10],
                        c.label.into(),
                    )
                })
                .collect(),
            band: Some(DIFFICULT_BAND_CM),
            ..Panel::default()
        };
        for (k, c) in defaults.iter().enumerate() {
            if let (_, Some(x)) = paper_ranges(c.model) {
                p.bars.push(Bar {
                    x,
                    y: -0.3,
                    color: Some(TAB10[k % 10]),
                });
            }
        }
        let mut q = Panel {
            title: format!("easy case, {EASY_FORCE_N} N"),
            xlabel: stiff_label.clone(),
            series: defaults
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    series_by_stiffness(
                        t,
                        c.name,
                        Case::Easy,
                        EASY_FORCE_N,
                        TAB10[k % 10],
                        c.label.into(),
                    )
                })
                .collect(),
            band: Some(easy_band()),
            ..Panel::default()
        };
        for (k, c) in defaults.iter().enumerate() {
            if let (Some(x), _) = paper_ranges(c.model) {
                q.bars.push(Bar {
                    x,
                    y: 1.6,
                    color: Some(TAB10[k % 10]),
                });
            }
        }
        q.marks.push(Mark { p: (3.0, 1.59) });
        let name = "fig18_difficult_and_easy.png".to_string();
        draw(&dir.join(&name), SIZE2, &[q, p])?;
        names.push(name);
    }
    Ok(names)
}

/// Grouped bars: the paper's view and ours per default model at one force and stiffness.
fn bars(
    t: &Table,
    path: &Path,
    force: f64,
    stiffness: f64,
    title: &str,
) -> Result<(), FigureError> {
    let models: Vec<_> = CONFIGURATIONS
        .iter()
        .filter(|c| c.is_default_reading())
        .collect();
    let paper = |m: PaperModel| {
        PAPER_POINTS
            .iter()
            .find(|p| {
                p.0 == m
                    && p.1 == Case::Easy
                    && p.2 == force
                    && (p.3 - stiffness / 1e6).abs() < 1e-9
            })
            .map(|p| p.4)
    };
    let vals: Vec<(Option<f64>, Option<f64>)> = models
        .iter()
        .map(|c| (paper(c.model), t.view(c.name, Case::Easy, force, stiffness)))
        .collect();
    let (w, h) = SIZE1;
    let c = Canvas::new(path, w, h)?;
    let ax = panels(w, h, 1)[0];
    let ax = Axes {
        xr: (0.0, models.len() as f64),
        yr: auto_range(
            vals.iter()
                .flat_map(|v| [v.0, v.1])
                .flatten()
                .chain([0.0, CORDS_CM]),
        ),
        ..ax
    };
    ax.grid(&c, 0.3)?;
    ax.hline(&c, 0.0, opaque(BLACK), lw(0.8) * FONT, LineStyle::Solid)?;
    ax.hline(
        &c,
        CORDS_CM,
        rgba(0x808080, 1.0),
        lw(0.8) * FONT,
        LineStyle::Dashed,
    )?;
    let fs = font_px(8.0 * FONT);
    for (k, (m, (p, o))) in models.iter().zip(&vals).enumerate() {
        let x = k as f64;
        for (dx, v, col) in [(0.15, p, 0x404040u32), (0.5, o, TAB10[0])] {
            if let Some(v) = v {
                let a = ax.px((x + dx, *v));
                let b = ax.px((x + dx + 0.33, 0.0));
                c.rect(
                    (a.0, a.1.min(b.1)),
                    (b.0, a.1.max(b.1)),
                    Some(opaque(rgb(col))),
                    None,
                )?;
                let (y, vp) = if *v >= 0.0 {
                    (a.1.min(b.1) - 3.0, VPos::Bottom)
                } else {
                    (a.1.max(b.1) + 3.0, VPos::Top)
                };
                c.text(
                    &format!("{v:.2}"),
                    (0.5 * (a.0 + b.0), y),
                    fs,
                    opaque(BLACK),
                    HPos::Center,
                    vp,
                    false,
                )?;
            }
        }
        c.text(
            m.label,
            ax.px((x + 0.5, ax.yr.0)),
            fs,
            opaque(BLACK),
            HPos::Center,
            VPos::Top,
            false,
        )?;
    }
    // y ticks only (the x axis holds the models)
    let (yt, yd) = ax.yticks();
    for y in yt {
        let py = ax.px((0.0, y)).1;
        c.polyline(
            &[(ax.x0 - 6.0, py), (ax.x0, py)],
            opaque(BLACK),
            1.0,
            LineStyle::Solid,
        )?;
        c.text(
            &tick_label(y, yd),
            (ax.x0 - 10.0, py),
            font_px(10.0 * FONT),
            opaque(BLACK),
            HPos::Right,
            VPos::Center,
            false,
        )?;
    }
    ax.border(&c)?;
    ax.ylabel(&c, "view of the cords (cm)")?;
    ax.title(&c, &[title], 11.0)?;
    let entries = vec![
        (
            Handle::Patch {
                face: opaque(rgb(0x404040)),
                edge: opaque(rgb(0x404040)),
            },
            "paper".to_string(),
        ),
        (
            Handle::Patch {
                face: opaque(rgb(TAB10[0])),
                edge: opaque(rgb(TAB10[0])),
            },
            "this model".to_string(),
        ),
    ];
    let (lw_, _, _) = legend_size(&c, &entries, 1, 8.0 * FONT);
    legend(
        &c,
        &entries,
        1,
        8.0 * FONT,
        (ax.x0 + ax.w - lw_ - 12.0, ax.y0 + 8.0),
        true,
    )?;
    c.finish()
}
