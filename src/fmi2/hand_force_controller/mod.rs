//! The `HandForceController` unit (model identifier `HandForceController`,
//! Co-Simulation only): the anaesthetist's hand of [`crate::controller`] as
//! an FMU. Its variables ([`variables`]), model description
//! ([`model_description`]) and instance ([`instance`]), and its [`Unit`]
//! implementation for the generic layer. The same shared object serves it
//! and the laryngoscopy unit, by GUID ([`crate::fmi2::units`]).

pub mod instance;
pub mod model_description;
pub mod variables;

use crate::error::{Error, Result};
use crate::fmi2::generic::unit::UnitState;
use crate::fmi2::generic::{BaseType, State, Unit, UnitType};
use crate::model::Scalar;
use instance::{variable, FmuState, Instance};
use std::any::Any;

/// The unit in the registry.
pub const UNIT: UnitType = UnitType {
    name: model_description::MODEL_IDENTIFIER,
    guid: model_description::GUID,
    co_simulation: true,
    model_exchange: false,
    instantiate: |_, _| Box::new(Instance::new()),
};

fn own_state(s: &(dyn Any + Send)) -> Result<&FmuState> {
    s.downcast_ref::<FmuState>().ok_or_else(|| {
        Error::invalid(
            "FMUstate",
            "a state of another unit",
            "a state of the HandForceController unit",
        )
    })
}

impl Unit for Instance {
    fn reset(&mut self) {
        *self = Instance::new();
    }
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        Instance::setup_experiment(self, start, stop)
    }
    fn exit_initialization(&mut self) -> Result<()> {
        Instance::exit_initialization(self)
    }
    fn time(&self) -> f64 {
        Instance::time(self)
    }
    fn get(&mut self, base: BaseType, vr: u32) -> Result<Scalar> {
        Instance::get(self, variable(base, vr)?)
    }
    fn set(&mut self, base: BaseType, vr: u32, value: Scalar, state: State) -> Result<()> {
        Instance::set(self, variable(base, vr)?, value, state)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        Instance::do_step(self, t, h)
    }
    fn get_state(&self) -> Result<UnitState> {
        Ok(Box::new(Instance::get_state(self)))
    }
    fn set_state(&mut self, s: &(dyn Any + Send)) -> Result<bool> {
        let was = self.is_initialised();
        Instance::set_state(self, own_state(s)?)?;
        Ok(!was && self.is_initialised())
    }
    fn serialize_state(&self, s: &(dyn Any + Send)) -> Result<Vec<u8>> {
        Instance::serialize_state(self, own_state(s)?)
    }
    fn deserialize_state(&self, bytes: &[u8]) -> Result<UnitState> {
        Ok(Box::new(Instance::deserialize_state(self, bytes)?))
    }
}
