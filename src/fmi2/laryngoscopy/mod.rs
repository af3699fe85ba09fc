//! The laryngoscopy unit (model identifier `Laryngoscopy`): its variables
//! ([`variables`]), FMU-only settings ([`settings`]), model description
//! ([`model_description`]) and instance ([`instance`]), and its
//! [`Unit`] implementation for the generic
//! layer.

pub mod instance;
pub mod model_description;
pub mod settings;
pub mod variables;

use crate::error::{Error, Result};
use crate::fmi2::generic::unit::UnitState;
use crate::fmi2::generic::{BaseType, State, Unit, UnitType};
use crate::model::Scalar;
use instance::{variable, FmuState, Instance};
use std::any::Any;

/// The laryngoscopy unit in the registry.
pub const UNIT: UnitType = UnitType {
    name: "Laryngoscopy",
    guid: model_description::GUID,
    co_simulation: true,
    model_exchange: true,
    instantiate: |interface, resources| Box::new(Instance::with_interface(resources, interface)),
};

fn own_state(s: &(dyn Any + Send)) -> Result<&FmuState> {
    s.downcast_ref::<FmuState>().ok_or_else(|| {
        Error::invalid(
            "FMUstate",
            "a state of another unit",
            "a state of the Laryngoscopy unit",
        )
    })
}

impl Unit for Instance {
    fn reset(&mut self) {
        Instance::reset(self);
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
        self.state = state;
        Instance::set(self, variable(base, vr)?, value)
    }
    fn take_warnings(&mut self) -> Vec<String> {
        Instance::take_warnings(self)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        Instance::do_step(self, t, h)
    }
    fn directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        seed: &[f64],
    ) -> Result<Vec<f64>> {
        self.directional_derivative_by_reference(unknown, known, seed)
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
    fn state_count(&self) -> usize {
        crate::model::exchange::state_count()
    }
    fn set_time(&mut self, t: f64) -> Result<()> {
        Instance::set_time(self, t)
    }
    fn continuous_states(&self) -> Result<Vec<f64>> {
        Ok(Instance::continuous_states(self))
    }
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        Instance::set_continuous_states(self, x)
    }
    fn derivatives(&mut self) -> Result<Vec<f64>> {
        Instance::derivatives(self)
    }
    fn nominals(&self) -> Result<Vec<f64>> {
        Ok(Instance::nominals(self))
    }
}
