//! `summary.json`'s `estimated_error` through the binary (issue 17 item 4; its accuracy is
//! checked in `tests/physics/estimate.rs`): a number for a stepped run, the stated 1e-10 of the
//! step-free `exact`, `null` for a run too short to take it, and the warning on stderr and in
//! `warnings` above 1e-3 (the seed arm with `gl` at its default step: 7.5e-3, true error 9.7e-3
//! against `exact`).

use crate::common::bin::run;

fn simulate(out: &std::path::Path, sets: &[&str]) -> (serde_json::Value, String) {
    let mut args = vec!["simulate", "-o", out.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, stderr) = run(&args);
    assert_eq!(code, Some(0), "{stderr}");
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    (serde_json::from_str(&text).unwrap(), stderr)
}

#[test]
fn every_run_reports_its_estimated_error_and_warns_above_1e_3() {
    let dir = tempfile::tempdir().unwrap();
    let short = "simulation.duration=0.3";
    let (s, stderr) = simulate(&dir.path().join("trap"), &[short]);
    let e = s["estimated_error"].as_f64().unwrap();
    assert!(e > 0.0 && e < 1e-3, "{e}");
    assert!(!stderr.contains("estimated error"), "{stderr}");
    // the modes.count note beside it (its definition: tests/physics/estimate.rs)
    let share = s["highest_mode_share"].as_f64().unwrap();
    assert!(share > 0.0 && share < 1.0, "{share}");
    let (s, stderr) = simulate(&dir.path().join("gl"), &[short, "simulation.method=\"gl\""]);
    let e = s["estimated_error"].as_f64().unwrap();
    assert!(e > 1e-3, "{e}");
    assert!(stderr.contains("warning: estimated error"), "{stderr}");
    assert!(stderr.contains("simulation.step"), "{stderr}");
    let w = s["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|x| x.as_str().unwrap().contains("estimated error")),
        "{w:?}"
    );
    let (s, _) = simulate(
        &dir.path().join("exact"),
        &[short, "simulation.method=\"exact\""],
    );
    assert_eq!(s["estimated_error"].as_f64(), Some(1e-10));
    // a sampled controller (10 steps a period) is the exact discrete loop at 2 h too
    let file = crate::common::bin::scenario("quanser-closed-loop.toml");
    let (code, _, stderr) = run(&[
        "simulate",
        file.to_str().unwrap(),
        "-o",
        dir.path().join("loop").to_str().unwrap(),
        "--set",
        short,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let text = std::fs::read_to_string(dir.path().join("loop/summary.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(s["estimated_error"].as_f64().unwrap() < 1e-10, "{s}");
    // 5 steps: fewer than the 8 the coarse run at 4 h needs
    let (s, _) = simulate(&dir.path().join("few"), &["simulation.duration=5e-4"]);
    assert!(s["estimated_error"].is_null(), "{s}");
}

/// `sweep.csv`'s `estimated_error` column (after the SPEC columns) is each run's
/// `summary.json` `estimated_error`, and empty where that is `null` (a run too short).
#[test]
fn sweep_csv_carries_each_runs_estimated_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let (code, _, stderr) = run(&[
        "sweep",
        crate::common::bin::seed().to_str().unwrap(),
        "--vary",
        "simulation.duration=5e-4,0.1",
        "--vary",
        "simulation.method=trapezoidal,gl",
        "-j",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (header, rows) = crate::common::data::read_csv(&out.join("sweep.csv"));
    let col = header.iter().position(|h| h == "estimated_error").unwrap();
    let wall = header.iter().position(|h| h == "wall_s").unwrap();
    assert!(col > wall, "{header:?}");
    assert_eq!(header.last().map(String::as_str), Some("error"));
    for row in &rows {
        let run: usize = row[0].parse().unwrap();
        let text = std::fs::read_to_string(out.join(format!("run-{run:04}/summary.json"))).unwrap();
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        match s["estimated_error"].as_f64() {
            Some(e) => assert_eq!(row[col].parse::<f64>().unwrap(), e, "run {run}"),
            None => assert_eq!(row[col], "", "run {run}"),
        }
    }
    assert!(rows.iter().any(|r| r[col].is_empty()));
    assert!(rows.iter().any(|r| !r[col].is_empty()));
}
