//! The lateral path (issue 10): the blade's yaw about the vertical through
//! its pivot (`blade.lateral_freedom`) and the face loads' lateral angle
//! (`blade.load_lateral_deg`, towards the patient's left, +y).
//!
//! Runs the calibrated patient of sessions 7 and 8 (`calibrated-v1`, the
//! patient of docs/lateral-path.md), Mooney-Rivlin, 3e6 dyn/cm² (3e5 Pa), the
//! paper's curve to 35 N, up to the peak at 11 s in 1-s steps, the yaw
//! restrained by 5 N·m/rad ([`RESTRAINT`]).
//!
//! * Symmetry: with the freedom on and the lateral angle 0 the yaw stays
//!   below 0.1° and the sagittal result is the hinge's: the blade angle
//!   within 0.002° and the view within 0.002 cm. The yaw is not exactly 0:
//!   the seven blade-edge springs alternate sides (four at −y, three at
//!   +y, at different x), the model's only asymmetry (8.7e-4 rad at 35 N).
//! * A leftward load (0.5° and 20°): relative to α = 0, the blade yaws
//!   with ψ decreasing (its proximal end, in front of the pivot, swings to
//!   the left; the tip, 4 mm in front of the pivot, barely moves); the
//!   load's yaw moment is negative; at 20° the tongue's node-mean moves
//!   left by more than 0.01 mm and its mid-dorsum by more than 0.1 mm (at
//!   0.5° the tongue's lateral motion is below 1e-7 m); the moments about
//!   the pivot balance (to 1e-6 of the applied sagittal moment) and every
//!   output is finite.
//! * Continuity: the view and the blade angle at α = 0.5° differ from
//!   those at 0 by less than 0.01 cm and 0.01°, and the yaw grows with α
//!   (from 0.5° to 20° by more than 10×; 31× measured, sin α gives 39×).

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs};

/// The yaw's torsional restraint of the demonstration, N·m/rad: an
/// estimate of a hand and wrist holding the handle (passive wrist
/// stiffness is of the order of a few N·m/rad; not a measured value). The
/// free yaw (0) does not converge: the tongue's own yaw stiffness is
/// +0.35 N·m/rad at zero load (the edge springs) and 0 ± 0.01 N·m/rad at
/// 35 N (a frictionless cylinder sliding along its generators), see
/// docs/lateral-path.md.
const RESTRAINT: f64 = 5.0;

fn patient(freedom: bool, alpha_deg: f64) -> Patient {
    let mut p = Patient::builtin("calibrated-v1").unwrap();
    p.blade.lateral_freedom = freedom;
    p.blade.load_lateral_deg = alpha_deg;
    if freedom {
        p.blade.lateral_restraint_n_m_per_rad = RESTRAINT;
    }
    p
}

fn params() -> ModelParameters {
    ModelParameters {
        material: MaterialKind::MooneyRivlin,
        stiffness_pa: 3e5,
        ..ModelParameters::default()
    }
}

/// The model at the peak (11 s, 35 N).
fn at_peak(p: Patient) -> Model {
    at(p, 11)
}

/// The model at `t_end` s of the paper's 35-N curve.
fn at(p: Patient, t_end: usize) -> Model {
    let c = paper_curve(35.0, 20).unwrap();
    let mut m = Model::new(p, params()).unwrap();
    for k in 1..=t_end {
        let t = k as f64;
        m.step(t, c.eval(t)).unwrap();
    }
    m
}

/// (node-mean lateral displacement, mean lateral displacement of the
/// mid-length dorsum row) of the tongue, m.
fn tongue_lateral(m: &Model) -> (f64, f64) {
    let f = m.frame("lateral").unwrap();
    let n = f.displacements.len() as f64;
    let mean = f.displacements.iter().map(|d| d[1]).sum::<f64>() / n;
    // the dorsal surface: the nodes with the smallest z at each (x, y) are
    // the first layer; take the nodes within 1 mm of the tongue's
    // mid-length x among those nearest the blade (z below the median)
    let xs: Vec<f64> = f.positions.iter().map(|p| p[0] - 0.0).collect();
    let xmid = 0.5
        * (xs.iter().cloned().fold(f64::MAX, f64::min)
            + xs.iter().cloned().fold(f64::MIN, f64::max));
    let mut zs: Vec<f64> = f.positions.iter().map(|p| p[2]).collect();
    zs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let zq = zs[zs.len() / 4];
    let row: Vec<f64> = f
        .positions
        .iter()
        .zip(&f.displacements)
        .filter(|(p, _)| (p[0] - xmid).abs() < 0.01 && p[2] <= zq)
        .map(|(_, d)| d[1])
        .collect();
    assert!(!row.is_empty());
    (mean, row.iter().sum::<f64>() / row.len() as f64)
}

fn finite(o: &Outputs) {
    for (name, v) in o.values() {
        if let laryngoscopy::model::Scalar::Real(x) = v {
            assert!(x.is_finite(), "{name} = {x}");
        }
    }
}

#[test]
fn lateral_path() {
    let hinge = at_peak(patient(false, 0.0));
    let free = at_peak(patient(true, 0.0));
    let (h, f) = (hinge.outputs(), free.outputs());
    eprintln!(
        "hinge: view {:.4} cm, blade {:.4}°; free, α = 0: view {:.4} cm, blade {:.4}°, yaw {:.3e} rad",
        h.view_m * 100.0,
        h.blade_angle_rad.to_degrees(),
        f.view_m * 100.0,
        f.blade_angle_rad.to_degrees(),
        f.blade_lateral_angle_rad
    );
    assert_eq!(h.blade_lateral_angle_rad, 0.0);
    // the seven edge springs alternate sides (four at −y, three at +y, at
    // different x): the only asymmetry, 8.7e-4 rad of yaw at 35 N
    assert!(f.blade_lateral_angle_rad.abs() < 0.1f64.to_radians());
    assert!((f.blade_angle_rad - h.blade_angle_rad).abs() < 0.002f64.to_radians());
    assert!((f.view_m - h.view_m).abs() < 2e-5);
    finite(f);

    let (f_mean, f_dorsum) = tongue_lateral(&free);
    eprintln!(
        "α = 0: tongue mean y {:.4} mm, mid-dorsum y {:.4} mm",
        f_mean * 1e3,
        f_dorsum * 1e3
    );
    // (KNOWN LIMIT: at α = 5° and 10° the runs stall, at 5.58 s and 4.04 s:
    // the yaw slides a loaded row of nodes into the 2.5-mm edge band, whose
    // softening drives the condensed yaw stiffness to 0, a fold of the
    // static equilibrium (measured in `yaw_stiffness_collapses_at_the_stall`
    // and docs/lateral-path.md); 0.5°, 2° and 20° run to the peak. At 20°
    // full Newton finds another stable equilibrium, θ 8.98° and ψ −5.36°
    // against 8.43° and −5.50° here: the result is path dependent.)
    let small = at_peak(patient(true, 0.5));
    let left = at_peak(patient(true, 20.0));
    let (s, l) = (small.outputs(), left.outputs());
    for (name, m) in [("0.5°", &small), ("20°", &left)] {
        let o = m.outputs();
        let (mean, dorsum) = tongue_lateral(m);
        let (applied, resisting) = m.blade_moments();
        eprintln!(
            "α = {name}: view {:.4} cm, blade {:.4}°, yaw {:.4}°, tongue mean y {:.5} mm, \
             mid-dorsum y {:.5} mm, moments applied {applied:?} resisting {resisting:?} N·m",
            o.view_m * 100.0,
            o.blade_angle_rad.to_degrees(),
            o.blade_lateral_angle_rad.to_degrees(),
            mean * 1e3,
            dorsum * 1e3
        );
        finite(o);
        assert!(o.converged);
        assert_eq!(applied.len(), 2);
        for j in 0..2 {
            let scale = applied[0].abs();
            assert!(
                (applied[j] - resisting[j]).abs() < 1e-6 * scale,
                "{name}: moment {j}: {} vs {}",
                applied[j],
                resisting[j]
            );
        }
        // a leftward load has a negative yaw moment (load points in front of the pivot)
        assert!(applied[1] < 0.0, "{name}: yaw moment {}", applied[1]);
        // relative to the α = 0 run (the springs' asymmetry)
        assert!(
            o.blade_lateral_angle_rad < f.blade_lateral_angle_rad,
            "{name}: yaw"
        );
        // at 0.5° the tongue's lateral motion is below 1e-7 m (the
        // mid-dorsum even moves right by 1e-7 m); at 20° it is clear
        assert!(
            name == "0.5°" || (mean > f_mean + 1e-5 && dorsum > f_dorsum + 1e-4),
            "{name}: tongue moves left: mean {mean:e} vs {f_mean:e}, dorsum {dorsum:e} vs {f_dorsum:e}"
        );
    }
    // continuity as α → 0
    assert!((s.view_m - f.view_m).abs() < 1e-4, "view jumps");
    assert!((s.blade_angle_rad - f.blade_angle_rad).abs() < 0.01f64.to_radians());
    let y0 = f.blade_lateral_angle_rad;
    let ratio = (l.blade_lateral_angle_rad - y0) / (s.blade_lateral_angle_rad - y0);
    eprintln!(
        "yaw(20°)/yaw(0.5°) = {ratio:.3} (linear: {:.3})",
        20f64.to_radians().sin() / 0.5f64.to_radians().sin()
    );
    assert!(ratio > 10.0, "yaw grows with the lateral angle: {ratio}");
}

#[test]
fn lateral_fields_are_validated_and_default_off() {
    for name in ["default", "plausible-v1", "calibrated", "calibrated-v1"] {
        let p = Patient::builtin(name).unwrap();
        assert!(!p.blade.lateral_freedom);
        assert_eq!(p.blade.load_lateral_deg, 0.0);
        assert_eq!(p.blade.lateral_restraint_n_m_per_rad, 0.0);
        let json = serde_json::to_string(&p).unwrap();
        assert!(!json.contains("lateral_freedom") && !json.contains("load_lateral_deg"));
        assert_eq!(p.blade.lateral_damping_n_m_s_per_rad, 0.0);
        assert!(!json.contains("lateral_damping") && !json.contains("symmetric_edge_springs"));
    }
    let mut p = patient(true, 61.0);
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.load_lateral_deg") && e.contains("[-60, 60]"),
        "{e}"
    );
    p.blade.load_lateral_deg = 0.0;
    p.blade.lateral_damping_n_m_s_per_rad = 101.0;
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.lateral_damping_n_m_s_per_rad") && e.contains("[0, 100]"),
        "{e}"
    );
    p.blade.lateral_damping_n_m_s_per_rad = 0.0;
    p.blade.lateral_restraint_n_m_per_rad = -1.0;
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.lateral_restraint_n_m_per_rad") && e.contains("[0, 1000]"),
        "{e}"
    );
}

/// Measurement, not a check (run by hand, see docs/lateral-path.md): the
/// calibrated run with the lateral freedom, stepped in `LAT_DT` s (default
/// 0.25) to `LAT_T` s (default 11) at α = `LAT_ALPHA` (default 5°) and
/// restraint `LAT_K` N·m/rad (default 5), full Newton with `LAT_NEWTON=1`,
/// symmetric edge springs with `LAT_SYM=1`, diagnostics at the end only (then re-solved with full Newton) with `LAT_END=1`, edge band `LAT_BAND` m, blade width `LAT_WIDTH` m, yaw damping `LAT_C` N·m·s/rad, blade friction `LAT_MU`; prints the blade diagnostics
/// (residual, moment residuals, condensed stiffness of (θ, ψ), the contact
/// set and its edge band) after every step and the error of a failing one.
#[test]
#[ignore]
fn lateral_diagnostics() {
    let var = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let (alpha, k, dt, t_end) = (
        var("LAT_ALPHA", 5.0),
        var("LAT_K", RESTRAINT),
        var("LAT_DT", 0.25),
        var("LAT_T", 11.0),
    );
    let mut p = patient(true, alpha);
    p.blade.lateral_restraint_n_m_per_rad = k;
    p.blade.symmetric_edge_springs = var("LAT_SYM", 0.0) != 0.0;
    p.blade.contact_edge_band_m = var("LAT_BAND", p.blade.contact_edge_band_m);
    p.blade.width_m = var("LAT_WIDTH", p.blade.width_m);
    p.blade.lateral_damping_n_m_s_per_rad = var("LAT_C", 0.0);
    let c = paper_curve(35.0, 20).unwrap();
    let mut prm = params();
    prm.blade_friction_coefficient = var("LAT_MU", 0.0);
    let mut m = Model::new(p, prm).unwrap();
    if var("LAT_NEWTON", 0.0) != 0.0 {
        let mut s = m.solver_settings();
        s.max_updates = 0;
        m.set_solver_settings(s);
    }
    eprintln!("alpha {alpha} k {k} dt {dt}");
    eprintln!("t F theta_deg psi_deg |R| M_psi_applied Mres_theta Mres_psi S_tt S_tp S_pt S_pp eig_min eig_max active in_band wmin Fc Fband yc_mm");
    let n = (t_end / dt).round() as usize;
    for i in 1..=n {
        let t = i as f64 * dt;
        match m.step(t, c.eval(t)) {
            Ok(_) => {}
            Err(e) => {
                eprintln!("FAILED at step to t = {t}: {e}");
                break;
            }
        }
        if var("LAT_END", 0.0) != 0.0 && i < n {
            continue;
        }
        print_diagnostics(&mut m, t, c.eval(t));
    }
    if var("LAT_END", 0.0) != 0.0 {
        // the same state re-solved with full Newton from where it is
        let mut s = m.solver_settings();
        s.max_updates = 0;
        m.set_solver_settings(s);
        let t = t_end + 1e-6;
        m.step(t, c.eval(t_end)).unwrap();
        eprintln!("re-solved with full Newton, 1e-6 s later:");
        print_diagnostics(&mut m, t, c.eval(t_end));
    }
}

fn print_diagnostics(m: &mut Model, t: f64, force: f64) {
    {
        let o = *m.outputs();
        let d = m.blade_diagnostics().unwrap();
        let s = &d.condensed_stiffness;
        let ev = d.stiffness_eigenvalues();
        eprintln!(
            "{t:.3} {:.3} {:.4} {:.6} {:.3e} {:.3e} {:.2e} {:.2e} {:.4e} {:.3e} {:.3e} {:.4e} {:.4e} {:.4e} {} {} {:.3} {:.3} {:.3} {:.4}",
            force,
            o.blade_angle_rad.to_degrees(),
            o.blade_lateral_angle_rad.to_degrees(),
            d.residual,
            d.applied_moment[1],
            d.moment_residual[0],
            d.moment_residual[1],
            s[0],
            s[1],
            s[2],
            s[3],
            ev[0],
            ev[1],
            d.active,
            d.in_band,
            d.min_weight,
            d.contact_force,
            d.band_force,
            d.force_centre_y * 1e3
        );
    }
}

/// Symmetric blade-edge springs (`blade.symmetric_edge_springs`): with the
/// freedom on and a sagittal load the model is symmetric about y = 0, so
/// the blade does not yaw (the alternating default yaws by 8.7e-4 rad) and
/// the coupling of θ and ψ in the condensed stiffness vanishes; the
/// sagittal result stays the hinge's within 0.002° and 0.002 cm.
#[test]
fn symmetric_edge_springs_do_not_yaw() {
    let hinge = at_peak(patient(false, 0.0));
    let mut p = patient(true, 0.0);
    p.blade.symmetric_edge_springs = true;
    let mut sym = at_peak(p);
    let (h, s) = (*hinge.outputs(), *sym.outputs());
    let d = sym.blade_diagnostics().unwrap();
    eprintln!(
        "symmetric springs: yaw {:e} rad, blade {:.4}° (hinge {:.4}°), view {:.4} cm (hinge {:.4} cm), S = {:?} N·m/rad",
        s.blade_lateral_angle_rad,
        s.blade_angle_rad.to_degrees(),
        h.blade_angle_rad.to_degrees(),
        s.view_m * 100.0,
        h.view_m * 100.0,
        d.condensed_stiffness
    );
    assert!(s.converged);
    assert!(
        s.blade_lateral_angle_rad.abs() < 1e-9,
        "{}",
        s.blade_lateral_angle_rad
    );
    let sc = &d.condensed_stiffness;
    assert!(
        sc[1].abs() < 1e-9 * sc[0] && sc[2].abs() < 1e-9 * sc[0],
        "{sc:?}"
    );
    assert!((s.blade_angle_rad - h.blade_angle_rad).abs() < 0.002f64.to_radians());
    assert!((s.view_m - h.view_m).abs() < 2e-5);
    // the default (alternating) springs are kept for every earlier patient
    let json = serde_json::to_string(&Patient::builtin("calibrated-v1").unwrap()).unwrap();
    assert!(!json.contains("symmetric_edge_springs"));
}

/// Why α = 5° stalls (docs/lateral-path.md): with the default 2.5-mm edge
/// band the condensed yaw stiffness S_ψψ (the restraint plus the tongue,
/// the tissue relaxed) falls as the load grows, from 5.35 N·m/rad at 1 s
/// to 2.9 at 5.5 s, the tongue's share turning negative: a row of loaded
/// nodes slides out through the band, where the faded penalty softens. The
/// yaw branch folds (S_ψψ → 0) at the stall, 5.58 s. A 7.5-mm band (the
/// same patient field, a softer edge) keeps S_ψψ above 2 N·m/rad and runs
/// α = 5° and 10° to the peak.
#[test]
fn yaw_stiffness_collapses_at_the_stall() {
    let c = paper_curve(35.0, 20).unwrap();
    let mut m = Model::new(patient(true, 5.0), params()).unwrap();
    let mut spp = vec![];
    for t in [1.0, 2.0, 3.0, 4.0, 5.0, 5.5] {
        m.step(t, c.eval(t)).unwrap();
        let d = m.blade_diagnostics().unwrap();
        eprintln!(
            "α = 5°, t = {t}: S = {:?}, in band {}, w_min {:.3}",
            d.condensed_stiffness, d.in_band, d.min_weight
        );
        assert!(d.moment_residual.iter().all(|r| r.abs() < 1e-9));
        spp.push(d.condensed_stiffness[3]);
    }
    assert!(spp.windows(2).all(|w| w[1] < w[0]), "{spp:?}");
    assert!(spp[0] > RESTRAINT && spp[5] < 0.6 * RESTRAINT, "{spp:?}");
    for alpha in [5.0, 10.0] {
        let mut p = patient(true, alpha);
        p.blade.contact_edge_band_m = 0.0075;
        let mut m = Model::new(p, params()).unwrap();
        let mut s_min = f64::INFINITY;
        for k in 1..=11 {
            let t = k as f64;
            m.step(t, c.eval(t)).unwrap();
            s_min = s_min.min(m.blade_diagnostics().unwrap().stiffness_eigenvalues()[0]);
        }
        let o = m.outputs();
        eprintln!(
            "α = {alpha}°, 7.5-mm band: yaw {:.4}°, blade {:.4}°, smallest stiffness {s_min:.3} N·m/rad",
            o.blade_lateral_angle_rad.to_degrees(),
            o.blade_angle_rad.to_degrees()
        );
        assert!(o.converged && o.blade_lateral_angle_rad < 0.0);
        assert!(s_min > 2.0, "{s_min}");
    }
}

/// The yaw damper (`blade.lateral_damping_n_m_s_per_rad`) at α = 10°,
/// c = 0.5 N·m·s/rad: the default band's fold of the yaw (the run without
/// it stalls at 4.04 s) is passed in short increments and the run reaches
/// the peak, where the damping moment is below 1 % of the load's yaw
/// moment (the yaw has nearly settled; 6.5e-4 of 0.31 N·m measured).
#[test]
fn yaw_damper_passes_the_10_degree_fold() {
    let mut p = patient(true, 10.0);
    p.blade.lateral_damping_n_m_s_per_rad = 0.5;
    let mut m = at_peak(p);
    let o = *m.outputs();
    let d = m.blade_diagnostics().unwrap();
    // the diagnostics are at Δt = 0, without the damper: the ψ row's
    // residual is the damping moment
    eprintln!(
        "α = 10°, c = 0.5: yaw {:.4}°, blade {:.4}°, view {:.4} cm, load's yaw moment {:.4e}, damping moment {:.3e} N·m",
        o.blade_lateral_angle_rad.to_degrees(),
        o.blade_angle_rad.to_degrees(),
        o.view_m * 100.0,
        d.applied_moment[1],
        d.moment_residual[1]
    );
    assert!(o.converged);
    finite(&o);
    assert!(o.blade_lateral_angle_rad < -2f64.to_radians());
    assert!(d.moment_residual[1].abs() < 0.01 * d.applied_moment[1].abs());
    assert!(d.moment_residual[0].abs() < 1e-9);
}
