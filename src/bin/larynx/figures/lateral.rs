//! The lateral view (mid-sagittal section) of frames of a laryngoscopy
//! simulation, in the style of the paper's Fig. 19 (one frame) and Fig. 21
//! (several frames side by side).
//!
//! Frame document (all coordinates in metres, `[x, z]` in the mid-sagittal
//! plane; closed outlines are polygons whose first point is not repeated):
//!
//! | entry | type | meaning |
//! | --- | --- | --- |
//! | `title` | string | run description |
//! | `time_s` | number | simulation time of the frame |
//! | `view_m` | number | length of the cords seen from the posterior end; < 0: only the back of the larynx is seen |
//! | `beyond_cords` | bool | the line of sight passes beyond the cords (collapsed tongue) |
//! | `tongue_undeformed`, `tongue_deformed` | `[[x, z], ...]` | closed outlines (≥ 3 points) |
//! | `tongue_deformed_von_mises_pa` | `[...]` | one value per deformed outline point |
//! | `blade_undeformed`, `blade` | `[[x, z], ...]` | open curves (≥ 2 points; closed outlines if `blade_closed`) |
//! | `larynx`, `mandible` | `[[x, z], ...]` | closed outlines (≥ 3 points) |
//! | `cords` | `[[x, z], [x, z]]` | posterior end first |
//! | `incisor`, `posterior_larynx`, `tangent_point` | `[x, z]` | points |
//! | `line_of_sight` | `[[x, z], [x, z]]` | used when the line cannot be built from incisor, tangent point and cords |
//!
//! Every entry is optional (absent or null); what is missing is not drawn,
//! but a document must have at least one geometric entry. Axes in cm.

use std::path::{Path, PathBuf};

use plotters::style::colors::{BLACK, WHITE};
use plotters::style::text_anchor::{HPos, VPos};
use plotters::style::Color;
use serde::Deserialize;
use serde_json::Value;

use super::canvas::{
    bounding_box, font_px, inside, legend, legend_row_h, legend_size, lw, opaque, rgb, rgba,
    viridis, Axes, Canvas, Handle, LineStyle, Marker, P, TICK_PT,
};
use super::FigureError;

const CM: f64 = 100.0;

const C_TONGUE: u32 = 0xd98b8b;
const C_TONGUE_EDGE: u32 = 0x8c2d2d;
const C_BLADE: u32 = 0x303030;
const C_LARYNX: u32 = 0x2f6f9f;
const C_MANDIBLE: u32 = 0x8a6d3b;
const C_CORDS: u32 = 0xc0392b;
const C_SEEN: u32 = 0x27ae60;
const C_SIGHT: u32 = 0xe67e22;

/// Alpha of the tongue's fill (without stresses) over the white background.
pub(crate) const TONGUE_ALPHA: f64 = 0.85;
/// The tongue's fill colour as it appears over white.
#[cfg(test)]
pub(crate) fn tongue_fill_on_white() -> (u8, u8, u8) {
    let c = rgb(C_TONGUE);
    let m = |v: u8| (TONGUE_ALPHA * v as f64 + (1.0 - TONGUE_ALPHA) * 255.0).round() as u8;
    (m(c.0), m(c.1), m(c.2))
}

type Xz = [f64; 2];

/// One frame document, as written by `model::Frame::lateral` (see the
/// module documentation for the schema). Every entry is optional.
#[derive(Debug, Default, Clone, Deserialize)]
#[serde(default)]
pub struct LateralFrame {
    pub title: Option<String>,
    pub time_s: Option<f64>,
    pub view_m: Option<f64>,
    pub beyond_cords: Option<bool>,
    pub blade_closed: Option<bool>,
    pub tongue_undeformed: Option<Vec<Xz>>,
    pub tongue_deformed: Option<Vec<Xz>>,
    pub tongue_deformed_von_mises_pa: Option<Vec<f64>>,
    pub blade_undeformed: Option<Vec<Xz>>,
    pub blade: Option<Vec<Xz>>,
    pub larynx: Option<Vec<Xz>>,
    pub mandible: Option<Vec<Xz>>,
    pub cords: Option<Vec<Xz>>,
    pub incisor: Option<Xz>,
    pub posterior_larynx: Option<Xz>,
    pub tangent_point: Option<Xz>,
    pub line_of_sight: Option<Vec<Xz>>,
}

const GEOMETRY: [&str; 12] = [
    "tongue_undeformed",
    "tongue_deformed",
    "blade_undeformed",
    "blade",
    "larynx",
    "mandible",
    "cords",
    "incisor",
    "posterior_larynx",
    "tangent_point",
    "line_of_sight",
    "tongue_deformed_von_mises_pa",
];

fn invalid(field: &str, reason: impl Into<String>) -> FigureError {
    FigureError::InvalidField {
        field: field.to_string(),
        reason: reason.into(),
    }
}

impl LateralFrame {
    /// Parses and checks a frame document; the error names the entry at fault.
    pub fn from_value(doc: &Value) -> Result<Self, FigureError> {
        let obj = doc.as_object().ok_or(FigureError::NotAnObject)?;
        let fr: LateralFrame = match serde_json::from_value(doc.clone()) {
            Ok(f) => f,
            Err(e) => {
                // find the entry at fault
                for (k, v) in obj {
                    let one = Value::Object(std::iter::once((k.clone(), v.clone())).collect());
                    if let Err(e1) = serde_json::from_value::<LateralFrame>(one) {
                        return Err(invalid(k, e1.to_string()));
                    }
                }
                return Err(invalid("(document)", e.to_string()));
            }
        };
        fr.check()?;
        Ok(fr)
    }

    fn check(&self) -> Result<(), FigureError> {
        let finite = |p: &Xz| p[0].is_finite() && p[1].is_finite();
        // (entry, value, minimum length, exact length)
        type Entry<'a> = (&'a str, &'a Option<Vec<Xz>>, usize, Option<usize>);
        let lists: [Entry; 8] = [
            ("tongue_undeformed", &self.tongue_undeformed, 3, None),
            ("tongue_deformed", &self.tongue_deformed, 3, None),
            ("larynx", &self.larynx, 3, None),
            ("mandible", &self.mandible, 3, None),
            ("blade_undeformed", &self.blade_undeformed, 2, None),
            ("blade", &self.blade, 2, None),
            ("cords", &self.cords, 2, Some(2)),
            ("line_of_sight", &self.line_of_sight, 2, Some(2)),
        ];
        for (key, v, min, exact) in lists {
            if let Some(v) = v {
                if let Some(n) = exact {
                    if v.len() != n {
                        return Err(invalid(
                            key,
                            format!("must be exactly {n} [x, z] points, got {}", v.len()),
                        ));
                    }
                } else if v.len() < min {
                    return Err(invalid(
                        key,
                        format!(
                            "must be a list of at least {min} [x, z] pairs, got {}",
                            v.len()
                        ),
                    ));
                }
                if !v.iter().all(finite) {
                    return Err(invalid(key, "has non-finite coordinates"));
                }
            }
        }
        for (key, p) in [
            ("incisor", &self.incisor),
            ("posterior_larynx", &self.posterior_larynx),
            ("tangent_point", &self.tangent_point),
        ] {
            if p.as_ref().is_some_and(|p| !finite(p)) {
                return Err(invalid(key, "must be one finite [x, z] pair"));
            }
        }
        for (key, v) in [("time_s", self.time_s), ("view_m", self.view_m)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(invalid(key, "must be a finite number"));
            }
        }
        if let Some(vm) = &self.tongue_deformed_von_mises_pa {
            match &self.tongue_deformed {
                None => {
                    return Err(FigureError::MissingField {
                        field: "tongue_deformed".into(),
                        reason: format!(
                            "`tongue_deformed_von_mises_pa` gives {} values for its points",
                            vm.len()
                        ),
                    })
                }
                Some(t) if t.len() != vm.len() => {
                    return Err(invalid(
                        "tongue_deformed_von_mises_pa",
                        format!(
                            "has {} values, but `tongue_deformed` has {} points",
                            vm.len(),
                            t.len()
                        ),
                    ))
                }
                _ => {}
            }
            if !vm.iter().all(|v| v.is_finite()) {
                return Err(invalid(
                    "tongue_deformed_von_mises_pa",
                    "has non-finite values",
                ));
            }
        }
        if self.points().is_empty() {
            return Err(FigureError::NothingToDraw(GEOMETRY[..11].join(", ")));
        }
        Ok(())
    }

    fn beyond(&self) -> bool {
        self.beyond_cords.unwrap_or(false)
    }

    /// +1 if the patient's anterior is +z, -1 if -z, None if unknown.
    fn anterior_sign(&self) -> Option<i32> {
        let c = self.cords.as_ref()?;
        let post = self.posterior_larynx.unwrap_or(c[0]);
        let d = |p: &Xz| (p[0] - post[0]).hypot(p[1] - post[1]);
        let ant = if d(&c[1]) > d(&c[0]) { c[1] } else { c[0] };
        let dz = ant[1] - post[1];
        if dz.abs() < 1e-12 {
            None
        } else if dz > 0.0 {
            Some(1)
        } else {
            Some(-1)
        }
    }

    /// The line of sight: incisor → through the tangent point → the line of
    /// the cords; falls back to `line_of_sight`.
    fn sight_line(&self) -> Option<(Xz, Xz)> {
        if let (Some(inc), Some(tan), Some(c)) = (self.incisor, self.tangent_point, &self.cords) {
            let d = [tan[0] - inc[0], tan[1] - inc[1]];
            let e = [c[1][0] - c[0][0], c[1][1] - c[0][1]];
            let det = -d[0] * e[1] + e[0] * d[1];
            if d[0].hypot(d[1]) > 0.0 && det.abs() > 1e-18 {
                let q = [c[0][0] - inc[0], c[0][1] - inc[1]];
                let s = (-q[0] * e[1] + e[0] * q[1]) / det;
                if s >= 1.0 {
                    return Some((inc, [inc[0] + s * d[0], inc[1] + s * d[1]]));
                }
            }
        }
        self.line_of_sight.as_ref().map(|l| (l[0], l[1]))
    }

    /// Every point drawn (m).
    fn points(&self) -> Vec<Xz> {
        let mut v = vec![];
        for l in [
            &self.tongue_undeformed,
            &self.tongue_deformed,
            &self.blade_undeformed,
            &self.blade,
            &self.larynx,
            &self.mandible,
            &self.cords,
        ]
        .into_iter()
        .flatten()
        {
            v.extend_from_slice(l);
        }
        v.extend(
            [self.incisor, self.posterior_larynx, self.tangent_point]
                .into_iter()
                .flatten(),
        );
        if let Some((a, b)) = self.sight_line() {
            v.extend([a, b]);
        }
        v
    }

    fn heading(&self) -> String {
        self.time_s.map_or(String::new(), |t| {
            format!("t = {} s", super::canvas::fmt_g(t))
        })
    }

    fn title(&self) -> &str {
        self.title.as_deref().unwrap_or("")
    }

    fn view_text(&self) -> Option<Vec<String>> {
        if self.beyond() {
            return Some(vec!["view: beyond the cords (collapsed tongue)".into()]);
        }
        let v = self.view_m?;
        if v < 0.0 {
            return Some(vec![
                format!("view = {:.2} cm", v * CM),
                "(only the back of the larynx is seen)".into(),
            ]);
        }
        Some(vec![match &self.cords {
            Some(c) => format!(
                "view = {:.2} cm of the {:.2} cm cords",
                v * CM,
                (c[1][0] - c[0][0]).hypot(c[1][1] - c[0][1]) * CM
            ),
            None => format!("view = {:.2} cm of the cords", v * CM),
        }])
    }

    fn seen_cords(&self) -> Option<(Xz, Xz)> {
        let c = self.cords.as_ref()?;
        let len = (c[1][0] - c[0][0]).hypot(c[1][1] - c[0][1]);
        let seen = if self.beyond() {
            len
        } else {
            self.view_m?.min(len)
        };
        if seen > 0.0 && len > 0.0 {
            let u = [(c[1][0] - c[0][0]) / len, (c[1][1] - c[0][1]) / len];
            Some((c[0], [c[0][0] + seen * u[0], c[0][1] + seen * u[1]]))
        } else {
            None
        }
    }
}

// ---------------------------------------------------------------------------
// public entry points

/// Draws one frame document (`model::Frame::lateral`) into the PNG `path`.
pub fn lateral_png(doc: &Value, path: &Path) -> Result<(), FigureError> {
    lateral_panels_png(&[doc], path, false)
}

/// Draws several frame documents side by side (one panel each, a common
/// scale and stress range) into the PNG `path`.
pub fn lateral_sequence_png(docs: &[&Value], path: &Path) -> Result<(), FigureError> {
    lateral_panels_png(docs, path, false)
}

/// As [`lateral_sequence_png`]; `anterior_up`: mirror z if needed so that
/// the patient's anterior (taken from the cords) is up.
pub fn lateral_panels_png(
    docs: &[&Value],
    path: &Path,
    anterior_up: bool,
) -> Result<(), FigureError> {
    if docs.is_empty() {
        return Err(FigureError::Empty("frame"));
    }
    let frames = docs
        .iter()
        .map(|d| LateralFrame::from_value(d))
        .collect::<Result<Vec<_>, _>>()?;
    draw(&frames, path, anterior_up)
}

/// The command line of `larynx figures lateral` (formerly `scripts/plot_lateral.py`): `[--panels]
/// [--anterior-up] FRAME.json... OUT.png`; returns the figure's path.
pub fn lateral_cli<S: AsRef<str>>(args: &[S]) -> Result<PathBuf, FigureError> {
    let mut panels = false;
    let mut anterior_up = false;
    let mut files = vec![];
    for a in args {
        match a.as_ref() {
            "--panels" => panels = true,
            "--anterior-up" => anterior_up = true,
            f => files.push(PathBuf::from(f)),
        }
    }
    let usage = |r: &str| FigureError::InvalidField {
        field: "arguments".into(),
        reason: format!("{r} (usage: [--panels] [--anterior-up] FRAME.json... OUT.png)"),
    };
    let Some((out, inputs)) = files.split_last().filter(|(_, i)| !i.is_empty()) else {
        return Err(usage(
            "give at least one frame JSON file and the output image",
        ));
    };
    if inputs.len() > 1 && !panels {
        return Err(usage("several frame files need --panels"));
    }
    let docs = inputs
        .iter()
        .map(|p| {
            let s = std::fs::read_to_string(p).map_err(|e| super::read_err(p, e))?;
            serde_json::from_str::<Value>(&s).map_err(|e| super::read_err(p, e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let refs: Vec<&Value> = docs.iter().collect();
    lateral_panels_png(&refs, out, anterior_up)?;
    Ok(out.clone())
}

// ---------------------------------------------------------------------------
// drawing

/// Common limits (cm, z mirrored by `zsign`) of everything drawn, padded.
fn bounds(frames: &[LateralFrame], zsign: f64) -> (f64, f64, f64, f64) {
    let (x0, x1, y0, y1) = bounding_box(
        frames
            .iter()
            .flat_map(|f| f.points())
            .map(|p| (p[0] * CM, zsign * p[1] * CM)),
    );
    let pad = 0.06 * (x1 - x0).max(y1 - y0) + 0.2;
    (x0 - pad, x1 + pad, y0 - pad, y1 + pad)
}

fn legend_entries(fr: &LateralFrame, stress: bool) -> Vec<(Handle, String)> {
    let mut h = vec![];
    let mut add = |hd: Handle, l: &str| h.push((hd, l.to_string()));
    if fr.mandible.is_some() {
        add(
            Handle::Patch {
                face: rgba(C_MANDIBLE, 0.4),
                edge: opaque(rgb(C_MANDIBLE)),
            },
            "mandible",
        );
    }
    if fr.larynx.is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_LARYNX)),
                width: lw(1.2),
                dash: LineStyle::Solid,
            },
            "larynx",
        );
    }
    if fr.tongue_deformed.is_some() {
        if stress && fr.tongue_deformed_von_mises_pa.is_some() {
            add(
                Handle::Patch {
                    face: opaque(viridis(0.6)),
                    edge: opaque(BLACK),
                },
                "tongue (deformed, von Mises)",
            );
        } else {
            add(
                Handle::Patch {
                    face: rgba(C_TONGUE, TONGUE_ALPHA),
                    edge: opaque(rgb(C_TONGUE_EDGE)),
                },
                "tongue (deformed)",
            );
        }
    }
    if fr.tongue_undeformed.is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_TONGUE_EDGE)),
                width: lw(1.1),
                dash: LineStyle::Dashed,
            },
            "tongue (original)",
        );
    }
    if fr.blade_undeformed.is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_BLADE)),
                width: lw(1.0),
                dash: LineStyle::Dashed,
            },
            "blade (initial)",
        );
    }
    if fr.blade.is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_BLADE)),
                width: lw(3.2),
                dash: LineStyle::Solid,
            },
            "blade",
        );
    }
    if fr.sight_line().is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_SIGHT)),
                width: lw(1.4),
                dash: LineStyle::DashDot,
            },
            "line of sight",
        );
        if fr.tangent_point.is_some() {
            add(
                Handle::Mark {
                    kind: Marker::Circle,
                    size: 9.0,
                    face: opaque(WHITE),
                    edge: opaque(rgb(C_SIGHT)),
                },
                "tangent point",
            );
        }
    }
    if fr.cords.is_some() {
        add(
            Handle::Line {
                color: opaque(rgb(C_CORDS)),
                width: lw(4.0),
                dash: LineStyle::Solid,
            },
            "vocal cords",
        );
        if fr.seen_cords().is_some() {
            add(
                Handle::Line {
                    color: opaque(rgb(C_SEEN)),
                    width: lw(2.0),
                    dash: LineStyle::Solid,
                },
                "cords seen",
            );
        }
    }
    if fr.incisor.is_some() {
        add(
            Handle::Mark {
                kind: Marker::TriangleDown,
                size: 14.0,
                face: opaque(BLACK),
                edge: opaque(BLACK),
            },
            "upper incisor",
        );
    }
    if fr.posterior_larynx.is_some() {
        let c = opaque(rgb(C_LARYNX));
        add(
            Handle::Mark {
                kind: Marker::Square,
                size: 11.0,
                face: c,
                edge: c,
            },
            "posterior larynx",
        );
    }
    h
}

/// The figure's layout: panel rectangles and the figure size.
struct Layout {
    w: u32,
    h: u32,
    panels: Vec<Axes>,
    legend_top: f64,
}

/// Everything decided before drawing: scale, stresses, legend, titles, layout.
struct Plan<'a> {
    zsign: f64,
    stress_hi: Option<f64>,
    entries: Vec<(Handle, String)>,
    ncol: usize,
    suptitle: Option<&'a str>,
    panel_pt: f64,
    panel_titles: Vec<Vec<String>>,
    layout: Layout,
}

fn plan(frames: &[LateralFrame], anterior_up: bool) -> Result<Plan<'_>, FigureError> {
    let n = frames.len();
    let zsign = if anterior_up {
        let signs: std::collections::BTreeSet<i32> =
            frames.iter().filter_map(|f| f.anterior_sign()).collect();
        if signs.len() > 1 {
            return Err(invalid(
                "cords",
                "the frames disagree on the anterior direction",
            ));
        }
        if signs.contains(&-1) {
            -1.0
        } else {
            1.0
        }
    } else {
        1.0
    };
    // stress range (kPa) common to all panels
    let stress_hi = frames
        .iter()
        .filter_map(|f| f.tongue_deformed_von_mises_pa.as_ref())
        .flatten()
        .map(|v| v / 1e3)
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
        .map(|hi| if hi <= 0.0 { 1.0 } else { hi });
    let lim = bounds(frames, zsign);

    // the legend: unique labels in order of appearance
    let mut entries: Vec<(Handle, String)> = vec![];
    for f in frames {
        for e in legend_entries(f, stress_hi.is_some()) {
            if !entries.iter().any(|x| x.1 == e.1) {
                entries.push(e);
            }
        }
    }
    let ncol = if n == 1 { 4 } else { entries.len().min(6) };

    // one common title for several panels, else titles per panel
    let titles: std::collections::BTreeSet<&str> = frames
        .iter()
        .map(|f| f.title())
        .filter(|t| !t.is_empty())
        .collect();
    let suptitle = (n > 1 && titles.len() == 1).then(|| *titles.iter().next().expect("one"));
    let panel_pt = if n > 1 && titles.len() > 1 { 9.0 } else { 11.0 };
    let panel_titles: Vec<Vec<String>> = frames
        .iter()
        .map(|f| {
            let with_title = n == 1 || titles.len() > 1;
            [
                if with_title {
                    f.title().to_string()
                } else {
                    String::new()
                },
                f.heading(),
            ]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect()
        })
        .collect();

    let layout = {
        let w = if n == 1 {
            988.0
        } else {
            (130.0 * (4.6 * n as f64 + 1.2)).round()
        };
        let left = 100.0;
        let gap = 75.0;
        let right = 30.0 + if stress_hi.is_some() { 130.0 } else { 0.0 };
        let pw = ((w - left - right - gap * (n - 1) as f64) / n as f64).max(50.0);
        let (xs, ys) = (lim.1 - lim.0, lim.3 - lim.2);
        let aspect = (ys / xs).clamp(0.3, 1.5);
        let ph = pw * aspect;
        // equal scale in x and z: widen the range that is short
        let scale = (xs / pw).max(ys / ph);
        let (cx, cy) = (0.5 * (lim.0 + lim.1), 0.5 * (lim.2 + lim.3));
        let xr = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
        let yr = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
        let title_lines = panel_titles.iter().map(Vec::len).max().unwrap_or(0) as f64;
        let mut top = 18.0 + title_lines * 1.2 * font_px(panel_pt);
        if suptitle.is_some() {
            top += 1.2 * font_px(12.0) + 30.0;
        }
        let fs = font_px(TICK_PT);
        let axis_below = 6.0 + 3.0 + fs + 6.0 + fs + 18.0;
        let rows = entries.len().div_ceil(ncol.max(1)) as f64;
        let legend_h = if entries.is_empty() {
            0.0
        } else {
            rows * legend_row_h(8.0) + 12.0
        };
        let h = top + ph + axis_below + legend_h;
        let panels = (0..n)
            .map(|i| Axes {
                x0: left + i as f64 * (pw + gap),
                y0: top,
                w: pw,
                h: ph,
                xr,
                yr,
                font: 1.0,
            })
            .collect();
        Layout {
            w: w as u32,
            h: h.round() as u32,
            panels,
            legend_top: top + ph + axis_below,
        }
    };
    Ok(Plan {
        zsign,
        stress_hi,
        entries,
        ncol,
        suptitle,
        panel_pt,
        panel_titles,
        layout,
    })
}

fn draw(frames: &[LateralFrame], out: &Path, anterior_up: bool) -> Result<(), FigureError> {
    let n = frames.len();
    let Plan {
        zsign,
        stress_hi,
        entries,
        ncol,
        suptitle,
        panel_pt,
        panel_titles,
        layout,
    } = plan(frames, anterior_up)?;
    let c = Canvas::new(out, layout.w, layout.h)?;
    for (i, (ax, fr)) in layout.panels.iter().zip(frames).enumerate() {
        draw_frame(&c, ax, fr, zsign, stress_hi)?;
        if i == 0 {
            ax.xlabel(&c, "x (cm)  \u{2192}  from the incisors towards the larynx")?;
            let y = match fr.anterior_sign() {
                None => "z (cm)".to_string(),
                Some(s) => format!(
                    "{} (cm)  \u{2191} {}",
                    if zsign > 0.0 { "z" } else { "\u{2212}z" },
                    if s as f64 * zsign > 0.0 {
                        "anterior"
                    } else {
                        "posterior"
                    }
                ),
            };
            ax.ylabel(&c, &y)?;
        } else {
            ax.xlabel(&c, "x (cm)")?;
        }
        let lines: Vec<&str> = panel_titles[i].iter().map(String::as_str).collect();
        ax.title(&c, &lines, panel_pt)?;
    }
    if let Some(t) = suptitle {
        c.text(
            t,
            (0.5 * layout.w as f64, 14.0),
            font_px(12.0),
            opaque(BLACK),
            HPos::Center,
            VPos::Top,
            false,
        )?;
    }
    if let Some(hi) = stress_hi {
        let last = layout.panels.last().expect("one panel");
        colorbar(&c, last, n, hi)?;
    }
    if !entries.is_empty() {
        let (w, _, _) = legend_size(&c, &entries, ncol, 8.0);
        legend(
            &c,
            &entries,
            ncol,
            8.0,
            (0.5 * (layout.w as f64 - w), layout.legend_top),
            false,
        )?;
    }
    c.finish()
}

/// The stress colour bar right of the last panel.
fn colorbar(c: &Canvas, last: &Axes, n: usize, hi: f64) -> Result<(), FigureError> {
    let (shrink, aspect) = if n == 1 { (0.75, 25.0) } else { (0.85, 18.0) };
    let bh = shrink * last.h;
    let bw = (bh / aspect).max(8.0);
    let x0 = last.x0 + last.w + 30.0;
    let y0 = last.y0 + 0.5 * (last.h - bh);
    for k in 0..bh.ceil() as i32 {
        let t = 1.0 - (k as f64 + 0.5) / bh;
        let col = opaque(viridis(t));
        c.rect(
            (x0, y0 + k as f64),
            (x0 + bw, y0 + k as f64 + 1.0),
            Some(col),
            None,
        )?;
    }
    c.rect(
        (x0, y0),
        (x0 + bw, y0 + bh),
        None,
        Some((opaque(BLACK), 1.0)),
    )?;
    let bar = Axes {
        x0,
        y0,
        w: bw,
        h: bh,
        xr: (0.0, 1.0),
        yr: (0.0, hi),
        font: 1.0,
    };
    bar.right_axis(c, (0.0, hi), "von Mises stress (kPa)")?;
    Ok(())
}

/// Densifies a closed polygon (pixels) with its vertex values to about
/// `step` pixels between samples.
fn densify(poly: &[P], vals: &[f64], step: f64) -> (Vec<P>, Vec<f64>) {
    let mut p = vec![];
    let mut v = vec![];
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (va, vb) = (vals[i], vals[(i + 1) % n]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let m = ((len / step).ceil() as usize).max(1);
        for k in 0..m {
            let s = k as f64 / m as f64;
            p.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
            v.push(va + s * (vb - va));
        }
    }
    (p, v)
}

/// Fills the polygon `poly` (pixels) with the colour of a smooth field that
/// takes the outline `kpa` values: inverse-distance weighting (power 2.5) of
/// the densified outline (an illustration; the interior field is in the
/// .vtu output).
fn stress_fill(c: &Canvas, ax: &Axes, poly: &[P], kpa: &[f64], hi: f64) -> Result<(), FigureError> {
    let (bp, bv) = densify(poly, kpa, 2.0);
    let (x0, x1, y0, y1) = bounding_box(poly.iter().copied());
    let clip = |a: f64, lo: f64, hi: f64| a.clamp(lo, hi) as i32;
    let (xa, xb) = (
        clip(x0.floor(), ax.x0, ax.x0 + ax.w),
        clip(x1.ceil(), ax.x0, ax.x0 + ax.w),
    );
    let (ya, yb) = (
        clip(y0.floor(), ax.y0, ax.y0 + ax.h),
        clip(y1.ceil(), ax.y0, ax.y0 + ax.h),
    );
    for y in ya..=yb {
        for x in xa..=xb {
            let q = (x as f64 + 0.5, y as f64 + 0.5);
            if !inside(poly, q) {
                continue;
            }
            let (mut sw, mut swv) = (0.0, 0.0);
            for (p, v) in bp.iter().zip(&bv) {
                let d2 = ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).max(1e-6);
                let w = 1.0 / (d2 * d2.sqrt().sqrt());
                sw += w;
                swv += w * v;
            }
            c.pixel(x, y, viridis(swv / sw / hi))?;
        }
    }
    Ok(())
}

fn draw_frame(
    c: &Canvas,
    ax: &Axes,
    fr: &LateralFrame,
    zsign: f64,
    stress_hi: Option<f64>,
) -> Result<(), FigureError> {
    let xy = |p: &Xz| -> P { ax.px((p[0] * CM, zsign * p[1] * CM)) };
    let xys = |v: &[Xz]| -> Vec<P> { v.iter().map(xy).collect() };

    ax.grid(c, 0.25)?;

    if let Some(m) = &fr.mandible {
        let p = xys(m);
        c.fill(&p, rgba(C_MANDIBLE, 0.25))?;
        c.closed_outline(&p, opaque(rgb(C_MANDIBLE)), lw(1.2), LineStyle::Solid)?;
    }
    if let Some(l) = &fr.larynx {
        let p = xys(l);
        c.fill(&p, rgba(C_LARYNX, 0.12))?;
        c.closed_outline(&p, opaque(rgb(C_LARYNX)), lw(1.2), LineStyle::Solid)?;
    }
    if let Some(t) = &fr.tongue_deformed {
        let p = xys(t);
        match (&fr.tongue_deformed_von_mises_pa, stress_hi) {
            (Some(vm), Some(hi)) => {
                let kpa: Vec<f64> = vm.iter().map(|v| v / 1e3).collect();
                stress_fill(c, ax, &p, &kpa, hi)?;
                // the outline in its exact colours
                let n = p.len();
                for i in 0..n {
                    let v = 0.5 * (kpa[i] + kpa[(i + 1) % n]);
                    c.polyline(
                        &[p[i], p[(i + 1) % n]],
                        opaque(viridis(v / hi)),
                        lw(2.5),
                        LineStyle::Solid,
                    )?;
                }
                c.closed_outline(&p, opaque(BLACK), 1.0, LineStyle::Solid)?;
            }
            _ => {
                c.fill(&p, rgba(C_TONGUE, TONGUE_ALPHA))?;
                c.closed_outline(&p, opaque(rgb(C_TONGUE_EDGE)), lw(1.2), LineStyle::Solid)?;
            }
        }
    }
    if let Some(t) = &fr.tongue_undeformed {
        c.closed_outline(
            &xys(t),
            opaque(rgb(C_TONGUE_EDGE)),
            lw(1.1),
            LineStyle::Dashed,
        )?;
    }
    let closed = fr.blade_closed.unwrap_or(false);
    for (b, width, dash) in [
        (&fr.blade_undeformed, lw(1.0), LineStyle::Dashed),
        (&fr.blade, lw(3.2), LineStyle::Solid),
    ] {
        if let Some(b) = b {
            let mut p = xys(b);
            if closed {
                p.push(p[0]);
            }
            let col = opaque(rgb(C_BLADE));
            c.polyline(&p, col, width, dash)?;
            if dash == LineStyle::Solid {
                // round joins and caps
                for &q in &p {
                    c.disc(q, 0.5 * width, col)?;
                }
            }
        }
    }
    if let Some((a, b)) = fr.sight_line() {
        c.polyline(
            &[xy(&a), xy(&b)],
            opaque(rgb(C_SIGHT)),
            lw(1.4),
            LineStyle::DashDot,
        )?;
        if let Some(t) = &fr.tangent_point {
            c.marker(
                Marker::Circle,
                xy(t),
                9.0,
                opaque(WHITE),
                opaque(rgb(C_SIGHT)),
            )?;
        }
    }
    if let Some(cd) = &fr.cords {
        c.polyline_butt(&xys(cd), opaque(rgb(C_CORDS)), lw(4.0))?;
        if let Some((a, b)) = fr.seen_cords() {
            c.polyline_butt(&[xy(&a), xy(&b)], opaque(rgb(C_SEEN)), lw(2.0))?;
        }
    }
    if let Some(p) = &fr.incisor {
        let k = opaque(BLACK);
        c.marker(Marker::TriangleDown, xy(p), 14.0, k, k)?;
    }
    if let Some(p) = &fr.posterior_larynx {
        let col = opaque(rgb(C_LARYNX));
        c.marker(Marker::Square, xy(p), 11.0, col, col)?;
    }
    if let Some(lines) = fr.view_text() {
        let fs = font_px(9.0);
        let lh = 1.2 * fs;
        let tw = lines
            .iter()
            .map(|l| c.text_size(l, fs).0)
            .fold(0.0, f64::max);
        let (bx, by) = (ax.x0 + 0.02 * ax.w, ax.y0 + 0.98 * ax.h);
        let pad = 0.35 * fs;
        let top = by - 2.0 * pad - lines.len() as f64 * lh;
        c.round_rect(
            (bx, top),
            (bx + tw + 2.0 * pad, by),
            pad,
            WHITE.mix(0.9),
            rgba(0x999999, 1.0),
        )?;
        for (i, l) in lines.iter().enumerate() {
            let y = top + pad + (i as f64 + 0.5) * lh;
            c.text(
                l,
                (bx + pad, y),
                fs,
                opaque(BLACK),
                HPos::Left,
                VPos::Center,
                false,
            )?;
        }
    }
    ax.frame(c)
}

/// For the tests: the pixel positions of the deformed tongue's outline and
/// the figure size of a single-frame figure drawn by [`lateral_png`].
#[cfg(test)]
pub(crate) fn tongue_pixels(doc: &Value) -> Option<(Vec<P>, (u32, u32))> {
    let frames = [LateralFrame::from_value(doc).ok()?];
    let l = plan(&frames, false).ok()?.layout;
    let ax = l.panels[0];
    let pts = frames[0]
        .tongue_deformed
        .as_ref()?
        .iter()
        .map(|p| ax.px((p[0] * CM, p[1] * CM)))
        .collect();
    Some((pts, (l.w, l.h)))
}
