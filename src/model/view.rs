//! The view of the vocal cords: the line of sight from the incisor point,
//! tangent to the blade and the deformed tongue, intersected with the cords.
//!
//! # Source
//! Rodrigues, Gillies and Charters, *A biomechanical model of the upper
//! airways for simulating laryngoscopy*, section 2 (clinical measurement, Figs.
//! 1–3) and section 3 ("To represent the view of the vocal cords, the distance
//! between the intersection of the tangent with the blade undersurface, and the
//! plane of the cords, and the hyoid point was calculated"). The paper's
//! "hyoid point" is the posterior end of the cords (the posterior commissure,
//! the "back of the larynx" of the clinical experiments); its total cord length
//! is about 1.80 cm ([`DEFAULT_CORD_LENGTH`]).
//!
//! # Construction (mid-sagittal plane, model coordinates (x, z), metres)
//! With the incisor point **I**, the posterior commissure **P**, the unit cord
//! direction **d**_c (from **P** towards the anterior commissure) and the 2-D
//! cross product **a** × **b** = a_x b_z − a_z b_x:
//!
//! * D = |**P** − **I**|, **u** = (**P** − **I**)/D (the sight line that just
//!   sees the posterior commissure, the probe's first position in Fig. 2);
//! * **n** = sgn(**u** × **d**_c) **u**^⊥ with **u**^⊥ = (−u_z, u_x): the unit
//!   normal of **u** on the *anterior* side, the side to which **d**_c points;
//! * for a point **q**: a(**q**) = (**q** − **I**)·**u**, b(**q**) = (**q** −
//!   **I**)·**n** and its anterior elevation θ(**q**) = atan2(b, a);
//! * **m** = the unit normal of the cords line pointing towards **I**,
//!   h(**q**) = (**q** − **P**)·**m**, h_I = h(**I**) > 0.
//!
//! A point obstructs only if it lies *between* the incisor point and the cords
//! line: a(**q**) > 0 and 0 < h(**q**) < h_I (in front of **I**, on the
//! incisor side of the cords line, and not behind the parallel to the cords
//! through **I**). Rotating the sight ray from **u** towards **n**, the first
//! obstructing point reached is the one of smallest elevation, so the line of
//! sight is the tangent from **I** to the obstacles:
//!
//! θ* = min θ(**q**) over the obstructing points **q** of all obstacles,
//!
//! and its direction is **e** = **q*** − **I**. Along a straight segment θ is
//! monotone (dθ has the fixed sign of (**q** − **I**) × (**q**₁ − **q**₀)), so
//! the minimum over a polyline clipped to the region between **I** and the
//! cords line is attained at a vertex inside the region or where a segment
//! crosses the cords line (h = 0); both are candidates, which keeps the view
//! continuous when a vertex of the deforming tongue crosses the cords line.
//! Segments are *not* clipped at the plane a = 0 through **I**: the obstacles
//! are assumed to lie on the anterior side of the sight line near the incisor.
//!
//! The sight line **I** + t **e** meets the cords line **P** + s **d**_c at
//!
//! s = ((**P** − **I**) × **e**) / (**e** × **d**_c),
//! t = ((**P** − **I**) × **d**_c) / (**e** × **d**_c) > 0,
//!
//! and the **view** is v = s: positive = the length of cords visible from the
//! posterior commissure forwards; negative = the sight line passes posterior to
//! the posterior commissure (only the back of the larynx is seen; the paper's
//! difficult case is v ≈ −0.3 cm, accepted 0 to −0.5 cm). v > L means the
//! sight line passes beyond the anterior commissure: the paper rejects such
//! results as a collapsed tongue (its 2 cm view at 4e6 dyn/cm² and 52 N,
//! "beyond the total length of the vocal cords"), flagged
//! [`View::beyond_cords`]. With no obstructing point the view is unobstructed
//! (v = +∞ in this geometry).
//!
//! The **reported view** (the model's output, [`View::reported`]) is bounded
//! by the anterior wall of the larynx: a sight line beyond the anterior
//! commissure ends at the wall, L + [`ANTERIOR_WALL_DISTANCE`] from **P**,
//! so the output is min(v, L + wall): finite, and for an unobstructed sight
//! line the wall bound itself. For cords perpendicular to the first sight line (**d**_c = **n**)
//! the construction reduces to v = D tan θ*.
//!
//! The blade is given as its profile on the side facing the line of sight (the
//! paper calls the surface the sight line is tangent to the blade
//! "undersurface"); the tongue as its deformed mid-sagittal dorsum. Which
//! surface to pass is the caller's choice; this module only needs every
//! obstacle to lie on the anterior side of the sight line.
//!
//! # Example
//! ```
//! use laryngoscopy::model::view::{line_of_sight, Cords, Obstacle, ObstacleKind};
//! use nalgebra::Vector2;
//!
//! // I at the origin, P 11.8 cm away, cords perpendicular (L = 1.80 cm).
//! let cords = Cords::new(Vector2::new(0.118, 0.0), Vector2::new(0.0, 1.0));
//! let blade = [Vector2::new(0.05, 0.005)];
//! let tongue = [Vector2::new(0.07, 0.009), Vector2::new(0.10, 0.015)];
//! let obstacles = [Obstacle::blade(&blade), Obstacle::tongue(&tongue)];
//! let v = line_of_sight(Vector2::zeros(), &cords, &obstacles).unwrap();
//! assert!((v.view - 0.0118).abs() < 1e-12); // 1.18 cm of cords visible
//! assert!((v.angle - 0.1f64.atan()).abs() < 1e-15);
//! assert_eq!(v.limited_by, Some(ObstacleKind::Blade));
//! assert!(!v.beyond_cords);
//! ```

use crate::error::{check_range, Error, Result};
use nalgebra::Vector2;

/// Total length of the vocal cords in the paper, 1.80 cm (section 5), in m.
pub const DEFAULT_CORD_LENGTH: f64 = 0.018;

/// Distance along the cords line from the anterior commissure to the
/// anterior wall of the larynx, m: 1.0 cm, patient-independent.
///
/// A sight line that passes over the anterior commissure (v > L) goes on
/// to the anterior wall of the larynx (the inner surface of the thyroid
/// cartilage and the petiole of the epiglottis above it) and ends there:
/// nothing beyond the wall can be seen, so the reported view is at most
/// L + [`ANTERIOR_WALL_DISTANCE`] ([`View::reported`]). The paper's own
/// views beyond the cords (2.0 cm at 4e6 dyn/cm² and 52 N, against its
/// 1.80 cm cords) show that the bound is not L itself. The value is a
/// plausible choice, not a measurement: the paper gives no laryngeal
/// dimensions beyond the cord length, and 1 cm keeps every view it reports
/// below the bound while making an unobstructed sight line (v = +∞ in the
/// geometry) a finite number.
pub const ANTERIOR_WALL_DISTANCE: f64 = 0.010;

/// Tolerance on |**d**_c| − 1.
const UNIT_TOLERANCE: f64 = 1e-9;

/// Smallest |sin| of the angle between **I** → **P** and **d**_c for which the
/// incisor point counts as off the cords line.
const OFF_LINE_TOLERANCE: f64 = 1e-9;

/// The vocal cords in the mid-sagittal plane: the segment **P** + s **d**_c,
/// 0 ≤ s ≤ L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cords {
    /// **P**, the posterior commissure (the paper's "hyoid point"), m.
    pub posterior: Vector2<f64>,
    /// **d**_c, the unit direction from **P** to the anterior commissure.
    pub direction: Vector2<f64>,
    /// L, the length of the cords, m.
    pub length: f64,
}

impl Cords {
    /// Cords of the paper's length, 1.80 cm ([`DEFAULT_CORD_LENGTH`]).
    pub fn new(posterior: Vector2<f64>, direction: Vector2<f64>) -> Self {
        Self {
            posterior,
            direction,
            length: DEFAULT_CORD_LENGTH,
        }
    }

    /// **P** + s **d**_c, the point at signed distance s from the posterior
    /// commissure.
    pub fn point(&self, s: f64) -> Vector2<f64> {
        self.posterior + self.direction * s
    }

    /// **P** + L **d**_c, the anterior commissure.
    pub fn anterior(&self) -> Vector2<f64> {
        self.point(self.length)
    }

    /// L + [`ANTERIOR_WALL_DISTANCE`]: the position of the anterior wall of
    /// the larynx on the cords line, the largest view that can be reported.
    pub fn wall(&self) -> f64 {
        self.length + ANTERIOR_WALL_DISTANCE
    }

    /// Checks that **P** and **d**_c are finite, |**d**_c| = 1 (to 1e-9) and
    /// L > 0; errors name `cords.posterior`, `cords.direction`, `cords.length`.
    pub fn validate(&self) -> Result<()> {
        check_point("cords.posterior", self.posterior)?;
        check_point("cords.direction", self.direction)?;
        let norm = self.direction.norm();
        if !((norm - 1.0).abs() <= UNIT_TOLERANCE) {
            return Err(Error::invalid(
                "cords.direction",
                format!("{} (length {norm})", show(self.direction)),
                "a unit vector (length 1 to within 1e-9)",
            ));
        }
        check_range(
            "cords.length",
            self.length,
            0.0,
            f64::INFINITY,
            (true, false),
        )?;
        Ok(())
    }
}

/// What an obstacle is, reported as the one that limits the view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObstacleKind {
    /// The laryngoscope blade's surface on the side of the line of sight.
    Blade,
    /// The deformed tongue's mid-sagittal dorsum.
    Tongue,
}

/// A polyline that may obstruct the line of sight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle<'a> {
    /// What the polyline is.
    pub kind: ObstacleKind,
    /// Its vertices in order, (x, z) in m; consecutive vertices are joined.
    pub points: &'a [Vector2<f64>],
}

impl<'a> Obstacle<'a> {
    /// A blade profile.
    pub fn blade(points: &'a [Vector2<f64>]) -> Self {
        Self {
            kind: ObstacleKind::Blade,
            points,
        }
    }

    /// A tongue outline.
    pub fn tongue(points: &'a [Vector2<f64>]) -> Self {
        Self {
            kind: ObstacleKind::Tongue,
            points,
        }
    }
}

/// The result of [`line_of_sight`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// v, the signed distance along **d**_c from **P** to where the line of
    /// sight meets the cords line, m; +∞ when unobstructed.
    pub view: f64,
    /// θ*, the angle of the line of sight from **I** → **P** towards the
    /// anterior side, rad (negative: posterior of **P**). When unobstructed,
    /// the supremum: the angle at which the sight line becomes parallel to the
    /// cords line.
    pub angle: f64,
    /// The obstacle point the line of sight is tangent to (a vertex, or where
    /// a segment crosses the cords line); `None` when unobstructed.
    pub tangent_point: Option<Vector2<f64>>,
    /// The kind of the obstacle that limits the view; `None` when unobstructed.
    pub limited_by: Option<ObstacleKind>,
    /// v > L: the sight line passes beyond the anterior commissure (the paper's
    /// collapsed tongue); also true when unobstructed.
    pub beyond_cords: bool,
    /// No obstacle point lies between the incisor point and the cords line.
    pub unobstructed: bool,
    /// **P** + v **d**_c, where the line of sight meets the cords line; `None`
    /// when unobstructed.
    pub sight_end: Option<Vector2<f64>>,
}

impl View {
    /// The length of cords actually seen, v clamped to [0, L].
    pub fn visible_length(&self, cords: &Cords) -> f64 {
        self.view.clamp(0.0, cords.length)
    }

    /// The view as reported (the model's output): min(v, L + wall), the
    /// sight line ending at the anterior wall of the larynx
    /// ([`ANTERIOR_WALL_DISTANCE`], [`Cords::wall`]); always finite (an
    /// unobstructed sight line gives the wall bound).
    pub fn reported(&self, cords: &Cords) -> f64 {
        self.view.min(cords.wall())
    }

    /// Whether the anterior wall, not an obstacle, limits the reported view:
    /// v ≥ L + wall (unobstructed included).
    pub fn limited_by_wall(&self, cords: &Cords) -> bool {
        self.view >= cords.wall()
    }
}

/// The line of sight from the incisor point `incisor` tangent to the
/// `obstacles`, and the view of the `cords` it gives (module documentation
/// for the construction and its equations).
///
/// Errors (naming the field): a non-finite `incisor`, `cords.posterior` or
/// `obstacles[k].points[j]`; a `cords.direction` that is not a unit vector; a
/// `cords.length` that is not positive; an `incisor` on the cords line; a
/// `line of sight` parallel to the cords line (possible only through
/// round-off, since every obstructing point lies strictly on the incisor side
/// of the cords line).
pub fn line_of_sight(incisor: Vector2<f64>, cords: &Cords, obstacles: &[Obstacle]) -> Result<View> {
    check_point("incisor", incisor)?;
    cords.validate()?;
    for (k, o) in obstacles.iter().enumerate() {
        for (j, q) in o.points.iter().enumerate() {
            check_point(&format!("obstacles[{k}].points[{j}]"), *q)?;
        }
    }
    let dc = cords.direction;
    let r = cords.posterior - incisor;
    let dist = r.norm();
    let sine = if dist > 0.0 { cross(r, dc) / dist } else { 0.0 };
    if !(sine.abs() > OFF_LINE_TOLERANCE) {
        return Err(Error::invalid(
            "incisor",
            show(incisor),
            "a point off the cords line (the line through cords.posterior along cords.direction)",
        ));
    }
    let u = r / dist;
    let n = Vector2::new(-u.y, u.x) * sine.signum();
    let perp_c = Vector2::new(-dc.y, dc.x);
    let m = if perp_c.dot(&-r) > 0.0 {
        perp_c
    } else {
        -perp_c
    };
    let h = |q: Vector2<f64>| (q - cords.posterior).dot(&m);
    let h_i = h(incisor);
    let elevation = |q: Vector2<f64>| {
        let e = q - incisor;
        e.dot(&n).atan2(e.dot(&u))
    };
    let in_front = |q: Vector2<f64>| (q - incisor).dot(&u) > 0.0;

    let mut best: Option<(f64, Vector2<f64>, ObstacleKind)> = None;
    let mut offer = |q: Vector2<f64>, kind: ObstacleKind| {
        let theta = elevation(q);
        if best.is_none_or(|(b, _, _)| theta < b) {
            best = Some((theta, q, kind));
        }
    };
    for o in obstacles {
        for &q in o.points {
            let hq = h(q);
            if in_front(q) && hq > 0.0 && hq < h_i {
                offer(q, o.kind);
            }
        }
        for w in o.points.windows(2) {
            let (h0, h1) = (h(w[0]), h(w[1]));
            // One end strictly on the incisor side, the other on or beyond the
            // cords line: the segment leaves the region at h = 0.
            if (h0 > 0.0 && h1 <= 0.0) || (h1 > 0.0 && h0 <= 0.0) {
                let c = w[0] + (w[1] - w[0]) * (h0 / (h0 - h1));
                if in_front(c) {
                    offer(c, o.kind);
                }
            }
        }
    }

    let Some((angle, q, kind)) = best else {
        return Ok(View {
            view: f64::INFINITY,
            angle: dc.dot(&n).atan2(dc.dot(&u)),
            tangent_point: None,
            limited_by: None,
            beyond_cords: true,
            unobstructed: true,
            sight_end: None,
        });
    };
    let view = cords_parameter(r, q - incisor, dc)?;
    Ok(View {
        view,
        angle,
        tangent_point: Some(q),
        limited_by: Some(kind),
        beyond_cords: view > cords.length,
        unobstructed: false,
        sight_end: Some(cords.point(view)),
    })
}

/// The paper's Fig. 2 estimate of the view from the clinical probe: "the
/// length of larynx visible is the arc at the base of the triangle through
/// which the probe has rotated", v = D θ, with D the probe depth from the
/// incisor point to the posterior larynx and θ the probe's rotation (rad).
/// D = 11.8 cm and θ = 7° give 1.44 cm, which the paper reports as 1.4 cm
/// (before adding one probe width, 0.2 cm, for 1.6 cm). The tangent
/// construction of [`line_of_sight`] gives D tan θ = 1.45 cm for cords
/// perpendicular to the first sight line, the chord 2 D sin(θ/2) = 1.44 cm:
/// at these angles the three agree to 0.5 %.
pub fn paper_view_from_angle(distance_ip: f64, angle: f64) -> f64 {
    distance_ip * angle
}

/// a × b = a_x b_z − a_z b_x.
fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// s of the intersection of **I** + t **e** with **P** + s **d**_c, given
/// **r** = **P** − **I**: s = (**r** × **e**)/(**e** × **d**_c).
fn cords_parameter(r: Vector2<f64>, e: Vector2<f64>, dc: Vector2<f64>) -> Result<f64> {
    let s = cross(r, e) / cross(e, dc);
    if s.is_finite() {
        Ok(s)
    } else {
        Err(Error::invalid(
            "line of sight",
            format!("direction {}", show(e)),
            "a direction not parallel to the cords line",
        ))
    }
}

fn check_point(field: &str, p: Vector2<f64>) -> Result<()> {
    if p.x.is_finite() && p.y.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            show(p),
            "a point with finite coordinates",
        ))
    }
}

fn show(p: Vector2<f64>) -> String {
    format!("({}, {})", p.x, p.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sight_line_parallel_to_the_cords_is_an_error_naming_it() {
        let r = Vector2::new(0.118, 0.0);
        let dc = Vector2::new(0.0, 1.0);
        let e = Vector2::new(0.0, 2.0);
        match cords_parameter(r, e, dc) {
            Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "line of sight"),
            other => panic!("expected an error, got {other:?}"),
        }
        let s = cords_parameter(r, Vector2::new(0.05, 0.005), dc).unwrap();
        assert!((s - 0.0118).abs() < 1e-15);
    }
}
