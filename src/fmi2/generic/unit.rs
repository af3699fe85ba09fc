//! What each unit provides to the generic layer: the [`Unit`] trait of an
//! instance, and the [`UnitType`] entry of a unit in the registry
//! ([`crate::fmi2::units::UNITS`]) by which `fmi2Instantiate` dispatches on
//! the GUID.
//!
//! A unit implements its variables (get and set by value reference, the
//! values checked against their declarations), initialisation, the step,
//! and its FMU state (a serde type inside the generic envelope); the Model
//! Exchange functions and directional derivatives are optional
//! capabilities (by default fmi2Error, "not supported", logged).

use super::{Interface, State};
use crate::error::{Error, Result};
use crate::model::Scalar;
use std::any::Any;
use std::path::PathBuf;

/// The `fmi2Get*`/`fmi2Set*` family through which a variable is accessed
/// (an Enumeration is read and written with `fmi2GetInteger` and
/// `fmi2SetInteger`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BaseType {
    /// `fmi2Real`: `fmi2GetReal`, `fmi2SetReal`.
    Real,
    /// `fmi2Integer`: `fmi2GetInteger`, `fmi2SetInteger` (Integer and
    /// Enumeration variables).
    Integer,
    /// `fmi2Boolean`: `fmi2GetBoolean`, `fmi2SetBoolean`.
    Boolean,
    /// `fmi2String`: `fmi2GetString`, `fmi2SetString`.
    String,
}

/// The error of a value reference that names no variable of type `base`:
/// `other` is the name and type of the unit's variable of another type with
/// that value reference, if there is one. Every unit's lookup by value
/// reference reports through this.
pub fn unknown_value_reference(base: BaseType, vr: u32, other: Option<(&str, BaseType)>) -> Error {
    match other {
        Some((name, other_base)) => Error::invalid(
            "value reference",
            vr,
            format!(
                "a {base:?} variable (value reference {vr} is `{name}`, of type {other_base:?})"
            ),
        ),
        None => Error::invalid(
            "value reference",
            vr,
            format!("a value reference of the model (no {base:?} variable has it)"),
        ),
    }
}

/// An FMU state of some unit, behind `fmi2FMUstate` (each unit downcasts
/// its own type).
pub type UnitState = Box<dyn Any + Send>;

fn unsupported<T>(what: &str) -> Result<T> {
    Err(Error::Unsupported(format!(
        "{what} is not supported by this FMU"
    )))
}

/// One instance of a unit, as the generic layer drives it. The generic
/// layer owns the FMI state machine and checks each call's state before
/// calling these.
pub trait Unit: Send {
    /// `fmi2Reset`: the start values, no model.
    fn reset(&mut self);
    /// `fmi2SetupExperiment`.
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()>;
    /// `fmi2ExitInitializationMode`.
    fn exit_initialization(&mut self) -> Result<()>;
    /// The current (communication or Model Exchange) time.
    fn time(&self) -> f64;
    /// `fmi2Get*`: the value of the variable of type `base` with value
    /// reference `vr`.
    fn get(&mut self, base: BaseType, vr: u32) -> Result<Scalar>;
    /// `fmi2Set*`: sets the variable of type `base` with value reference
    /// `vr` (checked; unchanged on error); `state` is the FMI state.
    fn set(&mut self, base: BaseType, vr: u32, value: Scalar, state: State) -> Result<()>;
    /// Warnings of the last call (something asked for and not done as
    /// asked, e.g. an input that is ignored): the generic layer logs each
    /// (status fmi2Warning, category logStatusWarning) and returns
    /// fmi2Warning instead of fmi2OK.
    fn take_warnings(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// `fmi2DoStep` (Co-Simulation).
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let _ = (t, h);
        unsupported("fmi2DoStep")
    }
    /// `fmi2GetDirectionalDerivative`.
    fn directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        seed: &[f64],
    ) -> Result<Vec<f64>> {
        let _ = (unknown, known, seed);
        unsupported("fmi2GetDirectionalDerivative")
    }
    /// `fmi2GetFMUstate`.
    fn get_state(&self) -> Result<UnitState>;
    /// `fmi2SetFMUstate`; `Ok(true)` when the restored state is initialised
    /// and the instance was not (the FMI state moves to stepping).
    fn set_state(&mut self, state: &(dyn Any + Send)) -> Result<bool>;
    /// `fmi2SerializeFMUstate`: the envelope of the state.
    fn serialize_state(&self, state: &(dyn Any + Send)) -> Result<Vec<u8>>;
    /// `fmi2DeSerializeFMUstate`.
    fn deserialize_state(&self, bytes: &[u8]) -> Result<UnitState>;
    /// Model Exchange: the number of continuous states.
    fn state_count(&self) -> usize {
        0
    }
    /// Model Exchange: `fmi2SetTime`.
    fn set_time(&mut self, t: f64) -> Result<()> {
        let _ = t;
        unsupported("fmi2SetTime")
    }
    /// Model Exchange: `fmi2GetContinuousStates`.
    fn continuous_states(&self) -> Result<Vec<f64>> {
        Ok(Vec::new())
    }
    /// Model Exchange: `fmi2SetContinuousStates`.
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        let _ = x;
        unsupported("fmi2SetContinuousStates")
    }
    /// Model Exchange: `fmi2GetDerivatives`.
    fn derivatives(&mut self) -> Result<Vec<f64>> {
        Ok(Vec::new())
    }
    /// Model Exchange: `fmi2GetNominalsOfContinuousStates`.
    fn nominals(&self) -> Result<Vec<f64>> {
        Ok(Vec::new())
    }
}

/// A unit of the registry: its GUID, name, interfaces and constructor.
#[derive(Clone, Copy)]
pub struct UnitType {
    /// The model name (for messages).
    pub name: &'static str,
    /// The GUID of its `modelDescription.xml`.
    pub guid: &'static str,
    /// Co-Simulation is supported.
    pub co_simulation: bool,
    /// Model Exchange is supported.
    pub model_exchange: bool,
    /// A new instance with the start values.
    pub instantiate: fn(Interface, Option<PathBuf>) -> Box<dyn Unit>,
}

impl std::fmt::Debug for UnitType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UnitType")
            .field("name", &self.name)
            .field("guid", &self.guid)
            .finish()
    }
}
