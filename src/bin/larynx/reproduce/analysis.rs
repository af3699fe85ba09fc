//! The analysis of a study's records: the stiffness ranges where the view
//! meets the clinical measurements, and each of the paper's findings with
//! its criterion. Pure functions of a [`Table`] of records, so they are
//! tested on synthetic tables.

use super::grid::{Case, PaperModel, CONFIGURATIONS, DEFAULT_READING};
use super::runner::{Record, COLLAPSED, CONVERGED};

/// The easy case's target view, cm: the paper's measurement 1.4 cm,
/// corrected to 1.6 cm (1.65 cm from the blade measurements).
pub const EASY_VIEW_CM: f64 = 1.6;
/// Half-width of the easy target, cm: 1.6 ± 0.05 cm covers the corrected
/// 1.6 cm and the blade measurements' 1.65 cm (the paper states no tolerance).
pub const EASY_TOL_CM: f64 = 0.05;
/// The difficult case's accepted views, cm (the paper: 0 to −0.5 cm around −0.3).
pub const DIFFICULT_BAND_CM: (f64, f64) = (-0.5, 0.0);
/// The peak force of the easy-case ranges, N: 52 N, the paper's top load
/// curve, the force of its difficult case.
///
/// The paper does not name the curve of its easy ranges (Figs. 8, 10, 12),
/// but its own numbers fix it:
/// * §5 explains the Mooney-Rivlin easy range (4.3–4.7e6 dyn/cm²) by its
///   lower neighbour: "a stiffness value of 4e6 subject to a loading of 52 N
///   achieves a view of 2 cm in the easy case", beyond the cords, so it is
///   out of the range;
/// * its easy ∩ difficult range (4.5–4.7e6) compares one subject at one
///   force, and the difficult case is at 52 N;
/// * at 35 N the paper's Fig. 19 (1.59 cm at 3e6) puts the 35-N
///   Mooney-Rivlin range near 3e6, not 4.3–4.7e6; the line through the
///   paper's three Mooney-Rivlin points, view ≈ −2.12 + 0.317 F/E, gives
///   1.6 cm at 52 N for E = 4.43e6.
///
/// Up to session 8 the ranges were compared at 35 N (Bucx's peak); the table
/// of the easy ranges at every force of the grid keeps that reading visible.
pub const EASY_FORCE_N: f64 = 52.0;
/// The peak force of the difficult case, N ("the top end of Figure 6").
pub const DIFFICULT_FORCE_N: f64 = 52.0;
/// Tolerance for a single view compared with the paper's, cm.
pub const VIEW_TOL_CM: f64 = 0.2;
/// The cords' length, cm.
pub const CORDS_CM: f64 = 1.8;
/// The paper's Mooney-Rivlin point beyond Fig. 19, (stiffness dyn/cm², peak
/// force N): 2.0 cm easy, about 0.5 cm difficult, at 4e6 and 52 N (a
/// calibration input; the causes compare the two cases' blade angles there).
pub const MR_52N_POINT: (f64, f64) = (4e6, 52.0);

/// A closed stiffness (or force) interval.
pub type Interval = (f64, f64);

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0)
}

/// The records of a study, looked up by configuration, case, force and stiffness.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// The records.
    pub records: Vec<Record>,
}

impl Table {
    /// A table of records.
    pub fn new(records: Vec<Record>) -> Self {
        Self { records }
    }

    /// The record of one run.
    pub fn get(&self, config: &str, case: Case, force: f64, stiffness: f64) -> Option<&Record> {
        self.records.iter().find(|r| {
            r.config == config
                && r.case == case.name()
                && same(r.peak_force_n, force)
                && same(r.stiffness_dyn_cm2, stiffness)
        })
    }

    /// The view (cm) of a run that reached the peak.
    pub fn view(&self, config: &str, case: Case, force: f64, stiffness: f64) -> Option<f64> {
        self.get(config, case, force, stiffness)
            .filter(|r| r.reached_peak())
            .and_then(|r| r.view_cm)
    }

    /// The view against stiffness at one force: (stiffness, view or None
    /// for a failed run), by stiffness.
    pub fn by_stiffness(&self, config: &str, case: Case, force: f64) -> Vec<(f64, Option<f64>)> {
        let mut v: Vec<(f64, Option<f64>)> = self
            .records
            .iter()
            .filter(|r| r.config == config && r.case == case.name() && same(r.peak_force_n, force))
            .map(|r| (r.stiffness_dyn_cm2, r.view_cm.filter(|_| r.reached_peak())))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }

    /// The view against force at one stiffness, by force.
    pub fn by_force(&self, config: &str, case: Case, stiffness: f64) -> Vec<(f64, Option<f64>)> {
        let mut v: Vec<(f64, Option<f64>)> = self
            .records
            .iter()
            .filter(|r| {
                r.config == config && r.case == case.name() && same(r.stiffness_dyn_cm2, stiffness)
            })
            .map(|r| (r.peak_force_n, r.view_cm.filter(|_| r.reached_peak())))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }

    /// The peak forces of a configuration's runs in a case.
    pub fn forces(&self, config: &str, case: Case) -> Vec<f64> {
        let mut v: Vec<f64> = vec![];
        for r in &self.records {
            if r.config == config
                && r.case == case.name()
                && !v.iter().any(|&f| same(f, r.peak_force_n))
            {
                v.push(r.peak_force_n);
            }
        }
        v.sort_by(f64::total_cmp);
        v
    }

    /// The stiffnesses of a configuration's runs.
    pub fn stiffnesses(&self, config: &str) -> Vec<f64> {
        let mut v: Vec<f64> = vec![];
        for r in &self.records {
            if r.config == config && !v.iter().any(|&s| same(s, r.stiffness_dyn_cm2)) {
                v.push(r.stiffness_dyn_cm2);
            }
        }
        v.sort_by(f64::total_cmp);
        v
    }

    /// Whether a configuration has any run.
    pub fn has(&self, config: &str) -> bool {
        self.records.iter().any(|r| r.config == config)
    }

    /// The status of a run.
    pub fn status(&self, config: &str, case: Case, force: f64, stiffness: f64) -> Option<&str> {
        self.get(config, case, force, stiffness)
            .map(|r| r.status.as_str())
    }
}

/// The intervals of x where the piecewise-linear interpolant of `points`
/// (x ascending; `None` = no value, which breaks the curve) lies in
/// `[lo, hi]`; crossings are interpolated linearly between grid points;
/// touching intervals are merged; an isolated point in the band is a
/// degenerate interval.
pub fn band_intervals(points: &[(f64, Option<f64>)], lo: f64, hi: f64) -> Vec<Interval> {
    let mut out: Vec<Interval> = vec![];
    let inside = |v: f64| v >= lo && v <= hi;
    for w in points.windows(2) {
        let ((x0, v0), (x1, v1)) = (w[0], w[1]);
        let (Some(v0), Some(v1)) = (v0, v1) else {
            continue;
        };
        if v0 == v1 {
            if inside(v0) {
                out.push((x0, x1));
            }
            continue;
        }
        let ta = (lo - v0) / (v1 - v0);
        let tb = (hi - v0) / (v1 - v0);
        let (t0, t1) = (ta.min(tb).max(0.0), ta.max(tb).min(1.0));
        if t0 <= t1 {
            out.push((x0 + t0 * (x1 - x0), x0 + t1 * (x1 - x0)));
        }
    }
    for &(x, v) in points {
        if let Some(v) = v {
            if inside(v) && !out.iter().any(|&(a, b)| x >= a && x <= b) {
                out.push((x, x));
            }
        }
    }
    merge(out)
}

/// Sorts and merges touching or overlapping intervals.
pub fn merge(mut v: Vec<Interval>) -> Vec<Interval> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Interval> = vec![];
    for (a, b) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 * (1.0 + 1e-12) + 1e-12 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// The intersection of two sets of intervals.
pub fn intersect(a: &[Interval], b: &[Interval]) -> Vec<Interval> {
    let mut out = vec![];
    for &(a0, a1) in a {
        for &(b0, b1) in b {
            let (lo, hi) = (a0.max(b0), a1.min(b1));
            if lo <= hi {
                out.push((lo, hi));
            }
        }
    }
    merge(out)
}

/// Whether two sets of intervals share a point.
pub fn overlaps(a: &[Interval], b: &[Interval]) -> bool {
    !intersect(a, b).is_empty()
}

/// The easy target band, cm.
pub fn easy_band() -> (f64, f64) {
    (EASY_VIEW_CM - EASY_TOL_CM, EASY_VIEW_CM + EASY_TOL_CM)
}

/// Linear interpolation of `points` at `x` (None outside or across a gap).
pub fn interpolate(points: &[(f64, Option<f64>)], x: f64) -> Option<f64> {
    for w in points.windows(2) {
        let ((x0, v0), (x1, v1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            let (v0, v1) = (v0?, v1?);
            if x1 == x0 {
                return Some(v0);
            }
            return Some(v0 + (v1 - v0) * (x - x0) / (x1 - x0));
        }
    }
    points.iter().find(|p| same(p.0, x)).and_then(|p| p.1)
}

/// The stiffness ranges of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranges {
    /// Configuration name.
    pub config: String,
    /// Easy view within 1.6 ± 0.05 cm at each force of the grid: (force, intervals).
    pub easy_by_force: Vec<(f64, Vec<Interval>)>,
    /// Easy intervals at [`EASY_FORCE_N`].
    pub easy: Vec<Interval>,
    /// Difficult view in [−0.5, 0] cm at [`DIFFICULT_FORCE_N`].
    pub difficult: Vec<Interval>,
    /// Their intersection.
    pub both: Vec<Interval>,
}

/// The stiffness ranges of `config` (the module's constants give the bands and forces).
pub fn ranges(t: &Table, config: &str) -> Ranges {
    let (lo, hi) = easy_band();
    let easy_by_force: Vec<(f64, Vec<Interval>)> = t
        .forces(config, Case::Easy)
        .into_iter()
        .map(|f| {
            (
                f,
                band_intervals(&t.by_stiffness(config, Case::Easy, f), lo, hi),
            )
        })
        .collect();
    let easy = band_intervals(&t.by_stiffness(config, Case::Easy, EASY_FORCE_N), lo, hi);
    let difficult = band_intervals(
        &t.by_stiffness(config, Case::Difficult, DIFFICULT_FORCE_N),
        DIFFICULT_BAND_CM.0,
        DIFFICULT_BAND_CM.1,
    );
    let both = intersect(&easy, &difficult);
    Ranges {
        config: config.to_string(),
        easy_by_force,
        easy,
        difficult,
        both,
    }
}

/// Intervals in the paper's notation: `4.3–4.7e6` (dyn/cm², 1e6 units), `none`.
pub fn fmt_intervals(v: &[Interval]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter()
        .map(|&(a, b)| {
            if same(a, b) {
                format!("{:.2}e6", a / 1e6)
            } else {
                format!("{:.2}–{:.2}e6", a / 1e6, b / 1e6)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

// ---------------------------------------------------------------------------
// findings

/// How a finding compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Within the criterion.
    Agree,
    /// Outside it.
    Differ,
    /// A number the model was calibrated to: never counted as agreement.
    Input,
    /// The grid lacks the runs (or a run failed).
    Missing,
}

impl Verdict {
    /// For the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Agree => "agree",
            Verdict::Differ => "**differ**",
            Verdict::Input => "INPUT",
            Verdict::Missing => "n/a (not in this grid)",
        }
    }
}

/// One of the paper's results, compared.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// Short identifier.
    pub id: &'static str,
    /// What the paper says.
    pub what: String,
    /// The paper's value.
    pub paper: String,
    /// This project's value.
    pub ours: String,
    /// The comparison.
    pub verdict: Verdict,
    /// The criterion (and why, when it differs).
    pub criterion: String,
}

/// Which configuration stands for each of the paper's models.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Its name (`paper`, `g∞ = 0.3`, …).
    pub name: String,
    /// (paper model, configuration name).
    pub configs: Vec<(PaperModel, String)>,
}

impl Reading {
    /// The default reading: the configurations whose reading is `paper`,
    /// with the configurations of `reading` in place of the models it reads.
    pub fn with(reading: &str) -> Reading {
        let mut configs: Vec<(PaperModel, String)> = CONFIGURATIONS
            .iter()
            .filter(|c| c.is_default_reading() && c.model != PaperModel::None)
            .map(|c| (c.model, c.name.to_string()))
            .collect();
        for c in CONFIGURATIONS.iter().filter(|c| c.reading == reading) {
            if let Some(slot) = configs.iter_mut().find(|(m, _)| *m == c.model) {
                slot.1 = c.name.to_string();
            }
        }
        Reading {
            name: reading.to_string(),
            configs,
        }
    }

    /// The default reading.
    pub fn default_reading() -> Reading {
        Reading::with(DEFAULT_READING)
    }

    /// The configuration of a model.
    pub fn config(&self, m: PaperModel) -> &str {
        self.configs
            .iter()
            .find(|(k, _)| *k == m)
            .map_or("", |(_, c)| c.as_str())
    }
}

fn cm(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.2} cm"))
}

/// A single view compared with the paper's within [`VIEW_TOL_CM`] (or an input).
#[allow(clippy::too_many_arguments)]
fn view_finding(
    t: &Table,
    id: &'static str,
    what: &str,
    config: &str,
    case: Case,
    force: f64,
    stiffness: f64,
    paper_cm: f64,
    input: bool,
) -> Finding {
    let v = t.view(config, case, force, stiffness);
    let status = t.status(config, case, force, stiffness);
    let ours = match (v, status) {
        (Some(v), Some(s)) if s == COLLAPSED => format!("{v:.2} cm (collapsed)"),
        (Some(v), _) => format!("{v:.2} cm"),
        (None, Some(_)) => "run failed".into(),
        (None, None) => "—".into(),
    };
    let verdict = if input {
        Verdict::Input
    } else {
        match v {
            Some(v) if (v - paper_cm).abs() <= VIEW_TOL_CM => Verdict::Agree,
            Some(_) => Verdict::Differ,
            None if status.is_some() => Verdict::Differ,
            None => Verdict::Missing,
        }
    };
    let criterion = if input {
        "calibration input: not counted".to_string()
    } else {
        format!("within {VIEW_TOL_CM} cm")
    };
    Finding {
        id,
        what: what.to_string(),
        paper: format!("{paper_cm:.2} cm"),
        ours,
        verdict,
        criterion,
    }
}

/// A stiffness range compared with the paper's: agree if they overlap.
fn range_finding(
    id: &'static str,
    what: &str,
    ours: &[Interval],
    paper: Interval,
    have: bool,
) -> Finding {
    let verdict = if !have {
        Verdict::Missing
    } else if overlaps(ours, &[paper]) {
        Verdict::Agree
    } else {
        Verdict::Differ
    };
    Finding {
        id,
        what: what.to_string(),
        paper: fmt_intervals(&[paper]),
        ours: fmt_intervals(ours),
        verdict,
        criterion: "the intervals overlap".into(),
    }
}

/// Whether `values` (None = missing) strictly increase in this order.
pub fn strictly_increasing(values: &[Option<f64>]) -> Option<bool> {
    let v: Option<Vec<f64>> = values.iter().copied().collect();
    let v = v?;
    Some(v.windows(2).all(|w| w[0] < w[1]))
}

/// The non-linearity of a view-against-force curve: the largest distance of
/// a point from the chord between the lowest and the highest force, over
/// the view's change along the chord (0 = straight). Needs three points
/// that reached the peak without collapsing.
pub fn nonlinearity(points: &[(f64, Option<f64>)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points.iter().filter_map(|&(f, v)| Some((f, v?))).collect();
    if p.len() < 3 {
        return None;
    }
    let (a, b) = (p[0], p[p.len() - 1]);
    let span = (b.1 - a.1).abs();
    if span < 1e-12 {
        return None;
    }
    let dev = p[1..p.len() - 1]
        .iter()
        .map(|&(f, v)| (v - (a.1 + (b.1 - a.1) * (f - a.0) / (b.0 - a.0))).abs())
        .fold(0.0, f64::max);
    Some(dev / span)
}

/// The smallest force at which the view reaches `target` (linear between
/// grid forces), None if it never does in the grid's range.
pub fn force_for_view(points: &[(f64, Option<f64>)], target: f64) -> Option<f64> {
    for w in points.windows(2) {
        let ((f0, v0), (f1, v1)) = (w[0], w[1]);
        let (Some(v0), Some(v1)) = (v0, v1) else {
            continue;
        };
        if v0 >= target {
            return Some(f0);
        }
        if v1 >= target {
            return Some(f0 + (f1 - f0) * (target - v0) / (v1 - v0));
        }
    }
    match points.last() {
        Some(&(f, Some(v))) if v >= target && points.len() == 1 => Some(f),
        _ => None,
    }
}

/// The stiffness of the non-linearity and force orderings, dyn/cm² (the
/// paper's Fig. 15; Fig. 17 does not name its stiffness).
pub const ORDER_STIFFNESS_DYN: f64 = 5e6;

/// The views of runs that reached the peak without collapsing, against force.
fn uncollapsed_by_force(
    t: &Table,
    config: &str,
    case: Case,
    stiffness: f64,
) -> Vec<(f64, Option<f64>)> {
    t.by_force(config, case, stiffness)
        .into_iter()
        .map(|(f, v)| {
            let ok = t.status(config, case, f, stiffness) == Some(CONVERGED);
            (f, v.filter(|_| ok))
        })
        .collect()
}

/// Every finding of the paper's results section, in the reading `r`.
pub fn findings(t: &Table, r: &Reading) -> Vec<Finding> {
    use PaperModel::{Linear, MooneyRivlin, Ve1, Ve11, Ve111};
    let lin = r.config(Linear);
    let mr = r.config(MooneyRivlin);
    let ve1 = r.config(Ve1);
    let ve11 = r.config(Ve11);
    let ve111 = r.config(Ve111);
    let mut out = vec![];
    let rl = ranges(t, lin);
    let rm = ranges(t, mr);
    let rv = ranges(t, ve11);
    let has_easy = |c: &str| {
        t.forces(c, Case::Easy)
            .iter()
            .any(|&f| same(f, EASY_FORCE_N))
    };
    let has_diff = |c: &str| {
        t.forces(c, Case::Difficult)
            .iter()
            .any(|&f| same(f, DIFFICULT_FORCE_N))
    };
    let easy_what =
        |m: &str| format!("{m}: easy view 1.6 ± 0.05 cm at {EASY_FORCE_N} N (stiffness, dyn/cm²)");
    let diff_what =
        |m: &str| format!("{m}: difficult view in [−0.5, 0] cm at {DIFFICULT_FORCE_N} N");
    out.push(range_finding(
        "range-linear-easy",
        &easy_what("linear"),
        &rl.easy,
        (6.3e6, 6.7e6),
        has_easy(lin),
    ));
    out.push(range_finding(
        "range-mr-easy",
        &easy_what("Mooney-Rivlin"),
        &rm.easy,
        (4.3e6, 4.7e6),
        has_easy(mr),
    ));
    out.push(range_finding(
        "range-mr-difficult",
        &diff_what("Mooney-Rivlin"),
        &rm.difficult,
        (4.5e6, 5.2e6),
        has_diff(mr),
    ));
    out.push(range_finding(
        "range-ve11-easy",
        &easy_what("VE 11 s"),
        &rv.easy,
        (7.8e6, 8.35e6),
        has_easy(ve11),
    ));
    out.push(range_finding(
        "range-ve11-difficult",
        &diff_what("VE 11 s"),
        &rv.difficult,
        (7.9e6, 9e6),
        has_diff(ve11),
    ));
    out.push(range_finding(
        "both-mr",
        "Mooney-Rivlin: easy ∩ difficult (the paper's best model)",
        &rm.both,
        (4.5e6, 4.7e6),
        has_easy(mr) && has_diff(mr),
    ));
    out.push(range_finding(
        "both-ve11",
        "VE 11 s: easy ∩ difficult (a candidate)",
        &rv.both,
        (7.9e6, 8.35e6),
        has_easy(ve11) && has_diff(ve11),
    ));
    // Linear fails the difficult case.
    {
        let have = has_easy(lin) && has_diff(lin);
        let diff = t.by_stiffness(lin, Case::Difficult, DIFFICULT_FORCE_N);
        let mids: Vec<Option<f64>> = rl
            .easy
            .iter()
            .map(|&(a, b)| interpolate(&diff, 0.5 * (a + b)))
            .collect();
        let predicts_view = !mids.is_empty() && mids.iter().all(|v| v.is_some_and(|v| v > 0.0));
        let ok = !rl.easy.is_empty() && rl.both.is_empty() && predicts_view;
        out.push(Finding {
            id: "linear-fails-difficult",
            what: "linear: its easy-case stiffnesses are no solution of the difficult case (they still predict a view)".into(),
            paper: "easy 6.3–6.7e6, no intersection, view > 0 in the difficult case".into(),
            ours: format!(
                "easy {}, intersection {}, difficult view at the easy range's middle {}",
                fmt_intervals(&rl.easy),
                fmt_intervals(&rl.both),
                if mids.is_empty() {
                    "— (no easy range)".to_string()
                } else {
                    mids.iter().map(|v| cm(*v)).collect::<Vec<_>>().join(", ")
                }
            ),
            verdict: if !have {
                Verdict::Missing
            } else if ok {
                Verdict::Agree
            } else {
                Verdict::Differ
            },
            criterion: "an easy range exists, its intersection with the difficult range is empty, and the difficult view at its middle is > 0".into(),
        });
    }
    // The stiffnesses where all three viscoelastic models reach 1.6 cm.
    {
        let ves = [ve1, ve11, ve111];
        let have = ves.iter().all(|c| t.has(c));
        let (lo, hi) = easy_band();
        let mut common = vec![];
        for k in 1..=14 {
            let s = k as f64 * 1e6;
            let all = ves
                .iter()
                .all(|c| !band_intervals(&t.by_force(c, Case::Easy, s), lo, hi).is_empty());
            if all && ves.iter().all(|c| !t.by_force(c, Case::Easy, s).is_empty()) {
                common.push(k);
            }
        }
        let ok = common == vec![5, 6, 7, 8];
        out.push(Finding {
            id: "ve-common-easy",
            what: "the integer stiffnesses (1e6 units) at which all three viscoelastic models reach 1.6 ± 0.05 cm (easy) at some peak force of the grid".into(),
            paper: "5, 6, 7, 8e6".into(),
            ours: if common.is_empty() {
                "none".into()
            } else {
                format!("{}e6", common.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "))
            },
            verdict: if !have {
                Verdict::Missing
            } else if ok {
                Verdict::Agree
            } else {
                Verdict::Differ
            },
            criterion: "the same set (force interpolated linearly between the grid's forces)".into(),
        });
    }
    // VE 1 s degenerates.
    {
        let st = t.status(ve1, Case::Easy, 28.0, 4e6);
        let v = t.view(ve1, Case::Easy, 28.0, 4e6);
        let degenerate = matches!(st, Some(s) if s != CONVERGED) || v.is_some_and(|v| v > CORDS_CM);
        out.push(Finding {
            id: "ve1-degenerates",
            what: "VE 1 s degenerates the tongue (excluded) at 28 N, 4e6 dyn/cm², easy".into(),
            paper: "collapsed".into(),
            ours: match st {
                Some(s) => format!("{s}, {}", cm(v)),
                None => "—".into(),
            },
            verdict: match st {
                None => Verdict::Missing,
                Some(_) if degenerate => Verdict::Agree,
                Some(_) => Verdict::Differ,
            },
            criterion: format!("the run collapsed (view beyond the {CORDS_CM} cm cords) or failed"),
        });
    }
    // Fig. 14.
    out.push(view_finding(
        t,
        "fig14-ve11",
        "Fig. 14: VE 11 s at 44 N, 7e6, easy",
        ve11,
        Case::Easy,
        44.0,
        7e6,
        1.5,
        false,
    ));
    out.push(view_finding(
        t,
        "fig14-ve111",
        "Fig. 14: VE 111 s at 44 N, 7e6, easy",
        ve111,
        Case::Easy,
        44.0,
        7e6,
        0.79,
        false,
    ));
    {
        let a = t.view(ve11, Case::Easy, 44.0, 7e6);
        let b = t.view(ve111, Case::Easy, 44.0, 7e6);
        out.push(order_finding(
            "fig14-order",
            "Fig. 14: a shorter relaxation time gives a better view (44 N, 7e6)",
            "VE 11 s (1.5) > VE 111 s (0.79)",
            &[("VE 111 s", b), ("VE 11 s", a)],
            t.has(ve11) && t.has(ve111),
        ));
    }
    // Fig. 16.
    out.push(view_finding(
        t,
        "fig16-ve11",
        "Fig. 16: VE 11 s at 28 N, 4e6, easy",
        ve11,
        Case::Easy,
        28.0,
        4e6,
        1.85,
        false,
    ));
    out.push(view_finding(
        t,
        "fig16-ve111",
        "Fig. 16: VE 111 s at 28 N, 4e6, easy",
        ve111,
        Case::Easy,
        28.0,
        4e6,
        1.05,
        false,
    ));
    out.push(view_finding(
        t,
        "fig16-linear",
        "Fig. 16: linear at 28 N, 4e6, easy",
        lin,
        Case::Easy,
        28.0,
        4e6,
        0.97,
        false,
    ));
    out.push(view_finding(
        t,
        "fig16-mr",
        "Fig. 16: Mooney-Rivlin at 28 N, 4e6, easy",
        mr,
        Case::Easy,
        28.0,
        4e6,
        0.10,
        true,
    ));
    {
        let g = |c: &str| t.view(c, Case::Easy, 28.0, 4e6);
        out.push(order_finding(
            "fig16-order",
            "Fig. 16: the order of the views at 28 N, 4e6",
            "MR (0.10) < linear (0.97) < VE 111 s (1.05) < VE 11 s (1.85)",
            &[
                ("MR", g(mr)),
                ("linear", g(lin)),
                ("VE 111 s", g(ve111)),
                ("VE 11 s", g(ve11)),
            ],
            [mr, lin, ve111, ve11].iter().all(|c| t.has(c)),
        ));
        let (a, b) = (g(ve111), g(lin));
        out.push(Finding {
            id: "fig16-ve111-like-linear",
            what: "Fig. 16: VE 111 s and linear give similar views (28 N, 4e6)".into(),
            paper: "1.05 vs 0.97 cm".into(),
            ours: format!("{} vs {}", cm(a), cm(b)),
            verdict: match (a, b) {
                (Some(a), Some(b)) if (a - b).abs() <= VIEW_TOL_CM => Verdict::Agree,
                (Some(_), Some(_)) => Verdict::Differ,
                _ if t.has(ve111) && t.has(lin) => Verdict::Differ,
                _ => Verdict::Missing,
            },
            criterion: format!("they differ by at most {VIEW_TOL_CM} cm"),
        });
    }
    // Fig. 19 and the Mooney-Rivlin views at 52 N, 4e6.
    out.push(view_finding(
        t,
        "fig19-mr",
        "Fig. 19: Mooney-Rivlin at 35 N, 3e6, easy",
        mr,
        Case::Easy,
        35.0,
        3e6,
        1.59,
        true,
    ));
    out.push(view_finding(
        t,
        "mr-52n-easy",
        "Mooney-Rivlin at 52 N, 4e6, easy (beyond the cords: rejected)",
        mr,
        Case::Easy,
        MR_52N_POINT.1,
        MR_52N_POINT.0,
        2.0,
        true,
    ));
    out.push(view_finding(
        t,
        "mr-52n-difficult",
        "Mooney-Rivlin at 52 N, 4e6, difficult (a view: rejected)",
        mr,
        Case::Difficult,
        MR_52N_POINT.1,
        MR_52N_POINT.0,
        0.5,
        false,
    ));
    {
        let e = t.view(mr, Case::Easy, 52.0, 4e6);
        let d = t.view(mr, Case::Difficult, 52.0, 4e6);
        let off = e.zip(d).map(|(e, d)| e - d);
        out.push(Finding {
            id: "easy-difficult-offset",
            what: "the prosthesis's loss of view: easy − difficult, Mooney-Rivlin at 52 N, 4e6"
                .into(),
            paper: "1.50 cm (2.0 − 0.5)".into(),
            ours: cm(off),
            verdict: match off {
                Some(o) if (o - 1.5).abs() <= VIEW_TOL_CM => Verdict::Agree,
                Some(_) => Verdict::Differ,
                None if t.has(mr) => Verdict::Differ,
                None => Verdict::Missing,
            },
            criterion: format!("within {VIEW_TOL_CM} cm"),
        });
    }
    // The order of non-linearity (Fig. 15) and of the force for 1.6 cm (Fig. 17).
    {
        let s = ORDER_STIFFNESS_DYN;
        let nl = |c: &str| nonlinearity(&uncollapsed_by_force(t, c, Case::Easy, s));
        let have = [ve1, ve11, lin, ve111, mr].iter().all(|c| t.has(c));
        let order = [
            ("VE 1 s", ve1),
            ("VE 11 s", ve11),
            ("linear", lin),
            ("VE 111 s", ve111),
            ("MR", mr),
        ];
        let vals: Vec<(&str, Option<f64>)> = order.iter().map(|(n, c)| (*n, nl(c))).collect();
        let mut f = order_finding(
            "nonlinearity-order",
            &format!(
                "Fig. 15: the order of non-linearity of view against force (easy, {:.0}e6)",
                s / 1e6
            ),
            "VE 1 s < VE 11 s < linear < VE 111 s < MR",
            &vals,
            have,
        );
        f.criterion = format!(
            "strictly increasing non-linearity index (largest distance of the view from the chord between the lowest and highest force ÷ the view's change; collapsed runs left out); {}",
            f.criterion
        );
        out.push(f);
        let fv = |c: &str| force_for_view(&t.by_force(c, Case::Easy, s), EASY_VIEW_CM);
        let order = [
            ("VE 1 s", ve1),
            ("VE 11 s", ve11),
            ("VE 111 s", ve111),
            ("linear", lin),
            ("MR", mr),
        ];
        let vals: Vec<(&str, Option<f64>)> = order.iter().map(|(n, c)| (*n, fv(c))).collect();
        let mut f = order_finding(
            "force-order",
            &format!("Fig. 17: the peak force needed for a 1.6 cm view rises in this order (easy, {:.0}e6)", s / 1e6),
            "VE 1 s < VE 11 s < VE 111 s < linear < MR",
            &vals,
            have,
        );
        f.criterion = format!(
            "strictly increasing force, interpolated linearly between the grid's forces; a model that never reaches 1.6 cm counts as no order; {}",
            f.criterion
        );
        out.push(f);
    }
    // Saturation at the cords.
    {
        let cfgs: Vec<&str> = [lin, mr, ve11].into_iter().filter(|c| t.has(c)).collect();
        let fmax = t
            .records
            .iter()
            .filter(|r| cfgs.contains(&r.config.as_str()))
            .map(|r| r.peak_force_n)
            .fold(f64::NAN, f64::max);
        let mut parts = vec![];
        let mut ok = !cfgs.is_empty();
        for c in &cfgs {
            let pts = t.by_stiffness(c, Case::Easy, fmax);
            let collapsed: Vec<f64> = pts
                .iter()
                .filter(|p| t.status(c, Case::Easy, fmax, p.0) == Some(COLLAPSED))
                .map(|p| p.0)
                .collect();
            let standing: Vec<f64> = pts
                .iter()
                .filter(|p| t.status(c, Case::Easy, fmax, p.0) == Some(CONVERGED))
                .map(|p| p.0)
                .collect();
            let lower = collapsed.iter().all(|&a| standing.iter().all(|&b| a < b));
            let this = !collapsed.is_empty() && lower;
            ok &= this;
            parts.push(format!(
                "{c}: {}",
                if collapsed.is_empty() {
                    "no collapse".to_string()
                } else {
                    format!(
                        "collapsed at ≤ {:.2}e6{}",
                        collapsed.iter().fold(0.0f64, |m, &x| m.max(x)) / 1e6,
                        if lower { "" } else { " (not a lower interval)" }
                    )
                }
            ));
        }
        out.push(Finding {
            id: "saturation",
            what: format!("below a stiffness limit the tongue collapses: the view saturates at the cords' length (easy, the grid's largest force {fmax} N; linear, MR, VE 11 s)"),
            paper: "a lower stiffness interval collapses on every curve".into(),
            ours: parts.join("; "),
            verdict: if cfgs.is_empty() {
                Verdict::Missing
            } else if ok {
                Verdict::Agree
            } else {
                Verdict::Differ
            },
            criterion: "for each model some runs collapse (view beyond the cords) and every collapsed stiffness is below every standing one".into(),
        });
    }
    out
}

/// `values` (label, value) should increase strictly in the given order.
/// `have`: the grid has every model's runs (a missing value is then a
/// model that does not reach the quantity, which breaks the order).
fn order_finding(
    id: &'static str,
    what: &str,
    paper: &str,
    values: &[(&str, Option<f64>)],
    have: bool,
) -> Finding {
    let vals: Vec<Option<f64>> = values.iter().map(|v| v.1).collect();
    let inc = strictly_increasing(&vals);
    Finding {
        id,
        what: what.to_string(),
        paper: paper.to_string(),
        ours: values
            .iter()
            .map(|(n, v)| format!("{n} {}", v.map_or("—".into(), |v| format!("{v:.3}"))))
            .collect::<Vec<_>>()
            .join(", "),
        verdict: match inc {
            None if have => Verdict::Differ,
            None => Verdict::Missing,
            Some(true) => Verdict::Agree,
            Some(false) => Verdict::Differ,
        },
        criterion: "the paper's order, strictly (a missing value breaks it)".into(),
    }
}

/// (agree, counted, missing) over the findings that are not inputs.
pub fn count(findings: &[Finding]) -> (usize, usize, usize) {
    let counted: Vec<&Finding> = findings
        .iter()
        .filter(|f| f.verdict != Verdict::Input)
        .collect();
    (
        counted
            .iter()
            .filter(|f| f.verdict == Verdict::Agree)
            .count(),
        counted.len(),
        counted
            .iter()
            .filter(|f| f.verdict == Verdict::Missing)
            .count(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(config: &str, case: Case, f: f64, s: f64, v: Option<f64>) -> Record {
        let status = match v {
            None => "failed",
            Some(v) if v > CORDS_CM => COLLAPSED,
            Some(_) => CONVERGED,
        };
        Record {
            config: config.into(),
            case: case.name().into(),
            stiffness_dyn_cm2: s,
            peak_force_n: f,
            view_cm: v,
            blade_angle_deg: v.map(|_| 10.0),
            status: status.into(),
            reason: String::new(),
            newton_iterations: 1,
            run_time_s: 0.1,
        }
    }

    #[test]
    fn reproduce_band_intervals_interpolate_and_break_at_gaps() {
        // a view falling linearly with stiffness: 2.6 at 3e6, 1.6 at 4e6, 0.6 at 5e6
        let pts = [(3e6, Some(2.6)), (4e6, Some(1.6)), (5e6, Some(0.6))];
        let i = band_intervals(&pts, 1.55, 1.65);
        assert_eq!(i.len(), 1);
        assert!(
            (i[0].0 - 3.95e6).abs() < 1.0 && (i[0].1 - 4.05e6).abs() < 1.0,
            "{i:?}"
        );
        // a failed run in the middle breaks the curve; the isolated point stays
        let pts = [(3e6, Some(2.6)), (4e6, Some(1.6)), (5e6, None)];
        let i = band_intervals(&pts, 1.55, 1.65);
        assert!((i[0].0 - 3.95e6).abs() < 1.0 && (i[0].1 - 4e6).abs() < 1.0);
        let pts = [(3e6, None), (4e6, Some(1.6)), (5e6, None)];
        assert_eq!(band_intervals(&pts, 1.55, 1.65), vec![(4e6, 4e6)]);
        // two crossings: a non-monotone curve gives two intervals
        let pts = [(1e6, Some(1.0)), (2e6, Some(2.0)), (3e6, Some(1.0))];
        let i = band_intervals(&pts, 1.55, 1.65);
        assert_eq!(i.len(), 2);
        // flat inside, and nothing
        assert_eq!(
            band_intervals(&[(1.0, Some(1.6)), (2.0, Some(1.6))], 1.55, 1.65),
            vec![(1.0, 2.0)]
        );
        assert!(band_intervals(&[(1.0, Some(0.0)), (2.0, Some(0.1))], 1.55, 1.65).is_empty());
        assert_eq!(
            intersect(&[(1.0, 3.0)], &[(2.0, 4.0), (5.0, 6.0)]),
            vec![(2.0, 3.0)]
        );
        assert!(!overlaps(&[(1.0, 2.0)], &[(2.5, 3.0)]));
        assert_eq!(merge(vec![(2.0, 3.0), (1.0, 2.0)]), vec![(1.0, 3.0)]);
        assert_eq!(fmt_intervals(&[(4.3e6, 4.7e6)]), "4.30–4.70e6");
        assert_eq!(
            interpolate(&[(1.0, Some(0.0)), (3.0, Some(2.0))], 2.0),
            Some(1.0)
        );
    }

    /// A synthetic table with the paper's numbers: view = a − b·stiffness,
    /// per model and case, giving the paper's ranges.
    fn paper_like() -> Table {
        let mut v = vec![];
        // the easy view crosses 1.6 at s0 (1e6 units) and the difficult one -0.25 at s1
        let models = [
            ("linear", 6.5, 8.0),
            ("mooney-rivlin", 4.5, 4.85),
            ("visco-11", 8.05, 8.45),
        ];
        for (c, s_easy, s_diff) in models {
            for k in 0..=56 {
                let s = 0.25e6 * k as f64 + 1e6;
                let x = s / 1e6;
                v.push(rec(
                    c,
                    Case::Easy,
                    EASY_FORCE_N,
                    s,
                    Some(1.6 - 0.4 * (x - s_easy)),
                ));
                // the linear difficult band lies at 7.4-8.6e6: a view at its easy 6.5e6
                v.push(rec(
                    c,
                    Case::Difficult,
                    52.0,
                    s,
                    Some(-0.25 - 0.4 * (x - s_diff)),
                ));
            }
        }
        Table::new(v)
    }

    #[test]
    fn reproduce_ranges_on_a_synthetic_table() {
        let t = paper_like();
        let r = ranges(&t, "mooney-rivlin");
        assert_eq!(r.easy.len(), 1);
        assert!((r.easy[0].0 - 4.375e6).abs() < 1.0 && (r.easy[0].1 - 4.625e6).abs() < 1.0);
        assert!(
            (r.difficult[0].0 - 4.225e6).abs() < 1.0 && (r.difficult[0].1 - 5.475e6).abs() < 1.0
        );
        assert_eq!(r.both, vec![(4.375e6, 4.625e6)]);
        assert_eq!(r.easy_by_force.len(), 1);
        let f = findings(&t, &Reading::default_reading());
        let get = |id: &str| f.iter().find(|x| x.id == id).unwrap().verdict;
        for id in [
            "range-linear-easy",
            "range-mr-easy",
            "range-mr-difficult",
            "range-ve11-easy",
            "range-ve11-difficult",
            "both-mr",
            "both-ve11",
            "linear-fails-difficult",
        ] {
            assert_eq!(
                get(id),
                Verdict::Agree,
                "{id}: {:?}",
                f.iter().find(|x| x.id == id)
            );
        }
        // the grid has no 28 N or VE 1 s: missing, not agreement
        assert_eq!(get("fig16-ve11"), Verdict::Missing);
        assert_eq!(get("ve1-degenerates"), Verdict::Missing);
        assert_eq!(get("fig19-mr"), Verdict::Input);
        let (agree, counted, missing) = count(&f);
        // the eight range findings, and saturation: the easy runs are at
        // 52 N, the grid's largest force, where the soft end runs collapse
        assert_eq!(
            agree,
            9,
            "{:?}",
            f.iter()
                .filter(|x| x.verdict == Verdict::Agree)
                .map(|x| x.id)
                .collect::<Vec<_>>()
        );
        assert!(counted > agree && missing > 0);
        // move the Mooney-Rivlin easy range away: it differs
        let mut t2 = t.clone();
        for r in t2
            .records
            .iter_mut()
            .filter(|r| r.config == "mooney-rivlin" && r.case == "easy")
        {
            r.view_cm = r.view_cm.map(|v| v - 1.0);
        }
        let f2 = findings(&t2, &Reading::default_reading());
        assert_eq!(
            f2.iter().find(|x| x.id == "range-mr-easy").unwrap().verdict,
            Verdict::Differ
        );
    }

    #[test]
    fn reproduce_orderings_on_synthetic_curves() {
        assert_eq!(
            strictly_increasing(&[Some(1.0), Some(2.0), Some(3.0)]),
            Some(true)
        );
        assert_eq!(strictly_increasing(&[Some(1.0), Some(1.0)]), Some(false));
        assert_eq!(strictly_increasing(&[Some(1.0), None]), None);
        // straight line: 0; a saturating curve: > 0
        let straight = [(20.0, Some(0.0)), (35.0, Some(1.5)), (52.0, Some(3.2))];
        assert!(nonlinearity(&straight).unwrap() < 1e-12);
        let bent = [(20.0, Some(0.0)), (35.0, Some(2.5)), (52.0, Some(3.2))];
        assert!(nonlinearity(&bent).unwrap() > 0.3);
        assert_eq!(nonlinearity(&[(20.0, Some(0.0)), (52.0, Some(1.0))]), None);
        let f = force_for_view(
            &[(28.0, Some(1.0)), (35.0, Some(1.7)), (52.0, Some(2.0))],
            1.6,
        );
        assert!((f.unwrap() - 34.0).abs() < 1e-9);
        assert_eq!(
            force_for_view(&[(28.0, Some(1.0)), (52.0, Some(1.5))], 1.6),
            None
        );

        // A table whose curves at 5e6 follow the paper's orders: for the
        // non-linearity VE1 < VE11 < linear < VE111 < MR, for the force
        // VE1 < VE11 < VE111 < linear < MR.
        let forces = [20.0, 28.0, 35.0, 44.0, 52.0];
        // (config, view at 52 N (force order: higher = less force), bend)
        let shapes = [
            ("visco-1", 1.75, 0.0),
            ("visco-11", 1.75, -0.05),
            ("linear", 1.66, -0.10),
            ("visco-111", 1.75, -0.15),
            ("mooney-rivlin", 1.63, -0.20),
        ];
        let mut v = vec![];
        for (c, top, bend) in shapes {
            for &f in &forces {
                let x: f64 = (f - 20.0) / 32.0;
                // a chord from 0 to `top` plus a bump that vanishes at both ends
                let view = top * x + bend * 4.0 * x * (1.0 - x);
                v.push(rec(c, Case::Easy, f, 5e6, Some(view)));
            }
        }
        let t = Table::new(v);
        let f = findings(&t, &Reading::default_reading());
        let get = |id: &str| f.iter().find(|x| x.id == id).unwrap().clone();
        assert_eq!(
            get("nonlinearity-order").verdict,
            Verdict::Agree,
            "{:?}",
            get("nonlinearity-order")
        );
        assert_eq!(
            get("force-order").verdict,
            Verdict::Agree,
            "{:?}",
            get("force-order")
        );
        // swap two models: the order breaks
        let mut t2 = t.clone();
        for r in t2.records.iter_mut() {
            if r.config == "visco-1" {
                r.config = "mooney-rivlin".into();
            } else if r.config == "mooney-rivlin" {
                r.config = "visco-1".into();
            }
        }
        let f2 = findings(&t2, &Reading::default_reading());
        for id in ["nonlinearity-order", "force-order"] {
            assert_eq!(
                f2.iter().find(|x| x.id == id).unwrap().verdict,
                Verdict::Differ
            );
        }
    }

    #[test]
    fn reproduce_point_findings_and_inputs() {
        let mut v = vec![];
        let at = |c: &str, case, f, s, view| rec(c, case, f, s, Some(view));
        v.push(at("visco-11", Case::Easy, 28.0, 4e6, 1.80));
        v.push(at("visco-111", Case::Easy, 28.0, 4e6, 1.10));
        v.push(at("linear", Case::Easy, 28.0, 4e6, 0.95));
        v.push(at("mooney-rivlin", Case::Easy, 28.0, 4e6, 0.10));
        v.push(at("visco-1", Case::Easy, 28.0, 4e6, 2.3)); // collapsed
        v.push(at("visco-11", Case::Easy, 44.0, 7e6, 1.45));
        v.push(at("visco-111", Case::Easy, 44.0, 7e6, 0.85));
        v.push(at("mooney-rivlin", Case::Easy, 52.0, 4e6, 2.0));
        v.push(at("mooney-rivlin", Case::Difficult, 52.0, 4e6, 0.45));
        v.push(at("mooney-rivlin", Case::Easy, 35.0, 3e6, 0.3));
        let t = Table::new(v);
        let f = findings(&t, &Reading::default_reading());
        let get = |id: &str| f.iter().find(|x| x.id == id).unwrap().verdict;
        for id in [
            "fig16-ve11",
            "fig16-ve111",
            "fig16-linear",
            "fig16-order",
            "fig16-ve111-like-linear",
            "fig14-ve11",
            "fig14-ve111",
            "fig14-order",
            "ve1-degenerates",
            "mr-52n-difficult",
            "easy-difficult-offset",
        ] {
            assert_eq!(get(id), Verdict::Agree, "{id}");
        }
        // inputs are never agreement, whatever the value
        assert_eq!(get("fig19-mr"), Verdict::Input);
        assert_eq!(get("fig16-mr"), Verdict::Input);
        assert_eq!(get("mr-52n-easy"), Verdict::Input);
        let mut t2 = t.clone();
        t2.records[0].view_cm = Some(1.5); // VE11 at 28 N: off by 0.35
        t2.records[4].view_cm = Some(1.2); // VE1 standing
        t2.records[4].status = CONVERGED.into();
        let f2 = findings(&t2, &Reading::default_reading());
        let get2 = |id: &str| f2.iter().find(|x| x.id == id).unwrap().verdict;
        assert_eq!(get2("fig16-ve11"), Verdict::Differ);
        assert_eq!(get2("ve1-degenerates"), Verdict::Differ);
        // a reading swaps the configurations of the models it reads
        let r = Reading::with(super::super::grid::G03_READING);
        assert_eq!(r.config(PaperModel::Ve11), "visco-11-g0.3");
        assert_eq!(r.config(PaperModel::MooneyRivlin), "mooney-rivlin");
    }

    #[test]
    fn reproduce_saturation_criterion() {
        let mut v = vec![];
        for c in ["linear", "mooney-rivlin", "visco-11"] {
            for k in 1..=6 {
                let s = k as f64 * 1e6;
                v.push(rec(c, Case::Easy, 52.0, s, Some(3.0 - 0.5 * k as f64)));
            }
        }
        let t = Table::new(v);
        let f = findings(&t, &Reading::default_reading());
        let sat = f.iter().find(|x| x.id == "saturation").unwrap();
        assert_eq!(sat.verdict, Verdict::Agree, "{sat:?}");
        let mut t2 = t.clone();
        t2.records[5].view_cm = Some(2.0); // linear at 6e6 collapses above standing ones
        t2.records[5].status = COLLAPSED.into();
        let f2 = findings(&t2, &Reading::default_reading());
        assert_eq!(
            f2.iter().find(|x| x.id == "saturation").unwrap().verdict,
            Verdict::Differ
        );
    }
}
