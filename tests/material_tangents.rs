//! Central finite-difference checks of every material: the stress against
//! the energy (S = ∂ψ/∂E) and the tangent against the stress (D = ∂S/∂E),
//! for both `Material::isochoric` and `full_response`. The materials include
//! the wrappers of the candidate effects: Yeoh's C₂₀ term (`Stiffened`) on
//! the linear, Mooney-Rivlin and uncoupled St Venant-Kirchhoff materials,
//! and the Prony term (`SimoViscoelastic`) on the linear (small-strain) and
//! the stiffened materials.
//!
//! Finite strain: the Voigt Green-Lagrange strain **E** (engineering shears)
//! is perturbed, **E** ± h eⱼ, and the deformation is rebuilt from
//! **C** = **I** + 2**E** as **F** = **L**ᵀ (Cholesky **C** = **L Lᵀ**). With
//! engineering shears the Voigt component j of the stress is exactly
//! ∂ψ/∂Eⱼ and column j of D is ∂S/∂Eⱼ, with no factors of two. The
//! analytic values are evaluated at the original, rotated **F**, so the
//! check also covers objectivity (ψ and **S** depend on **C** only).
//!
//! Small strain (linear model): **F** = **I** + ∇**u** is perturbed by
//! ± h sym(eⱼ), i.e. the strain **ε** in the same Voigt convention.
//!
//! Tolerance: relative error ‖FD − analytic‖ / ‖analytic‖ < 1e-6 for the
//! stress vector and the tangent matrix. With h = 1e-5 the error is the
//! O(h²) truncation of the central difference (it drops by 100 from
//! h = 1e-4 to 1e-5): observed ≤ 1e-9 for the isochoric parts and ≤ 4e-8 for
//! the full stresses, whose third derivative carries κ ≈ 50 μ; the rounding
//! error O(ε_mach ψ / (h ‖S‖)) is ≈ 1e-11. Run with `--nocapture` to print
//! the worst errors per material.

use laryngoscopy::engine::material::tensor::{from_voigt_strain, to_voigt_strain};
use laryngoscopy::engine::material::{
    full_response, IsoResponse, Kinematics, LinearElastic, Material, MooneyRivlin, PronyTerm,
    SimoViscoelastic, Stiffened, TimeStep, UncoupledStVenantKirchhoff, VolumetricKind,
};
use nalgebra::{Matrix3, Matrix6, Rotation3, Unit, Vector3, Vector6};

const H: f64 = 1e-5;
const TOL: f64 = 1e-6;
const KINDS: [VolumetricKind; 3] = [
    VolumetricKind::Quadratic,
    VolumetricKind::LogSquared,
    VolumetricKind::SimoTaylor,
];

/// Tongue-like moduli: E = 6 kPa, ν = 0.49 (κ/μ ≈ 50).
const E: f64 = 6e3;
const NU: f64 = 0.49;

/// Non-trivial deformation gradients: rotation × isochoric shear and stretch
/// × J^{1/3}, for J = 0.9, 1, 1.15.
fn deformations() -> Vec<Matrix3<f64>> {
    let axis = Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0));
    let rot = *Rotation3::from_axis_angle(&axis, 0.4).matrix();
    let shear_stretch = |s: Matrix3<f64>, d: Vector3<f64>| {
        let q = s * Matrix3::from_diagonal(&d);
        q / q.determinant().cbrt()
    };
    let q1 = shear_stretch(
        Matrix3::new(1.0, 0.3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        Vector3::new(1.2, 0.9, 0.95),
    );
    let q2 = shear_stretch(
        Matrix3::new(1.0, 0.0, 0.0, 0.25, 1.0, -0.2, 0.1, 0.0, 1.0),
        Vector3::new(0.85, 1.1, 1.05),
    );
    let mut fs = Vec::new();
    for q in [q1, q2] {
        for j in [0.9_f64, 1.0, 1.15] {
            let f = rot * q * j.cbrt();
            assert!((f.determinant() - j).abs() < 1e-12);
            fs.push(f);
        }
    }
    fs
}

/// A material with the history of its last converged step and the step of
/// the checked increment.
struct Case {
    label: String,
    material: Box<dyn Material>,
    history_old: Vec<f64>,
    step: TimeStep,
}

impl Case {
    fn elastic(label: String, material: Box<dyn Material>) -> Self {
        let mut history_old = vec![0.0; material.history_len()];
        material.init_history(&mut history_old);
        Self {
            label,
            material,
            history_old,
            step: TimeStep { dt: 0.0 },
        }
    }

    fn eval(&self, f: &Matrix3<f64>, full: bool) -> IsoResponse {
        let mut history_new = vec![0.0; self.material.history_len()];
        let m = self.material.as_ref();
        if full {
            full_response(m, f, self.step, &self.history_old, &mut history_new)
        } else {
            m.isochoric(f, self.step, &self.history_old, &mut history_new)
        }
    }
}

/// Viscoelastic material on `elastic` with Δt = 0.3 s and a history
/// obtained by five steps along a loading path that differs from the
/// checked deformation.
fn viscoelastic_case(label: String, elastic: impl Material + 'static) -> Case {
    let terms = vec![
        PronyTerm {
            relaxation_time: 0.2,
            weight: 0.3,
        },
        PronyTerm {
            relaxation_time: 1.5,
            weight: 0.25,
        },
        PronyTerm {
            relaxation_time: 20.0,
            weight: 0.2,
        },
    ];
    let material = SimoViscoelastic::new(elastic, 0.25, terms).unwrap();
    let step = TimeStep { dt: 0.3 };
    let target = deformations()[4].transpose();
    let mut old = vec![0.0; material.history_len()];
    material.init_history(&mut old);
    let mut new = old.clone();
    for k in 1..=5 {
        let f = Matrix3::identity() + (target - Matrix3::identity()) * (k as f64 / 5.0);
        material.isochoric(&f, step, &old, &mut new);
        std::mem::swap(&mut old, &mut new);
    }
    assert!(
        old.iter().any(|&h| h.abs() > 1.0),
        "history should be non-trivial"
    );
    Case {
        label,
        material: Box::new(material),
        history_old: old,
        step,
    }
}

fn cases() -> Vec<Case> {
    let mut cases = vec![Case::elastic(
        "linear".into(),
        Box::new(LinearElastic::new(E, NU).unwrap()),
    )];
    for kind in KINDS {
        cases.push(Case::elastic(
            format!("neo-hookean/{kind:?}"),
            Box::new(MooneyRivlin::from_young(E, NU, 0.0, kind).unwrap()),
        ));
        cases.push(Case::elastic(
            format!("mooney-rivlin/{kind:?}"),
            Box::new(MooneyRivlin::from_young(E, NU, 0.5, kind).unwrap()),
        ));
        cases.push(viscoelastic_case(
            format!("viscoelastic/{kind:?}"),
            MooneyRivlin::from_young(E, NU, 0.5, kind).unwrap(),
        ));
        // Yeoh-stiffened Mooney-Rivlin, alone and viscoelastic
        cases.push(Case::elastic(
            format!("yeoh-mooney-rivlin/{kind:?}"),
            Box::new(stiffened(
                MooneyRivlin::from_young(E, NU, 0.5, kind).unwrap(),
            )),
        ));
        cases.push(viscoelastic_case(
            format!("viscoelastic-yeoh/{kind:?}"),
            stiffened(MooneyRivlin::from_young(E, NU, 0.5, kind).unwrap()),
        ));
    }
    // Yeoh on the small-strain linear material (its small-strain limit) and
    // on the uncoupled St Venant-Kirchhoff material; the linear material
    // with a Prony term (the relaxation_strength of the model), plain and
    // stiffened.
    cases.push(Case::elastic(
        "yeoh-linear".into(),
        Box::new(stiffened(LinearElastic::new(E, NU).unwrap())),
    ));
    cases.push(Case::elastic(
        "yeoh-svk-uncoupled".into(),
        Box::new(stiffened(UncoupledStVenantKirchhoff::new(E, NU).unwrap())),
    ));
    cases.push(viscoelastic_case(
        "viscoelastic-linear".into(),
        LinearElastic::new(E, NU).unwrap(),
    ));
    cases.push(viscoelastic_case(
        "viscoelastic-yeoh-linear".into(),
        stiffened(LinearElastic::new(E, NU).unwrap()),
    ));
    cases
}

/// `base` with Yeoh's C₂₀ = 1000 Pa (about μ/2 of E = 6 kPa, the ratio of
/// Gérard et al.'s tongue fit, C₂₀/C₁₀ = 486/1037).
fn stiffened<M: Material>(base: M) -> Stiffened<M> {
    Stiffened::new(base, 1000.0).unwrap()
}

/// The deformation gradient at Voigt strain `strain` (Green-Lagrange for the
/// finite-strain materials, infinitesimal for the small-strain one), taking
/// `f0` as the base for the small-strain kinematics.
fn deformation_at(kin: Kinematics, f0: &Matrix3<f64>, strain: &Vector6<f64>) -> Matrix3<f64> {
    match kin {
        Kinematics::Finite => {
            let c = Matrix3::identity() + from_voigt_strain(strain) * 2.0;
            c.cholesky()
                .expect("C must be positive definite")
                .l()
                .transpose()
        }
        Kinematics::Small => {
            let grad_u = f0 - Matrix3::identity();
            let eps0 = to_voigt_strain(&(0.5 * (grad_u + grad_u.transpose())));
            f0 + from_voigt_strain(&(strain - eps0))
        }
    }
}

/// Relative errors of the FD stress and FD tangent at `f0`.
fn fd_errors(case: &Case, f0: &Matrix3<f64>, full: bool) -> (f64, f64) {
    let kin = case.material.kinematics();
    let strain0 = match kin {
        Kinematics::Finite => to_voigt_strain(&(0.5 * (f0.transpose() * f0 - Matrix3::identity()))),
        Kinematics::Small => {
            let g = f0 - Matrix3::identity();
            to_voigt_strain(&(0.5 * (g + g.transpose())))
        }
    };
    let exact = case.eval(f0, full);
    let mut stress_fd = Vector6::zeros();
    let mut tangent_fd = Matrix6::zeros();
    for j in 0..6 {
        let dir = Vector6::ith(j, H);
        let plus = case.eval(&deformation_at(kin, f0, &(strain0 + dir)), full);
        let minus = case.eval(&deformation_at(kin, f0, &(strain0 - dir)), full);
        stress_fd[j] = (plus.energy - minus.energy) / (2.0 * H);
        tangent_fd.set_column(j, &((plus.stress - minus.stress) / (2.0 * H)));
    }
    assert!(exact.stress.norm() > 0.0 && exact.tangent.norm() > 0.0);
    (
        (stress_fd - exact.stress).norm() / exact.stress.norm(),
        (tangent_fd - exact.tangent).norm() / exact.tangent.norm(),
    )
}

fn check(full: bool) {
    let mut failures = Vec::new();
    for case in cases() {
        let (mut worst_s, mut worst_d) = (0.0_f64, 0.0_f64);
        for f0 in deformations() {
            let (es, ed) = fd_errors(&case, &f0, full);
            worst_s = worst_s.max(es);
            worst_d = worst_d.max(ed);
            if !(es < TOL && ed < TOL) {
                failures.push(format!(
                    "{} (full = {full}, J = {:.3}): stress {es:.2e}, tangent {ed:.2e}",
                    case.label,
                    f0.determinant()
                ));
            }
        }
        println!(
            "{:<30} full = {full:<5}  max rel. error: stress {worst_s:.1e}, tangent {worst_d:.1e}",
            case.label
        );
    }
    assert!(
        failures.is_empty(),
        "FD check failed:\n{}",
        failures.join("\n")
    );
}

#[test]
fn isochoric_stress_and_tangent_match_finite_differences() {
    check(false);
}

#[test]
fn full_stress_and_tangent_match_finite_differences() {
    check(true);
}

#[test]
fn tangents_have_major_symmetry() {
    // Every tangent here derives from a potential (the viscoelastic one from
    // the incremental potential), so D = Dᵀ to rounding: 1e-12 relative.
    for case in cases() {
        for f0 in deformations() {
            for full in [false, true] {
                let d = case.eval(&f0, full).tangent;
                assert!(
                    (d - d.transpose()).norm() < 1e-12 * d.norm(),
                    "{} full = {full}",
                    case.label
                );
            }
        }
    }
}
