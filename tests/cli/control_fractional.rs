//! The closed loop on the fractional damper and the `[reference]` kinds through the binary
//! (issue 12, SPEC.md "Closed loop, sensors, motor"): a sampled, saturated PID with a motor on
//! the seed arm (`alpha = 1/2`) runs and writes `control.csv`; every `[input]` kind is a
//! `[reference]` kind, validated naming `reference.KEY`; the loops that are not available are
//! exit 2 naming the key and saying why (a clamped hub's angle is prescribed).

use crate::common::bin::{run, scenario};
use crate::common::data::read_csv;

/// `file` of scenarios/ copied into `dir` with `extra` appended.
fn with(dir: &std::path::Path, file: &str, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(scenario(file)).unwrap();
    let path = dir.join("loop.toml");
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path
}

const MOTOR: &str = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.9\nvoltage_limit = 5.0\n";

fn simulate(dir: &std::path::Path, path: &std::path::Path, sets: &[&str]) -> std::path::PathBuf {
    let out = dir.join("run");
    let _ = std::fs::remove_dir_all(&out);
    let mut args = vec![
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        path.to_str().unwrap(),
        "--set",
        "simulation.duration=0.3",
    ];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let (code, _, stderr) = run(&args);
    assert_eq!(code, Some(0), "{stderr}");
    out
}

/// A sampled PID with a voltage limit and the motor's back-EMF on the seed arm's fractional
/// joint: the run writes `control.csv`, the applied torque stays within the limit
/// `eta K_g k_t / R_m * V_max` and reaches it, and `summary.json` carries the loop metrics (the peak voltage at the limit).
#[test]
fn a_sampled_saturated_pid_with_a_motor_runs_on_the_fractional_joint() {
    let dir = tempfile::tempdir().unwrap();
    let extra = format!(
        "[control]\nlaw = \"pid\"\nkp = 20.0\nki = 5.0\nkd = 1.0\nsample_rate = 1000.0\n\n[reference]\nkind = \"step\"\namplitude = 0.5\n\n{MOTOR}"
    );
    let path = with(dir.path(), "seed-eb-fractional.toml", &extra);
    let out = simulate(dir.path(), &path, &[]);
    let (h, rows) = read_csv(&out.join("control.csv"));
    assert_eq!(h[4], "applied_torque_nm");
    let limit = 0.9 * 70.0 * 7.68e-3 / 2.6 * 5.0;
    let applied: Vec<f64> = rows.iter().map(|r| r[4].parse().unwrap()).collect();
    assert!(applied.iter().all(|u| u.abs() <= limit * (1.0 + 1e-12)));
    assert!(applied
        .iter()
        .any(|u| (u.abs() - limit).abs() < 1e-12 * limit));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let metrics = &summary["metrics"];
    let volts = metrics["peak_voltage_v"].as_f64().expect("peak_voltage_v");
    assert!((volts - 5.0).abs() < 1e-9, "{volts}: the limit is reached");
    assert!(metrics["saturated_fraction"].as_f64().unwrap() > 0.0);
}

/// A reference table holding 0.1 from t = 0 is the step of 0.1 at t = 0: the same `r(t)`
/// (the table's left and right values equal the step's on the grid), so the same run, and
/// `tip.csv` is byte for byte the same. bang-bang and spin-up (the hub-angle profile) run too.
#[test]
fn every_input_kind_is_a_reference_kind() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("r.csv"),
        "time_s,value\n0.0,0.1\n10.0,0.1\n",
    )
    .unwrap();
    let law = "[control]\nlaw = \"pd\"\nkp = 3.0\nkd = 0.2\n\n";
    let tip = |reference: &str| {
        let path = with(
            dir.path(),
            "seed-eb-fractional.toml",
            &format!("{law}[reference]\n{reference}\n"),
        );
        let out = simulate(dir.path(), &path, &[]);
        std::fs::read_to_string(out.join("tip.csv")).unwrap()
    };
    let step = tip("kind = \"step\"\namplitude = 0.1\n");
    let table = tip("kind = \"table\"\nfile = \"r.csv\"\n");
    assert_eq!(step, table);
    let bang = tip("kind = \"bang-bang\"\namplitude = 0.1\nduration = 0.2\n");
    let spin = tip("kind = \"spin-up\"\nrate = 1.0\nramp_time = 0.2\n");
    assert_ne!(bang, step);
    assert_ne!(spin, step);
}

/// Bad `[reference]` values exit 2 naming `reference.KEY`, as `[input]`'s do.
#[test]
fn bad_reference_values_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 5] = [
        ("kind = \"table\"\n", &["reference.file", "required"]),
        (
            "kind = \"table\"\nfile = \"missing.csv\"\n",
            &["reference.file"],
        ),
        (
            "kind = \"bang-bang\"\namplitude = 0.1\n",
            &["reference.duration", "required"],
        ),
        (
            "kind = \"spin-up\"\nrate = 1.0\n",
            &["reference.ramp_time", "required"],
        ),
        (
            "kind = \"sine\"\namplitude = 0.1\nfrequency = -1.0\n",
            &["reference.frequency"],
        ),
    ];
    for (reference, want) in cases {
        let path = with(
            dir.path(),
            "seed-eb-fractional.toml",
            &format!("[control]\nlaw = \"pd\"\nkp = 1.0\n\n[reference]\n{reference}"),
        );
        let (code, _, stderr) = run(&["check", path.to_str().unwrap()]);
        assert_eq!(code, Some(2), "{reference}: {stderr}");
        for w in want {
            assert!(stderr.contains(w), "{reference}: {w:?} not in {stderr}");
        }
    }
}

/// The loops that are not available say why, exit 2, naming the key: `gl-state-space` and
/// `exact` on the fractional damper (eb-fractional and timoshenko-kv), a motor on the
/// fractional damper in an open-loop run, and a clamped hub (its angle is prescribed: no
/// torque to command).
#[test]
fn unavailable_loops_exit_2_saying_why() {
    let dir = tempfile::tempdir().unwrap();
    let pd = "[control]\nlaw = \"pd\"\nkp = 1.0\n";
    let cases: [(&str, &str, &[&str], &[&str]); 5] = [
        (
            "seed-eb-fractional.toml",
            pd,
            &["simulation.method=\"gl-state-space\""],
            &["control.law", "gl-state-space", "trapezoidal"],
        ),
        (
            "seed-eb-fractional.toml",
            pd,
            &["simulation.method=\"exact\""],
            &["control.law", "exact", "trapezoidal"],
        ),
        (
            "timoshenko-kv-arm.toml",
            pd,
            &[
                "joint.order=0.5",
                "joint.damping=0.1",
                "simulation.method=\"exact\"",
            ],
            &["control.law", "exact", "trapezoidal"],
        ),
        (
            "seed-eb-fractional.toml",
            MOTOR,
            &[],
            &["motor.resistance", "closed loop"],
        ),
        (
            "spin-up.toml",
            pd,
            &[],
            &["control.law", "prescribed", "no motor torque"],
        ),
    ];
    for (file, extra, sets, want) in cases {
        let path = with(dir.path(), file, extra);
        let mut args = vec!["check", path.to_str().unwrap()];
        for s in sets {
            args.push("--set");
            args.push(s);
        }
        let (code, _, stderr) = run(&args);
        assert_eq!(code, Some(2), "{file} {extra}: {stderr}");
        for w in want {
            assert!(stderr.contains(w), "{file}: {w:?} not in {stderr}");
        }
    }
}

/// `modes --poles` of a hub PD without kd on the fractional damper lists the poles of the arm
/// with the joint spring `c + kp` (the same characteristic function `1 + (c + kp + d s^alpha)
/// G(s)`, the same pole finder: the same CSV); with a kd they are computed too (the loop's
/// characteristic function, tests/physics/control_poles.rs). `frf` answers (its static limit), and
/// `statespace --closed-loop` exports the loop in its commensurate form.
#[test]
fn modes_poles_of_a_hub_pd_on_the_fractional_damper() {
    let dir = tempfile::tempdir().unwrap();
    let path = with(
        dir.path(),
        "seed-eb-fractional.toml",
        "[control]\nlaw = \"pd\"\nkp = 3.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n",
    );
    let p = path.to_str().unwrap();
    let (code, closed, stderr) = run(&["modes", "--poles", "--format", "csv", p]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, open, stderr) = run(&[
        "modes",
        "--poles",
        "--format",
        "csv",
        p,
        "--set",
        "control.law=\"none\"",
        "--set",
        "joint.stiffness=5.0",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(closed, open);
    // with a kd the poles are the zeros of 1 + (c + kp + kd s + d s^alpha) G(s)
    // (tests/physics/control_poles.rs checks them; here: they are computed and differ)
    let (code, with_kd, stderr) = run(&[
        "modes",
        "--poles",
        "--format",
        "csv",
        p,
        "--set",
        "control.kd=0.1",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_ne!(with_kd, closed);
    // frf: tip over the reference; at 0.001 Hz the loop is static, theta = kp r / (c + kp), and
    // the tip follows L theta, up to the damper's |d s^alpha| / (c + kp) = 0.8 % there
    let (code, frf, stderr) = run(&[
        "frf",
        p,
        "--from",
        "0.001",
        "--to",
        "0.01",
        "--points",
        "2",
        "--set",
        "control.kd=0.1",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (_, rows) = crate::common::data::parse_csv(&frf);
    let low = 10f64.powf(rows[0][1] / 20.0);
    let static_tip = 0.96 * 3.0 / (2.0 + 3.0);
    assert!(
        (low / static_tip - 1.0).abs() < 1e-2,
        "{low} vs {static_tip}"
    );
    // the loop in the commensurate form of its order (tests/cli/statespace.rs checks its
    // poles against modes --poles)
    let (code, out, stderr) = run(&["statespace", "--closed-loop", p]);
    assert_eq!(code, Some(0), "{stderr}");
    let e: flexlink::output::statespace::StateSpaceExport = serde_json::from_str(&out).unwrap();
    assert_eq!(e.inputs, ["reference"]);
    assert!(
        e.matrix("A_r").is_some() && e.base_order < 1.0,
        "{}",
        e.form
    );
}
