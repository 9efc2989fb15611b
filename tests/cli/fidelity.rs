//! Issue 17 through the binary: the rotating-frame model's validity warning (item 7, stderr and
//! `summary.json` `warnings`) and `simulation.method = "exact"` for eb-fractional (item 2).

use crate::common::bin::{run, scenario, seed};

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A 0.5 m arm slewed by 200 N m bends far beyond the second-order model (about 250 % of the
/// length); the default 0.5 N m bang-bang stays within 10 %.
#[test]
fn a_deflection_beyond_ten_percent_of_the_length_warns() {
    let dir = tempfile::tempdir().unwrap();
    for (amplitude, warns) in [("200.0", true), ("0.5", false)] {
        let out = dir.path().join(amplitude);
        let amp = format!("input.amplitude={amplitude}");
        let (code, _, stderr) = run(&[
            "simulate",
            scenario("timoshenko-kv-arm.toml").to_str().unwrap(),
            "--set",
            "simulation.dynamics=\"nonlinear\"",
            "--set",
            &amp,
            "--set",
            "simulation.duration=0.4",
            "--set",
            "simulation.step=1e-3",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(0), "{stderr}");
        let s = summary(&out);
        let w = s["warnings"].as_array().unwrap();
        // (at this step the run also warns of its estimated error, 2.9e-2: estimate.rs)
        let validity = |x: &serde_json::Value| x.as_str().unwrap().contains("10 % of the length");
        assert_eq!(w.iter().any(validity), warns, "{w:?}");
        assert_eq!(
            stderr.contains("warning: the tip deflection reaches"),
            warns,
            "{stderr}"
        );
    }
}

/// `exact` runs the seed scenario from the output times alone: `summary.json` names it, the
/// steps are the scenario's, and the columns are those of every run.
#[test]
fn the_exact_method_runs_the_seed_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exact");
    let (code, _, stderr) = run(&[
        "simulate",
        seed().to_str().unwrap(),
        "--set",
        "simulation.method=\"exact\"",
        "--set",
        "simulation.duration=0.5",
        "--set",
        "output.every=100",
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let s = summary(&out);
    assert_eq!(s["method"], "exact");
    assert_eq!(s["steps"], 5000);
    assert_eq!(s["warnings"].as_array().unwrap().len(), 0);
    let text = std::fs::read_to_string(out.join("tip.csv")).unwrap();
    assert_eq!(text.lines().count(), 1 + 51);
}
