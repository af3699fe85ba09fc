//! Homogeneous uniaxial and equibiaxial stretch of a compressible
//! Mooney-Rivlin cube against the one-dimensional solution of the same
//! constitutive law.
//!
//! Set-up: a 1 cm cube of 2 × 2 × 2 hex8, symmetry constraints u_x = 0 on
//! x = 0, u_y = 0 on y = 0, u_z = 0 on z = 0; a prescribed stretch λ through
//! u_x = (λ − 1) L on x = L (uniaxial; the faces y = L and z = L are
//! traction-free) or also u_y = (λ − 1) L on y = L (equibiaxial; z = L
//! free). Material: Mooney-Rivlin, C01/C10 = 0.5, E = 4.5e5 Pa, ν = 0.49 and
//! 0.3, U(J) = κ/2 (J − 1)², both element formulations.
//!
//! Reference: the state is homogeneous, **F** = diag(λ, λ_t, λ_t)
//! (uniaxial) or diag(λ, λ, λ_z) (equibiaxial). The free stretch is the
//! root of σ_yy(λ, λ_t) = 0 (resp. σ_zz(λ, λ_z) = 0), found in this file by
//! bisection to machine precision on the Cauchy stress of `full_response`
//! (the point-wise coupled law — no element, no solver). Then the axial
//! force is N = σ_xx · a, with a = λ_t² L² (resp. λ λ_z L²) the current
//! area of the loaded face.
//!
//! Checked against it, each with relative tolerance 1e-6: all nodal
//! displacements (u = (F − I) X, relative to max |u|; this includes the
//! lateral stretch), the axial reaction, i.e. the sum of
//! `Solver::internal_forces` over the x-dofs of the face x = L (relative to
//! N), and every Gauss-point Cauchy stress (relative to |σ_xx|). The FE
//! error is set by the Newton tolerance (residual 1e-9 of the force scale),
//! not by discretisation: a homogeneous state is reproduced exactly by Q1.
//! Run with `--nocapture` to print the measured errors.

use laryngoscopy::engine::element::{gauss_point_cauchy, Formulation};
use laryngoscopy::engine::material::tensor::cauchy_from_pk2;
use laryngoscopy::engine::material::{
    full_response, Material, MooneyRivlin, TimeStep, VolumetricKind,
};
use laryngoscopy::engine::mesh::StructuredBlock;
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// Edge length of the cube (m).
const L: f64 = 0.01;
/// Young's modulus (Pa).
const E: f64 = 4.5e5;
/// C01 / C10.
const C01_RATIO: f64 = 0.5;
/// Relative tolerance of every comparison.
const TOL: f64 = 1e-6;
/// Load steps to the final stretch.
const STEPS: usize = 4;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Stretch λ along x; y and z free.
    Uniaxial,
    /// Stretch λ along x and y; z free.
    Equibiaxial,
}

fn material(nu: f64) -> Arc<dyn Material> {
    Arc::new(MooneyRivlin::from_young(E, nu, C01_RATIO, VolumetricKind::Quadratic).unwrap())
}

/// Cauchy stress of the material at **F**, from the point-wise coupled law.
fn cauchy(material: &dyn Material, f: &Matrix3<f64>) -> Matrix3<f64> {
    let mut scratch = vec![0.0; material.history_len()];
    let r = full_response(material, f, TimeStep { dt: 0.0 }, &[], &mut scratch);
    cauchy_from_pk2(f, &r.stress)
}

/// **F** of the 1-D solution for prescribed stretch `lambda` and free
/// stretch `free`.
fn deformation(mode: Mode, lambda: f64, free: f64) -> Matrix3<f64> {
    match mode {
        Mode::Uniaxial => Matrix3::from_diagonal(&Vector3::new(lambda, free, free)),
        Mode::Equibiaxial => Matrix3::from_diagonal(&Vector3::new(lambda, lambda, free)),
    }
}

/// The free stretch making the free normal stress vanish (σ_yy for
/// uniaxial, σ_zz for equibiaxial), by bisection: the free stress increases
/// monotonically with the free stretch, from compression at a small stretch
/// to tension at a large one.
fn free_stretch(material: &dyn Material, mode: Mode, lambda: f64) -> f64 {
    let k = match mode {
        Mode::Uniaxial => 1,
        Mode::Equibiaxial => 2,
    };
    let g = |s: f64| cauchy(material, &deformation(mode, lambda, s))[(k, k)];
    let (mut lo, mut hi) = (0.2, 3.0);
    assert!(
        g(lo) < 0.0 && g(hi) > 0.0,
        "the free stress must change sign on [{lo}, {hi}]: {} .. {}",
        g(lo),
        g(hi)
    );
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Solves the cube and compares with the 1-D solution.
fn stretch_cube(mode: Mode, lambda: f64, nu: f64, formulation: Formulation) {
    let label = format!("{mode:?} λ = {lambda}, ν = {nu}, {formulation:?}");
    let material = material(nu);

    // 1-D reference.
    let free = free_stretch(&*material, mode, lambda);
    let f_ref = deformation(mode, lambda, free);
    let sigma_ref = cauchy(&*material, &f_ref);
    let area = match mode {
        Mode::Uniaxial => free * free * L * L,
        Mode::Equibiaxial => lambda * free * L * L,
    };
    let force_ref = sigma_ref[(0, 0)] * area;

    // FE model.
    let mesh = StructuredBlock::boxed([L; 3], [2, 2, 2]).build().unwrap();
    let set = |name: &str| mesh.node_set(name).unwrap().to_vec();
    let (xmax, ymax, zmax) = (set("xmax"), set("ymax"), set("zmax"));
    let stretch = |nodes: &[usize], c: usize| Dirichlet {
        dofs: nodes.iter().map(|&n| (n, c, (lambda - 1.0) * L)).collect(),
        curve: Curve::ramp(1.0),
    };
    let mut bcs = vec![
        Dirichlet::fixed(&set("xmin"), &[0]),
        Dirichlet::fixed(&set("ymin"), &[1]),
        Dirichlet::fixed(&set("zmin"), &[2]),
        stretch(&xmax, 0),
    ];
    if mode == Mode::Equibiaxial {
        bcs.push(stretch(&ymax, 1));
    }
    let mut problem = Problem::new(mesh, material.clone());
    problem.formulation = formulation;
    problem.dirichlet = bcs;
    let mut solver = Solver::new(problem, SolverSettings::default()).unwrap();
    for k in 1..=STEPS {
        let t = k as f64 / STEPS as f64;
        solver
            .advance(t)
            .unwrap_or_else(|e| panic!("{label}: no convergence at load factor {t}: {e}"));
    }
    let mesh = &solver.problem.mesh;

    // Displacements: u = (F − I) X at every node.
    let h = f_ref - Matrix3::identity();
    let u_max = (0..mesh.n_nodes())
        .map(|n| (h * mesh.nodes[n]).norm())
        .fold(0.0, f64::max);
    let displacement = (0..mesh.n_nodes())
        .map(|n| (solver.displacement(n) - h * mesh.nodes[n]).norm() / u_max)
        .fold(0.0, f64::max);
    // Free stretch from the nodes of the free face (y = L or z = L).
    let (free_face, c) = match mode {
        Mode::Uniaxial => (ymax.clone(), 1),
        Mode::Equibiaxial => (zmax, 2),
    };
    let free_stretch = free_face
        .iter()
        .map(|&n| ((1.0 + solver.displacement(n)[c] / L) - free).abs() / free)
        .fold(0.0, f64::max);

    // Axial reaction: internal forces at the prescribed x-dofs of x = L.
    let fint = solver.internal_forces();
    let force: f64 = xmax.iter().map(|&n| fint[3 * n]).sum();
    let reaction = (force - force_ref).abs() / force_ref.abs();
    if mode == Mode::Equibiaxial {
        let force_y: f64 = ymax.iter().map(|&n| fint[3 * n + 1]).sum();
        assert!(
            (force_y - force).abs() < TOL * force.abs(),
            "{label}: equibiaxial reactions must be equal, N_x = {force}, N_y = {force_y}"
        );
    }

    // Gauss-point Cauchy stresses.
    let mut stress: f64 = 0.0;
    for e in 0..mesh.n_elements() {
        let ue = mesh.elements[e].map(|n| solver.displacement(n).into());
        let gp = gauss_point_cauchy(
            solver.element_geometry(e),
            &ue,
            &*material,
            formulation,
            TimeStep { dt: 0.0 },
            solver.element_history(e),
        );
        for (_, s) in gp {
            stress = stress.max((s - sigma_ref).norm() / sigma_ref[(0, 0)].abs());
        }
    }

    eprintln!(
        "{label}: free stretch {free:.12}, σ_xx {:.6e} Pa, N {force_ref:.6e} N; rel. errors \
         u {displacement:.1e}, free stretch {free_stretch:.1e}, N {reaction:.1e}, σ {stress:.1e}",
        sigma_ref[(0, 0)]
    );
    assert!(
        displacement < TOL,
        "{label}: nodal displacements off the homogeneous F = {f_ref} by {displacement:e} \
         (relative to max |u|)"
    );
    assert!(
        free_stretch < TOL,
        "{label}: FE free stretch off the 1-D value {free} by {free_stretch:e} (relative)"
    );
    assert!(
        reaction < TOL,
        "{label}: axial reaction {force} N, 1-D σ_xx·a = {force_ref} N, relative error \
         {reaction:e}"
    );
    assert!(
        stress < TOL,
        "{label}: Gauss-point Cauchy stress off the 1-D σ = {sigma_ref} by {stress:e} \
         (relative to |σ_xx|)"
    );
}

fn sweep(mode: Mode, lambda: f64) {
    for nu in [0.49, 0.3] {
        for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
            stretch_cube(mode, lambda, nu, formulation);
        }
    }
}

#[test]
fn one_dimensional_reference_is_stress_free_laterally_and_near_isochoric() {
    // Sanity of the reference itself: σ_yy = σ_zz = 0 to 1e-9 of σ_xx, and
    // for ν = 0.49 the volume change is small (|J − 1| < 5 %), for ν = 0.3
    // the small-strain estimate J ≈ 1 + (1 − 2ν)(λ − 1) holds roughly.
    for nu in [0.49, 0.3] {
        let m = material(nu);
        for lambda in [1.5, 0.7] {
            let lt = free_stretch(&*m, Mode::Uniaxial, lambda);
            let f = deformation(Mode::Uniaxial, lambda, lt);
            let s = cauchy(&*m, &f);
            assert!(
                s[(1, 1)].abs() < 1e-9 * s[(0, 0)].abs()
                    && s[(2, 2)].abs() < 1e-9 * s[(0, 0)].abs(),
                "ν = {nu}, λ = {lambda}: lateral stress must vanish, σ = {s}"
            );
            assert!(
                (s[(0, 0)] > 0.0) == (lambda > 1.0),
                "ν = {nu}, λ = {lambda}: axial stress must have the sign of λ − 1, σ_xx = {}",
                s[(0, 0)]
            );
            let j = f.determinant();
            if nu == 0.49 {
                assert!(
                    (j - 1.0).abs() < 0.05,
                    "ν = 0.49, λ = {lambda}: J = {j} should be close to 1"
                );
            } else {
                let estimate = 1.0 + (1.0 - 2.0 * nu) * (lambda - 1.0);
                assert!(
                    (j - estimate).abs() < 0.1,
                    "ν = 0.3, λ = {lambda}: J = {j}, small-strain estimate {estimate}"
                );
            }
        }
    }
}

/// An anchor for the reference that does not use `full_response`: in the
/// incompressible limit the closed-form Mooney-Rivlin solutions (e.g.
/// Holzapfel 2000, §7.3; Ogden 1984) are
/// σ_uni = 2 (λ² − λ⁻¹)(C10 + C01 λ⁻¹) with λ_t = λ^{-1/2}, and
/// σ_bi = 2 (λ² − λ⁻⁴)(C10 + C01 λ²) with λ_z = λ⁻². With ν = 0.49999
/// (κ/μ ≈ 3.3e4) the compressible solution differs from them by O(μ/κ);
/// tolerance 1e-3 relative.
#[test]
fn one_dimensional_reference_approaches_incompressible_closed_form() {
    let m = MooneyRivlin::from_young(E, 0.49999, C01_RATIO, VolumetricKind::Quadratic).unwrap();
    let (c10, c01) = (m.c10(), m.c01());
    for lambda in [1.5, 0.7] {
        let lt = free_stretch(&m, Mode::Uniaxial, lambda);
        let s = cauchy(&m, &deformation(Mode::Uniaxial, lambda, lt))[(0, 0)];
        let closed = 2.0 * (lambda * lambda - 1.0 / lambda) * (c10 + c01 / lambda);
        assert!(
            (s - closed).abs() < 1e-3 * closed.abs(),
            "uniaxial λ = {lambda}: σ_xx = {s}, incompressible closed form {closed}"
        );
        assert!(
            (lt - lambda.powf(-0.5)).abs() < 1e-3,
            "uniaxial λ = {lambda}: λ_t = {lt}, incompressible λ^-1/2 = {}",
            lambda.powf(-0.5)
        );
        let lz = free_stretch(&m, Mode::Equibiaxial, lambda);
        let s = cauchy(&m, &deformation(Mode::Equibiaxial, lambda, lz))[(0, 0)];
        let closed = 2.0 * (lambda.powi(2) - lambda.powi(-4)) * (c10 + c01 * lambda.powi(2));
        assert!(
            (s - closed).abs() < 1e-3 * closed.abs(),
            "equibiaxial λ = {lambda}: σ_xx = {s}, incompressible closed form {closed}"
        );
        assert!(
            (lz - lambda.powi(-2)).abs() < 1e-3,
            "equibiaxial λ = {lambda}: λ_z = {lz}, incompressible λ^-2 = {}",
            lambda.powi(-2)
        );
    }
}

/// Reference and tolerance: see the module documentation (1-D solution of
/// the same U(J), relative 1e-6).
#[test]
fn uniaxial_tension_matches_one_dimensional_solution() {
    sweep(Mode::Uniaxial, 1.5);
}

/// Reference and tolerance: see the module documentation (1-D solution of
/// the same U(J), relative 1e-6).
#[test]
fn uniaxial_compression_matches_one_dimensional_solution() {
    sweep(Mode::Uniaxial, 0.7);
}

/// Reference and tolerance: see the module documentation (1-D solution of
/// the same U(J), relative 1e-6); also N_x = N_y to 1e-6.
#[test]
fn equibiaxial_tension_matches_one_dimensional_solution() {
    sweep(Mode::Equibiaxial, 1.5);
}

/// Reference and tolerance: see the module documentation (1-D solution of
/// the same U(J), relative 1e-6); also N_x = N_y to 1e-6.
#[test]
fn equibiaxial_compression_matches_one_dimensional_solution() {
    sweep(Mode::Equibiaxial, 0.7);
}
