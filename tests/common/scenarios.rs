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

/// `max_t |a - b|` of two series of the same length.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// `max_t |a|`.
pub fn peak(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// A loop that starts saturated: its applied torque never exceeds `limit`, it stays at the
/// limit for more than 10 samples, and while it does the hub angle equals that of `open` (the
/// open-loop arm under the constant limit torque) to `1e-9` of its peak (the callers' Newton
/// tolerance over the saturated steps); the torque leaves the limit later.
pub fn assert_saturated_phase_is_open_loop(closed: &Series, open: &Series, limit: f64) {
    use flexlink::arm::Output;
    let trace = closed.control.as_ref().unwrap();
    assert!(trace.applied.iter().all(|u| u.abs() <= limit));
    // the saturated phase: from t = 0 to the first sample below the limit
    let end = trace.applied.iter().position(|u| *u < limit).unwrap();
    assert!(end > 10, "saturated for {end} samples");
    let th_c = &closed.output(Output::HubAngle)[..end];
    let th_o = &open.output(Output::HubAngle)[..end];
    let d = max_abs_diff(th_c, th_o) / peak(th_o);
    println!("saturated for {end} samples: hub angle vs open loop {d:.2e}");
    assert!(d < 1e-9, "{d:e}");
    assert!(trace.applied.iter().skip(end).any(|u| u.abs() < limit));
}

/// A state-feedback row for the hub PD + kd law of `scn` (its `[control]`), written to `path`
/// as a `control.gains` file: the PD's `K` (`[kp b, kd b]`, the state order of `statespace`)
/// plus non-collocated gains on every flexible `q_i` and `q_i'` (a tenth of the collocated
/// ones, alternating in sign, over `1 + i`): a loop that is not of the PD form
/// (tests/physics/loop_grid.rs, tests/cli/poles.rs).
pub fn non_pd_state_gains(scn: &Scenario, path: &Path) {
    let set = build::mode_set(scn).unwrap();
    let sensors = build::sensors(scn, &set);
    let ctl = build::controller(scn.control.as_ref().unwrap(), &set, &sensors, 1e-4);
    let k = &ctl.state_gain;
    let n = k.len() / 2;
    let row: Vec<String> = k
        .iter()
        .enumerate()
        .map(|(j, g)| {
            let i = j % n;
            let extra = if i == 0 {
                0.0
            } else {
                0.1 * (if i.is_multiple_of(2) { 1.0 } else { -1.0 }) * k[j - i] / (1.0 + i as f64)
            };
            format!("{:e}", g + extra)
        })
        .collect();
    let mut names: Vec<String> = (0..n).map(|i| format!("q{i}")).collect();
    names.extend((0..n).map(|i| format!("dq{i}")));
    std::fs::write(path, format!("{}\n{}\n", names.join(","), row.join(","))).unwrap();
}
