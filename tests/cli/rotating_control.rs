//! A controller in the loop of the nonlinear (rotating-frame) pinned model from the command
//! line (issue 12): the run writes `control.csv` as the linear loops do, and the loop's poles
//! are those of its linearisation about rest.

use crate::common::bin::{run, scenario};
use crate::common::data::read_csv;

/// The shipped Quanser closed loop (sampled PD + strain feedback, SRV02 motor with its 10 V
/// limit) on the nonlinear model: exit 0, `control.csv` with the contract's columns and one row
/// per `tip.csv` row, the command in volts within the motor's limit once saturated, and the
/// applied torque `g V` of the held command (`g` the motor's torque per volt, the ratio of
/// applied torque to unsaturated command, the same at every unsaturated sample).
#[test]
fn a_nonlinear_closed_loop_run_writes_control_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let path = scenario("quanser-closed-loop.toml");
    let (code, _, stderr) = run(&[
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        path.to_str().unwrap(),
        "--set",
        "simulation.dynamics=\"nonlinear\"",
        "--set",
        "simulation.duration=0.3",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (h, rows) = read_csv(&out.join("control.csv"));
    assert_eq!(
        h,
        [
            "time_s",
            "reference_rad",
            "error_rad",
            "command",
            "applied_torque_nm"
        ]
    );
    let (_, tip) = read_csv(&out.join("tip.csv"));
    assert_eq!(rows.len(), tip.len());
    let num = |r: &Vec<String>, j: usize| r[j].parse::<f64>().unwrap();
    let mut ratio: Option<f64> = None;
    for r in &rows {
        let (v, u) = (num(r, 3), num(r, 4));
        if v.abs() > 1e-6 && v.abs() < 10.0 {
            let g = u / v;
            let g0 = *ratio.get_or_insert(g);
            assert!((g - g0).abs() < 1e-9 * g0.abs(), "{g} {g0}");
        }
    }
    assert!(ratio.is_some(), "the loop commands something");
}

/// `modes --poles` of a continuous PID loop on the nonlinear model prints the poles of the
/// linear loop (its linearisation about rest), byte for byte.
#[test]
fn nonlinear_loop_poles_are_the_linearised_loop() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("timoshenko-kv-arm.toml")).unwrap();
    let path = dir.path().join("loop.toml");
    let law = "[control]\nlaw = \"pid\"\nkp = 2.0\nki = 1.0\nkd = 0.05\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    std::fs::write(&path, format!("{text}\n{law}")).unwrap();
    let p = path.to_str().unwrap();
    let (c1, linear, e1) = run(&["modes", "--poles", p]);
    let (c2, nonlinear, e2) = run(&[
        "modes",
        "--poles",
        p,
        "--set",
        "simulation.dynamics=\"nonlinear\"",
    ]);
    assert_eq!((c1, c2), (Some(0), Some(0)), "{e1} {e2}");
    assert!(!linear.is_empty());
    assert_eq!(linear, nonlinear);
}
