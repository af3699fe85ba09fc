//! # laryngoscopy
//!
//! A finite-element model of the tongue compressed by a rigid laryngoscope
//! blade, after Rodrigues, Gillies and Charters, *A biomechanical model of
//! the upper airways for simulating laryngoscopy*, predicting how much of
//! the vocal cords an anaesthetist sees, and its FMI 2.0 unit.
//!
//! ## Layers
//! The folders are the layers. Each depends only on those above it in this
//! list, never on one below:
//!
//! 1. [`engine`] — the finite-element engine: reference cell, mesh, element,
//!    materials, problem definition, rigid bodies, contact, surface loads,
//!    assembly into a fixed pattern, the non-linear solver, sparse linear
//!    algebra, the tongue block and ParaView output. It knows nothing of
//!    tongues or FMI.
//! 2. [`model`] — the laryngoscopy model on the engine: the patient
//!    ([`model::anatomy`]), the load curves ([`model::loading`]), the view of
//!    the cords ([`model::view`]), the safe, pointer-free [`model::Model`] and
//!    its Model Exchange form ([`model::exchange`]).
//!    Beside it, [`controller`] — the anaesthetist's hand: a view-seeking PI
//!    force controller with a rate-limited neuromuscular lag, a plain type
//!    on nothing but [`error`] (no FMI, no finite elements).
//! 3. [`fmi2`] — the FMI 2.0 interface of the model and of the controller
//!    (two units of one shared object): the C functions, the state machine,
//!    the variable tables and the `modelDescription.xml`s.
//! 4. The `larynx` binary (`src/bin/larynx/`) — the command line, the
//!    benchmarks, the study runner, the FMU packager and the figures. It is
//!    not part of this library, so none of its code (clap, the benchmark
//!    harness and its Python environments, plotting) is in the shared object
//!    that ships inside the FMU.
//!
//! [`error`] is shared by the three library layers: one typed [`Error`],
//! mapped once to `fmi2Status` ([`fmi2`]) and once to exit codes (the binary).

// Index loops mirror the index notation of the equations in the kernels.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod controller;
pub mod engine;
pub mod error;
pub mod fmi2;
pub mod model;

pub use error::{Error, Result};
