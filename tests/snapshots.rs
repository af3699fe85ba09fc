//! The stress measure of the deformation snapshots (the paper's Figs. 19–21)
//! and `larynx figures snapshots`.
//!
//! * σ₁ per element (`element_max_principal_stresses`, the largest
//!   eigenvalue of the element's mean Cauchy stress) against the analytic
//!   uniaxial Cauchy stress of an incompressible Mooney-Rivlin solid,
//!   σ = 2 (λ² − 1/λ)(C10 + C01/λ): a 1 cm cube of 2 × 2 × 2 hex8 with
//!   symmetry constraints on x = 0, y = 0, z = 0, u_x = (λ − 1) L on x = L,
//!   the other faces free, κ = 10⁴ μ (μ = 2 (C10 + C01)). The state is
//!   homogeneous, so Q1 reproduces it exactly; what is left is the
//!   compressibility, |J − 1| ≈ σ/(3κ) ≈ 3e-5 here, far below the stated
//!   tolerance of 1e-3 (relative). In compression (λ < 1) the axial stress is
//!   the smallest principal value and σ₁ is the lateral stress, zero.
//! * The model's snapshot: σ₁ zero at rest, the same in the frame and in the
//!   snapshot, positions = reference + displacement, the blade axis from the
//!   end nearer the incisors.
//! * The command writes three non-empty PNGs and refuses bad arguments
//!   (exit 2) without touching an earlier output.

use laryngoscopy::engine::element::Formulation;
use laryngoscopy::engine::material::{Material, MooneyRivlin, Volumetric, VolumetricKind};
use laryngoscopy::engine::mesh::StructuredBlock;
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{element_max_principal_stresses, Model, ModelParameters};
use std::process::Command;
use std::sync::Arc;

const L: f64 = 0.01;
const C10: f64 = 2.0e4;
const C01: f64 = 0.5e4;
/// Relative tolerance of σ₁ against the incompressible closed form.
const TOL: f64 = 1e-3;

/// σ₁ of every element of the stretched cube.
fn stretched_cube(lambda: f64, formulation: Formulation) -> Vec<f64> {
    let mu = 2.0 * (C10 + C01);
    let material: Arc<dyn Material> = Arc::new(
        MooneyRivlin::new(
            C10,
            C01,
            Volumetric {
                bulk_modulus: 1e4 * mu,
                kind: VolumetricKind::Quadratic,
            },
        )
        .unwrap(),
    );
    let mesh = StructuredBlock::boxed([L; 3], [2, 2, 2]).build().unwrap();
    let set = |name: &str| mesh.node_set(name).unwrap().to_vec();
    let xmax = set("xmax");
    let bcs = vec![
        Dirichlet::fixed(&set("xmin"), &[0]),
        Dirichlet::fixed(&set("ymin"), &[1]),
        Dirichlet::fixed(&set("zmin"), &[2]),
        Dirichlet {
            dofs: xmax.iter().map(|&n| (n, 0, (lambda - 1.0) * L)).collect(),
            curve: Curve::ramp(1.0),
        },
    ];
    let mut problem = Problem::new(mesh, material);
    problem.formulation = formulation;
    problem.dirichlet = bcs;
    let mut solver = Solver::new(problem, SolverSettings::default()).unwrap();
    for k in 1..=4 {
        solver.advance(k as f64 / 4.0).unwrap();
    }
    element_max_principal_stresses(&solver)
}

#[test]
fn max_principal_stress_of_a_stretched_block_is_the_analytic_cauchy_stress() {
    for formulation in [Formulation::MeanDilatation, Formulation::Displacement] {
        for lambda in [1.3, 1.05] {
            let exact = 2.0 * (lambda * lambda - 1.0 / lambda) * (C10 + C01 / lambda);
            let s1 = stretched_cube(lambda, formulation);
            assert_eq!(s1.len(), 8);
            let worst = s1
                .iter()
                .map(|v| (v - exact).abs() / exact)
                .fold(0.0, f64::max);
            eprintln!(
                "{formulation:?} λ = {lambda}: σ₁ = {:.6e} Pa, analytic {exact:.6e} Pa, largest relative error {worst:.1e}",
                s1[0]
            );
            for v in &s1 {
                let err = (v - exact).abs() / exact;
                assert!(
                    err < TOL,
                    "{formulation:?} λ = {lambda}: σ₁ = {v} Pa, analytic {exact} Pa"
                );
            }
        }
        // compression: the axial stress is the smallest principal value,
        // σ₁ the (vanishing) lateral stress
        let lambda = 0.8;
        let axial = 2.0 * (lambda * lambda - 1.0 / lambda) * (C10 + C01 / lambda);
        for v in stretched_cube(lambda, formulation) {
            assert!(
                v.abs() < TOL * axial.abs(),
                "{formulation:?} λ = {lambda}: σ₁ = {v} Pa should vanish (axial {axial} Pa)"
            );
        }
    }
}

#[test]
fn model_snapshot_is_consistent_with_the_frame() {
    let p = ModelParameters {
        material: laryngoscopy::model::MaterialKind::MooneyRivlin,
        stiffness_pa: 3e5,
        ..Default::default()
    };
    let mut m = Model::new(Patient::default(), p).unwrap();
    // at rest: no stress
    let rest = m.element_max_principal_stress();
    assert_eq!(rest.len(), m.elements().len());
    assert!(rest.iter().all(|v| v.abs() < 1e-9), "{rest:?}");
    let curve = paper_curve(35.0, 20).unwrap();
    for t in 1..=7 {
        m.step(t as f64, curve.eval(t as f64)).unwrap();
    }
    let s = m.deformation_snapshot().unwrap();
    let f = m.frame("test").unwrap();
    assert_eq!(s.element_max_principal_pa, f.element_max_principal_pa);
    assert_eq!(s.positions, f.positions);
    assert_eq!(s.blade, f.blade_points);
    for ((x, r), d) in s
        .positions
        .iter()
        .zip(&s.reference_nodes)
        .zip(&f.displacements)
    {
        for c in 0..3 {
            assert!((x[c] - r[c] - d[c]).abs() < 1e-15);
        }
    }
    // under load: tension and compression somewhere, and the largest σ₁ of
    // the size of the largest von Mises stress (within a factor 10)
    let hi = s
        .element_max_principal_pa
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let lo = s
        .element_max_principal_pa
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(hi > 0.0 && lo < 0.0, "σ₁ in [{lo}, {hi}] Pa");
    let vm = f.element_von_mises.iter().copied().fold(0.0, f64::max);
    assert!(
        hi < 10.0 * vm && hi > 1e-3 * vm,
        "σ₁ max {hi} Pa, von Mises max {vm} Pa"
    );
    // the blade axis starts at the end nearer the incisors
    let i = s.incisor_m;
    let d = |p: [f64; 3]| (p[0] - i[0]).hypot(p[2] - i[2]);
    assert!(d(s.blade_axis_m[0]) < d(s.blade_axis_m[1]));
    assert_eq!(s.outputs.time_s, 7.0);
}

fn larynx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_larynx"))
}

const FILES: [&str; 3] = [
    "snapshot_lateral.png",
    "snapshot_throat.png",
    "snapshot_inline.png",
];

#[test]
fn snapshots_command_writes_three_pngs_and_refuses_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("snap");
    let o = out.to_str().unwrap();
    let r = larynx()
        .args([
            "figures",
            "snapshots",
            "--out",
            o,
            "--patient",
            "calibrated",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8(r.stdout).unwrap();
    for t in ["t = 2 s", "t = 7 s", "t = 11 s"] {
        assert!(text.contains(t), "{text}");
    }
    let mut before = vec![];
    for f in FILES {
        let p = out.join(f);
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.len() > 10_000, "{f}: {} bytes", bytes.len());
        let img = image::load_from_memory(&bytes).unwrap();
        assert!(img.width() >= 1000 && img.height() >= 300, "{f}");
        // many colours: the stress map is drawn
        let rgb = img.to_rgb8();
        let colours: std::collections::HashSet<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
        assert!(colours.len() > 200, "{f}: {} colours", colours.len());
        before.push(bytes);
    }
    // only the three files, no staging folder left
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");

    // bad arguments: exit 2, the earlier files untouched
    for bad in [
        vec!["--stiffness", "0"],
        vec!["--peak-force", "-3"],
        vec!["--times", "2,18"],
        vec!["--times", "2,2"],
        vec!["--config", "granite"],
    ] {
        let r = larynx()
            .args(["figures", "snapshots", "--out", o])
            .args(&bad)
            .output()
            .unwrap();
        assert_eq!(
            r.status.code(),
            Some(2),
            "{bad:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        for (f, b) in FILES.iter().zip(&before) {
            assert_eq!(
                &std::fs::read(out.join(f)).unwrap(),
                b,
                "{bad:?} changed {f}"
            );
        }
    }
    // a patient that does not exist: non-zero, nothing created
    let fresh = dir.path().join("fresh");
    let r = larynx()
        .args(["figures", "snapshots", "--out", fresh.to_str().unwrap()])
        .args(["--patient", "no-such-patient.json"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(!fresh.exists());
}
