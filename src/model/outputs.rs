//! The outputs of the model at one time, and how they are computed from
//! the converged state.

use super::parameters::{Field, Kind, Scalar, Value};
use super::*;
use crate::engine::problem::Configuration;
use crate::engine::rigid::RigidBody;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// The FMU output variable of a field of [`Outputs`]: name, value
/// reference, type (a Real output is continuous, the others discrete),
/// unit, display unit, lower bound and description.
#[derive(Debug, Clone, Copy)]
pub struct OutputDeclaration {
    /// FMU variable name.
    pub name: &'static str,
    /// FMU value reference.
    pub value_reference: u32,
    /// Type.
    pub kind: Kind,
    /// Unit (Real only).
    pub unit: Option<&'static str>,
    /// Display unit (Real only).
    pub display_unit: Option<&'static str>,
    /// Lower bound written in `modelDescription.xml`.
    pub min: Option<Value>,
    /// Description.
    pub description: &'static str,
}

impl OutputDeclaration {
    /// A continuous Real output.
    pub const fn real(
        name: &'static str,
        value_reference: u32,
        unit: &'static str,
        display_unit: Option<&'static str>,
        min: Option<f64>,
        description: &'static str,
    ) -> Self {
        Self {
            name,
            value_reference,
            kind: Kind::Real,
            unit: Some(unit),
            display_unit,
            min: match min {
                Some(m) => Some(Value::Real(m)),
                None => None,
            },
            description,
        }
    }

    /// A discrete (Integer or Boolean) output.
    pub const fn discrete(
        name: &'static str,
        value_reference: u32,
        kind: Kind,
        min: Option<Value>,
        description: &'static str,
    ) -> Self {
        Self {
            name,
            value_reference,
            kind,
            unit: None,
            display_unit: None,
            min,
            description,
        }
    }
}

/// One column of [`Outputs`]: its CSV (serde) name, its FMU variable name
/// (if it is an FMU output) and its unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputColumn {
    /// The serde field name: the column of `timeseries.csv`.
    pub csv: &'static str,
    /// The FMU output variable, if any.
    pub fmu: Option<&'static str>,
    /// The SI unit (Real columns).
    pub unit: Option<&'static str>,
}

/// How a field of [`Outputs`] takes part in [`Outputs::combine`]: a Real
/// is combined, a discrete value is the first operand's.
pub trait Combine: Copy {
    /// `f(self, other)` for a Real, `self` otherwise.
    fn combine(self, other: Self, f: &dyn Fn(f64, f64) -> f64) -> Self;
}

impl Combine for f64 {
    fn combine(self, other: Self, f: &dyn Fn(f64, f64) -> f64) -> Self {
        f(self, other)
    }
}

impl Combine for bool {
    fn combine(self, _: Self, _: &dyn Fn(f64, f64) -> f64) -> Self {
        self
    }
}

impl Combine for usize {
    fn combine(self, _: Self, _: &dyn Fn(f64, f64) -> f64) -> Self {
        self
    }
}

/// Declares [`Outputs`] once: the struct (its serde names are the CSV
/// columns, in field order), each FMU output's [`OutputDeclaration`],
/// [`Outputs::COLUMNS`], [`Outputs::combine`], [`Outputs::values`] and
/// [`Outputs::by_value_reference`].
macro_rules! declare_outputs {
    (@fmu) => { None };
    (@fmu $CONST:ident) => { Some(Self::$CONST.name) };
    (
        $(#[$smeta:meta])*
        pub struct $S:ident {
            $(
                $(#[$fmeta:meta])*
                $field:ident : $ty:ty [$unit:expr] $(=> $CONST:ident = $decl:expr)?,
            )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
        pub struct $S {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl $S {
            $($(
                #[doc = concat!("The FMU output of `", stringify!($field), "`.")]
                pub const $CONST: OutputDeclaration = $decl;
            )?)*

            /// Every FMU output, in field order.
            pub const FMU_OUTPUTS: &'static [OutputDeclaration] = &[$($(Self::$CONST,)?)*];

            /// Every column, in field order (= the CSV header).
            pub const COLUMNS: &'static [OutputColumn] = &[$(
                OutputColumn {
                    csv: stringify!($field),
                    fmu: declare_outputs!(@fmu $($CONST)?),
                    unit: $unit,
                },
            )*];

            /// `f(self, other)` on each continuous output (time and blade
            /// force included); the discrete outputs are `self`'s.
            pub fn combine(&self, other: &$S, f: impl Fn(f64, f64) -> f64) -> $S {
                $S {
                    $( $field: Combine::combine(self.$field, other.$field, &f), )*
                }
            }

            /// Every column's name (= the CSV header) and value, in field
            /// order: the VTU field data of a frame.
            pub fn values(&self) -> Vec<(&'static str, Scalar)> {
                vec![$( (stringify!($field), Field::to_scalar(&self.$field)), )*]
            }

            /// The value of the FMU output with value reference `vr`.
            pub fn by_value_reference(&self, vr: u32) -> Option<Scalar> {
                $($(
                    if vr == Self::$CONST.value_reference {
                        return Some(Field::to_scalar(&self.$field));
                    }
                )?)*
                None
            }
        }
    };
}

declare_outputs! {
    /// Outputs at one time. The field names (serde) are the columns of
    /// `larynx simulate`'s `timeseries.csv`, in this order.
    pub struct Outputs {
        /// Time, s.
        time_s: f64 [Some("s")],
        /// Blade load, N.
        blade_force_n: f64 [Some("N")],
        /// View of the cords, m (positive: length of cords visible), at most
        /// the anterior wall ([`crate::model::view::View::reported`]).
        view_m: f64 [Some("m")] => VIEW = OutputDeclaration::real(
            "view",
            100,
            "m",
            Some("cm"),
            None,
            "View of the vocal cords, m: signed distance from the posterior commissure to where \
             the line of sight meets the cords line (positive: length of cords visible; \
             negative: only the back of the larynx is seen), at most the anterior wall of the \
             larynx, 1 cm beyond the anterior commissure (2.8 cm for the 1.8 cm cords: a sight \
             line over the commissure ends at the wall; view_limited_by_wall), so always finite",
        ),
        /// The view exceeds the cords' length (the paper: a collapsed tongue).
        view_beyond_cords: bool [None] => VIEW_BEYOND_CORDS = OutputDeclaration::discrete(
            "view_beyond_cords",
            109,
            Kind::Boolean,
            None,
            "The line of sight passes beyond the anterior commissure (view longer than the cords: \
             the paper's collapsed tongue); also true when unobstructed",
        ),
        /// Blade rotation about its pivot, rad (positive into the tongue).
        blade_angle_rad: f64 [Some("rad")] => BLADE_ANGLE = OutputDeclaration::real(
            "blade_angle",
            103,
            "rad",
            Some("deg"),
            None,
            "Rotation of the blade about its pivot near the hyoid, rad (positive into the tongue)",
        ),
        /// Displacement of the blade's tip, m.
        blade_tip_displacement_m: f64 [Some("m")] => BLADE_TIP_DISPLACEMENT = OutputDeclaration::real(
            "blade_tip_displacement",
            101,
            "m",
            Some("cm"),
            Some(0.0),
            "Displacement of the blade tip from its initial position, m",
        ),
        /// Largest nodal displacement of the tongue, m.
        tongue_max_displacement_m: f64 [Some("m")] => TONGUE_MAX_DISPLACEMENT = OutputDeclaration::real(
            "tongue_max_displacement",
            102,
            "m",
            Some("cm"),
            Some(0.0),
            "Largest nodal displacement of the tongue, m",
        ),
        /// Total blade-tongue contact force, N.
        contact_force_n: f64 [Some("N")] => CONTACT_FORCE = OutputDeclaration::real(
            "contact_force",
            104,
            "N",
            None,
            Some(0.0),
            "Total blade-tongue contact force, N",
        ),
        /// Largest Gauss-point von Mises stress, Pa.
        max_von_mises_pa: f64 [Some("Pa")] => MAX_VON_MISES = OutputDeclaration::real(
            "max_von_mises",
            105,
            "Pa",
            Some("kPa"),
            Some(0.0),
            "Largest Gauss-point von Mises stress in the tongue, Pa",
        ),
        /// Tongue volume / initial volume.
        volume_ratio: f64 [Some("1")] => VOLUME_RATIO = OutputDeclaration::real(
            "volume_ratio",
            106,
            "1",
            None,
            Some(0.0),
            "Tongue volume over its initial volume (nearly incompressible tissue: close to 1)",
        ),
        /// Largest penetration of a tongue node into the blade, m.
        max_penetration_m: f64 [Some("m")],
        /// Newton iterations of the last step.
        newton_iterations: usize [None] => NEWTON_ITERATIONS = OutputDeclaration::discrete(
            "newton_iterations",
            107,
            Kind::Integer,
            Some(Value::Integer(0)),
            "Newton iterations of the last solved load increment",
        ),
        /// The last step converged.
        converged: bool [None] => CONVERGED = OutputDeclaration::discrete(
            "converged",
            108,
            Kind::Boolean,
            None,
            "The last load increment converged",
        ),
        /// The reported view is the anterior wall's bound, not an obstacle's
        /// tangent (unobstructed included).
        view_limited_by_wall: bool [None] => VIEW_LIMITED_BY_WALL = OutputDeclaration::discrete(
            "view_limited_by_wall",
            110,
            Kind::Boolean,
            None,
            "The line of sight passes the anterior commissure by 1 cm or more (or is \
             unobstructed): the view is the anterior wall's bound, cords length + 1 cm",
        ),
        /// Lateral rotation of the blade (yaw about the vertical through its
        /// pivot, [`crate::model::anatomy::Blade::lateral_freedom`]), rad;
        /// negative swings the proximal end to the patient's left; 0 without
        /// the lateral freedom. Last, and in `timeseries.csv` only with the
        /// lateral freedom (so that the columns of every earlier run stay).
        blade_lateral_angle_rad: f64 [Some("rad")] => BLADE_LATERAL_ANGLE = OutputDeclaration::real(
            "blade_lateral_angle",
            111,
            "rad",
            Some("deg"),
            None,
            "Lateral rotation of the blade, rad: the yaw about the vertical (z) through its pivot, \
             after the sagittal rotation blade_angle (negative: the proximal end swings to the \
             patient's left); 0 unless the patient's blade.lateral_freedom is on",
        ),
    }
}

impl Model {
    /// The blade's dofs in the current state: [θ] on a hinge, [θ, ψ]
    /// with the lateral freedom, then (t_x, t_z) with the translation.
    pub(super) fn blade_angles(&self) -> &[f64] {
        let o = 3 * self.grid_nodes();
        let bl = &self.patient.blade;
        let n = 1 + usize::from(bl.lateral_freedom) + 2 * usize::from(bl.translation.is_some());
        &self.state.u[o..o + n]
    }

    /// The blade's lateral rotation ψ (yaw about the vertical through the
    /// pivot), rad; 0 without the lateral freedom. Negative ψ swings the
    /// blade's proximal part, in front of the pivot, towards the patient's
    /// left (+y): δy ≈ ψ (x − x_pivot).
    pub fn blade_lateral_angle(&self) -> f64 {
        if self.patient.blade.lateral_freedom {
            self.blade_angles()[1]
        } else {
            0.0
        }
    }

    /// The blade's rigid body (see `blade_body_of`).
    pub(super) fn blade_body(&self) -> Result<RigidBody> {
        Self::blade_body_of(&self.patient.blade)
    }

    /// Moments about the pivot on the blade's angles (θ, then ψ with the
    /// lateral freedom), N·m, then with the translation the forces on t_x,
    /// t_z, N: (applied by the two face loads, Q = Σ
    /// (∂x/∂θ_j)·F; resisting, ∂Π/∂θ_j of everything else: contact, the
    /// incisor, springs, the torsional restraint). At equilibrium they are
    /// equal (the blade's rows of the residual).
    pub fn blade_moments(&self) -> (Vec<f64>, Vec<f64>) {
        let s = &self.solver;
        let offsets = s.body_offsets().to_vec();
        let o = offsets[0];
        let n = self.blade_angles().len();
        let cfg = converged_configuration(s, &offsets);
        let (mut applied, mut resisting) = (vec![0.0; n], vec![0.0; n]);
        for (id, i) in s.problem.interactions.iter().enumerate() {
            let dofs = i.dofs(&cfg);
            let mut e = 0.0;
            let mut f = vec![0.0; dofs.len()];
            i.evaluate(
                &cfg,
                crate::engine::problem::LocalContribution {
                    energy: &mut e,
                    force: &mut f,
                    tangent: None,
                },
            );
            for (d, v) in dofs.iter().zip(&f) {
                if (o..o + n).contains(d) {
                    if self.load_ids.contains(&id) {
                        applied[d - o] -= v;
                    } else {
                        resisting[d - o] += v;
                    }
                }
            }
        }
        (applied, resisting)
    }

    pub(super) fn compute_outputs(&self, iterations: usize, converged: bool) -> Result<Outputs> {
        let view = self.view()?;
        let cords = self.cords();
        let theta = self.blade_angle();
        let body = self.blade_body()?;
        let tip = body.point(self.blade_angles(), &self.blade_tip).x;
        let (vm_e, vr_e) = self.element_fields();
        let vm = vm_e.iter().copied().fold(0.0, f64::max);
        let (mut v, mut v0) = (0.0, 0.0);
        for (e, r) in vr_e.iter().enumerate() {
            let vol = self.solver.element_geometry(e).volume;
            v += r * vol;
            v0 += vol;
        }
        let volume = v / v0;
        let (max_u, contact, penetration) = self.with_solver(|s| {
            let nn = s.problem.mesh.n_nodes();
            let max_u = (0..nn)
                .map(|i| s.displacement(i).norm())
                .fold(0.0, f64::max);
            let offsets = s.body_offsets().to_vec();
            let cfg = converged_configuration(s, &offsets);
            let mut contact = 0.0;
            let mut pen: f64 = 0.0;
            for c in &self.contacts {
                let g = c.gap(&cfg);
                contact += g.force;
                if g.gap.is_finite() {
                    pen = pen.max(-g.gap);
                }
            }
            (max_u, contact, pen)
        });
        Ok(Outputs {
            time_s: self.state.time,
            blade_force_n: self.state.force,
            view_m: view.reported(&cords),
            view_beyond_cords: view.beyond_cords,
            view_limited_by_wall: view.limited_by_wall(&cords),
            blade_angle_rad: theta,
            blade_lateral_angle_rad: self.blade_lateral_angle(),
            blade_tip_displacement_m: (tip - self.blade_tip).norm(),
            tongue_max_displacement_m: max_u,
            contact_force_n: contact,
            max_von_mises_pa: vm,
            volume_ratio: volume,
            max_penetration_m: penetration.max(0.0),
            newton_iterations: iterations,
            converged,
        })
    }
}

/// The solver's converged state as a configuration outside an increment
/// (`u_old` = `u`, Δt = 0, so rate-dependent interactions such as friction
/// contribute no rate): what the outputs and the blade's moments evaluate.
pub(crate) fn converged_configuration<'a>(
    s: &'a Solver,
    offsets: &'a [usize],
) -> Configuration<'a> {
    Configuration {
        time: s.time,
        mesh: &s.problem.mesh,
        bodies: &s.problem.bodies,
        u: &s.u,
        body_offsets: offsets,
        u_old: &s.u,
        dt: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::anatomy::Patient;
    use crate::model::{ModelParameters, Scalar};
    use nalgebra::Vector2;

    fn finite(o: &Outputs, what: &str) {
        for (name, v) in o.values() {
            if let Scalar::Real(x) = v {
                assert!(x.is_finite(), "{what}: {name} = {x}");
            }
        }
    }

    /// Every output is finite over blade angles from 0 (no load) to the
    /// paper's largest force (52 N) in the easy and the difficult case, and
    /// for eye points moved from 1 cm posterior to 3 cm anterior of the
    /// incisor point, down to a sight line that no obstacle obstructs (the
    /// eye 2 mm from the middle of the cords): there the view is the
    /// anterior wall's bound L + 1 cm, flagged; elsewhere it is at most that.
    #[test]
    fn every_output_is_finite_including_an_unobstructed_view() {
        let (mut obstructed, mut unobstructed) = (0, 0);
        for prosthesis in [0.0, 0.015] {
            let p = ModelParameters {
                prosthesis_thickness_m: prosthesis,
                ..ModelParameters::default()
            };
            let mut m = Model::new(Patient::default(), p).unwrap();
            finite(m.outputs(), "initial");
            for (k, f) in [10.0, 35.0, 52.0].into_iter().enumerate() {
                let o = *m.step(1.0 + k as f64, f).unwrap();
                finite(&o, &format!("prosthesis {prosthesis}, {f} N"));
                assert!(o.blade_angle_rad > 0.0);
                let cords = m.cords();
                let incisor = m.incisor;
                let mid = cords.point(0.5 * cords.length);
                let perp = Vector2::new(-cords.direction.y, cords.direction.x);
                let towards = if perp.dot(&(Vector2::new(incisor[0], incisor[1]) - mid)) > 0.0 {
                    perp
                } else {
                    -perp
                };
                let near = mid + towards * 0.002;
                let eyes = [
                    [incisor[0], incisor[1] - 0.01],
                    incisor,
                    [incisor[0], incisor[1] + 0.01],
                    [incisor[0], incisor[1] + 0.03],
                    [near.x, near.y],
                ];
                for eye in eyes {
                    m.incisor = eye;
                    let view = m.view().unwrap();
                    let o = m.compute_outputs(o.newton_iterations, true).unwrap();
                    finite(&o, &format!("prosthesis {prosthesis}, {f} N, eye {eye:?}"));
                    assert!(o.view_m <= cords.wall());
                    assert_eq!(o.view_m, view.view.min(cords.wall()));
                    if view.unobstructed {
                        unobstructed += 1;
                        assert!(view.view.is_infinite());
                        assert_eq!(
                            o.view_m,
                            cords.length + crate::model::view::ANTERIOR_WALL_DISTANCE
                        );
                        assert!(o.view_limited_by_wall && o.view_beyond_cords);
                    } else {
                        obstructed += 1;
                        assert_eq!(o.view_limited_by_wall, view.view >= cords.wall());
                    }
                }
                m.incisor = incisor;
            }
        }
        assert!(
            obstructed > 0 && unobstructed > 0,
            "{obstructed} obstructed, {unobstructed} unobstructed"
        );
    }
}
