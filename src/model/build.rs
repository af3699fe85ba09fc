//! Building the model: the tongue mesh, the boundary conditions of the
//! paper's §3, the blade, its loads and contacts.

use super::*;
use crate::engine::contact::{ArcContact, ContactPoint, FrictionalArcContact, PlaneContact, Side};
use crate::engine::element::Formulation;
use crate::engine::mesh::{Mesh, Point, StructuredBlock};
use crate::engine::problem::{
    Anchor, BodyForce, Curve, Dirichlet, Interaction, Problem, Spring, SpringKind,
};
use crate::engine::reference_cell::{gauss_legendre, quad_shape};
use crate::engine::rigid::{BodyDiagnostics, RigidBody, TorsionalDamper, TorsionalSpring};
use crate::engine::solver::{Solver, SolverSettings};
use crate::error::{Error, Result};
use crate::model::anatomy::{dist, Patient, ToothPivot};
use crate::model::outputs::converged_configuration;
use nalgebra::Vector3;
use std::sync::Arc;

/// C¹ smoothstep: 0 for s ≤ 0, 1 for s ≥ 1, 3s² − 2s³ between.
fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl Model {
    /// Builds the model for a patient and parameters, at t = 0 unloaded.
    pub fn new(mut patient: Patient, params: ModelParameters) -> Result<Self> {
        patient.validate()?;
        params.validate()?;
        // The prototype difficult case (docs/difficult-case.md): the pivot
        // on the top, under the incisor point in use, so that a prosthesis
        // moves the blade's fulcrum.
        // With `blade.pivot_toward_teeth` = f > 0 (exclusive with
        // `tooth_pivot`, checked by validate): the pivot between the paper's
        // two readings, f of the way from `blade.pivot_m` (hyoid) to the
        // fulcrum under the incisor point in use (top), so the prosthesis
        // moves it f × the carried shift (issue 10).
        match patient.tooth_pivot {
            ToothPivot::Off => {
                patient.blade.pivot_m = patient.pivot_in_use(params.incisor_thickness_m())?
            }
            ToothPivot::Carried => {
                patient.blade.pivot_m = patient.tooth_pivot_point(params.incisor_thickness_m())?
            }
            ToothPivot::Fixed => patient.blade.pivot_m = patient.tooth_pivot_point(0.0)?,
        }
        let t = &patient.tongue;
        let r = params.mesh_refinement;
        let n = t.elements.map(|c| c * r);
        let grid = Grid { n };
        let (phi0, phi1) = (t.dorsum_start_deg, patient.dorsum_end_deg());
        let mesh = tongue_mesh(&patient, r)?;
        let material = params.material()?;
        let mut problem = Problem::new(mesh, material);
        problem.formulation = Formulation::MeanDilatation;
        let frac = |a: usize, b: usize| a as f64 / b as f64;
        let eps = 1e-9;
        // Tongue-mandible attachment: the genioglossus region of the front
        // face and the lateral regions, in the patient frame's coordinates.
        let (fixed, held) = attachment(&patient, &problem.mesh.nodes, r);
        if !fixed.is_empty() {
            problem.dirichlet.push(Dirichlet::fixed(&fixed, &[0, 1, 2]));
        }
        for &(id, k) in &held {
            let x = problem.mesh.nodes[id];
            problem.add(Spring {
                a: Anchor::Ground(x),
                b: Anchor::Node(id),
                stiffness: k,
                kind: SpringKind::Linear,
            });
        }
        // Ligament from the condyles to the posterior lateral dorsum (with
        // the added stiffness of the parameters).
        let lig = &patient.ligament;
        let lig_stiffness = lig.stiffness_n_per_m + params.added_ligament_stiffness_n_per_m;
        for (j, side) in [(0, -1.0), (n[1], 1.0)] {
            let nodes: Vec<usize> = (0..=n[0])
                .filter(|&i| frac(i, n[0]) >= lig.attach_from_fraction - eps)
                .map(|i| grid.id(i, j, 0))
                .collect();
            let condyle = Point::new(lig.condyle_m[0], side * lig.condyle_m[1], lig.condyle_m[2]);
            for &node in &nodes {
                if lig_stiffness > 0.0 {
                    problem.add(Spring {
                        a: Anchor::Ground(condyle),
                        b: Anchor::Node(node),
                        stiffness: lig_stiffness / nodes.len() as f64,
                        kind: SpringKind::Axial { rest_length: None },
                    });
                }
            }
        }
        // Mandible floor below the base.
        let base = floor_penalties(&patient, &problem.mesh.nodes, r);
        let z_floor = base
            .iter()
            .map(|&(b, _)| problem.mesh.nodes[b].z)
            .fold(f64::MIN, f64::max)
            + patient.mandible.clearance_m;
        for &(b, penalty) in &base {
            problem.add(PlaneContact {
                node: b,
                point: Point::new(0.0, 0.0, z_floor),
                normal: -Vector3::z(),
                penalty,
            });
        }
        // The blade.
        let bl = &patient.blade;
        // a hinge about y, or with the lateral freedom y then the yaw about z
        problem.bodies.push(Self::blade_body_of(bl)?);
        if bl.lateral_freedom && bl.lateral_restraint_n_m_per_rad > 0.0 {
            problem.add(TorsionalSpring {
                body: 0,
                axis: 1,
                stiffness: bl.lateral_restraint_n_m_per_rad,
            });
        }
        if bl.lateral_freedom && bl.lateral_damping_n_m_s_per_rad > 0.0 {
            problem.add(TorsionalDamper {
                body: 0,
                axis: 1,
                damping: bl.lateral_damping_n_m_s_per_rad,
            });
        }
        // The hand's restraint of a translating blade (Blade::translation):
        // ψ = ½ k_h |x_H(q) − H|², a linear spring from the ground point H to
        // the blade's body point H (at the pivot: ½ k_h |t|²).
        if let Some(tr) = &bl.translation {
            let h = p3(tr.handle_point_m.unwrap_or(bl.pivot_m));
            problem.add(Spring {
                a: Anchor::Ground(h),
                b: Anchor::Body { body: 0, point: h },
                stiffness: tr.hand_stiffness_n_per_m,
                kind: SpringKind::Linear,
            });
        }
        let centre = p3(t.dorsum_centre_m);
        let range = (bl.start_deg.to_radians(), bl.end_deg.to_radians());
        let node_penalty = bl.contact_penalty_n_per_m / (r * r) as f64;
        let dorsum = |point: ContactPoint, penalty: f64| ArcContact {
            point,
            body: 0,
            centre,
            radius: bl.radius_m,
            range,
            half_width: 0.5 * bl.width_m,
            side: Side::Inside,
            penalty,
            edge_band: bl.contact_edge_band_m,
            smoothing: bl.contact_smoothing_m,
        };
        let mut contacts = vec![];
        let q = bl.contact_face_points;
        if q == 0 {
            // the dorsum's nodes
            for i in 0..=n[0] {
                for j in 0..=n[1] {
                    contacts.push(dorsum(ContactPoint::Node(grid.id(i, j, 0)), node_penalty));
                }
            }
        } else {
            // q × q Gauss points on each dorsum face, each with the penalty
            // of its share w_a w_b / 4 of the face (a face is one node's
            // tributary area), so that the total stiffness is the nodes'
            let (gp, gw) = gauss_legendre(q).ok_or_else(|| {
                Error::invalid("blade.contact_face_points", q as f64, "0 (nodes) or 1 to 4")
            })?;
            for i in 0..n[0] {
                for j in 0..n[1] {
                    let nodes = grid.face(i, j, 0);
                    for (a, &xi) in gp.iter().enumerate() {
                        for (b, &eta) in gp.iter().enumerate() {
                            let shape = quad_shape(xi, eta);
                            contacts.push(dorsum(
                                ContactPoint::Face { nodes, shape },
                                node_penalty * gw[a] * gw[b] / 4.0,
                            ));
                        }
                    }
                }
            }
        }
        // Blade-tongue friction (μ > 0 only, so that the frictionless model
        // is the same problem as without the option, bit for bit).
        let mu = params.blade_friction_coefficient;
        if mu > 0.0 && q > 0 {
            return Err(Error::invalid(
                "blade_friction_coefficient",
                mu,
                "0 with contact over the dorsum's faces (blade.contact_face_points > 0); \
                 friction acts on node contact only",
            ));
        }
        for c in &contacts {
            if mu > 0.0 {
                problem.add(FrictionalArcContact {
                    contact: c.clone(),
                    coefficient: mu,
                    regularisation_velocity: params.friction_regularisation_velocity,
                });
            } else {
                problem.add(c.clone());
            }
        }
        // The incisor point in use: the prosthesis tip, moved by the
        // incisor offset (both along the prosthesis direction).
        let thickness = params.incisor_thickness_m();
        let incisor = patient.incisor_with_prosthesis(thickness);
        let incisor_contact = |point: [f64; 2]| incisor_arc_contact(&patient, point);
        let incisor_id = problem.interactions.len();
        problem.add(incisor_contact(incisor));
        // Seven low-stiffness axial springs from the blade edges to the
        // tongue periphery: alternately at −y and +y, or (symmetric) a pair
        // of half stiffness at ±y at each station.
        let (lo, hi) = ((0, -0.5 * bl.width_m), (n[1], 0.5 * bl.width_m));
        for s in 0..bl.springs {
            let f = (s as f64 + 0.5) / bl.springs as f64;
            let i = ((f * n[0] as f64).round() as usize).min(n[0]);
            let (sides, stiffness) = if bl.symmetric_edge_springs {
                (vec![lo, hi], 0.5 * bl.spring_stiffness_n_per_m)
            } else if s % 2 == 0 {
                (vec![lo], bl.spring_stiffness_n_per_m)
            } else {
                (vec![hi], bl.spring_stiffness_n_per_m)
            };
            let phi = phi0 + (phi1 - phi0) * frac(i, n[0]);
            let bp = patient.arc_point(phi, bl.radius_m);
            if stiffness > 0.0 {
                for (j, y) in sides {
                    problem.add(Spring {
                        a: Anchor::Body {
                            body: 0,
                            point: Point::new(bp[0], y, bp[1]),
                        },
                        b: Anchor::Node(grid.id(i, j, 0)),
                        stiffness,
                        kind: SpringKind::Axial { rest_length: None },
                    });
                }
            }
        }
        // Two follower face loads on the middle of the blade, normal to its
        // face, tilted by the lateral angle α towards the patient's left:
        // cos α n + sin α y (exactly n for α = 0).
        let mut load_ids = [0; 2];
        let mut load_dirs = [Vector3::zeros(); 2];
        let mut load_points = [Point::zeros(); 2];
        let alpha = bl.load_lateral_deg.to_radians();
        for (k, &deg) in bl.load_points_deg.iter().enumerate() {
            let q = p3(patient.arc_point(deg, bl.radius_m));
            let mut dir = (centre - q).normalize();
            if alpha != 0.0 {
                dir = dir * alpha.cos() + Vector3::y() * alpha.sin();
            }
            load_ids[k] = problem.interactions.len();
            load_dirs[k] = dir;
            load_points[k] = q;
            problem.add(BodyForce {
                body: 0,
                point: q,
                force: dir * 0.5,
                follower: true,
                curve: Curve::constant(),
            });
        }
        let blade_tip = p3(patient.arc_point(bl.end_deg, bl.radius_m));
        let settings = SolverSettings {
            residual_tolerance: 1e-8,
            // The kept factorisation (Cholesky, or LU with friction's
            // unsymmetric tangent) is part of a snapshot, serialised too, so
            // it is reused across increments with and without friction.
            ..SolverSettings::quasi_newton()
        };
        let mut solver = Solver::new(problem, settings)?;
        // zero load to start
        Self::set_load(
            &mut solver,
            load_ids,
            load_dirs,
            load_points,
            (0.0, 0.0),
            (1.0, 0.0),
        );
        // The difficult case: a prosthesis tip that reaches into the blade's
        // unloaded position pushes the blade, inserted under it, into the
        // tongue before any load (the tongue starts pre-compressed and the
        // blade's range is limited). The tip is moved out from the bare
        // incisor edge (which the validation keeps clear of the blade) in
        // steps of at most 1 mm, each an equilibrium at t = 0 (zero-time
        // steps: blade friction, a rate over Δt > 0, is off during the
        // insertion). The same for an incisor offset that moves the incisor
        // point into the blade.
        let depth = bl.radius_m + bl.thickness_m - dist(incisor, t.dorsum_centre_m);
        if thickness != 0.0 && depth > 0.0 {
            let steps = ((thickness.abs() / 1e-3).ceil() as usize).max(2);
            let field = if params.incisor_offset_m == 0.0 {
                ModelParameters::PROSTHESIS_THICKNESS.name
            } else {
                "prosthesis_thickness + incisor_offset"
            };
            for k in 1..=steps {
                let s = k as f64 / steps as f64;
                let tip = patient.incisor_with_prosthesis(s * thickness);
                solver.problem.interactions[incisor_id] = Arc::new(incisor_contact(tip));
                solver.advance(0.0).map_err(|e| {
                    Error::invalid(
                        field,
                        thickness,
                        format!(
                            "a prosthesis under which the blade can be inserted: with \
                             prosthesis_direction_deg = {} the tip reaches {:.1} mm into \
                             the unloaded blade and the tongue does not give way to it \
                             ({e})",
                            patient.prosthesis_direction_deg,
                            depth * 1e3
                        ),
                    )
                })?;
                solver.commit();
            }
        }
        let state = State {
            time: 0.0,
            scales: solver.convergence_scales(),
            step_start: 0.0,
            force: 0.0,
            u: solver.u.clone(),
            history: solver.history().to_vec(),
            linearisation: None,
            past_cords_since: None,
        };
        let mut m = Self {
            patient,
            params,
            solver,
            state,
            grid,
            incisor,
            load_ids,
            load_dirs,
            load_points,
            contacts,
            blade_tip,
            outputs: Outputs::default(),
            linearised: LinearisedStepping::default(),
        };
        m.outputs = m.compute_outputs(0, true)?;
        Ok(m)
    }

    /// The forces on the blade's fixed point of rotation and on the upper
    /// teeth in the current state (the prototype difficult case,
    /// docs/difficult-case.md). Without friction the blade takes the two
    /// face loads **F**_k (followers, **R**(θ) **d**_k F/2), the tongue's
    /// contact forces f_i **n**_i (**n**_i the outward radial direction from
    /// the rotated dorsum centre **c**(θ) through node i), the incisor
    /// point's contact force −f_I **n**_I, and the pivot's reaction **R**;
    /// the seven 10 N/m springs (≲ 0.05 N) are left out. Equilibrium of
    /// forces gives **R** = −(Σ**F**_k + Σ f_i **n**_i − f_I **n**_I).
    pub fn blade_reactions(&self) -> Result<BladeReactions> {
        let body = self.blade_body()?;
        let angles = self.blade_angles().to_vec();
        let bl = &self.patient.blade;
        let centre = body
            .point(&angles, &p3(self.patient.tongue.dorsum_centre_m))
            .x;
        // the pivot where it is now (p + t with the translation)
        let p = body.point(&angles, &p3(bl.pivot_m)).x;
        // the y moment about the pivot of a force f at x
        let moment = |x: Point, f: Vector3<f64>| (x - p).cross(&f).y;
        let mut sum = Vector3::zeros();
        let mut load_moment = 0.0;
        for k in 0..2 {
            let f = body.direction(&angles, &self.load_dirs[k]).x * (0.5 * self.state.force);
            sum += f;
            load_moment += moment(body.point(&angles, &self.load_points[k]).x, f);
        }
        let incisor = incisor_arc_contact(&self.patient, self.incisor);
        let tongue = self.with_solver(|s| {
            let offsets = s.body_offsets().to_vec();
            let cfg = converged_configuration(s, &offsets);
            if bl.translation.is_some() {
                // a translating blade: the exact generalised forces of each
                // contact on the blade's dofs [θ(, ψ), t_x, t_z], −∂ψ/∂q
                // (the band terms ½ k g² ∇w included): the force on the
                // blade from the t rows, its moment about the moving pivot
                // p + t from the θ row
                let na = body.n_angles();
                let on_blade = |c: &ArcContact| -> (Vector3<f64>, f64) {
                    let dofs = c.dofs(&cfg);
                    let np = dofs.len() - body.n_dofs();
                    let mut e = 0.0;
                    let mut f = vec![0.0; dofs.len()];
                    c.evaluate(
                        &cfg,
                        crate::engine::problem::LocalContribution {
                            energy: &mut e,
                            force: &mut f,
                            tangent: None,
                        },
                    );
                    (-Vector3::new(f[np + na], 0.0, f[np + na + 1]), -f[np])
                };
                let (mut tongue, mut m) = (Vector3::zeros(), 0.0);
                for c in &self.contacts {
                    let (f, mc) = on_blade(c);
                    tongue += f;
                    m += mc;
                }
                let (f, mc) = on_blade(&incisor);
                return (tongue, f, m + mc);
            }
            let mut tongue = Vector3::zeros();
            let mut m = 0.0;
            for c in &self.contacts {
                let g = c.gap(&cfg);
                if g.force > 0.0 {
                    // radial in the sagittal plane (the arc is a cylinder about y)
                    let x = c.point.position(cfg.mesh, cfg.u);
                    let mut d = x - centre;
                    d.y = 0.0;
                    let f = d.normalize() * g.force;
                    tongue += f;
                    m += moment(x, f);
                }
            }
            let f = -(p3(self.incisor) - centre).normalize() * incisor.gap(&cfg).force;
            m += moment(p3(self.incisor), f);
            (tongue, f, m)
        });
        let (tongue, tooth, contact_moment) = tongue;
        let pivot = -(sum + tongue + tooth);
        // the hand's spring force on the blade at x_H, −k_h (x_H − H)
        let mut hand = Vector3::zeros();
        let mut hand_moment = 0.0;
        if let Some(tr) = &bl.translation {
            let h = p3(tr.handle_point_m.unwrap_or(bl.pivot_m));
            let xh = body.point(&angles, &h).x;
            hand = -(xh - h) * tr.hand_stiffness_n_per_m;
            hand_moment = moment(xh, hand);
        }
        // inward at the pivot: from the pivot towards the rotated centre
        let inward = (centre - p).normalize();
        // where the incisor point sits on the sight-side arc, in the body
        // frame: ξ = p₀ + Rᵀ(I − p₀ − t), φ = atan2(d_x, −d_z), d = ξ − c₀
        let p0 = p3(bl.pivot_m);
        let xi = p0
            + body
                .rotation(&angles)
                .tr_mul(&(p3(self.incisor) - p0 - body.translation(&angles)));
        let d = xi - p3(self.patient.tongue.dorsum_centre_m);
        let incisor_arc_deg = d.x.atan2(-d.z).to_degrees();
        let incisor_gap_m = (d.x * d.x + d.z * d.z).sqrt() - (bl.radius_m + bl.thickness_m);
        Ok(BladeReactions {
            pivot_n: [pivot.x, pivot.z],
            pivot_pressing_n: pivot.dot(&inward),
            incisor_contact_n: tooth.norm(),
            tongue_n: [tongue.x, tongue.z],
            load_moment_n_m: load_moment,
            moment_residual_n_m: load_moment + contact_moment + hand_moment,
            hand_n: [hand.x, hand.z],
            incisor_n: [tooth.x, tooth.z],
            incisor_arc_deg,
            incisor_gap_m,
        })
    }

    /// The blade's rigid body: a hinge about **y** through the pivot, or
    /// with [`crate::model::anatomy::Blade::lateral_freedom`] the axes **y**
    /// then **z**, **R** = **R**(**y**, θ) **R**(**z**, ψ) (θ the sagittal
    /// `blade_angle`, ψ the yaw `blade_lateral_angle`); with
    /// [`crate::model::anatomy::Blade::translation`] the translations
    /// t_x, t_z along **x** and **z** after the angles.
    pub(crate) fn blade_body_of(bl: &crate::model::anatomy::Blade) -> Result<RigidBody> {
        let axes = if bl.lateral_freedom {
            vec![Vector3::y(), Vector3::z()]
        } else {
            vec![Vector3::y()]
        };
        let body = RigidBody::new("blade", p3(bl.pivot_m), axes)?;
        if bl.translation.is_some() {
            body.with_translations(vec![Vector3::x(), Vector3::z()])
        } else {
            Ok(body)
        }
    }

    /// The blade's sagittal translation (t_x, t_z), m: zero without
    /// [`crate::model::anatomy::Blade::translation`].
    pub fn blade_translation(&self) -> [f64; 2] {
        let q = self.blade_angles();
        if self.patient.blade.translation.is_some() {
            let n = q.len();
            [q[n - 2], q[n - 1]]
        } else {
            [0.0, 0.0]
        }
    }

    pub(super) fn set_load(
        solver: &mut Solver,
        ids: [usize; 2],
        dirs: [Vector3<f64>; 2],
        points: [Point; 2],
        a: (f64, f64),
        b: (f64, f64),
    ) {
        let curve = if b.0 > a.0 {
            Curve { points: vec![a, b] }
        } else {
            Curve {
                points: vec![(a.0, b.1)],
            }
        };
        for k in 0..2 {
            solver.problem.interactions[ids[k]] = Arc::new(BodyForce {
                body: 0,
                point: points[k],
                force: dirs[k] * 0.5,
                follower: true,
                curve: curve.clone(),
            });
        }
    }
}

impl Model {
    /// Diagnostics of the blade's equilibrium at the current (converged)
    /// state: the residual and the blade's moment residuals, the condensed
    /// stiffness of its angles (θ, then ψ with the lateral freedom) and how
    /// the tongue-blade contact carries the load (see
    /// [`BodyDiagnostics`]). It factorises the tangent at the state, so a
    /// quasi-Newton run re-forms its tangent at the next increment (the
    /// path then differs from an undiagnosed run within the tolerances).
    pub fn blade_diagnostics(&mut self) -> Result<BodyDiagnostics> {
        let (mut applied, mut resisting) = self.blade_moments();
        // the angles only (a translating blade's forces follow them)
        let nb = self.blade_body()?.n_angles();
        applied.truncate(nb);
        resisting.truncate(nb);
        let moment_residual: Vec<f64> =
            applied.iter().zip(&resisting).map(|(a, r)| a - r).collect();
        let norms = self.solver.assemble_tangent()?;
        let o = self.solver.body_offsets()[0];
        // C_ij = δθ_i for a unit moment on angle j
        let mut c = vec![0.0; nb * nb];
        for j in 0..nb {
            let mut df = vec![0.0; self.solver.u.len()];
            df[o + j] = 1.0;
            let du = self.solver.linear_response(0.0, &df)?;
            for i in 0..nb {
                c[i * nb + j] = du[o + i];
            }
        }
        let condensed_stiffness = match nb {
            1 => vec![1.0 / c[0]],
            _ => {
                let det = c[0] * c[3] - c[1] * c[2];
                vec![c[3] / det, -c[1] / det, -c[2] / det, c[0] / det]
            }
        };
        let s = &self.solver;
        let offsets = s.body_offsets().to_vec();
        let cfg = converged_configuration(s, &offsets);
        let body = &s.problem.bodies[0];
        let rot = body.rotation(cfg.body_angles(0));
        let mut d = BodyDiagnostics {
            residual: norms.residual,
            applied_moment: applied,
            moment_residual,
            condensed_stiffness,
            active: 0,
            in_band: 0,
            min_weight: 1.0,
            contact_force: 0.0,
            band_force: 0.0,
            force_centre_y: 0.0,
        };
        for ct in &self.contacts {
            let g = ct.gap(&cfg);
            if !(g.gap <= 0.0) {
                continue;
            }
            d.active += 1;
            d.contact_force += g.force;
            if g.weight < 1.0 {
                d.in_band += 1;
                d.band_force += g.force;
                d.min_weight = d.min_weight.min(g.weight);
            }
            let t = body.translation(cfg.body_angles(0));
            let x = ct.point.position(cfg.mesh, cfg.u);
            let xi = body.pivot + rot.tr_mul(&(x - body.pivot - t));
            d.force_centre_y += g.force * xi.y;
        }
        if d.contact_force > 0.0 {
            d.force_centre_y /= d.contact_force;
        }
        Ok(d)
    }
}

/// The forces on the blade ([`Model::blade_reactions`]), N, in (x, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BladeReactions {
    /// The pivot's reaction on the blade **R**.
    pub pivot_n: [f64; 2],
    /// **R** · (**c**(θ) − **P**)/|**c**(θ) − **P**|: its component towards
    /// the dorsum centre. With the pivot under the teeth
    /// ([`crate::model::anatomy::Patient::tooth_pivot`]),
    /// positive means the teeth push the blade (a contact could carry it),
    /// negative that they would have to pull it (only a hinge can).
    pub pivot_pressing_n: f64,
    /// The incisor point's contact force (the penalty obstacle against the
    /// sight-side surface, active at every increment), magnitude.
    pub incisor_contact_n: f64,
    /// The tongue's resultant contact force on the blade.
    pub tongue_n: [f64; 2],
    /// The face loads' moment about the pivot, M = Σ ((**x**_k − **P**) × **F**_k)·**y**, N·m.
    pub load_moment_n_m: f64,
    /// The moment of all the forces above about the pivot, N·m: zero at
    /// equilibrium up to the springs' moment and the solver's tolerance (a
    /// check of the reaction's bookkeeping; with the translation it includes
    /// the hand's moment).
    pub moment_residual_n_m: f64,
    /// The hand's spring force on a translating blade
    /// ([`crate::model::anatomy::Blade::translation`]), −k_h (**x**_H − **H**);
    /// zero without it. With the translation the pivot is free, so
    /// `pivot_n` (what the other forces leave unbalanced) must equal it up to
    /// the seven springs' force.
    pub hand_n: [f64; 2],
    /// The incisor point's contact force on the blade (x, z), N: radial
    /// through the arc's centre without the translation; with it, the
    /// exact −∂ψ/∂t of the penalty (the edge band's tangential term
    /// included). A unilateral contact pushes the blade away from the
    /// tooth, towards the dorsum centre.
    pub incisor_n: [f64; 2],
    /// Where the incisor point in use sits along the blade: its angle on
    /// the sight-side arc in the blade's frame, degrees (the blade spans
    /// [`crate::model::anatomy::Blade::start_deg`] to `end_deg`; within the
    /// edge band of the start the tooth contact fades, and below the start
    /// the blade has slid off the teeth).
    pub incisor_arc_deg: f64,
    /// The incisor point's radial gap to the sight-side surface, m
    /// (negative: the penalty's penetration).
    pub incisor_gap_m: f64,
}

/// The contact of the blade's sight-side surface (radius + thickness about
/// the dorsum centre, over the blade's angular range) with the fixed point
/// `point` (the incisor point or the prosthesis tip): the model's
/// interaction, and the one [`Model::blade_reactions`] evaluates.
fn incisor_arc_contact(patient: &Patient, point: [f64; 2]) -> ArcContact {
    let bl = &patient.blade;
    ArcContact {
        point: ContactPoint::Ground(p3(point)),
        body: 0,
        centre: p3(patient.tongue.dorsum_centre_m),
        radius: bl.radius_m + bl.thickness_m,
        range: (bl.start_deg.to_radians(), bl.end_deg.to_radians()),
        half_width: f64::INFINITY,
        side: Side::Outside,
        penalty: bl.incisor_penalty_n_per_m,
        edge_band: bl.contact_edge_band_m,
        smoothing: bl.contact_smoothing_m,
    }
}

/// The tongue block at mesh refinement `r`: `tongue.elements` × r bricks,
/// mapped from the unit cube onto the dorsum arc (p.z = 0), the straight
/// base (p.z = 1) and the width (y).
fn tongue_mesh(patient: &Patient, r: usize) -> Result<Mesh> {
    let t = &patient.tongue;
    let n = t.elements.map(|c| c * r);
    let (phi0, phi1) = (t.dorsum_start_deg, patient.dorsum_end_deg());
    let pt = patient.clone();
    let width = t.width_m;
    StructuredBlock::mapped(n, move |p| {
        let phi = phi0 + (phi1 - phi0) * p.x;
        let d = pt.arc_point(phi, pt.tongue.dorsum_radius_m);
        let (ba, bp) = (pt.tongue.base_anterior_m, pt.tongue.base_posterior_m);
        let b = [ba[0] + (bp[0] - ba[0]) * p.x, ba[1] + (bp[1] - ba[1]) * p.x];
        Point::new(
            d[0] + (b[0] - d[0]) * p.z,
            (p.y - 0.5) * width,
            d[1] + (b[1] - d[1]) * p.z,
        )
    })
    .build()
    .map_err(|e| {
        Error::invalid(
            "tongue geometry",
            e,
            "a tongue block with positive Jacobians",
        )
    })
}

/// One bilinear face quad of the tongue block, corners `ids` in cyclic
/// order (ξ, η) = (0, 0), (1, 0), (1, 1), (0, 1): adds to `out[id]` the
/// consistent nodal integral k ∫_quad N_id(x) w(x) dA, by the midpoint rule
/// on S × S sub-squares (S = 16), with x(ξ, η) = Σ N_a x_a and
/// dA = |∂x/∂ξ × ∂x/∂η| dξ dη. Σ_a N_a = 1, so the sum over the corners is
/// k ∫_quad w dA.
fn integrate_face_quad(
    nodes: &[Point],
    ids: [usize; 4],
    k: f64,
    w: &dyn Fn(&Point) -> f64,
    out: &mut [f64],
) {
    const S: usize = 16;
    let x = ids.map(|id| nodes[id]);
    for a in 0..S {
        let xi = (a as f64 + 0.5) / S as f64;
        for b in 0..S {
            let eta = (b as f64 + 0.5) / S as f64;
            let shape = [
                (1.0 - xi) * (1.0 - eta),
                xi * (1.0 - eta),
                xi * eta,
                (1.0 - xi) * eta,
            ];
            let p: Point = (0..4).fold(Point::zeros(), |acc, c| acc + x[c] * shape[c]);
            let wp = w(&p);
            if wp == 0.0 {
                continue;
            }
            let d_xi = (x[1] - x[0]) * (1.0 - eta) + (x[2] - x[3]) * eta;
            let d_eta = (x[3] - x[0]) * (1.0 - xi) + (x[2] - x[1]) * xi;
            let da = d_xi.cross(&d_eta).norm() / (S * S) as f64;
            for c in 0..4 {
                out[ids[c]] += k * wp * shape[c] * da;
            }
        }
    }
}

impl Patient {
    /// The elastic tongue-mandible attachment at mesh refinement `r`: the
    /// (node, stiffness N/m) of every spring that holds a node of the front
    /// or lateral faces to its reference position. Empty when the
    /// attachment is fixed (`attachment_transition_m` = 0 without
    /// `attachment_traction_n_per_m3`: Dirichlet nodes). Per area
    /// ([`crate::model::anatomy::Tongue::attachment_traction_n_per_m3`]):
    /// K_i = k_a ∫_Γ N_i w dA; per node: K_i = k/r² × the mean of w over
    /// the node's tributary intervals.
    pub fn attachment_springs(&self, r: usize) -> Result<Vec<(usize, f64)>> {
        self.validate()?;
        let mesh = tongue_mesh(self, r)?;
        Ok(attachment(self, &mesh.nodes, r).1)
    }

    /// The mandible floor's penalty of each base node at mesh refinement
    /// `r`, N/m: `mandible.penalty_n_per_m` at every node, or
    /// k_a ∫_base N_i dA with `mandible.penalty_n_per_m3` = k_a.
    pub fn floor_penalties(&self, r: usize) -> Result<Vec<(usize, f64)>> {
        self.validate()?;
        let mesh = tongue_mesh(self, r)?;
        Ok(floor_penalties(self, &mesh.nodes, r))
    }
}

/// The base nodes (k = n_z) and their floor penalties, N/m.
fn floor_penalties(patient: &Patient, nodes: &[Point], r: usize) -> Vec<(usize, f64)> {
    let n = patient.tongue.elements.map(|c| c * r);
    let grid = &Grid { n };
    let base = (0..=n[0]).flat_map(|i| (0..=n[1]).map(move |j| grid.id(i, j, n[2])));
    match patient.mandible.penalty_n_per_m3 {
        None => base
            .map(|b| (b, patient.mandible.penalty_n_per_m))
            .collect(),
        Some(ka) => {
            let mut k = vec![0.0; nodes.len()];
            for i in 0..n[0] {
                for j in 0..n[1] {
                    let ids = grid.face(i, j, n[2]);
                    integrate_face_quad(nodes, ids, ka, &|_| 1.0, &mut k);
                }
            }
            base.map(|b| (b, k[b])).collect()
        }
    }
}

/// The tongue-mandible attachment: the Dirichlet (fixed) nodes and the
/// elastic springs (node, stiffness N/m), see [`Patient::attachment_springs`].
fn attachment(patient: &Patient, nodes: &[Point], r: usize) -> (Vec<usize>, Vec<(usize, f64)>) {
    let t = &patient.tongue;
    let n = t.elements.map(|c| c * r);
    let grid = Grid { n };
    let eps = 1e-9;
    let mut fixed = vec![];
    let mut held = vec![];
    if let Some(ka) = t.attachment_traction_n_per_m3 {
        // w: the smoothstep across the transition, or a step at the
        // boundary when the transition is 0
        let ramp = |into: f64| -> f64 {
            if t.attachment_transition_m == 0.0 {
                if into >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            } else {
                smoothstep(into / t.attachment_transition_m + 0.5)
            }
        };
        let front = |p: &Point| ramp(p.z - t.genioglossus_from_z_m);
        let lateral = |p: &Point| {
            ramp(t.lateral_attachment_to_x_m - p.x) * ramp(p.z - t.lateral_attachment_from_z_m)
        };
        let mut k = vec![0.0; nodes.len()];
        for a in 0..n[1] {
            for c in 0..n[2] {
                let ids = [
                    grid.id(0, a, c),
                    grid.id(0, a + 1, c),
                    grid.id(0, a + 1, c + 1),
                    grid.id(0, a, c + 1),
                ];
                integrate_face_quad(nodes, ids, ka, &front, &mut k);
            }
        }
        for j in [0, n[1]] {
            for a in 0..n[0] {
                for c in 0..n[2] {
                    let ids = [
                        grid.id(a, j, c),
                        grid.id(a + 1, j, c),
                        grid.id(a + 1, j, c + 1),
                        grid.id(a, j, c + 1),
                    ];
                    integrate_face_quad(nodes, ids, ka, &lateral, &mut k);
                }
            }
        }
        held = k
            .iter()
            .enumerate()
            .filter(|(_, &k)| k > 0.0)
            .map(|(id, &k)| (id, k))
            .collect();
        return (fixed, held);
    }
    let k_node = t.attachment_stiffness_n_per_m / (r * r) as f64;
    let ramp = |into: f64| -> f64 {
        // weight of a node `into` metres inside a region boundary
        if t.attachment_transition_m == 0.0 {
            if into >= -eps {
                1.0
            } else {
                0.0
            }
        } else {
            smoothstep(into / t.attachment_transition_m + 0.5)
        }
    };
    // An elastic region's weight at a node is the mean of the ramp
    // over the node's tributary interval along the face (half-way
    // to its neighbours), so that the attached stiffness is the
    // ramp's integral at any mesh spacing (sampling the ramp at the
    // nodes makes it depend on where the rows fall).
    let hard = t.attachment_transition_m == 0.0;
    let mean = |f: &dyn Fn(f64) -> f64, c: f64, lo: f64, hi: f64| -> f64 {
        if hard || hi <= lo {
            return f(c);
        }
        const SAMPLES: usize = 32;
        (0..SAMPLES)
            .map(|q| f(lo + (hi - lo) * (q as f64 + 0.5) / SAMPLES as f64))
            .sum::<f64>()
            / SAMPLES as f64
    };
    // tributary interval of coordinate `c` of node (i, j, k) along
    // the grid direction `dir` (0: i, 2: k)
    let interval = |i: usize, j: usize, k: usize, dir: usize, c: fn(&Point) -> f64| {
        let at = |a: usize, b: usize| c(&nodes[grid.id(a, j, b)]);
        let (me, prev, next) = if dir == 0 {
            (
                at(i, k),
                (i > 0).then(|| at(i - 1, k)),
                (i < n[0]).then(|| at(i + 1, k)),
            )
        } else {
            (
                at(i, k),
                (k > 0).then(|| at(i, k - 1)),
                (k < n[2]).then(|| at(i, k + 1)),
            )
        };
        let a = prev.map_or(me, |p| 0.5 * (p + me));
        let b = next.map_or(me, |q| 0.5 * (q + me));
        (me, a.min(b), a.max(b))
    };
    let mut weight = vec![0.0f64; nodes.len()];
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            let id = grid.id(0, j, k);
            let (z, lo, hi) = interval(0, j, k, 2, |p| p.z);
            let w = mean(&|z| ramp(z - t.genioglossus_from_z_m), z, lo, hi);
            weight[id] = weight[id].max(w);
        }
        for i in 0..=n[0] {
            for j in [0, n[1]] {
                let id = grid.id(i, j, k);
                let (x, xlo, xhi) = interval(i, j, k, 0, |p| p.x);
                let (z, zlo, zhi) = interval(i, j, k, 2, |p| p.z);
                let w = mean(&|x| ramp(t.lateral_attachment_to_x_m - x), x, xlo, xhi)
                    * mean(&|z| ramp(z - t.lateral_attachment_from_z_m), z, zlo, zhi);
                weight[id] = weight[id].max(w);
            }
        }
    }
    for (id, &w) in weight.iter().enumerate() {
        if w <= 0.0 {
            continue;
        }
        if t.attachment_transition_m == 0.0 {
            fixed.push(id);
        } else {
            held.push((id, k_node * w));
        }
    }
    (fixed, held)
}
