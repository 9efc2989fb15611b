//! The streamed run of `simulate` (issue 14 item 2, `flexlink::run::run_into`): its files are
//! those of the in-memory run (`flexlink::run::run` then `RunResult::write`), byte for byte
//! except the wall time: the same samples through the same output expressions, the metrics of
//! the accumulator equal to those over the whole table up to `METRIC_SAMPLES` kept samples,
//! and the same error estimate (on the every-step grid, and off it against the streamed coarse
//! run: the ignored test, release).

use std::path::Path;

use flexlink::integrate::NoObserver;
use flexlink::run;
use flexlink::scenario::{self, Scenario, Source};

use crate::common::bin::{scenario as shipped, seed};

fn load(file: &Path, sets: &[&str]) -> Scenario {
    let src = Source::read(file).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    scenario::load(&src, &sets).unwrap()
}

/// `summary.json` without its wall time.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("wall_time_s");
    v
}

/// Run `scn` both ways into two folders and compare every file.
fn same_files(scn: &Scenario) {
    let tmp = tempfile::tempdir().unwrap();
    let (mem, streamed) = (tmp.path().join("memory"), tmp.path().join("streamed"));
    let a = run::run(scn, &mut NoObserver).unwrap();
    a.write(&mem, false).unwrap();
    let b = run::run_into(scn, &mut NoObserver, &streamed).unwrap();
    // (Debug: a settling time that never comes is NaN in both)
    assert_eq!(
        format!("{:?}", a.metrics),
        format!("{:?}", b.metrics),
        "{}",
        scn.name
    );
    assert_eq!(a.estimated_error, b.estimated_error);
    assert_eq!(a.steps, b.steps);
    for name in [
        "tip.csv",
        "modal.csv",
        "modes.csv",
        "poles.csv",
        "scenario.toml",
    ] {
        let (x, y) = (
            std::fs::read(mem.join(name)).unwrap(),
            std::fs::read(streamed.join(name)).unwrap(),
        );
        assert!(x == y, "{name} differs");
    }
    assert_eq!(summary(&mem), summary(&streamed));
    let mut names: Vec<_> = std::fs::read_dir(&streamed)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "modal.csv",
            "modes.csv",
            "poles.csv",
            "scenario.toml",
            "summary.json",
            "tip.csv"
        ]
    );
}

#[test]
fn a_streamed_run_writes_the_files_of_the_in_memory_run() {
    let seed = seed();
    for sets in [
        &["simulation.duration=0.3"][..],
        &[
            "simulation.duration=0.3",
            "simulation.method=\"gl\"",
            "output.every=7",
        ][..],
        &["simulation.duration=0.2", "output.every=1"][..],
        &[
            "simulation.duration=0.25",
            "input.kind=\"sine\"",
            "input.frequency=3.0",
        ][..],
    ] {
        same_files(&load(&seed, sets));
    }
    same_files(&load(
        &shipped("timoshenko-kv-arm.toml"),
        &["simulation.duration=0.2", "output.every=3"],
    ));
}

/// Past [`run::ESTIMATE_GRID_BYTES`] the estimate compares the samples the run keeps, the
/// coarse run streamed against the run's shared samples: the in-memory estimate's number.
/// 40 modes, 1e5 steps: `(N + 1)(2 n + 6) 8 B = 70 MB` beyond the grid. Release:
/// `cargo test --release --test cli stream -- --ignored`.
#[test]
#[ignore]
fn off_the_grid_the_streamed_estimate_is_the_in_memory_one() {
    for every in ["10", "7"] {
        let scn = load(
            &seed(),
            &[
                "modes.count=40",
                "simulation.step=1e-5",
                "simulation.duration=1.00002",
                &format!("output.every={every}"),
            ],
        );
        same_files(&scn);
    }
}

/// The estimate is taken at the samples the run keeps (`crate::estimate::estimated_error` of
/// the run as stepped, `output.every = 10`): for a streamed run (its shared samples fed as it
/// steps) and for a Riemann-Liouville run from `theta(0) != 0`, whose samples are corrected
/// after stepping; the streamed files equal the in-memory run's.
#[test]
fn the_estimate_is_taken_at_the_kept_samples() {
    for sets in [
        &["simulation.duration=0.3"][..],
        &[
            "simulation.duration=0.3",
            "initial.hub_angle=0.05",
            "simulation.derivative=\"riemann-liouville\"",
        ][..],
    ] {
        let scn = load(&seed(), sets);
        let sim = flexlink::build::simulation(&scn).unwrap();
        assert_eq!(sim.options.every, 10);
        let series = sim.run(&mut NoObserver).unwrap();
        let kept = flexlink::estimate::estimated_error(&sim, &series);
        let result = run::run(&scn, &mut NoObserver).unwrap();
        assert!(kept.is_some());
        assert_eq!(result.estimated_error, kept, "{sets:?}");
        assert_eq!(result.tip.rows.len(), 3000 / 10 + 1);
        if !sets.iter().any(|s| s.contains("riemann")) {
            same_files(&scn);
        }
    }
}
