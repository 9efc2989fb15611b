//! The binary and its outputs (SPEC.md): the command-line contract, `modes`, `simulate`,
//! `sweep`, `statespace`, `frf`, the `--plot` SVGs, and the golden outputs recorded before the
//! restructuring of issue 11 (the regression guard).

mod common;

#[path = "cli/audit12.rs"]
mod audit12;
#[path = "cli/contract.rs"]
mod contract;
#[path = "cli/control.rs"]
mod control;
#[path = "cli/control_fractional.rs"]
mod control_fractional;
#[path = "cli/control_poles.rs"]
mod control_poles;
#[path = "cli/control_timoshenko.rs"]
mod control_timoshenko;
#[path = "cli/estimate.rs"]
mod estimate;
#[path = "cli/fidelity.rs"]
mod fidelity;
#[path = "cli/fit.rs"]
mod fit;
#[path = "cli/golden.rs"]
mod golden;
#[path = "cli/layers.rs"]
mod layers;
#[path = "cli/modes.rs"]
mod modes;
#[path = "cli/plot.rs"]
mod plot;
#[path = "cli/poles.rs"]
mod poles;
#[path = "cli/rotating.rs"]
mod rotating;
#[path = "cli/rotating_control.rs"]
mod rotating_control;
#[path = "cli/shards.rs"]
mod shards;
#[path = "cli/simulate.rs"]
mod simulate;
#[path = "cli/statespace.rs"]
mod statespace;
#[path = "cli/statespace_approx.rs"]
mod statespace_approx;
#[path = "cli/stream.rs"]
mod stream;
#[path = "cli/ux.rs"]
mod ux;
