//! Shipped scenarios edited for a test: copied into the test's temporary folder with extra TOML
//! appended and `--set` edits applied, and run through the library.

use std::path::Path;

use flexlink::arm::Series;
use flexlink::build;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Scenario, Source};

/// The scenario `file` of scenarios/ copied into `dir` with `extra` TOML appended (files it
/// names are relative to it), loaded with `sets`.
pub fn scenario_in(dir: &Path, file: &str, extra: &str, sets: &[&str]) -> Scenario {
    let text = std::fs::read_to_string(super::bin::scenario(file)).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    load(&Source::read(&path).unwrap(), &sets).unwrap()
}

/// The run of `scn` (its checks included).
pub fn series(scn: &Scenario) -> Series {
    build::simulation(scn)
        .unwrap()
        .run(&mut NoObserver)
        .unwrap()
}
