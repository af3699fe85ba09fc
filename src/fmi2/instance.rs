//! The safe core of one FMU instance: the values of the variables, the
//! state machines of FMI 2.0 Co-Simulation and Model Exchange, the model
//! built at `fmi2ExitInitializationMode`, and the versioned FMU-state byte
//! format.
//!
//! # Model Exchange
//! The continuous states are the values of the `q[z].c` variables
//! ([`crate::model::exchange`]); the instance's time is set by `fmi2SetTime`.
//! Outputs, derivatives and directional derivatives come from the
//! equilibrium at the current (time, states, blade load), solved on demand
//! and cached on that key (an importer's `fmi2GetReal` after
//! `fmi2GetDerivatives` at the same point costs nothing). The discrete
//! outputs (`newton_iterations`, `converged`, `view_beyond_cords`) are
//! diagnostics of that same equilibrium: strictly FMI 2.0 wants discrete
//! variables constant between events; these may change with it.
//! No `unsafe` here: the C layer ([`crate::fmi2::shell`]) converts pointers
//! to slices and strings and calls these methods.

use crate::error::{check_range, Error, Result};
use crate::fmi2::model_description::GUID;
use crate::fmi2::variables::{
    by_value_reference, BaseType, Causality, Value, Variable, VariableId, SCALAR_VARIABLES,
    VARIABLES,
};
use crate::model::anatomy::Patient;
use crate::model::exchange::{state_count, STATE_NOMINAL};
use crate::model::{MaterialKind, Model, ModelParameters, Outputs, Snapshot};
use std::path::PathBuf;

/// The interface an instance was created for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// `fmi2CoSimulation`.
    CoSimulation,
    /// `fmi2ModelExchange`.
    ModelExchange,
}

/// The states of the FMI 2.0 Co-Simulation and Model Exchange state
/// machines (a step that returns fmi2Discard keeps the instance in
/// [`State::StepComplete`]: the state of the last communication point is
/// kept, so a master can retry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// After `fmi2Instantiate` (or `fmi2Reset`).
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Stepping (Co-Simulation).
    StepComplete,
    /// Event mode (Model Exchange; after initialisation and
    /// `fmi2EnterEventMode`).
    EventMode,
    /// Continuous-time mode (Model Exchange).
    ContinuousTimeMode,
    /// After `fmi2Terminate`.
    Terminated,
    /// After a call returned fmi2Error (only reset, free, getters).
    Error,
    /// After a call returned fmi2Fatal (only free).
    Fatal,
}

impl State {
    /// The bit of this state in a mask.
    pub const fn bit(self) -> u8 {
        match self {
            State::Instantiated => 1,
            State::InitializationMode => 2,
            State::StepComplete => 4,
            State::Terminated => 8,
            State::Error => 16,
            State::Fatal => 32,
            State::EventMode => 64,
            State::ContinuousTimeMode => 128,
        }
    }
}

/// A value of a variable held by the instance.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    /// Real.
    Real(f64),
    /// Integer or Enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
    /// String.
    String(String),
}

impl From<Value> for Scalar {
    fn from(v: Value) -> Self {
        match v {
            Value::Real(x) => Scalar::Real(x),
            Value::Integer(i) => Scalar::Integer(i),
            Value::Boolean(b) => Scalar::Boolean(b),
            Value::String(s) => Scalar::String(s.to_string()),
        }
    }
}

/// Magic of a serialised FMU state.
pub const STATE_MAGIC: &[u8; 8] = b"LARYNXST";
/// Version of the serialised FMU-state format (2: with the values of the
/// Model Exchange states).
pub const STATE_FORMAT_VERSION: u32 = 2;

/// A copy of an instance's mutable state (`fmi2GetFMUstate`).
#[derive(Debug, Clone)]
pub struct FmuState {
    values: Vec<Option<Scalar>>,
    time: f64,
    offset: f64,
    snapshot: Option<Snapshot>,
}

/// Tolerance of the communication-point check of `fmi2DoStep`, relative to
/// max(1, |t|).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    /// FMI state.
    pub state: State,
    /// Folder of the unzipped `resources/`, if known.
    pub resources: Option<PathBuf>,
    /// The value of every input and parameter (`None` for outputs), in
    /// [`VARIABLES`] order.
    values: Vec<Option<Scalar>>,
    start_time: f64,
    stop_time: Option<f64>,
    /// Communication time.
    time: f64,
    /// Communication time at which the model's time is 0: the start time.
    offset: f64,
    model: Option<Model>,
    /// Co-Simulation or Model Exchange.
    pub interface: Interface,
    /// Model Exchange: the key (model time, blade load, states) of the
    /// equilibrium the model holds.
    me_key: Option<(f64, f64, Vec<f64>)>,
}

/// Position in [`VARIABLES`] (and in the values) of continuous state k.
fn state_position(k: usize) -> usize {
    SCALAR_VARIABLES.len() + k
}

fn position(v: &Variable) -> usize {
    v.index() - 1
}

fn start_values() -> Vec<Option<Scalar>> {
    VARIABLES
        .iter()
        .map(|v| match v.causality {
            Causality::Output => None,
            _ => v.start.map(Scalar::from),
        })
        .collect()
}

/// A variable of base type `base` with value reference `vr`, or an error
/// naming the value reference.
pub fn variable(base: BaseType, vr: u32) -> Result<&'static Variable> {
    by_value_reference(base, vr).ok_or_else(|| {
        let other = VARIABLES.iter().find(|v| v.value_reference() == vr);
        match other {
            Some(v) => Error::invalid(
                "value reference",
                vr,
                format!(
                    "a {base:?} variable (value reference {vr} is `{}`, of type {:?})",
                    v.name,
                    v.base_type()
                ),
            ),
            None => Error::invalid(
                "value reference",
                vr,
                format!("a value reference of the model (no {base:?} variable has it)"),
            ),
        }
    })
}

impl Instance {
    /// A new Co-Simulation instance with the start values.
    pub fn new(resources: Option<PathBuf>) -> Self {
        Self::with_interface(resources, Interface::CoSimulation)
    }

    /// A new instance of `interface` with the start values.
    pub fn with_interface(resources: Option<PathBuf>, interface: Interface) -> Self {
        Self {
            state: State::Instantiated,
            resources,
            values: start_values(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            offset: 0.0,
            model: None,
            interface,
            me_key: None,
        }
    }

    /// `fmi2Reset`: start values, time 0, no model.
    pub fn reset(&mut self) {
        *self = Self::with_interface(self.resources.take(), self.interface);
    }

    /// Communication time.
    pub fn time(&self) -> f64 {
        self.time
    }

    fn value(&self, id: VariableId) -> &Scalar {
        self.values[position(id.variable())]
            .as_ref()
            .expect("inputs and parameters have values")
    }

    fn real(&self, id: VariableId) -> f64 {
        match self.value(id) {
            Scalar::Real(x) => *x,
            other => panic!("{id:?} holds {other:?}"),
        }
    }

    fn integer(&self, id: VariableId) -> i32 {
        match self.value(id) {
            Scalar::Integer(x) => *x,
            other => panic!("{id:?} holds {other:?}"),
        }
    }

    fn boolean(&self, id: VariableId) -> bool {
        match self.value(id) {
            Scalar::Boolean(x) => *x,
            other => panic!("{id:?} holds {other:?}"),
        }
    }

    fn string(&self, id: VariableId) -> &str {
        match self.value(id) {
            Scalar::String(x) => x,
            other => panic!("{id:?} holds {other:?}"),
        }
    }

    /// The model parameters from the current values (checked; errors name
    /// the variable).
    pub fn parameters(&self) -> Result<ModelParameters> {
        let refinement = self.integer(VariableId::MeshRefinement);
        let p = ModelParameters {
            material: MaterialKind::from_code(self.integer(VariableId::Material))?,
            stiffness_pa: self.real(VariableId::Stiffness),
            poisson_ratio: self.real(VariableId::PoissonRatio),
            c01_ratio: self.real(VariableId::MooneyRivlinC01Ratio),
            relaxation_time_s: self.real(VariableId::RelaxationTime),
            long_term_ratio: self.real(VariableId::RelaxationLongTermRatio),
            prosthesis_thickness_m: self.real(VariableId::ProsthesisThickness),
            mesh_refinement: usize::try_from(refinement).map_err(|_| {
                Error::invalid("mesh_refinement", refinement, "an integer in [1, 6]")
            })?,
        };
        p.validate()?;
        let halvings = self.integer(VariableId::MaxIncrementHalvings);
        if !(0..=30).contains(&halvings) {
            return Err(Error::invalid(
                "max_increment_halvings",
                halvings,
                "an integer in [0, 30]",
            ));
        }
        let steps = self.integer(VariableId::LinearisedSteps);
        if !(0..=100_000).contains(&steps) {
            return Err(Error::invalid(
                "linearised_steps",
                steps,
                "an integer in [0, 100000]",
            ));
        }
        check_range(
            "linearised_force_window",
            self.real(VariableId::LinearisedForceWindow),
            0.0,
            1e4,
            (true, true),
        )?;
        check_range(
            "peak_force",
            self.real(VariableId::PeakForce),
            0.0,
            1e4,
            (true, false),
        )?;
        Ok(p)
    }

    /// The model of the current parameter values, with the solver's
    /// increment cutting limited by `max_increment_halvings`.
    fn new_model(&self) -> Result<Model> {
        let mut model = Model::new(self.patient()?, self.parameters()?)?;
        let halvings = self.integer(VariableId::MaxIncrementHalvings);
        model.solver.settings.max_cuts = usize::try_from(halvings).unwrap_or(0);
        if self.interface == Interface::CoSimulation {
            model.set_linearised_stepping(crate::model::LinearisedStepping {
                max_steps: usize::try_from(self.integer(VariableId::LinearisedSteps)).unwrap_or(0),
                max_force_change_n: self.real(VariableId::LinearisedForceWindow),
            })?;
        }
        Ok(model)
    }

    fn patient(&self) -> Result<Patient> {
        let file = self.string(VariableId::PatientFile);
        if file.is_empty() {
            return Ok(Patient::default());
        }
        let path = PathBuf::from(file);
        let path = match (&self.resources, path.is_relative()) {
            (Some(r), true) => r.join(path),
            _ => path,
        };
        Patient::from_file(&path).map_err(|e| Error::invalid("patient_file", file, e.to_string()))
    }

    /// Sets a variable. Parameters only before the end of initialisation;
    /// the input at any time before termination. Values are checked (the
    /// error names the variable) and the instance is unchanged on error.
    pub fn set(&mut self, var: &'static Variable, value: Scalar) -> Result<()> {
        match var.causality {
            Causality::Input => {}
            Causality::Local if var.id == VariableId::ContinuousState => {
                if !matches!(self.state, State::Instantiated | State::InitializationMode) {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "fmi2SetReal before the end of initialisation \
                         (afterwards: fmi2SetContinuousStates, Model Exchange)",
                    ));
                }
                match value {
                    Scalar::Real(x) if x.is_finite() => {}
                    _ => return Err(Error::invalid(var.name, "the value", "a finite Real")),
                }
                self.values[position(var)] = Some(value);
                self.me_key = None;
                return Ok(());
            }
            Causality::Parameter => {
                if !matches!(self.state, State::Instantiated | State::InitializationMode) {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "no change after initialisation (variability fixed)",
                    ));
                }
            }
            _ => {
                return Err(Error::invalid(
                    var.name,
                    "a new value",
                    format!(
                        "no value: causality {} cannot be set",
                        var.causality.as_str()
                    ),
                ))
            }
        }
        let pos = position(var);
        let old = self.values[pos].replace(value);
        let checked = if var.id == VariableId::BladeForce {
            check_range("blade_force", self.real(var.id), 0.0, 1e4, (false, false)).map(|_| ())
        } else if var.id == VariableId::PatientFile {
            Ok(())
        } else {
            self.parameters().map(|_| ())
        };
        if let Err(e) = checked {
            self.values[pos] = old;
            return Err(e);
        }
        Ok(())
    }

    /// The value of a variable (outputs: zero before initialisation ends).
    /// In Model Exchange the outputs and derivatives are those of the
    /// equilibrium at the current time, states and load (solved if needed).
    /// In Co-Simulation a state `q[z].c` reports the zone mean of the
    /// model's internal variable and its derivative that of the last
    /// communication point.
    pub fn get(&mut self, var: &'static Variable) -> Result<Scalar> {
        let k = var.member as usize;
        match (var.id, self.interface) {
            (VariableId::ContinuousState, Interface::CoSimulation) => {
                return Ok(Scalar::Real(
                    self.model.as_ref().map_or(0.0, |m| m.me_states()[k]),
                ))
            }
            (VariableId::StateDerivative, Interface::CoSimulation) => {
                return Ok(Scalar::Real(
                    self.model.as_ref().map_or(0.0, |m| m.me_derivatives()[k]),
                ))
            }
            (VariableId::StateDerivative, Interface::ModelExchange) => {
                if self.model.is_none() {
                    return Ok(Scalar::Real(0.0));
                }
                return Ok(Scalar::Real(self.derivatives()?[k]));
            }
            _ => {}
        }
        if var.causality != Causality::Output {
            return Ok(self.values[position(var)].clone().expect("has a value"));
        }
        if self.model.is_some() {
            self.ensure_equilibrium()?;
        }
        let default = Outputs::default();
        let o = self.model.as_ref().map(|m| m.outputs()).unwrap_or(&default);
        Ok(output(o, var.id))
    }

    /// Model Exchange: the current continuous states.
    pub fn continuous_states(&self) -> Vec<f64> {
        (0..state_count())
            .map(|k| match &self.values[state_position(k)] {
                Some(Scalar::Real(x)) => *x,
                other => panic!("state {k} holds {other:?}"),
            })
            .collect()
    }

    /// Model Exchange: sets the continuous states (`fmi2SetContinuousStates`).
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        let n = state_count();
        if x.len() != n {
            return Err(Error::invalid("nx", x.len(), format!("{n} states")));
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                VARIABLES[state_position(k)].name,
                x[k],
                "a finite state",
            ));
        }
        for (k, &v) in x.iter().enumerate() {
            self.values[state_position(k)] = Some(Scalar::Real(v));
        }
        Ok(())
    }

    /// Model Exchange: the nominal values of the states.
    pub fn nominals(&self) -> Vec<f64> {
        vec![STATE_NOMINAL; state_count()]
    }

    /// Model Exchange: `fmi2SetTime`. Any finite time from the start time
    /// on: an integrator may evaluate the right-hand side beyond stopTime
    /// (CVode steps past it and interpolates back).
    pub fn set_time(&mut self, t: f64) -> Result<()> {
        if !t.is_finite() || t < self.start_time {
            return Err(Error::invalid(
                "time",
                t,
                format!("a finite time ≥ the start time {}", self.start_time),
            ));
        }
        self.time = t;
        Ok(())
    }

    /// Model Exchange: solves the equilibrium at the current (time, states,
    /// load) unless the model already holds it.
    fn ensure_equilibrium(&mut self) -> Result<()> {
        if self.interface != Interface::ModelExchange {
            return Ok(());
        }
        let model = self.model.as_ref().ok_or_else(|| {
            Error::NotInitialised("no model: initialisation has not finished".into())
        })?;
        // elastic materials: the states are inert and do not enter the key
        // (a difference-quotient Jacobian costs no solve)
        let x = if model.has_active_states() {
            self.continuous_states()
        } else {
            Vec::new()
        };
        let force = self.force_at(self.time);
        let t = self.time - self.offset;
        if let Some((t0, f0, x0)) = &self.me_key {
            if *t0 == t && *f0 == force && *x0 == x {
                return Ok(());
            }
        }
        let model = self.model.as_mut().ok_or_else(|| {
            Error::NotInitialised("no model: initialisation has not finished".into())
        })?;
        self.me_key = None;
        let states = if x.is_empty() {
            vec![0.0; state_count()]
        } else {
            x.clone()
        };
        model.me_equilibrium(t, &states, force)?;
        self.me_key = Some((t, force, x));
        Ok(())
    }

    /// Model Exchange: the state derivatives at the current (time, states,
    /// load); zeros for the elastic materials.
    pub fn derivatives(&mut self) -> Result<Vec<f64>> {
        self.ensure_equilibrium()?;
        let model = self.model.as_ref().ok_or_else(|| {
            Error::NotInitialised("no model: initialisation has not finished".into())
        })?;
        Ok(model.me_derivatives())
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        if !start.is_finite() {
            return Err(Error::invalid("startTime", start, "a finite time"));
        }
        if let Some(s) = stop {
            if !(s >= start) {
                return Err(Error::invalid("stopTime", s, format!("a time ≥ {start}")));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        self.offset = start;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: builds the model.
    pub fn exit_initialization(&mut self) -> Result<()> {
        let model = self.new_model()?;
        if self.interface == Interface::ModelExchange && !model.has_active_states() {
            // elastic materials: the states are inert (value 0, derivative 0)
            let n = state_count();
            self.set_continuous_states(&vec![0.0; n])?;
        }
        self.model = Some(model);
        self.me_key = None;
        self.time = self.start_time;
        self.offset = self.start_time;
        Ok(())
    }

    /// The blade force applied at the end of a step to `t_end`.
    fn force_at(&self, t_end: f64) -> f64 {
        if self.boolean(VariableId::UseBuiltinLoadCurve) {
            self.real(VariableId::PeakForce) * crate::model::loading::paper_shape(t_end)
        } else {
            self.real(VariableId::BladeForce)
        }
    }

    /// `fmi2DoStep`: on error the state of the last communication point is
    /// kept.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if !((t - self.time).abs() <= tol) {
            return Err(Error::invalid(
                "currentCommunicationPoint",
                t,
                format!("the instance time {}", self.time),
            ));
        }
        if !(h > 0.0) || !h.is_finite() {
            return Err(Error::invalid(
                "communicationStepSize",
                h,
                "a finite step > 0",
            ));
        }
        let t_end = self.time + h;
        if let Some(stop) = self.stop_time {
            if t_end > stop + tol {
                return Err(Error::invalid(
                    "communicationStepSize",
                    h,
                    format!("a step that ends before stopTime = {stop}"),
                ));
            }
        }
        let force = self.force_at(t_end);
        let model = self.model.as_mut().ok_or_else(|| {
            Error::NotInitialised("no model: initialisation has not finished".into())
        })?;
        model.step(t_end - self.offset, force)?;
        self.time = t_end;
        Ok(())
    }

    /// `fmi2GetDirectionalDerivative` with the known `blade_force`: the
    /// derivative of each unknown (an output) times `seed`.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[&'static Variable],
        seed: f64,
    ) -> Result<Vec<f64>> {
        if self.model.is_some() {
            self.ensure_equilibrium()?;
        }
        let model = self.model.as_mut().ok_or_else(|| {
            Error::NotInitialised("no model: initialisation has not finished".into())
        })?;
        let d = model.output_derivatives()?;
        unknowns
            .iter()
            .map(|v| match output(&d, v.id) {
                Scalar::Real(x) => Ok(x * seed),
                _ => Err(Error::invalid(
                    v.name,
                    "unknown",
                    "a Real output (the derivative of a discrete output is not defined)",
                )),
            })
            .collect()
    }

    /// `fmi2GetFMUstate`.
    pub fn get_state(&self) -> FmuState {
        FmuState {
            values: self.values.clone(),
            time: self.time,
            offset: self.offset,
            snapshot: self.model.as_ref().map(|m| m.snapshot()),
        }
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, s: &FmuState) -> Result<()> {
        let parameters = |values: &[Option<Scalar>]| -> Vec<Option<Scalar>> {
            VARIABLES
                .iter()
                .zip(values)
                .filter(|(v, _)| v.causality == Causality::Parameter)
                .map(|(_, x)| x.clone())
                .collect()
        };
        let same_parameters = parameters(&self.values) == parameters(&s.values);
        self.me_key = None;
        match (&mut self.model, &s.snapshot) {
            (Some(m), Some(snap)) => {
                if !same_parameters {
                    // Parameters differ: rebuild the model with them first.
                    let mut copy = Self::new(self.resources.clone());
                    copy.values = s.values.clone();
                    let mut model = copy.new_model()?;
                    model.restore(snap)?;
                    *m = model;
                } else {
                    m.restore(snap)?;
                }
            }
            (None, None) => {}
            (_, Some(snap)) => {
                let mut copy = Self::new(self.resources.clone());
                copy.values = s.values.clone();
                let mut model = copy.new_model()?;
                model.restore(snap)?;
                self.model = Some(model);
                self.state = match self.interface {
                    Interface::CoSimulation => State::StepComplete,
                    Interface::ModelExchange => State::EventMode,
                };
            }
            (Some(_), None) => {
                return Err(Error::invalid(
                    "FMU state",
                    "a state taken before initialisation",
                    "a state taken after fmi2ExitInitializationMode",
                ))
            }
        }
        self.values = s.values.clone();
        self.time = s.time;
        self.offset = s.offset;
        Ok(())
    }

    /// Serialises an FMU state: magic, format version, GUID, time, the
    /// values of the inputs and parameters, then the model snapshot.
    pub fn serialize_state(&self, s: &FmuState) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
        put_bytes(&mut out, GUID.as_bytes());
        out.extend_from_slice(&s.time.to_le_bytes());
        out.extend_from_slice(&s.offset.to_le_bytes());
        out.extend_from_slice(&(s.values.len() as u32).to_le_bytes());
        for v in &s.values {
            match v {
                None => out.push(0),
                Some(Scalar::Real(x)) => {
                    out.push(1);
                    out.extend_from_slice(&x.to_le_bytes());
                }
                Some(Scalar::Integer(i)) => {
                    out.push(2);
                    out.extend_from_slice(&i.to_le_bytes());
                }
                Some(Scalar::Boolean(b)) => {
                    out.push(3);
                    out.push(u8::from(*b));
                }
                Some(Scalar::String(t)) => {
                    out.push(4);
                    put_bytes(&mut out, t.as_bytes());
                }
            }
        }
        match &s.snapshot {
            None => out.push(0),
            Some(snap) => {
                out.push(1);
                let bytes = serde_json::to_vec(snap).expect("a snapshot is serialisable");
                put_bytes(&mut out, &bytes);
            }
        }
        out
    }

    /// Reads a blob of [`Instance::serialize_state`]; any mismatch or
    /// corruption is an error.
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<FmuState> {
        let bad = |what: &str| {
            Error::invalid(
                "serialized FMU state",
                format!("{} bytes", bytes.len()),
                what.to_string(),
            )
        };
        let mut r = Reader { bytes, pos: 0 };
        if r.take(8).ok_or_else(|| bad("the magic LARYNXST"))? != STATE_MAGIC {
            return Err(bad("a blob starting with LARYNXST"));
        }
        let version = r.u32().ok_or_else(|| bad("a format version"))?;
        if version != STATE_FORMAT_VERSION {
            return Err(bad(&format!(
                "format version {STATE_FORMAT_VERSION} (the blob has {version})"
            )));
        }
        let guid = r.bytes().ok_or_else(|| bad("a GUID"))?;
        if guid != GUID.as_bytes() {
            return Err(bad(&format!(
                "a state of the FMU with GUID {GUID} (the blob has {})",
                String::from_utf8_lossy(guid)
            )));
        }
        let time = f64::from_le_bytes(
            r.take(8)
                .ok_or_else(|| bad("a time"))?
                .try_into()
                .expect("8"),
        );
        let offset = f64::from_le_bytes(
            r.take(8)
                .ok_or_else(|| bad("a time offset"))?
                .try_into()
                .expect("8"),
        );
        if !time.is_finite() || !offset.is_finite() || offset > time {
            return Err(bad("finite times"));
        }
        let n = r.u32().ok_or_else(|| bad("a value count"))? as usize;
        if n != VARIABLES.len() {
            return Err(bad("one value per variable"));
        }
        let mut values = Vec::with_capacity(n);
        for var in VARIABLES.iter() {
            let tag = r.take(1).ok_or_else(|| bad("a value tag"))?[0];
            let v = match tag {
                0 => None,
                1 => Some(Scalar::Real(f64::from_le_bytes(
                    r.take(8)
                        .ok_or_else(|| bad("a Real"))?
                        .try_into()
                        .expect("8"),
                ))),
                2 => Some(Scalar::Integer(i32::from_le_bytes(
                    r.take(4)
                        .ok_or_else(|| bad("an Integer"))?
                        .try_into()
                        .expect("4"),
                ))),
                3 => Some(Scalar::Boolean(
                    r.take(1).ok_or_else(|| bad("a Boolean"))?[0] != 0,
                )),
                4 => Some(Scalar::String(
                    String::from_utf8(r.bytes().ok_or_else(|| bad("a String"))?.to_vec())
                        .map_err(|_| bad("UTF-8 strings"))?,
                )),
                _ => return Err(bad("valid value tags")),
            };
            let expected = match var.causality {
                Causality::Output => None,
                _ => var.start.map(|s| std::mem::discriminant(&Scalar::from(s))),
            };
            if v.as_ref().map(std::mem::discriminant) != expected {
                return Err(bad(&format!(
                    "a value of the right type for `{}`",
                    var.name
                )));
            }
            values.push(v);
        }
        let snapshot = match r.take(1).ok_or_else(|| bad("a snapshot tag"))?[0] {
            0 => None,
            1 => {
                let b = r.bytes().ok_or_else(|| bad("a model snapshot"))?;
                Some(
                    serde_json::from_slice(b)
                        .map_err(|e| bad(&format!("a model snapshot ({e})")))?,
                )
            }
            _ => return Err(bad("a valid snapshot tag")),
        };
        if r.pos != bytes.len() {
            return Err(bad("no trailing bytes"));
        }
        // The values must be acceptable parameters.
        let mut check = Self::new(None);
        check.values = values.clone();
        check.parameters()?;
        Ok(FmuState {
            values,
            time,
            offset,
            snapshot,
        })
    }
}

fn put_bytes(out: &mut Vec<u8>, b: &[u8]) {
    out.extend_from_slice(&(b.len() as u64).to_le_bytes());
    out.extend_from_slice(b);
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = u64::from_le_bytes(self.take(8)?.try_into().ok()?);
        self.take(usize::try_from(n).ok()?)
    }
}

/// The value of output `id` in `o`.
pub fn output(o: &Outputs, id: VariableId) -> Scalar {
    match id {
        VariableId::View => Scalar::Real(o.view_m),
        VariableId::BladeTipDisplacement => Scalar::Real(o.blade_tip_displacement_m),
        VariableId::TongueMaxDisplacement => Scalar::Real(o.tongue_max_displacement_m),
        VariableId::BladeAngle => Scalar::Real(o.blade_angle_rad),
        VariableId::ContactForce => Scalar::Real(o.contact_force_n),
        VariableId::MaxVonMises => Scalar::Real(o.max_von_mises_pa),
        VariableId::VolumeRatio => Scalar::Real(o.volume_ratio),
        VariableId::NewtonIterations => {
            Scalar::Integer(i32::try_from(o.newton_iterations).unwrap_or(i32::MAX))
        }
        VariableId::Converged => Scalar::Boolean(o.converged),
        VariableId::ViewBeyondCords => Scalar::Boolean(o.view_beyond_cords),
        VariableId::BladeForce
        | VariableId::Material
        | VariableId::Stiffness
        | VariableId::PoissonRatio
        | VariableId::MooneyRivlinC01Ratio
        | VariableId::RelaxationTime
        | VariableId::RelaxationLongTermRatio
        | VariableId::ProsthesisThickness
        | VariableId::UseBuiltinLoadCurve
        | VariableId::PeakForce
        | VariableId::PatientFile
        | VariableId::MeshRefinement
        | VariableId::MaxIncrementHalvings
        | VariableId::LinearisedSteps
        | VariableId::LinearisedForceWindow
        | VariableId::ContinuousState
        | VariableId::StateDerivative => panic!("{id:?} is not an output"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An initialised instance driven by the input `blade_force`
    /// (`use_builtin_load_curve = false`).
    fn initialised(interface: Interface) -> Instance {
        let mut i = Instance::with_interface(None, interface);
        i.setup_experiment(0.0, Some(17.0)).unwrap();
        i.state = State::InitializationMode;
        i.set(
            VariableId::UseBuiltinLoadCurve.variable(),
            Scalar::Boolean(false),
        )
        .unwrap();
        i.exit_initialization().unwrap();
        i.state = match interface {
            Interface::CoSimulation => State::StepComplete,
            Interface::ModelExchange => State::EventMode,
        };
        i
    }

    /// Zero load for the first 3 s, then a ramp: every step is solved (no
    /// idle shortcut) and the outputs equal the library's `Model::step`
    /// with the same loads, bit for bit.
    #[test]
    fn zero_load_first_seconds_equals_the_library() {
        let mut fmu = initialised(Interface::CoSimulation);
        let mut lib = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        let force = |t: f64| if t < 3.0 { 0.0 } else { 5.0 * (t - 3.0) };
        for k in 0..8 {
            let t = k as f64;
            fmu.set(
                VariableId::BladeForce.variable(),
                Scalar::Real(force(t + 1.0)),
            )
            .unwrap();
            fmu.do_step(t, 1.0).unwrap();
            let o = *lib.step(t + 1.0, force(t + 1.0)).unwrap();
            assert_eq!(fmu.model.as_ref().unwrap().outputs(), &o, "t = {}", t + 1.0);
            assert!(o.converged);
        }
        assert!(fmu.model.as_ref().unwrap().outputs().blade_angle_rad > 0.0);
    }

    /// With the start values (no input set) the instance runs the paper's
    /// easy case: the built-in curve at 35 N, `blade_force` ignored; equal,
    /// bit for bit, to the library stepped to 35 N × f(t).
    #[test]
    fn start_values_run_the_builtin_35_n_curve() {
        let mut fmu = Instance::new(None);
        fmu.setup_experiment(0.0, Some(17.0)).unwrap();
        fmu.state = State::InitializationMode;
        fmu.exit_initialization().unwrap();
        fmu.state = State::StepComplete;
        fmu.set(VariableId::BladeForce.variable(), Scalar::Real(500.0))
            .unwrap();
        let mut lib = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        for k in 0..17 {
            let t = f64::from(k);
            fmu.do_step(t, 1.0).unwrap();
            let o = *lib
                .step(t + 1.0, 35.0 * crate::model::loading::paper_shape(t + 1.0))
                .unwrap();
            assert_eq!(fmu.model.as_ref().unwrap().outputs(), &o, "t = {}", t + 1.0);
            if k == 10 {
                assert_eq!(o.blade_force_n, 35.0, "the peak at 11 s");
            }
        }
    }

    /// Model Exchange: derivatives and outputs at one (t, x, load) come
    /// from one cached equilibrium; the states round-trip.
    #[test]
    fn model_exchange_caches_the_equilibrium() {
        let mut i = Instance::with_interface(None, Interface::ModelExchange);
        i.setup_experiment(0.0, None).unwrap();
        i.state = State::InitializationMode;
        i.set(VariableId::Material.variable(), Scalar::Integer(3))
            .unwrap();
        i.set(
            VariableId::UseBuiltinLoadCurve.variable(),
            Scalar::Boolean(true),
        )
        .unwrap();
        i.exit_initialization().unwrap();
        i.state = State::ContinuousTimeMode;
        i.set_time(6.0).unwrap();
        let d = i.derivatives().unwrap();
        let iterations = i.model.as_ref().unwrap().solver.stats.iterations;
        let view = i.get(VariableId::View.variable()).unwrap();
        let d2 = i.derivatives().unwrap();
        assert_eq!(d, d2);
        assert_eq!(
            i.model.as_ref().unwrap().solver.stats.iterations,
            iterations,
            "no new solve"
        );
        assert!(matches!(view, Scalar::Real(v) if v.is_finite()));
        let x: Vec<f64> = d.iter().map(|v| v * 2.0).collect();
        i.set_continuous_states(&x).unwrap();
        assert_eq!(i.continuous_states(), x);
        i.derivatives().unwrap();
        let q = i.model.as_ref().unwrap().me_states();
        for (a, b) in q.iter().zip(&x) {
            assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()));
        }
        assert!(i.set_continuous_states(&x[1..]).is_err());
    }
}
