//! How the binary fails (SPEC.md exit codes): bad scenarios refused with their key and
//! position, unwritable outputs, interrupted runs, runs that must terminate.

mod common;

#[path = "failures/bad_scenarios.rs"]
mod bad_scenarios;
#[path = "failures/runs.rs"]
mod runs;
#[path = "failures/safety.rs"]
mod safety;
