//! The closed loop on timoshenko-kv's fractional damper through the binary (issue 12, SPEC.md
//! "Closed loop, sensors, motor"): a sampled, saturated PID with a motor on
//! `scenarios/timoshenko-kv-arm.toml` at `joint.order = 0.5` runs and writes `control.csv`;
//! `modes --poles` of a hub PD without kd is the arm with `c + kp` (with kd the loop's own); `frf` answers (its static
//! limit); `statespace --closed-loop` exports the loop in its commensurate form.

use crate::common::bin::{run, scenario_with};
use crate::common::data::{parse_csv, read_csv};

/// The fractional joint `c = 2`, `d = 0.1`, `alpha = 1/2` on the timoshenko-kv arm.
const JOINT: [&str; 3] = [
    "joint.order=0.5",
    "joint.damping=0.1",
    "joint.stiffness=2.0",
];

const MOTOR: &str = "[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.9\nvoltage_limit = 5.0\n";

fn args<'a>(head: &[&'a str], sets: &[&'a str]) -> Vec<&'a str> {
    let mut a = head.to_vec();
    for s in JOINT.iter().chain(sets) {
        a.push("--set");
        a.push(s);
    }
    a
}

/// A sampled PID with a voltage limit and the motor's back-EMF on the fractional joint: the
/// run writes `control.csv`, the applied torque stays within `eta K_g k_t / R_m * V_max` and
/// reaches it (kp r = 10 N m asks for more), and `summary.json` has the loop metrics.
#[test]
fn a_sampled_saturated_pid_with_a_motor_runs_on_the_timoshenko_fractional_joint() {
    let dir = tempfile::tempdir().unwrap();
    let extra = format!(
        "[control]\nlaw = \"pid\"\nkp = 20.0\nki = 5.0\nkd = 1.0\nsample_rate = 1000.0\n\n[reference]\nkind = \"step\"\namplitude = 0.5\n\n{MOTOR}"
    );
    let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", &extra);
    let out = dir.path().join("run");
    let (p, o) = (path.to_str().unwrap(), out.to_str().unwrap());
    let a = args(
        &["simulate", "-q", "-o", o, p],
        &["simulation.duration=0.3"],
    );
    let (code, _, stderr) = run(&a);
    assert_eq!(code, Some(0), "{stderr}");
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
    assert!(summary.to_string().contains("overshoot"), "{summary}");
}

/// `modes --poles` of a hub PD without kd is the arm with the joint spring `c + kp` (the same
/// determinant `det(J s^2 I + s H + J W2 + (c + kp + d s^alpha) b b^T)`, the same finder: the
/// same CSV); with a kd, the loop's own (different) poles. `frf` (tip over reference) at 0.001 Hz
/// is the static loop `L kp / (c + kp)`, up to the damper's `|d s^alpha| / (c + kp) = 0.2 %`
/// there and kd's `|kd s| / (c + kp) = 1e-4`. `statespace --closed-loop`: exit 2.
#[test]
fn modes_poles_and_frf_of_a_loop_on_the_timoshenko_fractional_damper() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(
        dir.path(),
        "timoshenko-kv-arm.toml",
        "[control]\nlaw = \"pd\"\nkp = 3.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n",
    );
    let p = path.to_str().unwrap();
    let (code, closed, stderr) = run(&args(&["modes", "--poles", "--format", "csv", p], &[]));
    assert_eq!(code, Some(0), "{stderr}");
    let (code, open, stderr) = run(&args(
        &["modes", "--poles", "--format", "csv", p],
        &["control.law=\"none\"", "joint.stiffness=5.0"],
    ));
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(closed, open);
    // with a kd: the loop's own poles (tests/physics/control_poles_timoshenko.rs), no longer
    // the arm with c + kp
    let (code, with_kd, stderr) = run(&args(
        &["modes", "--poles", "--format", "csv", p],
        &["control.kd=0.1"],
    ));
    assert_eq!(code, Some(0), "{stderr}");
    assert_ne!(with_kd, open);
    let (code, frf, stderr) = run(&args(
        &["frf", p, "--from", "0.001", "--to", "0.01", "--points", "2"],
        &["control.kd=0.1"],
    ));
    assert_eq!(code, Some(0), "{stderr}");
    let (_, rows) = parse_csv(&frf);
    let low = 10f64.powf(rows[0][1] / 20.0);
    let static_tip = 0.5 * 3.0 / (2.0 + 3.0);
    assert!(
        (low / static_tip - 1.0).abs() < 1e-2,
        "{low} vs {static_tip}"
    );
    // the loop in the commensurate form of its order (tests/cli/statespace.rs checks its
    // poles against modes --poles)
    let (code, out, stderr) = run(&args(&["statespace", "--closed-loop", p], &[]));
    assert_eq!(code, Some(0), "{stderr}");
    let e: flexlink::output::statespace::StateSpaceExport = serde_json::from_str(&out).unwrap();
    assert_eq!(e.inputs, ["reference"]);
    assert!(
        e.matrix("A_r").is_some() && e.base_order < 1.0,
        "{}",
        e.form
    );
}
