//! The MacNeal-Harder (1985) patch test for solid elements: a unit cube cut
//! into seven distorted hexahedra (one irregular inner brick and six bricks
//! joining each of its faces to the matching face of the cube), with a
//! homogeneous field prescribed on the eight outer corners only.
//!
//! Reference: R. H. MacNeal and R. L. Harder, "A proposed standard set of
//! problems to test finite element accuracy", *Finite Elements in Analysis
//! and Design* 1 (1985) 3–20 (inner node coordinates; E = 1e6, ν = 0.25;
//! u = 1e-3 (x + y/2 + z/2), v = 1e-3 (y + z/2 + x/2), w = 1e-3 (z + x/2 +
//! y/2); exact ε_x = ε_y = ε_z = γ_xy = γ_yz = γ_zx = 1e-3, σ_x = σ_y = σ_z =
//! 2000, τ_xy = τ_yz = τ_zx = 400).
//!
//! A consistent element must reproduce any homogeneous state exactly on an
//! arbitrarily distorted mesh, so the only admissible error is round-off:
//!
//! * linear patch (small strain): strains, stresses and inner-node
//!   displacements to 1e-10 relative;
//! * finite-strain patch: with a homogeneous deformation gradient **F**
//!   prescribed on the outer nodes, the inner nodes must land on **F X** to
//!   1e-10 relative to the largest displacement, and every Gauss point must
//!   carry that **F** and the Cauchy stress of `full_response` at **F**
//!   (the coupled, point-wise constitutive law, independent of the element's
//!   mean-dilatation split) to 1e-9 relative to ‖σ‖.
//!
//! Both element technologies are covered, B-bar / mean dilatation (Q1/P0)
//! and the plain displacement element.
//!
//! # The geometry
//! The published geometry has one brick, the one joining the inner face to
//! the cube face y = 0, whose trilinear map has a negative Jacobian at its
//! corner on inner node 5 (0.320, 0.186, 0.643): det J = −1.58e-3 there,
//! while det J > 0 at all eight Gauss points (≥ 6.3e-3), which is where the
//! element is evaluated. `Mesh::validate` therefore checks the Gauss points
//! (test `published_geometry_has_a_negative_corner_jacobian` pins the fact),
//! and the patch tests run on the exact published mesh.
//!
//! Run with `--nocapture` to print the measured errors.

use laryngoscopy::engine::element::{gauss_point_cauchy, ElementGeometry, Formulation};
use laryngoscopy::engine::material::tensor::cauchy_from_pk2;
use laryngoscopy::engine::material::{
    full_response, LinearElastic, Material, MooneyRivlin, TimeStep, VolumetricKind,
};
use laryngoscopy::engine::mesh::{Mesh, Point};
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem};
use laryngoscopy::engine::reference_cell::{
    gauss_points, reference_jacobian, HEX_FACES, HEX_NODE_COORDS,
};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use std::sync::Arc;

/// Outer nodes: the unit-cube corners in VTK order.
const OUTER: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

/// Inner nodes as published by MacNeal & Harder; inner node `i` sits near
/// outer corner `i`.
const INNER_PUBLISHED: [[f64; 3]; 8] = [
    [0.249, 0.342, 0.192],
    [0.826, 0.288, 0.288],
    [0.850, 0.649, 0.263],
    [0.273, 0.750, 0.230],
    [0.320, 0.186, 0.643],
    [0.677, 0.305, 0.683],
    [0.788, 0.693, 0.644],
    [0.165, 0.745, 0.702],
];

/// The inner nodes used by the patch tests: the published ones.
const INNER: [[f64; 3]; 8] = INNER_PUBLISHED;

/// Tolerance of the linear patch (strain, stress, displacement), relative.
const TOL_LINEAR: f64 = 1e-10;
/// Tolerance of the finite-strain inner-node positions and Gauss-point F,
/// relative to max |u| and ‖F‖.
const TOL_POSITION: f64 = 1e-10;
/// Tolerance of the finite-strain Gauss-point Cauchy stress, relative to ‖σ‖.
const TOL_STRESS: f64 = 1e-9;

/// The 16-node, 7-element patch. Nodes 0-7 are the outer corners, 8-15 the
/// inner ones. Element 0 is the inner brick; element 1 + f joins local face
/// f of the inner brick (outward ordered [a, b, c, d] in `HEX_FACES`) to the
/// same face of the cube: its ζ = −1 face lies on the cube face, ordered
/// [a, d, c, b] (counter-clockwise seen from the inside, i.e. from +ζ), and
/// its ζ = +1 face is the inner face in the same order.
fn macneal_harder_patch(inner: &[[f64; 3]; 8]) -> Mesh {
    let mut mesh = Mesh::default();
    mesh.nodes
        .extend(OUTER.iter().chain(inner.iter()).map(|p| Point::from(*p)));
    mesh.elements.push([8, 9, 10, 11, 12, 13, 14, 15]);
    for [a, b, c, d] in HEX_FACES {
        mesh.elements.push([a, d, c, b, a + 8, d + 8, c + 8, b + 8]);
    }
    mesh.add_node_set("outer", (0..8).collect());
    mesh.add_node_set("inner", (8..16).collect());
    mesh
}

/// det J of element `e` at the eight corners and at the eight Gauss points.
fn jacobians(mesh: &Mesh, e: usize) -> ([f64; 8], [f64; 8]) {
    let x = mesh.elements[e].map(|i| mesh.nodes[i]);
    (
        HEX_NODE_COORDS.map(|xi| reference_jacobian(&x, xi).determinant()),
        gauss_points().map(|xi| reference_jacobian(&x, xi).determinant()),
    )
}

/// Newton settings of the patch: the default tolerances (residual 1e-9,
/// energy 1e-14) leave an iterate error up to ≈ 4e-11 in x and 4e-10 in σ
/// for the stiffest cases, which would measure the stopping rule rather than
/// the element. With these the last iterate is at round-off (the solver's
/// residual a thousand times below the tolerance also ends the iteration).
fn patch_settings() -> SolverSettings {
    SolverSettings {
        residual_tolerance: 1e-12,
        energy_tolerance: 1e-24,
        ..SolverSettings::default()
    }
}

/// Solves the patch with the displacement `field` prescribed on the outer
/// nodes, ramped in `steps` equal load steps (time = load factor).
fn solve_patch(
    inner: &[[f64; 3]; 8],
    material: Arc<dyn Material>,
    formulation: Formulation,
    field: impl Fn(&Point) -> Vector3<f64>,
    steps: usize,
) -> Solver {
    let mesh = macneal_harder_patch(inner);
    let outer = mesh.node_set("outer").unwrap().to_vec();
    let bc = Dirichlet::field(&mesh, &outer, field, Curve::ramp(1.0));
    let mut problem = Problem::new(mesh, material);
    problem.formulation = formulation;
    problem.dirichlet.push(bc);
    let mut solver = Solver::new(problem, patch_settings())
        .unwrap_or_else(|e| panic!("the solver must accept the seven-brick patch: {e}"));
    for k in 1..=steps {
        let t = k as f64 / steps as f64;
        solver
            .advance(t)
            .unwrap_or_else(|e| panic!("patch did not converge at load factor {t}: {e}"));
    }
    solver
}

/// Nodal displacements of element `e`.
fn element_displacements(solver: &Solver, e: usize) -> [[f64; 3]; 8] {
    solver.problem.mesh.elements[e].map(|n| solver.displacement(n).into())
}

fn relative(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn patch_mesh_is_seven_valid_bricks_tiling_the_unit_cube() {
    let mesh = macneal_harder_patch(&INNER);
    assert_eq!(mesh.n_nodes(), 16, "the patch has 16 nodes");
    assert_eq!(mesh.n_elements(), 7, "the patch has 7 bricks");
    mesh.validate()
        .expect("every brick must have a positive Jacobian at all corners");
    // The bricks tile the unit cube: their volumes sum to 1 (2×2×2 Gauss is
    // exact for the trilinear det J), and the exterior consists of exactly
    // the six cube faces.
    let volume: f64 = mesh
        .elements
        .iter()
        .map(|c| {
            ElementGeometry::new(&c.map(|i| mesh.nodes[i]))
                .expect("no inverted brick")
                .volume
        })
        .sum();
    assert!(
        (volume - 1.0).abs() < 1e-14,
        "the seven bricks must fill the unit cube, total volume {volume}"
    );
    let boundary = mesh.boundary_faces();
    assert_eq!(boundary.len(), 6, "only the six cube faces are exterior");
    for f in boundary {
        assert!(
            mesh.face_nodes(f).iter().all(|&n| n < 8),
            "exterior face {f:?} must consist of outer corners only"
        );
    }
}

/// Reference: direct evaluation of the trilinear map of the published
/// geometry (the corner det J is the triple product of the three edges at
/// that corner divided by 8: −0.01265 / 8 = −1.58e-3).
#[test]
fn published_geometry_has_a_negative_corner_jacobian() {
    let mesh = macneal_harder_patch(&INNER_PUBLISHED);
    let mut negative = vec![];
    for e in 0..mesh.n_elements() {
        let (corners, gauss) = jacobians(&mesh, e);
        assert!(
            gauss.iter().all(|&j| j > 0.0),
            "element {e} of the published patch must have det J > 0 at every Gauss point: {gauss:?}"
        );
        for (c, &j) in corners.iter().enumerate() {
            if j <= 0.0 {
                negative.push((e, mesh.elements[e][c], j));
            }
        }
    }
    // Element 3 joins the inner face η = −1 to the cube face y = 0; global
    // node 12 is inner node 5, (0.320, 0.186, 0.643).
    assert_eq!(
        negative.len(),
        1,
        "exactly one non-positive corner Jacobian expected, found {negative:?}"
    );
    let (e, node, j) = negative[0];
    assert_eq!((e, node), (3, 12), "it is the y = 0 brick at inner node 5");
    assert!(
        (j + 1.581_269_375e-3).abs() < 1e-12,
        "corner det J = {j:e}, expected −1.581269375e-3"
    );
}

/// Regression: `Mesh::validate` (called by `Solver::new`) accepts the
/// published MacNeal-Harder mesh despite its negative corner Jacobian, since
/// the element only evaluates det J at the Gauss points (all positive).
#[test]
fn published_geometry_is_accepted_by_the_engine() {
    let mesh = macneal_harder_patch(&INNER_PUBLISHED);
    assert!(
        mesh.validate().is_ok(),
        "Mesh::validate rejects the published MacNeal-Harder patch: {:?}",
        mesh.validate()
    );
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        check_linear_patch(&INNER_PUBLISHED, formulation);
    }
}

/// Solves and checks the linear patch; returns the worst relative errors of
/// (inner-node u, Gauss-point ε, Gauss-point σ).
fn check_linear_patch(inner: &[[f64; 3]; 8], formulation: Formulation) -> (f64, f64, f64) {
    let g = Matrix3::new(1.0, 0.5, 0.5, 0.5, 1.0, 0.5, 0.5, 0.5, 1.0) * 1e-3;
    let exact_u = move |x: &Point| g * x;
    // ∇u is symmetric here, so ε = ∇u (γ = 2ε_ij = 1e-3).
    let eps_exact = g;
    let sigma_exact = Matrix3::new(
        2000.0, 400.0, 400.0, 400.0, 2000.0, 400.0, 400.0, 400.0, 2000.0,
    );
    let material: Arc<dyn Material> = Arc::new(LinearElastic::new(1e6, 0.25).unwrap());
    let solver = solve_patch(inner, material.clone(), formulation, exact_u, 1);
    let mesh = &solver.problem.mesh;

    let u_max = (0..16)
        .map(|n| exact_u(&mesh.nodes[n]).norm())
        .fold(0.0, f64::max);
    let mut err_u: f64 = 0.0;
    for &n in mesh.node_set("inner").unwrap() {
        let e = (solver.displacement(n) - exact_u(&mesh.nodes[n])).norm() / u_max;
        err_u = err_u.max(e);
        assert!(
            e < TOL_LINEAR,
            "{formulation:?}: inner node {n} displacement off the exact linear field by {e:e} \
             (relative)"
        );
    }

    let (mut err_eps, mut err_sigma): (f64, f64) = (0.0, 0.0);
    for e in 0..mesh.n_elements() {
        let ue = element_displacements(&solver, e);
        let geom = solver.element_geometry(e);
        let gp = gauss_point_cauchy(
            geom,
            &ue,
            &*material,
            formulation,
            TimeStep { dt: 0.0 },
            solver.element_history(e),
        );
        for (q, (_, sigma)) in gp.iter().enumerate() {
            let h = geom.deformation_gradient(q, &ue) - Matrix3::identity();
            let eps = (h + h.transpose()) * 0.5;
            let de = relative(&eps, &eps_exact);
            let ds = relative(sigma, &sigma_exact);
            err_eps = err_eps.max(de);
            err_sigma = err_sigma.max(ds);
            assert!(
                de < TOL_LINEAR,
                "{formulation:?}: element {e} Gauss point {q}: strain {eps} differs from the \
                 constant 1e-3 state by {de:e} (relative)"
            );
            assert!(
                ds < TOL_LINEAR,
                "{formulation:?}: element {e} Gauss point {q}: stress {sigma} differs from \
                 σ = 2000, τ = 400 by {ds:e} (relative)"
            );
        }
    }
    eprintln!(
        "linear patch, {formulation:?}: max rel. error u {err_u:.2e}, ε {err_eps:.2e}, \
         σ {err_sigma:.2e}"
    );
    (err_u, err_eps, err_sigma)
}

/// Reference: MacNeal & Harder (1985). Every Gauss point of every brick
/// must carry ε_x = ε_y = ε_z = 1e-3, γ = 1e-3, σ = 2000, τ = 400, and the
/// inner nodes must take the exact linear field, to 1e-10 relative
/// (round-off of a 24-unknown linear solve).
#[test]
fn linear_patch_reproduces_constant_strain_to_round_off() {
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        check_linear_patch(&INNER, formulation);
    }
}

/// A sizeable, non-symmetric homogeneous deformation gradient (J = 1.18625).
fn patch_deformation() -> Matrix3<f64> {
    Matrix3::new(1.2, 0.1, 0.05, 0.0, 0.9, 0.1, 0.05, 0.0, 1.1)
}

/// Solves and checks the finite-strain patch for one material and
/// deformation; returns the worst relative errors of (x, F, σ).
fn check_finite_patch(
    label: &str,
    material: Arc<dyn Material>,
    formulation: Formulation,
    f: Matrix3<f64>,
) -> (f64, f64, f64) {
    let h = f - Matrix3::identity();
    let solver = solve_patch(&INNER, material.clone(), formulation, move |x| h * x, 4);
    let mesh = &solver.problem.mesh;

    let u_max = (0..16)
        .map(|n| (h * mesh.nodes[n]).norm())
        .fold(0.0, f64::max);
    let mut err_x: f64 = 0.0;
    for &n in mesh.node_set("inner").unwrap() {
        let x_exact = f * mesh.nodes[n];
        let x = mesh.nodes[n] + solver.displacement(n);
        let e = (x - x_exact).norm() / u_max;
        err_x = err_x.max(e);
        assert!(
            e < TOL_POSITION,
            "{label}, {formulation:?}: inner node {n} at {x} instead of F·X = {x_exact} \
             (error {e:e} relative to max |u|)"
        );
    }

    let mut scratch = vec![0.0; material.history_len()];
    let exact = full_response(&*material, &f, TimeStep { dt: 0.0 }, &[], &mut scratch);
    let sigma_exact = cauchy_from_pk2(&f, &exact.stress);
    let (mut err_f, mut err_s): (f64, f64) = (0.0, 0.0);
    for e in 0..mesh.n_elements() {
        let ue = element_displacements(&solver, e);
        let geom = solver.element_geometry(e);
        let gp = gauss_point_cauchy(
            geom,
            &ue,
            &*material,
            formulation,
            TimeStep { dt: 0.0 },
            solver.element_history(e),
        );
        for (q, (j, sigma)) in gp.iter().enumerate() {
            let fq = geom.deformation_gradient(q, &ue);
            let df = relative(&fq, &f);
            let ds = relative(sigma, &sigma_exact);
            err_f = err_f.max(df);
            err_s = err_s.max(ds);
            assert!(
                df < TOL_POSITION,
                "{label}, {formulation:?}: element {e} Gauss point {q}: F off the prescribed \
                 homogeneous F by {df:e} (relative)"
            );
            assert!(
                (j - f.determinant()).abs() < TOL_POSITION * f.determinant(),
                "{label}, {formulation:?}: element {e} Gauss point {q}: J = {j}, expected {}",
                f.determinant()
            );
            assert!(
                ds < TOL_STRESS,
                "{label}, {formulation:?}: element {e} Gauss point {q}: Cauchy stress {sigma} \
                 differs from full_response at F, {sigma_exact}, by {ds:e} (relative)"
            );
        }
    }
    eprintln!(
        "finite patch, {label}, {formulation:?}: max rel. error x {err_x:.2e}, F {err_f:.2e}, \
         σ {err_s:.2e}"
    );
    (err_x, err_f, err_s)
}

/// Reference: the homogeneous state x = F X, which satisfies equilibrium
/// exactly for any homogeneous hyperelastic material, with σ from
/// `full_response(F)`. E = 4.5e5 Pa, U(J) = κ/2 (J − 1)², C01/C10 = 0 and
/// 0.5, ν = 0.45 and 0.4999. Tolerances: positions 1e-10 relative to max
/// |u|, Cauchy stress 1e-9 relative to ‖σ‖ (round-off and the Newton
/// tolerance; the quadratically convergent last iterate is far below it).
#[test]
fn finite_strain_patch_reproduces_homogeneous_deformation_neo_hookean_and_mooney_rivlin() {
    let f = patch_deformation();
    for nu in [0.45, 0.4999] {
        for (name, ratio) in [("neo-Hookean", 0.0), ("Mooney-Rivlin C01/C10 = 0.5", 0.5)] {
            for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
                let material: Arc<dyn Material> = Arc::new(
                    MooneyRivlin::from_young(4.5e5, nu, ratio, VolumetricKind::Quadratic).unwrap(),
                );
                check_finite_patch(&format!("{name}, ν = {nu}"), material, formulation, f);
            }
        }
    }
}

/// Same reference and tolerances for the two logarithmic volumetric
/// functions, which make the mean-dilatation pressure p = U'(θ) nonlinear
/// in θ (for a homogeneous state θ = J, so it must still match exactly).
#[test]
fn finite_strain_patch_is_exact_for_every_volumetric_function() {
    let f = patch_deformation();
    for kind in [VolumetricKind::LogSquared, VolumetricKind::SimoTaylor] {
        for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
            let material: Arc<dyn Material> =
                Arc::new(MooneyRivlin::from_young(4.5e5, 0.49, 0.5, kind).unwrap());
            check_finite_patch(
                &format!("Mooney-Rivlin, {kind:?}"),
                material,
                formulation,
                f,
            );
        }
    }
}

/// The isochoric part of the patch deformation (J = 1) followed by a 0.6 rad
/// rotation: the incompressible limit ν = 0.4999 at physical stress levels,
/// and objectivity of the element kinematics. Same reference and tolerances.
#[test]
fn finite_strain_patch_is_exact_for_rotated_isochoric_deformation() {
    let f0 = patch_deformation();
    let axis = Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5));
    let f = *Rotation3::from_axis_angle(&axis, 0.6).matrix() * f0 / f0.determinant().cbrt();
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        let material: Arc<dyn Material> = Arc::new(
            MooneyRivlin::from_young(4.5e5, 0.4999, 0.5, VolumetricKind::Quadratic).unwrap(),
        );
        check_finite_patch(
            "Mooney-Rivlin, ν = 0.4999, rotated, J = 1",
            material,
            formulation,
            f,
        );
    }
}
