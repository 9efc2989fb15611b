//! flexlink: simulator of single-link flexible robot arms.
//!
//! The crate follows the data (see `STYLE.md`):
//! [`scenario`] (TOML schema, defaults, validation, `--set`) -> [`beam`] (section properties,
//! the four beam theories) -> [`modes`] (frequency equations, shapes, modal integrals) with the
//! independent finite-element cross-check in [`fem`] -> [`model`] (the assembled modal system of
//! each model) -> [`fractional`] (weights, fast history convolution) and [`integrate`] (steppers)
//! -> [`output`] (CSV, JSON, progress). [`poles`] finds the closed-loop poles of `eb-fractional`
//! without the state space.
#![warn(missing_docs)]

pub mod beam;
pub mod fem;
pub mod fractional;
pub mod integrate;
pub mod metrics;
pub mod model;
pub mod modes;
pub mod output;
pub mod plot;
pub mod poles;
pub mod progress;
pub mod quadrature;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sweep;
