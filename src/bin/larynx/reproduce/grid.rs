//! The reproduction's grid: the material configurations (as data: one line
//! each), the cases, the stiffnesses and peak forces, and the two designs
//! (`--quick` and the full study).
//!
//! A configuration is a name, a label, the paper's name for the model it
//! reads (so a reading of the same model, e.g. g∞ = 0.3, is compared with
//! the same paper numbers), the load steps, and a function that sets its
//! fields of [`ModelParameters`] (every other field keeps the model's
//! default). A new material (St Venant–Kirchhoff, `MaterialKind`'s fourth
//! variant) or a new viscoelastic parameter (the modulus basis) is one more
//! line of [`CONFIGURATIONS`].

use laryngoscopy::model::loading::{PAPER_PEAK_FORCES_N, PEAK_TIME, VISCO_INCREMENT_TIMES};
use laryngoscopy::model::{MaterialKind, ModelParameters, ModulusBasis};

/// How the load curve is stepped up to the peak (the view is read at the
/// peak, 11 s, so no run goes past it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steps {
    /// 1-s steps, 1 … 11 s (as `larynx simulate` and `larynx study`).
    Seconds,
    /// The paper's viscoelastic increments 2.75, 5.5, 8.25, 11 s
    /// (`larynx simulate --paper-increments`).
    PaperIncrements,
}

impl Steps {
    /// The times of the steps, s, ending at the peak.
    pub fn times(self) -> Vec<f64> {
        match self {
            Steps::Seconds => (1..=PEAK_TIME as usize).map(|k| k as f64).collect(),
            Steps::PaperIncrements => VISCO_INCREMENT_TIMES
                .iter()
                .copied()
                .filter(|&t| t > 0.0)
                .collect(),
        }
    }
}

/// The paper's model a configuration reads (the findings compare each
/// configuration with the paper's numbers of its model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PaperModel {
    /// Linear elastic.
    Linear,
    /// Mooney–Rivlin ("non-linear").
    MooneyRivlin,
    /// Viscoelastic, τ = 1 s.
    Ve1,
    /// Viscoelastic, τ = 11 s.
    Ve11,
    /// Viscoelastic, τ = 111 s.
    Ve111,
    /// A model the paper does not have (no paper numbers).
    None,
}

/// One material configuration of the study.
#[derive(Debug, Clone, Copy)]
pub struct Configuration {
    /// Short name: the CSV's `config` column and `--configs`.
    pub name: &'static str,
    /// Label of the figures and the report.
    pub label: &'static str,
    /// The paper's model it reads.
    pub model: PaperModel,
    /// The reading: `paper` for the default one the findings count, else
    /// what this configuration reads differently (shown in its own table).
    pub reading: &'static str,
    /// Load steps.
    pub steps: Steps,
    /// Sets this configuration's fields of the parameters.
    pub set: fn(&mut ModelParameters),
}

impl Configuration {
    /// The parameters of a run of this configuration.
    pub fn parameters(
        &self,
        base: &ModelParameters,
        case: Case,
        stiffness_dyn: f64,
    ) -> ModelParameters {
        let mut p = base.clone();
        (self.set)(&mut p);
        p.stiffness_pa = stiffness_dyn * DYN_CM2_TO_PA;
        p.prosthesis_thickness_m = case.prosthesis_thickness_m();
        p
    }

    /// Whether this is the paper's default reading of its model.
    pub fn is_default_reading(&self) -> bool {
        self.reading == DEFAULT_READING
    }
}

/// 1 dyn/cm² = 0.1 Pa.
pub const DYN_CM2_TO_PA: f64 = 0.1;

/// The reading the findings count.
pub const DEFAULT_READING: &str = "paper";
/// The reading of the paper's decay factor as a fall *by* 70 % (g∞ = 0.3).
pub const G03_READING: &str = "g∞ = 0.3";
/// The reading with the paper's viscoelastic load increments.
pub const INCREMENTS_READING: &str = "paper increments";

/// The paper's linear read as MARC's large-displacement linear elastic
/// material (St Venant–Kirchhoff, material 4).
pub const SVK_READING: &str = "St Venant-Kirchhoff";
/// The paper's stiffness read as the long-term (relaxed) modulus.
pub const LONG_TERM_READING: &str = "stiffness = long-term modulus";

use MaterialKind::{Linear, MooneyRivlin, StVenantKirchhoff, Viscoelastic};

/// Every configuration of the study, one line each. The first five are the
/// paper's (g∞ = 0.7, the "decay factor of 70 %" read as Hastings' force
/// falling *to* 70 %); the others are readings of the same models.
#[rustfmt::skip]
pub const CONFIGURATIONS: &[Configuration] = &[
    Configuration { name: "linear", label: "linear", model: PaperModel::Linear, reading: DEFAULT_READING, steps: Steps::Seconds, set: |p| p.material = Linear },
    Configuration { name: "mooney-rivlin", label: "Mooney-Rivlin", model: PaperModel::MooneyRivlin, reading: DEFAULT_READING, steps: Steps::Seconds, set: |p| p.material = MooneyRivlin },
    Configuration { name: "visco-1", label: "VE τ=1 s", model: PaperModel::Ve1, reading: DEFAULT_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 1.0; p.long_term_ratio = 0.7 } },
    Configuration { name: "visco-11", label: "VE τ=11 s", model: PaperModel::Ve11, reading: DEFAULT_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 11.0; p.long_term_ratio = 0.7 } },
    Configuration { name: "visco-111", label: "VE τ=111 s", model: PaperModel::Ve111, reading: DEFAULT_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 111.0; p.long_term_ratio = 0.7 } },
    Configuration { name: "visco-1-g0.3", label: "VE τ=1 s, g∞=0.3", model: PaperModel::Ve1, reading: G03_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 1.0; p.long_term_ratio = 0.3 } },
    Configuration { name: "visco-11-g0.3", label: "VE τ=11 s, g∞=0.3", model: PaperModel::Ve11, reading: G03_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 11.0; p.long_term_ratio = 0.3 } },
    Configuration { name: "visco-111-g0.3", label: "VE τ=111 s, g∞=0.3", model: PaperModel::Ve111, reading: G03_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 111.0; p.long_term_ratio = 0.3 } },
    Configuration { name: "svk", label: "St Venant-Kirchhoff", model: PaperModel::Linear, reading: SVK_READING, steps: Steps::Seconds, set: |p| p.material = StVenantKirchhoff },
    Configuration { name: "visco-11-long-term", label: "VE τ=11 s, long-term E", model: PaperModel::Ve11, reading: LONG_TERM_READING, steps: Steps::Seconds, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 11.0; p.long_term_ratio = 0.7; p.modulus_basis = ModulusBasis::LongTerm } },
    Configuration { name: "visco-1-increments", label: "VE τ=1 s, paper increments", model: PaperModel::Ve1, reading: INCREMENTS_READING, steps: Steps::PaperIncrements, set: |p| { p.material = Viscoelastic; p.relaxation_time_s = 1.0; p.long_term_ratio = 0.7 } },
];

/// The configuration named `name`.
pub fn configuration(name: &str) -> Option<&'static Configuration> {
    CONFIGURATIONS.iter().find(|c| c.name == name)
}

/// The configuration named `name`, or an error naming the option `flag`
/// and the configurations there are.
pub fn configuration_for(
    flag: &str,
    name: &str,
) -> laryngoscopy::error::Result<&'static Configuration> {
    configuration(name).ok_or_else(|| {
        laryngoscopy::error::Error::invalid(
            flag,
            name,
            format!(
                "one of {}",
                CONFIGURATIONS
                    .iter()
                    .map(|c| c.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })
}

/// The paper's clinical cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Case {
    /// Normal subject (prosthesis 0).
    Easy,
    /// 1.5 cm prosthesis on the upper incisors.
    Difficult,
}

impl Case {
    /// Both cases.
    pub const ALL: [Case; 2] = [Case::Easy, Case::Difficult];

    /// Prosthesis thickness, m.
    pub fn prosthesis_thickness_m(self) -> f64 {
        match self {
            Case::Easy => 0.0,
            Case::Difficult => 0.015,
        }
    }

    /// `easy` or `difficult` (the CSV's `case` column).
    pub fn name(self) -> &'static str {
        match self {
            Case::Easy => "easy",
            Case::Difficult => "difficult",
        }
    }
}

/// `lo, lo + step, …, hi` (the last within step/1000 of `hi`), in dyn/cm²
/// or N.
pub fn steps(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step + 1e-3).floor() as usize;
    (0..=n).map(|k| lo + step * k as f64).collect()
}

/// One simulation.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    /// Material configuration.
    pub config: &'static Configuration,
    /// Easy or difficult.
    pub case: Case,
    /// Tongue stiffness (Young's modulus), dyn/cm².
    pub stiffness_dyn: f64,
    /// Peak force at 11 s, N.
    pub peak_force_n: f64,
}

impl Run {
    /// A rough relative cost, to start the longest runs first: softer
    /// tongues and larger forces deform more (more Newton iterations and
    /// increment cuts); viscoelastic runs carry history.
    pub fn cost_estimate(&self) -> f64 {
        let visco = if self.config.name.starts_with("visco") {
            1.3
        } else {
            1.0
        };
        let steps = self.config.steps.times().len() as f64;
        visco * steps * (self.peak_force_n / self.stiffness_dyn.max(1.0)).sqrt()
    }
}

/// A block of the design: the cartesian product of its factors.
#[derive(Debug, Clone)]
pub struct Block {
    /// Configurations (names).
    pub configs: Vec<&'static str>,
    /// Cases.
    pub cases: Vec<Case>,
    /// Stiffnesses, dyn/cm².
    pub stiffnesses_dyn: Vec<f64>,
    /// Peak forces, N.
    pub forces_n: Vec<f64>,
}

/// A study design: the union of its blocks (a run in two blocks is run once).
#[derive(Debug, Clone)]
pub struct Design {
    /// `quick`, `full` or `custom`.
    pub name: &'static str,
    /// What it is, in words (for the report).
    pub description: String,
    /// The blocks.
    pub blocks: Vec<Block>,
}

/// The softest stiffness of the grids, dyn/cm². The paper's range starts at
/// 0, which is not a tongue (a zero modulus has no stiffness matrix): the
/// grids start at 1e6.
pub const SOFTEST_DYN: f64 = 1e6;

fn all_names(filter: impl Fn(&Configuration) -> bool) -> Vec<&'static str> {
    CONFIGURATIONS
        .iter()
        .filter(|c| filter(c))
        .map(|c| c.name)
        .collect()
}

impl Design {
    /// The full study: every configuration and both cases; stiffness
    /// 1e6 … 14e6 dyn/cm² in 0.25e6 steps (53 values) at 35 N (Fig. 19's
    /// force) and 52 N (the easy and difficult ranges), and in 1e6 steps (14 values)
    /// at the other peak forces of `PAPER_PEAK_FORCES_N`.
    pub fn full() -> Self {
        let configs = all_names(|_| true);
        let fine = steps(SOFTEST_DYN, 14e6, 0.25e6);
        let coarse = steps(SOFTEST_DYN, 14e6, 1e6);
        let fine_forces = vec![35.0, 52.0];
        let coarse_forces: Vec<f64> = PAPER_PEAK_FORCES_N
            .iter()
            .copied()
            .filter(|f| !fine_forces.contains(f))
            .collect();
        let d = Design {
            name: "full",
            description: String::new(),
            blocks: vec![
                Block {
                    configs: configs.clone(),
                    cases: Case::ALL.to_vec(),
                    stiffnesses_dyn: fine.clone(),
                    forces_n: fine_forces.clone(),
                },
                Block {
                    configs: configs.clone(),
                    cases: Case::ALL.to_vec(),
                    stiffnesses_dyn: coarse.clone(),
                    forces_n: coarse_forces.clone(),
                },
            ],
        };
        let n = d.runs().len();
        Design {
            description: format!(
                "full: {} configurations × 2 cases × (stiffness 1e6–14e6 dyn/cm² in 0.25e6 steps ({} values) \
                 at {} N + in 1e6 steps ({} values) at {} N) = {n} runs",
                configs.len(),
                fine.len(),
                join(&fine_forces),
                coarse.len(),
                join(&coarse_forces),
            ),
            ..d
        }
    }

    /// The quick study (CI, about a minute on 2 cores): the paper's five
    /// models (default reading), both cases, stiffness 2e6 … 10e6 dyn/cm² in
    /// 1e6 steps, peak forces 28, 35, 44 and 52 N; plus Fig. 19's 3e6 at
    /// 35 N is in it.
    pub fn quick() -> Self {
        let configs = all_names(|c| c.is_default_reading());
        let stiff = steps(2e6, 10e6, 1e6);
        let forces = vec![28.0, 35.0, 44.0, 52.0];
        let d = Design {
            name: "quick",
            description: String::new(),
            blocks: vec![Block {
                configs: configs.clone(),
                cases: Case::ALL.to_vec(),
                stiffnesses_dyn: stiff.clone(),
                forces_n: forces.clone(),
            }],
        };
        let n = d.runs().len();
        Design {
            description: format!(
                "quick: {} configurations ({}) × 2 cases × stiffness 2e6–10e6 dyn/cm² in 1e6 steps ({} values) \
                 × {} N = {n} runs",
                configs.len(),
                configs.join(", "),
                stiff.len(),
                join(&forces)
            ),
            ..d
        }
    }

    /// A design of one block given on the command line.
    pub fn custom(block: Block) -> Self {
        let d = Design {
            name: "custom",
            description: String::new(),
            blocks: vec![block],
        };
        let n = d.runs().len();
        let b = &d.blocks[0];
        let description = format!(
            "custom: {} × {} × stiffness {} dyn/cm² × {} N = {n} runs",
            b.configs.join(", "),
            b.cases
                .iter()
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", "),
            b.stiffnesses_dyn
                .iter()
                .map(|s| format!("{s:e}"))
                .collect::<Vec<_>>()
                .join(", "),
            join(&b.forces_n)
        );
        Design { description, ..d }
    }

    /// The runs, each once, in grid order (configuration, case, force,
    /// stiffness). Unknown configuration names are skipped (the command
    /// line checks them first).
    pub fn runs(&self) -> Vec<Run> {
        let mut v: Vec<Run> = vec![];
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
        for b in &self.blocks {
            for name in &b.configs {
                let Some(config) = configuration(name) else {
                    continue;
                };
                for &case in &b.cases {
                    for &f in &b.forces_n {
                        for &s in &b.stiffnesses_dyn {
                            let dup = v.iter().any(|r| {
                                r.config.name == config.name
                                    && r.case == case
                                    && same(r.peak_force_n, f)
                                    && same(r.stiffness_dyn, s)
                            });
                            if !dup {
                                v.push(Run {
                                    config,
                                    case,
                                    stiffness_dyn: s,
                                    peak_force_n: f,
                                });
                            }
                        }
                    }
                }
            }
        }
        v.sort_by(|a, b| {
            let ia = CONFIGURATIONS.iter().position(|c| c.name == a.config.name);
            let ib = CONFIGURATIONS.iter().position(|c| c.name == b.config.name);
            ia.cmp(&ib)
                .then(a.case.cmp(&b.case))
                .then(a.peak_force_n.total_cmp(&b.peak_force_n))
                .then(a.stiffness_dyn.total_cmp(&b.stiffness_dyn))
        });
        v
    }
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduce_grid_sizes_and_names() {
        let full = Design::full().runs();
        assert_eq!(full.len(), CONFIGURATIONS.len() * 2 * (2 * 53 + 6 * 14));
        assert!(full.len() >= 800);
        let quick = Design::quick().runs();
        assert_eq!(quick.len(), 5 * 2 * 9 * 4);
        // names are unique and every configuration reads a paper model or says not
        for (i, a) in CONFIGURATIONS.iter().enumerate() {
            assert!(CONFIGURATIONS[i + 1..].iter().all(|b| b.name != a.name));
        }
        assert_eq!(steps(1e6, 14e6, 0.25e6).len(), 53);
        assert_eq!(Steps::PaperIncrements.times(), vec![2.75, 5.5, 8.25, 11.0]);
        assert_eq!(Steps::Seconds.times().last(), Some(&11.0));
        let p = configuration("visco-11-g0.3").unwrap().parameters(
            &ModelParameters::default(),
            Case::Difficult,
            4e6,
        );
        assert_eq!(p.material, Viscoelastic);
        assert_eq!(p.long_term_ratio, 0.3);
        assert_eq!(p.relaxation_time_s, 11.0);
        assert!((p.stiffness_pa - 4e5).abs() < 1e-6);
        assert_eq!(p.prosthesis_thickness_m, 0.015);
        assert!(p.validate().is_ok());
        // Fig. 19's run is in the quick design
        assert!(quick.iter().any(|r| r.config.name == "mooney-rivlin"
            && r.case == Case::Easy
            && r.peak_force_n == 35.0
            && r.stiffness_dyn == 3e6));
    }
}
