//! Issue 12's bad-value acceptance through the binary, where no other test reached (the audit
//! of issue 12): a `control.gains` file that is a folder, a FIFO, a symbolic-link loop, not
//! UTF-8, holds NaN or has the wrong length is exit 2 naming `control.gains` (and both lengths),
//! without blocking and without an output folder; the closed-loop refusals of `simulate`
//! (a sample rate below twice the slowest pole, a shaper with nothing to shape, a zero torque
//! limit, a negative gain) write nothing; and every closed-loop metric of `sweep.csv` is that
//! run's `summary.json` value, `settling_time_s` and `residual_tip_vibration_m` included.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::bin::{run, scenario_with};
use crate::common::data::read_csv;
use crate::common::files::{finish, mkfifo, spawn};

const STATE: &str = "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";

/// `simulate -o DIR/out` of `path`, at most 60 s (a blocked read fails the test instead of
/// hanging it): exit code and stderr.
fn simulate(dir: &Path, path: &Path, sets: &[&str]) -> (Option<i32>, String, PathBuf) {
    let out = dir.join("out");
    let mut args = vec![
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        path.to_str().unwrap(),
        "--set",
        "simulation.duration=0.05",
    ];
    for s in sets {
        args.extend(["--set", s]);
    }
    let child = spawn(&args, &[], None);
    let (code, stderr) = finish(child, Duration::from_secs(60));
    (code, stderr, out)
}

fn refused(what: &str, code: Option<i32>, stderr: &str, out: &Path, want: &[&str]) {
    assert_eq!(code, Some(2), "{what}: {stderr}");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    for w in want {
        assert!(stderr.contains(w), "{what}: {w:?} not in {stderr}");
    }
    assert!(!out.exists(), "{what}: {} was created", out.display());
}

/// Each bad gains file in its own folder, through `simulate`.
#[test]
fn a_gains_file_that_is_not_one_finite_row_of_the_right_length_is_exit_2() {
    type Make = fn(&Path);
    let cases: [(&str, Make, &[&str]); 7] = [
        (
            "a folder",
            |p| std::fs::create_dir(p).unwrap(),
            &["not a regular file"],
        ),
        ("a FIFO", |p| mkfifo(p), &["not a regular file"]),
        (
            "a symbolic-link loop",
            |p| std::os::unix::fs::symlink(p, p).unwrap(),
            &["cannot read"],
        ),
        (
            "not UTF-8",
            |p| std::fs::write(p, b"1,2,3,\xff\xfe,5,6,7,8,9,10\n").unwrap(),
            &["cannot read", "UTF-8"],
        ),
        (
            "a NaN entry",
            |p| std::fs::write(p, "1,2,3,NaN,5,6,7,8,9,10\n").unwrap(),
            &["finite", "NaN"],
        ),
        (
            "3 gains for 10 states",
            |p| std::fs::write(p, "1.0, 2.0, 3.0\n").unwrap(),
            &["has 3 gains", "needs 10"],
        ),
        (
            "11 gains for 10 states",
            |p| std::fs::write(p, "1,2,3,4,5,6,7,8,9,10,11\n").unwrap(),
            &["has 11 gains", "needs 10"],
        ),
    ];
    for (what, make, want) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", STATE);
        make(&dir.path().join("K.csv"));
        let (code, stderr, out) = simulate(dir.path(), &path, &[]);
        let mut want = want.to_vec();
        want.push("control.gains");
        refused(what, code, &stderr, &out, &want);
    }
    // the same row as a well-formed file runs
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", STATE);
    std::fs::write(dir.path().join("K.csv"), "0.5,0,0,0,0,0.05,0,0,0,0\n").unwrap();
    let (code, stderr, out) = simulate(dir.path(), &path, &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(out.join("control.csv").is_file());
}

/// Closed-loop values refused by `simulate` itself (not only `check`) leave no output folder:
/// the sample-rate rule (2 Hz against the slowest closed-loop pole's 1.1494 Hz, the case of
/// `control::a_sample_rate_below_twice_the_slowest_pole_is_refused`), a shaper on an arm with
/// no oscillatory pole, `torque_limit = 0`, a negative `kd`, a motor whose constants make the
/// back-EMF damping overflow.
#[test]
fn refused_closed_loops_write_nothing() {
    let pd = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.05\ntip_gain = 3.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let motor = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 1e300\n";
    let cases: [(&str, String, &[&str], &[&str]); 5] = [
        (
            "slow sample rate",
            pd.to_owned(),
            &["control.sample_rate=2.0"],
            &["control.sample_rate", "2.29886"],
        ),
        (
            "nothing to shape",
            "[control]\nlaw = \"none\"\nshaper = \"zv\"\n".to_owned(),
            &["modes.count=1", "beam.kelvin_voigt=7.15e8"],
            &["control.shaper", "oscillatory"],
        ),
        (
            "zero torque limit",
            pd.to_owned(),
            &["control.torque_limit=0.0"],
            &["control.torque_limit", "positive"],
        ),
        (
            "negative kd",
            pd.to_owned(),
            &["control.kd=-0.05"],
            &["control.kd", "zero or positive"],
        ),
        (
            "overflowing motor",
            format!("{pd}\n{motor}"),
            &[],
            &["motor.gear_ratio"],
        ),
    ];
    for (what, extra, sets, want) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", &extra);
        let (code, stderr, out) = simulate(dir.path(), &path, sets);
        refused(what, code, &stderr, &out, want);
    }
}

/// `sweep --vary control.kp=...`: every closed-loop metric column of `sweep.csv` (SPEC.md: the
/// summary's names) is that run's `summary.json` metric, a `null` one an empty cell; the runs
/// settle within their 2 s, so `settling_time_s` and `residual_tip_vibration_m` are numbers.
#[test]
fn every_closed_loop_metric_of_a_gain_sweep_is_the_runs_summary() {
    let dir = tempfile::tempdir().unwrap();
    let extra = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.3\ntip_gain = 3.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", extra);
    let out = dir.path().join("map");
    let (code, _, stderr) = run(&[
        "sweep",
        "-q",
        path.to_str().unwrap(),
        "--vary",
        "control.kp=1.0,2.0",
        "--set",
        "simulation.duration=2.0",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (h, rows) = read_csv(&out.join("sweep.csv"));
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("{name} not in {h:?}"))
    };
    assert_eq!(rows.len(), 2);
    for (k, row) in rows.iter().enumerate() {
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("run-{:04}", k + 1)).join("summary.json"))
                .unwrap(),
        )
        .unwrap();
        for name in [
            "rise_time_s",
            "overshoot",
            "settling_time_s",
            "residual_tip_vibration_m",
            "peak_torque_nm",
            "peak_voltage_v",
            "saturated_fraction",
        ] {
            let cell = &row[col(name)];
            match summary["metrics"][name].as_f64() {
                Some(v) => assert_eq!(cell.parse::<f64>().ok(), Some(v), "{name}: {row:?}"),
                None => {
                    assert!(summary["metrics"][name].is_null(), "{name}: {summary}");
                    assert_eq!(cell, "", "{name}");
                }
            }
        }
        assert!(summary["metrics"]["settling_time_s"].is_f64(), "{summary}");
        assert!(summary["metrics"]["residual_tip_vibration_m"].is_f64());
    }
}
