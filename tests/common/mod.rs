//! Helpers shared by the test crates (`tests/cli.rs`, `tests/physics.rs`, `tests/properties.rs`,
//! `tests/failures.rs`), each defined once:
//!
//! * [`bin`]: running the `flexlink` binary, the shipped scenarios;
//! * [`files`]: folder snapshots, temporaries, signals, device nodes (file-safety tests);
//! * [`fit`]: synthetic logs of the seed arm and fit requests on them (the fit's tests);
//! * [`data`]: CSV readers, the matrices of a `statespace` export;
//! * [`arms`]: eb-fractional arms written out as modal data, the joint constructor;
//! * [`links`]: the unit link of the mode-solver tests;
//! * [`orders`]: observed orders of convergence;
//! * [`props`]: the number of proptest cases;
//! * [`scenarios`]: shipped scenarios edited in a temporary folder, run through the library;
//! * [`pty`]: the binary on a pseudo-terminal and what its screen shows;
//! * [`oracle`]: the exact step response of `eb-fractional` (MODEL.md section 4), test-only.
//!
//! Each crate uses a part of them, so unused items are allowed here.
#![allow(dead_code)]

pub mod arms;
pub mod bin;
pub mod data;
pub mod files;
pub mod fit;
pub mod links;
pub mod oracle;
pub mod orders;
pub mod props;
pub mod pty;
pub mod scenarios;
