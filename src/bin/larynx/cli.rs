//! The `larynx` command line. Units: SI (Pa, m, N, s) unless a flag says
//! otherwise. Range checks are clap's ([`crate::ranges`]); errors are mapped
//! once to exit codes ([`CliError::exit_code`]).

use crate::error::{csv_err, exit, io_err, CliResult, EXIT_CODES_HELP};
use crate::ranges::{int, real, End::Closed, End::Open};
use clap::{Parser, Subcommand, ValueEnum};
use laryngoscopy::engine::block::{Block, BlockRow, BlockSpec};
use laryngoscopy::engine::element::Formulation;
use laryngoscopy::engine::solver::SolverSettings;
use laryngoscopy::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Finite-element model of the tongue during rigid laryngoscopy.
#[derive(Debug, Parser)]
#[command(name = "larynx", version, about, after_help = EXIT_CODES_HELP)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Pressure that follows the deformed surface or keeps its reference direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LoadKind {
    /// Follower pressure (deformed normal and area).
    Follower,
    /// Dead pressure (reference normal and area).
    Dead,
}

/// Element technology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormulationArg {
    /// Q1/P0 mean dilatation (three-field, default).
    MeanDilatation,
    /// Plain displacement Q1 (locks; for comparison).
    Displacement,
}

/// Nonlinear solver of `larynx block`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BlockSolver {
    /// BFGS updates of a factorisation kept across the load steps, re-formed
    /// when convergence slows (`SolverSettings::quasi_newton`, the bench's
    /// and the laryngoscopy model's solver; default): the same equilibria
    /// to the stopping tolerances, u_z within about 5e-11 relative of full
    /// Newton on the default block.
    QuasiNewton,
    /// Full Newton: a tangent and a factorisation every iteration
    /// (`SolverSettings::default`, the default of `larynx block` before
    /// issue 14).
    Newton,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The "tongue block" benchmark: a 6.5 x 6.0 x 6.0 cm block of 7 x 8 x 5
    /// hex8, bottom fixed, top pressure ramped to 10 kPa; Mooney-Rivlin with
    /// E = 4.5e5 Pa, nu = 0.49 and U(J) = kappa/2 (J-1)^2. Prints CSV
    /// `step,time_s,pressure_pa,uz_top_centre_m` (SI units).
    Block(BlockArgs),
    /// The paper's laryngoscopy: easy or difficult case, one material and
    /// stiffness, the smoothed load curve peaking at 11 s over 17 s. Prints
    /// the frames; writes timeseries.csv, VTU files (ParaView: open
    /// tongue.pvd) and PNG lateral views into --out.
    Simulate(SimulateArgs),
    /// Prints the embedded default patient file (JSON, SI units) to start a
    /// new one from, or a built-in patient by --name.
    Patient {
        /// A built-in patient (plausible-v1, ...); default: the embedded default.
        #[arg(long)]
        name: Option<String>,
    },
    /// Fits the anatomically uncertain patient fields (attachment regions,
    /// ligament stiffness, mandible clearance) to the paper's Mooney-Rivlin
    /// easy-case points, from several starts; writes fits.csv,
    /// calibration.md and patient-calibrated.json into --out.
    Calibrate(CalibrateArgs),
    /// The benchmarks of issue 5, written into BENCHMARKS.md: whole
    /// laryngoscopy runs, doStep latency through the FMU, the 800-run study,
    /// scaling with the refinement, the tongue block against FElupe (from
    /// .venv), floating-point work against the measured GEMM peak.
    Bench(BenchArgs),
    /// The paper's parameter study (5 materials x 8 peak forces x 2 cases x
    /// 10 stiffnesses = 800 runs of 17 s) on all cores; prints a summary and
    /// writes one CSV row per run (the view at 11 s).
    Study(StudyArgs),
    /// Reproduces the paper: its study grid (--quick: a CI subset) on all
    /// cores, the stiffness ranges, the figures and REPRODUCTION.md (every
    /// result of the paper beside this model's, agree/differ and the
    /// criterion) into --out.
    Reproduce(crate::reproduce::ReproduceArgs),
    /// The discrepancy workflow: calibrates a base model to measured trials
    /// (--data: <stem>.csv + <stem>.json, observations.json), locates where
    /// they disagree, names the missing effect from a library (relaxation,
    /// stiffening, incisor offset, friction, ligament) only on strong
    /// evidence, adds it and repeats; writes report.md, summary.json,
    /// start_values.json (FMU start values) and figures into --out and
    /// prints the verdict last. SI units throughout.
    Discover(crate::discover::DiscoverArgs),
    /// Makes measured trials for `larynx discover` from the model with
    /// hidden effects (--set NAME=VALUE, FMU parameters in SI units), a
    /// protocol and seeded Gaussian noise, on a finer mesh and time step.
    Synth(crate::discover::synth::SynthArgs),
    /// Builds the FMI 2.0 Co-Simulation FMU (modelDescription.xml, the
    /// cdylib liblaryngoscopy.so found next to this executable, renamed to
    /// binaries/linux64/Laryngoscopy.so, documentation, resources) and,
    /// next to it, the cross-check files <name>_in.csv, <name>_ref.csv and
    /// <name>_ref.opt.
    Package(PackageArgs),
    /// Draws the summary figures of `scripts/run` from the CSV files of
    /// earlier runs (PNG, drawn in Rust with an embedded font).
    #[command(subcommand)]
    Figures(FiguresCommand),
}

/// Subcommands of `larynx figures`.
#[derive(Debug, Subcommand)]
pub enum FiguresCommand {
    /// The view of the cords against time of `larynx simulate` runs: reads
    /// OUT/RUN/timeseries.csv for each RUN, writes OUT/views.png and prints
    /// each run's best view.
    Views {
        /// The folder that holds the runs' folders.
        out: PathBuf,
        /// The runs (folder names inside OUT).
        #[arg(required = true)]
        runs: Vec<String>,
    },
    /// Lateral views from the frame documents that `larynx simulate` writes
    /// (OUT/frames/frame_NNNN.json): one frame, or several side by side
    /// with --panels; the last argument is the PNG to write.
    Lateral {
        /// Draw the frames side by side (like lateral_sequence.png).
        #[arg(long)]
        panels: bool,
        /// Mirror the sagittal axis so that the patient's anterior is up.
        #[arg(long)]
        anterior_up: bool,
        /// The frame documents, then the PNG to write.
        #[arg(required = true, num_args = 2..)]
        files: Vec<String>,
    },
    /// The tongue block: reads the CSVs of `larynx block` in DIR
    /// (neo_hookean_follower.csv, neo_hookean_dead.csv,
    /// mooney_rivlin_follower.csv, viscoelastic.csv), writes
    /// DIR/tongue_block.png and prints the top-centre displacements.
    Block {
        /// The folder of the block's CSVs.
        dir: PathBuf,
    },
    /// Deformation snapshots in the style of the paper's Figs. 19-21: one
    /// run (default: the Fig. 19 point, Mooney-Rivlin, 35 N, 3e6 dyn/cm²,
    /// easy case) drawn at 2, 7 and 11 s in three views (lateral, down the
    /// throat, in line with the blade), the tongue's faces shaded by the
    /// elements' largest principal Cauchy stress in dyn/cm²; writes
    /// snapshot_lateral.png, snapshot_throat.png and snapshot_inline.png
    /// into --out and prints the states.
    Snapshots(crate::reproduce::snapshots::SnapshotArgs),
}

/// The unit `larynx package` writes (the same shared object serves both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FmuUnit {
    /// The tongue: fmu/Laryngoscopy.fmu (Co-Simulation and Model Exchange).
    Laryngoscopy,
    /// The anaesthetist's hand: fmu/HandForceController.fmu (Co-Simulation).
    HandForceController,
}

impl FmuUnit {
    /// The archive written when `--out` is not given.
    pub fn default_out(self) -> PathBuf {
        PathBuf::from(match self {
            FmuUnit::Laryngoscopy => "fmu/Laryngoscopy.fmu",
            FmuUnit::HandForceController => "fmu/HandForceController.fmu",
        })
    }
}

/// Arguments of `larynx package`.
#[derive(Debug, clap::Args)]
pub struct PackageArgs {
    /// The unit to package.
    #[arg(long, value_enum, default_value_t = FmuUnit::Laryngoscopy)]
    pub unit: FmuUnit,
    /// The FMU to write (default: fmu/Laryngoscopy.fmu, or
    /// fmu/HandForceController.fmu for --unit hand-force-controller).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The cdylib to package (default: liblaryngoscopy.so next to this
    /// executable, as `cargo build --release` leaves it in target/release).
    #[arg(long)]
    pub library: Option<PathBuf>,
}

/// Arguments of `larynx block`.
#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct BlockArgs {
    /// C01/C10 (0 = neo-Hookean).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Open(f64::INFINITY)))]
    pub c01_ratio: f64,
    /// Follower or dead pressure.
    #[arg(long, value_enum, default_value_t = LoadKind::Follower)]
    pub load: LoadKind,
    /// Number of equal load steps (elastic run).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Mesh refinement factor (1 = 7 x 8 x 5).
    #[arg(long, default_value_t = 1, value_parser = int(1..=8))]
    pub refine: usize,
    /// Young's modulus in Pa (instantaneous for --visco).
    #[arg(long, default_value_t = 4.5e5, value_parser = real(Open(0.0), Open(f64::INFINITY)))]
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    #[arg(long, default_value_t = 0.49, value_parser = real(Open(-1.0), Open(0.5)))]
    pub poisson_ratio: f64,
    /// Element technology.
    #[arg(long, value_enum, default_value_t = FormulationArg::MeanDilatation)]
    pub formulation: FormulationArg,
    /// Nonlinear solver.
    #[arg(long, value_enum, default_value_t = BlockSolver::QuasiNewton)]
    pub solver: BlockSolver,
    /// Final top pressure in Pa.
    #[arg(long, default_value_t = 1e4, value_parser = real(Closed(-1e9), Closed(1e9)))]
    pub pressure: f64,
    /// Run in time with the Simo viscoelastic Mooney-Rivlin material.
    #[arg(long)]
    pub visco: bool,
    /// Long-term ratio g_inf of the Prony series (--visco).
    #[arg(long, default_value_t = 0.3)]
    pub long_term_ratio: f64,
    /// Relaxation times in s, comma separated, equal weights (1 - g_inf)/n (--visco).
    #[arg(long, value_delimiter = ',', default_value = "1,11,111")]
    pub relaxation_times: Vec<f64>,
    /// Time at which the pressure reaches its final value, s (--visco).
    #[arg(long, default_value_t = 11.0)]
    pub ramp_time: f64,
    /// End time, s (--visco).
    #[arg(long, default_value_t = 17.0)]
    pub end_time: f64,
    /// Time step, s (--visco).
    #[arg(long, default_value_t = 0.5)]
    pub dt: f64,
    /// Write the CSV to this file instead of standard output (written only on success).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The two clinical cases of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Case {
    /// Normal subject.
    Easy,
    /// The same subject with a 1.5 cm prosthesis on the upper incisors.
    Difficult,
}

/// Tongue material (the paper's configurations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MaterialArg {
    /// Linear elastic, small strain.
    Linear,
    /// Mooney-Rivlin.
    MooneyRivlin,
    /// Mooney-Rivlin + Simo viscoelasticity (--relaxation-time).
    Visco,
    /// St Venant-Kirchhoff (Hooke's law in PK2 stress and Green strain): the paper's
    /// MARC "linear elastic" in a large-displacement analysis.
    #[value(name = "st-venant-kirchhoff", alias = "svk")]
    StVenantKirchhoff,
}

/// The library's material of a `--material` value.
pub fn material_kind(m: MaterialArg) -> laryngoscopy::model::MaterialKind {
    use laryngoscopy::model::MaterialKind;
    match m {
        MaterialArg::Linear => MaterialKind::Linear,
        MaterialArg::MooneyRivlin => MaterialKind::MooneyRivlin,
        MaterialArg::Visco => MaterialKind::Viscoelastic,
        MaterialArg::StVenantKirchhoff => MaterialKind::StVenantKirchhoff,
    }
}

/// What --stiffness is for the viscoelastic model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModulusBasisArg {
    /// The instantaneous modulus (relaxes to g_inf times it).
    Instantaneous,
    /// The long-term modulus (the tongue relaxes to Mooney-Rivlin of this stiffness).
    LongTerm,
}

/// Unit of --stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StiffnessUnit {
    /// dyn/cm², the paper's unit (1 dyn/cm² = 0.1 Pa).
    DynPerCm2,
    /// Pa.
    Pa,
}

/// Arguments of `larynx calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Number of starting points (the prior centres, then a Halton spread over the bounds).
    #[arg(long, default_value_t = 6, value_parser = int(1..=64))]
    pub starts: usize,
    /// Mesh refinement factor of the fitted model.
    #[arg(long, default_value_t = 1, value_parser = int(1..=3))]
    pub refine: usize,
    /// Threads for the runs of one evaluation.
    #[arg(long, default_value_t = 2, value_parser = int(1..=64))]
    pub threads: usize,
    /// The blade's fixed point of rotation: fitted between the paper's two
    /// readings (`between`, the sixth field `blade.pivot_toward_teeth`), or
    /// held at one of them (`hyoid`, `top`; five fields).
    #[arg(long, value_enum, default_value_t = crate::calibrate::PivotReading::Between)]
    pub pivot: crate::calibrate::PivotReading,
    /// Start the first fit from this patient's fitted fields (a file or a
    /// built-in name, e.g. `calibrated` to refit it on a finer mesh)
    /// instead of the prior centres.
    #[arg(long)]
    pub start_from: Option<String>,
    /// The objective: least squares with the priors (the default), or
    /// minimax (the largest |view - target| within the bounds, priors off).
    #[arg(long, value_enum, default_value_t = crate::calibrate::Objective::LeastSquares)]
    pub objective: crate::calibrate::Objective,
    /// Move the pivot this fraction of the way from the hyoid reading's
    /// pivot to the top reading's (straight segment; 0: unchanged; only
    /// with --pivot hyoid). A diagnostic.
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(1.0)))]
    pub pivot_toward_top: f64,
    /// Move the pivot this fraction of the way from the hyoid reading's
    /// pivot to the top reading's along the blade (angle and radius about
    /// its arc centre; 0: unchanged; only with --pivot hyoid). A diagnostic.
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(1.0)))]
    pub pivot_along_blade: f64,
    /// Hold `tongue.attachment_stiffness_n_per_m` at this value during the
    /// fit, N/m per node at refinement 1, in [3e4, 1e6] (default: the base
    /// patient's 1e5 N/m).
    #[arg(long)]
    pub attachment_stiffness: Option<f64>,
    /// Hold `blade.contact_face_points` at this value during the fit: 0
    /// contact at the dorsum's nodes, 1 to 4 at q × q Gauss points on each
    /// dorsum face (default: the base patient's 0).
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..=4))]
    pub contact_face_points: Option<u8>,
    /// Minimax only: also keep Fig. 19's view converged, |view(refine + 1) −
    /// view(refine)| ≤ this, cm, as a fourth residual scaled so that this
    /// change weighs as 0.2 cm (default: off).
    #[arg(long)]
    pub fig19_converged: Option<f64>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `larynx simulate`.
#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct SimulateArgs {
    /// Easy or difficult (1.5 cm prosthesis) case.
    #[arg(long, value_enum, default_value_t = Case::Easy)]
    pub case: Case,
    /// Tongue material.
    #[arg(long, value_enum, default_value_t = MaterialArg::MooneyRivlin)]
    pub material: MaterialArg,
    /// Tongue stiffness (Young's modulus), in --stiffness-unit (default dyn/cm², as the paper):
    /// (0, 1e10] dyn/cm², (0, 1e9] Pa.
    #[arg(long, default_value_t = 3e6, value_parser = real(Open(0.0), Closed(1e10)))]
    pub stiffness: f64,
    /// Unit of --stiffness.
    #[arg(long, value_enum, default_value_t = StiffnessUnit::DynPerCm2)]
    pub stiffness_unit: StiffnessUnit,
    /// Peak blade force at 11 s, N.
    #[arg(long, default_value_t = 35.0, value_parser = real(Open(0.0), Closed(1000.0)))]
    pub peak_force: f64,
    /// Relaxation time of the viscoelastic model, s.
    #[arg(long, default_value_t = 11.0, value_parser = real(Open(0.0), Closed(1e6)))]
    pub relaxation_time: f64,
    /// Long-term ratio g_inf of the viscoelastic model.
    #[arg(long, default_value_t = 0.7, value_parser = real(Closed(0.0), Closed(1.0)))]
    pub long_term_ratio: f64,
    /// What --stiffness is for the viscoelastic model: the instantaneous or the long-term modulus.
    #[arg(long, value_enum, default_value_t = ModulusBasisArg::Instantaneous)]
    pub modulus_basis: ModulusBasisArg,
    /// Poisson's ratio.
    #[arg(long, default_value_t = 0.49, value_parser = real(Open(-1.0), Open(0.5)))]
    pub poisson_ratio: f64,
    /// C01/C10 of the Mooney-Rivlin model.
    #[arg(long, default_value_t = 0.1, value_parser = real(Closed(0.0), Closed(100.0)))]
    pub c01_ratio: f64,
    /// Strain stiffening: Yeoh's C20 (I1bar - 3)^2 added to the material's isochoric energy, Pa
    /// (0: none; Gérard et al. 2005 fit tongue tissue with C20 = 486 Pa).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(1e7)))]
    pub yeoh_c20: f64,
    /// Weight g1 of one Prony term of --relaxation-time on materials linear, mooney-rivlin and
    /// st-venant-kirchhoff, dimensionless (0: no relaxation; not with visco, which has its own).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Open(1.0)))]
    pub relaxation_strength: f64,
    /// Offset of the upper-incisor point along the prosthesis direction, m (added to the
    /// prosthesis thickness of --case; 0: the patient's incisor point).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(-0.01), Closed(0.02)))]
    pub incisor_offset: f64,
    /// Stiffness added to the patient's ligament from the condyles to the dorsum, N/m (0: none).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(1e5)))]
    pub added_ligament_stiffness: f64,
    /// Blade-tongue Coulomb friction coefficient mu, 1 (0 = frictionless; regularised Coulomb law).
    #[arg(long, default_value_t = 0.0, value_parser = real(Closed(0.0), Closed(2.0)))]
    pub friction: f64,
    /// Regularisation velocity eps_v of the friction law, m/s (slips slower than it stick elastically).
    #[arg(long, default_value_t = 1e-4, value_parser = real(Open(0.0), Closed(1.0)))]
    pub friction_velocity: f64,
    /// Patient file (JSON; default: the embedded paper subject). `larynx patient` prints the default.
    #[arg(long)]
    pub patient: Option<PathBuf>,
    /// Load curve CSV `time_s,force_n` instead of the paper's curve (rescaled to --peak-force unless --no-rescale).
    #[arg(long)]
    pub load_curve: Option<PathBuf>,
    /// Use the CSV curve as given (no rescaling to --peak-force).
    #[arg(long)]
    pub no_rescale: bool,
    /// Output interval, s (17 frames at 1 s).
    #[arg(long, default_value_t = 1.0, value_parser = real(Closed(1e-3), Closed(17.0)))]
    pub dt: f64,
    /// Use the paper's viscoelastic increments 0, 2.75, 5.5, 8.25, 11 s up to the peak.
    #[arg(long)]
    pub paper_increments: bool,
    /// Mesh refinement factor.
    #[arg(long, default_value_t = 1, value_parser = int(1..=6))]
    pub refine: usize,
    /// Output directory (created; files in it are replaced only after a successful run).
    #[arg(long)]
    pub out: PathBuf,
    /// Do not draw the PNG figures (they need Python with matplotlib).
    #[arg(long)]
    pub no_figures: bool,
}

/// Arguments of `larynx bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Largest refinement factor (1 → 280, 2 → 2240, 3 → 7560, 4 → 17 920 elements).
    #[arg(long, default_value_t = 4, value_parser = int(1..=6))]
    pub max_refine: usize,
    /// Repetitions of each measurement (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = int(1..=1000))]
    pub repeats: usize,
    /// Repetitions of the Newton iteration at refinement ≥ 3.
    #[arg(long, default_value_t = 2, value_parser = int(1..=100))]
    pub large_repeats: usize,
    /// One-second load steps of the laryngoscopy run at refinement ≥ 3 (17 = whole run).
    #[arg(long, default_value_t = 2, value_parser = int(1..=17))]
    pub large_run_steps: usize,
    /// Timed 1-ms doSteps through the FMU.
    #[arg(long, default_value_t = 2000, value_parser = int(10..=1_000_000))]
    pub haptic_steps: usize,
    /// Runs of the 800-run study actually run, spread over the grid (800 = all; fewer: the wall time is extrapolated).
    #[arg(long, default_value_t = 800, value_parser = int(1..=800))]
    pub study_runs: usize,
    /// Threads of the study (0 = all available cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Leave out the Python reference (table 5; it needs FElupe in <repo>/.venv, installed on first use).
    #[arg(long)]
    pub skip_reference: bool,
    /// The repository checkout whose scripts/reference_block.py,
    /// scripts/requirements-bench.txt and .venv table 5 uses.
    #[arg(long, default_value = ".")]
    pub repo: PathBuf,
    /// Leave out the 800-run study (table 3).
    #[arg(long)]
    pub skip_study: bool,
    /// Measure only these tables (comma separated); the other sections of the file are kept.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Vec<crate::bench::Table>,
    /// A quick check: --max-refine 2 --repeats 3 --haptic-steps 300 --study-runs 20.
    #[arg(long)]
    pub quick: bool,
    /// Patients of tables 1 and 3, comma separated (built-in names or patient
    /// files); the first carries the targets, the others are measured beside
    /// it. Default: calibrated,plausible-v1-faded (today's default and the
    /// one of issue 14's baseline).
    #[arg(long, value_delimiter = ',')]
    pub patients: Vec<String>,
    /// Markdown file to update (the sections between the bench markers are replaced).
    #[arg(long, default_value = "BENCHMARKS.md")]
    pub out: PathBuf,
}

impl BenchArgs {
    /// The benchmark options, and the command line that reproduces them.
    pub fn options(&self) -> crate::bench::BenchOptions {
        use crate::bench::{BenchOptions, Table};
        let d = BenchOptions::default();
        let mut o = BenchOptions {
            out: self.out.clone(),
            max_refine: self.max_refine,
            repeats: self.repeats,
            large_repeats: self.large_repeats,
            large_run_steps: self.large_run_steps,
            haptic_steps: self.haptic_steps,
            study_runs: self.study_runs,
            threads: self.threads,
            repo: self.repo.clone(),
            ..d.clone()
        };
        if !self.patients.is_empty() {
            o.patients = self.patients.clone();
        }
        if self.quick {
            o.max_refine = o.max_refine.min(2);
            o.repeats = o.repeats.min(3);
            o.haptic_steps = o.haptic_steps.min(300);
            o.study_runs = o.study_runs.min(20);
        }
        let mut tables: Vec<Table> = if self.only.is_empty() {
            Table::ALL.to_vec()
        } else {
            self.only.clone()
        };
        if self.skip_reference {
            tables.retain(|t| *t != Table::Reference);
        }
        if self.skip_study {
            tables.retain(|t| *t != Table::Study);
        }
        tables.sort_unstable();
        tables.dedup();
        o.tables = tables;
        let mut cmd = String::from(if cfg!(feature = "metis") {
            "cargo run --release --features metis -- bench"
        } else {
            "cargo run --release -- bench"
        });
        let mut flag = |name: &str, v: usize, dv: usize| {
            if v != dv {
                cmd.push_str(&format!(" --{name} {v}"));
            }
        };
        flag("max-refine", o.max_refine, d.max_refine);
        flag("repeats", o.repeats, d.repeats);
        flag("large-repeats", o.large_repeats, d.large_repeats);
        flag("large-run-steps", o.large_run_steps, d.large_run_steps);
        flag("haptic-steps", o.haptic_steps, d.haptic_steps);
        flag("study-runs", o.study_runs, d.study_runs);
        flag("threads", o.threads, d.threads);
        if o.patients != d.patients {
            cmd.push_str(&format!(" --patients {}", o.patients.join(",")));
        }
        if o.tables.len() < Table::ALL.len() {
            let names: Vec<&str> = o
                .tables
                .iter()
                .map(|t| match t {
                    Table::Runs => "runs",
                    Table::Fmu => "fmu",
                    Table::Study => "study",
                    Table::Scaling => "scaling",
                    Table::Reference => "reference",
                    Table::Flops => "flops",
                    Table::Solver => "solver",
                })
                .collect();
            cmd.push_str(&format!(" --only {}", names.join(",")));
        }
        if o.tables.contains(&Table::Reference) && o.repo != d.repo {
            cmd.push_str(&format!(" --repo {}", o.repo.display()));
        }
        o.command = cmd;
        o
    }
}

/// Arguments of `larynx study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Run only this many runs, spread over the whole grid (every material, force, case and stiffness).
    #[arg(long, value_parser = int(1..))]
    pub runs: Option<usize>,
    /// Shard: run every n-th case of the 800 (1 = all), from --offset.
    #[arg(long, default_value_t = 1, value_parser = int(1..=800))]
    pub stride: usize,
    /// First case of the subset (0 ≤ offset < stride).
    #[arg(long, default_value_t = 0)]
    pub offset: usize,
    /// Hand the runs to the threads in grid order instead of the default
    /// longest first (the guess: peak force over stiffness); the same runs
    /// and results, for measuring the scheduling.
    #[arg(long)]
    pub grid_order: bool,
    /// Worker threads (0 = all available cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Patient file (JSON; default: the embedded paper subject).
    #[arg(long)]
    pub patient: Option<PathBuf>,
    /// Write the CSV here (one row per run: the view at 11 s, iterations, wall time, error).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Validated block specification and the output times. The ranges of the
/// flags are clap's; here remain the checks that depend on `--visco` (the
/// flags of the other mode are ignored, whatever their value).
pub fn block_plan(a: &BlockArgs) -> Result<(BlockSpec, Vec<f64>)> {
    use laryngoscopy::error::check_range;
    let mut spec = BlockSpec {
        refinement: a.refine,
        youngs_modulus: a.youngs_modulus,
        poisson_ratio: a.poisson_ratio,
        c01_ratio: a.c01_ratio,
        pressure: a.pressure,
        follower: a.load == LoadKind::Follower,
        formulation: match a.formulation {
            FormulationArg::MeanDilatation => Formulation::MeanDilatation,
            FormulationArg::Displacement => Formulation::Displacement,
        },
        solver: match a.solver {
            BlockSolver::QuasiNewton => SolverSettings::quasi_newton(),
            BlockSolver::Newton => SolverSettings::default(),
        },
        ..BlockSpec::default()
    };
    let times = if a.visco {
        check_range("--dt", a.dt, 0.0, f64::INFINITY, (true, false))?;
        check_range(
            "--ramp-time",
            a.ramp_time,
            0.0,
            f64::INFINITY,
            (true, false),
        )?;
        check_range("--end-time", a.end_time, 0.0, f64::INFINITY, (true, false))?;
        check_range(
            "--long-term-ratio",
            a.long_term_ratio,
            0.0,
            1.0,
            (false, false),
        )?;
        for &t in &a.relaxation_times {
            check_range("--relaxation-times", t, 0.0, f64::INFINITY, (true, false))?;
        }
        if a.relaxation_times.is_empty() {
            return Err(Error::invalid(
                "--relaxation-times",
                "(none)",
                "one or more times in s",
            ));
        }
        spec.visco = Some((a.long_term_ratio, a.relaxation_times.clone()));
        spec.ramp_time = a.ramp_time;
        let n = (a.end_time / a.dt).round().max(1.0) as usize;
        if n > 1_000_000 {
            return Err(Error::invalid(
                "--dt",
                a.dt,
                "at most 1e6 steps up to --end-time",
            ));
        }
        // Uniform steps, with the end of the ramp inserted so the load curve is followed exactly.
        let mut t: Vec<f64> = (1..=n).map(|k| a.end_time * k as f64 / n as f64).collect();
        if a.ramp_time < a.end_time && !t.iter().any(|&x| (x - a.ramp_time).abs() < 1e-9) {
            t.push(a.ramp_time);
            t.sort_by(f64::total_cmp);
        }
        t
    } else {
        if a.steps == 0 || a.steps > 100_000 {
            return Err(Error::invalid(
                "--steps",
                a.steps,
                "an integer in [1, 100000]",
            ));
        }
        spec.ramp_time = 1.0;
        (1..=a.steps).map(|k| k as f64 / a.steps as f64).collect()
    };
    Ok((spec, times))
}

/// One row of `larynx block`'s CSV (the field names are the columns).
#[derive(Debug, serde::Serialize)]
struct BlockCsvRow {
    step: usize,
    time_s: f64,
    pressure_pa: f64,
    uz_top_centre_m: f64,
}

/// CSV (`step,time_s,pressure_pa,uz_top_centre_m`) of block rows.
pub fn block_csv(rows: &[BlockRow]) -> CliResult<Vec<u8>> {
    csv_bytes(rows.iter().map(|r| BlockCsvRow {
        step: r.step,
        time_s: r.time,
        pressure_pa: r.pressure,
        uz_top_centre_m: r.uz_top_centre,
    }))
}

/// CSV text of serialisable rows: a header from the field names, then one
/// record per row (numbers in the csv crate's shortest round-trip form).
pub fn csv_bytes<T: serde::Serialize>(rows: impl IntoIterator<Item = T>) -> CliResult<Vec<u8>> {
    let here = Path::new("(CSV in memory)");
    let mut w = csv::Writer::from_writer(vec![]);
    for r in rows {
        w.serialize(r).map_err(csv_err(here))?;
    }
    w.into_inner()
        .map_err(|e| io_err(here)(std::io::Error::other(e.to_string())))
}

/// `timeseries.csv` without its last column, `blade_lateral_angle_rad`
/// (the blade's yaw, always 0 there), for a patient without the blade's
/// lateral freedom, so that every earlier run keeps its columns.
fn without_lateral_column(csv: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(csv);
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let keep = line.rsplit_once(',').map_or(line, |(a, _)| a);
        out.push_str(keep);
        out.push('\n');
    }
    out.into_bytes()
}

/// Writes `bytes` to a temporary file next to `path` and renames it, so a
/// failure never leaves a truncated output.
pub fn write_file(path: &Path, bytes: &[u8]) -> CliResult<()> {
    let tmp = path.with_extension("tmp~");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(io_err(path))
}

/// Writes `bytes` to `path`, or to standard output if there is none.
fn write_or_print(path: Option<&Path>, bytes: &[u8]) -> CliResult<()> {
    use std::io::Write;
    match path {
        Some(p) => write_file(p, bytes),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)
                .and_then(|_| out.flush())
                .map_err(io_err(Path::new("standard output")))
        }
    }
}

/// Runs a parsed command.
pub fn run(cli: Cli) -> CliResult<()> {
    match cli.command {
        Command::Block(a) => {
            let (spec, times) = block_plan(&a)?;
            let mut block = Block::new(spec)?;
            let rows = block.run(&times)?;
            write_or_print(a.out.as_deref(), &block_csv(&rows)?)
        }
        Command::Bench(b) => crate::bench::run_with(&b.options()),
        Command::Study(a) => study(&a),
        Command::Reproduce(a) => crate::reproduce::reproduce(&a),
        Command::Discover(a) => crate::discover::run(&a),
        Command::Synth(a) => crate::discover::synth::run(&a),
        Command::Simulate(a) => simulate(&a),
        Command::Package(p) => {
            let out = p.out.clone().unwrap_or_else(|| p.unit.default_out());
            crate::package::package(p.unit, &out, p.library.as_deref())?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Patient { name } => {
            use laryngoscopy::model::anatomy::{Patient, BUILTIN_PATIENTS};
            match name {
                None => println!("{}", Patient::default_json()),
                Some(n) => {
                    let p = Patient::builtin(&n).ok_or_else(|| {
                        Error::invalid(
                            "--name",
                            &n,
                            format!("one of {}", BUILTIN_PATIENTS.join(", ")),
                        )
                    })?;
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&p).expect("serialisable")
                    );
                }
            }
            Ok(())
        }
        Command::Calibrate(a) => {
            crate::calibrate::calibrate(
                &a.out,
                &crate::calibrate::CalibrateSettings {
                    starts: a.starts,
                    refinement: a.refine,
                    threads: a.threads,
                    pivot: a.pivot,
                    start_from: a
                        .start_from
                        .as_deref()
                        .map(|p| {
                            laryngoscopy::model::anatomy::Patient::from_file_or_builtin(
                                std::path::Path::new(p),
                            )
                        })
                        .transpose()?,
                    objective: a.objective,
                    pivot_toward_top: a.pivot_toward_top,
                    pivot_along_blade: a.pivot_along_blade,
                    attachment_stiffness_n_per_m: a.attachment_stiffness,
                    contact_face_points: a.contact_face_points.map(usize::from),
                    fig19_converged_cm: a.fig19_converged,
                },
            )?;
            Ok(())
        }
        Command::Figures(FiguresCommand::Views { out, runs }) => {
            crate::figures::views_cli(&out, &runs)?; // prints the table and the figure's path
            Ok(())
        }
        Command::Figures(FiguresCommand::Lateral {
            panels,
            anterior_up,
            files,
        }) => {
            let mut args: Vec<String> = vec![];
            if panels {
                args.push("--panels".into());
            }
            if anterior_up {
                args.push("--anterior-up".into());
            }
            args.extend(files);
            let png = crate::figures::lateral_cli(&args)?;
            println!("figure: {}", png.display());
            Ok(())
        }
        Command::Figures(FiguresCommand::Snapshots(a)) => {
            crate::reproduce::snapshots::snapshots_command(&a)
        }
        Command::Figures(FiguresCommand::Block { dir }) => {
            crate::figures::block_cli(&dir)?; // prints the displacements and the figure's path
            Ok(())
        }
    }
}

/// Entry point of the binary: parses, runs, prints errors and returns the exit code.
pub fn main_with_args(args: impl IntoIterator<Item = std::ffi::OsString>) -> i32 {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                exit::USAGE
            } else {
                exit::OK
            };
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => exit::OK,
        Err(e) => {
            eprintln!("larynx: error: {e}");
            e.exit_code()
        }
    }
}

/// Model parameters, load curve and output times of `larynx simulate`.
pub fn simulate_plan(
    a: &SimulateArgs,
) -> Result<(
    laryngoscopy::model::anatomy::Patient,
    laryngoscopy::model::ModelParameters,
    laryngoscopy::engine::problem::Curve,
    Vec<f64>,
)> {
    use laryngoscopy::model::ModelParameters;
    // clap checked (0, 1e10]; in Pa the upper end is 1e9.
    let stiffness_pa = match a.stiffness_unit {
        StiffnessUnit::DynPerCm2 => a.stiffness * 0.1,
        StiffnessUnit::Pa => {
            laryngoscopy::error::check_range("--stiffness", a.stiffness, 0.0, 1e9, (true, false))?
        }
    };
    let patient = match &a.patient {
        Some(p) => laryngoscopy::model::anatomy::Patient::from_file_or_builtin(p)?,
        None => laryngoscopy::model::anatomy::Patient::default(),
    };
    let params = ModelParameters {
        material: material_kind(a.material),
        stiffness_pa,
        poisson_ratio: a.poisson_ratio,
        c01_ratio: a.c01_ratio,
        relaxation_time_s: a.relaxation_time,
        long_term_ratio: a.long_term_ratio,
        prosthesis_thickness_m: match a.case {
            Case::Easy => 0.0,
            Case::Difficult => 0.015,
        },
        mesh_refinement: a.refine,
        modulus_basis: match a.modulus_basis {
            ModulusBasisArg::Instantaneous => laryngoscopy::model::ModulusBasis::Instantaneous,
            ModulusBasisArg::LongTerm => laryngoscopy::model::ModulusBasis::LongTerm,
        },
        yeoh_c20_pa: a.yeoh_c20,
        relaxation_strength: a.relaxation_strength,
        incisor_offset_m: a.incisor_offset,
        added_ligament_stiffness_n_per_m: a.added_ligament_stiffness,
        blade_friction_coefficient: a.friction,
        friction_regularisation_velocity: a.friction_velocity,
    };
    params.validate()?;
    let curve = match &a.load_curve {
        None => laryngoscopy::model::loading::paper_curve(a.peak_force, 20)?,
        Some(p) => {
            let c = laryngoscopy::model::loading::from_csv(p)?;
            if a.no_rescale {
                c
            } else {
                laryngoscopy::model::loading::scaled(&c, a.peak_force)?
            }
        }
    };
    let end = curve
        .points
        .last()
        .map_or(laryngoscopy::model::loading::DURATION, |p| {
            p.0.max(laryngoscopy::model::loading::DURATION)
        });
    let mut times: Vec<f64> = vec![];
    if a.paper_increments {
        times.extend(
            laryngoscopy::model::loading::VISCO_INCREMENT_TIMES
                .iter()
                .copied()
                .filter(|&t| t > 0.0),
        );
    }
    let n = (end / a.dt).round() as usize;
    for k in 1..=n {
        let t = end * k as f64 / n as f64;
        if !a.paper_increments || t > laryngoscopy::model::loading::PEAK_TIME + 1e-9 {
            times.push(t);
        }
    }
    Ok((patient, params, curve, times))
}

/// `larynx simulate`: run, print, then write everything (nothing is written
/// if the run fails).
pub fn simulate(a: &SimulateArgs) -> CliResult<()> {
    use laryngoscopy::model::Model;
    let (patient, params, curve, times) = simulate_plan(a)?;
    let title = format!(
        "{} case, {}, {:.3e} dyn/cm2, peak {} N",
        match a.case {
            Case::Easy => "easy",
            Case::Difficult => "difficult",
        },
        match params.material {
            laryngoscopy::model::MaterialKind::Linear => "linear".to_string(),
            laryngoscopy::model::MaterialKind::MooneyRivlin => "Mooney-Rivlin".to_string(),
            laryngoscopy::model::MaterialKind::Viscoelastic =>
                format!("viscoelastic tau = {} s", params.relaxation_time_s),
            laryngoscopy::model::MaterialKind::StVenantKirchhoff =>
                "St Venant-Kirchhoff".to_string(),
        },
        params.stiffness_pa * 10.0,
        a.peak_force
    );
    let mut model = Model::new(patient, params)?;
    let mut frames = vec![model.frame(&title)?];
    println!("{title}");
    println!(
        "{:>6} {:>8} {:>9} {:>10} {:>10} {:>10} {:>9} {:>10} {:>8} {:>5}",
        "t (s)",
        "F (N)",
        "view (cm)",
        "angle (deg)",
        "tip (cm)",
        "u_max (cm)",
        "contact N",
        "vM (kPa)",
        "vol",
        "iter"
    );
    let print = |o: &laryngoscopy::model::Outputs| {
        println!(
            "{:6.2} {:8.3} {:9.3}{} {:10.3} {:10.4} {:10.3} {:9.2} {:10.2} {:8.5} {:5}",
            o.time_s,
            o.blade_force_n,
            o.view_m * 100.0,
            if o.view_beyond_cords { "*" } else { " " },
            o.blade_angle_rad.to_degrees(),
            o.blade_tip_displacement_m * 100.0,
            o.tongue_max_displacement_m * 100.0,
            o.contact_force_n,
            o.max_von_mises_pa / 1e3,
            o.volume_ratio,
            o.newton_iterations
        )
    };
    print(model.outputs());
    for &t in &times {
        model.step(t, curve.eval(t))?;
        print(model.outputs());
        frames.push(model.frame(&title)?);
    }
    let best = frames
        .iter()
        .map(|f| f.outputs)
        .max_by(|x, y| x.view_m.total_cmp(&y.view_m))
        .expect("frames");
    println!(
        "best view {:.3} cm at t = {} s{}",
        best.view_m * 100.0,
        best.time_s,
        if best.view_beyond_cords {
            " (beyond the cords' length: the paper's collapsed tongue)"
        } else {
            ""
        }
    );
    // Write into a staging directory, then move into place.
    let out = &a.out;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let stage = out.join(format!(".staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir_all(stage.join("vtu")).map_err(io_err(&stage))?;
    std::fs::create_dir_all(stage.join("frames")).map_err(io_err(&stage))?;
    let write = || -> CliResult<()> {
        let mut tongue_pvd = vec![];
        let mut blade_pvd = vec![];
        for (k, f) in frames.iter().enumerate() {
            let o = f.outputs;
            let (tv, bv) =
                laryngoscopy::model::write_frame_vtu(&stage.join("vtu"), k, model.elements(), f)?;
            tongue_pvd.push((o.time_s, tv));
            blade_pvd.push((o.time_s, bv));
            let json = stage.join("frames").join(format!("frame_{k:04}.json"));
            std::fs::write(
                &json,
                serde_json::to_string_pretty(&f.lateral).expect("json"),
            )
            .map_err(io_err(&json))?;
        }
        let p = stage.join("timeseries.csv");
        let mut csv = csv_bytes(frames.iter().map(|f| f.outputs))?;
        if !model.patient().blade.lateral_freedom {
            csv = without_lateral_column(&csv);
        }
        std::fs::write(&p, csv).map_err(io_err(&p))?;
        laryngoscopy::engine::vtu::write_pvd(&stage.join("vtu").join("tongue.pvd"), &tongue_pvd)?;
        let (lp, lq) = laryngoscopy::model::larynx_shells(model.patient());
        let cells: Vec<laryngoscopy::engine::vtu::Cell> = lq
            .into_iter()
            .map(laryngoscopy::engine::vtu::Cell::Quad)
            .collect();
        laryngoscopy::engine::vtu::write_unstructured_grid(
            &stage.join("vtu").join("larynx.vtu"),
            &lp,
            &cells,
            &[],
            &[],
        )?;
        laryngoscopy::engine::vtu::write_pvd(&stage.join("vtu").join("blade.pvd"), &blade_pvd)?;
        if !a.no_figures {
            lateral_figures(&stage, &frames)?;
        }
        Ok(())
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_dir_all(&stage);
        return Err(e);
    }
    for name in [
        "timeseries.csv",
        "vtu",
        "frames",
        "lateral.png",
        "lateral_sequence.png",
    ] {
        let src = stage.join(name);
        if !src.exists() {
            continue; // the figures with --no-figures
        }
        let dst = out.join(name);
        if dst.is_dir() {
            std::fs::remove_dir_all(&dst).map_err(io_err(&dst))?;
        }
        std::fs::rename(&src, &dst).map_err(io_err(&dst))?;
    }
    let _ = std::fs::remove_dir_all(&stage);
    println!(
        "wrote {}/timeseries.csv, {}/vtu/tongue.pvd (ParaView), {}/frames/*.json",
        out.display(),
        out.display(),
        out.display()
    );
    if !a.no_figures {
        println!(
            "figures: {}/lateral.png, {}/lateral_sequence.png",
            out.display(),
            out.display()
        );
    }
    Ok(())
}

/// Draws the lateral views into `dir` (Rust, [`crate::figures`]):
/// `lateral.png`, the frame at the peak (11 s), and `lateral_sequence.png`,
/// the frames at 2, 7 and 11 s side by side (the paper's Figs. 19 and 21).
fn lateral_figures(dir: &Path, frames: &[laryngoscopy::model::Frame]) -> CliResult<()> {
    let frame_at = |t: f64| -> usize {
        frames
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (a.1.outputs.time_s - t)
                    .abs()
                    .total_cmp(&(b.1.outputs.time_s - t).abs())
            })
            .map_or(0, |x| x.0)
    };
    let peak = frame_at(laryngoscopy::model::loading::PEAK_TIME);
    crate::figures::lateral_png(&frames[peak].lateral, &dir.join("lateral.png"))?;
    let seq = [frame_at(2.0), frame_at(7.0), peak].map(|k| &frames[k].lateral);
    crate::figures::lateral_sequence_png(&seq, &dir.join("lateral_sequence.png"))?;
    Ok(())
}

/// `larynx study`: the paper's grid (or every n-th run of it) on all cores.
pub fn study(a: &StudyArgs) -> CliResult<()> {
    use crate::study::{every_nth, run_study, StudyGrid, StudySettings};
    // --stride is clap's; the range of --offset depends on it.
    if a.offset >= a.stride {
        return Err(Error::invalid(
            "--offset",
            a.offset,
            format!("an integer in [0, {}]", a.stride - 1),
        )
        .into());
    }
    let mut settings = StudySettings {
        longest_first: !a.grid_order,
        ..StudySettings::default()
    };
    if a.threads > 0 {
        settings.threads = a.threads;
    }
    if let Some(p) = &a.patient {
        settings.patient = laryngoscopy::model::anatomy::Patient::from_file_or_builtin(p)?;
    }
    let mut runs = every_nth(&StudyGrid::paper().runs(), a.stride, a.offset);
    if let Some(n) = a.runs {
        runs = crate::study::spread_subset(&runs, n);
    }
    eprintln!(
        "larynx study: {} runs on {} threads",
        runs.len(),
        settings.threads
    );
    let report = run_study(&runs, &settings)?;
    println!(
        "{} runs, {} failed, wall time {:.2} s on {} threads, median run {:.1} ms, {} Newton iterations",
        report.results.len(),
        report.failures(),
        report.wall_s,
        report.threads,
        report.median_run_s() * 1e3,
        report.newton_iterations()
    );
    let csv = report.csv()?;
    write_or_print(a.out.as_deref(), &csv)?;
    if let Some(p) = &a.out {
        println!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parses(args: &[&str]) -> std::result::Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("larynx").chain(args.iter().copied()))
    }

    /// Every range check of the flags: (subcommand and required flags, flag,
    /// values accepted, values refused), the values at and just past each end.
    #[test]
    fn clap_accepts_and_refuses_the_documented_ranges() {
        let sim: &[&str] = &["simulate", "--out", "x"];
        let block: &[&str] = &["block"];
        let study: &[&str] = &["study"];
        let bench: &[&str] = &["bench"];
        /// (subcommand and required flags, flag, accepted, refused)
        type Case<'a> = (&'a [&'a str], &'a str, &'a [&'a str], &'a [&'a str]);
        let table: &[Case] = &[
            (
                sim,
                "--stiffness",
                &["1e-300", "3e6", "1e10"],
                &["0", "-3e6", "1.000001e10", "inf", "nan", "x"],
            ),
            (
                sim,
                "--peak-force",
                &["1e-9", "35", "1000"],
                &["0", "-1", "1000.001"],
            ),
            (
                sim,
                "--relaxation-time",
                &["1e-9", "1e6"],
                &["0", "1.000001e6"],
            ),
            (
                sim,
                "--long-term-ratio",
                &["0", "1"],
                &["-0.001", "1.000001"],
            ),
            (
                sim,
                "--poisson-ratio",
                &["-0.999", "0.4999"],
                &["-1", "0.5"],
            ),
            (sim, "--c01-ratio", &["0", "100"], &["-0.001", "100.001"]),
            (sim, "--dt", &["0.001", "17"], &["0.000999", "17.001", "0"]),
            (sim, "--refine", &["1", "6"], &["0", "7", "-1", "1.5"]),
            (
                block,
                "--youngs-modulus",
                &["1e-9", "1e300"],
                &["0", "-3", "inf"],
            ),
            (
                block,
                "--poisson-ratio",
                &["-0.999", "0.4999"],
                &["-1", "0.5"],
            ),
            (block, "--c01-ratio", &["0", "1e300"], &["-0.001", "inf"]),
            (
                block,
                "--pressure",
                &["-1e9", "0", "1e9"],
                &["-1.000001e9", "1.000001e9"],
            ),
            (block, "--refine", &["1", "8"], &["0", "9"]),
            (study, "--stride", &["1", "800"], &["0", "801"]),
            (study, "--runs", &["1", "800", "100000"], &["0"]),
            (bench, "--max-refine", &["1", "6"], &["0", "7"]),
            (bench, "--repeats", &["1", "1000"], &["0", "1001"]),
            (bench, "--large-repeats", &["1", "100"], &["0", "101"]),
            (bench, "--large-run-steps", &["1", "17"], &["0", "18"]),
            (
                bench,
                "--haptic-steps",
                &["10", "1000000"],
                &["9", "1000001"],
            ),
            (bench, "--study-runs", &["1", "800"], &["0", "801"]),
        ];
        for (base, flag, good, bad) in table {
            for v in *good {
                let mut args = base.to_vec();
                args.extend([*flag, *v]);
                assert!(parses(&args).is_ok(), "{args:?} must be accepted");
            }
            for v in *bad {
                let mut args = base.to_vec();
                args.extend([*flag, *v]);
                let e = parses(&args).expect_err(&format!("{args:?} must be refused"));
                assert_eq!(e.exit_code(), exit::USAGE, "{args:?}");
                let msg = e.to_string();
                assert!(msg.contains(flag), "{args:?}: {msg}");
                assert!(
                    msg.contains("allowed: a finite number in")
                        || msg.contains("is not in")
                        || msg.contains("invalid digit"),
                    "{args:?}: the message states the range: {msg}"
                );
            }
        }
    }

    fn block_args(args: &[&str]) -> BlockArgs {
        match parses(&[&["block"], args].concat()).unwrap().command {
            Command::Block(a) => a,
            _ => unreachable!(),
        }
    }

    fn simulate_args(args: &[&str]) -> SimulateArgs {
        match parses(&[&["simulate", "--out", "x"], args].concat())
            .unwrap()
            .command
        {
            Command::Simulate(a) => a,
            _ => unreachable!(),
        }
    }

    /// The checks that depend on another flag stay after parsing, as before:
    /// the visco flags only with --visco, --steps only without, the Pa range
    /// of --stiffness.
    #[test]
    fn checks_that_depend_on_another_flag_are_kept() {
        assert!(block_plan(&block_args(&["--dt", "0", "--steps", "3"])).is_ok());
        assert!(block_plan(&block_args(&["--visco", "--dt", "0"])).is_err());
        assert!(block_plan(&block_args(&["--visco", "--steps", "0"])).is_ok());
        assert!(block_plan(&block_args(&["--steps", "0"])).is_err());
        assert!(block_plan(&block_args(&["--steps", "100000"])).is_ok());
        assert!(block_plan(&block_args(&["--steps", "100001"])).is_err());
        assert!(block_plan(&block_args(&["--long-term-ratio", "2"])).is_ok());
        assert!(block_plan(&block_args(&["--visco", "--long-term-ratio", "1.01"])).is_err());
        assert!(block_plan(&block_args(&["--visco", "--relaxation-times", "1,-1"])).is_err());
        assert!(block_plan(&block_args(&["--visco", "--end-time", "0"])).is_err());
        assert!(block_plan(&block_args(&["--visco", "--ramp-time", "0"])).is_err());
        let pa = |v: &str| {
            simulate_plan(&simulate_args(&[
                "--stiffness-unit",
                "pa",
                "--stiffness",
                v,
            ]))
        };
        assert!(pa("1e9").is_ok());
        assert!(pa("1.000001e9").is_err());
        let dyn_cm2 = simulate_plan(&simulate_args(&["--stiffness", "1e10"])).unwrap();
        assert_eq!(dyn_cm2.1.stiffness_pa, 1e9);
    }

    #[test]
    fn the_outputs_field_data_is_named_as_the_csv_columns() {
        let o = laryngoscopy::model::Outputs {
            time_s: 11.0,
            view_beyond_cords: true,
            newton_iterations: 7,
            ..Default::default()
        };
        let csv = String::from_utf8(csv_bytes([o]).unwrap()).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let names: Vec<&str> = o.values().iter().map(|(n, _)| *n).collect();
        assert_eq!(names, header);
        // without the lateral freedom the last column, the yaw, is dropped
        assert_eq!(names.last(), Some(&"blade_lateral_angle_rad"));
        let plain = String::from_utf8(without_lateral_column(csv.as_bytes())).unwrap();
        let short: Vec<&str> = plain.lines().next().unwrap().split(',').collect();
        assert_eq!(short[..], names[..names.len() - 1]);
        assert_eq!(plain.lines().count(), csv.lines().count());
    }
}
