//! Patient data: every geometric and boundary quantity of the laryngoscopy
//! model, with its unit in the field name, as a serde (JSON) document.
//!
//! # Frame
//! Metres. The origin is the upper-incisor point of the easy case; **x**
//! points along the incisor → posterior-larynx line of the easy case (the
//! probe of the paper's §2, into the airway); **z** is perpendicular to it in
//! the mid-sagittal plane, pointing anteriorly (towards the mandible and the
//! tongue); **y** = **z** × **x** points to the patient's left. The
//! mid-sagittal plane is y = 0. Angles in the sagittal plane (`*_deg`) are
//! measured about the centre of the dorsum arc, from −z towards +x.
//!
//! # Sources
//! The paper (Rodrigues, Gillies & Charters) gives: the tongue's size
//! 6.5 × 6.0 × 6.0 cm and 280 bricks (§3), the incisor → posterior-larynx
//! distance 11.8 cm (§2), the cords' length 1.80 cm, the mouth opening
//! 2.5 cm, the prosthesis thickness 1.5 cm, seven low-stiffness springs
//! between the tongue periphery and the blade, a ligament from the condyles
//! to the dorsum towards the hyoid, the tongue-mandible attachment (front
//! edge and lateral parts) and the free hyoid region and inferior base. It
//! gives no coordinates: the positions below are chosen to be anatomically
//! plausible for an adult (a Macintosh 3 blade is about 13 cm long; the
//! vallecula lies anterior-superior of the glottis; the condyles lie
//! cranial-posterior of the mandible, about 10 cm apart), each a field so
//! that a patient file can change it. Stiffnesses that the paper calls "low"
//! without a number are chosen small against the tongue's own stiffness
//! (E h ≈ 3e3 N/m for E = 3e5 Pa, h = 1 cm).
//!
//! # The difficult case
//! The same subject with a prosthesis of thickness t on the upper incisors:
//! the incisor point moves by t along `prosthesis_direction_deg`. The paper
//! also quotes 13.6 cm from the prosthesis tip to the back of the larynx; a
//! 1.5 cm prosthesis on a subject with 11.8 cm from incisors to larynx
//! reaches at most 13.3 cm (pointing straight out of the mouth), and 13.1 cm
//! with the default direction ([`Patient::incisor_larynx_distance`]). The two
//! measurements were taken in separate experiments (head position and probe
//! path may differ); the model keeps one subject and reports the distance it
//! gets rather than moving the larynx.

use crate::error::{check_range, Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole patient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patient {
    /// Free text.
    pub name: String,
    /// Upper-incisor point (x, z), m. Origin by definition of the frame.
    pub incisor_point_m: [f64; 2],
    /// Posterior larynx (posterior commissure of the cords, the paper's
    /// "hyoid point" of the view construction), (x, z), m: 11.8 cm from the
    /// incisors (paper §2).
    pub posterior_larynx_m: [f64; 2],
    /// Length of the vocal cords, m: 1.80 cm (paper §2).
    pub cords_length_m: f64,
    /// Tilt of the cords from the perpendicular to the incisor-larynx line,
    /// towards the incisors, degrees: 0, as the paper's Fig. 2 construction.
    pub cords_tilt_deg: f64,
    /// Mouth opening between upper and lower incisors, m: 2.5 cm (paper §3).
    pub mouth_opening_m: f64,
    /// Direction in which a prosthesis on the upper incisors extends their
    /// edge, degrees from +z (anterior) towards −x (out of the mouth): 60,
    /// the labial inclination of upper incisors plus the prosthesis' bulk.
    pub prosthesis_direction_deg: f64,
    /// The prototype of a difficult case that differs mechanically (issue
    /// 10, docs/difficult-case.md): the blade's fixed point of rotation
    /// "on the top", under the upper teeth, replacing `blade.pivot_m`
    /// ([`ToothPivot`]). Off by default (the pivot is `blade.pivot_m`, near
    /// the hyoid).
    #[serde(default, skip_serializing_if = "ToothPivot::is_off")]
    pub tooth_pivot: ToothPivot,
    /// The tongue.
    pub tongue: Tongue,
    /// The laryngoscope blade.
    pub blade: Blade,
    /// The ligament from the condyles to the dorsum.
    pub ligament: Ligament,
    /// The bony limit of the mandible below the tongue.
    pub mandible: Mandible,
}

/// Geometry, mesh and attachments of the tongue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tongue {
    /// Centre of the circular dorsum arc (x, z), m.
    pub dorsum_centre_m: [f64; 2],
    /// Radius of the dorsum arc, m.
    pub dorsum_radius_m: f64,
    /// Angle of the anterior tip on the dorsum arc, degrees.
    pub dorsum_start_deg: f64,
    /// Length along the dorsum (the fibre direction), m: 6.5 cm (paper §3).
    pub length_m: f64,
    /// Width (y), m: 6.0 cm (paper §3).
    pub width_m: f64,
    /// Anterior end of the straight inferior base (x, z), m.
    pub base_anterior_m: [f64; 2],
    /// Posterior end of the inferior base, the hyoid region (x, z), m.
    pub base_posterior_m: [f64; 2],
    /// Bricks along the dorsum, across, and from dorsum to base: 7 × 8 × 5 =
    /// 280 (paper §3).
    pub elements: [usize; 3],
    /// The genioglossus attachment to the mandible (the genial tubercles, at
    /// the lower front): the front face of the tongue is attached where it
    /// lies at z ≥ this, m (z grows from the incisor–larynx line towards the
    /// floor of the mouth). The paper: "tongue-mandible attachment (front
    /// edge ...)".
    pub genioglossus_from_z_m: f64,
    /// The lateral attachment to the mandible (the paper's "lateral parts";
    /// anatomically the sides of the tongue are not fixed to bone, only its
    /// floor is held by the mylohyoid and hyoglossus): the lateral faces are
    /// attached where x ≤ this and z ≥ [`Tongue::lateral_attachment_from_z_m`], m.
    /// A value below the tongue's front (e.g. −1) means no lateral attachment.
    pub lateral_attachment_to_x_m: f64,
    /// Lower (inferior) part of the lateral faces that is attached: z ≥ this, m.
    pub lateral_attachment_from_z_m: f64,
    /// Width of the edge of the attachment regions, m. 0: the nodes inside a
    /// region are fixed (Dirichlet), the nodes outside free. > 0: every node
    /// of the front and lateral faces is held by a linear spring to its
    /// reference position with stiffness `attachment_stiffness_n_per_m` × w,
    /// w a C¹ smoothstep that rises from 0 to 1 across this width about the
    /// region's boundary, so that the attachment, and every result, is a
    /// continuous function of the region's coordinates (and nearly
    /// independent of where the mesh's node rows fall).
    pub attachment_transition_m: f64,
    /// Stiffness of the elastic attachment of one node at mesh refinement 1,
    /// N/m (divided by r² at refinement r, as the nodal area is); used when
    /// `attachment_transition_m` > 0. Large against the tissue's nodal
    /// stiffness (E h ≈ 3e5 Pa × 7.5 mm ≈ 2e3 N/m), so that attached nodes
    /// are nearly fixed. Ignored when
    /// [`Tongue::attachment_traction_n_per_m3`] is given.
    pub attachment_stiffness_n_per_m: f64,
    /// The elastic attachment as a traction per unit area instead of a
    /// stiffness per node, N/m³ (an elastic foundation, t = −k_a w(x) u):
    /// the spring of node i has the consistent (row-summed) stiffness
    ///
    /// K_i = k_a ∫_Γ N_i(x) w(x) dA,
    ///
    /// Γ the front and lateral faces, N_i the node's bilinear shape function
    /// on each face quad, w the smoothstep weight of
    /// [`Tongue::attachment_transition_m`] (a step at the region's boundary
    /// when it is 0). Since Σ_i N_i = 1 the total, k_a ∫_Γ w dA, is the same
    /// at every refinement, and an edge or corner node gets only its share
    /// of the area (the per-node law [`Tongue::attachment_stiffness_n_per_m`]
    /// / r² gives every node of a face the same stiffness, so it overweights
    /// the face's edges by 2× and corners by 4×, most at refinement 1, where
    /// the attachment regions are a few nodes at the faces' corners; and it
    /// makes a partly weighted node of a 1-cm element as stiff as a fully
    /// weighted node of the finer mesh). Missing in a patient file (the
    /// default and `plausible-v1`, whose runs are pinned): the per-node law.
    /// 1e9 N/m³ ≈ 1e5 N/m per 1 cm² of refinement-1 node area: a layer of
    /// tissue of thickness E/k_a ≈ 0.3 mm at 3e5 Pa.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attachment_traction_n_per_m3: Option<f64>,
}

/// Where the blade's fixed point of rotation is, for the prototype of a
/// mechanical difficult case ([`Patient::tooth_pivot`]). With the pivot
/// under the teeth it is the paper's "one fixed point of rotation on the
/// top": the point **P** = **c** + (r + h)(**I** − **c**)/|**I** − **c**| of the
/// blade's sight-side surface (radius r + h about the dorsum centre **c**)
/// nearest a tooth point **I** ([`Patient::tooth_pivot_point`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToothPivot {
    /// `blade.pivot_m` (near the hyoid): today's model.
    #[default]
    Off,
    /// Under the incisor point in use (the prosthesis tip in the difficult
    /// case): the prosthesis carries the fulcrum, moving it along the blade
    /// by (r + h)·Δφ, so the two cases have different lever arms.
    Carried,
    /// Under the bare incisor edge in both cases (the hand keeps its
    /// fulcrum); the prosthesis tip stays the penalty obstacle for the
    /// sight-side surface, which the blade's proximal end, on the far side
    /// of the pivot from the loads, turns towards under load.
    Fixed,
}

impl ToothPivot {
    fn is_off(&self) -> bool {
        *self == ToothPivot::Off
    }
}

/// The Macintosh-type blade: a rigid circular arc concentric with the dorsum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Blade {
    /// Radius of the blade's tongue-side surface, m: the dorsum radius, so
    /// that the blade starts resting on the tongue (paper §3: "initially
    /// positioned ... constrained by the size ... of the tongue").
    pub radius_m: f64,
    /// Angle of the proximal end (at the lips), degrees.
    pub start_deg: f64,
    /// Angle of the distal tip (in the vallecula), degrees.
    pub end_deg: f64,
    /// Width, m: 2 cm (Macintosh 3).
    pub width_m: f64,
    /// Thickness, m: the sight-side surface is at radius + thickness.
    pub thickness_m: f64,
    /// Fixed point of rotation (x, z), m: near the hyoid, a few mm anterior
    /// of the tip (the paper: "one fixed point of rotation on the top";
    /// "rotation of the blade about the hyoid point").
    pub pivot_m: [f64; 2],
    /// Angles of the two face loads "on the middle of the blade", degrees.
    pub load_points_deg: [f64; 2],
    /// Number of low-stiffness axial springs to the tongue periphery: 7 (paper §3).
    pub springs: usize,
    /// Stiffness of each spring, N/m.
    pub spring_stiffness_n_per_m: f64,
    /// Penalty stiffness of blade-tongue contact per node, N/m.
    pub contact_penalty_n_per_m: f64,
    /// Penalty stiffness of the blade against the incisor point, N/m.
    pub incisor_penalty_n_per_m: f64,
    /// Width of the band at the blade's lateral edges and angular ends over
    /// which the contact penalty fades smoothly to zero, m (0: hard edges;
    /// see `engine::contact`), at most half the width: 2.5 mm, about the
    /// rounding of a blade's edge, a third of the 7.5 mm node spacing across
    /// the default mesh, and small enough that the default 2 cm blade keeps
    /// full contact on the rows at |y| ≤ 7.5 mm at every refinement (the
    /// default runs are unchanged but for the edge rows). Missing in a
    /// patient file: the default.
    #[serde(default = "default_contact_edge_band_m")]
    pub contact_edge_band_m: f64,
    /// Where the blade meets the dorsum: 0 (the default, and every built-in
    /// patient) at its nodes, or q = 1 to 4 at q × q Gauss
    /// points on each dorsum face (contact integrated over the faces,
    /// `engine::contact`, "Contact over faces"), each with the share
    /// w_a w_b / 4 of a node's penalty, so that the blade's edge crosses a
    /// row of contact points every 1/q of the node spacing instead of a row
    /// of nodes (7.5 mm across the default mesh). Friction needs node
    /// contact (0). Missing in a patient file: 0.
    #[serde(default, skip_serializing_if = "is_zero_usize")]
    pub contact_face_points: usize,
    /// Width over which the blade contacts' penalty kink at zero gap is
    /// rounded, m (`engine::contact`, "The penalty's kink"): 0 (the default
    /// of a patient file, and every built-in patient but the calibrated
    /// default, which has 1 µm) is the plain ½ k ⟨−g⟩²; δ₀ > 0 gives a
    /// C² law whose stiffness rises from 0 to k over the first δ₀ of
    /// penetration, so that Newton does not cycle on a point that rests at
    /// zero gap (1 µm converges `calibrated-v3` with a 31 mm blade, which
    /// stalls unsmoothed). At most 0.1 mm. Missing in a patient file: 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub contact_smoothing_m: f64,
    /// The blade's lateral freedom at the pivot (the lateral path, issue
    /// 10): `false` (default) is today's hinge about y; `true` adds a yaw ψ
    /// about the vertical through the pivot, the z axis (perpendicular to the
    /// incisor–larynx line in the mid-sagittal plane), carried with the
    /// sagittal rotation θ: **R** = **R**(**y**, θ) **R**(**z**, ψ), so that
    /// `blade_angle` stays θ and a point at distance Δx in front of the pivot
    /// moves sideways by about ψ Δx. The paper's pivot is "one fixed point of
    /// rotation on the top", a point rather than an axis, which allows the
    /// yaw; the default keeps every earlier patient and number unchanged.
    /// A roll about the blade's long axis is not modelled (the paper
    /// describes a sideways swing of the proximal end with the tip at the
    /// midline, Fig. 21, which is a yaw about a pivot near the tip).
    #[serde(default, skip_serializing_if = "is_false")]
    pub lateral_freedom: bool,
    /// Torsional restraint of the yaw, N·m/rad, in [0, 1e3]: the hand and
    /// wrist that hold the handle against a sideways swing. Default 0 (the
    /// paper's free fixed point; no value is given for a restraint); used
    /// only with [`Blade::lateral_freedom`].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lateral_restraint_n_m_per_rad: f64,
    /// Angle of the two face loads out of the sagittal plane, towards the
    /// patient's left (+y), degrees, in [−60, 60]: the load direction is
    /// cos α **n** + sin α **y** with **n** the face normal in the sagittal
    /// plane (the paper: the loads push the tongue "down and to the left",
    /// no angle given). Default 0 (today's sagittal load); the load follows
    /// the blade (it is body-fixed).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub load_lateral_deg: f64,
    /// Mirror-symmetric blade-edge springs: `false` (default, every
    /// earlier patient and number unchanged) places the
    /// [`Blade::springs`] springs alternately on the edges at −y and +y
    /// (four at −y and three at +y for seven, at different x: the model's
    /// only lateral asymmetry, a yaw of 0.05° at 35 N with the lateral
    /// freedom and a sagittal load); `true` splits each into a pair at ±y
    /// of half the stiffness, [`Blade::spring_stiffness_n_per_m`]/2 each,
    /// so the total stiffness and the x stations are the same and the model
    /// is symmetric about y = 0 (docs/lateral-path.md).
    #[serde(default, skip_serializing_if = "is_false")]
    pub symmetric_edge_springs: bool,
    /// Viscous damping of the yaw, N·m·s/rad, in [0, 100]: a damper
    /// c (ψ − ψ_old)/Δt (backward Euler over each increment; off at zero-time
    /// steps such as the Model Exchange equilibria), the viscous part of the
    /// hand and wrist. Default 0 (none; no value is given in the paper); used
    /// only with [`Blade::lateral_freedom`]. It lets a run pass a fold of the
    /// yaw (docs/lateral-path.md).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lateral_damping_n_m_s_per_rad: f64,
    /// The blade's sagittal translation held by the hand
    /// ([`BladeTranslation`]): `None` (default, not serialised; every earlier
    /// patient and number unchanged) keeps the pivot fixed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translation: Option<BladeTranslation>,
    /// Where the blade's fixed point of rotation lies between the paper's
    /// two readings (§3: "one fixed point of rotation on the top";
    /// "rotation of the blade about the hyoid point"), as a fraction f in
    /// [0, 1] (issue 10: the pivot position is fitted "within the paper's
    /// two readings"). In polar coordinates about the dorsum centre **c**
    /// (angle as [`Patient::arc_point`]), the pivot's angle and radius are
    /// interpolated linearly, (1 − f)·(those of [`Blade::pivot_m`]) +
    /// f·(those of the tooth fulcrum [`Patient::tooth_pivot_point`] for the
    /// incisor point in use): f = 0 (default, not serialised: every earlier
    /// patient and number unchanged) is `pivot_m`, the hyoid reading; f = 1
    /// is the point of the sight-side surface under the incisor point in
    /// use, the "top" reading, identical to [`ToothPivot::Carried`]. The
    /// incisor point in use includes the prosthesis, so in the difficult
    /// case the pivot moves f × the carried fulcrum's shift (13.9 mm along
    /// the blade for the default 1.5 cm prosthesis at 60°): the difficult
    /// case's mechanics follow from f. Set only with
    /// [`Patient::tooth_pivot`] off (both place the pivot: an error names
    /// the two fields); with f = 1 the incisor point in use must lie
    /// outside the blade and over it (an error names this field otherwise;
    /// for f < 1 its nearest point on the blade stands for it,
    /// [`Patient::pivot_in_use`]). Fitted by
    /// `larynx calibrate` (docs/calibration/pivot).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub pivot_toward_teeth: f64,
}

/// A restrained translating blade (issue 10, docs/difficult-case.md): the
/// blade gets two translation dofs t = (t_x, t_z) in the sagittal plane
/// after its angles, a body point moving as x = p + t + R(θ)(X − p) (p =
/// [`Blade::pivot_m`], the rotation still about the moving p + t), and the
/// hand holds it with a linear spring at the handle point H:
///
/// ψ_hand = ½ k_h |x_H(q) − H|², x_H(q) = p + t + R(θ)(H − p),
///
/// force −k_h (x_H − H) on the blade at x_H. At the default H = p it is
/// ψ_hand = ½ k_h |t|²: the hand holds the blade's position and leaves its
/// rotation to the face loads. Away from p it also resists the rotation
/// (stiffness k_h |H − p|² for small θ); the blade then turns about H as
/// k_h → ∞. The incisor point (or prosthesis tip) stays a one-sided penalty
/// obstacle for the sight-side surface, now with a gap that the
/// translation changes, so the teeth can carry the load where the blade
/// bears on them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BladeTranslation {
    /// Hand restraint stiffness k_h, N/m, in [1, 1e7]. Default 1000 N/m,
    /// an estimate, not a measurement: the order of the human arm's static
    /// endpoint stiffness in posture (a few hundred to about a thousand N/m
    /// in manipulandum studies, e.g. Mussa-Ivaldi, Hogan & Bizzi 1985,
    /// rising with the force the arm exerts); none is known for a
    /// laryngoscopist holding a blade against 35–52 N.
    #[serde(default = "default_hand_stiffness")]
    pub hand_stiffness_n_per_m: f64,
    /// The handle point H (x, z), m, where the hand's spring acts (a body
    /// point of the blade). `None` (default): the pivot [`Blade::pivot_m`],
    /// so the spring acts on the translation only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub handle_point_m: Option<[f64; 2]>,
}

impl BladeTranslation {
    /// The default hand restraint stiffness, N/m (an estimate, see
    /// [`BladeTranslation::hand_stiffness_n_per_m`]).
    pub const DEFAULT_HAND_STIFFNESS_N_PER_M: f64 = 1000.0;
}

impl Default for BladeTranslation {
    fn default() -> Self {
        Self {
            hand_stiffness_n_per_m: Self::DEFAULT_HAND_STIFFNESS_N_PER_M,
            handle_point_m: None,
        }
    }
}

fn default_hand_stiffness() -> f64 {
    BladeTranslation::DEFAULT_HAND_STIFFNESS_N_PER_M
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero_usize(v: &usize) -> bool {
    *v == 0
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_contact_edge_band_m() -> f64 {
    Patient::DEFAULT_CONTACT_EDGE_BAND_M
}

/// Ligament from the base of the skull (condyles) to the dorsum towards the hyoid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ligament {
    /// Condyle position (x, |y|, z), m; mirrored to both sides.
    pub condyle_m: [f64; 3],
    /// Total stiffness per side, N/m, shared by its attachment nodes.
    pub stiffness_n_per_m: f64,
    /// Dorsal lateral edge nodes from this fraction of the length (towards
    /// the hyoid) carry the ligament: 0.7.
    pub attach_from_fraction: f64,
}

/// The bony limit below the tongue (mandible's inner surface), a plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mandible {
    /// Clearance between the lowest point of the tongue base and the plane, m.
    pub clearance_m: f64,
    /// Penalty stiffness per node, N/m (the same at every refinement, so
    /// the floor's total stiffness grows as r²; ignored when
    /// [`Mandible::penalty_n_per_m3`] is given).
    pub penalty_n_per_m: f64,
    /// The floor's penalty per unit area instead, N/m³: node i of the base
    /// gets k_a ∫_base N_i dA (its tributary area), so that the floor's
    /// total stiffness, k_a × the base area, is independent of the mesh.
    /// Missing in a patient file: the per-node law. 2e9 N/m³ ≈ 2e5 N/m per
    /// 1 cm² of refinement-1 node area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub penalty_n_per_m3: Option<f64>,
}

/// Names of the built-in patients ([`Patient::builtin`]).
pub const BUILTIN_PATIENTS: [&str; 7] = [
    "default",
    "calibrated",
    "calibrated-v3",
    "calibrated-v2",
    "calibrated-v1",
    "plausible-v1-faded",
    "plausible-v1",
];

/// The calibrated patient (`larynx calibrate`, docs/calibration/).
const CALIBRATED_JSON: &str = include_str!("patients/calibrated.json");

/// The calibrated candidate of sessions 7 and 8 (8 mm attachment edges,
/// pivot about the hyoid point), kept so that the reports made with it
/// stay reproducible (docs/reproduction/calibrated-v1-full, docs/lateral-path.md).
const CALIBRATED_V1_JSON: &str = include_str!("patients/calibrated-v1.json");

/// Session 10's fit (docs/calibration/session10): meets issue 10's 0.2 cm
/// (0.197), mesh-converged Fig. 19, a difficult blade angle that differs by
/// 2 % at 52 N. The default's fitted fields; without the rounded penalty
/// kink, a 3.1 cm blade stalls at t = 2.83 s (tests/contact_edge.rs).
const CALIBRATED_V3_JSON: &str = include_str!("patients/calibrated-v3.json");

/// The calibrated patient of session 9 (16 mm edges, pivot 11 % towards the
/// teeth; largest residual 0.215 cm), the default from session 9 to 11,
/// kept so that its reports stay reproducible
/// (docs/reproduction/calibrated-v2-full, docs/calibration/pivot16).
const CALIBRATED_V2_JSON: &str = include_str!("patients/calibrated-v2.json");

impl Default for Patient {
    /// The embedded default: the calibrated patient ([`Patient::calibrated`]),
    /// fitted to the paper's Mooney-Rivlin easy-case points at the paper's
    /// mesh of 280 bricks (refinement 1), the FMU's default mesh (issue 10),
    /// with Fig. 19's change from refinement 1 to 2 as a fourth residual, so
    /// that its view is mesh-converged (1.393, 1.345, 1.397 cm at
    /// refinements 1, 2, 3; docs/calibration/session10/README.md). The
    /// default before issue 10 stays available by name:
    /// [`Patient::plausible_v1_faded`] (`"plausible-v1-faded"`), and so do
    /// the earlier fits (`"calibrated-v3"`, `"calibrated-v2"`,
    /// `"calibrated-v1"`).
    fn default() -> Self {
        Self::calibrated()
    }
}

impl Patient {
    /// Width of the blade contact's edge band of a patient file that does
    /// not give one, m (see [`Blade::contact_edge_band_m`]).
    pub const DEFAULT_CONTACT_EDGE_BAND_M: f64 = 0.0025;

    /// A built-in patient by name (see [`BUILTIN_PATIENTS`]).
    pub fn builtin(name: &str) -> Option<Patient> {
        match name {
            "default" => Some(Self::default()),
            "calibrated" => Some(Self::calibrated()),
            "plausible-v1-faded" => Some(Self::plausible_v1_faded()),
            "calibrated-v3" => Some(Self::calibrated_v3()),
            "calibrated-v2" => Some(Self::calibrated_v2()),
            "calibrated-v1" => Some(Self::calibrated_v1()),
            "plausible-v1" => Some(Self::plausible_v1()),
            _ => None,
        }
    }

    /// A patient file, or a built-in patient's name when no such file
    /// exists. Errors name the file or list the built-in names.
    pub fn from_file_or_builtin(path: &Path) -> Result<Self> {
        if !path.exists() {
            if let Some(p) = path.to_str().and_then(Self::builtin) {
                return Ok(p);
            }
            return Err(Error::invalid(
                "patient",
                path.display(),
                format!(
                    "an existing patient file (JSON) or a built-in patient: {}",
                    BUILTIN_PATIENTS.join(", ")
                ),
            ));
        }
        Self::from_file(path)
    }

    /// The calibrated patient, the embedded default: [`Patient::plausible_v1`] with elastic
    /// attachment regions, the ligament stiffness and the mandible clearance
    /// fitted by `larynx calibrate` to the paper's Mooney-Rivlin easy-case
    /// points (Fig. 19; Fig. 16's Mooney-Rivlin bar; 52 N at 4e6 dyn/cm²),
    /// and the blade contact faded over a 2.5 mm edge band, its penalty
    /// kink rounded over 1 µm (`blade.contact_smoothing_m`); the blade's
    /// pivot 20.5 % of the way from the hyoid point to the teeth
    /// (`blade.pivot_toward_teeth`). Its fitted fields are
    /// [`Patient::calibrated_v3`]'s (session 10's fit, with Fig. 19's
    /// refinement-1-to-2 change as a fourth residual); the rounded kink
    /// moves the fitted views by less than 1e-5 m and carries a 3.1 cm
    /// blade, on which v3 stalls. The fit, its bounds, residuals and mesh
    /// convergence: docs/calibration/session10 (earlier fits:
    /// docs/calibration/).
    pub fn calibrated() -> Self {
        Self::from_json(CALIBRATED_JSON).expect("the embedded calibrated patient is valid")
    }

    /// Session 10's fit (`"calibrated-v3"`): the fields of
    /// [`Patient::calibrated_v2`] refitted with Fig. 19's change from
    /// refinement 1 to 2 as a fourth minimax residual (`larynx calibrate
    /// --objective minimax --fig19-converged 0.05`): largest residual
    /// 0.197 cm, Fig. 19 1.393 / 1.345 / 1.397 cm at refinements 1 / 2 / 3,
    /// the pivot 20.5 % of the way to the teeth (the difficult blade angle
    /// at 52 N differs by +2.10 % at 3e6 and −2.19 % at 4e6 dyn/cm²).
    /// The default's fitted fields with the plain penalty kink: with it, a
    /// 3.1 cm blade stalls at t = 2.83 s in 1-s steps (converges in 0.5-s
    /// steps), and two of its study runs fail (docs/reproduction/calibrated-v3-full).
    pub fn calibrated_v3() -> Self {
        Self::from_json(CALIBRATED_V3_JSON).expect("the embedded calibrated-v3 patient is valid")
    }

    /// The calibrated patient of session 9 (`"calibrated-v2"`, the default
    /// from session 9 to 11: 16 mm edges, pivot 11 % of the way to the
    /// teeth, largest residual 0.215 cm; Fig. 19 1.384 / 1.316 / 1.455 cm at
    /// refinements 1 / 2 / 3), kept for the reports made with it.
    pub fn calibrated_v2() -> Self {
        Self::from_json(CALIBRATED_V2_JSON).expect("the embedded calibrated-v2 patient is valid")
    }

    /// The calibrated candidate of sessions 7 and 8 (`"calibrated-v1"`:
    /// 8 mm attachment edges, pivot about the hyoid point; not
    /// mesh-converged, docs/calibration/mesh-convergence.md), kept for the
    /// reports made with it and the coupled runs' operating point.
    pub fn calibrated_v1() -> Self {
        Self::from_json(CALIBRATED_V1_JSON).expect("the embedded calibrated-v1 patient is valid")
    }

    /// The embedded default before issue 10 (sessions 1 to 8):
    /// [`Patient::plausible_v1`] with the blade contact faded over the
    /// 2.5 mm edge band. Kept by name so that its runs stay reproducible
    /// (tests/reference_outputs.rs pins them).
    pub fn plausible_v1_faded() -> Self {
        let mut p = Self::plausible_v1();
        p.name = "paper subject (Rodrigues, Gillies & Charters), plausible geometry, faded contact edges".into();
        p.blade.contact_edge_band_m = Patient::DEFAULT_CONTACT_EDGE_BAND_M;
        p
    }

    /// The plausible adult geometry of the first sessions (attachments as
    /// fixed nodes: two thirds of the front face, the lateral faces over
    /// the front 4 cm and below 3.4 cm), before calibration.
    pub fn plausible_v1() -> Self {
        Self {
            name: "paper subject (Rodrigues, Gillies & Charters), plausible geometry".into(),
            incisor_point_m: [0.0, 0.0],
            posterior_larynx_m: [0.118, 0.0],
            cords_length_m: 0.018,
            cords_tilt_deg: 0.0,
            mouth_opening_m: 0.025,
            prosthesis_direction_deg: 60.0,
            tooth_pivot: ToothPivot::Off,
            tongue: Tongue {
                dorsum_centre_m: [0.035, 0.062],
                dorsum_radius_m: 0.0645,
                dorsum_start_deg: -30.0,
                length_m: 0.065,
                width_m: 0.060,
                base_anterior_m: [-0.001, 0.066],
                base_posterior_m: [0.061, 0.064],
                elements: [7, 8, 5],
                genioglossus_from_z_m: 0.024,
                lateral_attachment_to_x_m: 0.040,
                lateral_attachment_from_z_m: 0.034,
                attachment_transition_m: 0.0,
                attachment_stiffness_n_per_m: 1.0e5,
                attachment_traction_n_per_m3: None,
            },
            blade: Blade {
                radius_m: 0.0645,
                start_deg: -45.0,
                end_deg: 70.0,
                width_m: 0.020,
                thickness_m: 0.002,
                pivot_m: [0.0996, 0.0459],
                load_points_deg: [5.0, 20.0],
                springs: 7,
                spring_stiffness_n_per_m: 10.0,
                contact_penalty_n_per_m: 2.0e5,
                incisor_penalty_n_per_m: 1.0e6,
                contact_edge_band_m: 0.0,
                contact_face_points: 0,
                contact_smoothing_m: 0.0,
                lateral_freedom: false,
                lateral_restraint_n_m_per_rad: 0.0,
                load_lateral_deg: 0.0,
                symmetric_edge_springs: false,
                lateral_damping_n_m_s_per_rad: 0.0,
                translation: None,
                pivot_toward_teeth: 0.0,
            },
            ligament: Ligament {
                condyle_m: [0.020, 0.050, -0.030],
                stiffness_n_per_m: 200.0,
                attach_from_fraction: 0.7,
            },
            mandible: Mandible {
                clearance_m: 0.015,
                penalty_n_per_m: 2.0e5,
                penalty_n_per_m3: None,
            },
        }
    }
}

fn finite2(field: &str, v: [f64; 2]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("{v:?}"),
            "finite coordinates in m",
        ))
    }
}

fn positive(field: &str, v: f64, max: f64) -> Result<f64> {
    check_range(field, v, 0.0, max, (true, false))
}

impl Patient {
    /// Reads and validates a patient file (JSON).
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text)
    }

    /// Parses and validates a patient document (JSON).
    pub fn from_json(text: &str) -> Result<Self> {
        let p: Patient = serde_json::from_str(text).map_err(|e| {
            Error::invalid(
                "patient file",
                format!("line {} column {}", e.line(), e.column()),
                format!("a JSON patient document: {e}"),
            )
        })?;
        p.validate()?;
        Ok(p)
    }

    /// The embedded default as pretty JSON.
    pub fn default_json() -> String {
        serde_json::to_string_pretty(&Patient::default()).expect("serialisable")
    }

    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        finite2("incisor_point_m", self.incisor_point_m)?;
        finite2("posterior_larynx_m", self.posterior_larynx_m)?;
        let d = dist(self.incisor_point_m, self.posterior_larynx_m);
        if !(0.05..=0.25).contains(&d) {
            return Err(Error::invalid(
                "posterior_larynx_m",
                format!(
                    "{:?} ({:.1} cm from the incisors)",
                    self.posterior_larynx_m,
                    d * 100.0
                ),
                "5 to 25 cm from incisor_point_m",
            ));
        }
        positive("cords_length_m", self.cords_length_m, 0.05)?;
        check_range(
            "cords_tilt_deg",
            self.cords_tilt_deg,
            -60.0,
            60.0,
            (false, false),
        )?;
        check_range(
            "mouth_opening_m",
            self.mouth_opening_m,
            0.0,
            0.08,
            (false, false),
        )?;
        check_range(
            "prosthesis_direction_deg",
            self.prosthesis_direction_deg,
            -90.0,
            180.0,
            (false, false),
        )?;
        let t = &self.tongue;
        finite2("tongue.dorsum_centre_m", t.dorsum_centre_m)?;
        finite2("tongue.base_anterior_m", t.base_anterior_m)?;
        finite2("tongue.base_posterior_m", t.base_posterior_m)?;
        positive("tongue.dorsum_radius_m", t.dorsum_radius_m, 1.0)?;
        check_range(
            "tongue.dorsum_start_deg",
            t.dorsum_start_deg,
            -180.0,
            180.0,
            (false, false),
        )?;
        positive("tongue.length_m", t.length_m, 0.3)?;
        positive("tongue.width_m", t.width_m, 0.3)?;
        if t.length_m / t.dorsum_radius_m > std::f64::consts::PI {
            return Err(Error::invalid(
                "tongue.length_m",
                t.length_m,
                format!(
                    "at most π × dorsum_radius_m = {:.4} m",
                    std::f64::consts::PI * t.dorsum_radius_m
                ),
            ));
        }
        for (i, &n) in t.elements.iter().enumerate() {
            if n == 0 || n > 200 {
                return Err(Error::invalid(
                    format!("tongue.elements[{i}]"),
                    n,
                    "an integer in [1, 200]",
                ));
            }
        }
        check_range(
            "ligament.attach_from_fraction",
            self.ligament.attach_from_fraction,
            0.0,
            1.0,
            (false, false),
        )?;
        for (f, v) in [
            ("tongue.genioglossus_from_z_m", t.genioglossus_from_z_m),
            (
                "tongue.lateral_attachment_to_x_m",
                t.lateral_attachment_to_x_m,
            ),
            (
                "tongue.lateral_attachment_from_z_m",
                t.lateral_attachment_from_z_m,
            ),
        ] {
            check_range(f, v, -1.0, 1.0, (false, false))?;
        }
        check_range(
            "tongue.attachment_transition_m",
            t.attachment_transition_m,
            0.0,
            0.05,
            (false, false),
        )?;
        check_range(
            "tongue.attachment_stiffness_n_per_m",
            t.attachment_stiffness_n_per_m,
            0.0,
            1e9,
            (true, false),
        )?;
        if let Some(k) = t.attachment_traction_n_per_m3 {
            positive("tongue.attachment_traction_n_per_m3", k, 1e14)?;
        }
        let b = &self.blade;
        positive("blade.radius_m", b.radius_m, 1.0)?;
        if b.radius_m < t.dorsum_radius_m {
            return Err(Error::invalid(
                "blade.radius_m",
                b.radius_m,
                format!(
                    "≥ tongue.dorsum_radius_m = {} (the blade starts on or above the dorsum)",
                    t.dorsum_radius_m
                ),
            ));
        }
        check_range(
            "blade.start_deg",
            b.start_deg,
            -180.0,
            180.0,
            (false, false),
        )?;
        check_range(
            "blade.end_deg",
            b.end_deg,
            b.start_deg,
            180.0,
            (true, false),
        )?;
        positive("blade.width_m", b.width_m, 0.1)?;
        check_range(
            "blade.thickness_m",
            b.thickness_m,
            0.0,
            0.02,
            (false, false),
        )?;
        finite2("blade.pivot_m", b.pivot_m)?;
        for (i, &a) in b.load_points_deg.iter().enumerate() {
            check_range(
                &format!("blade.load_points_deg[{i}]"),
                a,
                b.start_deg,
                b.end_deg,
                (false, false),
            )?;
        }
        if b.springs > 100 {
            return Err(Error::invalid(
                "blade.springs",
                b.springs,
                "an integer in [0, 100]",
            ));
        }
        check_range(
            "blade.spring_stiffness_n_per_m",
            b.spring_stiffness_n_per_m,
            0.0,
            1e9,
            (false, false),
        )?;
        positive(
            "blade.contact_penalty_n_per_m",
            b.contact_penalty_n_per_m,
            1e12,
        )?;
        positive(
            "blade.incisor_penalty_n_per_m",
            b.incisor_penalty_n_per_m,
            1e12,
        )?;
        // the band fits in half the strip, laterally and along the arc
        let half_arc = 0.5 * b.radius_m * (b.end_deg - b.start_deg).to_radians();
        check_range(
            "blade.contact_edge_band_m",
            b.contact_edge_band_m,
            0.0,
            (0.5 * b.width_m).min(half_arc),
            (false, false),
        )?;
        check_range(
            "blade.contact_smoothing_m",
            b.contact_smoothing_m,
            0.0,
            1e-4,
            (false, false),
        )?;
        check_range(
            "blade.contact_face_points",
            b.contact_face_points as f64,
            0.0,
            4.0,
            (false, false),
        )?;
        check_range(
            "blade.lateral_restraint_n_m_per_rad",
            b.lateral_restraint_n_m_per_rad,
            0.0,
            1e3,
            (false, false),
        )?;
        check_range(
            "blade.lateral_damping_n_m_s_per_rad",
            b.lateral_damping_n_m_s_per_rad,
            0.0,
            100.0,
            (false, false),
        )?;
        if let Some(tr) = &b.translation {
            check_range(
                "blade.translation.hand_stiffness_n_per_m",
                tr.hand_stiffness_n_per_m,
                1.0,
                1e7,
                (false, false),
            )?;
            if let Some(h) = tr.handle_point_m {
                if !h.iter().all(|v| v.is_finite()) {
                    return Err(Error::invalid(
                        "blade.translation.handle_point_m",
                        format!("{h:?}"),
                        "finite coordinates (x, z) in m",
                    ));
                }
            }
        }
        check_range(
            "blade.load_lateral_deg",
            b.load_lateral_deg,
            -60.0,
            60.0,
            (false, false),
        )?;
        check_range(
            "blade.pivot_toward_teeth",
            b.pivot_toward_teeth,
            0.0,
            1.0,
            (false, false),
        )?;
        if b.pivot_toward_teeth != 0.0 && self.tooth_pivot != ToothPivot::Off {
            return Err(Error::invalid(
                "blade.pivot_toward_teeth",
                b.pivot_toward_teeth,
                format!(
                    "0 when tooth_pivot is set (it is {:?}): both place the pivot; \
                     blade.pivot_toward_teeth = 1 is tooth_pivot = carried",
                    self.tooth_pivot
                ),
            ));
        }
        if !self.ligament.condyle_m.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(
                "ligament.condyle_m",
                format!("{:?}", self.ligament.condyle_m),
                "finite coordinates in m",
            ));
        }
        check_range(
            "ligament.stiffness_n_per_m",
            self.ligament.stiffness_n_per_m,
            0.0,
            1e9,
            (false, false),
        )?;
        check_range(
            "mandible.clearance_m",
            self.mandible.clearance_m,
            0.0,
            0.1,
            (false, false),
        )?;
        positive(
            "mandible.penalty_n_per_m",
            self.mandible.penalty_n_per_m,
            1e12,
        )?;
        if let Some(k) = self.mandible.penalty_n_per_m3 {
            positive("mandible.penalty_n_per_m3", k, 1e16)?;
        }
        // the incisor must lie outside the blade (on its sight side)
        let c = t.dorsum_centre_m;
        let r_i = dist(self.incisor_point_m, c);
        if r_i <= b.radius_m + b.thickness_m {
            return Err(Error::invalid(
                "incisor_point_m",
                format!("{:?}", self.incisor_point_m),
                format!(
                    "a point outside the blade: more than blade.radius_m + blade.thickness_m = {:.4} m from tongue.dorsum_centre_m (it is {:.4} m)",
                    b.radius_m + b.thickness_m,
                    r_i
                ),
            ));
        }
        Ok(())
    }

    /// Upper-incisor point with a prosthesis of the given thickness (m): the
    /// incisor edge moves by `thickness` along `prosthesis_direction_deg`.
    pub fn incisor_with_prosthesis(&self, thickness: f64) -> [f64; 2] {
        let a = self.prosthesis_direction_deg.to_radians();
        [
            self.incisor_point_m[0] - thickness * a.sin(),
            self.incisor_point_m[1] + thickness * a.cos(),
        ]
    }

    /// The blade's fulcrum under the upper teeth (with
    /// [`Patient::tooth_pivot`]): the point
    /// **P** = **c** + (r + h)(**I** − **c**)/|**I** − **c**| of the blade's
    /// sight-side surface nearest the incisor point **I** with a prosthesis
    /// (or incisor offset) of `thickness` m, **c** the dorsum centre, r the
    /// blade radius, h its thickness. Errors (naming the field) when **I**
    /// lies inside the sight-side surface (a blade inserted under it would
    /// need translation dofs, which the prototype does not have) or when
    /// **P** is not on the blade (its arc angle outside
    /// [`blade.start_deg`, `blade.end_deg`]).
    pub fn tooth_pivot_point(&self, thickness: f64) -> Result<[f64; 2]> {
        self.tooth_fulcrum(thickness, "tooth_pivot", "carried".to_string(), false)
    }

    /// The blade's pivot in use with an incisor point (prosthesis or
    /// offset) of `thickness` m: [`Blade::pivot_m`] moved the fraction
    /// f = [`Blade::pivot_toward_teeth`] towards the tooth fulcrum
    /// [`Patient::tooth_pivot_point`], angle and radius about the dorsum
    /// centre interpolated linearly (see [`Blade::pivot_toward_teeth`]).
    /// f = 0 returns `pivot_m` itself (bit for bit); f = 1 the tooth
    /// fulcrum (bit for bit, as [`ToothPivot::Carried`]). For f < 1 an
    /// incisor point inside the sight-side surface (a prosthesis tip the
    /// insertion pushes the blade under) stands for its radial projection
    /// onto the surface, so the pivot moves towards the tip's arc angle;
    /// with f = 1 that is an error (the fulcrum itself would lie under a tip
    /// inside the blade, which needs translation dofs), naming
    /// `blade.pivot_toward_teeth`. For f < 1 an incisor point not over the
    /// blade (e.g. a large incisor offset) stands for the blade's nearest
    /// end. It does not apply [`Patient::tooth_pivot`] (the two are
    /// exclusive, [`Patient::validate`]).
    pub fn pivot_in_use(&self, thickness: f64) -> Result<[f64; 2]> {
        let f = self.blade.pivot_toward_teeth;
        if f == 0.0 {
            return Ok(self.blade.pivot_m);
        }
        let top = self.tooth_fulcrum(
            thickness,
            "blade.pivot_toward_teeth",
            f.to_string(),
            f < 1.0,
        )?;
        if f == 1.0 {
            return Ok(top);
        }
        let (a0, r0) = self.polar(self.blade.pivot_m);
        let (a1, r1) = self.polar(top);
        Ok(self.arc_point((1.0 - f) * a0 + f * a1, (1.0 - f) * r0 + f * r1))
    }

    /// Angle (degrees, as [`Patient::arc_point`]) and radius (m) of `x`
    /// about the dorsum centre.
    pub fn polar(&self, x: [f64; 2]) -> (f64, f64) {
        let c = self.tongue.dorsum_centre_m;
        ((x[0] - c[0]).atan2(-(x[1] - c[1])).to_degrees(), dist(x, c))
    }

    /// [`Patient::tooth_pivot_point`], its errors naming `field` = `value`.
    /// With `inside_allowed`, an incisor point inside the sight-side surface
    /// gives its radial projection, and one not over the blade the blade's
    /// nearest end, instead of an error.
    fn tooth_fulcrum(
        &self,
        thickness: f64,
        field: &str,
        value: String,
        inside_allowed: bool,
    ) -> Result<[f64; 2]> {
        let b = &self.blade;
        let rs = b.radius_m + b.thickness_m;
        // arc angle φ (from −z towards +x) and distance about c
        let (phi, d) = self.polar(self.incisor_with_prosthesis(thickness));
        if d < rs && !(inside_allowed && d > 0.0) {
            return Err(Error::invalid(
                field,
                value,
                format!(
                    "an incisor point on or outside the blade's sight-side surface: \
                     with prosthesis_direction_deg = {} and {:.1} mm it lies {:.1} mm \
                     inside (use tooth_pivot = off or fixed, blade.pivot_toward_teeth = 0)",
                    self.prosthesis_direction_deg,
                    thickness * 1e3,
                    (rs - d) * 1e3
                ),
            ));
        }
        if inside_allowed {
            // the blade's point nearest the incisor point: its end when the
            // point is not over the blade
            return Ok(self.arc_point(phi.clamp(b.start_deg, b.end_deg), rs));
        }
        if !(b.start_deg..=b.end_deg).contains(&phi) {
            return Err(Error::invalid(
                field,
                value,
                format!(
                    "an incisor point over the blade: its arc angle {phi:.1}° is outside \
                     blade.start_deg..blade.end_deg = {}..{}",
                    b.start_deg, b.end_deg
                ),
            ));
        }
        Ok(self.arc_point(phi, rs))
    }

    /// Distance from the incisor point (with a prosthesis of `thickness` m)
    /// to the posterior larynx, m.
    pub fn incisor_larynx_distance(&self, thickness: f64) -> f64 {
        dist(
            self.incisor_with_prosthesis(thickness),
            self.posterior_larynx_m,
        )
    }

    /// Unit direction of the cords, from the posterior larynx towards the
    /// anterior commissure, in (x, z).
    pub fn cords_direction(&self) -> [f64; 2] {
        // perpendicular to the incisor-larynx line, towards +z, tilted towards the incisors
        let (i, p) = (self.incisor_point_m, self.posterior_larynx_m);
        let l = dist(i, p);
        let e = [(p[0] - i[0]) / l, (p[1] - i[1]) / l];
        let n = [-e[1], e[0]]; // e rotated +90° in (x, z): towards +z for e = +x
        let t = self.cords_tilt_deg.to_radians();
        [
            n[0] * t.cos() - e[0] * t.sin(),
            n[1] * t.cos() - e[1] * t.sin(),
        ]
    }

    /// Point on the dorsum arc at angle `deg`, at radius `r`, in (x, z).
    pub fn arc_point(&self, deg: f64, r: f64) -> [f64; 2] {
        let c = self.tongue.dorsum_centre_m;
        let a = deg.to_radians();
        [c[0] + r * a.sin(), c[1] - r * a.cos()]
    }

    /// Angle of the posterior end of the dorsum, degrees.
    pub fn dorsum_end_deg(&self) -> f64 {
        self.tongue.dorsum_start_deg
            + (self.tongue.length_m / self.tongue.dorsum_radius_m).to_degrees()
    }
}

/// Distance between two (x, z) points.
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_patient_is_valid_and_round_trips_through_json() {
        let p = Patient::default();
        p.validate().unwrap();
        let back = Patient::from_json(&Patient::default_json()).unwrap();
        assert_eq!(back, p);
        assert!((dist(p.incisor_point_m, p.posterior_larynx_m) - 0.118).abs() < 1e-12);
    }

    #[test]
    fn bad_fields_are_named_with_their_range() {
        let p = Patient {
            cords_length_m: -1.0,
            ..Patient::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("cords_length_m") && e.contains("allowed"), "{e}");
        let mut p = Patient::default();
        p.tongue.elements[1] = 0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("tongue.elements[1]"));
        let mut p = Patient::default();
        p.blade.radius_m = 0.05;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("blade.radius_m"));
        let e = Patient::from_json("{\"name\": 3}").unwrap_err().to_string();
        assert!(e.contains("patient file"), "{e}");
        let e = Patient::from_json(&Patient::default_json().replace("\"name\"", "\"nmae\""))
            .unwrap_err();
        assert!(
            e.to_string().contains("nmae"),
            "unknown fields are rejected: {e}"
        );
    }

    #[test]
    fn prosthesis_moves_the_incisor_forward_and_away_from_the_larynx() {
        let p = Patient::default();
        let i = p.incisor_with_prosthesis(0.015);
        assert!((dist(i, p.incisor_point_m) - 0.015).abs() < 1e-15);
        assert!(i[1] > 0.0, "towards the anterior (+z)");
        assert!(dist(i, p.posterior_larynx_m) > 0.118);
        // paper: 13.6 cm; a 1.5 cm prosthesis from 11.8 cm reaches at most 13.3 cm
        let d = p.incisor_larynx_distance(0.015);
        assert!(
            (d - 0.13121).abs() < 1e-4,
            "13.1 cm with the default direction, got {d}"
        );
        assert!(d <= 0.118 + 0.015 + 1e-12);
        let d = p.cords_direction();
        assert!((d[0]).abs() < 1e-15 && (d[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn the_pivot_toward_the_teeth_interpolates_between_the_two_readings() {
        let p = Patient::plausible_v1();
        assert_eq!(p.blade.pivot_toward_teeth, 0.0);
        let old_default = serde_json::to_string(&Patient::plausible_v1_faded()).unwrap();
        assert!(!old_default.contains("pivot_toward_teeth"));
        // f = 0: `pivot_m` itself, bit for bit, in both cases
        for th in [0.0, 0.015] {
            assert_eq!(p.pivot_in_use(th).unwrap(), p.blade.pivot_m);
        }
        // f = 1: the carried tooth fulcrum, bit for bit
        let mut q = p.clone();
        q.blade.pivot_toward_teeth = 1.0;
        for th in [0.0, 0.015] {
            assert_eq!(
                q.pivot_in_use(th).unwrap(),
                p.tooth_pivot_point(th).unwrap()
            );
        }
        // between: angle and radius about the dorsum centre interpolated
        q.blade.pivot_toward_teeth = 0.25;
        q.validate().unwrap();
        let (a0, r0) = p.polar(p.blade.pivot_m);
        for th in [0.0, 0.015] {
            let (a1, r1) = p.polar(p.tooth_pivot_point(th).unwrap());
            let (a, r) = q.polar(q.pivot_in_use(th).unwrap());
            assert!((a - (0.75 * a0 + 0.25 * a1)).abs() < 1e-9, "{a}");
            assert!((r - (0.75 * r0 + 0.25 * r1)).abs() < 1e-12, "{r}");
        }
        // the prosthesis moves the pivot: f × the carried fulcrum's shift
        // (13.9 mm along the blade's surface for 1.5 cm at 60°)
        let carried = dist(
            p.tooth_pivot_point(0.0).unwrap(),
            p.tooth_pivot_point(0.015).unwrap(),
        );
        assert!((0.0135..0.0145).contains(&carried), "{carried}");
        let (a_e, _) = q.polar(q.pivot_in_use(0.0).unwrap());
        let (a_d, r_d) = q.polar(q.pivot_in_use(0.015).unwrap());
        let along = (a_e - a_d).to_radians() * r_d;
        assert!(
            (along - 0.25 * carried).abs() < 0.05 * carried,
            "{along} m against {carried} m"
        );
    }

    #[test]
    fn a_bad_pivot_toward_the_teeth_is_refused_naming_the_field() {
        for f in [-0.1, 1.5, f64::NAN] {
            let mut p = Patient::plausible_v1();
            p.blade.pivot_toward_teeth = f;
            let e = p.validate().unwrap_err().to_string();
            assert!(
                e.contains("blade.pivot_toward_teeth") && e.contains("[0, 1]"),
                "{e}"
            );
        }
        // with the tooth pivot as well: both place the pivot
        let mut p = Patient::plausible_v1();
        p.blade.pivot_toward_teeth = 0.5;
        p.tooth_pivot = ToothPivot::Carried;
        let e = p.validate().unwrap_err().to_string();
        assert!(
            e.contains("blade.pivot_toward_teeth") && e.contains("tooth_pivot"),
            "{e}"
        );
        // a tip inside the blade has no tooth fulcrum at f = 1; for f < 1 it
        // stands for its radial projection onto the sight-side surface
        let mut p = Patient::plausible_v1();
        p.blade.pivot_toward_teeth = 1.0;
        p.prosthesis_direction_deg = 20.0;
        p.validate().unwrap();
        let e = p.pivot_in_use(0.015).unwrap_err().to_string();
        assert!(
            e.contains("blade.pivot_toward_teeth") && e.contains("inside"),
            "{e}"
        );
        assert!(p.pivot_in_use(0.0).is_ok());
        p.blade.pivot_toward_teeth = 0.5;
        let (a_tip, _) = p.polar(p.incisor_with_prosthesis(0.015));
        let (a_h, r_h) = p.polar(p.blade.pivot_m);
        let (a, r) = p.polar(p.pivot_in_use(0.015).unwrap());
        let rs = p.blade.radius_m + p.blade.thickness_m;
        assert!((a - 0.5 * (a_h + a_tip)).abs() < 1e-9, "{a} {a_h} {a_tip}");
        assert!((r - 0.5 * (r_h + rs)).abs() < 1e-12, "{r} {r_h} {rs}");
        // a patient file that sets it round-trips
        let mut p = Patient::plausible_v1();
        p.blade.pivot_toward_teeth = 0.125;
        let back = Patient::from_json(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }
}
