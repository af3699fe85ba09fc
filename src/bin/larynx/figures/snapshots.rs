//! Three-dimensional deformation snapshots of the tongue in the style of the
//! paper's Figs. 19–21: the tongue's boundary faces projected on the screen
//! plane, drawn far to near (painter's order, back faces culled), each filled
//! by its element's σ₁ (largest principal value of the element's mean Cauchy
//! stress, `laryngoscopy::model::element_max_principal_stresses`) on the
//! viridis map — light = high tensile stress, as in the paper — with a
//! colour bar in dyn/cm², the undeformed tongue's contour (its silhouette
//! edges) and the blade now (filled, in the depth order, with its outline
//! on top) and at t = 0 (dashed). One panel per state, side by side, on a
//! common scale and stress range.
//!
//! The views ([`SnapshotView`]), each an orthographic projection with
//! screen axes (right, up) and viewing direction `forward` = right × up
//! reversed (right-handed: right × up points at the viewer):
//!
//! * **lateral** (Fig. 19): the sagittal projection, looking along +y;
//!   right = +x (from the incisors towards the larynx), up = +z (anterior);
//! * **down the throat** (Fig. 20): looking from the incisor point in use
//!   towards the middle of the cords (a direction fixed in space); up = +z
//!   made orthogonal to it, right = forward × up;
//! * **in line** (Fig. 21): looking along the blade's axis now, from the
//!   middle of its proximal end to the middle of its tip (the direction
//!   turns with the blade); up and right as above.
//!
//! Screen coordinates are the projections p·right and p·up of the points,
//! in cm.

use std::path::Path;

use laryngoscopy::model::DeformationSnapshot;
use nalgebra::Vector3;
use plotters::style::colors::BLACK;

use super::canvas::{
    bounding_box, font_px, legend, legend_size, lw, opaque, rgb, rgba, viridis, Axes, Canvas, HPos,
    Handle, LineStyle, Marker, VPos, P,
};
use super::FigureError;

const CM: f64 = 100.0;
/// 1 Pa = 10 dyn/cm².
const PA_TO_DYN_CM2: f64 = 10.0;
const C_BLADE: u32 = 0x303030;
const C_CONTOUR: u32 = 0x8c2d2d;
const C_CORDS: u32 = 0xc0392b;

type V3 = Vector3<f64>;

/// The three points of view of the paper's snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnapshotView {
    /// Fig. 19: the sagittal projection.
    Lateral,
    /// Fig. 20: from the incisor point towards the middle of the cords.
    Throat,
    /// Fig. 21: along the blade's axis.
    InLine,
}

impl SnapshotView {
    /// All three, in the paper's order.
    pub const ALL: [SnapshotView; 3] = [
        SnapshotView::Lateral,
        SnapshotView::Throat,
        SnapshotView::InLine,
    ];

    /// The PNG's file name.
    pub fn file_name(self) -> &'static str {
        match self {
            SnapshotView::Lateral => "snapshot_lateral.png",
            SnapshotView::Throat => "snapshot_throat.png",
            SnapshotView::InLine => "snapshot_inline.png",
        }
    }

    fn title(self) -> &'static str {
        match self {
            SnapshotView::Lateral => "Lateral view (the paper's Fig. 19)",
            SnapshotView::Throat => {
                "View down the throat, from the incisors towards the cords (the paper's Fig. 20)"
            }
            SnapshotView::InLine => "In-line view, along the blade's axis (the paper's Fig. 21)",
        }
    }

    fn labels(self) -> (&'static str, &'static str) {
        match self {
            SnapshotView::Lateral => (
                "x (cm)  \u{2192}  from the incisors towards the larynx",
                "z (cm)  \u{2191} anterior",
            ),
            _ => (
                "lateral (cm), along \u{2212}y",
                "\u{2191} anterior (cm), +z across the view",
            ),
        }
    }

    /// (right, up, forward) of the view of `s`.
    fn basis(self, s: &DeformationSnapshot) -> Result<(V3, V3, V3), FigureError> {
        let v = |p: [f64; 3]| V3::new(p[0], p[1], p[2]);
        let forward = match self {
            SnapshotView::Lateral => return Ok((V3::x(), V3::z(), V3::y())),
            SnapshotView::Throat => {
                let mid = 0.5 * (v(s.cords_m[0]) + v(s.cords_m[1]));
                mid - v(s.incisor_m)
            }
            SnapshotView::InLine => v(s.blade_axis_m[1]) - v(s.blade_axis_m[0]),
        };
        let forward = forward
            .try_normalize(1e-12)
            .ok_or_else(|| invalid("view direction", "the two points coincide"))?;
        let up = (V3::z() - forward * forward.z)
            .try_normalize(1e-9)
            .ok_or_else(|| invalid("view direction", "parallel to z"))?;
        Ok((forward.cross(&up), up, forward))
    }
}

fn invalid(field: &str, reason: impl Into<String>) -> FigureError {
    FigureError::InvalidField {
        field: field.to_string(),
        reason: reason.into(),
    }
}

/// The six faces of a hexahedron in VTK order.
const HEX_FACES: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];

/// The boundary faces of a hexahedral mesh: (element, node ids), each face
/// ordered so that its normal (p₂ − p₀) × (p₃ − p₁) points out of its element
/// in the configuration `x`.
fn boundary_faces(elements: &[[usize; 8]], x: &[[f64; 3]]) -> Vec<(usize, [usize; 4])> {
    let mut count: std::collections::HashMap<[usize; 4], usize> = Default::default();
    for e in elements {
        for f in HEX_FACES {
            let mut k = f.map(|i| e[i]);
            k.sort_unstable();
            *count.entry(k).or_default() += 1;
        }
    }
    let v = |i: usize| V3::new(x[i][0], x[i][1], x[i][2]);
    let mut out = vec![];
    for (el, e) in elements.iter().enumerate() {
        let centre = e.iter().map(|&i| v(i)).sum::<V3>() / 8.0;
        for f in HEX_FACES {
            let mut nodes = f.map(|i| e[i]);
            let mut k = nodes;
            k.sort_unstable();
            if count[&k] != 1 {
                continue;
            }
            let fc = nodes.iter().map(|&i| v(i)).sum::<V3>() / 4.0;
            if face_normal(&nodes, x).dot(&(fc - centre)) < 0.0 {
                nodes.reverse();
            }
            out.push((el, nodes));
        }
    }
    out
}

fn face_normal(f: &[usize; 4], x: &[[f64; 3]]) -> V3 {
    let v = |i: usize| V3::new(x[i][0], x[i][1], x[i][2]);
    (v(f[2]) - v(f[0])).cross(&(v(f[3]) - v(f[1])))
}

/// The silhouette of the boundary surface `faces` of configuration `x`
/// seen along `forward`: the edges between a face turned to the viewer and
/// one turned away (both ends' node ids).
fn silhouette(faces: &[(usize, [usize; 4])], x: &[[f64; 3]], forward: &V3) -> Vec<[usize; 2]> {
    let mut edges: std::collections::HashMap<[usize; 2], (bool, bool)> = Default::default();
    for (_, f) in faces {
        let front = face_normal(f, x).dot(forward) < 0.0;
        for k in 0..4 {
            let (a, b) = (f[k], f[(k + 1) % 4]);
            let e = edges.entry([a.min(b), a.max(b)]).or_default();
            if front {
                e.0 = true;
            } else {
                e.1 = true;
            }
        }
    }
    let mut s: Vec<[usize; 2]> = edges
        .into_iter()
        .filter(|(_, (f, b))| *f && *b)
        .map(|(k, _)| k)
        .collect();
    s.sort_unstable();
    s
}

/// One state in one view, projected (cm): what a panel draws.
struct Projected {
    /// Front faces of the deformed tongue: (depth, polygon, σ₁ in Pa).
    faces: Vec<(f64, [P; 4], f64)>,
    /// Blade quads now: (depth, polygon).
    blade: Vec<(f64, [P; 4])>,
    blade_outline: Vec<P>,
    blade_initial_outline: Vec<P>,
    /// The undeformed tongue's silhouette edges.
    contour: Vec<[P; 2]>,
    cords: Option<[P; 2]>,
    incisor: Option<P>,
}

impl Projected {
    fn new(s: &DeformationSnapshot, view: SnapshotView) -> Result<Self, FigureError> {
        check(s)?;
        let (right, up, forward) = view.basis(s)?;
        let pr = |p: &[f64; 3]| -> P {
            let v = V3::new(p[0], p[1], p[2]);
            (v.dot(&right) * CM, v.dot(&up) * CM)
        };
        let depth = |p: &[f64; 3]| V3::new(p[0], p[1], p[2]).dot(&forward);
        let deformed = boundary_faces(&s.elements, &s.positions);
        let faces = deformed
            .iter()
            .filter(|(_, f)| face_normal(f, &s.positions).dot(&forward) < 0.0)
            .map(|(e, f)| {
                let d = f.iter().map(|&i| depth(&s.positions[i])).sum::<f64>() / 4.0;
                (
                    d,
                    f.map(|i| pr(&s.positions[i])),
                    s.element_max_principal_pa[*e],
                )
            })
            .collect();
        let rows = s.blade.len() / 2;
        let quad =
            |pts: &[[f64; 3]], k: usize| [2 * k, 2 * k + 1, 2 * k + 3, 2 * k + 2].map(|i| pts[i]);
        let blade = (0..rows.saturating_sub(1))
            .map(|k| {
                let q = quad(&s.blade, k);
                (
                    q.iter().map(depth).sum::<f64>() / 4.0,
                    [pr(&q[0]), pr(&q[1]), pr(&q[2]), pr(&q[3])],
                )
            })
            .collect();
        let outline = |pts: &[[f64; 3]]| -> Vec<P> {
            (0..rows)
                .map(|k| pr(&pts[2 * k]))
                .chain((0..rows).rev().map(|k| pr(&pts[2 * k + 1])))
                .collect()
        };
        let reference = boundary_faces(&s.elements, &s.reference_nodes);
        let contour = silhouette(&reference, &s.reference_nodes, &forward)
            .into_iter()
            .map(|[a, b]| [pr(&s.reference_nodes[a]), pr(&s.reference_nodes[b])])
            .collect();
        let lateral = view == SnapshotView::Lateral;
        Ok(Projected {
            faces,
            blade,
            blade_outline: outline(&s.blade),
            blade_initial_outline: outline(&s.blade_initial),
            contour,
            cords: lateral.then(|| [pr(&s.cords_m[0]), pr(&s.cords_m[1])]),
            incisor: lateral.then(|| pr(&s.incisor_m)),
        })
    }

    fn points(&self) -> impl Iterator<Item = P> + '_ {
        self.faces
            .iter()
            .flat_map(|f| f.1)
            .chain(self.blade_outline.iter().copied())
            .chain(self.blade_initial_outline.iter().copied())
            .chain(self.contour.iter().flatten().copied())
            .chain(self.cords.iter().flatten().copied())
            .chain(self.incisor)
    }
}

/// The snapshot's arrays are consistent: the error names the entry at fault.
fn check(s: &DeformationSnapshot) -> Result<(), FigureError> {
    let n = s.reference_nodes.len();
    if s.positions.len() != n {
        return Err(invalid(
            "positions",
            format!("{} points for {n} nodes", s.positions.len()),
        ));
    }
    if s.element_max_principal_pa.len() != s.elements.len() {
        return Err(invalid(
            "element_max_principal_pa",
            format!(
                "{} values for {} elements",
                s.element_max_principal_pa.len(),
                s.elements.len()
            ),
        ));
    }
    if s.elements.is_empty() {
        return Err(FigureError::Empty("element"));
    }
    if s.elements.iter().flatten().any(|&i| i >= n) {
        return Err(invalid("elements", format!("a node index ≥ {n}")));
    }
    if s.blade.len() < 4 || s.blade.len() % 2 != 0 || s.blade_initial.len() != s.blade.len() {
        return Err(invalid(
            "blade",
            "an even number ≥ 4 of points, as many as blade_initial",
        ));
    }
    let finite = |v: &[[f64; 3]]| v.iter().flatten().all(|x| x.is_finite());
    for (name, v) in [
        ("reference_nodes", &s.reference_nodes),
        ("positions", &s.positions),
        ("blade", &s.blade),
        ("blade_initial", &s.blade_initial),
    ] {
        if !finite(v) {
            return Err(invalid(name, "has non-finite coordinates"));
        }
    }
    if !s.element_max_principal_pa.iter().all(|v| v.is_finite()) {
        return Err(invalid("element_max_principal_pa", "has non-finite values"));
    }
    Ok(())
}

/// Superscript digits of an integer (for the colour bar's 10ⁿ).
fn superscript(n: i32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(D[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// Draws the states `snaps` (one panel each, left to right) in `view` into
/// the PNG `path`, under the heading `title`.
pub fn snapshot_png(
    snaps: &[DeformationSnapshot],
    view: SnapshotView,
    title: &str,
    path: &Path,
) -> Result<(), FigureError> {
    if snaps.is_empty() {
        return Err(FigureError::Empty("snapshot"));
    }
    let proj = snaps
        .iter()
        .map(|s| Projected::new(s, view))
        .collect::<Result<Vec<_>, _>>()?;
    // the stress range common to the panels, dyn/cm², scaled by 10^k
    let (lo, hi) = snaps
        .iter()
        .flat_map(|s| &s.element_max_principal_pa)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v * PA_TO_DYN_CM2), b.max(v * PA_TO_DYN_CM2))
        });
    let (lo, hi) = if hi - lo > 1e-9 * hi.abs().max(lo.abs()).max(1e-30) {
        (lo, hi)
    } else {
        (lo - 1.0, hi + 1.0)
    };
    let k = hi.abs().max(lo.abs()).log10().floor() as i32;
    let scale = 10f64.powi(k);
    let (lo_s, hi_s) = (lo / scale, hi / scale);
    let colour = |pa: f64| viridis((pa * PA_TO_DYN_CM2 - lo) / (hi - lo));

    // layout: n panels on a common, equal scale
    let n = snaps.len();
    let (x0, x1, y0, y1) = bounding_box(proj.iter().flat_map(|p| p.points()));
    let pad = 0.05 * (x1 - x0).max(y1 - y0) + 0.2;
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let w = 1500.0;
    let (left, gap, right, top) = (95.0, 70.0, 130.0, 140.0);
    let pw = (w - left - right - gap * (n as f64 - 1.0)) / n as f64;
    let ph = pw * ((y1 - y0) / (x1 - x0)).clamp(0.45, 1.4);
    let s = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let xr = (cx - 0.5 * s * pw, cx + 0.5 * s * pw);
    let yr = (cy - 0.5 * s * ph, cy + 0.5 * s * ph);
    let bottom = 140.0;
    let h = (top + ph + bottom).round();
    let c = Canvas::new(path, w as u32, h as u32)?;
    let axes: Vec<Axes> = (0..n)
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
    let (xlabel, ylabel) = view.labels();
    for (i, ((ax, p), sn)) in axes.iter().zip(&proj).zip(snaps).enumerate() {
        ax.grid(&c, 0.25)?;
        let px = |q: &P| ax.px(*q);
        // painter's order: far to near; the blade's quads among the faces
        enum Item<'a> {
            Face(&'a [P; 4], f64),
            Blade(&'a [P; 4]),
        }
        let mut items: Vec<(f64, Item)> = p
            .faces
            .iter()
            .map(|(d, q, v)| (*d, Item::Face(q, *v)))
            .chain(p.blade.iter().map(|(d, q)| (*d, Item::Blade(q))))
            .collect();
        items.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, it) in &items {
            match it {
                Item::Face(q, v) => {
                    let poly: Vec<P> = q.iter().map(px).collect();
                    c.fill(&poly, opaque(colour(*v)))?;
                    c.closed_outline(&poly, rgba(0x000000, 0.35), 1.0, LineStyle::Solid)?;
                }
                Item::Blade(q) => {
                    let poly: Vec<P> = q.iter().map(px).collect();
                    c.fill(&poly, rgba(C_BLADE, 0.9))?;
                }
            }
        }
        for [a, b] in &p.contour {
            c.polyline(
                &[px(a), px(b)],
                opaque(rgb(C_CONTOUR)),
                lw(1.3),
                LineStyle::Solid,
            )?;
        }
        let bi: Vec<P> = p.blade_initial_outline.iter().map(px).collect();
        c.closed_outline(&bi, opaque(rgb(C_BLADE)), lw(1.0), LineStyle::Dashed)?;
        let bo: Vec<P> = p.blade_outline.iter().map(px).collect();
        c.closed_outline(&bo, opaque(rgb(C_BLADE)), lw(1.6), LineStyle::Solid)?;
        if let Some([a, b]) = &p.cords {
            c.polyline_butt(&[px(a), px(b)], opaque(rgb(C_CORDS)), lw(4.0))?;
        }
        if let Some(q) = &p.incisor {
            let k = opaque(BLACK);
            c.marker(Marker::TriangleDown, px(q), 14.0, k, k)?;
        }
        ax.frame(&c)?;
        ax.xlabel(&c, xlabel)?;
        if i == 0 {
            ax.ylabel(&c, ylabel)?;
        }
        let o = &sn.outputs;
        let l1 = format!("t = {} s", super::canvas::fmt_g(o.time_s));
        let l2 = format!(
            "F = {:.1} N, blade {:.2}\u{b0}, view {:.2} cm",
            o.blade_force_n,
            o.blade_angle_rad.to_degrees(),
            o.view_m * CM
        );
        ax.title(&c, &[&l1, &l2], 10.0)?;
    }
    c.text(
        view.title(),
        (0.5 * w, 12.0),
        font_px(12.0),
        opaque(BLACK),
        HPos::Center,
        VPos::Top,
        false,
    )?;
    c.text(
        title,
        (0.5 * w, 16.0 + 1.3 * font_px(12.0)),
        font_px(10.0),
        opaque(BLACK),
        HPos::Center,
        VPos::Top,
        false,
    )?;
    // the colour bar right of the last panel
    let last = axes.last().expect("one panel");
    let bh = 0.85 * last.h;
    let bw = 18.0;
    let bx = last.x0 + last.w + 25.0;
    let by = last.y0 + 0.5 * (last.h - bh);
    for j in 0..bh.ceil() as i32 {
        let t = 1.0 - (j as f64 + 0.5) / bh;
        c.rect(
            (bx, by + j as f64),
            (bx + bw, by + j as f64 + 1.0),
            Some(opaque(viridis(t))),
            None,
        )?;
    }
    c.rect(
        (bx, by),
        (bx + bw, by + bh),
        None,
        Some((opaque(BLACK), 1.0)),
    )?;
    let bar = Axes {
        x0: bx,
        y0: by,
        w: bw,
        h: bh,
        xr: (0.0, 1.0),
        yr: (lo_s, hi_s),
        font: 1.0,
    };
    bar.right_axis(
        &c,
        (lo_s, hi_s),
        &format!("\u{3c3}\u{2081} (10{} dyn/cm\u{b2})", superscript(k)),
    )?;
    // the legend below the panels
    let entries: Vec<(Handle, String)> = vec![
        (
            Handle::Patch {
                face: opaque(viridis(0.6)),
                edge: rgba(0x000000, 0.35),
            },
            "tongue, deformed: faces by \u{3c3}\u{2081}, the largest principal Cauchy stress (light = tensile)".into(),
        ),
        (
            Handle::Line {
                color: opaque(rgb(C_CONTOUR)),
                width: lw(1.3),
                dash: LineStyle::Solid,
            },
            "tongue, original contour".into(),
        ),
        (
            Handle::Patch {
                face: rgba(C_BLADE, 0.9),
                edge: opaque(rgb(C_BLADE)),
            },
            "blade".into(),
        ),
        (
            Handle::Line {
                color: opaque(rgb(C_BLADE)),
                width: lw(1.0),
                dash: LineStyle::Dashed,
            },
            "blade at t = 0".into(),
        ),
    ];
    let (lw_, _, _) = legend_size(&c, &entries, 2, 9.0);
    legend(
        &c,
        &entries,
        2,
        9.0,
        (0.5 * (w - lw_), top + ph + 70.0),
        false,
    )?;
    c.finish()
}

/// Draws the three views of `snaps` into `dir` (created):
/// [`SnapshotView::file_name`] each; returns the file names.
pub fn snapshot_pngs(
    snaps: &[DeformationSnapshot],
    title: &str,
    dir: &Path,
) -> Result<Vec<String>, FigureError> {
    SnapshotView::ALL
        .iter()
        .map(|&v| {
            snapshot_png(snaps, v, title, &dir.join(v.file_name()))?;
            Ok(v.file_name().to_string())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One hexahedron: six boundary faces, outward; its silhouette seen
    /// along +y is the square outline of its side (four edges).
    #[test]
    fn one_cube_has_six_outward_faces_and_a_square_silhouette() {
        let x: Vec<[f64; 3]> = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ];
        let e = [[0, 1, 2, 3, 4, 5, 6, 7]];
        let f = boundary_faces(&e, &x);
        assert_eq!(f.len(), 6);
        for (_, q) in &f {
            let c = q.iter().map(|&i| V3::from(x[i])).sum::<V3>() / 4.0;
            assert!(face_normal(q, &x).dot(&(c - V3::new(0.5, 0.5, 0.5))) > 0.0);
        }
        // seen along +y: the faces y = 0 (front) and y = 1 (back) meet the
        // four side faces that are edge-on (n·forward = 0 counts as back):
        // the silhouette is the outline of the front face
        let s = silhouette(&f, &x, &V3::y());
        assert_eq!(s, vec![[0, 1], [0, 4], [1, 5], [4, 5]]);
        // two cubes side by side: the shared face is not a boundary face
        let mut x2 = x.clone();
        x2.extend(x.iter().map(|p| [p[0] + 1.0, p[1], p[2]]));
        let e2 = [
            [0, 1, 2, 3, 4, 5, 6, 7],
            [1, 8 + 1, 8 + 2, 2, 5, 8 + 5, 8 + 6, 6],
        ];
        assert_eq!(boundary_faces(&e2, &x2).len(), 10);
    }

    #[test]
    fn superscripts() {
        assert_eq!(superscript(5), "⁵");
        assert_eq!(superscript(-12), "⁻¹²");
    }
}
