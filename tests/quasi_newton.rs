//! The quasi-Newton solver (BFGS updates of a factorisation kept across
//! increments, Matthies and Strang 1979) and the haptic linearised stepping:
//! they must reach the equilibria of full Newton within the tolerances, with
//! fewer factorisations, and a restored model must continue bit for bit.

use laryngoscopy::engine::block::{Block, BlockSpec};
use laryngoscopy::engine::solver::SolverSettings;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{LinearisedStepping, MaterialKind, Model, ModelParameters, Outputs};

fn block_run(settings: SolverSettings) -> (Vec<f64>, usize) {
    let mut b = Block::new(BlockSpec {
        c01_ratio: 0.1,
        ..BlockSpec::default()
    })
    .unwrap();
    b.solver.settings = settings;
    let times: Vec<f64> = (1..=10).map(|k| k as f64 / 10.0).collect();
    let rows = b.run(&times).unwrap();
    (
        rows.iter().map(|r| r.uz_top_centre).collect(),
        b.solver.linear_solver().n_factorizations,
    )
}

/// Tongue block, follower pressure to 10 kPa in 10 steps: the top-centre
/// displacement of every step agrees with full Newton to 1e-7 (relative;
/// both solve to a relative residual of 1e-9), with fewer factorisations.
#[test]
fn bfgs_reaches_the_newton_equilibria_of_the_tongue_block_with_fewer_factorisations() {
    let (newton, f_newton) = block_run(SolverSettings::default());
    let (qn, f_qn) = block_run(SolverSettings::quasi_newton());
    for (k, (a, b)) in newton.iter().zip(&qn).enumerate() {
        assert!(
            (a - b).abs() <= 1e-7 * a.abs().max(1e-9),
            "step {k}: Newton {a} vs BFGS {b}"
        );
    }
    eprintln!("factorisations: Newton {f_newton}, BFGS {f_qn}");
    assert!(f_qn < f_newton, "BFGS {f_qn} vs Newton {f_newton}");
}

/// The secant predictor (`SolverSettings::secant_predictor`, off by
/// default) changes where an increment starts, not where it ends: on the
/// tongue block (no path dependence) every step's displacement agrees with
/// the unpredicted run to 1e-7, and the predicted first iterate is used
/// (the iteration counts differ).
#[test]
fn secant_predictor_reaches_the_same_equilibria_of_the_tongue_block() {
    let run = |predict: bool| {
        let mut b = Block::new(BlockSpec {
            c01_ratio: 0.1,
            ..BlockSpec::default()
        })
        .unwrap();
        b.solver.settings = SolverSettings {
            secant_predictor: predict,
            ..SolverSettings::default()
        };
        let times: Vec<f64> = (1..=10).map(|k| k as f64 / 10.0).collect();
        let rows = b.run(&times).unwrap();
        let u: Vec<f64> = rows.iter().map(|r| r.uz_top_centre).collect();
        (u, b.solver.stats.iterations)
    };
    let (plain, it_plain) = run(false);
    let (pred, it_pred) = run(true);
    for (k, (a, b)) in plain.iter().zip(&pred).enumerate() {
        assert!(
            (a - b).abs() <= 1e-7 * a.abs().max(1e-9),
            "step {k}: {a} vs predicted {b}"
        );
    }
    eprintln!("Newton iterations: {it_plain} without, {it_pred} with the predictor");
    assert_ne!(it_plain, it_pred, "the predictor was not used");
}

fn laryngoscopy(settings: Option<SolverSettings>) -> (Vec<Outputs>, usize) {
    let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    if let Some(s) = settings {
        m.set_solver_settings(s);
    }
    let curve = paper_curve(35.0, 20).unwrap();
    let times: Vec<f64> = (1..=17).map(f64::from).collect();
    let out = m.run(&curve, &times).unwrap();
    (out, m.factorizations())
}

/// The Fig. 19 run (Mooney-Rivlin, 35 N): the model's quasi-Newton default
/// gives the views of full Newton to 1e-7 m at every second.
#[test]
fn laryngoscopy_quasi_newton_gives_the_views_of_full_newton() {
    let full = SolverSettings {
        residual_tolerance: 1e-8,
        ..SolverSettings::default()
    };
    let (newton, f_newton) = laryngoscopy(Some(full));
    let (qn, f_qn) = laryngoscopy(None);
    let mut worst: f64 = 0.0;
    for (a, b) in newton.iter().zip(&qn) {
        worst = worst.max((a.view_m - b.view_m).abs());
        assert!(
            (a.blade_angle_rad - b.blade_angle_rad).abs() < 1e-7,
            "t = {}: angle {} vs {}",
            a.time_s,
            a.blade_angle_rad,
            b.blade_angle_rad
        );
    }
    eprintln!("max |Δview| = {worst:.2e} m; factorisations Newton {f_newton}, BFGS {f_qn}");
    assert!(worst < 1e-7, "views differ by {worst:e} m");
    assert!(f_qn * 2 < f_newton, "BFGS {f_qn} vs Newton {f_newton}");
}

/// `SolverSettings::element_force_reference`: the calibrated default holds
/// the tongue by elastic attachments, so no dof is prescribed and the
/// assembled internal and external forces vanish at an equilibrium; with
/// the elements' forces as the reference, the residual test asks 1e-8 (the model's tolerance) of
/// the force through the tongue instead of 1e-11 of the run's largest
/// force. The views stay those of the tighter test to 1e-9 m (measured:
/// 6e-11 m), and fewer iterations are needed (measured: 177 → 159).
#[test]
fn element_force_reference_keeps_the_views_with_fewer_iterations() {
    let (tight, _) = laryngoscopy(None);
    let mut on = Model::new(Patient::default(), ModelParameters::default())
        .unwrap()
        .solver_settings();
    on.element_force_reference = true;
    let (scaled, _) = laryngoscopy(Some(on));
    let mut worst: f64 = 0.0;
    for (a, b) in tight.iter().zip(&scaled) {
        worst = worst.max((a.view_m - b.view_m).abs());
    }
    let it = |o: &[Outputs]| o.iter().map(|x| x.newton_iterations).sum::<usize>();
    eprintln!(
        "max |Δview| = {worst:.2e} m; iterations {} → {}",
        it(&tight),
        it(&scaled)
    );
    assert!(worst < 1e-9, "views differ by {worst:e} m");
    assert!(
        it(&scaled) < it(&tight),
        "{} vs {}",
        it(&scaled),
        it(&tight)
    );
}

fn run_from(m: &mut Model, from: usize, to: usize) -> Vec<Outputs> {
    let curve = paper_curve(35.0, 20).unwrap();
    (from + 1..=to)
        .map(|k| *m.step(k as f64, curve.eval(k as f64)).unwrap())
        .collect()
}

/// The kept factorisation and the BFGS state are part of a snapshot: a
/// restored model (in place, or deserialised into a fresh one) continues
/// exactly as the original did, bit for bit.
#[test]
fn restored_model_continues_bit_for_bit() {
    let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    run_from(&mut m, 0, 8);
    let snap = m.snapshot();
    let bytes = m.snapshot_bytes();
    let a = run_from(&mut m, 8, 17);
    m.restore(&snap).unwrap();
    let b = run_from(&mut m, 8, 17);
    assert_eq!(a, b, "in-place restore");
    let mut fresh = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    fresh.restore_bytes(&bytes).unwrap();
    let c = run_from(&mut fresh, 8, 17);
    assert_eq!(a, c, "restore into a fresh model");
}

/// Haptic stepping at 1 ms with a slowly rising load: the linearised steps
/// stay within 1e-7 m of the fully solved view; every `max_steps`-th step
/// and every step beyond the force window is solved in full.
#[test]
fn linearised_stepping_stays_close_to_the_full_solution() {
    let params = ModelParameters::default();
    let mut lin = Model::new(Patient::default(), params.clone()).unwrap();
    let mut full = Model::new(Patient::default(), params).unwrap();
    for m in [&mut lin, &mut full] {
        for k in 1..=4 {
            m.step(0.5 * k as f64, 5.0 * k as f64).unwrap();
        }
    }
    lin.set_linearised_stepping(LinearisedStepping {
        max_steps: 10,
        max_force_change_n: 0.5,
    })
    .unwrap();
    let (mut t, mut f) = (2.0, 20.0);
    let mut linearised = 0;
    let mut worst: f64 = 0.0;
    let mut run_of_linearised = 0;
    for i in 0..200 {
        t += 1e-3;
        // a jump beyond the force window every 50 steps
        f += if i % 50 == 49 { 1.0 } else { 2e-3 };
        let a = *lin.step(t, f).unwrap();
        let b = *full.step(t, f).unwrap();
        if a.newton_iterations == 0 && b.newton_iterations > 0 {
            linearised += 1;
            run_of_linearised += 1;
            assert!(
                run_of_linearised <= 10,
                "more than max_steps linearised steps in a row"
            );
        } else {
            run_of_linearised = 0;
        }
        if i % 50 == 49 {
            assert!(a.newton_iterations > 0, "a 1 N jump must be solved in full");
        }
        worst = worst.max((a.view_m - b.view_m).abs());
    }
    eprintln!("{linearised} of 200 steps linearised; max |Δview| = {worst:.2e} m");
    assert!(linearised > 150, "only {linearised} linearised steps");
    assert!(worst < 1e-7, "linearised view off by {worst:e} m");
}

/// Viscoelastic models are always solved in full (their history depends on
/// the path), whatever the linearised-stepping setting.
#[test]
fn viscoelastic_models_are_never_linearised() {
    let mut m = Model::new(
        Patient::default(),
        ModelParameters {
            material: MaterialKind::Viscoelastic,
            ..ModelParameters::default()
        },
    )
    .unwrap();
    m.step(1.0, 10.0).unwrap();
    m.set_linearised_stepping(LinearisedStepping {
        max_steps: 100,
        max_force_change_n: 10.0,
    })
    .unwrap();
    for k in 1..=5 {
        let o = *m
            .step(1.0 + 0.01 * k as f64, 10.0 + 0.01 * k as f64)
            .unwrap();
        assert!(o.newton_iterations > 0, "step {k} was not solved");
    }
}

/// Parallel assembly (contiguous element ranges per thread, summed in a
/// fixed order): two threads give the single-thread equilibria to 1e-9
/// (relative; only the summation order differs), and the same numbers bit
/// for bit on every run.
#[test]
fn two_assembly_threads_give_the_single_thread_solution_reproducibly() {
    let two = SolverSettings {
        threads: 2,
        ..SolverSettings::quasi_newton()
    };
    let (one, _) = block_run(SolverSettings::quasi_newton());
    let (a, _) = block_run(two);
    let (b, _) = block_run(two);
    assert_eq!(a, b, "two-thread runs differ");
    for (k, (x, y)) in one.iter().zip(&a).enumerate() {
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(1e-9),
            "step {k}: one thread {x} vs two {y}"
        );
    }
}
