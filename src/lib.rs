//! flexlink: simulator of single-link flexible robot arms, as a library. The `flexlink` binary
//! is a thin shell over it (`src/main.rs`, `src/commands.rs`).
//!
//! # Crate map
//!
//! Layers point down only: each module uses the ones below it, never one above.
//!
//! | layer | modules | what it holds |
//! |---|---|---|
//! | schema | [`scenario`] | TOML schema, defaults, validation by table, `--set`, errors with their location |
//! | physics parts | [`beam`], [`joint`], [`input`] | section properties and the four beam theories; the joint law `T_j = tau - c theta - d D^alpha theta` and its impedance `c + d s^alpha`; the input signals |
//! | modes | [`modes`], [`fem`], [`quadrature`] | frequency equations, shapes, modal integrals; the independent finite-element cross-check |
//! | models | [`model`], [`poles`] | the assembled modal system of each model (MODEL.md sections 2, 3); closed-loop poles as zeros of the characteristic function |
//! | numerics | [`fractional`], [`integrate`], [`exact`] | Grunwald-Letnikov / trapezoidal weights, history convolution; the steppers; eb-fractional's step-free exact response |
//! | interface | [`arm`], [`build`] | the one model interface ([`arm::Arm`]: simulate, outputs, poles, transfer function, state space) and the only Scenario -> physics builder |
//! | runs | [`run`], [`estimate`], [`convergence`], [`sweep`], [`metrics`] | one run of a scenario, its error estimate and modal-truncation note, parameter sweeps, metrics |
//! | output | [`output`], [`plot`], [`progress`] | every column set defined once, one exporter per format, atomic files, SVG, progress as an observer |
//! | fitting | [`fit`] | `flexlink fit`: measured data, bounded Levenberg-Marquardt over scenario keys, standard errors, its files |
//!
//! # Example
//!
//! A scenario written in code, simulated, its tip deflection read:
//!
//! ```
//! use flexlink::arm::Output;
//! use flexlink::integrate::NoObserver;
//! use flexlink::scenario::{load, Source};
//!
//! let text = r#"
//!     version = 1
//!     model = "eb-fractional"
//!     name = "my-arm"
//!     [beam]
//!     length = 0.96
//!     density = 2710.0
//!     youngs_modulus = 70.0e9
//!     area = 6.08332e-5
//!     second_moment = 1.2978e-11
//!     [tip]
//!     mass = 0.2
//!     [joint]
//!     stiffness = 2.0
//!     damping = 0.5
//!     order = 0.5
//!     [input]
//!     kind = "step"
//!     amplitude = 0.1
//!     [simulation]
//!     duration = 0.2
//!     step = 1.0e-4
//! "#;
//! let source = Source { text: text.to_owned(), path: None };
//! let scn = load(&source, &["joint.stiffness=4.0".to_owned()])?;
//! let sim = flexlink::build::simulation(&scn)?;
//! let series = sim.run(&mut NoObserver)?;
//! let deflection = series.output(Output::TipDeflection);
//! let peak = deflection.iter().fold(0.0_f64, |a, w| a.max(w.abs()));
//! assert!(peak > 0.0 && peak < 0.1, "a 0.1 N m step bends a 0.96 m link by millimetres");
//! println!("{}: peak tip deflection {peak:.3e} m by {}", scn.name, sim.options.method.name());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `examples/tip_deflection.rs` is the same as a program (`cargo run --example tip_deflection`).
#![warn(missing_docs)]

pub mod arm;
pub mod beam;
pub mod build;
pub mod control;
pub mod convergence;
pub mod estimate;
pub mod exact;
pub mod fem;
pub mod fit;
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
