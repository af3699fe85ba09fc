//! The safe core of one laryngoscopy FMU instance: the values of the
//! variables (the declared structs [`ModelParameters`] and [`FmuSettings`],
//! the input, the Model Exchange states), the model built at
//! `fmi2ExitInitializationMode`, and its FMU state.
//!
//! # Model Exchange
//! The continuous states are the values of the `q[z].c` variables
//! ([`crate::model::exchange`]); the instance's time is set by `fmi2SetTime`.
//! Outputs, derivatives and directional derivatives come from the
//! equilibrium at the current (time, states, blade load), solved on demand
//! and cached on that key ([`EquilibriumKey`]; an importer's `fmi2GetReal`
//! after `fmi2GetDerivatives` at the same point costs nothing). The discrete
//! outputs (`newton_iterations`, `converged`, `view_beyond_cords`) are
//! diagnostics of that same equilibrium: strictly FMI 2.0 wants discrete
//! variables constant between events; these may change with it.
//! No `unsafe` here and no panic on any input: every accessor returns an
//! error.

use super::settings::{FmuSettings, BLADE_FORCE};
use crate::error::{Error, Result};
use crate::fmi2::generic::envelope;
pub use crate::fmi2::generic::{Interface, State};
use crate::fmi2::model_description::GUID;
use crate::fmi2::variables::{
    by_value_reference, BaseType, Causality, Variable, VariableId, SCALAR_VARIABLES, VARIABLES,
};
use crate::model::anatomy::Patient;
use crate::model::exchange::{state_count, within_resolution, STATE_NOMINAL};
pub use crate::model::Scalar;
use crate::model::{Model, ModelParameters, Outputs, Snapshot};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Version of this unit's FMU-state payload inside the envelope
/// ([`crate::fmi2::generic::envelope`]; 4: postcard of [`FmuState`], the
/// solver memory holding a kept LU factorisation as its matrix; 5: the
/// model state holds the time its view first ran past the cords).
pub const STATE_FORMAT_VERSION: u32 = 5;

/// A copy of an instance's mutable state (`fmi2GetFMUstate`), serialised
/// (postcard) as the payload of the FMU-state envelope.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FmuState {
    parameters: ModelParameters,
    settings: FmuSettings,
    blade_force: f64,
    states: Vec<f64>,
    time: f64,
    offset: f64,
    snapshot: Option<Snapshot>,
}

/// Tolerance of the communication-point check of `fmi2DoStep`, relative to
/// max(1, |t|).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// Model Exchange: what the equilibrium held by the model was solved for.
#[derive(Debug, Clone, PartialEq)]
pub struct EquilibriumKey {
    /// Model time (communication time − start time).
    pub time: f64,
    /// Blade load, N.
    pub force: f64,
    /// The continuous states (empty for the elastic materials, whose states
    /// are inert).
    pub states: Vec<f64>,
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    /// The FMI state as the generic layer last passed it (with each
    /// `fmi2Set*`, [`crate::fmi2::generic::Unit::set`]; the generic layer
    /// owns the state machine): whether parameters may still change.
    pub state: State,
    /// Folder of the unzipped `resources/`, if known.
    pub resources: Option<PathBuf>,
    parameters: ModelParameters,
    settings: FmuSettings,
    blade_force: f64,
    /// Model Exchange: the continuous states.
    states: Vec<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    /// Communication time.
    time: f64,
    /// Communication time at which the model's time is 0: the start time.
    offset: f64,
    model: Option<Model>,
    /// Co-Simulation or Model Exchange.
    pub interface: Interface,
    /// Model Exchange: the key of the equilibrium the model holds.
    me_key: Option<EquilibriumKey>,
    /// Model Exchange: ⟨S₀⟩ per zone of the equilibrium of `me_key`.
    me_stress_means: Vec<f64>,
    /// The importer has set `blade_force`.
    input_set: bool,
    /// The warning that a set `blade_force` is ignored has been given
    /// (once per instance).
    warned_ignored_input: bool,
    /// Warnings for the generic layer to log ([`Instance::take_warnings`]).
    warnings: Vec<String>,
}

/// The warning given once per instance when a set `blade_force` is ignored.
pub const IGNORED_INPUT_WARNING: &str = "the input blade_force is set but ignored: \
    use_builtin_load_curve is true (its start value), so the load is the built-in curve \
    peak_force * f(t); set use_builtin_load_curve = false to drive the load with blade_force \
    (this warning is given once per instance)";

/// A variable of base type `base` with value reference `vr`, or an error
/// naming the value reference.
pub fn variable(base: BaseType, vr: u32) -> Result<&'static Variable> {
    by_value_reference(base, vr).ok_or_else(|| {
        let other = VARIABLES.iter().find(|v| v.value_reference() == vr);
        crate::fmi2::generic::unit::unknown_value_reference(
            base,
            vr,
            other.map(|v| (v.name, v.base_type())),
        )
    })
}

fn no_model() -> Error {
    Error::NotInitialised("no model: initialisation has not finished".into())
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
            parameters: ModelParameters::default(),
            settings: FmuSettings::default(),
            blade_force: match BLADE_FORCE.start {
                crate::model::Value::Real(x) => x,
                _ => 0.0,
            },
            states: vec![0.0; state_count()],
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            offset: 0.0,
            model: None,
            interface,
            me_key: None,
            me_stress_means: Vec::new(),
            input_set: false,
            warned_ignored_input: false,
            warnings: Vec::new(),
        }
    }

    /// The warnings since the last call, for the generic layer to log.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// At a step that uses the load: a `blade_force` the importer set is
    /// ignored while the built-in curve is on; say so, once per instance.
    fn note_ignored_input(&mut self) {
        if self.input_set && self.settings.use_builtin_load_curve && !self.warned_ignored_input {
            self.warned_ignored_input = true;
            self.warnings.push(IGNORED_INPUT_WARNING.to_string());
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

    /// Whether initialisation has ended (the model is built).
    pub fn is_initialised(&self) -> bool {
        self.model.is_some()
    }

    /// The model parameters of the current values (each value was checked
    /// when it was set).
    pub fn parameters(&self) -> Result<ModelParameters> {
        self.parameters.validate()?;
        self.settings.validate()?;
        Ok(self.parameters.clone())
    }

    /// The FMU-only settings of the current values.
    pub fn settings(&self) -> &FmuSettings {
        &self.settings
    }

    /// The model of the current parameter values, with the solver's
    /// increment cutting limited by `max_increment_halvings`.
    fn new_model(&self) -> Result<Model> {
        let mut model = Model::new(self.patient()?, self.parameters()?)?;
        if self.interface == Interface::ModelExchange {
            model.me_check_friction()?;
        }
        model.solver.settings.max_cuts = self.settings.max_increment_halvings;
        model.solver.settings.max_step_iterations = self.settings.max_step_iterations;
        if self.interface == Interface::CoSimulation {
            model.set_linearised_stepping(crate::model::LinearisedStepping {
                max_steps: self.settings.linearised_steps,
                max_force_change_n: self.settings.linearised_force_window,
            })?;
        }
        Ok(model)
    }

    fn patient(&self) -> Result<Patient> {
        let file = &self.settings.patient_file;
        if file.is_empty() {
            return Ok(Patient::default());
        }
        let path = PathBuf::from(file);
        let path = match (&self.resources, path.is_relative()) {
            (Some(r), true) => r.join(path),
            _ => path,
        };
        if !path.exists() {
            if let Some(p) = Patient::builtin(file) {
                return Ok(p);
            }
        }
        Patient::from_file(&path).map_err(|e| {
            Error::invalid(
                "patient_file",
                file,
                format!(
                    "{e}; or a built-in patient: {}",
                    crate::model::anatomy::BUILTIN_PATIENTS.join(", ")
                ),
            )
        })
    }

    /// Sets a variable. Parameters only before the end of initialisation;
    /// the input at any time before termination. Values are checked against
    /// their declaration (the error names the variable and the range) and
    /// the instance is unchanged on error.
    pub fn set(&mut self, var: &'static Variable, value: Scalar) -> Result<()> {
        match var.causality {
            Causality::Input => {
                BLADE_FORCE.check(&value)?;
                if let Scalar::Real(x) = value {
                    self.blade_force = x;
                    self.input_set = true;
                }
                Ok(())
            }
            Causality::Local if var.id == VariableId::ContinuousState => {
                if !matches!(self.state, State::Instantiated | State::InitializationMode) {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "fmi2SetReal before the end of initialisation \
                         (afterwards: fmi2SetContinuousStates, Model Exchange)",
                    ));
                }
                let x = match value {
                    Scalar::Real(x) if x.is_finite() => x,
                    _ => return Err(Error::invalid(var.name, "the value", "a finite Real")),
                };
                let slot = self
                    .states
                    .get_mut(var.member as usize)
                    .ok_or_else(|| Error::invalid(var.name, var.member, "a state of the model"))?;
                *slot = x;
                self.me_key = None;
                Ok(())
            }
            Causality::Parameter => {
                if !matches!(self.state, State::Instantiated | State::InitializationMode) {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "no change after initialisation (variability fixed)",
                    ));
                }
                if self.parameters.set(var.name, &value)? || self.settings.set(var.name, &value)? {
                    Ok(())
                } else {
                    Err(Error::invalid(
                        var.name,
                        "a new value",
                        "a declared parameter",
                    ))
                }
            }
            _ => Err(Error::invalid(
                var.name,
                "a new value",
                format!(
                    "no value: causality {} cannot be set",
                    var.causality.as_str()
                ),
            )),
        }
    }

    /// The value of a variable (outputs: zero before initialisation ends).
    /// In Model Exchange the outputs and derivatives are those of the
    /// equilibrium at the current time, states and load (solved if needed).
    /// In Co-Simulation a state `q[z].c` reports the zone mean of the
    /// model's internal variable and its derivative that of the last
    /// communication point.
    pub fn get(&mut self, var: &'static Variable) -> Result<Scalar> {
        let k = var.member as usize;
        let at = |v: Vec<f64>| {
            v.get(k)
                .copied()
                .map(Scalar::Real)
                .ok_or_else(|| Error::invalid(var.name, k, "a state of the model"))
        };
        match (var.id, self.interface) {
            (VariableId::ContinuousState, Interface::CoSimulation) => {
                return match &self.model {
                    Some(m) => at(m.me_states()),
                    None => Ok(Scalar::Real(0.0)),
                }
            }
            (VariableId::StateDerivative, Interface::CoSimulation) => {
                return match &self.model {
                    Some(m) => at(m.me_derivatives()),
                    None => Ok(Scalar::Real(0.0)),
                }
            }
            (VariableId::ContinuousState, Interface::ModelExchange) => {
                return at(self.states.clone());
            }
            (VariableId::StateDerivative, Interface::ModelExchange) => {
                if self.model.is_none() {
                    return Ok(Scalar::Real(0.0));
                }
                return at(self.derivatives()?);
            }
            _ => {}
        }
        match var.causality {
            Causality::Input => Ok(Scalar::Real(self.blade_force)),
            Causality::Parameter => self
                .parameters
                .get(var.name)
                .or_else(|| self.settings.get(var.name))
                .ok_or_else(|| Error::invalid(var.name, "its value", "a declared parameter")),
            Causality::Output => {
                if self.model.is_some() {
                    self.ensure_equilibrium()?;
                }
                let default = Outputs::default();
                let o = self.model.as_ref().map(|m| m.outputs()).unwrap_or(&default);
                o.by_value_reference(var.value_reference())
                    .ok_or_else(|| Error::invalid(var.name, "its value", "an output of the model"))
            }
            _ => Err(Error::invalid(
                var.name,
                "its value",
                "a variable with a value",
            )),
        }
    }

    /// Model Exchange: the current continuous states.
    pub fn continuous_states(&self) -> Vec<f64> {
        self.states.clone()
    }

    /// Model Exchange: sets the continuous states (`fmi2SetContinuousStates`).
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        let n = state_count();
        if x.len() != n {
            return Err(Error::invalid("nx", x.len(), format!("{n} states")));
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                VARIABLES[SCALAR_VARIABLES.len() + k].name,
                x[k],
                "a finite state",
            ));
        }
        self.states.copy_from_slice(x);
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
        let model = self.model.as_ref().ok_or_else(no_model)?;
        // elastic materials: the states are inert and do not enter the key
        // (a difference-quotient Jacobian costs no solve)
        let key = EquilibriumKey {
            time: self.time - self.offset,
            force: self.force_at(self.time),
            states: if model.has_active_states() {
                self.states.clone()
            } else {
                Vec::new()
            },
        };
        if let Some(k) = &self.me_key {
            // the same point, or (viscoelastic) states within the
            // resolution of the solved ones at the same time and load: the
            // held equilibrium (exchange::STATE_RESOLUTION)
            if k == &key
                || (k.time == key.time
                    && k.force == key.force
                    && !key.states.is_empty()
                    && within_resolution(&k.states, &key.states))
            {
                return Ok(());
            }
        }
        let model = self.model.as_mut().ok_or_else(no_model)?;
        self.me_key = None;
        let states = if key.states.is_empty() {
            vec![0.0; state_count()]
        } else {
            key.states.clone()
        };
        model.me_equilibrium(key.time, &states, key.force)?;
        self.me_stress_means = model.me_stress_means();
        self.me_key = Some(key);
        Ok(())
    }

    /// Model Exchange: the state derivatives at the current (time, states,
    /// load); zeros for the elastic materials.
    pub fn derivatives(&mut self) -> Result<Vec<f64>> {
        self.ensure_equilibrium()?;
        let model = self.model.as_ref().ok_or_else(no_model)?;
        if !model.has_active_states() {
            return Ok(vec![0.0; state_count()]);
        }
        // (⟨S₀⟩_z − Q_z)/τ with the instance's states (equal to the ones
        // the equilibrium was solved for, or within its resolution)
        let tau = model.parameters().relaxation_time_s;
        Ok(self
            .me_stress_means
            .iter()
            .zip(&self.states)
            .map(|(s, q)| (s - q) / tau)
            .collect())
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
        if self.settings.use_builtin_load_curve {
            self.settings.peak_force * crate::model::loading::paper_shape(t_end)
        } else {
            self.blade_force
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
        self.note_ignored_input();
        let force = self.force_at(t_end);
        let model = self.model.as_mut().ok_or_else(no_model)?;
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
        let model = self.model.as_mut().ok_or_else(no_model)?;
        let d = model.output_derivatives()?;
        unknowns
            .iter()
            .map(|v| match d.by_value_reference(v.value_reference()) {
                Some(Scalar::Real(x)) => Ok(x * seed),
                _ => Err(Error::invalid(
                    v.name,
                    "unknown",
                    "a Real output (the derivative of a discrete output is not defined)",
                )),
            })
            .collect()
    }

    /// `fmi2GetDirectionalDerivative` by value references: the knowns must
    /// be the input `blade_force`, the unknowns Real outputs.
    pub fn directional_derivative_by_reference(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        seed: &[f64],
    ) -> Result<Vec<f64>> {
        let mut total = 0.0;
        for (&k, &s) in known.iter().zip(seed) {
            let v = variable(BaseType::Real, k)?;
            if v.id != VariableId::BladeForce {
                return Err(Error::invalid(
                    "vKnown_ref",
                    format!("{k} ({})", v.name),
                    "the input blade_force",
                ));
            }
            total += s;
        }
        let mut vars = Vec::with_capacity(unknown.len());
        for &u in unknown {
            let v = variable(BaseType::Real, u)?;
            if v.causality != Causality::Output {
                return Err(Error::invalid(
                    "vUnknown_ref",
                    format!("{u} ({})", v.name),
                    "a Real output",
                ));
            }
            vars.push(v);
        }
        self.directional_derivative(&vars, total)
    }

    /// `fmi2GetFMUstate`.
    pub fn get_state(&self) -> FmuState {
        FmuState {
            parameters: self.parameters.clone(),
            settings: self.settings.clone(),
            blade_force: self.blade_force,
            states: self.states.clone(),
            time: self.time,
            offset: self.offset,
            snapshot: self.model.as_ref().map(|m| m.snapshot()),
        }
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, s: &FmuState) -> Result<()> {
        let same_parameters = self.parameters == s.parameters && self.settings == s.settings;
        self.me_key = None;
        // (the rebuilt model is made as by a Co-Simulation instance, as
        // before the restructuring)
        let rebuilt = |this: &Self| -> Result<Model> {
            let mut copy = Self::new(this.resources.clone());
            copy.parameters = s.parameters.clone();
            copy.settings = s.settings.clone();
            copy.new_model()
        };
        match (self.model.is_some(), &s.snapshot) {
            (true, Some(snap)) => {
                if !same_parameters {
                    // Parameters differ: rebuild the model with them first.
                    let mut model = rebuilt(self)?;
                    model.restore(snap)?;
                    self.model = Some(model);
                } else {
                    self.model.as_mut().ok_or_else(no_model)?.restore(snap)?;
                }
            }
            (false, None) => {}
            (false, Some(snap)) => {
                let mut model = rebuilt(self)?;
                model.restore(snap)?;
                self.model = Some(model);
                self.state = match self.interface {
                    Interface::CoSimulation => State::StepComplete,
                    Interface::ModelExchange => State::EventMode,
                };
            }
            (true, None) => {
                return Err(Error::invalid(
                    "FMU state",
                    "a state taken before initialisation",
                    "a state taken after fmi2ExitInitializationMode",
                ))
            }
        }
        self.parameters = s.parameters.clone();
        self.settings = s.settings.clone();
        self.blade_force = s.blade_force;
        self.states = s.states.clone();
        self.time = s.time;
        self.offset = s.offset;
        Ok(())
    }

    /// Serialises an FMU state: the envelope (magic, versions, GUID) around
    /// the postcard of the [`FmuState`].
    pub fn serialize_state(&self, s: &FmuState) -> Result<Vec<u8>> {
        envelope::seal(GUID, STATE_FORMAT_VERSION, s)
    }

    /// Reads a blob of [`Instance::serialize_state`]; any mismatch or
    /// corruption is an error.
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<FmuState> {
        let s: FmuState = envelope::open(GUID, STATE_FORMAT_VERSION, bytes)?;
        let bad = |what: &str| {
            Error::invalid(
                "serialized FMU state",
                format!("{} bytes", bytes.len()),
                what.to_string(),
            )
        };
        if !s.time.is_finite() || !s.offset.is_finite() || s.offset > s.time {
            return Err(bad("finite times"));
        }
        if s.states.len() != state_count() {
            return Err(bad("one value per continuous state"));
        }
        // The values must be acceptable parameters.
        s.parameters.validate()?;
        s.settings.validate()?;
        Ok(s)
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

    /// A `blade_force` set while the built-in curve is on is ignored, and
    /// the first step that ignores it says so, once per instance; a driven
    /// instance says nothing.
    #[test]
    fn an_ignored_input_gives_one_warning_per_instance() {
        let mut fmu = Instance::new(None);
        fmu.setup_experiment(0.0, Some(17.0)).unwrap();
        fmu.state = State::InitializationMode;
        fmu.exit_initialization().unwrap();
        fmu.state = State::StepComplete;
        fmu.do_step(0.0, 1.0).unwrap();
        assert!(fmu.take_warnings().is_empty(), "nothing set, nothing said");
        fmu.set(VariableId::BladeForce.variable(), Scalar::Real(10.0))
            .unwrap();
        fmu.do_step(1.0, 1.0).unwrap();
        assert_eq!(fmu.take_warnings(), vec![IGNORED_INPUT_WARNING.to_string()]);
        assert!(IGNORED_INPUT_WARNING.contains("use_builtin_load_curve"));
        fmu.do_step(2.0, 1.0).unwrap();
        assert!(fmu.take_warnings().is_empty(), "once per instance");
        let mut driven = initialised(Interface::CoSimulation);
        driven
            .set(VariableId::BladeForce.variable(), Scalar::Real(10.0))
            .unwrap();
        driven.do_step(0.0, 1.0).unwrap();
        assert!(driven.take_warnings().is_empty());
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

    /// `patient_file` takes a built-in patient's name when no such file
    /// exists: "calibrated" runs the calibrated patient (its first step
    /// equals the library's with `Patient::calibrated()`, bit for bit, the
    /// default's, since it is the default, and differs from the old
    /// default's, "plausible-v1-faded"); an unknown name is refused at
    /// initialisation, naming the field and listing the built-in names.
    #[test]
    fn patient_file_accepts_a_built_in_patient_name() {
        let run = |name: &str| {
            let mut fmu = Instance::with_interface(None, Interface::CoSimulation);
            fmu.setup_experiment(0.0, Some(17.0)).unwrap();
            fmu.state = State::InitializationMode;
            for (id, v) in [
                (VariableId::UseBuiltinLoadCurve, Scalar::Boolean(false)),
                (VariableId::PatientFile, Scalar::String(name.to_string())),
            ] {
                fmu.set(id.variable(), v).unwrap();
            }
            fmu.exit_initialization().map(|()| {
                fmu.state = State::StepComplete;
                fmu.set(VariableId::BladeForce.variable(), Scalar::Real(20.0))
                    .unwrap();
                fmu.do_step(0.0, 1.0).unwrap();
                *fmu.model.as_ref().unwrap().outputs()
            })
        };
        let calibrated = run("calibrated").unwrap();
        let mut lib = Model::new(Patient::calibrated(), ModelParameters::default()).unwrap();
        assert_eq!(calibrated, *lib.step(1.0, 20.0).unwrap());
        assert_eq!(calibrated, run("default").unwrap());
        assert_ne!(calibrated.view_m, run("plausible-v1-faded").unwrap().view_m);
        let e = run("no-such-patient").unwrap_err().to_string();
        assert!(
            e.contains("patient_file") && e.contains("calibrated"),
            "{e}"
        );
    }

    /// The candidate effects of issue 11 through the FMU: each of
    /// `yeoh_c20` (221), `relaxation_strength` (222), `incisor_offset` (223)
    /// and `added_ligament_stiffness` (224) is set and read back by its
    /// variable and reaches the model's parameters; a value out of range is
    /// refused naming the variable (the parameter unchanged); with
    /// relaxation_strength > 0 a Model Exchange instance of material 2 has
    /// active states; with material 3 it does not initialise, the error
    /// naming relaxation_strength.
    #[test]
    fn candidate_effect_parameters_reach_the_model() {
        let values = [
            (VariableId::YeohC20, 221, 486.0, -1.0),
            (VariableId::RelaxationStrength, 222, 0.3, 1.5),
            (VariableId::IncisorOffset, 223, 0.002, 0.05),
            (VariableId::AddedLigamentStiffness, 224, 1e3, -1.0),
        ];
        let mut i = Instance::with_interface(None, Interface::ModelExchange);
        i.setup_experiment(0.0, None).unwrap();
        i.state = State::InitializationMode;
        for (id, vr, good, bad) in values {
            let var = id.variable();
            assert_eq!(id.value_reference(), vr);
            assert_eq!(i.get(var).unwrap(), Scalar::Real(0.0), "{}", var.name);
            let e = i.set(var, Scalar::Real(bad)).unwrap_err().to_string();
            assert!(e.contains(var.name), "{e}");
            i.set(var, Scalar::Real(good)).unwrap();
            assert_eq!(i.get(var).unwrap(), Scalar::Real(good), "{}", var.name);
        }
        i.exit_initialization().unwrap();
        let m = i.model.as_ref().unwrap();
        let p = m.parameters();
        assert_eq!(
            (
                p.yeoh_c20_pa,
                p.relaxation_strength,
                p.incisor_offset_m,
                p.added_ligament_stiffness_n_per_m
            ),
            (486.0, 0.3, 0.002, 1e3)
        );
        assert!(m.has_active_states());
        i.state = State::ContinuousTimeMode;
        i.set_time(6.0).unwrap();
        assert!(i.derivatives().unwrap().iter().any(|d| d.abs() > 0.0));

        let mut v = Instance::new(None);
        v.setup_experiment(0.0, Some(17.0)).unwrap();
        v.state = State::InitializationMode;
        v.set(VariableId::Material.variable(), Scalar::Integer(3))
            .unwrap();
        v.set(VariableId::RelaxationStrength.variable(), Scalar::Real(0.3))
            .unwrap();
        let e = v.exit_initialization().unwrap_err().to_string();
        assert!(e.contains("relaxation_strength"), "{e}");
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
    /// Blade friction under Co-Simulation: get/set state and a serialised
    /// state round trip re-step bit for bit; Model Exchange refuses it,
    /// naming the parameter.
    #[test]
    fn friction_states_restore_exactly_and_model_exchange_refuses_friction() {
        let mut i = Instance::with_interface(None, Interface::CoSimulation);
        i.setup_experiment(0.0, None).unwrap();
        i.state = State::InitializationMode;
        i.set(
            VariableId::BladeFrictionCoefficient.variable(),
            Scalar::Real(0.3),
        )
        .unwrap();
        i.set(
            VariableId::UseBuiltinLoadCurve.variable(),
            Scalar::Boolean(false),
        )
        .unwrap();
        i.exit_initialization().unwrap();
        i.state = State::StepComplete;
        let step = |i: &mut Instance, t: f64| {
            i.set(
                VariableId::BladeForce.variable(),
                Scalar::Real(3.0 * (t + 1.0)),
            )
            .unwrap();
            i.do_step(t, 1.0).unwrap();
            *i.model.as_ref().unwrap().outputs()
        };
        for k in 0..3 {
            step(&mut i, k as f64);
        }
        let s = i.get_state();
        let bytes = i.serialize_state(&s).unwrap();
        let reference: Vec<Outputs> = (3..6).map(|k| step(&mut i, k as f64)).collect();
        i.set_state(&s).unwrap();
        let again: Vec<Outputs> = (3..6).map(|k| step(&mut i, k as f64)).collect();
        assert_eq!(again, reference, "get/set state");
        let s2 = i.deserialize_state(&bytes).unwrap();
        i.set_state(&s2).unwrap();
        let again: Vec<Outputs> = (3..6).map(|k| step(&mut i, k as f64)).collect();
        assert_eq!(again, reference, "serialised state");

        let mut me = Instance::with_interface(None, Interface::ModelExchange);
        me.setup_experiment(0.0, None).unwrap();
        me.state = State::InitializationMode;
        me.set(
            VariableId::BladeFrictionCoefficient.variable(),
            Scalar::Real(0.3),
        )
        .unwrap();
        let e = me.exit_initialization().unwrap_err().to_string();
        assert!(e.contains("blade_friction_coefficient"), "{e}");
    }
}
