//! # laryngoscopy
//!
//! A quasi-static, finite-strain finite-element engine for nearly
//! incompressible soft tissue, and (in later modules) the model of the tongue
//! during rigid laryngoscopy of Rodrigues, Gillies and Charters, packaged as
//! an FMI 2.0 unit.
//!
//! ## Layout
//! * [`mesh`] — hexahedral meshes, node and face sets, structured mapped blocks;
//! * [`element`] — trilinear hexahedron, Gauss quadrature, Q1/P0 kernel;
//! * [`material`] — the constitutive trait and its models;
//! * [`problem`] — constraints, loads, springs, rigid bodies, interactions;
//! * [`solver`] — assembly into a fixed pattern, Newton-Raphson, load stepping;
//! * [`linsolve`] — faer sparse Cholesky / LU with symbolic reuse;
//! * [`rigid`] — rigid bodies rotating about a pivot;
//! * [`block`] — the "tongue block" benchmark; [`cli`], [`bench`].

// Index loops mirror the index notation of the equations in the kernels.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod anatomy;
pub mod bench;
pub mod block;
pub mod cli;
pub mod contact;
pub mod element;
pub mod error;
pub mod fmi2;
pub mod linsolve;
pub mod loading;
pub mod material;
pub mod mesh;
pub mod model;
pub mod model_exchange;
pub mod package;
pub mod problem;
pub mod rigid;
pub mod solver;
pub mod study;
pub mod view;
pub mod vtu;

pub use error::{Error, Result};
