//! Finite-element-level verification of the Simo (1987) viscoelastic
//! Mooney-Rivlin model: relaxation, creep and time-step convergence solved
//! through [`Solver`] (assembly, Newton, history bookkeeping), not just the
//! material routine, and the tongue block in time.
//!
//! Material of the cube tests: Mooney-Rivlin with C₀₁/C₁₀ = 0.5, E = 4.5e5
//! Pa, ν = 0.49 (μ₀ = E/(2(1+ν)), κ = E/(3(1−2ν)), U = κ/2 (J−1)²), and a
//! Prony series g∞ = 0.3 with three equal weights gᵢ = 0.7/3 at τ = 1, 11,
//! 111 s. In the small-strain limit this is the linear viscoelastic solid
//!
//! ```text
//! σ = 2 ∫₀ᵗ G(t − s) d(dev ε)/ds ds + κ tr ε I,   G(t) = μ₀ g(t),
//! g(t) = g∞ + Σᵢ gᵢ exp(−t/τᵢ),
//! ```
//!
//! with a relaxing shear modulus and an elastic bulk modulus; all references
//! below are closed-form solutions of that solid.
//!
//! Run with `--nocapture` to print the measured errors and orders.

use laryngoscopy::engine::block::{Block, BlockSpec};
use laryngoscopy::engine::element::gauss_point_cauchy;
use laryngoscopy::engine::material::{
    Material, MooneyRivlin, SimoViscoelastic, TimeStep, VolumetricKind,
};
use laryngoscopy::engine::mesh::{Mesh, StructuredBlock};
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

const YOUNG: f64 = 4.5e5;
const POISSON: f64 = 0.49;
const G_INF: f64 = 0.3;
const TAUS: [f64; 3] = [1.0, 11.0, 111.0];

fn material() -> SimoViscoelastic {
    let mr = MooneyRivlin::from_young(YOUNG, POISSON, 0.5, VolumetricKind::Quadratic).unwrap();
    SimoViscoelastic::equal_terms(mr, G_INF, &TAUS).unwrap()
}

/// Unit cube of 2×2×2 bricks (node 13 is the only interior node).
fn cube() -> Mesh {
    StructuredBlock::boxed([1.0; 3], [2, 2, 2]).build().unwrap()
}

/// Cauchy stresses at the 64 Gauss points of the converged state.
///
/// The converged history of step n+1 holds (Hᵢⁿ⁺¹, S₀ⁿ⁺¹); re-evaluating the
/// material with Δt = 0 (aᵢ = γᵢ = 1) and the converged **F** leaves it
/// unchanged, so this returns exactly the converged stress. Passing the
/// step's Δt instead would relax the history a second time.
fn gauss_stresses(solver: &Solver) -> Vec<Matrix3<f64>> {
    let p = &solver.problem;
    let mut out = vec![];
    for (e, conn) in p.mesh.elements.iter().enumerate() {
        let ue = conn.map(|n| solver.displacement(n).into());
        let mat = &*p.materials[p.element_material[e]];
        let gp = gauss_point_cauchy(
            solver.element_geometry(e),
            &ue,
            mat,
            p.formulation,
            TimeStep { dt: 0.0 },
            solver.element_history(e),
        );
        out.extend(gp.iter().map(|(_, s)| *s));
    }
    out
}

/// τ(t)/(μ₀γ₀) of the linear viscoelastic solid under the shear ramp
/// γ(t) = γ₀ min(t/T, 1): (1/T)∫₀ᵗ g for t ≤ T, (1/T)∫_{t−T}^{t} g after.
fn shear_ramp_solution(ramp: f64, t: f64) -> f64 {
    let gi = (1.0 - G_INF) / TAUS.len() as f64;
    // ∫₀ᵘ g = g∞ u + Σ gᵢ τᵢ (1 − e^{−u/τᵢ})
    let int_g = |u: f64| {
        G_INF * u
            + TAUS
                .iter()
                .map(|&tau| gi * tau * (1.0 - (-u / tau).exp()))
                .sum::<f64>()
    };
    (int_g(t) - int_g((t - ramp).max(0.0))) / ramp
}

/// Uniaxial creep compliance of the linear solid,
/// D(t) = J_G(t)/3 + 1/(9κ), from the shear creep compliance
///
/// ```text
/// J_G(t) = 1/μ∞ − Σₖ Aₖ exp(−t/λₖ),
/// ```
///
/// the inverse (in the Carson domain) of Ĝ(s) = μ₀[g∞ + Σᵢ gᵢ sτᵢ/(1 + sτᵢ)]:
/// 1/Ê(s) = 1/(3Ĝ) + 1/(9κ) holds exactly because the bulk response is
/// elastic. The retardation times λₖ are the roots of Ĝ(−1/λ) = 0, i.e. of
/// g∞ + Σᵢ gᵢ τᵢ/(τᵢ − λ) = 0, one in each of (τ₁, τ₂), (τ₂, τ₃), (τ₃, ∞)
/// (the function increases from −∞ in each); the amplitudes are the
/// residues, Aₖ = λₖ / Ĝ'(−1/λₖ).
struct Creep {
    mu0: f64,
    mu_inf: f64,
    kappa: f64,
    /// (λₖ, Aₖ).
    modes: Vec<(f64, f64)>,
}

impl Creep {
    fn new(m: &SimoViscoelastic) -> Self {
        let mu0 = m.shear_modulus();
        let kappa = m.volumetric().bulk_modulus;
        let w: Vec<(f64, f64)> = m
            .terms()
            .iter()
            .map(|p| (p.weight, p.relaxation_time))
            .collect();
        let f = |lam: f64| {
            m.long_term_ratio() + w.iter().map(|&(g, tau)| g * tau / (tau - lam)).sum::<f64>()
        };
        let mut taus: Vec<f64> = w.iter().map(|p| p.1).collect();
        taus.push(1e3 * taus[taus.len() - 1] / m.long_term_ratio());
        let mut modes = vec![];
        for b in taus.windows(2) {
            let (mut lo, mut hi) = (b[0], b[1]);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(mid) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let lam = 0.5 * (lo + hi);
            let s = -1.0 / lam;
            let dg = mu0
                * w.iter()
                    .map(|&(g, tau)| g * tau / (1.0 + s * tau).powi(2))
                    .sum::<f64>();
            modes.push((lam, lam / dg));
        }
        let c = Self {
            mu0,
            mu_inf: m.long_term_shear_modulus(),
            kappa,
            modes,
        };
        // Consistency: J_G(0) = 1/μ₀ (1e-12 relative, bisection to rounding).
        let j0 = 1.0 / c.mu_inf - c.modes.iter().map(|m| m.1).sum::<f64>();
        assert!((j0 * mu0 - 1.0).abs() < 1e-12, "J_G(0) μ₀ = {}", j0 * mu0);
        c
    }

    /// Young's modulus 9κμ/(3κ + μ).
    fn young(&self, mu: f64) -> f64 {
        9.0 * self.kappa * mu / (3.0 * self.kappa + mu)
    }

    /// Instantaneous (E₀) and long-term (E∞) Young's moduli.
    fn moduli(&self) -> (f64, f64) {
        (self.young(self.mu0), self.young(self.mu_inf))
    }

    /// ∫₀ᵘ D.
    fn int_d(&self, u: f64) -> f64 {
        (1.0 / (3.0 * self.mu_inf) + 1.0 / (9.0 * self.kappa)) * u
            - self
                .modes
                .iter()
                .map(|&(lam, a)| a / 3.0 * lam * (1.0 - (-u / lam).exp()))
                .sum::<f64>()
    }

    /// D(t).
    fn compliance(&self, t: f64) -> f64 {
        1.0 / (3.0 * self.mu_inf) + 1.0 / (9.0 * self.kappa)
            - self
                .modes
                .iter()
                .map(|&(lam, a)| a / 3.0 * (-t / lam).exp())
                .sum::<f64>()
    }

    /// ε(t)/σ₀ under σ(t) = σ₀ min(t/T, 1) (T = 0: a step).
    fn ramp_strain(&self, ramp: f64, t: f64) -> f64 {
        if ramp == 0.0 {
            self.compliance(t)
        } else {
            (self.int_d(t) - self.int_d((t - ramp).max(0.0))) / ramp
        }
    }
}

/// Solver settings for the cube tests, whose strains (1e-7 … 1e-5) are
/// chosen small so that the finite-strain terms are negligible:
///
/// residual tolerance 1e-6 (1e-5 in test 3) instead of 1e-9: the isochoric
/// stress of the finite-strain Mooney-Rivlin formulas is computed from
/// **C** = **F**ᵀ**F** with **F** = **I** + ∇**u**, whose rounding is
/// ≈ ε_mach·μ absolute, i.e. a relative residual floor of ≈ ε_mach/ε, above
/// the default 1e-9 at ε ≤ 1e-7. (The volumetric part is computed from J − 1
/// without cancellation, see `element::volume_change`.) The displacement
/// error of an accepted state is O(ε) relative, no larger than the
/// finite-strain offset itself (measured: 1.3e-7 in the instantaneous creep
/// strain, 2e-10 in the shear stress at γ₀ = 1e-5).
fn tiny_strain_settings(residual_tolerance: f64) -> SolverSettings {
    SolverSettings {
        residual_tolerance,
        ..SolverSettings::default()
    }
}

/// Unit cube of 2×2×2 bricks with symmetry planes xmin, ymin, zmin and a dead
/// uniaxial traction σ₀·curve(t) on xmax.
fn creep_solver(sigma: f64, curve: Curve, settings: SolverSettings) -> Solver {
    let mesh = cube();
    let mut p = Problem::new(mesh, Arc::new(material()));
    for (set, c) in [("xmin", 0), ("ymin", 1), ("zmin", 2)] {
        let nodes = p.mesh.node_set(set).unwrap().to_vec();
        p.dirichlet.push(Dirichlet::fixed(&nodes, &[c]));
    }
    p.surface_loads.push(SurfaceLoad {
        faces: p.mesh.face_set("xmax").unwrap().to_vec(),
        kind: SurfaceLoadKind::Traction(Vector3::new(sigma, 0.0, 0.0)),
        curve,
    });
    Solver::new(p, settings).unwrap()
}

/// Axial strain u_x(L)/L of the unit cube (mean over the xmax nodes; they
/// agree to rounding since the state is homogeneous).
fn axial_strain(s: &Solver) -> f64 {
    let nodes = s.problem.mesh.node_set("xmax").unwrap();
    nodes.iter().map(|&n| s.displacement(n).x).sum::<f64>() / nodes.len() as f64
}

/// Uniaxial traction: σ₀/E₀ ≈ 1e-7, so the finite-strain terms (relative
/// O(ε)) and rounding in **C** − **I** (≈ 1e-16/ε) are both ≲ 1e-7.
const SIGMA: f64 = 1e-7 * YOUNG;

/// **1. Relaxation under a ramp-then-hold simple shear, through the solver.**
///
/// Unit cube of 2×2×2 bricks; u = (γ(t) Y, 0, 0) prescribed on the 26
/// boundary nodes, γ(t) = γ₀ min(t/11 s, 1), γ₀ = 1e-5 (`Curve::ramp(11)`),
/// held to 17 s; the interior node 13 is free. Steps dt = 0.5 s land on the
/// kink at 11 s.
///
/// *Why the 1-D solution is exact here.* The Prony series acts on the
/// isochoric stress only; the volumetric response p = U'(θ) is elastic.
/// Simple shear is isochoric (J = det **F** = 1 exactly), so θ = 1, p = 0,
/// and the only stress is the isochoric shear stress, the hereditary
/// integral τ(t) = μ₀ ∫ g(t − s) γ'(s) ds of the scalar relaxation function:
/// the 1-D linear-viscoelastic ramp solution
///
/// ```text
/// τ/(μ₀γ₀) = (1/T) ∫₀ᵗ g(u) du            (t ≤ T)
///          = (1/T) ∫_{t−T}^{t} g(u) du     (t > T)
/// ```
///
/// (≈ 0.690851 at 11 s, ≈ 0.595993 at 17 s). For a history with volume
/// change (e.g. uniaxial stress, test 2) the relaxing deviatoric part and the
/// elastic bulk part mix, and no single g(t) describes σ(t): the response
/// needs the interconverted creep function instead. Of the finite-strain
/// model, S₀₁₂ = μ₀γ + O(μ₀γ³) is linear in γ and hence in t on every step;
/// the update integrates piecewise-linear S₀ exactly, so the only errors are
/// O(γ²) ≈ 1e-10 (Cauchy vs PK2, normal stresses) and the Newton tolerance.
///
/// *Asserted* at every output time: the interior node on the homogeneous
/// field (1e-9 relative to γ₀), and the Gauss-point shear stress (all 64
/// points) and the top-face (Y = 1) reaction Σ f_int,x / A, A = 1 m², divided
/// by μ₀γ₀, equal to the formula to 1e-5 relative.
#[test]
fn shear_relaxation_matches_linear_viscoelastic_ramp() {
    let (gamma0, ramp) = (1e-5, 11.0);
    let mesh = cube();
    let on_boundary = |p: &Vector3<f64>| {
        p.iter()
            .any(|&c| c.abs() < 1e-12 || (c - 1.0).abs() < 1e-12)
    };
    let boundary = mesh.nodes_where(on_boundary);
    assert_eq!(boundary.len(), 26);
    let interior = 13;
    assert!((mesh.nodes[interior] - Vector3::repeat(0.5)).norm() < 1e-14);
    let top = mesh.node_set("ymax").unwrap().to_vec();
    let m = material();
    let mu0 = m.shear_modulus();
    let mut p = Problem::new(mesh, Arc::new(m));
    let bc = Dirichlet::field(
        &p.mesh,
        &boundary,
        |x| Vector3::new(gamma0 * x.y, 0.0, 0.0),
        Curve::ramp(ramp),
    );
    p.dirichlet.push(bc);
    let mut s = Solver::new(p, tiny_strain_settings(1e-6)).unwrap();

    let (mut max_gp, mut max_reac, mut max_node) = (0.0_f64, 0.0_f64, 0.0_f64);
    for k in 1..=34 {
        let t = 0.5 * k as f64;
        let rep = s.advance(t).unwrap();
        assert_eq!(rep.cuts, 0);
        let gamma = gamma0 * (t / ramp).min(1.0);
        let exact = shear_ramp_solution(ramp, t);
        // interior node on the homogeneous field
        let du = (s.displacement(interior) - Vector3::new(0.5 * gamma, 0.0, 0.0)).norm() / gamma0;
        max_node = max_node.max(du);
        assert!(du < 1e-9, "t = {t}: interior node off by {du:e} γ₀");
        // Gauss points
        for (g, sig) in gauss_stresses(&s).iter().enumerate() {
            let got = sig[(0, 1)] / (mu0 * gamma0);
            let err = (got - exact).abs() / exact;
            max_gp = max_gp.max(err);
            assert!(err < 1e-5, "t = {t}, Gauss point {g}: {got} vs {exact}");
        }
        // top-face reaction
        let fx: f64 = top.iter().map(|&n| s.internal_forces()[3 * n]).sum();
        let got = fx / 1.0 / (mu0 * gamma0);
        let err = (got - exact).abs() / exact;
        max_reac = max_reac.max(err);
        assert!(err < 1e-5, "t = {t}: reaction {got} vs {exact}");
        if t == 11.0 || t == 17.0 {
            eprintln!("shear relaxation t = {t:4}: τ/(μ₀γ₀) = {got:.9} (analytic {exact:.9})");
        }
    }
    // the closed form itself (to its printed 6 digits)
    assert!((shear_ramp_solution(ramp, 11.0) - 0.690_851).abs() < 1e-6);
    assert!((shear_ramp_solution(ramp, 17.0) - 0.595_993).abs() < 1e-6);
    eprintln!(
        "shear relaxation: max rel. error Gauss points {max_gp:.2e}, reaction {max_reac:.2e}, \
         interior node {max_node:.2e} γ₀"
    );
}

/// **2. Creep under a constant uniaxial traction.**
///
/// Unit cube of 2×2×2 bricks, symmetry planes u_x = 0 on xmin, u_y = 0 on
/// ymin, u_z = 0 on zmin, dead traction σ₀ = 1e-7 E on xmax. The load is a
/// true step: `Curve::constant()` with a first increment of Δt = 0 at t = 0
/// (γᵢ = 1, the instantaneous elastic response), then held, with a geometric
/// time sequence tₖ = 0.01 · rᵏ up to 3000 s (60 steps, r ≈ 1.234).
///
/// References (linear viscoelastic solid, see [`Creep`]):
/// * instantaneous ε(0⁺) = σ₀/E₀, E₀ = 9κμ₀/(3κ + μ₀) (= E): to 1e-6
///   relative (the finite-strain terms are O(ε) ≈ 1e-7);
/// * long term ε(∞) = σ₀/E∞, E∞ = 9κμ∞/(3κ + μ∞), μ∞ = g∞μ₀, κ unchanged:
///   at 3000 s to 1e-4 relative. The remaining transient is
///   (σ₀/3) A₃ exp(−t/λ₃)/ε(∞) with the longest retardation time
///   λ₃ ≈ 201.8 s (not τ₃: creep is slower than relaxation), 1.6e-7 at
///   3000 s, which the test computes and checks is < 1e-6; the rest of the
///   budget covers the time discretisation, which only delays the transient
///   (once S₀ stops changing, Hᵢ decays by exactly aᵢ per step) — measured
///   1.3e-6;
/// * the strain grows strictly monotonically;
/// * the whole curve ε(tₖ) against σ₀D(tₖ): to 2e-3 relative with these
///   coarse geometric steps (measured max 1.0e-3, where Δt ≈ 0.23 t is
///   comparable to λ₁ ≈ 1.3 s; the scheme is second order, test 3).
///
/// Also the 1 ms ramp `Curve::table([(0, 0), (1e-3, 1)])` as an
/// approximate step: one increment to 1 ms matches the analytic ramp
/// response (1e-6) and differs from σ₀/E₀ by the creep during the ramp,
/// ≈ ½·1e-3 s·Ḋ(0)/D(0) ≈ 1.3e-4 relative (measured 1.28e-4), asserted in
/// [2e-5, 3e-4].
#[test]
fn creep_under_constant_traction() {
    let m = material();
    let creep = Creep::new(&m);
    let (e0, e_inf) = creep.moduli();
    assert!((e0 - YOUNG).abs() < 1e-9 * YOUNG);
    let (eps0, eps_inf) = (SIGMA / e0, SIGMA / e_inf);
    eprintln!(
        "creep: E₀ = {e0:.6e}, E∞ = {e_inf:.6e}, retardation times λ = {:?}",
        creep.modes.iter().map(|m| m.0).collect::<Vec<_>>()
    );

    let mut s = creep_solver(SIGMA, Curve::constant(), tiny_strain_settings(1e-6));
    let rep = s.advance(0.0).unwrap();
    assert_eq!(rep.increments.len(), 1);
    let inst = axial_strain(&s);
    let err0 = (inst / eps0 - 1.0).abs();
    assert!(
        err0 < 1e-6,
        "instantaneous strain {inst:e} vs σ/E₀ = {eps0:e}"
    );

    let n: i32 = 60;
    let (t1, t_end) = (0.01_f64, 3000.0_f64);
    let r = (t_end / t1).powf(1.0 / (n - 1) as f64);
    let mut prev = inst;
    let mut max_curve = 0.0_f64;
    for k in 0..n {
        let t = if k == n - 1 { t_end } else { t1 * r.powi(k) };
        s.advance(t).unwrap();
        let eps = axial_strain(&s);
        assert!(eps > prev, "t = {t}: strain {eps:e} not above {prev:e}");
        prev = eps;
        let exact = SIGMA * creep.compliance(t);
        max_curve = max_curve.max((eps / exact - 1.0).abs());
    }
    assert!(max_curve < 2e-3, "creep curve off by {max_curve:e}");
    let (lam3, a3) = creep.modes[2];
    let transient = SIGMA * a3 / 3.0 * (-t_end / lam3).exp() / eps_inf;
    assert!(transient < 1e-6, "remaining transient {transient:e}");
    let err_inf = (prev / eps_inf - 1.0).abs();
    assert!(
        err_inf < 1e-4,
        "final strain {prev:e} vs σ/E∞ = {eps_inf:e}"
    );
    eprintln!(
        "creep: instantaneous rel. error {err0:.2e}; at {t_end} s rel. error vs σ/E∞ {err_inf:.2e} \
         (analytic transient left {transient:.1e}); curve max rel. error {max_curve:.2e}; \
         ε∞/ε₀ = {:.6}",
        prev / inst
    );

    // 1 ms ramp as an approximate step
    let mut s = creep_solver(
        SIGMA,
        Curve::table(vec![(0.0, 0.0), (1e-3, 1.0)]).unwrap(),
        tiny_strain_settings(1e-6),
    );
    s.advance(1e-3).unwrap();
    let eps = axial_strain(&s);
    let exact = SIGMA * creep.ramp_strain(1e-3, 1e-3);
    let err = (eps / exact - 1.0).abs();
    let excess = eps / eps0 - 1.0;
    assert!(err < 1e-6, "1 ms ramp: {eps:e} vs {exact:e}");
    assert!(
        (2e-5..3e-4).contains(&excess),
        "1 ms ramp: {excess:e} above σ/E₀"
    );
    eprintln!("creep: 1 ms ramp rel. error vs analytic {err:.2e}, above σ/E₀ by {excess:.2e}");
}

/// **3. Time-step convergence of the creep curve.**
///
/// The cube of test 2 under σ(t) = σ₀ min(t/10 s, 1) (`Curve::ramp(10)`,
/// so that every step size lands on the kink), strain at t = 20 s with
/// Δt = 2, 1, 0.5, 0.25 s. The update is exact for a piecewise-linear S₀(t),
/// but under a prescribed load the strain (hence S₀) is not linear in t
/// within a step, so the scheme is second order. Asserted: the successive
/// differences dₖ = |ε(Δtₖ) − ε(Δtₖ/2)| decrease, the observed orders
/// log₂(d₁/d₂), log₂(d₂/d₃) lie in [1.8, 2.2] (measured 1.90, 1.97), and
/// the errors against the analytic ramp-creep response σ₀ (1/T)∫D (see
/// [`Creep`]) decrease, with 2e-6 at Δt = 0.25 s (measured 5.1e-5, 1.3e-5,
/// 3.2e-6, 6.4e-7: second order down to the O(ε) ≈ 1e-7 finite-strain
/// offset).
///
/// Residual tolerance 1e-5 here (1e-6 in tests 1-2): the first step of
/// Δt = 0.25 s carries 2.5 % of the load, ε ≈ 2.5e-9, whose rounding floor
/// (see [`tiny_strain_settings`]) is ≈ 2e-6 relative.
#[test]
fn creep_time_step_convergence() {
    let (ramp, t_end) = (10.0, 20.0);
    let creep = Creep::new(&material());
    let exact = SIGMA * creep.ramp_strain(ramp, t_end);
    let dts = [2.0, 1.0, 0.5, 0.25];
    let mut eps = vec![];
    for &dt in &dts {
        let mut s = creep_solver(SIGMA, Curve::ramp(ramp), tiny_strain_settings(1e-5));
        let n = (t_end / dt).round() as usize;
        for k in 1..=n {
            let rep = s.advance(k as f64 * dt).unwrap();
            assert_eq!(rep.increments.len(), 1);
        }
        let e = axial_strain(&s);
        eprintln!(
            "creep convergence: dt = {dt:5}: ε(20 s) = {e:.12e}, rel. error vs analytic {:.3e}",
            e / exact - 1.0
        );
        eps.push(e);
    }
    let d: Vec<f64> = eps.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    for w in d.windows(2) {
        assert!(w[1] < w[0], "differences do not decrease: {d:?}");
        let order = (w[0] / w[1]).log2();
        eprintln!("creep convergence: observed order {order:.3}");
        assert!((1.8..=2.2).contains(&order), "observed order {order}");
    }
    let errs: Vec<f64> = eps.iter().map(|e| (e / exact - 1.0).abs()).collect();
    assert!(
        errs.windows(2).all(|w| w[1] < w[0]),
        "errors do not decrease: {errs:?}"
    );
    assert!(errs[3] < 2e-6, "dt = 0.25: error {:e}", errs[3]);
}

/// **4. The tongue block in time.**
///
/// [`Block`] (7×8×5 bricks, refinement 1, neo-Hookean E = 4.5e5 Pa,
/// ν = 0.49, follower pressure 10 kPa on the top) with
/// `visco: Some((0.3, [1, 11, 111]))`, the pressure ramped over 11 s and held
/// to 17 s, 1 s steps. Asserted:
/// * creep: |u_z| of the top centre increases strictly from 11 s to 17 s
///   (each 1 s step by more than 1e-6 relative; measured ≈ 2 % per step,
///   1.695 → 1.924 mm);
/// * lower bound: at every time |u_z| is at least (to 1e-9 relative) that
///   of the elastic block with the instantaneous moduli (g∞ = 1,
///   `visco: None`) under the same pressure — the viscoelastic stress
///   response to a monotone loading never exceeds the instantaneous one —
///   and larger by > 1 % at 17 s (measured 1.189 mm elastic);
/// * upper bound: at 17 s |u_z| is below that of the elastic block with the
///   long-term moduli (μ∞ = g∞μ₀, κ unchanged: E∞ = 9κμ∞/(3κ + μ∞),
///   ν∞ = (3κ − 2μ∞)/(2(3κ + μ∞))) (measured 3.942 mm).
///
/// The elastic blocks are solved over the ramp only (1 … 11 s): their state
/// at 11 s is the state under the held pressure. (Stepping an elastic
/// problem through the hold, where nothing changes, does not converge with
/// the default settings: in `Solver::newton` the increment starts at
/// equilibrium, R₀ is rounding noise and the energy test relative to
/// |Δu₀·R₀| can never be met.)
#[test]
fn tongue_block_creeps_between_elastic_bounds() {
    let ramp = 11.0;
    let times: Vec<f64> = (1..=17).map(f64::from).collect();
    let spec = BlockSpec {
        ramp_time: ramp,
        ..BlockSpec::default()
    };
    let run = |spec: BlockSpec, times: &[f64]| -> Vec<f64> {
        let mut b = Block::new(spec).unwrap();
        b.run(times)
            .unwrap()
            .iter()
            .map(|r| r.uz_top_centre)
            .collect()
    };
    let visco = run(
        BlockSpec {
            visco: Some((G_INF, TAUS.to_vec())),
            ..spec.clone()
        },
        &times,
    );
    let elastic = run(spec.clone(), &times[..11]);
    let mu0 = YOUNG / (2.0 * (1.0 + POISSON));
    let kappa = YOUNG / (3.0 * (1.0 - 2.0 * POISSON));
    let mu_inf = G_INF * mu0;
    let long_term = run(
        BlockSpec {
            youngs_modulus: 9.0 * kappa * mu_inf / (3.0 * kappa + mu_inf),
            poisson_ratio: (3.0 * kappa - 2.0 * mu_inf) / (2.0 * (3.0 * kappa + mu_inf)),
            ..spec
        },
        &times[..11],
    );
    // rows: index 0 is t = 0, index k is t = k s; the elastic ones end at 11 s
    let elastic_at = |k: usize| elastic[k.min(11)];
    for (k, &v) in visco.iter().enumerate().skip(1) {
        let e = elastic_at(k);
        assert!(v < 0.0 && e < 0.0);
        assert!(
            v.abs() >= e.abs() * (1.0 - 1e-9),
            "t = {k}: viscoelastic {v} vs elastic {e}"
        );
    }
    for k in 12..=17 {
        assert!(
            visco[k].abs() > visco[k - 1].abs() * (1.0 + 1e-6),
            "no creep at t = {k}: {visco:?}"
        );
    }
    assert!(visco[17].abs() > 1.01 * elastic[11].abs());
    assert!(visco[17].abs() < long_term[11].abs());
    eprintln!(
        "tongue block u_z(top centre) [mm]: elastic {:.5}, visco 11 s {:.5}, 17 s {:.5}, \
         long-term elastic {:.5}",
        1e3 * elastic[11],
        1e3 * visco[11],
        1e3 * visco[17],
        1e3 * long_term[11]
    );
}
