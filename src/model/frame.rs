//! Everything about a state for export and figures: nodal and element
//! fields, the blade surface, the lateral-view document, VTU files, and the
//! larynx shells.

use super::*;
use crate::engine::element::gauss_point_cauchy;
use crate::engine::material::{tensor, TimeStep};
use crate::engine::mesh::Point;
use crate::error::Result;
use crate::model::anatomy::Patient;
use nalgebra::Vector2;

/// Everything needed to draw or export one time step.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The outputs.
    pub outputs: Outputs,
    /// Current node positions of the tongue, m.
    pub positions: Vec<[f64; 3]>,
    /// Nodal displacements, m.
    pub displacements: Vec<[f64; 3]>,
    /// Largest Gauss-point von Mises stress of each element, Pa.
    pub element_von_mises: Vec<f64>,
    /// Largest principal value of each element's mean Cauchy stress, Pa
    /// ([`element_max_principal_stresses`]; > 0: tension).
    pub element_max_principal_pa: Vec<f64>,
    /// Volume ratio θ = v/V of each element.
    pub element_volume_ratio: Vec<f64>,
    /// Blade surface (tongue side) as a grid of points, `blade_rows` × 2.
    pub blade_points: Vec<[f64; 3]>,
    /// The lateral-view document (drawn by `larynx figures lateral`; schema in
    /// the binary's `figures::lateral` module).
    pub lateral: serde_json::Value,
}

/// Number of blade shells along the arc (the paper: 35 thin shells).
pub const BLADE_SHELLS: usize = 35;

impl Model {
    /// Numeric factorisations performed so far by this model's solver.
    pub fn factorizations(&self) -> usize {
        self.solver.linear_solver().n_factorizations
    }

    /// Hexahedral connectivity of the tongue.
    pub fn elements(&self) -> &[[usize; 8]] {
        &self.solver.problem.mesh.elements
    }

    /// Per element: the largest Gauss-point von Mises stress (Pa) and the
    /// volume ratio v/V.
    pub(super) fn element_fields(&self) -> (Vec<f64>, Vec<f64>) {
        let s = &self.solver;
        let mesh = &s.problem.mesh;
        let mut vm = Vec::with_capacity(mesh.n_elements());
        let mut vr = Vec::with_capacity(mesh.n_elements());
        for e in 0..mesh.n_elements() {
            let geom = s.element_geometry(e);
            let gp = converged_gauss_stresses(s, e);
            vm.push(
                gp.iter()
                    .map(|(_, sg)| tensor::von_mises(sg))
                    .fold(0.0, f64::max),
            );
            vr.push(
                gp.iter()
                    .zip(geom.dv.iter())
                    .map(|((j, _), dv)| j * dv)
                    .sum::<f64>()
                    / geom.volume,
            );
        }
        (vm, vr)
    }

    /// Everything about the current state for export and figures.
    pub fn frame(&self, title: &str) -> Result<Frame> {
        let s = &self.solver;
        let mesh = &s.problem.mesh;
        let nn = mesh.n_nodes();
        let displacements: Vec<[f64; 3]> = (0..nn)
            .map(|i| {
                let d = s.displacement(i);
                [d.x, d.y, d.z]
            })
            .collect();
        let positions: Vec<[f64; 3]> = (0..nn)
            .map(|i| {
                let x = mesh.nodes[i] + s.displacement(i);
                [x.x, x.y, x.z]
            })
            .collect();
        let (vm, vr) = self.element_fields();
        let blade_points = self.blade_surface(self.blade_angles())?;
        let lateral = self.lateral_document(title)?;
        Ok(Frame {
            outputs: self.outputs,
            positions,
            displacements,
            element_von_mises: vm,
            element_max_principal_pa: self.element_max_principal_stress(),
            element_volume_ratio: vr,
            blade_points,
            lateral,
        })
    }

    /// The blade's tongue-side surface as a
    /// grid of [`BLADE_SHELLS`] + 1 rows of two points (y = ∓w/2), row 0 at
    /// the arc's `start_deg`, m, with the blade turned by `angles` (one per
    /// axis of [`Model::blade_body`]: the sagittal angle, then the yaw).
    fn blade_surface(&self, angles: &[f64]) -> Result<Vec<[f64; 3]>> {
        let bl = &self.patient.blade;
        let body = self.blade_body()?;
        let mut blade_points = Vec::with_capacity(2 * (BLADE_SHELLS + 1));
        for k in 0..=BLADE_SHELLS {
            let deg = bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / BLADE_SHELLS as f64;
            let p = self.patient.arc_point(deg, bl.radius_m);
            for y in [-0.5 * bl.width_m, 0.5 * bl.width_m] {
                let x = body.point(angles, &Point::new(p[0], y, p[1])).x;
                blade_points.push([x.x, x.y, x.z]);
            }
        }
        Ok(blade_points)
    }

    /// Per element: the largest principal value σ₁ of the element's mean
    /// Cauchy stress, Pa ([`element_max_principal_stresses`] of the current,
    /// converged state). Positive σ₁ is tension: the quantity the paper's
    /// Figs. 19–21 shade ("lighter regions correspond to areas of high
    /// tensile stresses").
    pub fn element_max_principal_stress(&self) -> Vec<f64> {
        element_max_principal_stresses(&self.solver)
    }

    /// Everything the three-dimensional deformation snapshots (the paper's
    /// Figs. 19–21) need of the current state: the reference and current
    /// tongue mesh, σ₁ per element, the blade's surface now and at t = 0,
    /// its axis, the incisor point and the cords.
    pub fn deformation_snapshot(&self) -> Result<DeformationSnapshot> {
        let s = &self.solver;
        let mesh = &s.problem.mesh;
        let to3 = |p: Point| [p.x, p.y, p.z];
        let bl = &self.patient.blade;
        let angles = self.blade_angles();
        let body = self.blade_body()?;
        let axis_point = |deg: f64| {
            let p = self.patient.arc_point(deg, bl.radius_m);
            to3(body.point(angles, &p3(p)).x)
        };
        let (start, end) = (axis_point(bl.start_deg), axis_point(bl.end_deg));
        let d2 = |p: [f64; 3]| (p[0] - self.incisor[0]).powi(2) + (p[2] - self.incisor[1]).powi(2);
        let blade_axis_m = if d2(start) <= d2(end) {
            [start, end]
        } else {
            [end, start]
        };
        let c = self.cords();
        let ant = c.posterior + c.direction * c.length;
        Ok(DeformationSnapshot {
            outputs: self.outputs,
            reference_nodes: mesh.nodes.iter().map(|p| to3(*p)).collect(),
            positions: (0..mesh.n_nodes())
                .map(|i| to3(mesh.nodes[i] + s.displacement(i)))
                .collect(),
            elements: mesh.elements.clone(),
            element_max_principal_pa: self.element_max_principal_stress(),
            blade_initial: self.blade_surface(&vec![0.0; angles.len()])?,
            blade: self.blade_surface(angles)?,
            blade_axis_m,
            incisor_m: [self.incisor[0], 0.0, self.incisor[1]],
            cords_m: [[c.posterior.x, 0.0, c.posterior.y], [ant.x, 0.0, ant.y]],
        })
    }

    pub(super) fn lateral_document(&self, title: &str) -> Result<serde_json::Value> {
        let xy = |v: &[Vector2<f64>]| v.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
        let view = self.view()?;
        let bl = &self.patient.blade;
        // blade band between the tongue side and the sight side, closed
        let inner = self.blade_profile(0.0, 60);
        let outer = self.blade_profile(bl.thickness_m, 60);
        let band: Vec<Vector2<f64>> = inner.iter().chain(outer.iter().rev()).copied().collect();
        let undeformed_band = {
            let mk = |off: f64| -> Vec<Vector2<f64>> {
                (0..60)
                    .map(|k| {
                        let deg = bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / 59.0;
                        let p = self.patient.arc_point(deg, bl.radius_m + off);
                        Vector2::new(p[0], p[1])
                    })
                    .collect()
            };
            let (a, b) = (mk(0.0), mk(bl.thickness_m));
            a.iter().chain(b.iter().rev()).copied().collect::<Vec<_>>()
        };
        let cords = self.cords();
        let ant = cords.posterior + cords.direction * cords.length;
        let p = cords.posterior;
        let d = cords.direction;
        let e = Vector2::new(d.y, -d.x); // along the airway, away from the incisors
        let larynx = [
            p - d * 0.004 - e * 0.004,
            p - d * 0.004 + e * 0.03,
            ant + d * 0.004 + e * 0.03,
            ant + d * 0.004 - e * 0.004,
        ];
        let lower_incisor = [
            self.patient.incisor_point_m[0],
            self.patient.incisor_point_m[1] + self.patient.mouth_opening_m,
        ];
        let t = &self.patient.tongue;
        let floor_z =
            t.base_anterior_m[1].max(t.base_posterior_m[1]) + self.patient.mandible.clearance_m;
        // The mandible as an L-shaped band: the symphysis below the lower
        // incisor and the bony floor below the tongue (display only).
        let (x0, x1) = (lower_incisor[0], t.base_posterior_m[0] + 0.01);
        let mandible = [
            lower_incisor,
            [x0 - 0.008, lower_incisor[1]],
            [x0 - 0.008, floor_z + 0.008],
            [x1, floor_z + 0.008],
            [x1, floor_z],
            [x0, floor_z],
        ];
        let sight_end = view.sight_end.unwrap_or(ant);
        Ok(serde_json::json!({
            "title": title,
            "time_s": self.outputs.time_s,
            "view_m": if view.view.is_finite() { view.view } else { cords.length },
            "beyond_cords": view.beyond_cords,
            "tongue_undeformed": xy(&self.tongue_outline(false)),
            "tongue_deformed": xy(&self.tongue_outline(true)),
            "blade_undeformed": xy(&undeformed_band),
            "blade": xy(&band),
            "blade_closed": true,
            "larynx": xy(&larynx),
            "mandible": mandible,
            "cords": [[p.x, p.y], [ant.x, ant.y]],
            "incisor": self.incisor,
            "posterior_larynx": [p.x, p.y],
            "line_of_sight": [self.incisor, [sight_end.x, sight_end.y]],
            "tangent_point": view.tangent_point.map(|q| [q.x, q.y]),
        }))
    }
}

/// One state of the model for the three-dimensional deformation snapshots
/// (the paper's Figs. 19–21, drawn by `larynx figures snapshots`). SI units;
/// coordinates (x, y, z): x from the incisors towards the larynx, y lateral
/// (the tongue is symmetric about y = 0), z in the mid-sagittal plane (the
/// tongue lies at z > 0, its dorsum faces the airway).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeformationSnapshot {
    /// The outputs of the state (time, force, view, blade angle, …).
    pub outputs: Outputs,
    /// Reference (undeformed) node positions of the tongue, m.
    pub reference_nodes: Vec<[f64; 3]>,
    /// Current node positions of the tongue, m.
    pub positions: Vec<[f64; 3]>,
    /// Hexahedral connectivity (VTK_HEXAHEDRON order).
    pub elements: Vec<[usize; 8]>,
    /// σ₁ of each element's mean Cauchy stress, Pa
    /// ([`element_max_principal_stresses`]).
    pub element_max_principal_pa: Vec<f64>,
    /// The blade's tongue-side surface at t = 0: [`BLADE_SHELLS`] + 1 rows
    /// of two points (y = ∓w/2), m.
    pub blade_initial: Vec<[f64; 3]>,
    /// The same surface now, m.
    pub blade: Vec<[f64; 3]>,
    /// The blade's axis now: the middle of its proximal end (the one nearer
    /// the incisors), then the middle of its tip, m.
    pub blade_axis_m: [[f64; 3]; 2],
    /// The upper-incisor point in use (with the prosthesis), m.
    pub incisor_m: [f64; 3],
    /// The cords' posterior and anterior ends, m.
    pub cords_m: [[f64; 3]; 2],
}

/// σ₁ per element of a solved problem, Pa: the largest eigenvalue of the
/// element's mean Cauchy stress over its current volume,
///
/// σ̄ₑ = (Σ_g J_g w_g σ_g) / (Σ_g J_g w_g),  σ₁ = λ_max(σ̄ₑ),
///
/// with σ_g and J_g the Cauchy stress and volume ratio at Gauss point g
/// (`gauss_point_cauchy` of the converged state with its own history,
/// Δt = 0) and w_g the reference weight (`ElementGeometry::dv`), so
/// σ̄ₑ = (1/vₑ)∫σ dv. The mean, not the largest Gauss-point value, is what a
/// flat-shaded element shows; for a homogeneous state the two coincide.
/// σ₁ > 0 is tension (the paper's figures shade high tensile stress
/// lighter); von Mises, the other measure in the VTU files, has no sign.
pub fn element_max_principal_stresses(solver: &Solver) -> Vec<f64> {
    let mesh = &solver.problem.mesh;
    (0..mesh.n_elements())
        .map(|e| {
            let geom = solver.element_geometry(e);
            let gp = converged_gauss_stresses(solver, e);
            let (mut v, mut sv) = (0.0, nalgebra::Matrix3::zeros());
            for ((j, sigma), dv) in gp.iter().zip(geom.dv.iter()) {
                v += j * dv;
                sv += sigma * (j * dv);
            }
            let mean = sv / v;
            // symmetric: real eigenvalues
            let sym = 0.5 * (mean + mean.transpose());
            sym.symmetric_eigenvalues().max()
        })
        .collect()
}

/// Element `e`'s Gauss points of the converged state: (J, Cauchy stress)
/// with Δt = 0, i.e. the element's own history, no new rate.
fn converged_gauss_stresses(
    solver: &Solver,
    e: usize,
) -> [(f64, nalgebra::Matrix3<f64>); crate::engine::reference_cell::N_GAUSS] {
    let mesh = &solver.problem.mesh;
    let mat = &*solver.problem.materials[solver.problem.element_material[e]];
    let ue = mesh.elements[e].map(|n| {
        let d = solver.displacement(n);
        [d.x, d.y, d.z]
    });
    gauss_point_cauchy(
        solver.element_geometry(e),
        &ue,
        mat,
        solver.problem.formulation,
        TimeStep { dt: 0.0 },
        solver.element_history(e),
    )
}

/// Writes a frame's tongue and blade as VTU files `tongue_NNNN.vtu`,
/// `blade_NNNN.vtu` in `dir`; returns their paths. The tongue's file carries
/// the frame's [`Outputs`] as VTK field data ([`Outputs::values`]: one-tuple
/// arrays named like the CSV columns; reals Float64, integers and Booleans
/// Int64).
pub fn write_frame_vtu(
    dir: &std::path::Path,
    index: usize,
    elements: &[[usize; 8]],
    f: &Frame,
) -> Result<(std::path::PathBuf, std::path::PathBuf)> {
    use crate::engine::vtu::{
        write_unstructured_grid, write_unstructured_grid_with_fields, Cell, DataArray, FieldArray,
    };
    use crate::model::Scalar;
    let fields: Vec<FieldArray> = f
        .outputs
        .values()
        .into_iter()
        .filter_map(|(name, v)| match v {
            Scalar::Real(x) => Some(FieldArray::real(name, x)),
            Scalar::Integer(i) => Some(FieldArray::integer(name, i64::from(i))),
            Scalar::Boolean(b) => Some(FieldArray::integer(name, i64::from(b))),
            Scalar::String(_) => None,
        })
        .collect();
    let tongue = dir.join(format!("tongue_{index:04}.vtu"));
    let cells: Vec<Cell> = elements.iter().map(|e| Cell::Hexahedron(*e)).collect();
    write_unstructured_grid_with_fields(
        &tongue,
        &f.positions,
        &cells,
        &[DataArray::vector("displacement_m", &f.displacements)],
        &[
            DataArray::scalar("von_mises_pa", f.element_von_mises.clone()),
            DataArray::scalar("max_principal_pa", f.element_max_principal_pa.clone()),
            DataArray::scalar("volume_ratio", f.element_volume_ratio.clone()),
        ],
        &fields,
    )?;
    let blade = dir.join(format!("blade_{index:04}.vtu"));
    let quads: Vec<Cell> = (0..BLADE_SHELLS)
        .map(|k| Cell::Quad([2 * k, 2 * k + 1, 2 * k + 3, 2 * k + 2]))
        .collect();
    write_unstructured_grid(&blade, &f.blade_points, &quads, &[], &[])?;
    Ok((tongue, blade))
}

/// Shells of the larynx around the cords (the paper: 66 shell elements): an
/// elliptic tube of 11 × 6 quads whose axis runs along the airway through the
/// middle of the cords, from 0.5 cm above them to 2.5 cm below; semi-axes
/// half the cords' length + 3 mm (antero-posterior) and 1.2 cm (lateral),
/// a typical adult glottis. Fixed in space (paper §3); used for display.
pub fn larynx_shells(patient: &Patient) -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
    let p = patient.posterior_larynx_m;
    let d = patient.cords_direction();
    let l = patient.cords_length_m;
    let mid = [p[0] + 0.5 * l * d[0], p[1] + 0.5 * l * d[1]];
    let e = [d[1], -d[0]]; // along the airway, away from the incisors
    let (around, along) = (11, 6);
    let (a_ap, a_lat) = (0.5 * l + 0.003, 0.012);
    let mut pts = vec![];
    for k in 0..=along {
        let s = -0.005 + 0.030 * k as f64 / along as f64;
        for j in 0..around {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / around as f64;
            let (c, sn) = (phi.cos(), phi.sin());
            pts.push([
                mid[0] + s * e[0] + a_ap * c * d[0],
                a_lat * sn,
                mid[1] + s * e[1] + a_ap * c * d[1],
            ]);
        }
    }
    let mut quads = vec![];
    for k in 0..along {
        for j in 0..around {
            let j1 = (j + 1) % around;
            quads.push([
                k * around + j,
                k * around + j1,
                (k + 1) * around + j1,
                (k + 1) * around + j,
            ]);
        }
    }
    (pts, quads)
}
