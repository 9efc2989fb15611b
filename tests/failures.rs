//! How the binary fails (SPEC.md exit codes): bad scenarios refused with their key and
//! position, unwritable outputs, interrupted runs, runs that must terminate.

mod common;

#[path = "failures/bad_scenarios.rs"]
mod bad_scenarios;
#[path = "failures/fault_injection.rs"]
mod fault_injection;
#[path = "failures/files.rs"]
mod files;
#[path = "failures/fit.rs"]
mod fit;
#[path = "failures/loop_energy.rs"]
mod loop_energy;
#[path = "failures/memory.rs"]
mod memory;
#[path = "failures/reliab.rs"]
mod reliab;
#[path = "failures/review.rs"]
mod review;
#[path = "failures/runs.rs"]
mod runs;
#[path = "failures/safety.rs"]
mod safety;
#[path = "failures/sweeps.rs"]
mod sweeps;
