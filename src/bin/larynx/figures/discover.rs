//! The figure of a `larynx discover` iteration: per trial (columns) the
//! measured blade angle (or the first observed column) as dots with the base
//! model, the model before the iteration and the augmented model as lines
//! (top row), and the residuals before and after (bottom row), in degrees
//! or centimetres.

use std::path::Path;

use plotters::style::colors::BLACK;

use super::canvas::{
    auto_range, legend, legend_size, lw, opaque, rgb, rgba, Axes, Canvas, Handle, LineStyle,
    Marker, P,
};
use super::FigureError;
use crate::discover::fit::{Data, FitResult};
use crate::discover::trial::Observable;

const FONT: f64 = 120.0 / 130.0;
const BASE: u32 = 0x7f7f7f;
const BEFORE: u32 = 0x1f77b4;
const AFTER: u32 = 0xd62728;

/// Draws the overlay and residual panels of one iteration into `path`.
pub fn overlay_png(
    data: &Data,
    base: &FitResult,
    before: &FitResult,
    after: &FitResult,
    effect: &str,
    path: &Path,
) -> Result<(), FigureError> {
    let n = data.trials.len().max(1);
    let (pw, ph) = (360.0, 230.0);
    let (left, gap, top, vgap, bottom) = (80.0, 70.0, 50.0, 80.0, 60.0);
    let w = (left + n as f64 * pw + (n as f64 - 1.0) * gap + 20.0) as u32;
    let h = (top + 2.0 * ph + vgap + bottom) as u32;
    let c = Canvas::new(path, w, h)?;
    for (k, t) in data.trials.iter().enumerate() {
        // the observable shown: the blade angle if observed
        let col = t
            .sigma
            .iter()
            .position(|s| s.0 == Observable::BladeAngle)
            .unwrap_or(0);
        let Some(&(o, sigma, _)) = t.sigma.get(col) else {
            continue;
        };
        let (scale, unit) = o.display();
        let time = &t.trial.time;
        let measured: Vec<P> = time
            .iter()
            .zip(&t.trial.observed[&o])
            .filter_map(|(&x, y)| y.map(|y| (x, y * scale)))
            .collect();
        let line = |f: &FitResult| -> Vec<P> {
            time.iter()
                .zip(&f.evaluation.trial_predictions[k][col])
                .map(|(&x, &y)| (x, y * scale))
                .collect()
        };
        let resid = |f: &FitResult| -> Vec<P> {
            time.iter()
                .zip(&f.evaluation.trial_residuals[k][col])
                .filter_map(|(&x, r)| r.map(|r| (x, r * sigma * scale)))
                .collect()
        };
        let (lb, lbe, laf) = (line(base), line(before), line(after));
        let (rb, ra) = (resid(before), resid(after));
        let x0 = left + k as f64 * (pw + gap);
        let xr = auto_range(time.iter().copied());
        let top_ax = Axes {
            x0,
            y0: top,
            w: pw,
            h: ph,
            xr,
            yr: auto_range(measured.iter().chain(&lb).chain(&laf).map(|p| p.1)),
            font: FONT,
        };
        let bot_ax = Axes {
            y0: top + ph + vgap,
            yr: auto_range(rb.iter().chain(&ra).map(|p| p.1).chain([0.0])),
            ..top_ax
        };
        top_ax.grid(&c, 0.3)?;
        for p in &measured {
            c.marker(
                Marker::Circle,
                top_ax.px(*p),
                4.0,
                rgba(0x000000, 0.5),
                rgba(0x000000, 0.5),
            )?;
        }
        for (pts, color, dash) in [
            (&lb, BASE, LineStyle::Dashed),
            (&lbe, BEFORE, LineStyle::Solid),
            (&laf, AFTER, LineStyle::Solid),
        ] {
            c.polyline(&top_ax.pxs(pts), opaque(rgb(color)), lw(1.5) * FONT, dash)?;
        }
        top_ax.frame(&c)?;
        top_ax.ylabel(&c, &format!("{} ({unit})", o.name()))?;
        top_ax.title(
            &c,
            &[&format!("{} ({:?})", t.trial.name, t.trial.sidecar.role)],
            11.0,
        )?;
        bot_ax.grid(&c, 0.3)?;
        bot_ax.hline(&c, 0.0, opaque(BLACK), lw(0.8) * FONT, LineStyle::Solid)?;
        for (pts, color) in [(&rb, BEFORE), (&ra, AFTER)] {
            for p in pts.iter() {
                c.marker(
                    Marker::Circle,
                    bot_ax.px(*p),
                    4.0,
                    opaque(rgb(color)),
                    opaque(rgb(color)),
                )?;
            }
        }
        bot_ax.frame(&c)?;
        bot_ax.xlabel(&c, "time (s)")?;
        bot_ax.ylabel(&c, &format!("residual ({unit})"))?;
        if k == 0 {
            let entries = vec![
                (
                    Handle::Mark {
                        kind: Marker::Circle,
                        size: 5.0,
                        face: rgba(0, 0.5),
                        edge: rgba(0, 0.5),
                    },
                    "measured".to_string(),
                ),
                (
                    Handle::Line {
                        color: opaque(rgb(BASE)),
                        width: lw(1.5) * FONT,
                        dash: LineStyle::Dashed,
                    },
                    "base model".to_string(),
                ),
                (
                    Handle::Line {
                        color: opaque(rgb(BEFORE)),
                        width: lw(1.5) * FONT,
                        dash: LineStyle::Solid,
                    },
                    "before".to_string(),
                ),
                (
                    Handle::Line {
                        color: opaque(rgb(AFTER)),
                        width: lw(1.5) * FONT,
                        dash: LineStyle::Solid,
                    },
                    format!("after: + {effect}"),
                ),
            ];
            let (lw_, _, _) = legend_size(&c, &entries, 1, 8.0 * FONT);
            legend(
                &c,
                &entries,
                1,
                8.0 * FONT,
                (top_ax.x0 + top_ax.w - lw_ - 8.0, top_ax.y0 + 8.0),
                true,
            )?;
        }
    }
    c.finish()
}
