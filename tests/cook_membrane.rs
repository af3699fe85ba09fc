//! Cook's membrane, nearly incompressible neo-Hookean at finite strain: the
//! Q1/P0 mean-dilatation hexahedron does not lock, the plain Q1 hexahedron does.
//!
//! # Problem
//! The standard plane-strain benchmark (de Souza Neto, Perić, Dutko & Owen
//! 1996, IJSS 33:3277; Elguedj, Bazilevs, Calo & Hughes 2008, CMAME
//! 197:2732): the tapered panel with corners (0, 0), (48, 44), (48, 60),
//! (0, 44), one brick thick (thickness 1) with u_z = 0 on every node (plane
//! strain), the left edge x = 0 clamped, and a total vertical force of 100
//! on the right edge x = 48 as a uniform dead traction 100 / (16 · 1) per
//! unit reference area in +y, applied in five equal load steps. The measured
//! quantity is the vertical displacement of the top-right corner (48, 60).
//!
//! Material: uncoupled neo-Hookean ψ = ½ μ (Ī₁ − 3) + U(J) with μ = 80.194 and
//! κ = 40 093 (ν = (3κ − 2μ)/(2(3κ + μ)) = 0.4990), U(J) = κ/2 (J − 1)²
//! ([`VolumetricKind::Quadratic`]).
//!
//! # Reference
//! OpenGeoSys benchmark "Cook's membrane example for nearly incompressible
//! solid under large deformation" (W. Wang & T. Nagel, 2024),
//! <https://www.opengeosys.org/docs/benchmarks/large-deformations/cooksmembranefbar>
//! (source: github.com/ufz/ogs, `Tests/Data/LargeDeformation/CooksMembrane/`
//! `CooksMembraneFbar.py` and `CooksMembrane.prj`). It solves exactly this
//! problem, taken from the two papers above, with the same energy
//! ψ = ½ G (Ī₁ − 3) + ½ K (J − 1)², E = 240.565, ν = 0.499 (G = 80.242,
//! K = 40 094; ours differ by 0.06 % and 0.003 %; the page's prose quotes
//! K = 40.0942·10⁴, but its input file has ν = 0.499) and F = 100/16 per
//! unit area, on 2-D plane-strain Q1 meshes with and without F-bar. Its tip
//! displacements (geometry in metres there, scaled here to the mm geometry):
//!
//! | elements per side | 4 | 10 | 15 | 20 | 25 | 30 |
//! |---|---|---|---|---|---|---|
//! | Q1 F-bar | 6.141 | 6.746 | 6.824 | 6.859 | 6.873 | **6.891** |
//! | plain Q1 | 2.287 | 2.841 | 3.375 | 3.881 | 4.243 | 4.703 |
//!
//! The reference is the finest F-bar value, [`REFERENCE_TIP`] = 6.891, which
//! that page reports to follow the convergence curve of Elguedj et al.
//!
//! Why κ = 40 093 and not 400 889.8: the reference above is for ν = 0.499.
//! (400 889.8 is the Lamé λ = 2μν/(1 − 2ν) of μ = 80.194, ν = 0.4999, the
//! moduli of deal.II's step-44; the matching bulk modulus is κ = λ + 2μ/3 =
//! 400 943, and no converged tip value for it was found.) The stiffer case is
//! covered qualitatively by
//! [`displacement_element_locks_harder_as_the_bulk_modulus_grows`].
//!
//! The volumetric function: the reference uses κ/2 (J − 1)², so do we. At
//! this compressibility the choice hardly matters — |θ − 1| < 1e-3 in every
//! element of the default meshes, so the three forms of U(J) differ in the
//! pressure by O(|J − 1|) ≈ 0.1 % relative, and the tip displacement of the
//! mean-dilatation solution by 8e-8 relative on 8 × 8 (see
//! [`volumetric_function_hardly_matters_at_this_compressibility`]).
//!
//! # Observed (release build, `cargo test --release --test cook_membrane --
//! --nocapture` prints the table)
//!
//! | n × n × 1 | 2 | 4 | 8 | 16 | 32 | 64 (ignored test) |
//! |---|---|---|---|---|---|---|
//! | mean dilatation | 4.522 | 6.030 | 6.629 | 6.824 | 6.894 | 6.921 |
//! | plain Q1 | 2.144 | 2.288 | 2.638 | 3.481 | 4.837 | 6.010 |
//!
//! The mean-dilatation values rise monotonically; each refinement shrinks the
//! increment by a factor 2.5–3.1 (observed order 1.3–1.6), so Richardson
//! extrapolation of 16/32/64 puts the limit at ≈ 6.94. The 32 × 32 value is
//! 0.04 % above the reference: both are the same kind of discretisation
//! (bilinear displacement, one volume ratio per element: F-bar at the element
//! centre there, the mean dilatation here) at nearly the same resolution,
//! each ≈ 0.65 % below the extrapolated limit. Tolerance for the 32 × 32
//! mesh: 1 % of the reference, i.e. the remaining discretisation error of
//! either solution (≈ 0.65 %) with margin. The rate itself is guarded
//! separately (every increment below half the previous one).
//!
//! The plain displacement element locks: 33 % of the reference at 4 × 4,
//! 38 % at 8 × 8 and still only 70 % at 32 × 32, where the mean-dilatation
//! element is converged to 0.04 %; the ratio of the two is 2.6 at 4 × 4.

use laryngoscopy::engine::element::Formulation;
use laryngoscopy::engine::material::{MooneyRivlin, VolumetricKind};
use laryngoscopy::engine::mesh::{Point, StructuredBlock};
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use nalgebra::Vector3;
use std::sync::Arc;

/// Shear modulus μ.
const MU: f64 = 80.194;
/// Bulk modulus κ for ν ≈ 0.499 (the reference's compressibility).
const KAPPA: f64 = 40_093.0;
/// Bulk modulus for ν ≈ 0.4999 (ten times stiffer in bulk).
const KAPPA_STIFF: f64 = 400_930.0;
/// Total vertical shear force on the right edge.
const FORCE: f64 = 100.0;
/// Length of the right edge (60 − 44) times the thickness 1.
const LOADED_AREA: f64 = 16.0;
/// Equal load steps to full load.
const LOAD_STEPS: usize = 5;
/// Tip displacement of the reference (OpenGeoSys, Q1 F-bar, 30 × 30).
const REFERENCE_TIP: f64 = 6.891;
/// In-plane meshes of the default run.
const MESHES: [usize; 5] = [2, 4, 8, 16, 32];

/// Result of one solve.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// Vertical displacement of the corner (48, 60), mean over its two nodes.
    tip: f64,
    /// Difference of u_y between the corner's two nodes (z = 0 and z = 1).
    tip_spread: f64,
    /// Sum of the vertical reactions on the clamped edge.
    reaction_y: f64,
    /// Largest |θ − 1| over the elements at full load.
    max_volume_change: f64,
    /// Newton iterations over all load steps.
    iterations: usize,
}

/// Solves Cook's membrane on an `n × n × 1` mesh.
fn cook_membrane(n: usize, formulation: Formulation, kappa: f64, kind: VolumetricKind) -> Run {
    // Unit cube → panel: s along the bottom/top edges, t from bottom to top.
    let block = StructuredBlock::mapped([n, n, 1], |p: Point| {
        let (s, t) = (p.x, p.y);
        let bottom = 44.0 * s;
        let top = 44.0 + 16.0 * s;
        Point::new(48.0 * s, bottom + t * (top - bottom), p.z)
    });
    let mesh = block.build().expect("Cook's membrane mesh");
    let tips = [block.node_index(n, n, 0), block.node_index(n, n, 1)];
    for &c in &tips {
        let x = mesh.nodes[c];
        assert!(
            (x.x - 48.0).abs() < 1e-12 && (x.y - 60.0).abs() < 1e-12,
            "node {c} should be the top-right corner (48, 60), is at {x:?}"
        );
    }
    let all: Vec<usize> = (0..mesh.n_nodes()).collect();
    let clamped = mesh.node_set("xmin").expect("left edge").to_vec();
    let loaded = mesh.face_set("xmax").expect("right edge").to_vec();
    let material = MooneyRivlin::neo_hookean(MU, kappa, kind).expect("neo-Hookean");

    let mut problem = Problem::new(mesh, Arc::new(material));
    problem.formulation = formulation;
    problem.dirichlet.push(Dirichlet::fixed(&all, &[2]));
    problem.dirichlet.push(Dirichlet::fixed(&clamped, &[0, 1]));
    problem.surface_loads.push(SurfaceLoad {
        faces: loaded,
        kind: SurfaceLoadKind::Traction(Vector3::new(0.0, FORCE / LOADED_AREA, 0.0)),
        curve: Curve::ramp(1.0),
    });

    let mut solver = Solver::new(problem, SolverSettings::default()).expect("solver");
    let mut iterations = 0;
    for k in 1..=LOAD_STEPS {
        let load = k as f64 / LOAD_STEPS as f64;
        let report = solver
            .advance(load)
            .unwrap_or_else(|e| panic!("{n}×{n} {formulation:?}: load {load} failed: {e}"));
        iterations += report.iterations();
    }
    let uy = tips.map(|c| solver.displacement(c).y);
    let fint = solver.internal_forces();
    Run {
        tip: 0.5 * (uy[0] + uy[1]),
        tip_spread: (uy[0] - uy[1]).abs(),
        reaction_y: clamped.iter().map(|&c| fint[3 * c + 1]).sum(),
        max_volume_change: solver
            .element_volume_ratios()
            .iter()
            .fold(0.0, |m: f64, &th| m.max((th - 1.0).abs())),
        iterations,
    }
}

/// The same mesh sequence for one formulation, with the default material.
fn sequence(meshes: &[usize], formulation: Formulation) -> Vec<Run> {
    meshes
        .iter()
        .map(|&n| cook_membrane(n, formulation, KAPPA, VolumetricKind::Quadratic))
        .collect()
}

/// Checks that the run is a plane-strain equilibrium of the applied load.
fn assert_sound(n: usize, formulation: Formulation, r: &Run) {
    // The clamped edge carries the whole applied force: Σ f_int over all
    // nodes vanishes and the free dofs balance 100, to the Newton tolerance.
    assert!(
        (r.reaction_y + FORCE).abs() < 1e-6 * FORCE,
        "{n}×{n} {formulation:?}: vertical reaction {} should balance the load {FORCE}",
        r.reaction_y
    );
    // With u_z = 0 everywhere the two corner nodes move alike (round-off).
    assert!(
        r.tip_spread < 1e-9 * r.tip.abs(),
        "{n}×{n} {formulation:?}: the corner nodes at z = 0 and 1 differ by {:e}",
        r.tip_spread
    );
}

fn print_table(title: &str, meshes: &[usize], columns: &[(&str, &[Run])]) {
    eprintln!("{title} (reference {REFERENCE_TIP}, load in {LOAD_STEPS} steps)");
    let mut head = format!("{:>9}", "mesh");
    for (name, _) in columns {
        head += &format!(
            " | {name:>15} {:>7} {:>6} {:>9}",
            "u/ref", "Newton", "max|θ-1|"
        );
    }
    eprintln!("{head}");
    for (i, &n) in meshes.iter().enumerate() {
        let mut row = format!("{:>9}", format!("{n}×{n}×1"));
        for (_, runs) in columns {
            let r = &runs[i];
            row += &format!(
                " | {:>15.5} {:>6.1}% {:>6} {:>9.2e}",
                r.tip,
                100.0 * r.tip / REFERENCE_TIP,
                r.iterations,
                r.max_volume_change
            );
        }
        eprintln!("{row}");
    }
}

#[test]
fn mean_dilatation_converges_to_the_reference_on_cooks_membrane() {
    let md = sequence(&MESHES, Formulation::MeanDilatation);
    print_table(
        "Cook's membrane, tip u_y",
        &MESHES,
        &[("mean dilatation", &md)],
    );
    for (r, &n) in md.iter().zip(&MESHES) {
        assert_sound(n, Formulation::MeanDilatation, r);
        // Nearly incompressible indeed: ν = 0.499 keeps every element's
        // volume within 0.1 % (observed ≤ 8.0e-4 on 32 × 32).
        assert!(
            r.max_volume_change < 1e-3,
            "{n}×{n}: an element changed its volume by {:.2e}",
            r.max_volume_change
        );
    }

    // Monotone convergence from below (a stiff, conforming discretisation),
    // with each increment at most half the previous one: observed ratios
    // 2.5, 3.1, 2.8 (order ≈ 1.4–1.6).
    let increments: Vec<f64> = md.windows(2).map(|w| w[1].tip - w[0].tip).collect();
    for (i, d) in increments.iter().enumerate() {
        assert!(
            *d > 0.0,
            "refining {0}×{0} → {1}×{1} should raise the tip displacement, changed it by {d}",
            MESHES[i],
            MESHES[i + 1]
        );
    }
    for (i, w) in increments.windows(2).enumerate() {
        assert!(
            w[1] < 0.5 * w[0],
            "the increment {:.4} ({2}×{2} → {3}×{3}) should be below half of the previous {:.4}",
            w[1],
            w[0],
            MESHES[i + 1],
            MESHES[i + 2]
        );
    }

    // The finest default mesh against the reference (tolerance: see the
    // module documentation; observed +0.04 %).
    let finest = md.last().expect("at least one mesh");
    let error = (finest.tip - REFERENCE_TIP) / REFERENCE_TIP;
    assert!(
        error.abs() < 0.01,
        "32×32 tip displacement {:.4} should be within 1 % of the reference {REFERENCE_TIP}, \
         is {:+.2} % off",
        finest.tip,
        100.0 * error
    );
    // Already within 15 % on the 4 × 4 mesh (observed 87.5 %).
    assert!(
        md[1].tip > 0.85 * REFERENCE_TIP,
        "4×4 tip displacement {:.4} should be at least 85 % of the reference",
        md[1].tip
    );
}

#[test]
fn mean_dilatation_does_not_lock_on_cooks_membrane_while_the_displacement_element_does() {
    let md = sequence(&MESHES, Formulation::MeanDilatation);
    let q1 = sequence(&MESHES, Formulation::Displacement);
    print_table(
        "Cook's membrane, tip u_y",
        &MESHES,
        &[("mean dilatation", &md), ("plain Q1", &q1)],
    );
    for ((m, d), &n) in md.iter().zip(&q1).zip(&MESHES) {
        assert_sound(n, Formulation::Displacement, d);
        // Locking only ever stiffens.
        assert!(
            d.tip < m.tip,
            "{n}×{n}: the plain element ({:.4}) should be stiffer than mean dilatation ({:.4})",
            d.tip,
            m.tip
        );
    }
    let at = |n: usize| {
        MESHES
            .iter()
            .position(|&m| m == n)
            .expect("mesh in the sequence")
    };

    // 4 × 4: plain Q1 reaches a third of the reference (observed 33.2 %),
    // mean dilatation 87.5 %: 2.6 times as flexible.
    let (m4, d4) = (md[at(4)].tip, q1[at(4)].tip);
    assert!(
        d4 < 0.40 * REFERENCE_TIP,
        "4×4 plain Q1 tip {d4:.4} should be below 40 % of the reference (locking), is {:.1} %",
        100.0 * d4 / REFERENCE_TIP
    );
    assert!(
        m4 > 2.0 * d4,
        "4×4: mean dilatation ({m4:.4}) should be more than twice the plain element ({d4:.4})"
    );
    // 8 × 8: still below 40 % (observed 38.3 %).
    let d8 = q1[at(8)].tip;
    assert!(
        d8 < 0.40 * REFERENCE_TIP,
        "8×8 plain Q1 tip {d8:.4} should be below 40 % of the reference, is {:.1} %",
        100.0 * d8 / REFERENCE_TIP
    );
    // 32 × 32: plain Q1 is still 30 % short (observed 70.2 %), while mean
    // dilatation is within 1 % (first test).
    let (m32, d32) = (md[at(32)].tip, q1[at(32)].tip);
    assert!(
        d32 < 0.75 * REFERENCE_TIP,
        "32×32 plain Q1 tip {d32:.4} should still be below 75 % of the reference, is {:.1} %",
        100.0 * d32 / REFERENCE_TIP
    );
    assert!(
        (m32 - REFERENCE_TIP).abs() < 0.01 * REFERENCE_TIP,
        "32×32 mean dilatation tip {m32:.4} should be within 1 % of the reference"
    );
}

#[test]
fn displacement_element_locks_harder_as_the_bulk_modulus_grows() {
    // Volumetric locking is a property of κ/μ: going from ν = 0.499 to
    // 0.4999 (κ × 10) on the 8 × 8 mesh, the plain element loses 16 % of its
    // tip displacement, the mean-dilatation element 0.15 % (the physical
    // solution itself barely changes between the two).
    let n = 8;
    let kind = VolumetricKind::Quadratic;
    let q1 = [KAPPA, KAPPA_STIFF].map(|k| cook_membrane(n, Formulation::Displacement, k, kind));
    let md = [KAPPA, KAPPA_STIFF].map(|k| cook_membrane(n, Formulation::MeanDilatation, k, kind));
    eprintln!("8×8 tip u_y        κ = {KAPPA:>8}   κ = {KAPPA_STIFF:>8}");
    eprintln!("plain Q1          {:>12.5} {:>12.5}", q1[0].tip, q1[1].tip);
    eprintln!("mean dilatation   {:>12.5} {:>12.5}", md[0].tip, md[1].tip);
    let drop_q1 = 1.0 - q1[1].tip / q1[0].tip;
    let drop_md = 1.0 - md[1].tip / md[0].tip;
    assert!(
        drop_q1 > 0.10,
        "the plain element should lose more than 10 % when κ grows tenfold, lost {:.2} %",
        100.0 * drop_q1
    );
    assert!(
        drop_md.abs() < 0.005,
        "mean dilatation should change by less than 0.5 % when κ grows tenfold, changed {:.3} %",
        100.0 * drop_md
    );
}

#[test]
fn volumetric_function_hardly_matters_at_this_compressibility() {
    // The three U(J) share U(1) = U'(1) = 0, U''(1) = κ and differ at
    // O(κ (J − 1)²); with |θ − 1| < 1e-3 the pressure changes by ~0.1 % and
    // the near-isochoric displacement field by far less (observed: the tip
    // displacements agree to 8e-8 relative on 8 × 8; tolerance 1e-5).
    let n = 8;
    let kinds = [
        VolumetricKind::Quadratic,
        VolumetricKind::LogSquared,
        VolumetricKind::SimoTaylor,
    ];
    let runs = kinds.map(|k| cook_membrane(n, Formulation::MeanDilatation, KAPPA, k));
    for (k, r) in kinds.iter().zip(&runs) {
        eprintln!("8×8 mean dilatation, {k:?}: tip u_y = {:.7}", r.tip);
    }
    for (k, r) in kinds.iter().zip(&runs).skip(1) {
        let rel = (r.tip - runs[0].tip).abs() / runs[0].tip;
        assert!(
            rel < 1e-5,
            "{k:?} should give the tip displacement of Quadratic to 1e-5, differs by {rel:.2e}"
        );
    }
}

#[test]
#[ignore = "64 × 64 mesh, ≈ 5 s in release; extends the convergence study"]
fn mean_dilatation_keeps_converging_on_a_64_by_64_mesh() {
    let meshes = [16, 32, 64];
    let md = sequence(&meshes, Formulation::MeanDilatation);
    print_table(
        "Cook's membrane, tip u_y",
        &meshes,
        &[("mean dilatation", &md)],
    );
    let (d1, d2) = (md[1].tip - md[0].tip, md[2].tip - md[1].tip);
    // Richardson: with increments shrinking by r = d1/d2 per refinement the
    // limit is u₆₄ + d2/(r − 1) (observed r = 2.6, limit ≈ 6.94).
    let rate = d1 / d2;
    let limit = md[2].tip + d2 / (rate - 1.0);
    eprintln!("increment ratio {rate:.2}, extrapolated limit {limit:.4}");
    assert!(
        d2 > 0.0 && rate > 2.0,
        "the increments should keep shrinking by more than 2 per refinement: {d1:.4}, {d2:.4}"
    );
    assert!(
        (limit - REFERENCE_TIP).abs() < 0.01 * REFERENCE_TIP,
        "the extrapolated limit {limit:.4} should lie within 1 % of the reference {REFERENCE_TIP}"
    );
}
