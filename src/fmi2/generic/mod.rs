//! The generic FMI 2.0 layer, apart from each unit (after the split of the
//! Reference FMUs between their generic `fmi2Functions.c` and each model's
//! `model.c`): the C types ([`types`]), the state machine and the mask of
//! states each function may be called in (here), logging ([`logging`]),
//! the FMU-state envelope ([`envelope`]), the component behind
//! `fmi2Component` with the `call` wrapper, the one mapping of
//! [`crate::Error`] to fmi2Status and the pointer conversions
//! ([`component`]), the [`unit::Unit`] trait of what each unit
//! provides, and the model description of a unit as data with the one
//! `modelDescription.xml` generator ([`description`]: the
//! [`description::Variable`] row, [`description::UnitDescription`],
//! [`description::model_description_xml`]). The 44 exported functions ([`crate::fmi2::shell`]) are written
//! once against these.

pub mod component;
pub mod description;
pub mod envelope;
pub mod logging;
pub mod types;
pub mod unit;

pub use unit::{BaseType, Unit, UnitType};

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

    /// The state after initialisation (and after a restored initialised
    /// FMU state) of `interface`.
    pub const fn stepping(interface: Interface) -> State {
        match interface {
            Interface::CoSimulation => State::StepComplete,
            Interface::ModelExchange => State::EventMode,
        }
    }
}

/// The masks of the states in which each function may be called.
pub mod mask {
    use super::State;
    /// Instantiated.
    pub const I: u8 = State::Instantiated.bit();
    /// Initialization mode.
    pub const N: u8 = State::InitializationMode.bit();
    /// Step complete (Co-Simulation).
    pub const S: u8 = State::StepComplete.bit();
    /// Terminated.
    pub const T: u8 = State::Terminated.bit();
    /// Error.
    pub const E: u8 = State::Error.bit();
    /// Event mode (Model Exchange).
    pub const EV: u8 = State::EventMode.bit();
    /// Continuous-time mode (Model Exchange).
    pub const CT: u8 = State::ContinuousTimeMode.bit();
    /// Every state but Fatal.
    pub const ANY_BUT_FATAL: u8 = I | N | S | T | E | EV | CT;
    /// The getters' states.
    pub const GETTERS: u8 = N | S | T | E | EV | CT;
    /// The setters' states.
    pub const SETTERS: u8 = I | N | S | EV | CT;
}
