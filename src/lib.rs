//! flexlink: simulator of single-link flexible robot arms.
//!
//! The crate follows the data (see `STYLE.md`):
//! [`scenario`] (TOML schema, defaults, validation, `--set`) -> [`beam`] (section properties,
//! the four beam theories), [`joint`] (the joint law `T_j = tau - c theta - d D^alpha theta`)
//! and [`input`] (the input signals) -> [`modes`] (frequency equations, shapes, modal
//! integrals) with the independent finite-element cross-check in [`fem`] -> [`model`] (the
//! assembled modal system of each model) -> [`fractional`] (weights, fast history convolution)
//! and [`integrate`] (steppers) -> [`arm`] (the one model interface: simulate, outputs, poles,
//! transfer function, state space) built by [`build`] (the only Scenario -> physics
//! translation) -> [`run`] / [`sweep`] -> [`output`] (CSV, JSON, progress). [`poles`] finds
//! the closed-loop poles of `eb-fractional` as zeros of its characteristic function.
#![warn(missing_docs)]

pub mod arm;
pub mod beam;
pub mod build;
pub mod fem;
pub mod fractional;
pub mod input;
pub mod integrate;
pub mod joint;
pub mod metrics;
pub mod model;
pub mod modes;
pub mod output;
pub mod plot;
pub mod poles;
pub mod progress;
pub mod quadrature;
pub mod run;
pub mod sanity;
pub mod scenario;
pub mod sweep;
