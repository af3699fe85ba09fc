//! One `HandForceController` instance: the values of its variables (the
//! input `view`, the declared [`ControllerSettings`]), the experiment's
//! times, and the [`HandForceController`] built at
//! `fmi2ExitInitializationMode`; its FMU state. No `unsafe`, no panic on
//! any input: every accessor returns an error.

use super::model_description::GUID;
use super::variables::{
    by_value_reference, BaseType, Causality, ControllerSettings, Variability, Variable, VariableId,
    VARIABLES, VIEW,
};
use crate::controller::{self, HandForceController};
use crate::error::{Error, Result};
use crate::fmi2::generic::envelope;
use crate::fmi2::generic::State;
use crate::fmi2::laryngoscopy::instance::TIME_TOLERANCE;
use crate::model::{Scalar, Value};
use serde::{Deserialize, Serialize};

/// Version of this unit's FMU-state payload (1: postcard of [`FmuState`]).
pub const STATE_FORMAT_VERSION: u32 = 1;

/// A copy of an instance's mutable state (`fmi2GetFMUstate`), the payload
/// of the FMU-state envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FmuState {
    settings: ControllerSettings,
    view: f64,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    /// The controller's state, once initialised.
    controller: Option<controller::State>,
}

/// One FMU instance.
#[derive(Debug, Clone)]
pub struct Instance {
    settings: ControllerSettings,
    view: f64,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    controller: Option<HandForceController>,
}

impl Default for Instance {
    fn default() -> Self {
        Self::new()
    }
}

/// A variable of base type `base` with value reference `vr`, or an error
/// naming the value reference.
pub fn variable(base: BaseType, vr: u32) -> Result<&'static Variable> {
    by_value_reference(base, vr).ok_or_else(|| {
        let other = VARIABLES.iter().find(|v| v.value_reference == vr);
        crate::fmi2::generic::unit::unknown_value_reference(
            base,
            vr,
            other.map(|v| (v.name, v.base_type())),
        )
    })
}

fn start_view() -> f64 {
    match VIEW.start {
        Value::Real(x) => x,
        _ => 0.0,
    }
}

impl Instance {
    /// A new instance with the start values.
    pub fn new() -> Self {
        Self {
            settings: ControllerSettings::default(),
            view: start_view(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            controller: None,
        }
    }

    /// Whether initialisation has ended.
    pub fn is_initialised(&self) -> bool {
        self.controller.is_some()
    }

    /// Communication time.
    pub fn time(&self) -> f64 {
        self.time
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
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: the controller at its start (an
    /// `initial_force` above `force_limit` is an error naming it).
    pub fn exit_initialization(&mut self) -> Result<()> {
        self.controller = Some(HandForceController::new(self.settings.parameters())?);
        self.time = self.start_time;
        Ok(())
    }

    /// The controller, or (before the end of initialisation) the one the
    /// current values would start.
    fn current(&self) -> Result<HandForceController> {
        match self.controller {
            Some(c) => Ok(c),
            None => HandForceController::new(self.settings.parameters()),
        }
    }

    /// `fmi2Get*` of `var`.
    pub fn get(&self, var: &'static Variable) -> Result<Scalar> {
        match var.causality {
            Causality::Input => Ok(Scalar::Real(self.view)),
            Causality::Parameter => self
                .settings
                .get(var.name)
                .ok_or_else(|| Error::invalid(var.name, "its value", "a declared parameter")),
            _ => {
                let o = self.current()?.outputs(self.view)?;
                Ok(match var.id {
                    VariableId::BladeForce => Scalar::Real(o.blade_force),
                    VariableId::ForceDemand => Scalar::Real(o.force_demand),
                    VariableId::ViewError => Scalar::Real(o.view_error),
                    VariableId::AtForceLimit => Scalar::Boolean(o.at_force_limit),
                    _ => {
                        return Err(Error::invalid(
                            var.name,
                            "its value",
                            "a variable with a value",
                        ))
                    }
                })
            }
        }
    }

    /// `fmi2Set*` of `var` in the FMI state `state` (checked against its
    /// declaration; unchanged on error).
    pub fn set(&mut self, var: &'static Variable, value: Scalar, state: State) -> Result<()> {
        match var.causality {
            Causality::Input => {
                VIEW.check(&value)?;
                if let Scalar::Real(x) = value {
                    self.view = x;
                }
                Ok(())
            }
            Causality::Parameter => {
                let initialising = matches!(state, State::Instantiated | State::InitializationMode);
                if !initialising && var.variability != Variability::Tunable {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "no change after initialisation (variability fixed)",
                    ));
                }
                let mut settings = self.settings.clone();
                if !settings.set(var.name, &value)? {
                    return Err(Error::invalid(
                        var.name,
                        "a new value",
                        "a declared parameter",
                    ));
                }
                if let Some(c) = self.controller.as_mut() {
                    c.set_parameters(settings.parameters())?;
                }
                self.settings = settings;
                Ok(())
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

    /// `fmi2DoStep`: from the instance time `t` by `h` ≥ 0 with the view
    /// held (a zero-length step changes nothing).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if !((t - self.time).abs() <= tol) {
            return Err(Error::invalid(
                "currentCommunicationPoint",
                t,
                format!("the instance time {}", self.time),
            ));
        }
        if !(h >= 0.0 && h.is_finite()) {
            return Err(Error::invalid(
                "communicationStepSize",
                h,
                "a finite step ≥ 0",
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
        let c = self.controller.as_mut().ok_or_else(|| {
            Error::NotInitialised("no controller: initialisation has not finished".into())
        })?;
        c.step(self.view, h)?;
        self.time = t_end;
        Ok(())
    }

    /// `fmi2GetFMUstate`.
    pub fn get_state(&self) -> FmuState {
        FmuState {
            settings: self.settings.clone(),
            view: self.view,
            start_time: self.start_time,
            stop_time: self.stop_time,
            time: self.time,
            controller: self.controller.map(|c| c.state()),
        }
    }

    /// `fmi2SetFMUstate` (checked; unchanged on error).
    pub fn set_state(&mut self, s: &FmuState) -> Result<()> {
        s.settings.validate()?;
        VIEW.check(&Scalar::Real(s.view))?;
        if !(s.start_time.is_finite() && s.time.is_finite() && s.time >= s.start_time) {
            return Err(Error::invalid(
                "FMU state",
                s.time,
                "finite times, the time ≥ the start time",
            ));
        }
        let controller = match (s.controller, self.is_initialised()) {
            (Some(c), _) => Some(HandForceController::with_state(s.settings.parameters(), c)?),
            (None, false) => None,
            (None, true) => {
                return Err(Error::invalid(
                    "FMU state",
                    "a state taken before initialisation",
                    "a state taken after fmi2ExitInitializationMode",
                ))
            }
        };
        *self = Self {
            settings: s.settings.clone(),
            view: s.view,
            start_time: s.start_time,
            stop_time: s.stop_time,
            time: s.time,
            controller,
        };
        Ok(())
    }

    /// `fmi2SerializeFMUstate`: the envelope of `s`.
    pub fn serialize_state(&self, s: &FmuState) -> Result<Vec<u8>> {
        envelope::seal(GUID, STATE_FORMAT_VERSION, s)
    }

    /// `fmi2DeSerializeFMUstate` (the content is checked by
    /// [`Instance::set_state`]).
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<FmuState> {
        envelope::open(GUID, STATE_FORMAT_VERSION, bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(name: &str) -> &'static Variable {
        super::super::variables::by_name(name).unwrap()
    }

    #[test]
    fn tunable_and_fixed_parameters_and_state_round_trip() {
        let mut i = Instance::new();
        i.setup_experiment(0.0, None).unwrap();
        i.set(
            var("initial_force"),
            Scalar::Real(60.0),
            State::InitializationMode,
        )
        .unwrap();
        let e = i.exit_initialization().unwrap_err().to_string();
        assert!(e.contains("`initial_force`"), "{e}");
        i.set(
            var("initial_force"),
            Scalar::Real(5.0),
            State::InitializationMode,
        )
        .unwrap();
        i.exit_initialization().unwrap();
        i.set(var("view"), Scalar::Real(-0.01), State::StepComplete)
            .unwrap();
        i.do_step(0.0, 0.5).unwrap();
        let s = i.get_state();
        i.do_step(0.5, 0.5).unwrap();
        let a = i.get(var("blade_force")).unwrap();
        i.set_state(&s).unwrap();
        let blob = i.serialize_state(&s).unwrap();
        assert_eq!(i.deserialize_state(&blob).unwrap(), s);
        i.do_step(0.5, 0.5).unwrap();
        assert_eq!(i.get(var("blade_force")).unwrap(), a);
        // fixed after initialisation, tunable at a communication point
        assert!(i
            .set(var("force_limit"), Scalar::Real(40.0), State::StepComplete)
            .is_err());
        i.set(var("target_view"), Scalar::Real(0.02), State::StepComplete)
            .unwrap();
        assert_eq!(i.get(var("view_error")).unwrap(), Scalar::Real(0.02 + 0.01));
        // out of range, NaN: refused naming the variable, unchanged
        for (name, x) in [
            ("target_view", 0.06),
            ("view", f64::NAN),
            ("integral_gain", -1.0),
        ] {
            let e = i
                .set(var(name), Scalar::Real(x), State::StepComplete)
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("`{name}`")), "{e}");
        }
        assert_eq!(i.get(var("view")).unwrap(), Scalar::Real(-0.01));
        // zero-length steps
        let before = i.get_state();
        i.do_step(1.0, 0.0).unwrap();
        assert_eq!(i.get_state(), before);
        assert!(i.do_step(1.0, -0.1).is_err());
        assert!(i.do_step(2.0, 0.1).is_err(), "not the instance time");
    }
}
