//! Synthetic data for the fit's tests, made by flexlink itself ([`flexlink::fit::synthetic`]):
//! the seed arm on a coarse, quick grid, its log written as CSV, and fit requests on it.

use std::path::{Path, PathBuf};

use flexlink::fit::{FitOutcome, FitRequest, FreeArg};
use flexlink::output::{format, Table};
use flexlink::scenario::{load, Scenario, Source};

/// The seed arm as the fits' tests run it: 1 s at a 1 ms step, every step kept (a 1 kHz log),
/// then `sets`.
pub fn quick_sets(sets: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "simulation.duration=1.0",
        "simulation.step=1.0e-3",
        "output.every=1",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    v.extend(sets.iter().map(|s| (*s).to_owned()));
    v
}

/// The built-in seed arm with `sets`.
pub fn seed_scenario(sets: &[String]) -> Scenario {
    load(&Source::builtin(), sets).unwrap()
}

/// Write `t` as CSV to `dir/name`.
pub fn write_log(dir: &Path, name: &str, t: &Table) -> PathBuf {
    let p = dir.join(name);
    let mut f = std::fs::File::create(&p).unwrap();
    format::csv::write_table(&mut f, t).unwrap();
    p
}

/// The truth of the seed arm's joint: `c = 2`, `d = 0.5`, `alpha = 0.5`.
pub const TRUTH: [f64; 3] = [2.0, 0.5, 0.5];
/// The joint keys, in the order of [`TRUTH`].
pub const JOINT_KEYS: [&str; 3] = ["joint.stiffness", "joint.damping", "joint.order"];
/// A start 40 % off each of [`TRUTH`] (c and alpha above, d below).
pub const START: [&str; 3] = [
    "joint.stiffness=2.8",
    "joint.damping=0.3",
    "joint.order=0.7",
];

/// A fit of the built-in scenario with `sets` to `data`, the joint keys free.
pub fn joint_fit(sets: Vec<String>, data: &Path) -> FitOutcome {
    let req = FitRequest {
        source: Source::builtin(),
        sets,
        data: data.to_owned(),
        free: JOINT_KEYS
            .iter()
            .map(|k| FreeArg {
                key: (*k).to_owned(),
                bounds: None,
            })
            .collect(),
        columns: vec![],
        sigmas: vec![],
        max_iterations: 100,
    };
    flexlink::fit::fit(&req).unwrap()
}
