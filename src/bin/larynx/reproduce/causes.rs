//! Why a finding differs: for each of the paper's findings that this model
//! does not reproduce, the mechanism that makes it differ and the runs of the
//! study that show it (issue 10: "each 'differs' names its cause and the run
//! that shows it").
//!
//! The mechanisms are the ones the project's diagnostics found (README,
//! docs/calibration, docs/difficult-case.md); the numbers quoted with each are
//! read from the study's own table, so a cause is only as strong as the runs
//! it cites. A differing finding with no known mechanism says so.
//!
//! * **Weak relaxation.** Simo's model relaxes the isochoric stress towards
//!   g∞ of its instantaneous value with the time constant τ. By the peak at
//!   t = 11 s at most the fraction (1 − g∞)(1 − e^(−11 s/τ)) of the
//!   instantaneous deviatoric stiffness has relaxed (a step load; a ramp
//!   relaxes less), so a viscoelastic tongue is at most that much softer than
//!   the Mooney-Rivlin one of the same stiffness. The paper's viscoelastic
//!   views are far above its Mooney-Rivlin ones at the same load and
//!   stiffness (Fig. 16: 1.85 and 1.05 cm against 0.10 cm).
//! * **The linear material is stiffer than Mooney-Rivlin here.** At the
//!   blade's 5–12° the small-strain linear tongue gives *less* view than
//!   Mooney-Rivlin of the same stiffness, while the paper's linear tongue
//!   gives more (Fig. 16: 0.97 against 0.10 cm); the large-displacement
//!   reading (St Venant–Kirchhoff) is about as stiff as Mooney-Rivlin.
//! * **No (or little) difficult-case mechanics.** The prosthesis moves the
//!   eye point but not the blade: every easy/difficult pair of the study has
//!   the same blade angle, so the difficult view is the easy blade angle seen
//!   from the prosthesis tip. Where the angles differ (a pivot fitted towards
//!   the teeth, which the prosthesis moves), the cause quotes how much: the
//!   median and largest relative difference of the pairs' blade angles, so
//!   that a small mechanical effect is not mistaken for the paper's.
//! * **Orders read where the models do not reach the target.** Fig. 17's force
//!   order is read at 5e6 dyn/cm²; by the paper's own Mooney-Rivlin line
//!   (view ≈ −2.12 + 0.317 F/E) a 1.6-cm view needs F/E ≈ 11.7 N per 1e6
//!   dyn/cm², so 59 N at 5e6, above the paper's largest curve (52 N).

use super::analysis::{
    Finding, Reading, Table, Verdict, EASY_VIEW_CM, MR_52N_POINT, ORDER_STIFFNESS_DYN,
};
use super::grid::{Case, PaperModel, CONFIGURATIONS};
use laryngoscopy::model::ModelParameters;

/// The stiffness and force of Fig. 16, dyn/cm² and N, where the causes
/// compare the materials.
const FIG16: (f64, f64) = (4e6, 28.0);
/// The time of the load curve's peak, s.
const PEAK_TIME_S: f64 = 11.0;
/// The F/E (N per 1e6 dyn/cm²) of a 1.6-cm view on the line through the
/// paper's three Mooney-Rivlin points: (1.6 + 2.12)/0.317.
const PAPER_MR_F_PER_E_AT_1P6: f64 = (1.6 + 2.12) / 0.317;

/// The cause of each differing finding of `findings` (id, cause), in order.
pub fn causes(t: &Table, r: &Reading, findings: &[Finding]) -> Vec<(&'static str, String)> {
    findings
        .iter()
        .filter(|f| f.verdict == Verdict::Differ)
        .map(|f| (f.id, cause(t, r, f.id)))
        .collect()
}

fn cm(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.2} cm"))
}

/// The view at Fig. 16's point (easy, 28 N, 4e6).
fn fig16(t: &Table, config: &str) -> Option<f64> {
    t.view(config, Case::Easy, FIG16.1, FIG16.0)
}

/// (τ, g∞) of a viscoelastic configuration.
fn relaxation(config: &str) -> Option<(f64, f64)> {
    let c = CONFIGURATIONS.iter().find(|c| c.name == config)?;
    let mut p = ModelParameters::default();
    (c.set)(&mut p);
    p.relaxes()
        .then_some((p.relaxation_time_s, p.long_term_ratio))
}

/// The views of Fig. 14 (VE 11 s, VE 111 s at 44 N, 7e6) and Fig. 16 (28 N,
/// 4e6) in the paper, cm; the paper gives Mooney-Rivlin only in Fig. 16.
#[derive(Clone, Copy)]
enum Point {
    Fig14 {
        paper: f64,
    },
    Fig16 {
        paper: f64,
    },
    /// Fig. 16's runs, without a paper value for this configuration.
    Fig16Runs,
}

/// The weak-relaxation cause for the viscoelastic configuration `ve`, with
/// the runs at `point`.
fn weak_relaxation(t: &Table, r: &Reading, ve: &str, point: Point) -> String {
    let mr = r.config(PaperModel::MooneyRivlin);
    let Some((tau, g)) = relaxation(ve) else {
        return format!("`{ve}` is not a viscoelastic configuration: cause not identified");
    };
    let bound = (1.0 - g) * (1.0 - (-PEAK_TIME_S / tau).exp());
    let mut s = format!(
        "relaxation too weak: with g∞ = {g}, τ = {tau} s at most (1 − g∞)(1 − e^(−11 s/τ)) = \
         {:.1} % of the instantaneous stiffness has relaxed by the peak",
        100.0 * bound
    );
    let (f, e, label) = match point {
        Point::Fig14 { .. } => (44.0, 7e6, "44 N, 7e6"),
        Point::Fig16 { .. } | Point::Fig16Runs => (FIG16.1, FIG16.0, "28 N, 4e6"),
    };
    let (v, m) = (t.view(ve, Case::Easy, f, e), t.view(mr, Case::Easy, f, e));
    if v.is_some() || m.is_some() {
        s.push_str(&format!(
            "; runs `{ve}` and `{mr}`, easy, {label}: {} against {}",
            cm(v),
            cm(m)
        ));
        match point {
            Point::Fig16 { paper } => {
                s.push_str(&format!(" (the paper: {paper:.2} against 0.10 cm)"))
            }
            Point::Fig14 { paper } => s.push_str(&format!(
                " (the paper: {paper:.2} cm; it gives no Mooney-Rivlin view there)"
            )),
            Point::Fig16Runs => {}
        }
    }
    s
}

/// The linear-is-stiffer cause.
fn linear_stiffer(t: &Table, r: &Reading) -> String {
    let lin = r.config(PaperModel::Linear);
    let mr = r.config(PaperModel::MooneyRivlin);
    let mut s = format!(
        "this model's linear tongue is stiffer in rotation than its Mooney-Rivlin one, the \
         paper's is softer: runs `{lin}` and `{mr}`, easy, 28 N, 4e6: {} against {} (the \
         paper: 0.97 against 0.10 cm)",
        cm(fig16(t, lin)),
        cm(fig16(t, mr))
    );
    if lin != "svk" && t.has("svk") {
        s.push_str(&format!(
            "; the large-displacement reading `svk` (St Venant–Kirchhoff) gives {}",
            cm(fig16(t, "svk"))
        ));
    }
    s
}

/// The easy/difficult pairs of a study: runs of the same configuration,
/// force and stiffness that both reached the peak.
#[derive(Debug, Clone, PartialEq)]
pub struct EasyDifficultPairs {
    /// How many pairs.
    pub pairs: usize,
    /// How many of them have the same blade angle at the peak (to 1e-9).
    pub same: usize,
    /// The view's easy − difficult offsets, cm, sorted.
    pub offsets: Vec<f64>,
    /// |θ_difficult − θ_easy| / |θ_easy| of the pairs' blade angles at the
    /// peak (pairs with an easy angle above 1e-9°), sorted.
    pub angle_differences: Vec<f64>,
}

/// The easy/difficult pairs of `t`: does the prosthesis change the
/// mechanics, or only the line of sight?
pub fn easy_difficult_pairs(t: &Table) -> EasyDifficultPairs {
    let mut p = EasyDifficultPairs {
        pairs: 0,
        same: 0,
        offsets: vec![],
        angle_differences: vec![],
    };
    for e in t
        .records
        .iter()
        .filter(|r| r.case == "easy" && r.reached_peak())
    {
        let Some(d) = t.get(
            &e.config,
            Case::Difficult,
            e.peak_force_n,
            e.stiffness_dyn_cm2,
        ) else {
            continue;
        };
        if !d.reached_peak() {
            continue;
        }
        p.pairs += 1;
        if let (Some(a), Some(b)) = (e.blade_angle_deg, d.blade_angle_deg) {
            if (a - b).abs() <= 1e-9 * a.abs().max(1.0) {
                p.same += 1;
            }
            if a.abs() > 1e-9 {
                p.angle_differences.push((a - b).abs() / a.abs());
            }
        }
        if let (Some(a), Some(b)) = (e.view_cm, d.view_cm) {
            p.offsets.push(a - b);
        }
    }
    p.offsets.sort_by(f64::total_cmp);
    p.angle_differences.sort_by(f64::total_cmp);
    p
}

/// The no-mechanics cause: how many easy/difficult pairs share the blade
/// angle, and how far the others' angles differ.
fn no_mechanics(t: &Table) -> String {
    let EasyDifficultPairs {
        pairs,
        same,
        angle_differences: d,
        ..
    } = easy_difficult_pairs(t);
    if same == pairs || d.is_empty() {
        return format!(
            "the prosthesis moves the eye point, not the blade: {same} of {pairs} easy/difficult \
             pairs of the study have the same blade angle at the peak, so the difficult view is \
             the easy blade angle seen from the prosthesis tip"
        );
    }
    let median = d[d.len() / 2];
    let largest = d[d.len() - 1];
    let (e, f) = MR_52N_POINT;
    let mr = match (
        t.get("mooney-rivlin", Case::Easy, f, e)
            .and_then(|r| r.blade_angle_deg),
        t.get("mooney-rivlin", Case::Difficult, f, e)
            .and_then(|r| r.blade_angle_deg),
    ) {
        (Some(a), Some(b)) => format!(
            "; runs `mooney-rivlin`, easy and difficult, 52 N, 4e6: blade {a:.3}° against {b:.3}° \
             ({:.2} %)",
            100.0 * (a - b).abs() / a.abs().max(1e-12)
        ),
        _ => String::new(),
    };
    format!(
        "the prosthesis moves the eye point and the blade only a little: {same} of {pairs} \
         easy/difficult pairs of the study have the same blade angle at the peak, the others' \
         angles differ by a median {:.2} % (at most {:.1} %){mr}, so the difficult view is \
         mostly the easy blade angle seen from the prosthesis tip",
        100.0 * median,
        100.0 * largest
    )
}

fn cause(t: &Table, r: &Reading, id: &str) -> String {
    let ve1 = r.config(PaperModel::Ve1);
    let ve11 = r.config(PaperModel::Ve11);
    let ve111 = r.config(PaperModel::Ve111);
    match id {
        "range-linear-easy" | "fig16-linear" => linear_stiffer(t, r),
        "range-ve11-easy" | "range-ve11-difficult" | "both-ve11" | "fig16-ve11" => {
            weak_relaxation(t, r, ve11, Point::Fig16 { paper: 1.85 })
        }
        "fig14-ve11" => weak_relaxation(t, r, ve11, Point::Fig14 { paper: 1.5 }),
        "fig14-ve111" => weak_relaxation(t, r, ve111, Point::Fig14 { paper: 0.79 }),
        "fig16-ve111" => weak_relaxation(t, r, ve111, Point::Fig16 { paper: 1.05 }),
        "ve-common-easy" => format!(
            "{}; so the viscoelastic tongues reach 1.6 cm at stiffnesses close to \
             Mooney-Rivlin's, not at the paper's 5–8e6",
            weak_relaxation(t, r, ve11, Point::Fig16 { paper: 1.85 })
        ),
        "fig16-order" | "fig16-ve111-like-linear" => format!(
            "{}; and {}",
            linear_stiffer(t, r),
            weak_relaxation(t, r, ve111, Point::Fig16 { paper: 1.05 })
        ),
        "ve1-degenerates" => {
            let mut s = format!(
                "{}: with τ = 1 s the tongue is relaxed almost at once and behaves as a \
                 Mooney-Rivlin tongue of g∞ E, which stands",
                weak_relaxation(t, r, ve1, Point::Fig16Runs)
            );
            if ve1 != "visco-1-increments" && t.has("visco-1-increments") {
                s.push_str(&format!(
                    "; with the paper's 2.75-s increments (`visco-1-increments`) the run \
                     {} too ({})",
                    t.status("visco-1-increments", Case::Easy, FIG16.1, FIG16.0)
                        .unwrap_or("is missing"),
                    cm(fig16(t, "visco-1-increments"))
                ));
            }
            s
        }
        "both-mr" | "easy-difficult-offset" | "mr-52n-difficult" | "range-mr-difficult" => {
            no_mechanics(t)
        }
        "force-order" => {
            let s = ORDER_STIFFNESS_DYN;
            let models = [
                (PaperModel::Ve1, "VE 1 s"),
                (PaperModel::Ve11, "VE 11 s"),
                (PaperModel::Ve111, "VE 111 s"),
                (PaperModel::Linear, "linear"),
                (PaperModel::MooneyRivlin, "MR"),
            ];
            let reach: Vec<&str> = models
                .iter()
                .filter(|(m, _)| {
                    t.by_force(r.config(*m), Case::Easy, s)
                        .iter()
                        .any(|(_, v)| v.is_some_and(|v| v >= EASY_VIEW_CM))
                })
                .map(|(_, n)| *n)
                .collect();
            format!(
                "at {:.0}e6 the models that reach 1.6 cm within the grid's forces are {} of \
                 5 ({}); by the paper's own Mooney-Rivlin line a 1.6-cm view needs F/E ≈ {:.1} \
                 N per 1e6 dyn/cm², {:.0} N at {:.0}e6, above its largest curve (52 N), so its \
                 Mooney-Rivlin tongue would not reach 1.6 cm at this stiffness either: the \
                 stiffness of the comparison is this project's reading (Fig. 17 names none)",
                s / 1e6,
                reach.len(),
                if reach.is_empty() {
                    "none".to_string()
                } else {
                    reach.join(", ")
                },
                PAPER_MR_F_PER_E_AT_1P6,
                PAPER_MR_F_PER_E_AT_1P6 * s / 1e6,
                s / 1e6
            )
        }
        "nonlinearity-order" => format!(
            "the materials' curvatures against force differ little at {:.0}e6 (the indices \
             above); the view follows the blade angle through the same sight geometry for \
             every material, and the two material effects that could order them differ from \
             the paper's: {}; {}",
            ORDER_STIFFNESS_DYN / 1e6,
            linear_stiffer(t, r),
            weak_relaxation(t, r, ve11, Point::Fig16 { paper: 1.85 })
        ),
        _ => "cause not identified yet".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduce::runner::{Record, COLLAPSED, CONVERGED};

    fn rec(config: &str, case: Case, f: f64, s: f64, view: f64, angle: f64) -> Record {
        Record {
            config: config.into(),
            case: case.name().into(),
            stiffness_dyn_cm2: s,
            peak_force_n: f,
            view_cm: Some(view),
            blade_angle_deg: Some(angle),
            status: if view > 1.8 { COLLAPSED } else { CONVERGED }.into(),
            reason: String::new(),
            newton_iterations: 1,
            run_time_s: 0.1,
        }
    }

    /// Every differing finding gets a cause; the causes quote the study's
    /// own runs (here Fig. 16's views of a synthetic table) and the bound of
    /// the relaxation from the configuration's τ and g∞.
    #[test]
    fn each_differing_finding_names_a_cause_with_its_runs() {
        let mut v = vec![];
        for (c, view) in [
            ("linear", 0.11),
            ("mooney-rivlin", 0.41),
            ("visco-11", 0.60),
            ("visco-111", 0.43),
            ("visco-1", 1.01),
        ] {
            v.push(rec(c, Case::Easy, 28.0, 4e6, view, 5.0));
            v.push(rec(c, Case::Difficult, 28.0, 4e6, view - 1.2, 5.0));
        }
        let t = Table::new(v);
        let r = Reading::default_reading();
        let f = super::super::analysis::findings(&t, &r);
        let c = causes(&t, &r, &f);
        let n_differ = f.iter().filter(|x| x.verdict == Verdict::Differ).count();
        assert_eq!(c.len(), n_differ);
        let get = |id: &str| c.iter().find(|x| x.0 == id).map(|x| x.1.clone());
        let ve11 = get("fig16-ve11").expect("fig16-ve11 differs (0.60 against 1.85)");
        // (1 - 0.7)(1 - e^-1) = 18.96 %
        assert!(ve11.contains("19.0 %"), "{ve11}");
        assert!(ve11.contains("0.60 cm against 0.41 cm"), "{ve11}");
        let lin = get("fig16-linear").expect("fig16-linear differs (0.11 against 0.97)");
        assert!(lin.contains("0.11 cm against 0.41 cm"), "{lin}");
        let ve1 = get("ve1-degenerates").expect("VE 1 s stands: differs");
        // (1 - 0.7)(1 - e^-11) = 30.0 %
        assert!(ve1.contains("30.0 %"), "{ve1}");
        assert!(c.iter().all(|(_, s)| !s.is_empty()));
    }

    #[test]
    fn no_mechanics_counts_the_pairs_with_the_same_blade_angle() {
        let t = Table::new(vec![
            rec("mooney-rivlin", Case::Easy, 52.0, 4e6, 1.9, 10.0),
            rec("mooney-rivlin", Case::Difficult, 52.0, 4e6, 0.6, 10.0),
            rec("linear", Case::Easy, 52.0, 4e6, 1.5, 9.0),
            rec("linear", Case::Difficult, 52.0, 4e6, 0.2, 9.5),
        ]);
        let s = no_mechanics(&t);
        assert!(s.contains("1 of 2 easy/difficult pairs"), "{s}");
        // the pair that differs: |9.5 - 9| / 9 = 5.6 %; the median of
        // [0, 0.0556] is the larger; the MR pair is quoted by name
        assert!(s.contains("median 5.56 % (at most 5.6 %)"), "{s}");
        assert!(s.contains("blade 10.000° against 10.000° (0.00 %)"), "{s}");
        let all_same = Table::new(vec![
            rec("linear", Case::Easy, 52.0, 4e6, 1.5, 9.0),
            rec("linear", Case::Difficult, 52.0, 4e6, 0.2, 9.0),
        ]);
        let s = no_mechanics(&all_same);
        assert!(
            s.contains("moves the eye point, not the blade: 1 of 1"),
            "{s}"
        );
    }
}
