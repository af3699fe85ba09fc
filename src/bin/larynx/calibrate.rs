//! `larynx calibrate`: fits the anatomically uncertain patient fields to the
//! paper's Mooney-Rivlin easy-case points, with bounds and priors declared
//! before fitting, from several starts, and reports the fit, its residuals,
//! the parameter correlations and the spread of the equally good fits.
//!
//! # What is fitted, and to what
//! * **Data** ([`TARGETS`]): the three Mooney-Rivlin easy-case views the
//!   paper reports, read at the peak (11 s) of its load curve: Fig. 19 (35 N,
//!   3e6 dyn/cm², 1.59 cm), Fig. 16 (28 N, 4e6, 0.10 cm) and the 52 N, 4e6
//!   point of §5 (2.0 cm). They lie on one line, view ≈ −2.12 + 0.317 F/E.
//!   These are calibration *inputs*: they never count as agreement.
//! * **Stiffness reading.** The paper's "stiffness" is taken as Young's
//!   modulus E = 6(C10 + C01) (incompressible limit), the reading that its
//!   stiffness references support (rubber 8e6, elastin 6e6 dyn/cm² are
//!   Young's moduli); it is also the softest of the three readings (E,
//!   μ = 2(C10 + C01), C10), so the model's excess stiffness cannot come from
//!   it: it is not fitted.
//! * **Fields** ([`FIELDS`]): the attachment regions (genioglossus and
//!   lateral), the ligament stiffness, the mandible-floor clearance and the
//!   pivot position between the paper's two readings
//!   (`blade.pivot_toward_teeth`, f ∈ [0, 1]: 0 "about the hyoid point",
//!   1 "on the top", under the incisor point in use), each within plausible
//!   bounds and with a Gaussian prior (centre, width) declared here. The
//!   pivot's prior is centred between the readings (0.5) with width 0.5,
//!   because the paper states both readings and prefers neither (issue 10:
//!   "pivot position within the paper's two readings"). The pivot is fitted
//!   with `--pivot between` (the default); `--pivot hyoid` and `--pivot top`
//!   hold f at 0 and fit the other five fields at that reading (the fits
//!   before the sixth field; `top` is the sight-side surface at
//!   `blade.start_deg`, not f = 1). Because f is a patient field, the
//!   difficult case's pivot follows from the fit: the prosthesis moves the
//!   tooth fulcrum, so the pivot moves f × that shift. The attachments are
//!   elastic with a C¹ edge of [`TRANSITION_M`], so that the views are
//!   continuous in the region coordinates. The prosthesis direction has no
//!   effect on the easy case and is not fitted.
//! * **Objective**: Σ ((view − target)/σ)² + Σ ((p − p₀)/s)², σ = 0.05 cm
//!   (the paper's reading of its figures), minimised by Levenberg-Marquardt
//!   (the `levenberg-marquardt` crate) in unbounded coordinates u with
//!   p = lo + (hi − lo)(1 + sin u)/2, Jacobians by central differences
//!   (runs in parallel threads).
//! * **Minimax objective** (`--objective minimax`, [`Objective::Minimax`]):
//!   instead, minimise F(p) = maxᵢ |viewᵢ(p) − targetᵢ| (cm) over the same
//!   bounds, with the priors **off** (they would trade a worse worst point
//!   for plausibility; the bounds alone state what is plausible). It answers
//!   "can the model meet all three points at all within the bounds". Method:
//!   sequential linear programming with a trust region (Madsen's minimax
//!   algorithm, 1975): in the box coordinates s = (p − lo)/(hi − lo) ∈ [0,1]⁵,
//!   with a forward-difference Jacobian J (step [`MINIMAX_H`]), each step
//!   solves the linear program
//!   min t  s.t.  −t ≤ rᵢ + Jᵢ·δ ≤ t,  0 ≤ s + δ ≤ 1,  |δⱼ| ≤ Δ
//!   exactly (its optimum is a vertex: every 6-subset of the 16 constraints
//!   is solved and the feasible one with the least t, then the least |δ|,
//!   kept), accepts s + δ when the actual decrease F(s) − F(s + δ) is more
//!   than 1 % of the predicted F(s) − t, and doubles Δ when it is more than
//!   75 %, halves it below 25 %. Stops when Δ < [`MINIMAX_MIN_RADIUS`], the
//!   predicted decrease is below 1e-4 cm, or after [`MINIMAX_ITERATIONS`]
//!   steps. A field whose Jacobian column is exactly zero (inert, e.g. the
//!   mandible clearance when the tongue never reaches the mandible) is not
//!   moved. The report adds the Jacobian at the best fit, its singular
//!   values and a first-order certificate: the linearised least largest
//!   |residual| within ±[`MINIMAX_RADIUS`] of the fit. No covariance is
//!   reported (three residuals, five fields, no priors). The least-squares
//!   default is unchanged. Result at refinement 1: at either pivot reading
//!   no fit within the bounds meets 0.2 cm (best 0.223 cm, hyoid;
//!   docs/calibration/minimax). With the pivot fitted between them
//!   (`--pivot between`), two of eight starts do: 0.170 cm at
//!   f = 0.108 and 0.132 cm at f = 0.300, the latter now `calibrated`
//!   (docs/calibration/pivot); both were started from the fields of the
//!   earlier diagnostics (`pivot_along_blade`, `pivot_toward_top`, which
//!   stay available with `--pivot hyoid`), and the five generic starts stop
//!   at 0.217 cm or more.
//! * Session 10 (docs/calibration/session10): `--attachment-stiffness K`
//!   holds `tongue.attachment_stiffness_n_per_m` at K within
//!   [`ATTACHMENT_STIFFNESS_RANGE`] (refitted, 0.212 to 0.218 cm at
//!   5e4 to 1e6 N/m); `--fig19-converged TOL` adds Fig. 19's refinement
//!   change as a fourth minimax residual ([`convergence_residual`]). Both
//!   are off by default.
//! * Three points cannot fix five fields: every start that ends within the
//!   data's tolerance (all three views within 0.2 cm) is an equally good fit.
//!   Their spread is reported, and the predictions of other runs (the
//!   difficult case, linear) across that set.
//!
//! # Which mesh
//! Fit with `--refine 2` or finer. The fits put the lateral attachment in a
//! corner of each lateral face one or two elements large at refinement 1
//! (the paper's 280 bricks), where the view is not converged: the
//! refinement-1 fit of `calibrated.json` gives 1.487 cm at refinement 1,
//! 1.981 at 2 and 2.018 at 3 (docs/calibration/mesh-convergence.md).

use crate::error::CliResult;
use laryngoscopy::error::{Error, Result};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use std::fmt::Write as _;
use std::path::Path;

/// A paper point the fit is calibrated to (an input, never agreement).
#[derive(Debug, Clone, Copy)]
pub struct Target {
    /// Where the paper gives it.
    pub source: &'static str,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// Stiffness, dyn/cm².
    pub stiffness_dyn_cm2: f64,
    /// The paper's view at the peak, cm.
    pub view_cm: f64,
}

/// The paper's Mooney-Rivlin easy-case points.
pub const TARGETS: [Target; 3] = [
    Target {
        source: "Fig. 19",
        peak_force_n: 35.0,
        stiffness_dyn_cm2: 3e6,
        view_cm: 1.59,
    },
    Target {
        source: "Fig. 16 (Mooney-Rivlin bar)",
        peak_force_n: 28.0,
        stiffness_dyn_cm2: 4e6,
        view_cm: 0.10,
    },
    Target {
        source: "§5 (52 N, 4e6: 2 cm, beyond the cords)",
        peak_force_n: 52.0,
        stiffness_dyn_cm2: 4e6,
        view_cm: 2.0,
    },
];

/// Standard deviation of a view read from the paper's figures, cm.
pub const SIGMA_VIEW_CM: f64 = 0.05;
/// A fit is "equally good" when every view is within this of its target, cm.
pub const GOOD_FIT_CM: f64 = 0.2;
/// Edge width of the elastic attachment regions, m: two elements of the
/// refinement-1 mesh (0.93 × 0.75 × 1.2 cm bricks), so that the edge is
/// resolved on the mesh the FMU runs by default (with 8 mm, about one
/// element, the view moved by 0.49 cm from refinement 1 to 2;
/// docs/calibration/mesh-convergence.md).
pub const TRANSITION_M: f64 = 0.016;

/// Forward-difference step of the minimax Jacobian, in the box coordinates
/// s ∈ [0, 1] (1 % of a field's range, as the least-squares Jacobian).
pub const MINIMAX_H: f64 = 0.01;
/// Initial trust radius of the minimax steps, in s (10 % of each range).
pub const MINIMAX_RADIUS: f64 = 0.1;
/// The minimax fit stops when the trust radius falls below this, in s
/// (a fortieth of the Jacobian step; rejected steps cost one evaluation).
pub const MINIMAX_MIN_RADIUS: f64 = 2.5e-4;
/// Most minimax steps (Jacobians) per start.
pub const MINIMAX_ITERATIONS: usize = 30;
/// Plausible range of `tongue.attachment_stiffness_n_per_m` for
/// `--attachment-stiffness`, N/m per node at refinement 1 (declared before
/// any fit with it, session 10): from 3e4 N/m, about 15 times the tissue's
/// own nodal stiffness (E h ≈ 3e5 Pa × 7.5 mm ≈ 2e3 N/m), so that an
/// attached node still moves an order of magnitude less than a free one,
/// to 1e6 N/m, where the attachment is effectively rigid (the views change
/// by 0.07 to 0.12 cm from 5e5 to 1e6 N/m at the calibrated fields). Held at one
/// value per fit (the default: `plausible-v1`'s 1e5 N/m, today's patients);
/// log-uniform over the range, no preferred value inside it.
pub const ATTACHMENT_STIFFNESS_RANGE: (f64, f64) = (3e4, 1e6);

/// The residual of the Fig. 19 mesh-convergence constraint of
/// `--fig19-converged TOL` (cm): the change of Fig. 19's view from the
/// fitted refinement to the next finer one, scaled so that a change of
/// ±`tol_cm` weighs as much as a view [`GOOD_FIT_CM`] off its target. A
/// minimax fit then meets both (every view within 0.2 cm and the change
/// within `tol_cm`) exactly when its largest |residual| is ≤ 0.2 cm.
pub fn convergence_residual(coarse_cm: f64, fine_cm: f64, tol_cm: f64) -> f64 {
    (fine_cm - coarse_cm) * GOOD_FIT_CM / tol_cm
}

/// The calibration objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Objective {
    /// Σ ((view − target)/σ)² plus the Gaussian priors, by Levenberg-Marquardt
    /// (the default).
    #[default]
    LeastSquares,
    /// The largest |view − target| within the bounds, priors off, by
    /// sequential linear programming with a trust region.
    Minimax,
}

/// A fitted patient field with its bounds and prior, declared before fitting.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// Patient field name.
    pub name: &'static str,
    /// Lower and upper bounds.
    pub bounds: (f64, f64),
    /// Prior centre and width (Gaussian).
    pub prior: (f64, f64),
    /// Why these bounds and prior.
    pub why: &'static str,
    set: fn(&mut Patient, f64),
    get: fn(&Patient) -> f64,
}

/// The fitted fields (the last, the pivot, only with [`PivotReading::Between`]).
pub const FIELDS: [Field; 6] = [
    Field {
        name: "tongue.genioglossus_from_z_m",
        bounds: (0.024, 0.060),
        prior: (0.040, 0.018),
        why: "the genioglossus arises from the genial tubercles at the lower front of the \
              mandible: the lower 1 to 6 cm of the 6-cm front face (z from 0.6 to 6.6 cm); \
              prior: the lower ~45 %",
        set: |p, v| p.tongue.genioglossus_from_z_m = v,
        get: |p| p.tongue.genioglossus_from_z_m,
    },
    Field {
        name: "tongue.lateral_attachment_to_x_m",
        bounds: (-0.010, 0.040),
        prior: (0.0, 0.025),
        why: "the sides of the tongue are not fixed to bone; the paper's 'lateral parts' \
              allow a region near the front, at most the old 4 cm; prior: none (-1 cm \
              = no lateral attachment) to 2.5 cm",
        set: |p, v| p.tongue.lateral_attachment_to_x_m = v,
        get: |p| p.tongue.lateral_attachment_to_x_m,
    },
    Field {
        name: "tongue.lateral_attachment_from_z_m",
        bounds: (0.034, 0.066),
        prior: (0.050, 0.016),
        why: "only the lower (inferior) part of the sides, the floor of the mouth \
              (mylohyoid, hyoglossus): from 3.4 cm to the base at 6.6 cm",
        set: |p, v| p.tongue.lateral_attachment_from_z_m = v,
        get: |p| p.tongue.lateral_attachment_from_z_m,
    },
    Field {
        name: "ligament.stiffness_n_per_m",
        bounds: (0.0, 1000.0),
        prior: (200.0, 400.0),
        why: "the paper gives no value; 0 to 1000 N/m per side, small against the \
              tongue (E h ~ 3e3 N/m)",
        set: |p, v| p.ligament.stiffness_n_per_m = v,
        get: |p| p.ligament.stiffness_n_per_m,
    },
    Field {
        name: "mandible.clearance_m",
        bounds: (0.005, 0.025),
        prior: (0.015, 0.010),
        why: "space between the tongue base and the mandible's inner surface, 0.5 to 2.5 cm",
        set: |p, v| p.mandible.clearance_m = v,
        get: |p| p.mandible.clearance_m,
    },
    Field {
        name: "blade.pivot_toward_teeth",
        bounds: (0.0, 1.0),
        prior: (0.5, 0.5),
        why: "the paper gives two readings of the blade's fixed point of rotation, 'about \
              the hyoid point' (0: blade.pivot_m) and 'on the top' (1: under the incisor \
              point in use), and no preference between them, so the whole segment is \
              plausible (issue 10); prior: centred between the readings, width half the \
              segment, so each reading lies one width from the centre (a weak prior that \
              favours neither)",
        set: |p, v| p.blade.pivot_toward_teeth = v,
        get: |p| p.blade.pivot_toward_teeth,
    },
];

/// Index of `blade.pivot_toward_teeth` in [`FIELDS`].
pub const PIVOT_FIELD: usize = 5;

/// The paper's two readings of the blade's fixed point of rotation, or a
/// pivot fitted between them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PivotReading {
    /// Fitted between the two readings (the default): the sixth field
    /// `blade.pivot_toward_teeth` f ∈ [0, 1], from the hyoid reading (0)
    /// to the fulcrum under the incisor point in use (1), so that the
    /// prosthesis moves the pivot f × the carried shift in the difficult
    /// case ([`laryngoscopy::model::anatomy::Blade::pivot_toward_teeth`]).
    #[default]
    Between,
    /// "Rotation of the blade about the hyoid point": the pivot of the
    /// base patient, a few mm anterior of the blade tip
    /// (`blade.pivot_toward_teeth` held at 0).
    Hyoid,
    /// "One fixed point of rotation at the top": the blade's proximal end
    /// (its sight-side surface at `blade.start_deg`), where it passes the
    /// upper incisors (`blade.pivot_toward_teeth` held at 0; this is not
    /// its f = 1, which is under the incisor point).
    Top,
}

/// The fields fitted with `pivot` (indices into [`FIELDS`]): all with
/// [`PivotReading::Between`], all but the pivot otherwise (it is then held
/// at 0).
pub fn active_fields(pivot: PivotReading) -> Vec<usize> {
    (0..FIELDS.len())
        .filter(|&i| i != PIVOT_FIELD || pivot == PivotReading::Between)
        .collect()
}

/// The value of a field that is not fitted: the pivot's 0 (the reading).
fn held_value(i: usize) -> f64 {
    if i == PIVOT_FIELD {
        0.0
    } else {
        FIELDS[i].prior.0
    }
}

impl PivotReading {
    /// Sets the pivot of `p` for this reading.
    pub fn apply(self, p: &mut Patient) {
        if self == PivotReading::Top {
            let b = &p.blade;
            p.blade.pivot_m = p.arc_point(b.start_deg, b.radius_m + b.thickness_m);
        }
    }
}

/// The patient with the fitted fields set to `p` (and the elastic attachments).
pub fn patient_with(base: &Patient, p: &[f64]) -> Patient {
    let mut q = base.clone();
    q.tongue.attachment_transition_m = TRANSITION_M;
    // the contact of today's model: faded over an edge band
    q.blade.contact_edge_band_m = Patient::DEFAULT_CONTACT_EDGE_BAND_M;
    for (f, &v) in FIELDS.iter().zip(p) {
        (f.set)(&mut q, v);
    }
    q
}

/// View (cm) and blade angle (deg) at the peak (11 s) of the paper's curve.
pub fn peak_view(
    patient: &Patient,
    material: MaterialKind,
    stiffness_dyn_cm2: f64,
    peak_force_n: f64,
    prosthesis_m: f64,
    refinement: usize,
) -> Result<(f64, f64)> {
    let params = ModelParameters {
        material,
        stiffness_pa: stiffness_dyn_cm2 * 0.1,
        prosthesis_thickness_m: prosthesis_m,
        mesh_refinement: refinement,
        ..ModelParameters::default()
    };
    let curve = paper_curve(peak_force_n, 10)?;
    let mut m = Model::new(patient.clone(), params)?;
    let mut out = None;
    for k in 1..=11 {
        let t = k as f64;
        out = Some(*m.step(t, curve.eval(t))?);
    }
    let o = out.expect("eleven steps");
    Ok((o.view_m * 100.0, o.blade_angle_rad.to_degrees()))
}

/// Runs `jobs` on `threads` scoped threads, results in order.
fn parallel<T: Send, F: Fn(usize) -> T + Sync>(n: usize, threads: usize, f: F) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<T>>> = (0..n).map(|_| Default::default()).collect();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(n.max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= n {
                    break;
                }
                *slots[i].lock().expect("slot") = Some(f(i));
            });
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().expect("slot").expect("filled"))
        .collect()
}

/// The fields and which of them are fitted: `held` gives every field's
/// value, of which the `active` ones are replaced by the fit's.
#[derive(Debug, Clone)]
struct Space {
    active: Vec<usize>,
    held: Vec<f64>,
}

impl Space {
    /// All fields of the unbounded coordinates `u` (one per active field):
    /// p = lo + (hi − lo)(1 + sin u)/2.
    fn to_p(&self, u: &[f64]) -> Vec<f64> {
        let mut p = self.held.clone();
        for (&i, &u) in self.active.iter().zip(u) {
            let f = &FIELDS[i];
            p[i] = f.bounds.0 + (f.bounds.1 - f.bounds.0) * 0.5 * (1.0 + u.sin());
        }
        p
    }

    /// The unbounded coordinates of the active fields of `p` (all fields).
    fn to_u(&self, p: &[f64]) -> Vec<f64> {
        self.active
            .iter()
            .map(|&i| {
                let f = &FIELDS[i];
                let s =
                    (2.0 * (p[i] - f.bounds.0) / (f.bounds.1 - f.bounds.0) - 1.0).clamp(-1.0, 1.0);
                s.asin()
            })
            .collect()
    }

    /// All fields of the box coordinates `s` ∈ [0, 1] (one per active field).
    fn fields_of_s(&self, s: &[f64]) -> Vec<f64> {
        let mut p = self.held.clone();
        for (&i, &v) in self.active.iter().zip(s) {
            let f = &FIELDS[i];
            p[i] = f.bounds.0 + v * (f.bounds.1 - f.bounds.0);
        }
        p
    }

    /// The box coordinates of the active fields of `p`.
    fn to_s(&self, p: &[f64]) -> Vec<f64> {
        self.active
            .iter()
            .map(|&i| {
                let f = &FIELDS[i];
                (p[i] - f.bounds.0) / (f.bounds.1 - f.bounds.0)
            })
            .collect()
    }

    /// `p` with the held fields at their held values.
    fn hold(&self, p: &[f64]) -> Vec<f64> {
        let mut q = self.held.clone();
        for &i in &self.active {
            q[i] = p[i];
        }
        q
    }
}

fn space(pivot: PivotReading) -> Space {
    Space {
        active: active_fields(pivot),
        held: (0..FIELDS.len()).map(held_value).collect(),
    }
}

/// The calibration problem for the LM solver.
struct Fit<'a> {
    base: &'a Patient,
    space: &'a Space,
    refinement: usize,
    threads: usize,
    u: DVector<f64>,
    /// Views (cm) at `u`, or an error.
    views: std::result::Result<Vec<f64>, String>,
    evaluations: usize,
}

impl Fit<'_> {
    fn views_at(&self, p: &[f64]) -> std::result::Result<Vec<f64>, String> {
        let patient = patient_with(self.base, p);
        let r = parallel(TARGETS.len(), self.threads, |i| {
            let t = TARGETS[i];
            peak_view(
                &patient,
                MaterialKind::MooneyRivlin,
                t.stiffness_dyn_cm2,
                t.peak_force_n,
                0.0,
                self.refinement,
            )
            .map(|v| v.0)
        });
        r.into_iter()
            .collect::<Result<Vec<_>>>()
            .map_err(|e| e.to_string())
    }
}

/// Residual vector: the three views, then the priors of the fitted fields.
fn residual_vector(views: &[f64], p: &[f64], active: &[usize]) -> DVector<f64> {
    let mut r = vec![];
    for (v, t) in views.iter().zip(&TARGETS) {
        r.push((v - t.view_cm) / SIGMA_VIEW_CM);
    }
    for &i in active {
        let f = &FIELDS[i];
        r.push((p[i] - f.prior.0) / f.prior.1);
    }
    DVector::from_vec(r)
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Fit<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, u: &DVector<f64>) {
        self.u.copy_from(u);
        let p = self.space.to_p(u.as_slice());
        self.views = self.views_at(&p);
        self.evaluations += 1;
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let p = self.space.to_p(self.u.as_slice());
        self.views
            .as_ref()
            .ok()
            .map(|v| residual_vector(v, &p, &self.space.active))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.space.active.len();
        let h = 0.02; // in u (radians): ~1 % of a field's range
        let points: Vec<Vec<f64>> = (0..2 * n)
            .map(|k| {
                let mut u = self.u.as_slice().to_vec();
                u[k / 2] += if k % 2 == 0 { h } else { -h };
                u
            })
            .collect();
        let fields: Vec<Vec<f64>> = points.iter().map(|u| self.space.to_p(u)).collect();
        // every (point, target) run in parallel
        let views = views_batch(self.base, &fields, self.refinement, self.threads);
        let m = TARGETS.len() + n;
        let mut j = DMatrix::zeros(m, n);
        for c in 0..n {
            let (up, dn) = (views[2 * c].as_ref()?, views[2 * c + 1].as_ref()?);
            let rp = residual_vector(up, &fields[2 * c], &self.space.active);
            let rm = residual_vector(dn, &fields[2 * c + 1], &self.space.active);
            j.set_column(c, &((rp - rm) / (2.0 * h)));
        }
        Some(j)
    }
}

/// The Mooney-Rivlin easy-case view (cm) of one target for the fields
/// `point` at `refinement`; `None` where the run failed.
fn target_view(base: &Patient, point: &[f64], t: Target, refinement: usize) -> Option<f64> {
    peak_view(
        &patient_with(base, point),
        MaterialKind::MooneyRivlin,
        t.stiffness_dyn_cm2,
        t.peak_force_n,
        0.0,
        refinement,
    )
    .map(|v| v.0)
    .ok()
}

/// Views (cm) of the three targets for each of `points` (fields), every
/// (point, target) run in parallel; `None` for a point where a run failed.
fn views_batch(
    base: &Patient,
    points: &[Vec<f64>],
    refinement: usize,
    threads: usize,
) -> Vec<Option<Vec<f64>>> {
    let runs = parallel(points.len() * TARGETS.len(), threads, |i| {
        let (k, t) = (i / TARGETS.len(), TARGETS[i % TARGETS.len()]);
        target_view(base, &points[k], t, refinement)
    });
    runs.chunks(TARGETS.len())
        .map(|c| c.iter().copied().collect::<Option<Vec<f64>>>())
        .collect()
}

/// As [`views_batch`], and with `finer` = Some(r) each point's Fig. 19
/// view at refinement r appended (a fourth entry; the runs of all points
/// and targets in parallel).
fn views_batch_with_finer(
    base: &Patient,
    points: &[Vec<f64>],
    refinement: usize,
    threads: usize,
    finer: Option<usize>,
) -> Vec<Option<Vec<f64>>> {
    let Some(fine) = finer else {
        return views_batch(base, points, refinement, threads);
    };
    let per = TARGETS.len() + 1;
    // the finer runs first: they are the longest
    let runs = parallel(points.len() * per, threads, |i| {
        let (k, j) = if i < points.len() {
            (i, TARGETS.len())
        } else {
            let i = i - points.len();
            (i / TARGETS.len(), i % TARGETS.len())
        };
        let (t, r) = if j == TARGETS.len() {
            (TARGETS[0], fine)
        } else {
            (TARGETS[j], refinement)
        };
        target_view(base, &points[k], t, r)
    });
    (0..points.len())
        .map(|k| {
            let mut v: Vec<f64> = runs[points.len() + k * TARGETS.len()..]
                .iter()
                .take(TARGETS.len())
                .copied()
                .collect::<Option<Vec<f64>>>()?;
            v.push(runs[k]?);
            Some(v)
        })
        .collect()
}

/// The linear program of one minimax step: the δ within `lo ≤ δ ≤ hi` and
/// the t that minimise t subject to −t ≤ rᵢ + Jᵢ·δ ≤ t (J is m × n).
///
/// Exact by vertex enumeration: the feasible set is a pointed polyhedron
/// in (δ, t) ∈ ℝⁿ⁺¹ (δ is boxed, t ≥ 0), so a minimum lies at a vertex,
/// where n + 1 of the 2m + 2n constraints are active. Every (n + 1)-subset
/// is solved (C(16, 6) = 8008 6 × 6 systems for m = 3, n = 5: microseconds
/// against one model run); of the feasible solutions the least t, then the
/// least |δ|, is returned. `None` only if no subset gives a feasible vertex
/// (lo > hi somewhere).
pub fn minimax_lp(r: &[f64], j: &DMatrix<f64>, lo: &[f64], hi: &[f64]) -> Option<(Vec<f64>, f64)> {
    let (m, n) = (r.len(), lo.len());
    assert_eq!((j.nrows(), j.ncols(), hi.len()), (m, n, n), "dimensions");
    // rows a·x ≤ b, x = (δ, t)
    let mut a: Vec<Vec<f64>> = vec![];
    let mut b: Vec<f64> = vec![];
    for i in 0..m {
        for sign in [1.0, -1.0] {
            let mut row: Vec<f64> = (0..n).map(|c| sign * j[(i, c)]).collect();
            row.push(-1.0);
            a.push(row);
            b.push(-sign * r[i]);
        }
    }
    for c in 0..n {
        let mut up = vec![0.0; n + 1];
        up[c] = 1.0;
        a.push(up);
        b.push(hi[c]);
        let mut down = vec![0.0; n + 1];
        down[c] = -1.0;
        a.push(down);
        b.push(-lo[c]);
    }
    let k = n + 1;
    let mc = a.len();
    let scale = 1.0 + r.iter().fold(0.0_f64, |x, v| x.max(v.abs()));
    let tol = 1e-9 * scale;
    let mut best: Option<(Vec<f64>, f64, f64)> = None;
    let mut idx: Vec<usize> = (0..k).collect();
    loop {
        let mat = DMatrix::from_fn(k, k, |row, col| a[idx[row]][col]);
        let rhs = DVector::from_fn(k, |row, _| b[idx[row]]);
        if let Some(x) = mat.lu().solve(&rhs) {
            let feasible = x.iter().all(|v| v.is_finite())
                && (0..mc).all(|q| {
                    let lhs: f64 = a[q].iter().zip(x.iter()).map(|(u, v)| u * v).sum();
                    lhs <= b[q] + tol
                });
            if feasible {
                let t = x[n];
                let d2: f64 = x.iter().take(n).map(|v| v * v).sum();
                let better = match &best {
                    None => true,
                    Some((_, bt, bd)) => t < bt - tol || (t <= bt + tol && d2 < *bd),
                };
                if better {
                    best = Some((x.iter().take(n).copied().collect(), t, d2));
                }
            }
        }
        // next k-subset of 0..mc in lexicographic order
        let mut p = k;
        while p > 0 && idx[p - 1] == mc - k + p - 1 {
            p -= 1;
        }
        if p == 0 {
            break;
        }
        idx[p - 1] += 1;
        for q in p..k {
            idx[q] = idx[q - 1] + 1;
        }
    }
    best.map(|(d, t, _)| (d, t.max(0.0)))
}

/// The outcome of [`minimax`].
#[derive(Debug, Clone)]
pub struct MinimaxOutcome {
    /// The final point, box coordinates s ∈ [0, 1]ⁿ.
    pub s: Vec<f64>,
    /// Its residuals.
    pub r: Vec<f64>,
    /// Its largest |residual|.
    pub max_abs: f64,
    /// Points evaluated (each one evaluation of every residual).
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: String,
    /// ∂rᵢ/∂sⱼ at the final point (forward differences).
    pub jacobian: DMatrix<f64>,
    /// The linearised model's least largest |r| within ±[`MINIMAX_RADIUS`]
    /// of the final point (the first-order certificate: near `max_abs` at a
    /// local minimax).
    pub linearised_best: f64,
    /// The fields that linearised step puts on a bound (the binding bounds).
    pub linearised_on_bound: Vec<usize>,
}

fn max_abs(r: &[f64]) -> f64 {
    r.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
}

/// Minimises maxᵢ |rᵢ(s)| over the box s ∈ [0, 1]ⁿ by sequential linear
/// programming with a trust region (see the module documentation).
/// `eval` evaluates the residuals at a batch of points (`None` where the
/// model fails); `log` is told every step (iteration, s, r, trust radius).
pub fn minimax<E, L>(
    s0: &[f64],
    mut eval: E,
    mut log: L,
) -> std::result::Result<MinimaxOutcome, String>
where
    E: FnMut(&[Vec<f64>]) -> Vec<Option<Vec<f64>>>,
    L: FnMut(usize, &[f64], &[f64], f64),
{
    let n = s0.len();
    let mut s: Vec<f64> = s0.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let mut r = eval(std::slice::from_ref(&s))
        .pop()
        .flatten()
        .ok_or("the model fails at the start")?;
    let mut evaluations = 1;
    let mut f = max_abs(&r);
    let mut radius = MINIMAX_RADIUS;
    let mut jac = forward_jacobian(&mut eval, &s, &r);
    evaluations += n;
    let mut need_jacobian = false;
    let mut termination = format!("{MINIMAX_ITERATIONS} steps");
    log(0, &s, &r, radius);
    for it in 1..=MINIMAX_ITERATIONS {
        if need_jacobian {
            jac = forward_jacobian(&mut eval, &s, &r);
            evaluations += n;
            need_jacobian = false;
        }
        let (lo, hi) = step_box(&s, radius, &jac);
        let (delta, t) = minimax_lp(&r, &jac, &lo, &hi).ok_or("no feasible step")?;
        let predicted = f - t;
        if predicted < 1e-4 {
            termination = format!("predicted decrease {predicted:.1e} < 1e-4 after {it} steps");
            break;
        }
        let trial: Vec<f64> = s
            .iter()
            .zip(&delta)
            .map(|(a, d)| (a + d).clamp(0.0, 1.0))
            .collect();
        let rt = eval(std::slice::from_ref(&trial)).pop().flatten();
        evaluations += 1;
        let rho = match &rt {
            Some(rt) => (f - max_abs(rt)) / predicted,
            None => f64::NEG_INFINITY,
        };
        if rho > 0.01 {
            s = trial;
            r = rt.expect("accepted runs");
            f = max_abs(&r);
            need_jacobian = true;
        }
        if rho >= 0.75 {
            radius = (2.0 * radius).min(0.5);
        } else if rho < 0.25 {
            radius /= 2.0;
        }
        log(it, &s, &r, radius);
        if radius < MINIMAX_MIN_RADIUS {
            termination =
                format!("trust radius {radius:.1e} < {MINIMAX_MIN_RADIUS} after {it} steps");
            break;
        }
    }
    if need_jacobian {
        jac = forward_jacobian(&mut eval, &s, &r);
        evaluations += n;
    }
    // the first-order certificate: the linearised model's best within
    // ±MINIMAX_RADIUS, and the fields it pushes onto a bound
    let (lo, hi) = step_box(&s, MINIMAX_RADIUS, &jac);
    let (delta, t) = minimax_lp(&r, &jac, &lo, &hi).ok_or("no feasible step")?;
    let on_bound: Vec<usize> = (0..n)
        .filter(|&c| (s[c] + delta[c] <= 1e-9) || (s[c] + delta[c] >= 1.0 - 1e-9))
        .collect();
    Ok(MinimaxOutcome {
        s,
        r,
        max_abs: f,
        evaluations,
        termination,
        jacobian: jac,
        linearised_best: t,
        linearised_on_bound: on_bound,
    })
}

/// The step box of [`minimax`]: |δⱼ| ≤ radius and 0 ≤ s + δ ≤ 1, and
/// δⱼ = 0 for an inert field (a Jacobian column of exact zeros, e.g. the
/// mandible clearance when the tongue never reaches the mandible): the
/// linear program cannot tell where to put it, and its vertices would
/// otherwise move it to an edge of the box.
fn step_box(s: &[f64], radius: f64, jac: &DMatrix<f64>) -> (Vec<f64>, Vec<f64>) {
    let inert = |c: usize| jac.column(c).iter().all(|v| *v == 0.0);
    (
        s.iter()
            .enumerate()
            .map(|(c, v)| if inert(c) { 0.0 } else { (-radius).max(-v) })
            .collect(),
        s.iter()
            .enumerate()
            .map(|(c, v)| if inert(c) { 0.0 } else { radius.min(1.0 - v) })
            .collect(),
    )
}

/// Forward-difference Jacobian of the residuals `r` at `s` (step
/// [`MINIMAX_H`], inwards at an upper bound); a column whose run fails is
/// left zero (that field is then not moved).
fn forward_jacobian<E>(eval: &mut E, s: &[f64], r: &[f64]) -> DMatrix<f64>
where
    E: FnMut(&[Vec<f64>]) -> Vec<Option<Vec<f64>>>,
{
    let n = s.len();
    let steps: Vec<f64> = s
        .iter()
        .map(|&v| {
            if v + MINIMAX_H <= 1.0 {
                MINIMAX_H
            } else {
                -MINIMAX_H
            }
        })
        .collect();
    let points: Vec<Vec<f64>> = (0..n)
        .map(|c| {
            let mut q = s.to_vec();
            q[c] += steps[c];
            q
        })
        .collect();
    let mut jac = DMatrix::zeros(r.len(), n);
    for (c, rc) in eval(&points).into_iter().enumerate() {
        if let Some(rc) = rc {
            let col =
                DVector::from_iterator(r.len(), rc.iter().zip(r).map(|(a, b)| (a - b) / steps[c]));
            jac.set_column(c, &col);
        }
    }
    jac
}

/// Minimax fit from one start (priors off) over the fields `active` of
/// [`FIELDS`] (the others at their values in `from`): the [`FitResult`]'s
/// `objective` is the largest |view − target| in cm; no covariance is
/// reported (three residuals, five or six fields, no priors: JᵀJ is
/// singular).
pub fn minimax_from(
    base: &Patient,
    start: usize,
    from: &[f64],
    active: &[usize],
    refinement: usize,
    threads: usize,
    fig19_converged_cm: Option<f64>,
) -> FitResult {
    let finer = fig19_converged_cm.map(|_| refinement + 1);
    let sp = Space {
        active: active.to_vec(),
        held: from.to_vec(),
    };
    let to_s = |p: &[f64]| sp.to_s(p);
    let from_s = |s: &[f64]| sp.fields_of_s(s);
    let eval = |points: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
        let ps: Vec<Vec<f64>> = points.iter().map(|s| from_s(s)).collect();
        views_batch_with_finer(base, &ps, refinement, threads, finer)
            .into_iter()
            .map(|v| {
                v.map(|v| {
                    let mut r: Vec<f64> =
                        v.iter().zip(&TARGETS).map(|(v, t)| v - t.view_cm).collect();
                    if let (Some(tol), Some(fine)) = (fig19_converged_cm, v.get(TARGETS.len())) {
                        r.push(convergence_residual(v[0], *fine, tol));
                    }
                    r
                })
            })
            .collect()
    };
    let log = |it: usize, s: &[f64], r: &[f64], radius: f64| {
        eprintln!(
            "start {start} minimax step {it}: fields {:?}, residuals {:?} cm, max {:.3}, radius {radius:.3}",
            from_s(s)
                .iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>(),
            r.iter().map(|v| format!("{v:+.3}")).collect::<Vec<_>>(),
            max_abs(r)
        );
    };
    match minimax(&to_s(from), eval, log) {
        Ok(o) => {
            let views: Vec<f64> =
                o.r.iter()
                    .zip(&TARGETS)
                    .map(|(r, t)| r + t.view_cm)
                    .collect();
            let chi2 =
                o.r.iter()
                    .take(TARGETS.len())
                    .map(|r| (r / SIGMA_VIEW_CM).powi(2))
                    .sum();
            // the finer Fig. 19 view and its change, back from the residual
            let fig19_finer = fig19_converged_cm.and_then(|tol| {
                o.r.get(TARGETS.len()).map(|c| {
                    let d = c * tol / GOOD_FIT_CM;
                    (views[0] + d, d)
                })
            });
            FitResult {
                start,
                from: from.to_vec(),
                fields: from_s(&o.s),
                views,
                objective: o.max_abs,
                chi2,
                evaluations: o.evaluations,
                termination: o.termination,
                correlation: None,
                std: None,
                active: active.to_vec(),
                minimax: Some((o.jacobian, o.linearised_best, o.linearised_on_bound)),
                fig19_finer,
            }
        }
        Err(e) => FitResult {
            start,
            from: from.to_vec(),
            fields: from.to_vec(),
            views: vec![f64::NAN; TARGETS.len()],
            objective: f64::NAN,
            chi2: f64::NAN,
            evaluations: 1,
            termination: e,
            correlation: None,
            std: None,
            active: active.to_vec(),
            minimax: None,
            fig19_finer: None,
        },
    }
}

/// One start's result.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// Start index.
    pub start: usize,
    /// Starting fields.
    pub from: Vec<f64>,
    /// Fitted fields.
    pub fields: Vec<f64>,
    /// Views at the fit, cm.
    pub views: Vec<f64>,
    /// Objective (sum of squared residuals, data and priors).
    pub objective: f64,
    /// Data part of the objective (χ² of the three views).
    pub chi2: f64,
    /// Model evaluations (each three runs, plus the Jacobians' 30).
    pub evaluations: usize,
    /// LM's termination.
    pub termination: String,
    /// Correlation matrix of the fitted fields (from (JᵀJ)⁻¹ at the fit),
    /// if regular, in the order of `active`.
    pub correlation: Option<DMatrix<f64>>,
    /// Standard deviations of the fitted fields from (JᵀJ)⁻¹ (in field
    /// units), in the order of `active`.
    pub std: Option<Vec<f64>>,
    /// The fitted fields (indices into [`FIELDS`]); the others were held.
    pub active: Vec<usize>,
    /// Minimax only: ∂(view − target)/∂sⱼ at the fit (cm per whole bound
    /// range; columns in the order of `active`), the linearised best within
    /// ±[`MINIMAX_RADIUS`] and the fields (positions in `active`) that step
    /// puts on a bound.
    pub minimax: Option<(DMatrix<f64>, f64, Vec<usize>)>,
    /// With `--fig19-converged`: Fig. 19's view at the next finer
    /// refinement and its change from the fitted one, cm (the Jacobian of
    /// `minimax` then has a fourth row, the constraint's residual).
    pub fig19_finer: Option<(f64, f64)>,
}

impl FitResult {
    /// Every view within [`GOOD_FIT_CM`] of its target.
    pub fn good(&self) -> bool {
        self.views
            .iter()
            .zip(&TARGETS)
            .all(|(v, t)| (v - t.view_cm).abs() <= GOOD_FIT_CM)
    }
}

/// Starting points: the prior centres, then a deterministic spread over the
/// bounds: a Halton sequence in bases 2, 3, 5, 7, 11 for the first five
/// fields, and for the pivot the golden-ratio sequence frac(k/φ) (0.62,
/// 0.24, 0.85, 0.47, ...), which spreads its first few starts over the
/// whole segment between the readings (base 13 would put starts 1 to 6
/// below the middle).
pub fn starts(n: usize) -> Vec<Vec<f64>> {
    let halton = |mut i: usize, b: usize| {
        let (mut f, mut r) = (1.0, 0.0);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    (0..n)
        .map(|k| {
            FIELDS
                .iter()
                .enumerate()
                .map(|(d, f)| {
                    if k == 0 {
                        f.prior.0
                    } else {
                        let u = if d == PIVOT_FIELD {
                            (k as f64 * 0.618_033_988_749_894_9).fract()
                        } else {
                            halton(k, [2, 3, 5, 7, 11][d])
                        };
                        let s = 0.1 + 0.8 * u;
                        f.bounds.0 + s * (f.bounds.1 - f.bounds.0)
                    }
                })
                .collect()
        })
        .collect()
}

/// `from` with each `active` field that lies on (or beyond) a bound moved
/// 1 % of its range inside (the start of a least-squares fit).
fn off_the_bounds(from: &[f64], active: &[usize]) -> Vec<f64> {
    let mut inside = from.to_vec();
    for &i in active {
        let (lo, hi) = FIELDS[i].bounds;
        let w = 0.01 * (hi - lo);
        if inside[i] <= lo {
            inside[i] = lo + w;
        } else if inside[i] >= hi {
            inside[i] = hi - w;
        }
    }
    inside
}

/// Fits from one start by least squares over the fields `active` of
/// [`FIELDS`] (the others at their values in `from`). A fitted field that
/// starts exactly on a bound starts 1 % of its range inside instead: the
/// sine map's derivative vanishes on the bound, so Levenberg-Marquardt
/// could never move it off.
pub fn fit_from(
    base: &Patient,
    start: usize,
    from: &[f64],
    active: &[usize],
    refinement: usize,
    threads: usize,
) -> FitResult {
    let sp = Space {
        active: active.to_vec(),
        held: from.to_vec(),
    };
    let u0 = DVector::from_vec(sp.to_u(&off_the_bounds(from, active)));
    let mut problem = Fit {
        base,
        space: &sp,
        refinement,
        threads,
        u: u0.clone(),
        views: Err("not evaluated".into()),
        evaluations: 0,
    };
    problem.set_params(&u0);
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(12)
        .with_ftol(1e-6)
        .with_xtol(1e-6)
        .minimize(problem);
    let p = sp.to_p(problem.u.as_slice());
    let views = problem.views.clone().unwrap_or_else(|_| vec![f64::NAN; 3]);
    let chi2 = views
        .iter()
        .zip(&TARGETS)
        .map(|(v, t)| ((v - t.view_cm) / SIGMA_VIEW_CM).powi(2))
        .sum();
    let objective = problem
        .residuals()
        .map(|r| r.norm_squared())
        .unwrap_or(f64::NAN);
    // covariance in field units: J_p = J_u / (dp/du)
    let (correlation, std) = match problem.jacobian() {
        Some(ju) => {
            let mut jp = ju.clone();
            for (c, (&i, &u)) in active.iter().zip(problem.u.iter()).enumerate() {
                let f = &FIELDS[i];
                let dpdu = (f.bounds.1 - f.bounds.0) * 0.5 * u.cos();
                if dpdu.abs() > 1e-12 {
                    let col = jp.column(c) / dpdu;
                    jp.set_column(c, &col);
                }
            }
            match (jp.transpose() * &jp).try_inverse() {
                Some(cov) => {
                    let sd: Vec<f64> = (0..cov.nrows())
                        .map(|i| cov[(i, i)].max(0.0).sqrt())
                        .collect();
                    let corr = DMatrix::from_fn(cov.nrows(), cov.ncols(), |i, j| {
                        cov[(i, j)] / (sd[i] * sd[j]).max(1e-300)
                    });
                    (Some(corr), Some(sd))
                }
                None => (None, None),
            }
        }
        None => (None, None),
    };
    FitResult {
        start,
        from: from.to_vec(),
        fields: p,
        views,
        objective,
        chi2,
        evaluations: problem.evaluations,
        termination: format!("{:?}", report.termination),
        correlation,
        std,
        active: active.to_vec(),
        minimax: None,
        fig19_finer: None,
    }
}

/// Predictions of runs that are not calibration inputs, for one fit.
pub const PREDICTIONS: [(&str, MaterialKind, f64, f64, f64); 4] = [
    (
        "difficult, Mooney-Rivlin, 52 N, 4.5e6",
        MaterialKind::MooneyRivlin,
        4.5e6,
        52.0,
        0.015,
    ),
    (
        "easy, Mooney-Rivlin, 35 N, 4.5e6",
        MaterialKind::MooneyRivlin,
        4.5e6,
        35.0,
        0.0,
    ),
    (
        "easy, linear, 35 N, 6.5e6",
        MaterialKind::Linear,
        6.5e6,
        35.0,
        0.0,
    ),
    (
        "difficult, linear, 52 N, 6.5e6",
        MaterialKind::Linear,
        6.5e6,
        52.0,
        0.015,
    ),
];

/// `larynx calibrate` settings.
#[derive(Debug, Clone)]
pub struct CalibrateSettings {
    /// Number of starts.
    pub starts: usize,
    /// Mesh refinement.
    pub refinement: usize,
    /// Threads.
    pub threads: usize,
    /// The pivot reading.
    pub pivot: PivotReading,
    /// A patient whose fitted fields replace the first start (the prior
    /// centres), e.g. an earlier fit to refit on a finer mesh.
    pub start_from: Option<Patient>,
    /// The objective (least squares with priors, or minimax).
    pub objective: Objective,
    /// Fraction f ∈ [0, 1] of the way from the hyoid reading's pivot to the
    /// top reading's, on the straight segment between them (0: the reading
    /// of `pivot` unchanged). A diagnostic of "pivot position within the
    /// paper's two readings"; only with `pivot` = hyoid.
    pub pivot_toward_top: f64,
    /// Fraction f ∈ [0, 1] of the way from the hyoid reading's pivot to the
    /// top reading's along the blade: angle and radius about the blade's arc
    /// centre (the dorsum centre) interpolated linearly, so the pivot stays
    /// on the blade's sight-side surface (the chord of `pivot_toward_top`
    /// runs inside the tongue). A diagnostic; only with `pivot` = hyoid.
    pub pivot_along_blade: f64,
    /// `tongue.attachment_stiffness_n_per_m` of the base patient, held during
    /// the fit, N/m, within [`ATTACHMENT_STIFFNESS_RANGE`] (`None`: the
    /// base's, `plausible-v1`'s 1e5 N/m, today's behaviour). A start patient
    /// (`start_from`) gives only the fitted fields, not this one.
    pub attachment_stiffness_n_per_m: Option<f64>,
    /// `blade.contact_face_points` of the base patient, held during the fit
    /// (`None`: the base's 0, contact at the nodes). A start patient
    /// (`start_from`) gives only the fitted fields, not this one.
    pub contact_face_points: Option<usize>,
    /// Minimax only: also hold Fig. 19's view converged, the change of its
    /// view from the fitted refinement r to r + 1 at most this, cm, as a
    /// fourth residual ([`convergence_residual`]; `None`: off, today's
    /// behaviour).
    pub fig19_converged_cm: Option<f64>,
}

/// The base patient of the fits: `plausible-v1` with the pivot of `s`
/// ([`place_pivot`]) and the held attachment stiffness of `s`.
pub fn base_patient(s: &CalibrateSettings) -> CliResult<Patient> {
    let mut base = Patient::builtin("plausible-v1").expect("built-in patient");
    place_pivot(&mut base, s)?;
    if let Some(k) = s.attachment_stiffness_n_per_m {
        let (lo, hi) = ATTACHMENT_STIFFNESS_RANGE;
        if !(lo..=hi).contains(&k) {
            return Err(Error::invalid(
                "--attachment-stiffness",
                k,
                "N/m per node at refinement 1 in [3e4, 1e6] (ATTACHMENT_STIFFNESS_RANGE)",
            )
            .into());
        }
        base.tongue.attachment_stiffness_n_per_m = k;
    }
    if let Some(q) = s.contact_face_points {
        base.blade.contact_face_points = q;
        base.validate()?;
    }
    if let Some(tol) = s.fig19_converged_cm {
        if s.objective != Objective::Minimax || !(tol > 0.0 && tol <= 1.0) {
            return Err(Error::invalid(
                "--fig19-converged",
                tol,
                "a change in (0, 1] cm, with --objective minimax",
            )
            .into());
        }
        if s.refinement >= 3 {
            return Err(Error::invalid(
                "--fig19-converged",
                tol,
                "a fit at --refine 1 or 2 (the check runs one refinement finer)",
            )
            .into());
        }
    }
    Ok(base)
}

/// Places the pivot of `base` for `s`: the reading `s.pivot`, then the
/// diagnostic moves `s.pivot_toward_top` (chord) or `s.pivot_along_blade`
/// (on the blade's surface) from the hyoid reading towards the top one.
pub fn place_pivot(base: &mut Patient, s: &CalibrateSettings) -> CliResult<()> {
    s.pivot.apply(base);
    if s.pivot_toward_top != 0.0 {
        if s.pivot != PivotReading::Hyoid || !(0.0..=1.0).contains(&s.pivot_toward_top) {
            return Err(Error::invalid(
                "--pivot-toward-top",
                s.pivot_toward_top,
                "a fraction in [0, 1], with --pivot hyoid",
            )
            .into());
        }
        let mut top = base.clone();
        PivotReading::Top.apply(&mut top);
        let (h, t) = (base.blade.pivot_m, top.blade.pivot_m);
        let f = s.pivot_toward_top;
        base.blade.pivot_m = [h[0] + f * (t[0] - h[0]), h[1] + f * (t[1] - h[1])];
    }
    if s.pivot_along_blade != 0.0 {
        if s.pivot != PivotReading::Hyoid
            || s.pivot_toward_top != 0.0
            || !(0.0..=1.0).contains(&s.pivot_along_blade)
        {
            return Err(Error::invalid(
                "--pivot-along-blade",
                s.pivot_along_blade,
                "a fraction in [0, 1], with --pivot hyoid and no --pivot-toward-top",
            )
            .into());
        }
        // polar coordinates about the arc centre, as Patient::arc_point:
        // p = c + r (sin a, −cos a)
        let c = base.tongue.dorsum_centre_m;
        let h = base.blade.pivot_m;
        let (rh, ah) = (
            (h[0] - c[0]).hypot(h[1] - c[1]),
            (h[0] - c[0]).atan2(c[1] - h[1]).to_degrees(),
        );
        let (rt, at) = (
            base.blade.radius_m + base.blade.thickness_m,
            base.blade.start_deg,
        );
        let f = s.pivot_along_blade;
        base.blade.pivot_m = base.arc_point(ah + f * (at - ah), rh + f * (rt - rh));
    }
    Ok(())
}

/// Runs the calibration; writes fits.csv, calibration.md and
/// patient-calibrated.json into `out` (only after everything has run).
pub fn calibrate(out: &Path, s: &CalibrateSettings) -> CliResult<Vec<FitResult>> {
    if s.starts == 0 {
        return Err(Error::invalid("--starts", 0, "an integer ≥ 1").into());
    }
    let base = base_patient(s)?;
    let t0 = std::time::Instant::now();
    let mut fits = vec![];
    let sp = space(s.pivot);
    let mut from_points: Vec<Vec<f64>> = starts(s.starts).iter().map(|p| sp.hold(p)).collect();
    if let Some(p) = &s.start_from {
        let v: Vec<f64> = FIELDS
            .iter()
            .map(|f| (f.get)(p).clamp(f.bounds.0, f.bounds.1))
            .collect();
        from_points[0] = sp.hold(&v);
    }
    for (k, from) in from_points.iter().enumerate() {
        let f = match s.objective {
            Objective::LeastSquares => {
                fit_from(&base, k, from, &sp.active, s.refinement, s.threads)
            }
            Objective::Minimax => minimax_from(
                &base,
                k,
                from,
                &sp.active,
                s.refinement,
                s.threads,
                s.fig19_converged_cm,
            ),
        };
        eprintln!(
            "start {k}: views {:?} cm, chi2 {:.3}, objective {:.3}, {} evaluations, {}",
            f.views
                .iter()
                .map(|v| (v * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>(),
            f.chi2,
            f.objective,
            f.evaluations,
            f.termination
        );
        fits.push(f);
    }
    let wall = t0.elapsed().as_secs_f64();
    let best = fits
        .iter()
        .filter(|f| f.objective.is_finite())
        .min_by(|a, b| a.objective.total_cmp(&b.objective))
        .ok_or_else(|| Error::invalid("calibration", "every start failed", "a start that runs"))?
        .clone();
    let good: Vec<&FitResult> = fits.iter().filter(|f| f.good()).collect();
    // predictions across the equally good fits (or the best if none is good)
    let set: Vec<&FitResult> = if good.is_empty() {
        vec![&best]
    } else {
        good.clone()
    };
    let preds: Vec<Vec<Option<(f64, f64)>>> = set
        .iter()
        .map(|f| {
            let patient = patient_with(&base, &f.fields);
            parallel(PREDICTIONS.len(), s.threads, |i| {
                let (_, m, e, fp, pr) = PREDICTIONS[i];
                peak_view(&patient, m, e, fp, pr, s.refinement).ok()
            })
        })
        .collect();
    let md = report(&fits, &best, &set, &preds, s, wall);
    let mut csv = String::from("start,");
    for f in FIELDS {
        let _ = write!(csv, "from_{},", f.name);
    }
    for f in FIELDS {
        let _ = write!(csv, "{},", f.name);
    }
    csv.push_str(
        "view_fig19_cm,view_fig16_cm,view_52n_cm,chi2,objective,good,evaluations,termination\n",
    );
    for f in &fits {
        let _ = write!(csv, "{},", f.start);
        for v in f.from.iter().chain(&f.fields).chain(&f.views) {
            let _ = write!(csv, "{v},");
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            f.chi2,
            f.objective,
            f.good(),
            f.evaluations,
            f.termination
        );
    }
    let mut patient = patient_with(&base, &best.fields);
    patient.name = match s.objective {
        Objective::LeastSquares => format!(
            "calibrated (larynx calibrate, refinement {}, pivot {:?}): plausible-v1 with elastic attachments fitted to the paper's Mooney-Rivlin easy points",
            s.refinement, s.pivot
        ),
        Objective::Minimax => format!(
            "minimax fit (larynx calibrate --objective minimax, start {}, refinement {}, pivot {:?}, {} of the way to the top reading on the chord, {} along the blade): plausible-v1 with elastic attachments, the largest |view - paper| over the Mooney-Rivlin easy points {:.3} cm",
            best.start, s.refinement, s.pivot, s.pivot_toward_top, s.pivot_along_blade, best.objective
        ),
    };
    std::fs::create_dir_all(out).map_err(|e| Error::Io {
        path: out.to_path_buf(),
        source: e,
    })?;
    for (name, text) in [
        ("fits.csv", csv),
        ("calibration.md", md),
        (
            "patient-calibrated.json",
            serde_json::to_string_pretty(&patient).expect("serialisable"),
        ),
    ] {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| Error::Io { path, source: e })?;
    }
    println!("wrote {}", out.display());
    Ok(fits)
}

fn report(
    fits: &[FitResult],
    best: &FitResult,
    set: &[&FitResult],
    preds: &[Vec<Option<(f64, f64)>>],
    s: &CalibrateSettings,
    wall: f64,
) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# Calibration (larynx calibrate, refinement {})\n",
        s.refinement
    );
    let _ = writeln!(
        m,
        "Command: `larynx calibrate --starts {} --refine {} --pivot {}{}{}{}{}{}{} --out DIR` ({:.0} s on {} threads).\n",
        s.starts,
        s.refinement,
        format!("{:?}", s.pivot).to_lowercase(),
        if s.pivot_toward_top != 0.0 {
            format!(" --pivot-toward-top {}", s.pivot_toward_top)
        } else if s.pivot_along_blade != 0.0 {
            format!(" --pivot-along-blade {}", s.pivot_along_blade)
        } else {
            String::new()
        },
        if s.objective == Objective::Minimax {
            " --objective minimax"
        } else {
            ""
        },
        s.attachment_stiffness_n_per_m
            .map(|k| format!(" --attachment-stiffness {k:e}"))
            .unwrap_or_default(),
        s.contact_face_points
            .map(|q| format!(" --contact-face-points {q}"))
            .unwrap_or_default(),
        s.fig19_converged_cm
            .map(|t| format!(" --fig19-converged {t}"))
            .unwrap_or_default(),
        if s.start_from.is_some() {
            " --start-from PATIENT (its fields are start 0)"
        } else {
            ""
        },
        wall,
        s.threads
    );
    match s.objective {
        Objective::LeastSquares => m.push_str(
            "Inputs (never agreement): the paper's Mooney-Rivlin easy-case views at the peak of \
             its load curve. Stiffness = Young's modulus E = 6(C10 + C01) (see the module \
             documentation of src/bin/larynx/calibrate.rs). Objective: sum of ((view - \
             target)/0.05 cm)^2 plus the Gaussian priors below; Levenberg-Marquardt from every \
             start, bounds by a sine map, central-difference Jacobians.",
        ),
        Objective::Minimax => m.push_str(
            "Inputs (never agreement): the paper's Mooney-Rivlin easy-case views at the peak of \
             its load curve. Stiffness = Young's modulus E = 6(C10 + C01) (see the module \
             documentation of src/bin/larynx/calibrate.rs). Objective (minimax): the largest \
             |view - target| in cm, within the bounds below, priors off (listed for reference \
             only); sequential linear programming with a trust region from every start, \
             forward-difference Jacobians (1 % of each range). The 'objective' column is that \
             largest |residual| in cm.",
        ),
    }
    let _ = writeln!(
        m,
        " Attachments elastic with a {:.0} mm edge, {:e} N/m per node at refinement 1{}.\n",
        TRANSITION_M * 1e3,
        s.attachment_stiffness_n_per_m
            .unwrap_or_else(|| Patient::builtin("plausible-v1")
                .expect("built-in")
                .tongue
                .attachment_stiffness_n_per_m),
        if s.attachment_stiffness_n_per_m.is_some() {
            " (held, --attachment-stiffness)"
        } else {
            " (plausible-v1's)"
        }
    );
    if let Some(tol) = s.fig19_converged_cm {
        let _ = writeln!(
            m,
            "Constraint (--fig19-converged {tol}): a fourth minimax residual, the change of \
             Fig. 19's view from refinement {} to {} times {:.3} (0.2 cm / {tol} cm), so that \
             an objective ≤ 0.2 cm means every view within 0.2 cm and that change within \
             {tol} cm.\n",
            s.refinement,
            s.refinement + 1,
            GOOD_FIT_CM / tol
        );
    }
    m.push_str("| field | bounds | prior (centre, width) | why |\n|---|---|---|---|\n");
    let active = active_fields(s.pivot);
    for (i, f) in FIELDS.iter().enumerate() {
        let held = if active.contains(&i) {
            String::new()
        } else {
            format!(
                " (not fitted with --pivot {:?}: held at {})",
                s.pivot,
                held_value(i)
            )
        };
        let _ = writeln!(
            m,
            "| `{}`{held} | {} to {} | {}, {} | {} |",
            f.name, f.bounds.0, f.bounds.1, f.prior.0, f.prior.1, f.why
        );
    }
    m.push_str("\n## Fits\n\n| start | ");
    for f in FIELDS {
        let _ = write!(m, "`{}` | ", f.name);
    }
    m.push_str("Fig. 19 (1.59) | Fig. 16 MR (0.10) | 52 N, 4e6 (2.0) | χ² | objective | within 0.2 cm |\n|");
    for _ in 0..FIELDS.len() + 7 {
        m.push_str("---|");
    }
    m.push('\n');
    for f in fits {
        let _ = write!(m, "| {} | ", f.start);
        for v in &f.fields {
            let _ = write!(m, "{v:.4} | ");
        }
        for v in &f.views {
            let _ = write!(m, "{v:.3} | ");
        }
        let _ = writeln!(
            m,
            "{:.2} | {:.2} | {} |",
            f.chi2,
            f.objective,
            if f.good() { "yes" } else { "no" }
        );
    }
    let _ = writeln!(
        m,
        "\nBest (lowest objective): start {}; residuals (view − paper, cm): {}.\n",
        best.start,
        best.views
            .iter()
            .zip(&TARGETS)
            .map(|(v, t)| format!("{} {:+.3}", t.source, v - t.view_cm))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for f in fits {
        if let Some((fine, d)) = f.fig19_finer {
            let _ = writeln!(
                m,
                "Start {}: Fig. 19 at refinement {}: {fine:.3} cm, change {d:+.3} cm.\n",
                f.start,
                s.refinement + 1
            );
        }
    }
    if s.objective == Objective::Minimax {
        let on: Vec<String> = best
            .active
            .iter()
            .map(|&i| (&FIELDS[i], best.fields[i]))
            .filter_map(|(f, v)| {
                let w = 0.01 * (f.bounds.1 - f.bounds.0);
                if v <= f.bounds.0 + w {
                    Some(format!("`{}` at its lower bound {}", f.name, f.bounds.0))
                } else if v >= f.bounds.1 - w {
                    Some(format!("`{}` at its upper bound {}", f.name, f.bounds.1))
                } else {
                    None
                }
            })
            .collect();
        let _ = writeln!(
            m,
            "Fields of the best fit within 1 % of a bound: {}. Termination: {}.\n",
            if on.is_empty() {
                "none".to_string()
            } else {
                on.join("; ")
            },
            best.termination
        );
        if let Some((jac, t, on)) = &best.minimax {
            let _ = writeln!(
                m,
                "First-order certificate: the linearised model's least largest |residual| within \
                 ±{} of each range of the best fit is {:.3} cm (the fit: {:.3} cm); that step \
                 puts {} on a bound.\n",
                MINIMAX_RADIUS,
                t,
                best.objective,
                if on.is_empty() {
                    "no field".to_string()
                } else {
                    on.iter()
                        .map(|&c| format!("`{}`", FIELDS[best.active[c]].name))
                        .collect::<Vec<_>>()
                        .join(", ")
                }
            );
            m.push_str(
                "Jacobian at the best fit: change of each residual (cm) per whole bound range \
                 of each field (forward differences over 1 % of the range):\n\n| residual |",
            );
            for &i in &best.active {
                let _ = write!(m, " `{}` |", FIELDS[i].name);
            }
            m.push_str("\n|---|");
            for _ in &best.active {
                m.push_str("---|");
            }
            m.push('\n');
            let names: Vec<String> = TARGETS
                .iter()
                .map(|t| t.source.to_string())
                .chain(std::iter::once(
                    "Fig. 19 convergence (scaled change)".to_string(),
                ))
                .collect();
            for (i, name) in names.iter().enumerate().take(jac.nrows()) {
                let _ = write!(m, "| {name} |");
                for c in 0..best.active.len() {
                    let _ = write!(m, " {:+.3} |", jac[(i, c)]);
                }
                m.push('\n');
            }
            let sv = jac.clone().svd(false, false).singular_values;
            let _ = writeln!(
                m,
                "\nSingular values: {} cm.\n",
                sv.iter()
                    .map(|v| format!("{v:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    if let (Some(c), Some(sd)) = (&best.correlation, &best.std) {
        m.push_str("Standard deviations (from (JᵀJ)⁻¹ of data and priors) and correlations of the best fit:\n\n| field | sd |");
        let n = best.active.len();
        for k in 0..n {
            let _ = write!(m, " {} |", k + 1);
        }
        m.push_str("\n|---|---|");
        for _ in 0..n {
            m.push_str("---|");
        }
        m.push('\n');
        for (i, &fi) in best.active.iter().enumerate() {
            let _ = write!(m, "| {} `{}` | {:.3e} |", i + 1, FIELDS[fi].name, sd[i]);
            for j in 0..n {
                let _ = write!(m, " {:+.2} |", c[(i, j)]);
            }
            m.push('\n');
        }
    }
    let _ = writeln!(
        m,
        "\n## Predictions across the {} {} (not inputs)\n",
        set.len(),
        if set.len() == 1 && !set[0].good() {
            "best fit (no fit is within 0.2 cm of all three points)"
        } else {
            "equally good fits"
        }
    );
    m.push_str("| run | view min, max (cm) | blade angle min, max (deg) |\n|---|---|---|\n");
    for (i, (name, ..)) in PREDICTIONS.iter().enumerate() {
        let vals: Vec<(f64, f64)> = preds.iter().filter_map(|p| p[i]).collect();
        if vals.is_empty() {
            let _ = writeln!(m, "| {name} | failed | failed |");
            continue;
        }
        let (vmin, vmax) = vals
            .iter()
            .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(v.0), a.1.max(v.0)));
        let (amin, amax) = vals
            .iter()
            .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(v.1), a.1.max(v.1)));
        let _ = writeln!(
            m,
            "| {name} | {vmin:.3}, {vmax:.3} | {amin:.2}, {amax:.2} |"
        );
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_fields_getter_reads_what_its_setter_wrote() {
        let base = Patient::builtin("plausible-v1").expect("built-in");
        let p: Vec<f64> = FIELDS
            .iter()
            .map(|f| 0.4 * f.bounds.0 + 0.6 * f.bounds.1)
            .collect();
        let q = patient_with(&base, &p);
        for (f, v) in FIELDS.iter().zip(&p) {
            assert_eq!((f.get)(&q), *v, "{}", f.name);
        }
    }

    #[test]
    fn the_bound_map_round_trips_and_stays_inside_the_bounds() {
        let p: Vec<f64> = FIELDS
            .iter()
            .map(|f| 0.3 * f.bounds.0 + 0.7 * f.bounds.1)
            .collect();
        for pivot in [PivotReading::Between, PivotReading::Hyoid] {
            let sp = space(pivot);
            let back = sp.to_p(&sp.to_u(&p));
            let bs = sp.fields_of_s(&sp.to_s(&p));
            for (i, f) in FIELDS.iter().enumerate() {
                // a held field keeps its held value (the pivot's 0)
                let want = if sp.active.contains(&i) { p[i] } else { 0.0 };
                for b in [back[i], bs[i]] {
                    assert!(
                        (want - b).abs() <= 1e-12 * (f.bounds.1 - f.bounds.0),
                        "{} {want} {b}",
                        f.name
                    );
                }
            }
            for u in [-10.0, -1.0, 0.0, 2.0, 100.0] {
                for (v, f) in sp.to_p(&vec![u; sp.active.len()]).iter().zip(&FIELDS) {
                    assert!(*v >= f.bounds.0 && *v <= f.bounds.1);
                }
            }
        }
        // the pivot is fitted only between the readings
        assert_eq!(active_fields(PivotReading::Between).len(), FIELDS.len());
        for r in [PivotReading::Hyoid, PivotReading::Top] {
            assert_eq!(active_fields(r), vec![0, 1, 2, 3, 4]);
        }
        assert_eq!(FIELDS[PIVOT_FIELD].name, "blade.pivot_toward_teeth");
    }

    #[test]
    fn a_least_squares_start_on_a_bound_moves_inside_where_the_map_has_a_slope() {
        let mut p: Vec<f64> = FIELDS.iter().map(|f| f.prior.0).collect();
        p[PIVOT_FIELD] = 0.0; // the hyoid reading, where `calibrated` was fitted
        p[3] = 1000.0; // the ligament's upper bound
        let sp = space(PivotReading::Between);
        // on the bound the sine map is flat: a central difference sees nothing
        let u = sp.to_u(&p);
        let (mut up, mut dn) = (u.clone(), u.clone());
        up[PIVOT_FIELD] += 0.02;
        dn[PIVOT_FIELD] -= 0.02;
        assert!((sp.to_p(&up)[PIVOT_FIELD] - sp.to_p(&dn)[PIVOT_FIELD]).abs() < 1e-9);
        let q = off_the_bounds(&p, &sp.active);
        assert_eq!(q[PIVOT_FIELD], 0.01);
        assert_eq!(q[3], 990.0);
        for i in [0, 1, 2, 4] {
            assert_eq!(q[i], p[i]);
        }
        let u = sp.to_u(&q);
        let (mut up, mut dn) = (u.clone(), u.clone());
        up[PIVOT_FIELD] += 0.02;
        dn[PIVOT_FIELD] -= 0.02;
        assert!(sp.to_p(&up)[PIVOT_FIELD] - sp.to_p(&dn)[PIVOT_FIELD] > 1e-3);
        // a held field stays where it is
        let q = off_the_bounds(&p, &active_fields(PivotReading::Hyoid));
        assert_eq!(q[PIVOT_FIELD], 0.0);
    }

    #[test]
    fn priors_lie_inside_their_bounds_and_starts_cover_the_box() {
        for f in FIELDS {
            assert!(f.bounds.0 < f.bounds.1 && f.prior.1 > 0.0, "{}", f.name);
            assert!(
                f.prior.0 >= f.bounds.0 && f.prior.0 <= f.bounds.1,
                "{}",
                f.name
            );
        }
        let s = starts(8);
        assert_eq!(s[0], FIELDS.iter().map(|f| f.prior.0).collect::<Vec<_>>());
        for d in 0..FIELDS.len() {
            let vals: Vec<f64> = s.iter().map(|p| p[d]).collect();
            let (lo, hi) = vals
                .iter()
                .fold((f64::MAX, f64::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
            let b = FIELDS[d].bounds;
            assert!(hi - lo > 0.4 * (b.1 - b.0), "field {d} spread {lo}..{hi}");
        }
    }

    #[test]
    fn the_minimax_lp_finds_the_chebyshev_fit_of_a_line_to_three_points() {
        // residuals r_i + J_i·δ = (a + b x_i) − y_i with δ = (a, b) from 0:
        // the best line through (0,0), (1,1), (2,0) in the max norm is
        // y = 0.5 with error 0.5 (equioscillation −, +, −)
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0, 0.0];
        let r: Vec<f64> = y.iter().map(|v| -v).collect();
        let j = DMatrix::from_fn(3, 2, |i, c| if c == 0 { 1.0 } else { x[i] });
        let (d, t) = minimax_lp(&r, &j, &[-10.0, -10.0], &[10.0, 10.0]).expect("feasible");
        assert!((t - 0.5).abs() < 1e-12, "t {t}");
        assert!((d[0] - 0.5).abs() < 1e-12 && d[1].abs() < 1e-12, "{d:?}");
        // a box that excludes the intercept 0.5: with a ≤ 0.2,
        // b ≤ 2t − 1 (rows 2, 3) and a ≥ 1 − t − b give t ≥ 0.6, at a = b = 0.2
        let (d, t) = minimax_lp(&r, &j, &[-10.0, -10.0], &[0.2, 10.0]).expect("feasible");
        assert!((t - 0.6).abs() < 1e-12, "t {t}");
        assert!(
            (d[0] - 0.2).abs() < 1e-12 && (d[1] - 0.2).abs() < 1e-12,
            "{d:?}"
        );
    }

    #[test]
    fn the_minimax_lp_is_never_beaten_by_a_feasible_grid_point() {
        // three residuals, five unknowns, a box: no point of a grid over the
        // box has a smaller largest |r + Jδ| than the LP's t
        let r = [0.3, -0.7, 0.2];
        let j = DMatrix::from_fn(3, 5, |i, c| ((i * 5 + c) as f64 * 1.7).sin());
        let (lo, hi) = ([-0.1; 5], [0.05, 0.1, 0.02, 0.1, 0.1]);
        let (d, t) = minimax_lp(&r, &j, &lo, &hi).expect("feasible");
        let f = |d: &[f64]| {
            (0..3)
                .map(|i| (r[i] + (0..5).map(|c| j[(i, c)] * d[c]).sum::<f64>()).abs())
                .fold(0.0_f64, f64::max)
        };
        assert!((f(&d) - t).abs() < 1e-9, "{} {t}", f(&d));
        for (c, v) in d.iter().enumerate() {
            assert!(*v >= lo[c] - 1e-12 && *v <= hi[c] + 1e-12);
        }
        let n = 7;
        let mut idx = [0usize; 5];
        loop {
            let q: Vec<f64> = (0..5)
                .map(|c| lo[c] + (hi[c] - lo[c]) * idx[c] as f64 / (n - 1) as f64)
                .collect();
            assert!(f(&q) >= t - 1e-9, "{q:?} {} < {t}", f(&q));
            let mut c = 0;
            while c < 5 && idx[c] == n - 1 {
                idx[c] = 0;
                c += 1;
            }
            if c == 5 {
                break;
            }
            idx[c] += 1;
        }
    }

    #[test]
    fn minimax_matches_a_fine_scan_on_a_nonlinear_problem() {
        // r(s) = (s0² − 0.5, 0.3 − s0·s1, s1 − 0.9) on the unit box: the
        // largest |r| can not be 0; the result must match a fine scan
        let res = |s: &[f64]| vec![s[0] * s[0] - 0.5, 0.3 - s[0] * s[1], s[1] - 0.9];
        let out = minimax(
            &[0.2, 0.2],
            |pts: &[Vec<f64>]| pts.iter().map(|s| Some(res(s))).collect(),
            |_, _, _, _| {},
        )
        .expect("runs");
        let mut best = f64::MAX;
        for a in 0..=400 {
            for b in 0..=400 {
                let s = [a as f64 / 400.0, b as f64 / 400.0];
                best = best.min(max_abs(&res(&s)));
            }
        }
        assert!(out.max_abs <= best + 2e-3, "{} against {best}", out.max_abs);
        assert!(out.max_abs >= best - 2e-3, "{} against {best}", out.max_abs);
        assert!(out.s.iter().all(|v| (0.0..=1.0).contains(v)), "{:?}", out.s);
    }

    #[test]
    fn minimax_leaves_an_inert_field_where_it_was() {
        // s[2] has no effect on the residuals: it must not move
        let res = |s: &[f64]| vec![s[0] - 0.3, s[1] + s[0] - 0.9, s[0] * s[1] - 0.5];
        let out = minimax(
            &[0.5, 0.5, 0.37],
            |pts: &[Vec<f64>]| pts.iter().map(|s| Some(res(s))).collect(),
            |_, _, _, _| {},
        )
        .expect("runs");
        assert_eq!(out.s[2], 0.37, "{out:?}");
        assert!(out.linearised_on_bound.iter().all(|&c| c != 2), "{out:?}");
    }

    #[test]
    fn minimax_reaches_zero_when_the_targets_can_be_met() {
        let res = |s: &[f64]| vec![s[0] + s[1] - 0.7, s[0] - s[1] * s[1] - 0.1];
        let out = minimax(
            &[0.9, 0.9],
            |pts: &[Vec<f64>]| pts.iter().map(|s| Some(res(s))).collect(),
            |_, _, _, _| {},
        )
        .expect("runs");
        assert!(out.max_abs < 1e-3, "{out:?}");
    }

    #[test]
    fn the_pivot_moves_from_the_hyoid_reading_to_the_top_one() {
        let settings = |chord: f64, blade: f64| CalibrateSettings {
            starts: 1,
            refinement: 1,
            threads: 1,
            pivot: PivotReading::Hyoid,
            start_from: None,
            objective: Objective::Minimax,
            pivot_toward_top: chord,
            pivot_along_blade: blade,
            attachment_stiffness_n_per_m: None,
            contact_face_points: None,
            fig19_converged_cm: None,
        };
        let plain = Patient::builtin("plausible-v1").expect("built-in");
        let mut top = plain.clone();
        PivotReading::Top.apply(&mut top);
        let at = |chord: f64, blade: f64| {
            let mut p = plain.clone();
            place_pivot(&mut p, &settings(chord, blade)).expect("valid");
            p.blade.pivot_m
        };
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-12;
        assert!(close(at(0.0, 0.0), plain.blade.pivot_m));
        assert!(close(at(1.0, 0.0), top.blade.pivot_m));
        assert!(close(at(0.0, 1.0), top.blade.pivot_m));
        // on the blade the radius about the arc centre stays between the two
        let c = plain.tongue.dorsum_centre_m;
        let r = |p: [f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]);
        let (rh, rt) = (r(plain.blade.pivot_m), r(top.blade.pivot_m));
        let rm = r(at(0.0, 0.5));
        assert!(rm >= rh.min(rt) - 1e-12 && rm <= rh.max(rt) + 1e-12, "{rm}");
        // the chord's midpoint is well inside the blade's surface
        assert!(r(at(0.5, 0.0)) < rt - 0.01);
        // both at once, or with the top reading, is an error
        let mut p = plain.clone();
        assert!(place_pivot(&mut p, &settings(0.2, 0.2)).is_err());
        let mut s = settings(0.2, 0.0);
        s.pivot = PivotReading::Top;
        assert!(place_pivot(&mut p, &s).is_err());
    }

    #[test]
    fn the_convergence_residual_weighs_the_tolerance_as_a_good_fit() {
        // a change of exactly ±tol weighs as a view GOOD_FIT_CM off its target
        for (c, f) in [(1.30, 1.39), (1.30, 1.21)] {
            let r = convergence_residual(c, f, 0.09);
            assert!((r.abs() - GOOD_FIT_CM).abs() < 1e-12, "{r}");
            assert_eq!(r.signum(), (f - c).signum());
        }
        assert_eq!(convergence_residual(1.3, 1.3, 0.09), 0.0);
        // half the tolerance: half a good fit
        assert!((convergence_residual(0.0, 0.045, 0.09) - 0.5 * GOOD_FIT_CM).abs() < 1e-12);
    }

    #[test]
    fn minimax_with_a_convergence_residual_keeps_the_constraint() {
        // two views r0 = s0 − 0.5, r1 = s1 − 0.5 (met at s = (0.5, 0.5)) and a
        // "refinement change" d = s0 − s1 + 0.3 (0.3 at that point) held
        // within tol = 0.1 by the fourth residual: the constrained optimum
        // has max(|r0|, |r1|, 2|d|) minimal: s0 − s1 = −0.3 + δ with
        // |r| = 0.15 − δ/2 = 2δ, δ = 0.06, max 0.12, change 0.06 ≤ tol
        let tol = 0.1; // the weight GOOD_FIT_CM / tol is 2
        let res = |s: &[f64]| {
            let d = s[0] - s[1] + 0.3;
            vec![s[0] - 0.5, s[1] - 0.5, convergence_residual(0.0, d, tol)]
        };
        let out = minimax(
            &[0.5, 0.5],
            |pts: &[Vec<f64>]| pts.iter().map(|s| Some(res(s))).collect(),
            |_, _, _, _| {},
        )
        .expect("runs");
        assert!((out.max_abs - 0.12).abs() < 2e-3, "{out:?}");
        let d = out.s[0] - out.s[1] + 0.3;
        assert!(d.abs() <= tol + 1e-3, "change {d}");
        // without it the two views are met exactly and the change is 0.3
        let free = minimax(
            &[0.2, 0.9],
            |pts: &[Vec<f64>]| pts.iter().map(|s| Some(res(s)[..2].to_vec())).collect(),
            |_, _, _, _| {},
        )
        .expect("runs");
        assert!(free.max_abs < 1e-3, "{free:?}");
    }

    #[test]
    fn the_held_attachment_stiffness_and_the_constraint_are_checked() {
        let settings = |k: Option<f64>, tol: Option<f64>, objective| CalibrateSettings {
            starts: 1,
            refinement: 1,
            threads: 1,
            pivot: PivotReading::Between,
            start_from: None,
            objective,
            pivot_toward_top: 0.0,
            pivot_along_blade: 0.0,
            attachment_stiffness_n_per_m: k,
            contact_face_points: None,
            fig19_converged_cm: tol,
        };
        let plain = Patient::builtin("plausible-v1").expect("built-in");
        // the defaults leave the base as it was (today's fits)
        let b = base_patient(&settings(None, None, Objective::LeastSquares)).expect("valid");
        assert_eq!(b, plain);
        let b = base_patient(&settings(Some(3e5), None, Objective::Minimax)).expect("valid");
        assert_eq!(b.tongue.attachment_stiffness_n_per_m, 3e5);
        // and patient_with keeps it (it sets only the fitted fields)
        let p: Vec<f64> = FIELDS.iter().map(|f| f.prior.0).collect();
        assert_eq!(
            patient_with(&b, &p).tongue.attachment_stiffness_n_per_m,
            3e5
        );
        for k in [1e4, 2e6, f64::NAN] {
            let e = base_patient(&settings(Some(k), None, Objective::Minimax))
                .expect_err("out of range")
                .to_string();
            assert!(e.contains("--attachment-stiffness"), "{e}");
        }
        for (tol, obj) in [
            (0.0, Objective::Minimax),
            (2.0, Objective::Minimax),
            (0.09, Objective::LeastSquares),
        ] {
            let e = base_patient(&settings(None, Some(tol), obj))
                .expect_err("invalid")
                .to_string();
            assert!(e.contains("--fig19-converged"), "{e}");
        }
        let mut s = settings(None, Some(0.09), Objective::Minimax);
        assert!(base_patient(&s).is_ok());
        s.refinement = 3;
        assert!(base_patient(&s).is_err());
    }

    #[test]
    fn the_targets_lie_on_the_papers_line() {
        // view ≈ −2.12 + 0.317 F/E (E in 1e6 dyn/cm²); with the line's
        // coefficients rounded to 3 digits, within 0.015 cm (Fig. 19: 0.012)
        for t in TARGETS {
            let line = -2.12 + 0.317 * t.peak_force_n / (t.stiffness_dyn_cm2 / 1e6);
            assert!((line - t.view_cm).abs() < 0.015, "{} {line}", t.source);
        }
    }
}
