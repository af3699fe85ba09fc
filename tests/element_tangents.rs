//! Consistency of the discrete operators with their own derivatives.
//!
//! For every element kernel and every interaction the internal force must be
//! the gradient of the reported energy, **f** = ∂Π/∂**u**, and the tangent
//! the Jacobian of the force, **K** = ∂**f**/∂**u**. Both are checked by
//! central finite differences,
//!
//! ```text
//! f_i ≈ (Π(u + h eᵢ) − Π(u − h eᵢ)) / 2h,   K_ij ≈ (f_i(u + h eⱼ) − f_i(u − h eⱼ)) / 2h,
//! ```
//!
//! at a non-trivial state: a distorted element (nodes moved by up to 15 % of
//! its size), a rigid rotation of 0.3 rad and pseudo-random nodal
//! displacements of 10 % of the element size. The step is h = 1e-6 · (element
//! size); the truncation error O(h²/ℓ²) ≈ 1e-10 and the rounding error
//! O(ε Π/(h ‖f‖)) ≈ 1e-10 are far below the tolerance
//! ‖FD − analytic‖ / ‖analytic‖ < 1e-6 (vector or Frobenius norm). Tangents
//! that are symmetric in theory must be so to 1e-12 (rounding).
//!
//! The viscoelastic kernel is checked at a frozen `history_old` obtained from
//! three earlier steps: its energy is the incremental potential of the step,
//! so both identities hold exactly for the time-discrete update.
//!
//! The surface-load kernels (dead and follower pressure, traction) have
//! their own finite-difference tangent tests in `tests/surface_load_tangents.rs`
//! (kernel and assembled load stiffness), and the plane contact in
//! `tests/contact_tangents.rs`. Here the pressures are also checked through
//! the solver against exact homogeneous solutions (hydrostatic and uniaxial
//! compression), and their tangents through the quadratic convergence of
//! pure Newton iterations.
//!
//! Run with `cargo test --release --test element_tangents -- --nocapture` to
//! print the errors.

use laryngoscopy::engine::element::{
    hex8_kernel, ElementGeometry, ElementOutput, Formulation, Want,
};
use laryngoscopy::engine::material::{
    LinearElastic, Material, MooneyRivlin, SimoViscoelastic, TimeStep, VolumetricKind,
};
use laryngoscopy::engine::mesh::{Mesh, Point, StructuredBlock};
use laryngoscopy::engine::problem::{
    Anchor, BodyForce, Configuration, Curve, Dirichlet, Interaction, LocalContribution, Problem,
    Spring, SpringKind, SurfaceLoad, SurfaceLoadKind,
};
use laryngoscopy::engine::reference_cell::HEX_NODE_COORDS;
use laryngoscopy::engine::rigid::RigidBody;
use laryngoscopy::engine::solver::{IncrementReport, Solver, SolverSettings};
use nalgebra::{Rotation3, Unit, Vector3};
use std::f64::consts::PI;
use std::sync::Arc;

/// Edge length of the checked element (m).
const SIZE: f64 = 0.02;
/// Finite-difference step relative to the element size.
const H_REL: f64 = 1e-6;
/// Relative tolerance of the finite-difference checks.
const FD_TOL: f64 = 1e-6;
/// Relative tolerance of the symmetry checks (rounding only).
const SYM_TOL: f64 = 1e-12;

/// Tongue-like Young's modulus (Pa).
const E: f64 = 6e3;

// ---------------------------------------------------------------------------
// Finite-difference machinery
// ---------------------------------------------------------------------------

/// Deterministic pseudo-random numbers in [−1, 1) (SplitMix64).
fn unit_random(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
}

fn random_vector(state: &mut u64) -> Vector3<f64> {
    Vector3::new(unit_random(state), unit_random(state), unit_random(state))
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// ‖a − b‖ / ‖b‖.
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b)
}

/// ‖K − Kᵀ‖ / ‖K‖ of a row-major n×n matrix.
fn asymmetry(k: &[f64], n: usize) -> f64 {
    let kt: Vec<f64> = (0..n * n).map(|ij| k[(ij % n) * n + ij / n]).collect();
    relative_error(&kt, k)
}

/// Central-difference gradient of a scalar function.
fn fd_gradient(u: &[f64], h: f64, mut energy: impl FnMut(&[f64]) -> f64) -> Vec<f64> {
    let mut v = u.to_vec();
    (0..u.len())
        .map(|i| {
            v[i] = u[i] + h;
            let plus = energy(&v);
            v[i] = u[i] - h;
            let minus = energy(&v);
            v[i] = u[i];
            (plus - minus) / (2.0 * h)
        })
        .collect()
}

/// Central-difference Jacobian J_ij = ∂f_i/∂u_j of a vector function, row-major.
fn fd_jacobian(u: &[f64], h: f64, mut force: impl FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let n = u.len();
    let mut v = u.to_vec();
    let mut jac = vec![0.0; n * n];
    for j in 0..n {
        v[j] = u[j] + h;
        let plus = force(&v);
        v[j] = u[j] - h;
        let minus = force(&v);
        v[j] = u[j];
        assert_eq!(plus.len(), n);
        for i in 0..n {
            jac[i * n + j] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    jac
}

// ---------------------------------------------------------------------------
// Element kernels
// ---------------------------------------------------------------------------

/// A distorted brick of edge ≈ `SIZE`: the corners of a cube, each moved by
/// up to 15 % of its edge in every direction.
fn distorted_element() -> [Point; 8] {
    let mut seed = 17;
    HEX_NODE_COORDS.map(|c| {
        let corner = Point::new(c[0], c[1], c[2]) * (0.5 * SIZE);
        corner + random_vector(&mut seed) * (0.15 * SIZE)
    })
}

/// Nodal displacements: a rigid rotation of 0.3 rad plus pseudo-random
/// displacements of `amplitude` · `SIZE`.
fn deformed_state(x: &[Point; 8], seed: u64, amplitude: f64) -> Vec<f64> {
    let axis = Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0));
    let rot = Rotation3::from_axis_angle(&axis, 0.3);
    let mut seed = seed;
    let mut u = Vec::with_capacity(24);
    for xa in x {
        let ua = (rot * xa - xa) + random_vector(&mut seed) * (amplitude * SIZE);
        u.extend_from_slice(ua.as_slice());
    }
    u
}

fn nodal(u: &[f64]) -> [[f64; 3]; 8] {
    std::array::from_fn(|a| [u[3 * a], u[3 * a + 1], u[3 * a + 2]])
}

/// One material in one formulation, with the history of its last converged
/// step and the size of the checked step.
struct ElementCase {
    label: String,
    material: Arc<dyn Material>,
    formulation: Formulation,
    step: TimeStep,
    history_old: Vec<f64>,
}

impl ElementCase {
    fn elastic(label: &str, material: Arc<dyn Material>, formulation: Formulation) -> Self {
        let hl = material.history_len();
        let mut history_old = vec![0.0; 8 * hl];
        if hl > 0 {
            history_old
                .chunks_mut(hl)
                .for_each(|g| material.init_history(g));
        }
        Self {
            label: format!("{label}/{formulation:?}"),
            material,
            formulation,
            step: TimeStep { dt: 0.0 },
            history_old,
        }
    }

    /// Energy, force and tangent at `u` with the frozen `history_old`.
    fn eval(&self, geom: &ElementGeometry, u: &[f64], want: Want) -> ElementOutput {
        let mut history_new = vec![0.0; self.history_old.len()];
        let mut out = ElementOutput::default();
        hex8_kernel(
            geom,
            &nodal(u),
            &*self.material,
            self.formulation,
            self.step,
            &self.history_old,
            &mut history_new,
            want,
            &mut out,
        )
        .unwrap_or_else(|e| panic!("{}: kernel failed: {e:?}", self.label));
        out
    }
}

/// Viscoelastic Mooney-Rivlin (ν = 0.49, C01/C10 = 0.5, g∞ = 0.3, τ = 0.3,
/// 2, 20 s), Δt = 0.5 s, after three steps along a path that ends away from
/// the checked state, so that every history term is non-zero.
fn viscoelastic_case(
    geom: &ElementGeometry,
    x: &[Point; 8],
    formulation: Formulation,
) -> ElementCase {
    let elastic = MooneyRivlin::from_young(E, 0.49, 0.5, VolumetricKind::Quadratic).unwrap();
    let material = SimoViscoelastic::equal_terms(elastic, 0.3, &[0.3, 2.0, 20.0]).unwrap();
    let hl = material.history_len();
    let material: Arc<dyn Material> = Arc::new(material);
    let mut case = ElementCase::elastic("viscoelastic dt=0.5", material, formulation);
    case.step = TimeStep { dt: 0.5 };
    let target = deformed_state(x, 99, 0.1);
    for k in 1..=3 {
        let noise = deformed_state(x, 1000 + k, 0.02);
        let u: Vec<f64> = target
            .iter()
            .zip(&noise)
            .map(|(t, n)| t * (k as f64 / 4.0) + n)
            .collect();
        let mut history_new = vec![0.0; 8 * hl];
        let mut out = ElementOutput::default();
        hex8_kernel(
            geom,
            &nodal(&u),
            &*case.material,
            formulation,
            case.step,
            &case.history_old,
            &mut history_new,
            Want::Residual,
            &mut out,
        )
        .expect("history path");
        case.history_old = history_new;
    }
    let h = &case.history_old;
    assert!(
        h.chunks(6).all(|c| norm(c) > 1e-3 * E),
        "every history tensor should be non-zero (‖H‖ > 1e-3 E)"
    );
    case
}

fn element_cases(geom: &ElementGeometry, x: &[Point; 8]) -> Vec<ElementCase> {
    let q = VolumetricKind::Quadratic;
    let mut cases = Vec::new();
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        let elastic: [(&str, Arc<dyn Material>); 6] = [
            (
                "neo-Hookean nu=0.45 SimoTaylor",
                Arc::new(
                    MooneyRivlin::from_young(E, 0.45, 0.0, VolumetricKind::SimoTaylor).unwrap(),
                ),
            ),
            (
                "neo-Hookean nu=0.49 quadratic",
                Arc::new(MooneyRivlin::neo_hookean(E / 2.98, E / 0.06, q).unwrap()),
            ),
            (
                "Mooney-Rivlin R=0.5 nu=0.49 quadratic",
                Arc::new(MooneyRivlin::from_young(E, 0.49, 0.5, q).unwrap()),
            ),
            (
                "Mooney-Rivlin R=0.5 nu=0.4999 quadratic",
                Arc::new(MooneyRivlin::from_young(E, 0.4999, 0.5, q).unwrap()),
            ),
            (
                "Mooney-Rivlin R=0.5 nu=0.4999 LogSquared",
                Arc::new(
                    MooneyRivlin::from_young(E, 0.4999, 0.5, VolumetricKind::LogSquared).unwrap(),
                ),
            ),
            (
                "linear elastic nu=0.45",
                Arc::new(LinearElastic::new(E, 0.45).unwrap()),
            ),
        ];
        for (label, material) in elastic {
            cases.push(ElementCase::elastic(label, material, formulation));
        }
        cases.push(viscoelastic_case(geom, x, formulation));
    }
    cases
}

/// The checked element, its state and the cases.
fn element_setup() -> (ElementGeometry, Vec<f64>, Vec<ElementCase>) {
    let x = distorted_element();
    let geom = ElementGeometry::new(&x).expect("the distorted element is valid");
    let u = deformed_state(&x, 7, 0.1);
    let cases = element_cases(&geom, &x);
    (geom, u, cases)
}

/// The residual-only path (first Piola-Kirchhoff form, stress without
/// tangent, used by the quasi-Newton iterations) gives the energy, force,
/// volume ratio and updated history of the tangent path to rounding.
#[test]
fn residual_path_equals_the_tangent_path() {
    let (geom, u, cases) = element_setup();
    for case in &cases {
        let mut h_res = vec![0.0; case.history_old.len()];
        let mut h_tan = vec![0.0; case.history_old.len()];
        let mut res = ElementOutput::default();
        let mut tan = ElementOutput::default();
        for (want, h, out) in [
            (Want::Residual, &mut h_res, &mut res),
            (Want::Tangent, &mut h_tan, &mut tan),
        ] {
            hex8_kernel(
                &geom,
                &nodal(&u),
                &*case.material,
                case.formulation,
                case.step,
                &case.history_old,
                h,
                want,
                out,
            )
            .unwrap();
        }
        let err = relative_error(&res.force, &tan.force);
        assert!(err < 1e-12, "{}: force differs by {err:e}", case.label);
        assert!(
            (res.energy - tan.energy).abs() <= 1e-12 * tan.energy.abs().max(1e-30),
            "{}: energy {} vs {}",
            case.label,
            res.energy,
            tan.energy
        );
        assert_eq!(res.theta, tan.theta, "{}", case.label);
        let herr = relative_error(&h_res, &h_tan);
        assert!(
            h_tan.is_empty() || herr < 1e-12,
            "{}: history differs by {herr:e}",
            case.label
        );
    }
}

#[test]
fn element_force_is_the_gradient_of_its_energy() {
    let (geom, u, cases) = element_setup();
    let h = H_REL * SIZE;
    eprintln!("f = ∂Π/∂u (central FD, h = {h:e} m):");
    for case in &cases {
        let exact = case.eval(&geom, &u, Want::Residual);
        let fd = fd_gradient(&u, h, |v| case.eval(&geom, v, Want::Residual).energy);
        let err = relative_error(&fd, &exact.force);
        eprintln!(
            "  {:<52} ‖f_FD − f‖/‖f‖ = {err:.2e}  (θ = {:.4})",
            case.label, exact.theta
        );
        assert!(
            err < FD_TOL,
            "{}: internal force is not the gradient of the energy: relative error {err:e} ≥ {FD_TOL:e}",
            case.label
        );
    }
}

#[test]
fn element_stiffness_is_the_jacobian_of_its_force() {
    let (geom, u, cases) = element_setup();
    let h = H_REL * SIZE;
    eprintln!("K = ∂f/∂u (central FD, h = {h:e} m):");
    for case in &cases {
        let exact = case.eval(&geom, &u, Want::Tangent);
        let fd = fd_jacobian(&u, h, |v| {
            case.eval(&geom, v, Want::Residual).force.to_vec()
        });
        let err = relative_error(&fd, &exact.stiffness);
        eprintln!("  {:<52} ‖K_FD − K‖/‖K‖ = {err:.2e}", case.label);
        assert!(
            err < FD_TOL,
            "{}: stiffness is not the Jacobian of the force: relative error {err:e} ≥ {FD_TOL:e}",
            case.label
        );
        // The tangent call must return the same force as the residual call.
        let f_res = case.eval(&geom, &u, Want::Residual).force;
        assert!(
            relative_error(&exact.force, &f_res) < 1e-14,
            "{}: Want::Tangent and Want::Residual return different forces",
            case.label
        );
    }
}

#[test]
fn element_stiffness_is_symmetric() {
    let (geom, u, cases) = element_setup();
    for case in &cases {
        let k = case.eval(&geom, &u, Want::Tangent).stiffness;
        let a = asymmetry(&k, 24);
        eprintln!("  {:<52} ‖K − Kᵀ‖/‖K‖ = {a:.2e}", case.label);
        assert!(
            a < SYM_TOL,
            "{}: hyperelastic (or incremental-potential) tangent is not symmetric: {a:e} ≥ {SYM_TOL:e}",
            case.label
        );
    }
}

#[test]
fn finite_difference_check_resolves_the_viscoelastic_algorithmic_factor() {
    // Control: the check must be able to fail. The tangent of a Δt = 0.5 s
    // step against the force of a Δt = 0.6 s step differs only through the
    // algorithmic factor g∞ + Σ gᵢ γᵢ(Δt) of the isochoric part (≈ 2 %
    // apart; ≈ 6e-4 of ‖K‖, since the volumetric part does not relax). The
    // FD check must report that as an error at least 100 times its tolerance.
    let (geom, u, cases) = element_setup();
    let h = H_REL * SIZE;
    for case in cases.iter().filter(|c| c.material.history_len() > 0) {
        let k = case.eval(&geom, &u, Want::Tangent).stiffness;
        let other = ElementCase {
            label: case.label.clone(),
            material: case.material.clone(),
            formulation: case.formulation,
            step: TimeStep { dt: 0.6 },
            history_old: case.history_old.clone(),
        };
        let fd = fd_jacobian(&u, h, |v| {
            other.eval(&geom, v, Want::Residual).force.to_vec()
        });
        let err = relative_error(&fd, &k);
        eprintln!(
            "  {:<52} K(Δt = 0.5) vs FD of f(Δt = 0.6): {err:.2e}",
            case.label
        );
        assert!(
            err > 1e2 * FD_TOL,
            "{}: the FD check cannot tell Δt = 0.5 from 0.6 (error {err:e})",
            case.label
        );
    }
}

#[test]
fn element_kernel_reads_only_the_old_history() {
    // The solver reuses its history_new buffer across iterations, so the
    // kernel must write it without reading it: a buffer filled with NaN and
    // one filled with zeros must give bit-identical energy, force, tangent
    // and updated history, and the update must differ from history_old.
    let (geom, u, cases) = element_setup();
    for case in cases.iter().filter(|c| c.material.history_len() > 0) {
        let run = |fill: f64| {
            let mut history_new = vec![fill; case.history_old.len()];
            let mut out = ElementOutput::default();
            hex8_kernel(
                &geom,
                &nodal(&u),
                &*case.material,
                case.formulation,
                case.step,
                &case.history_old,
                &mut history_new,
                Want::Tangent,
                &mut out,
            )
            .expect("kernel");
            (out, history_new)
        };
        let (a, ha) = run(f64::NAN);
        let (b, hb) = run(0.0);
        assert!(
            a.energy == b.energy && a.force == b.force && a.stiffness == b.stiffness,
            "{}: the kernel output depends on the incoming history_new buffer",
            case.label
        );
        assert_eq!(
            ha, hb,
            "{}: the updated history depends on the incoming buffer",
            case.label
        );
        assert!(
            relative_error(&ha, &case.history_old) > 1e-3,
            "{}: the step should update the history",
            case.label
        );
    }
}

// ---------------------------------------------------------------------------
// Interactions: springs and forces on rigid bodies
// ---------------------------------------------------------------------------

/// A one-element mesh, a hinge (one axis) and a ball joint (three Cardan
/// axes), and the global dof vector of a deformed and rotated state.
struct Scene {
    problem: Problem,
    offsets: Vec<usize>,
    time: f64,
}

impl Scene {
    fn new() -> (Self, Vec<f64>) {
        let mesh = StructuredBlock::boxed([1.0, 0.8, 1.2], [1, 1, 1])
            .build()
            .unwrap();
        let mut problem = Problem::new(mesh, Arc::new(LinearElastic::new(E, 0.3).unwrap()));
        problem.bodies = vec![
            RigidBody::new(
                "hinge",
                Point::new(1.5, 0.2, 0.5),
                vec![Vector3::new(0.2, -0.4, 1.0)],
            )
            .unwrap(),
            RigidBody::new(
                "ball",
                Point::new(-0.6, 0.4, 1.1),
                vec![Vector3::z(), Vector3::new(1.0, 1.0, 0.0), Vector3::x()],
            )
            .unwrap(),
        ];
        let offsets = problem.body_offsets();
        let mut u = vec![0.0; problem.n_dofs()];
        let mut seed = 31;
        for v in u.iter_mut().take(3 * problem.mesh.n_nodes()) {
            *v = 0.1 * unit_random(&mut seed);
        }
        u[offsets[0]] = 0.4;
        u[offsets[1]..offsets[1] + 3].copy_from_slice(&[0.3, -0.7, 0.2]);
        (
            Self {
                problem,
                offsets,
                time: 0.7,
            },
            u,
        )
    }

    fn config<'a>(&'a self, u: &'a [f64]) -> Configuration<'a> {
        Configuration {
            time: self.time,
            mesh: &self.problem.mesh,
            bodies: &self.problem.bodies,
            u,
            body_offsets: &self.offsets,
            u_old: u,
            dt: 0.0,
        }
    }

    /// Energy, force and tangent of one interaction scattered to the global
    /// dofs (summing repeated dofs, as the solver does).
    fn global(&self, inter: &dyn Interaction, u: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        let n = u.len();
        let zero = vec![0.0; n];
        let dofs = inter.dofs(&self.config(&zero));
        let m = dofs.len();
        let mut energy = 0.0;
        let mut fl = vec![0.0; m];
        let mut kl = vec![0.0; m * m];
        inter.evaluate(
            &self.config(u),
            LocalContribution {
                energy: &mut energy,
                force: &mut fl,
                tangent: Some(&mut kl),
            },
        );
        let mut f = vec![0.0; n];
        let mut k = vec![0.0; n * n];
        for (i, &gi) in dofs.iter().enumerate() {
            f[gi] += fl[i];
            for (j, &gj) in dofs.iter().enumerate() {
                k[gi * n + gj] += kl[i * m + j];
            }
        }
        (energy, f, k)
    }
}

fn interactions(mesh: &Mesh) -> Vec<(&'static str, Arc<dyn Interaction>, bool)> {
    let hinge_point = Point::new(1.9, 0.6, 0.3);
    let ball_point = Point::new(-0.2, 1.0, 1.5);
    let hinge = Anchor::Body {
        body: 0,
        point: hinge_point,
    };
    let ball = Anchor::Body {
        body: 1,
        point: ball_point,
    };
    let ground = Anchor::Ground(Point::new(0.3, -0.5, 2.0));
    let spring = |a, b, kind| -> Arc<dyn Interaction> {
        Arc::new(Spring {
            a,
            b,
            stiffness: 50.0,
            kind,
        })
    };
    let linear = SpringKind::Linear;
    let axial = SpringKind::Axial { rest_length: None };
    let axial_l0 = SpringKind::Axial {
        rest_length: Some(0.5),
    };
    let force = |body, point, follower| -> Arc<dyn Interaction> {
        Arc::new(BodyForce {
            body,
            point,
            force: Vector3::new(1.5, -2.0, 0.7),
            follower,
            curve: Curve::ramp(1.0),
        })
    };
    assert_eq!(mesh.n_nodes(), 8);
    // (label, interaction, conservative)
    vec![
        (
            "linear spring node-node",
            spring(Anchor::Node(0), Anchor::Node(6), linear),
            true,
        ),
        (
            "axial spring node-node (L0 initial)",
            spring(Anchor::Node(0), Anchor::Node(6), axial),
            true,
        ),
        (
            "axial spring node-node (L0 = 0.5)",
            spring(Anchor::Node(1), Anchor::Node(7), axial_l0),
            true,
        ),
        (
            "linear spring node-ground",
            spring(Anchor::Node(5), ground, linear),
            true,
        ),
        (
            "axial spring ground-node",
            spring(ground, Anchor::Node(5), axial),
            true,
        ),
        (
            "linear spring node-hinge",
            spring(Anchor::Node(2), hinge, linear),
            true,
        ),
        (
            "axial spring hinge-node",
            spring(hinge, Anchor::Node(2), axial),
            true,
        ),
        (
            "linear spring node-ball",
            spring(Anchor::Node(4), ball, linear),
            true,
        ),
        (
            "axial spring node-ball (L0 = 0.5)",
            spring(Anchor::Node(4), ball, axial_l0),
            true,
        ),
        ("axial spring hinge-ball", spring(hinge, ball, axial), true),
        (
            "linear spring ball-ground",
            spring(ball, ground, linear),
            true,
        ),
        ("dead force on hinge", force(0, hinge_point, false), true),
        ("dead force on ball", force(1, ball_point, false), true),
        (
            "follower force on hinge",
            force(0, hinge_point, true),
            false,
        ),
        ("follower force on ball", force(1, ball_point, true), false),
    ]
}

#[test]
fn interaction_forces_are_energy_gradients_and_tangents_are_force_jacobians() {
    let (scene, u) = Scene::new();
    // Lengths and pivot distances are O(1 m) and angles O(1 rad), so one
    // step serves both. The tangent error is relative to max(‖K‖, ‖f‖/ℓ),
    // ℓ = 1 m, because a body-fixed force on a hinge has K ≡ 0.
    let h = H_REL;
    eprintln!("interactions (central FD, h = {h:e}):");
    for (label, inter, conservative) in interactions(&scene.problem.mesh) {
        let (_, f, k) = scene.global(&*inter, &u);
        assert!(
            norm(&f) > 0.0,
            "{label}: the checked state should load the interaction"
        );
        let k_fd = fd_jacobian(&u, h, |v| scene.global(&*inter, v).1);
        let diff: Vec<f64> = k_fd.iter().zip(&k).map(|(a, b)| a - b).collect();
        let k_err = norm(&diff) / norm(&k).max(norm(&f));
        let f_err = if conservative {
            let f_fd = fd_gradient(&u, h, |v| scene.global(&*inter, v).0);
            relative_error(&f_fd, &f)
        } else {
            f64::NAN
        };
        let sym = if norm(&k) > 0.0 {
            asymmetry(&k, u.len())
        } else {
            0.0
        };
        eprintln!(
            "  {label:<38} ‖f_FD − f‖/‖f‖ = {f_err:.2e}  ‖K_FD − K‖/‖K‖ = {k_err:.2e}  ‖K − Kᵀ‖/‖K‖ = {sym:.2e}  symmetric() = {}",
            inter.symmetric()
        );
        if conservative {
            assert!(
                f_err < FD_TOL,
                "{label}: force is not the gradient of the energy: relative error {f_err:e} ≥ {FD_TOL:e}"
            );
        }
        assert!(
            k_err < FD_TOL,
            "{label}: tangent is not the Jacobian of the force: relative error {k_err:e} ≥ {FD_TOL:e}"
        );
        if inter.symmetric() {
            assert!(
                sym < SYM_TOL,
                "{label}: declares a symmetric tangent but ‖K − Kᵀ‖/‖K‖ = {sym:e}"
            );
        }
    }
}

#[test]
fn follower_force_on_a_hinge_is_a_constant_moment() {
    // On a single fixed axis a body-fixed force F₀ at r₀ exerts the moment
    // a · R(r₀ × F₀) = a · (r₀ × F₀), independent of the angle: the
    // generalised force is constant and its tangent vanishes identically
    // (∂²x/∂θ² · R F₀ + ∂x/∂θ · ∂(R F₀)/∂θ = −[a]×x · [a]×F + [a]×x · [a]×F).
    let (scene, u) = Scene::new();
    let hinge = &scene.problem.bodies[0];
    let (point, force) = (Point::new(1.9, 0.6, 0.3), Vector3::new(1.5, -2.0, 0.7));
    let inter = BodyForce {
        body: 0,
        point,
        force,
        follower: true,
        curve: Curve::constant(),
    };
    let (_, f, k) = scene.global(&inter, &u);
    let moment = hinge.axes[0].dot(&(point - hinge.pivot).cross(&force));
    let q = f[scene.offsets[0]];
    assert!(
        (q + moment).abs() < 1e-12 * moment.abs(),
        "generalised force {q} should be minus the axial moment {moment} (to 1e-12)"
    );
    assert!(
        norm(&k) < 1e-12 * moment.abs(),
        "the tangent of a constant moment must vanish, ‖K‖ = {:e}",
        norm(&k)
    );
}

#[test]
fn follower_force_on_a_ball_joint_has_an_unsymmetric_tangent() {
    // A body-fixed force on a three-axis body exerts a follower moment, whose
    // tangent is not symmetric; the interaction must say so, or the solver
    // would pick Cholesky for an unsymmetric matrix.
    let (scene, u) = Scene::new();
    let ball_force = BodyForce {
        body: 1,
        point: Point::new(-0.2, 1.0, 1.5),
        force: Vector3::new(1.5, -2.0, 0.7),
        follower: true,
        curve: Curve::constant(),
    };
    let (_, _, k) = scene.global(&ball_force, &u);
    let sym = asymmetry(&k, u.len());
    assert!(
        sym > 1e-3,
        "expected a clearly unsymmetric follower tangent, got {sym:e}"
    );
    assert!(
        !ball_force.symmetric(),
        "a follower force must report an unsymmetric tangent"
    );
}

// ---------------------------------------------------------------------------
// Pressure loads, through the solver
// ---------------------------------------------------------------------------

/// Residuals below this fraction of the first are treated as round-off.
const ROUND_OFF: f64 = 1e-12;

/// Over the asymptotic range (r_k/r₀ ≤ 1e-2, r_{k+1}/r₀ > `ROUND_OFF`):
/// (k, q_k = ln(r_{k+1}/r_k)/ln(r_k/r_{k−1}), C_k = (r_{k+1}/r₀)/(r_k/r₀)²).
fn convergence_orders(residuals: &[f64]) -> Vec<(usize, f64, f64)> {
    let r0 = residuals[0];
    let rho: Vec<f64> = residuals.iter().map(|r| r / r0).collect();
    (1..rho.len().saturating_sub(1))
        .filter(|&k| rho[k] <= 1e-2 && rho[k + 1] > ROUND_OFF)
        .map(|k| {
            let q = (rho[k + 1] / rho[k]).ln() / (rho[k] / rho[k - 1]).ln();
            (k, q, rho[k + 1] / (rho[k] * rho[k]))
        })
        .collect()
}

fn print_history(label: &str, rep: &IncrementReport) {
    let r0 = rep.residuals[0];
    eprintln!(
        "  {label}: {} iterations, {:?}",
        rep.iterations, rep.factorization
    );
    for (k, r) in rep.residuals.iter().enumerate() {
        eprintln!("    k = {k:2}  |R| = {r:.3e} N  |R|/|R0| = {:.3e}", r / r0);
    }
}

/// Asserts quadratic convergence: C_k ≤ 1e2 over the asymptotic range and
/// the last order estimate before round-off q ≥ 1.8.
fn assert_quadratic(label: &str, rep: &IncrementReport) {
    let orders = convergence_orders(&rep.residuals);
    for &(k, q, c) in &orders {
        eprintln!("    k = {k}: q_k = {q:.3}, C_k = r_(k+1) r0 / r_k² = {c:.3e}");
        assert!(
            c <= 1e2,
            "{label}: r_(k+1)/r_k² is not bounded: C_{k} = {c:e} > 1e2 (residuals {:?})",
            rep.residuals
        );
    }
    let &(k, q, _) = orders.last().unwrap_or_else(|| {
        panic!("{label}: too few iterations above round-off to estimate an order")
    });
    assert!(
        q >= 1.8,
        "{label}: Newton converges with order {q:.3} < 1.8 at iteration {k} (residuals {:?}); the tangent is not the derivative of the residual",
        rep.residuals
    );
}

fn newton_settings() -> SolverSettings {
    SolverSettings {
        line_search: false,
        residual_tolerance: 1e-12,
        energy_tolerance: 1e-24,
        ..SolverSettings::default()
    }
}

/// A cube of edge `SIZE` in 2×2×2 elements, with its interior and boundary
/// distorted smoothly (curved faces) but its corners (0,0,0), (1,0,0),
/// (0,1,0) kept on the x-axis and in the xy-plane.
fn distorted_cube() -> Mesh {
    StructuredBlock::mapped([2, 2, 2], |p: Point| {
        let bubble = (PI * p.x).sin() * (PI * p.y).sin() * (PI * p.z).sin();
        let d = Vector3::new(
            0.12 * p.y * p.z + 0.06 * bubble,
            0.10 * p.z * p.x - 0.05 * bubble,
            0.08 * p.x * p.y + 0.04 * bubble,
        );
        (p + d) * SIZE
    })
    .build()
    .unwrap()
}

#[test]
fn hydrostatic_follower_pressure_gives_the_exact_uniform_dilatation() {
    // A body of any shape under a follower pressure p on its whole surface
    // deforms homogeneously, F = λI: the isochoric stress vanishes, σ = U'(J) I,
    // and equilibrium is U'(J) = −p, i.e. J = 1 − p/κ for U = κ/2 (J − 1)².
    // The homogeneous field is in the trilinear space and both the volume
    // and the face integrals are exact for it, so the discrete solution is
    // exact up to the Newton tolerance. Rigid motions are suppressed by six
    // constraints compatible with a dilatation about node 0.
    let (mu, kappa): (f64, f64) = (2e3, 4e4);
    let p = 0.25 * kappa;
    let j_exact = 1.0 - p / kappa;
    let lambda = j_exact.cbrt();
    eprintln!("hydrostatic follower pressure p = {p} Pa: exact J = {j_exact}, λ = {lambda:.12}");
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        for c01_ratio in [0.0, 0.5] {
            let c10 = 0.5 * mu / (1.0 + c01_ratio);
            let material = MooneyRivlin::new(
                c10,
                c01_ratio * c10,
                laryngoscopy::engine::material::Volumetric::quadratic(kappa),
            )
            .unwrap();
            let mesh = distorted_cube();
            let mut problem = Problem::new(mesh, Arc::new(material));
            problem.formulation = formulation;
            let (origin, on_x, in_xy) = (0, 2, 6);
            assert_eq!(problem.mesh.nodes[origin], Point::zeros());
            assert!(problem.mesh.nodes[on_x].y == 0.0 && problem.mesh.nodes[on_x].z == 0.0);
            assert!(problem.mesh.nodes[in_xy].z == 0.0);
            problem.dirichlet.push(Dirichlet {
                dofs: vec![
                    (origin, 0, 0.0),
                    (origin, 1, 0.0),
                    (origin, 2, 0.0),
                    (on_x, 1, 0.0),
                    (on_x, 2, 0.0),
                    (in_xy, 2, 0.0),
                ],
                curve: Curve::constant(),
            });
            for set in ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"] {
                problem.surface_loads.push(SurfaceLoad {
                    faces: problem.mesh.face_set(set).unwrap().to_vec(),
                    kind: SurfaceLoadKind::Pressure {
                        magnitude: p,
                        follower: true,
                    },
                    curve: Curve::ramp(1.0),
                });
            }
            let mut solver = Solver::new(problem, newton_settings()).unwrap();
            let rep = solver.increment(1.0).expect("pure Newton converges");
            let label = format!("C01/C10 = {c01_ratio}, {formulation:?}");
            print_history(&label, &rep);
            let mesh = &solver.problem.mesh;
            let err = (0..mesh.n_nodes())
                .map(|n| (solver.displacement(n) - mesh.nodes[n] * (lambda - 1.0)).norm())
                .fold(0.0, f64::max)
                / ((1.0 - lambda) * SIZE);
            let theta_err = solver
                .element_volume_ratios()
                .iter()
                .map(|t| (t - j_exact).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "    max |u − (λ−1)X| / (|λ−1| L) = {err:.2e}, max |θ − J| = {theta_err:.2e}"
            );
            assert!(
                err < 1e-9,
                "{label}: displacements differ from the exact uniform dilatation by {err:e} (relative)"
            );
            assert!(
                theta_err < 1e-10,
                "{label}: element volume ratios differ from J by {theta_err:e}"
            );
            assert_quadratic(&label, &rep);
        }
    }
}

/// Cauchy stresses (σ_xx, σ_zz) of the uncoupled neo-Hookean material
/// ψ = μ/2 (Ī₁ − 3) + κ/2 (J − 1)² at F = diag(a, a, c):
/// σ = μ J^{−5/3} dev b + κ (J − 1) I.
fn neo_hookean_uniaxial_stress(mu: f64, kappa: f64, a: f64, c: f64) -> (f64, f64) {
    let j = a * a * c;
    let s = mu * j.powf(-5.0 / 3.0);
    let pressure = kappa * (j - 1.0);
    let tr3 = (2.0 * a * a + c * c) / 3.0;
    (s * (a * a - tr3) + pressure, s * (c * c - tr3) + pressure)
}

/// Lateral and axial stretches (a, c) of uniaxial compression by p:
/// σ_xx = 0 and σ_zz = −p (follower: per current area) or
/// P_zz = a² σ_zz = −p (dead: per reference area). Newton with a
/// central-difference Jacobian, converged to 1e-15 relative.
fn uniaxial_stretches(mu: f64, kappa: f64, p: f64, follower: bool) -> (f64, f64) {
    let residual = |a: f64, c: f64| {
        let (sxx, szz) = neo_hookean_uniaxial_stress(mu, kappa, a, c);
        let axial = if follower { szz } else { a * a * szz };
        [sxx / mu, (axial + p) / mu]
    };
    let (mut a, mut c) = (1.0, 1.0);
    for _ in 0..50 {
        let r = residual(a, c);
        let h = 1e-7;
        let ra = residual(a + h, c);
        let rm = residual(a - h, c);
        let ca = residual(a, c + h);
        let cm = residual(a, c - h);
        let j = [
            [(ra[0] - rm[0]) / (2.0 * h), (ca[0] - cm[0]) / (2.0 * h)],
            [(ra[1] - rm[1]) / (2.0 * h), (ca[1] - cm[1]) / (2.0 * h)],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let da = (r[0] * j[1][1] - r[1] * j[0][1]) / det;
        let dc = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
        a -= da;
        c -= dc;
        if da.abs() + dc.abs() < 1e-15 {
            break;
        }
    }
    let r = residual(a, c);
    assert!(
        r[0].abs() + r[1].abs() < 1e-12,
        "reference solution did not converge"
    );
    (a, c)
}

#[test]
fn uniaxial_compression_by_follower_and_dead_pressure_is_exact() {
    // A cube on three symmetry planes (rollers on xmin, ymin, zmin) under a
    // pressure on zmax deforms homogeneously, F = diag(a, a, c). A follower
    // pressure is a Cauchy stress σ_zz = −p on the deformed area a²L², a
    // dead one a nominal stress P_zz = −p: the two answers differ by the
    // area change, so this pins the follower force (and the LU path), the
    // dead force (and the Cholesky path), and, through the convergence
    // order of pure Newton, the follower load stiffness.
    let (mu, kappa) = (2e3, 2e4);
    let p = 0.6 * mu;
    for follower in [true, false] {
        let (a, c) = uniaxial_stretches(mu, kappa, p, follower);
        let mesh = StructuredBlock::mapped([2, 2, 2], |q: Point| {
            // interior distortion only: the boundary planes stay flat
            let bubble = (PI * q.x).sin() * (PI * q.y).sin() * (PI * q.z).sin();
            (q + Vector3::new(0.08, -0.06, 0.05) * bubble) * SIZE
        })
        .build()
        .unwrap();
        let material = MooneyRivlin::neo_hookean(mu, kappa, VolumetricKind::Quadratic).unwrap();
        let mut problem = Problem::new(mesh, Arc::new(material));
        for (set, component) in [("xmin", 0), ("ymin", 1), ("zmin", 2)] {
            let nodes = problem.mesh.node_set(set).unwrap().to_vec();
            problem
                .dirichlet
                .push(Dirichlet::fixed(&nodes, &[component]));
        }
        problem.surface_loads.push(SurfaceLoad {
            faces: problem.mesh.face_set("zmax").unwrap().to_vec(),
            kind: SurfaceLoadKind::Pressure {
                magnitude: p,
                follower,
            },
            curve: Curve::ramp(1.0),
        });
        let mut solver = Solver::new(problem, newton_settings()).unwrap();
        let rep = solver.increment(1.0).expect("pure Newton converges");
        let label = format!(
            "uniaxial, {} pressure p = {p} Pa",
            if follower { "follower" } else { "dead" }
        );
        print_history(&label, &rep);
        let expected = if follower {
            laryngoscopy::engine::linsolve::Factorization::Lu
        } else {
            laryngoscopy::engine::linsolve::Factorization::Cholesky
        };
        assert_eq!(
            rep.factorization,
            Some(expected),
            "{label}: wrong factorisation path"
        );
        let mesh = &solver.problem.mesh;
        let stretch = Vector3::new(a - 1.0, a - 1.0, c - 1.0);
        let err = (0..mesh.n_nodes())
            .map(|n| (solver.displacement(n) - mesh.nodes[n].component_mul(&stretch)).norm())
            .fold(0.0, f64::max)
            / ((1.0 - c) * SIZE);
        eprintln!("    exact a = {a:.12}, c = {c:.12}; max |u − u_exact| / (|c−1| L) = {err:.2e}");
        assert!(
            err < 1e-9,
            "{label}: displacements differ from the exact homogeneous solution by {err:e} (relative)"
        );
        assert_quadratic(&label, &rep);
    }
}
