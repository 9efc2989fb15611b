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

/// The same on timoshenko-kv's fractional damper (`joint.order = 0.5`, `d = 0.5`, PD with kd):
/// `modes --poles`, `frf` and `statespace --closed-loop` of the nonlinear model are those of its
/// linearisation about rest, byte for byte (they were exit 2 on `control.law`, with a message
/// that the loop had no state space).
#[test]
fn nonlinear_loop_on_the_fractional_damper_answers_by_the_linearised_loop() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("timoshenko-kv-arm.toml")).unwrap();
    let path = dir.path().join("loop.toml");
    let law = "[control]\nlaw = \"pd\"\nkp = 4.0\nkd = 0.2\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    std::fs::write(&path, format!("{text}\n{law}")).unwrap();
    let p = path.to_str().unwrap();
    let joint = ["--set", "joint.order=0.5", "--set", "joint.damping=0.5"];
    let nl = ["--set", "simulation.dynamics=\"nonlinear\""];
    for cmd in [
        &["modes", "--poles"][..],
        &["statespace", "--closed-loop"][..],
    ] {
        let args: Vec<&str> = cmd.iter().copied().chain([p]).chain(joint).collect();
        let (c1, linear, e1) = run(&args);
        let args_nl: Vec<&str> = args.iter().copied().chain(nl).collect();
        let (c2, nonlinear, e2) = run(&args_nl);
        assert_eq!((c1, c2), (Some(0), Some(0)), "{cmd:?}: {e1} {e2}");
        assert!(!linear.is_empty());
        assert_eq!(linear, nonlinear, "{cmd:?}");
    }
    let (lin, non) = (dir.path().join("l.csv"), dir.path().join("n.csv"));
    let (l, n) = (lin.to_str().unwrap(), non.to_str().unwrap());
    let args: Vec<&str> = ["frf", p, "-o", l].into_iter().chain(joint).collect();
    let args_nl: Vec<&str> = ["frf", p, "-o", n]
        .into_iter()
        .chain(joint)
        .chain(nl)
        .collect();
    let ((c1, _, e1), (c2, _, e2)) = (run(&args), run(&args_nl));
    assert_eq!((c1, c2), (Some(0), Some(0)), "frf: {e1} {e2}");
    assert_eq!(std::fs::read(&lin).unwrap(), std::fs::read(&non).unwrap());
}

/// A loop on the nonlinear arm is designed on its linearisation about rest, as the linear loop:
/// a ZV shaper without `shaper_frequency` shapes the reference exactly as on the linear model
/// (the same `reference_rad` column), and a sample rate below twice the slowest closed-loop
/// pole (1 Hz against 2.2 Hz here) is refused on `control.sample_rate` with exit 2.
#[test]
fn nonlinear_loop_is_shaped_and_checked_on_the_linearised_loop() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("timoshenko-kv-arm.toml")).unwrap();
    let path = dir.path().join("loop.toml");
    let law = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.05\nshaper = \"zv\"\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    std::fs::write(&path, format!("{text}\n{law}")).unwrap();
    let p = path.to_str().unwrap();
    let mut references = Vec::new();
    for (name, dynamics) in [("li", "linear"), ("nl", "nonlinear")] {
        let out = dir.path().join(name);
        let set = format!("simulation.dynamics=\"{dynamics}\"");
        let args = [
            "simulate",
            "-q",
            "-o",
            out.to_str().unwrap(),
            p,
            "--set",
            &set,
            "--set",
            "simulation.duration=0.3",
        ];
        let (code, _, stderr) = run(&args);
        assert_eq!(code, Some(0), "{stderr}");
        let (_, rows) = read_csv(&out.join("control.csv"));
        references.push(rows.iter().map(|r| r[1].clone()).collect::<Vec<_>>());
    }
    assert_eq!(references[0], references[1]);
    assert!(
        references[0].iter().any(|r| r != "0.1" && r != "0.0"),
        "shaped"
    );
    let (code_s, _, stderr_s) = run(&[
        "simulate",
        "-q",
        "-o",
        dir.path().join("slow").to_str().unwrap(),
        p,
        "--set",
        "simulation.dynamics=\"nonlinear\"",
        "--set",
        "control.sample_rate=1.0",
    ]);
    assert_eq!(code_s, Some(2), "{stderr_s}");
    assert!(stderr_s.contains("control.sample_rate"), "{stderr_s}");
    assert!(!dir.path().join("slow").join("tip.csv").exists());
}
