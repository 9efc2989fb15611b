//! Properties over random inputs (proptest): physical invariants of random links and
//! scenarios, `--set` edits of scenarios, and random valid runs that must never panic.
//!
//! The regression files sit beside each module's source (`tests/properties/*.proptest-regressions`):
//! proptest finds no `lib.rs`/`main.rs` above `tests/` and so keeps them next to the file that
//! holds the `proptest!` block.

mod common;

#[path = "properties/fuzz_run.rs"]
mod fuzz_run;
#[path = "properties/invariants.rs"]
mod invariants;
#[path = "properties/scenario_props.rs"]
mod scenario_props;
