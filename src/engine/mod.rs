//! The finite-element engine: a quasi-static, finite-strain solver for
//! nearly incompressible soft tissue. It knows nothing of the tongue.
//!
//! * [`reference_cell`] — the isoparametric cube: node coordinates, faces,
//!   trilinear shape functions, Gauss quadrature; the bilinear face shape
//!   functions and the face Gauss rule;
//! * [`mesh`] — hexahedral meshes, node and face sets, structured mapped blocks;
//! * [`element`] — the hex8 element geometry and its Q1/P0 kernel;
//! * [`material`] — the constitutive trait and its models;
//! * [`problem`] — constraints, loads, springs, rigid bodies, interactions;
//! * [`rigid`] — rigid bodies rotating about a pivot;
//! * [`contact`] — penalty contact with rigid surfaces, frictionless or with
//!   regularised Coulomb friction;
//! * [`surface`] — pressure (dead and follower) and traction kernels on one
//!   quad face;
//! * [`assembly`] — equation numbering, the fixed sparsity pattern and its
//!   slot maps, the element loop (serial or threaded), loads and
//!   interactions into the pattern;
//! * [`solver`] — the nonlinear solver: Newton-Raphson and BFGS, line
//!   search, increment cutting, transactions, linear response;
//! * [`linsolve`] — faer sparse Cholesky / LU, symbolic analysis once;
//! * [`block`] — the "tongue block", the engine's reference problem;
//! * [`vtu`] — ParaView output.

pub mod assembly;
pub mod block;
pub mod contact;
pub mod element;
pub mod linsolve;
pub mod material;
pub mod mesh;
pub mod problem;
pub mod reference_cell;
pub mod rigid;
pub mod solver;
pub mod surface;
pub mod vtu;
