//! The outputs of the model at one time, and how they are computed from
//! the converged state.

use super::*;
use crate::engine::problem::Configuration;
use crate::engine::rigid::RigidBody;
use crate::error::Result;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Outputs at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Outputs {
    /// Time, s.
    pub time_s: f64,
    /// Blade load, N.
    pub blade_force_n: f64,
    /// View of the cords, m (positive: length of cords visible).
    pub view_m: f64,
    /// The view exceeds the cords' length (the paper: a collapsed tongue).
    pub view_beyond_cords: bool,
    /// Blade rotation about its pivot, rad (positive into the tongue).
    pub blade_angle_rad: f64,
    /// Displacement of the blade's tip, m.
    pub blade_tip_displacement_m: f64,
    /// Largest nodal displacement of the tongue, m.
    pub tongue_max_displacement_m: f64,
    /// Total blade-tongue contact force, N.
    pub contact_force_n: f64,
    /// Largest Gauss-point von Mises stress, Pa.
    pub max_von_mises_pa: f64,
    /// Tongue volume / initial volume.
    pub volume_ratio: f64,
    /// Largest penetration of a tongue node into the blade, m.
    pub max_penetration_m: f64,
    /// Newton iterations of the last step.
    pub newton_iterations: usize,
    /// The last step converged.
    pub converged: bool,
}

impl Outputs {
    /// `f(self, other)` on each continuous output (time and blade force
    /// included); the discrete outputs are `self`'s.
    pub(super) fn combine(&self, other: &Outputs, f: impl Fn(f64, f64) -> f64) -> Outputs {
        Outputs {
            time_s: f(self.time_s, other.time_s),
            blade_force_n: f(self.blade_force_n, other.blade_force_n),
            view_m: f(self.view_m, other.view_m),
            blade_angle_rad: f(self.blade_angle_rad, other.blade_angle_rad),
            blade_tip_displacement_m: f(
                self.blade_tip_displacement_m,
                other.blade_tip_displacement_m,
            ),
            tongue_max_displacement_m: f(
                self.tongue_max_displacement_m,
                other.tongue_max_displacement_m,
            ),
            contact_force_n: f(self.contact_force_n, other.contact_force_n),
            max_von_mises_pa: f(self.max_von_mises_pa, other.max_von_mises_pa),
            volume_ratio: f(self.volume_ratio, other.volume_ratio),
            max_penetration_m: f(self.max_penetration_m, other.max_penetration_m),
            ..*self
        }
    }
}

impl Model {
    pub(super) fn compute_outputs(&self, iterations: usize, converged: bool) -> Result<Outputs> {
        let view = self.view()?;
        let theta = self.blade_angle();
        let bl = &self.patient.blade;
        let body = RigidBody::new("blade", p3(bl.pivot_m), vec![Vector3::y()])?;
        let tip = body.point(&[theta], &self.blade_tip).x;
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
            let cfg = Configuration {
                time: s.time,
                mesh: &s.problem.mesh,
                bodies: &s.problem.bodies,
                u: &s.u,
                body_offsets: &offsets,
            };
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
            view_m: view.view,
            view_beyond_cords: view.beyond_cords,
            blade_angle_rad: theta,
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
