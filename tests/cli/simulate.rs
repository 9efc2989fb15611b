//! `flexlink simulate` and `flexlink sweep` through the binary (SPEC.md, issues 3 and 6).

use crate::common::bin::{run, scenario, seed};
use crate::common::data::read_csv;
use std::path::Path;

const SHORT: [&str; 4] = [
    "--set",
    "simulation.duration=0.5",
    "--set",
    "simulation.step=1e-3",
];

#[test]
fn simulate_writes_every_file_with_the_spec_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut args = vec!["simulate", "-o", out.to_str().unwrap(), "--quiet"];
    args.extend(SHORT);
    let (code, stdout, stderr) = run(&args);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.is_empty() && stderr.is_empty(), "--quiet: {stderr}");
    let (h, rows) = read_csv(&out.join("tip.csv"));
    assert_eq!(
        h,
        [
            "time_s",
            "hub_angle_rad",
            "hub_rate_rad_s",
            "tip_position_m",
            "tip_deflection_m",
            "input",
            "joint_torque_nm",
            "root_strain",
            "tip_acceleration_m_s2",
            "tip_x_m",
            "tip_y_m"
        ]
    );
    // 500 steps kept every 10: t = 0, 0.01, ..., 0.5
    assert_eq!(rows.len(), 51);
    assert_eq!(rows[0][0], "0.0");
    let (h, _) = read_csv(&out.join("modal.csv"));
    assert_eq!(
        h,
        ["time_s", "q0", "q1", "q2", "q3", "dq0", "dq1", "dq2", "dq3"]
    );
    let (h, rows) = read_csv(&out.join("modes.csv"));
    assert_eq!(
        h,
        [
            "mode",
            "lambda_per_m",
            "lambda_l",
            "omega_rad_s",
            "frequency_hz"
        ]
    );
    assert_eq!(rows.len(), 4);
    let (h, rows) = read_csv(&out.join("poles.csv"));
    assert_eq!(
        h,
        [
            "index",
            "real_per_s",
            "imag_rad_s",
            "frequency_hz",
            "damping_ratio"
        ]
    );
    assert_eq!(
        rows.len(),
        4,
        "one joint pole pair and three flexible pairs (upper half plane)"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 500);
    assert_eq!(summary["method"], "trapezoidal");
    for k in [
        "peak_tip_deflection_m",
        "rms_tip_deflection_m",
        "settling_time_s",
        "final_hub_angle_rad",
        "dominant_frequency_hz",
        "min_damping_ratio",
    ] {
        // settling_time_s: null for a hub that has not settled by the end (0.5 s here)
        let v = &summary["metrics"][k];
        assert!(
            v.is_number() || (k == "settling_time_s" && v.is_null()),
            "{k}"
        );
    }
    assert!(
        summary["metrics"]["settling_time_s"].is_null(),
        "0.5 s: not settled"
    );
    // the resolved scenario reproduces the run
    let (code, _, err) = run(&["check", out.join("scenario.toml").to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(text.contains("duration = 0.5") && text.contains("step = 0.001"));
    // no temporary file left
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "{name}");
    }
}

#[test]
fn every_method_runs_and_agrees_roughly() {
    let dir = tempfile::tempdir().unwrap();
    let mut finals = Vec::new();
    for method in ["gl", "gl-state-space", "trapezoidal"] {
        let out = dir.path().join(method);
        let m = format!("simulation.method={method}");
        let mut args = vec![
            "simulate",
            "-o",
            out.to_str().unwrap(),
            "--quiet",
            "--set",
            &m,
        ];
        args.extend(SHORT);
        let (code, _, err) = run(&args);
        assert_eq!(code, Some(0), "{method}: {err}");
        let (_, rows) = read_csv(&out.join("tip.csv"));
        finals.push(rows.last().unwrap()[1].parse::<f64>().unwrap());
    }
    // first-order methods at h = 1e-3 differ from the second-order one by O(h) of the angle
    for f in &finals {
        assert!((f - finals[2]).abs() < 0.05 * finals[2].abs(), "{finals:?}");
    }
    // gl-state-space needs a commensurate order: a bad scenario (exit 2), refused before running
    let out = dir.path().join("bad");
    let mut args = vec![
        "simulate",
        "-o",
        out.to_str().unwrap(),
        "--set",
        "simulation.method=gl-state-space",
        "--set",
        "joint.order=0.123456789",
    ];
    args.extend(SHORT);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("gl-state-space"), "{err}");
    assert!(!out.exists());
}

fn sweep_rows(dir: &Path, extra: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
    let seed = seed();
    let mut args = vec![
        "sweep",
        seed.to_str().unwrap(),
        "--quiet",
        "-o",
        dir.to_str().unwrap(),
        "--vary",
        "joint.stiffness=1:3:1",
        "--vary",
        "joint.damping=0.1,0.5",
    ];
    args.extend(SHORT);
    args.extend(extra);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    let name = extra
        .iter()
        .position(|a| *a == "--shard")
        .map(|i| format!("sweep-{}.csv", extra[i + 1].replace('/', "-of-")))
        .unwrap_or("sweep.csv".into());
    read_csv(&dir.join(name))
}

#[test]
fn sweep_rows_equal_single_runs_and_shards_make_the_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let (header, rows) = sweep_rows(&tmp.path().join("all"), &[]);
    assert_eq!(header[..3], ["run", "joint.stiffness", "joint.damping"]);
    assert_eq!(
        header[3..10],
        [
            "peak_tip_deflection_m",
            "rms_tip_deflection_m",
            "settling_time_s",
            "final_hub_angle_rad",
            "dominant_frequency_hz",
            "min_damping_ratio",
            "wall_s"
        ]
    );
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[0][1..3], ["1", "0.1"]);
    assert_eq!(rows[5][1..3], ["3", "0.5"]);
    // row 4 (stiffness 2, damping 0.5) equals a single simulate run with the same --set
    let single = tmp.path().join("single");
    let mut args = vec![
        "simulate",
        "-o",
        single.to_str().unwrap(),
        "--quiet",
        "--set",
        "joint.stiffness=2",
        "--set",
        "joint.damping=0.5",
    ];
    args.extend(SHORT);
    assert_eq!(run(&args).0, Some(0));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("summary.json")).unwrap())
            .unwrap();
    let row = &rows[3];
    assert_eq!(row[1..3], ["2", "0.5"]);
    for (col, key) in [
        (3, "peak_tip_deflection_m"),
        (4, "rms_tip_deflection_m"),
        (5, "settling_time_s"),
        (6, "final_hub_angle_rad"),
        (7, "dominant_frequency_hz"),
        (8, "min_damping_ratio"),
    ] {
        // empty in sweep.csv where null in summary.json (a hub that does not settle)
        let a: Option<f64> = (!row[col].is_empty()).then(|| row[col].parse().unwrap());
        assert_eq!(a, summary["metrics"][key].as_f64(), "{key}");
    }
    // its series equal the single run's, byte for byte
    assert_eq!(
        std::fs::read(tmp.path().join("all/run-0004/tip.csv")).unwrap(),
        std::fs::read(single.join("tip.csv")).unwrap()
    );
    // shards 1/2 and 2/2 together are the whole (wall time aside)
    let (_, s1) = sweep_rows(
        &tmp.path().join("s1"),
        &["--shard", "1/2", "--no-series", "-j", "1"],
    );
    let (_, s2) = sweep_rows(&tmp.path().join("s2"), &["--shard", "2/2", "--no-series"]);
    assert!(!tmp.path().join("s1/run-0001").exists(), "--no-series");
    let mut union: Vec<Vec<String>> = s1.into_iter().chain(s2).collect();
    union.sort_by_key(|r| r[0].parse::<usize>().unwrap());
    let strip = |r: &Vec<String>| [&r[..9], &r[10..]].concat();
    assert_eq!(
        union.iter().map(strip).collect::<Vec<_>>(),
        rows.iter().map(strip).collect::<Vec<_>>()
    );
}

#[test]
fn a_failing_combination_is_a_row_with_its_error() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let mut args = vec![
        "sweep",
        seed.to_str().unwrap(),
        "--quiet",
        "--no-series",
        "-o",
        tmp.path().to_str().unwrap(),
        "--vary",
        "joint.order=0.5,1.5",
    ];
    args.extend(SHORT);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 of 2 runs failed"), "{err}");
    let (header, rows) = read_csv(&tmp.path().join("sweep.csv"));
    assert_eq!(header.last().unwrap(), "error");
    assert!(rows[0].last().unwrap().is_empty());
    assert!(
        rows[1].last().unwrap().contains("joint.order"),
        "{:?}",
        rows[1]
    );
    // a key no combination accepts is a bad command line
    let (code, _, err) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--quiet",
        "-o",
        tmp.path().join("x").to_str().unwrap(),
        "--vary",
        "joint.nonsense=1,2",
    ]);
    assert_eq!(code, Some(2), "{err}");
    let (code, _, _) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.damping=0.1:0.3",
    ]);
    assert_eq!(code, Some(2));
    let (code, _, _) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.damping=0.1,0.2",
        "--shard",
        "3/2",
    ]);
    assert_eq!(code, Some(2));
}

/// `--plot` on simulate, sweep and frf writes SVG files that parse as XML and carry their
/// series; with stderr not a terminal no progress bar is drawn.
#[test]
fn plots_are_written_as_svg() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mut args = vec!["simulate", "-o", out.to_str().unwrap(), "--plot"];
    args.extend(SHORT);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        !err.contains('\r') && !err.contains('['),
        "progress drawn on a pipe: {err}"
    );
    for f in ["tip.svg", "modes.svg"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        let lines = doc
            .descendants()
            .filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path"))
            .count();
        assert!(lines >= 3, "{f}: {lines} series");
    }
    let frf = tmp.path().join("frf.csv");
    let (code, _, err) = run(&[
        "frf",
        "-o",
        frf.to_str().unwrap(),
        "--plot",
        "--points",
        "50",
    ]);
    assert_eq!(code, Some(0), "{err}");
    roxmltree::Document::parse(&std::fs::read_to_string(tmp.path().join("frf.svg")).unwrap())
        .unwrap();
    let seed = seed();
    let sw = tmp.path().join("sw");
    let mut args = vec![
        "sweep",
        seed.to_str().unwrap(),
        "--no-series",
        "--plot",
        "-o",
        sw.to_str().unwrap(),
        "--vary",
        "joint.damping=0.1,0.5",
    ];
    args.extend(SHORT);
    let (code, _, err) = run(&args);
    assert_eq!(code, Some(0), "{err}");
    roxmltree::Document::parse(&std::fs::read_to_string(sw.join("sweep.svg")).unwrap()).unwrap();
}

/// The spin-up benchmark through the binary: with stiffening the tip deflection stays bounded
/// (peak 0.53 m, the quasi-static value of the same model is 0.527 m: tests/physics/rotating.rs) and
/// the motor torque is the joint_torque_nm column; without stiffening the run diverges and the
/// message says what to change, or the deflection is far beyond the beam's length.
#[test]
fn spin_up_with_and_without_geometric_stiffening() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario("spin-up.toml");
    let out = tmp.path().join("stiff");
    let (code, _, err) = run(&[
        "simulate",
        s.to_str().unwrap(),
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (_, rows) = read_csv(&out.join("tip.csv"));
    let defl: Vec<f64> = rows.iter().map(|r| r[4].parse().unwrap()).collect();
    let peak = defl.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!((peak - 0.534).abs() < 0.01, "peak {peak}");
    let last = defl
        .iter()
        .rev()
        .take(200)
        .fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(last < 0.02, "residual {last}");
    let torque_peak = rows
        .iter()
        .map(|r| r[6].parse::<f64>().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(
        (torque_peak - 18.4).abs() < 0.5,
        "motor torque {torque_peak}"
    );
    let out = tmp.path().join("soft");
    let (code, _, err) = run(&[
        "simulate",
        s.to_str().unwrap(),
        "--quiet",
        "-o",
        out.to_str().unwrap(),
        "--set",
        "simulation.geometric_stiffening=false",
    ]);
    if code == Some(0) {
        let (_, rows) = read_csv(&out.join("tip.csv"));
        let peak = rows
            .iter()
            .map(|r| r[4].parse::<f64>().unwrap().abs())
            .fold(0.0, f64::max);
        assert!(peak > 100.0 * 8.0, "no divergence without K_g: {peak}");
    } else {
        assert_eq!(code, Some(1));
        assert!(err.contains("geometric_stiffening"), "{err}");
    }
}

/// `modes --spin`: gamma = Omega sqrt(rho A L^4/EI); first frequency parameter 3.5160 at rest,
/// 3.6218 at gamma = 2 with stiffening, 2.8918 without it (issue 5), and a divergent mode
/// without stiffening above gamma = 3.516.
#[test]
fn modes_spin_reproduces_the_rotating_cantilever() {
    let s = scenario("spin-up.toml");
    let s = s.to_str().unwrap();
    // for the spin-up beam sqrt(rho A L^4 / EI) = 1.207938 s
    let k = (2766.67f64 * 7.2968e-5 * 8f64.powi(4) / (68.952e9 * 8.2189e-9)).sqrt();
    let first = |spin: f64, extra: &[&str]| -> String {
        let sp = format!("{spin}");
        let mut a = vec![
            "modes", s, "--format", "csv", "--count", "16", "--spin", &sp,
        ];
        a.extend(extra);
        let (code, out, err) = run(&a);
        assert_eq!(code, Some(0), "{err}");
        out.lines().nth(1).unwrap().to_owned()
    };
    let omega = |line: &str| line.split(',').nth(3).unwrap().parse::<f64>().unwrap();
    assert!((omega(&first(0.0, &[])) * k - 3.5160).abs() < 1e-4);
    assert!((omega(&first(2.0 / k, &[])) * k - 3.6218).abs() < 1e-4);
    let off = ["--set", "simulation.geometric_stiffening=false"];
    assert!((omega(&first(2.0 / k, &off)) * k - 2.8918).abs() < 1e-4);
    let unstable = first(4.0 / k, &off);
    assert!(unstable.split(',').nth(3).unwrap().is_empty(), "{unstable}");
    assert!(unstable.split(',').nth(5).unwrap().parse::<f64>().unwrap() < 0.0);
}

/// The Timoshenko arm with Kelvin-Voigt damping runs with the exact propagator; its statespace
/// and frf work, and its poles are damped.
#[test]
fn timoshenko_arm_runs_exports_and_responds() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario("timoshenko-kv-arm.toml");
    let s = s.to_str().unwrap();
    let out = tmp.path().join("arm");
    let (code, _, err) = run(&["simulate", s, "--quiet", "-o", out.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["method"], "exact");
    assert!(summary["metrics"]["min_damping_ratio"].as_f64().unwrap() > 0.0);
    let (code, json, err) = run(&["statespace", s]);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(
        v["matrices"]["A"].is_array(),
        "SPEC.md: j[\"matrices\"][\"A\"]"
    );
    let (code, frf, err) = run(&["frf", s, "--points", "20"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(frf.lines().count(), 21);
}
