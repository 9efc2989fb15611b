//! `flexlink fit` refuses bad data and bad arguments with exit 2, naming the file and line or
//! the key (issue 13 acceptance), and writes nothing.

use crate::common::bin::{run, seed};

fn fit_with(data: &str, extra: &[&str]) -> (Option<i32>, String, bool) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.csv");
    std::fs::write(&log, data).unwrap();
    let out = dir.path().join("out");
    let scenario = seed();
    let mut args = vec![
        "fit",
        scenario.to_str().unwrap(),
        "--data",
        log.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--set",
        "simulation.step=1e-3",
    ];
    let has_free = extra.contains(&"--free");
    args.extend_from_slice(extra);
    if !has_free {
        args.extend(["--free", "joint.damping"]);
    }
    let (code, _, err) = run(&args);
    (code, err, out.exists())
}

const GOOD: &str = "time_s,hub_angle_rad\n0,0\n0.001,1e-4\n0.002,3e-4\n";

fn refused(data: &str, extra: &[&str], needles: &[&str]) {
    let (code, err, wrote) = fit_with(data, extra);
    assert_eq!(code, Some(2), "{extra:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{extra:?}: `{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!wrote, "{extra:?}: an output folder after a refusal");
}

#[test]
fn a_log_without_time_s_is_refused_naming_the_file() {
    refused(
        "t,hub_angle_rad\n0,0\n0.001,1e-4\n",
        &[],
        &["log.csv:1", "no time_s", "--column time_s=THEIRS"],
    );
}

#[test]
fn unknown_columns_are_named_with_the_accepted_ones() {
    refused(
        "time_s,strain,hub_angle_rad,accel\n0,0,0,0\n0.001,0,1e-4,0\n",
        &[],
        &[
            "log.csv:1",
            "`strain`, `accel`",
            "tip_deflection_m",
            "root_strain",
        ],
    );
    // a --column whose log name is not in the file
    refused(GOOD, &["--column", "tip_deflection_m=defl"], &["`defl`"]);
}

#[test]
fn times_that_do_not_increase_and_nan_are_refused_by_line() {
    refused(
        "time_s,hub_angle_rad\n0,0\n0.002,1e-4\n0.001,3e-4\n",
        &[],
        &["log.csv:4", "does not increase"],
    );
    refused(
        "time_s,hub_angle_rad\n0,0\n0.001,NaN\n",
        &[],
        &["log.csv:3", "hub_angle_rad", "not a finite number"],
    );
    refused(
        "time_s,hub_angle_rad\n-0.001,0\n0.001,1e-4\n",
        &[],
        &["log.csv:2", "0 or later"],
    );
}

#[test]
fn free_keys_that_are_not_numbers_or_not_in_the_scenario_are_refused() {
    refused(
        GOOD,
        &["--free", "input.kind"],
        &["--free input.kind", "not a number"],
    );
    refused(GOOD, &["--free", "joint.nope"], &["joint.nope", "no key"]);
    refused(
        GOOD,
        &["--free", "modes.count"],
        &["modes.count", "whole number"],
    );
    refused(
        GOOD,
        &["--free", "joint.damping=x:2"],
        &["--free joint.damping=x:2"],
    );
}

#[test]
fn bounds_that_exclude_the_start_are_refused_naming_the_key() {
    refused(
        GOOD,
        &["--free", "joint.damping=1:2"],
        &[
            "--free joint.damping=1.0:2.0",
            "joint.damping = 0.5",
            "outside the bounds",
        ],
    );
}

#[test]
fn a_sigma_of_a_column_not_fitted_is_refused() {
    refused(
        GOOD,
        &["--sigma", "tip_deflection_m=1e-5"],
        &["--sigma tip_deflection_m", "hub_angle_rad"],
    );
    refused(
        GOOD,
        &["--sigma", "hub_angle_rad=0"],
        &["--sigma hub_angle_rad=0", "positive"],
    );
}
