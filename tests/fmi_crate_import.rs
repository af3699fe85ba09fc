//! The Rust `fmi` crate (fmi-rs, FMI 2.0 importer) as the master: it parses
//! `modelDescription/modelDescription.xml` with its strict schema types,
//! imports the packaged `fmu/Laryngoscopy.fmu`, instantiates the
//! Co-Simulation slave and runs the paper's easy case in 1-s communication
//! steps from 0 to 17 s; the outputs must equal an in-process run of the
//! library (`laryngoscopy::model::Model`). The easy case is run twice: with
//! the start values (nothing set: the built-in 35 N load curve) and driven
//! by the input `blade_force`, which needs `use_builtin_load_curve = false`.
//!
//! The FMU is `fmu/Laryngoscopy.fmu` (`bash scripts/build-fmu`, which
//! `scripts/test` runs before `cargo test`), or `$LARYNX_FMU` if set. When it
//! is missing, or stale (its shared library is not byte for byte the cdylib
//! `target/release/liblaryngoscopy.so` that `cargo test --release` has just
//! built: the build is deterministic), the test packages it there itself with
//! [`laryngoscopy::package::package`]; when that cannot be done it fails
//! saying so. It never skips.
//!
//! Tolerance: the FMU's shared library is built from the same code by the
//! same compiler as the in-process library, so the results are expected to
//! be bit-identical; reals must agree to a relative [`REL_TOL`] = 1e-12
//! (and exactly at zero), integers and Booleans exactly.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::{
    Causality as SchemaCausality, Fmi2ModelDescription, ScalarVariable, ScalarVariableElement,
};
use fmi::traits::FmiImport;
use laryngoscopy::fmi2::instance::Scalar;
use laryngoscopy::fmi2::model_description::{
    CAPABILITIES, DEFAULT_EXPERIMENT, GUID, LOG_CATEGORIES, MODEL_IDENTIFIER, UNITS,
};
use laryngoscopy::fmi2::variables::{
    BaseType, Causality, Initial, Value, Variable, VariableId, VariableType, VARIABLES,
};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{Model, ModelParameters, Outputs};
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Mutex;

/// Relative tolerance of FMU versus in-process reals (see the module docs).
const REL_TOL: f64 = 1e-12;

/// Peak of the easy case's load, N (the paper's Fig. 19).
const PEAK_N: f64 = 35.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Serialises the (re)packaging of the FMU between the tests of this file.
static PACKAGING: Mutex<()> = Mutex::new(());

/// The FMU under test: `$LARYNX_FMU`, else `fmu/Laryngoscopy.fmu`. It is
/// (re)packaged first when it is missing or when its shared library is not
/// byte for byte the cdylib of this build (a stale FMU); `scripts/test` builds
/// it just before `cargo test`, so there it is used as it is.
fn fmu_path() -> PathBuf {
    let path = std::env::var_os("LARYNX_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("fmu").join("Laryngoscopy.fmu"));
    let _guard = PACKAGING.lock().unwrap_or_else(|e| e.into_inner());
    let library = locate_library();
    let why = if !path.is_file() {
        Some("is missing")
    } else {
        match &library {
            Ok(lib) => {
                let built = std::fs::read(lib)
                    .unwrap_or_else(|e| panic!("cannot read {}: {e}", lib.display()));
                (packaged_library(&path) != built)
                    .then_some("holds another library than this build's cdylib")
            }
            // No cdylib to compare with: the GUID check of `import` remains.
            Err(_) => None,
        }
    };
    if let Some(why) = why {
        if let Err(e) = &library {
            panic!(
                "{} {why} and cannot be packaged ({e}); run `bash scripts/build-fmu` \
                 (cargo build --release, then larynx package) first",
                path.display()
            );
        }
        eprintln!("{} {why}: packaging it from this build", path.display());
        package_atomically(&path);
    }
    path
}

/// The cdylib of this build, next to the `larynx` executable (as
/// `larynx package` finds it).
fn locate_library() -> Result<PathBuf, String> {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_larynx"));
    let lib = exe.with_file_name("liblaryngoscopy.so");
    if lib.is_file() {
        Ok(lib)
    } else {
        Err(format!("{} not found", lib.display()))
    }
}

/// `binaries/linux64/Laryngoscopy.so` of the FMU at `path`.
fn packaged_library(path: &std::path::Path) -> Vec<u8> {
    use std::io::Read;
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut zip = zip::ZipArchive::new(file)
        .unwrap_or_else(|e| panic!("{} is not a zip archive: {e}", path.display()));
    let mut so = Vec::new();
    if let Ok(mut entry) = zip.by_name(&format!("binaries/linux64/{MODEL_IDENTIFIER}.so")) {
        entry
            .read_to_end(&mut so)
            .expect("read the packaged library");
    }
    so
}

/// Packages the FMU and its cross-check files in a staging folder, then
/// renames them into place (an importer reading the old FMU meanwhile never
/// sees a half-written archive).
fn package_atomically(path: &std::path::Path) {
    let staging = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("fmi_crate_import-{}", std::process::id()));
    std::fs::create_dir_all(&staging).expect("staging folder");
    let name = path.file_name().expect("the FMU path names a file");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_larynx"))
        .arg("package")
        .arg("--out")
        .arg(staging.join(name))
        .output()
        .expect("larynx package runs");
    assert!(
        out.status.success(),
        "packaging {} failed: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir).expect("the FMU's folder");
    for entry in std::fs::read_dir(&staging).expect("staging folder") {
        let from = entry.expect("entry").path();
        let to = dir.join(from.file_name().expect("file name"));
        if std::fs::rename(&from, &to).is_err() {
            // Another file system: copy (not atomic), then drop the staged file.
            std::fs::copy(&from, &to).unwrap_or_else(|e| {
                panic!("cannot copy {} to {}: {e}", from.display(), to.display())
            });
            let _ = std::fs::remove_file(&from);
        }
    }
    let _ = std::fs::remove_dir(&staging);
}

fn import() -> Fmi2Import {
    let path = fmu_path();
    let imp: Fmi2Import = fmi::import::from_path(&path)
        .unwrap_or_else(|e| panic!("the fmi crate cannot import {}: {e}", path.display()));
    assert_eq!(
        imp.model_description().guid,
        GUID,
        "{} is stale (its GUID is not the library's): rebuild it with `bash scripts/build-fmu`",
        path.display()
    );
    imp
}

// ---------------------------------------------------------------------------
// modelDescription.xml through the fmi crate's schema types

fn checked_in_model_description() -> Fmi2ModelDescription {
    let path = root().join("modelDescription").join("modelDescription.xml");
    let xml = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    Fmi2ModelDescription::from_str(&xml)
        .unwrap_or_else(|e| panic!("the fmi crate's schema rejects {}: {e}", path.display()))
}

fn schema_causality(c: Causality) -> SchemaCausality {
    match c {
        Causality::Parameter => SchemaCausality::Parameter,
        Causality::CalculatedParameter => SchemaCausality::CalculatedParameter,
        Causality::Input => SchemaCausality::Input,
        Causality::Output => SchemaCausality::Output,
        Causality::Local => SchemaCausality::Local,
        Causality::Independent => SchemaCausality::Independent,
    }
}

/// One ScalarVariable parsed by the fmi crate against its row of the table.
fn check_variable(sv: &ScalarVariable, v: &Variable) {
    let name = v.name;
    assert_eq!(sv.name, v.name);
    assert_eq!(sv.value_reference, v.value_reference(), "{name}");
    assert_eq!(sv.description.as_deref(), Some(v.description), "{name}");
    assert_eq!(sv.causality, schema_causality(v.causality), "{name}");
    assert_eq!(
        sv.variability.map(|x| x.to_string()).as_deref(),
        Some(v.variability.as_str()),
        "{name}: variability"
    );
    assert_eq!(
        sv.initial.as_ref().map(|x| x.to_string()),
        v.initial.map(|x| x.as_str().to_string()),
        "{name}: initial"
    );
    match (&sv.elem, v.kind, v.start) {
        (ScalarVariableElement::Real(r), VariableType::Real, start) => {
            let want = start.map(|s| match s {
                Value::Real(x) => x,
                other => panic!("{name}: a Real with start {other:?}"),
            });
            assert_eq!(r.start, want, "{name}: start");
            assert_eq!(r.declared_type, None, "{name}");
        }
        (ScalarVariableElement::Integer(i), VariableType::Integer, start) => {
            let want = start.map(|s| match s {
                Value::Integer(x) => x,
                other => panic!("{name}: an Integer with start {other:?}"),
            });
            assert_eq!(i.start, want, "{name}: start");
        }
        (ScalarVariableElement::Boolean(b), VariableType::Boolean, start) => {
            let want = start.map(|s| match s {
                Value::Boolean(x) => x,
                other => panic!("{name}: a Boolean with start {other:?}"),
            });
            assert_eq!(b.start, want, "{name}: start");
        }
        (ScalarVariableElement::String, VariableType::String, _)
        | (ScalarVariableElement::Enumeration, VariableType::Enumeration { .. }, _) => {}
        (elem, kind, _) => panic!("{name}: the XML has {elem:?}, the table {kind:?}"),
    }
}

#[test]
fn model_description_parses_with_the_fmi_crate_and_matches_the_variable_table() {
    let md = checked_in_model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.guid, GUID, "GUID of the checked-in XML");
    assert_eq!(md.model_name, MODEL_IDENTIFIER);

    // Co-Simulation and its capability flags, as declared by the crate.
    let cs = md.co_simulation.as_ref().expect("a <CoSimulation> element");
    assert_eq!(cs.model_identifier, MODEL_IDENTIFIER);
    let c = CAPABILITIES;
    assert_eq!(cs.needs_execution_tool, Some(c.needs_execution_tool));
    assert_eq!(
        cs.can_handle_variable_communication_step_size,
        Some(c.can_handle_variable_communication_step_size)
    );
    assert_eq!(
        cs.can_be_instantiated_only_once_per_process,
        Some(c.can_be_instantiated_only_once_per_process)
    );
    assert_eq!(
        cs.can_not_use_memory_management_functions,
        Some(c.can_not_use_memory_management_functions)
    );
    assert_eq!(
        cs.can_get_and_set_fmu_state,
        Some(c.can_get_and_set_fmu_state)
    );
    assert_eq!(cs.can_serialize_fmu_state, Some(c.can_serialize_fmu_state));
    assert_eq!(
        cs.provides_directional_derivative,
        Some(c.provides_directional_derivative)
    );
    if let Some(me) = &md.model_exchange {
        assert_eq!(me.model_identifier, MODEL_IDENTIFIER);
    }

    // Variables: same order, names, value references, types, causality,
    // variability, initial and start values as laryngoscopy::fmi2::variables.
    let vars = &md.model_variables.variables;
    assert_eq!(
        vars.iter().map(|v| v.name.as_str()).collect::<Vec<_>>(),
        VARIABLES.iter().map(|v| v.name).collect::<Vec<_>>(),
        "<ModelVariables> against VARIABLES"
    );
    for (sv, v) in vars.iter().zip(VARIABLES.iter()) {
        check_variable(sv, v);
        let found = md
            .model_variable_by_name(v.name)
            .unwrap_or_else(|e| panic!("look-up of {} by name: {e}", v.name));
        assert_eq!(found.value_reference, v.value_reference(), "{}", v.name);
    }
    let vrs: BTreeSet<u32> = vars.iter().map(|v| v.value_reference).collect();
    assert_eq!(vrs.len(), vars.len(), "value references are unique");

    // <ModelStructure>: every output in <Outputs>, by 1-based index.
    let indices = |u: &[fmi::fmi2::schema::Fmi2VariableDependency]| -> Vec<u32> {
        u.iter().map(|d| d.index).collect()
    };
    let output_indices: Vec<u32> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.index() as u32)
        .collect();
    assert_eq!(
        indices(&md.model_structure.outputs.unknowns),
        output_indices
    );
    // Every <Derivatives> entry names a Real with a derivative attribute.
    let derivative_indices = indices(&md.model_structure.derivatives.unknowns);
    for &i in &derivative_indices {
        match &vars[i as usize - 1].elem {
            ScalarVariableElement::Real(r) => assert!(r.derivative.is_some(), "index {i}"),
            e => panic!("derivative index {i} is {e:?}"),
        }
    }
    // <InitialUnknowns> (FMI 2.0, 2.2.8): the outputs and the state
    // derivatives with initial approx or calculated, the calculated
    // parameters, and (Model Exchange) the states with initial approx or
    // calculated.
    let states: BTreeSet<u32> = vars
        .iter()
        .filter_map(|v| match &v.elem {
            ScalarVariableElement::Real(r) => r.derivative,
            _ => None,
        })
        .collect();
    let required: BTreeSet<u32> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(k, v)| {
            let i = *k as u32 + 1;
            let not_exact = v.initial.is_some_and(|x| x != Initial::Exact);
            let state_or_derivative = states.contains(&i) || derivative_indices.contains(&i);
            v.causality == Causality::CalculatedParameter
                || (not_exact && (v.causality == Causality::Output || state_or_derivative))
        })
        .map(|(k, _)| k as u32 + 1)
        .collect();
    let initial: BTreeSet<u32> = indices(&md.model_structure.initial_unknowns.unknowns)
        .into_iter()
        .collect();
    assert_eq!(initial, required, "<InitialUnknowns>");

    // The default experiment, the log categories and the units.
    let de = md.default_experiment.as_ref().expect("<DefaultExperiment>");
    assert_eq!(de.start_time, Some(DEFAULT_EXPERIMENT.start_time));
    assert_eq!(de.stop_time, Some(DEFAULT_EXPERIMENT.stop_time));
    assert_eq!(de.step_size, Some(DEFAULT_EXPERIMENT.step_size));
    let cats = md.log_categories.as_ref().expect("<LogCategories>");
    assert_eq!(
        cats.categories
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>(),
        LOG_CATEGORIES.iter().map(|c| c.name).collect::<Vec<_>>()
    );
    let units = md.unit_definitions.as_ref().expect("<UnitDefinitions>");
    assert_eq!(units.units.len(), UNITS.len());
    for (u, want) in units.units.iter().zip(UNITS) {
        assert_eq!(u.name, want.name);
        assert!(u.base_unit.is_some(), "unit {} has a <BaseUnit>", u.name);
        assert_eq!(
            u.display_unit
                .iter()
                .map(|d| d.name.as_str())
                .collect::<Vec<_>>(),
            want.display_units
                .iter()
                .map(|d| d.name)
                .collect::<Vec<_>>(),
            "display units of {}",
            u.name
        );
        for (d, w) in u.display_unit.iter().zip(want.display_units) {
            assert_eq!(d.factor, Some(w.factor), "{} in {}", d.name, u.name);
        }
    }
    // Every unit a variable names is declared.
    for v in VARIABLES.iter() {
        if let Some(unit) = v.unit {
            assert!(UNITS.iter().any(|u| u.name == unit), "{}: {unit}", v.name);
        }
    }
}

#[test]
fn packaged_model_description_is_the_checked_in_one() {
    let imp = import();
    let packaged = imp.model_description();
    let checked_in = checked_in_model_description();
    assert_eq!(packaged.guid, checked_in.guid);
    assert_eq!(
        format!("{:?}", packaged.model_variables),
        format!("{:?}", checked_in.model_variables)
    );
    let so = imp
        .archive_path()
        .join(imp.shared_lib_path(MODEL_IDENTIFIER).expect("linux64"));
    assert!(
        so.ends_with("binaries/linux64/Laryngoscopy.so"),
        "{}",
        so.display()
    );
    assert!(so.is_file(), "{} is in the archive", so.display());
}

// ---------------------------------------------------------------------------
// The easy case through the fmi crate against the in-process library

/// The load at the end of each communication step `k -> k + 1`.
enum Load {
    /// The start values, nothing set (`use_builtin_load_curve = true`,
    /// `peak_force = 35`): the FMU applies `peak_force * paper_shape(t_end)`
    /// (blade_force is ignored).
    Builtin,
    /// `use_builtin_load_curve = false` and `blade_force` set at each
    /// communication point t_k to `paper_curve(35 N, 1 sample/s)(t_k)`, the
    /// value the load reaches at the end of the step from t_k (the FMU's
    /// input semantics).
    Input(laryngoscopy::engine::problem::Curve),
}

impl Load {
    fn input() -> Self {
        Load::Input(laryngoscopy::model::loading::paper_curve(PEAK_N, 1).expect("paper curve"))
    }

    /// The force reached at `t_end` by the step from `t`.
    fn force(&self, t: f64, t_end: f64) -> f64 {
        match self {
            Load::Builtin => PEAK_N * laryngoscopy::model::loading::paper_shape(t_end),
            Load::Input(c) => c.eval(t),
        }
    }
}

fn vr(id: VariableId) -> u32 {
    id.value_reference()
}

fn steps() -> impl Iterator<Item = (f64, f64)> {
    let n = DEFAULT_EXPERIMENT.stop_time as usize;
    let h = DEFAULT_EXPERIMENT.step_size;
    (0..n).map(move |k| (k as f64 * h, h))
}

/// The in-process run: default patient and parameters, one
/// `Model::step` per communication step to the load the FMU reaches at its
/// end (the model's clock starts at the experiment's start time).
fn in_process(load: &Load) -> Vec<Outputs> {
    let mut model = Model::new(Patient::default(), ModelParameters::default()).expect("model");
    let mut out = vec![*model.outputs()];
    let start = DEFAULT_EXPERIMENT.start_time;
    for (t, h) in steps() {
        let force = load.force(t, t + h);
        out.push(*model.step(t + h - start, force).expect("in-process step"));
    }
    out
}

/// One sample of every output, in `<ModelVariables>` order.
fn read_outputs(inst: &mut InstanceCS) -> Vec<Scalar> {
    let mut out = Vec::new();
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        let r = [v.value_reference()];
        out.push(match v.base_type() {
            BaseType::Real => {
                let mut x = [f64::NAN];
                inst.get_real(&r, &mut x).expect("fmi2GetReal");
                Scalar::Real(x[0])
            }
            BaseType::Integer => {
                let mut x = [-1];
                inst.get_integer(&r, &mut x).expect("fmi2GetInteger");
                Scalar::Integer(x[0])
            }
            BaseType::Boolean => {
                let mut x = [-1];
                inst.get_boolean(&r, &mut x).expect("fmi2GetBoolean");
                assert!(x[0] == 0 || x[0] == 1, "{}: fmi2Boolean {}", v.name, x[0]);
                Scalar::Boolean(x[0] != 0)
            }
            BaseType::String => panic!("{}: a String output", v.name),
        });
    }
    out
}

/// The run through the fmi crate: instantiate, set up 0..17 s, initialise,
/// then one `fmi2DoStep` per second; outputs after initialisation and after
/// each step.
fn through_fmi_crate(imp: &Fmi2Import, name: &str, load: &Load) -> Vec<Vec<Scalar>> {
    let mut inst = imp
        .instantiate_cs(name, false, false)
        .unwrap_or_else(|e| panic!("fmi2Instantiate through the fmi crate: {e}"));
    inst.setup_experiment(
        None,
        DEFAULT_EXPERIMENT.start_time,
        Some(DEFAULT_EXPERIMENT.stop_time),
    )
    .expect("fmi2SetupExperiment");
    inst.enter_initialization_mode()
        .expect("fmi2EnterInitializationMode");
    match load {
        // the start values are the easy case: nothing to set
        Load::Builtin => {
            let mut builtin = [-1];
            inst.get_boolean(&[vr(VariableId::UseBuiltinLoadCurve)], &mut builtin)
                .expect("get use_builtin_load_curve");
            let mut peak = [f64::NAN];
            inst.get_real(&[vr(VariableId::PeakForce)], &mut peak)
                .expect("get peak_force");
            assert_eq!((builtin[0], peak[0]), (1, PEAK_N), "start values");
        }
        // a master driving blade_force switches the built-in curve off
        Load::Input(_) => {
            inst.set_boolean(&[vr(VariableId::UseBuiltinLoadCurve)], &[0])
                .expect("set use_builtin_load_curve");
        }
    }
    inst.exit_initialization_mode()
        .expect("fmi2ExitInitializationMode");
    let mut out = vec![read_outputs(&mut inst)];
    for (t, h) in steps() {
        if let Load::Input(_) = load {
            inst.set_real(&[vr(VariableId::BladeForce)], &[load.force(t, t + h)])
                .expect("set blade_force");
        }
        inst.do_step(t, h, true)
            .unwrap_or_else(|e| panic!("fmi2DoStep({t}, {h}): {e}"));
        out.push(read_outputs(&mut inst));
    }
    inst.terminate().expect("fmi2Terminate");
    out
}

fn expected(o: &Outputs) -> Vec<Scalar> {
    VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| {
            o.by_value_reference(v.value_reference())
                .expect("every output variable is declared in Outputs")
        })
        .collect()
}

/// Compares the two runs; returns the largest relative difference of reals.
fn compare(fmu: &[Vec<Scalar>], lib: &[Outputs]) -> f64 {
    assert_eq!(fmu.len(), lib.len(), "number of samples");
    let names: Vec<&str> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| v.name)
        .collect();
    let mut worst = 0.0_f64;
    for (k, (row, o)) in fmu.iter().zip(lib).enumerate() {
        for ((got, want), name) in row.iter().zip(expected(o)).zip(&names) {
            match (got, &want) {
                (Scalar::Real(a), Scalar::Real(b)) => {
                    if a == b {
                        continue; // includes ±inf (an unobstructed view)
                    }
                    let rel = (a - b).abs() / a.abs().max(b.abs());
                    assert!(
                        rel <= REL_TOL,
                        "{name} at t = {k} s: FMU {a:e}, in-process {b:e} (relative {rel:e} > {REL_TOL:e})"
                    );
                    worst = worst.max(rel);
                }
                (a, b) => assert_eq!(a, b, "{name} at t = {k} s"),
            }
        }
    }
    worst
}

fn run_case(load: Load, name: &str) {
    let imp = import();
    let fmu = through_fmi_crate(&imp, name, &load);
    let lib = in_process(&load);
    let worst = compare(&fmu, &lib);
    eprintln!("{name}: 18 samples x 10 outputs, largest relative difference {worst:e}");
    // The case really is the loaded easy case, not a trivial run.
    let tip = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .position(|v| v.id == VariableId::BladeTipDisplacement)
        .expect("blade_tip_displacement is an output");
    let peak = fmu
        .iter()
        .map(|row| match row[tip] {
            Scalar::Real(x) => x,
            _ => unreachable!(),
        })
        .fold(0.0, f64::max);
    eprintln!("{name}: peak blade tip displacement {peak:e} m");
    assert!(
        peak > 1e-5,
        "the blade moves (peak tip displacement {peak} m)"
    );
    assert!(lib.iter().all(|o| o.converged), "every step converged");
}

#[test]
fn easy_case_with_builtin_load_curve_equals_in_process_run() {
    run_case(Load::Builtin, "builtin");
}

#[test]
fn easy_case_with_blade_force_input_equals_in_process_run() {
    run_case(Load::input(), "input");
}

#[test]
fn wrong_guid_is_refused_through_the_fmi_crate() {
    // fmi2Instantiate with another GUID returns NULL: the crate reports an
    // instantiation error rather than a component.
    let path = fmu_path();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("fmi_crate_import-guid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let bytes = std::fs::read(&path).expect("read FMU");
    let md = replace_entry(&bytes, "modelDescription.xml", |xml| {
        xml.replace(GUID, "{00000000-0000-0000-0000-000000000000}")
    });
    let out = dir.join("WrongGuid.fmu");
    std::fs::write(&out, md).expect("write FMU");
    let imp: Fmi2Import = fmi::import::from_path(&out).expect("import");
    assert!(
        imp.instantiate_cs("wrong", false, false).is_err(),
        "a GUID mismatch must make fmi2Instantiate return NULL"
    );
    drop(imp);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A copy of the zip archive `bytes` (the FMU) with entry `name` rewritten
/// by `f`, with the `zip` crate the library already depends on.
fn replace_entry(bytes: &[u8], name: &str, f: impl Fn(&str) -> String) -> Vec<u8> {
    use std::io::{Read, Write};
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).expect("FMU is a zip");
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).expect("entry");
        let entry_name = entry.name().expect("entry name").into_owned();
        let mut data = Vec::new();
        entry.read_to_end(&mut data).expect("read entry");
        if entry_name == name {
            data = f(std::str::from_utf8(&data).expect("UTF-8")).into_bytes();
        }
        out.start_file(entry_name.as_str(), opts).expect("start");
        out.write_all(&data).expect("write");
    }
    out.finish().expect("finish").into_inner()
}
