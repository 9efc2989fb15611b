//! Issue 15, the defects left by the review: absurd controller gains and motor constants ran
//! to nonsense with exit 0 (or failed at step 1 with exit 1), and an Oustaloup band beside the
//! arm reported a worst FRF error of 0. Each is now refused before the run, exit 2, naming the
//! key and the derived quantity (README "Guarantees").

use crate::common::bin::{run_in, scenario, scenario_with};

/// The seed arm (fractional damper, `trapezoidal`) under a hub PD with a step reference.
const PD: &str = "[control]\nlaw = \"pd\"\nkp = 3.0\nkd = 0.2\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";

/// `|s| = X rad/s` of the refusal.
fn pole_in(err: &str) -> f64 {
    let at = err.find("|s| = ").expect(err) + 6;
    let rest = &err[at..];
    rest[..rest.find(' ').unwrap()].parse().expect(err)
}

/// The largest `|s|` of `modes --poles --format csv` (the eigenvalues of `A_cl`).
fn fastest_pole(csv: &str) -> f64 {
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            f[1].hypot(f[2])
        })
        .fold(0.0, f64::max)
}

/// `control.kp = 1e12` on the seed arm's fractional loop ran to a hub angle of 0.196 rad
/// against a 0.1 rad reference and 9.6e10 N m of torque with exit 0 (the trapezoidal rule's
/// amplification factor -> -1 at `|s| h = 4374`). Now exit 2 naming `control.kp`, before any
/// file. The fastest pole it reports (the asymptote of `s^2 + kd g s + kp g`, `g` the hub's
/// high-frequency admittance) is checked against an independent answer: the largest
/// eigenvalue of the viscous loop's `A_cl` (`modes --poles` at `joint.order = 1`, the same
/// gains). They differ by `O((omega_3 / |s|)^2)` (the open-loop modes, 1e-9 here) and by the
/// message's 4 printed digits: tolerance 1e-3. `kd` and `tip_gain` are named the same way;
/// `kp = 1e4` (`|s| h = 0.44`) still runs.
#[test]
fn loop_gains_beyond_the_step_are_refused_naming_the_gain() {
    let tmp = tempfile::tempdir().unwrap();
    let file = scenario_with(tmp.path(), "seed-eb-fractional.toml", PD);
    let f = file.to_str().unwrap();
    let sim = |set: &str| {
        run_in(
            tmp.path(),
            &["simulate", "-q", f, "--set", set, "-o", "out"],
        )
    };
    for kp in ["1e6", "1e12"] {
        let (code, _, err) = sim(&format!("control.kp={kp}"));
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("control.kp") && err.contains("simulation.step <="),
            "{err}"
        );
        assert!(!tmp.path().join("out").exists());
        let (code, csv, err) = run_in(
            tmp.path(),
            &[
                "modes",
                "-q",
                f,
                "--poles",
                "--format",
                "csv",
                "--set",
                "joint.order=1",
                "--set",
                &format!("control.kp={kp}"),
            ],
        );
        assert_eq!(code, Some(0), "{err}");
        let (ours, eig) = (
            pole_in(&sim(&format!("control.kp={kp}")).2),
            fastest_pole(&csv),
        );
        assert!((ours / eig - 1.0).abs() < 1e-3, "kp {kp}: {ours} vs {eig}");
    }
    for (set, key) in [
        ("control.kd=1e6", "control.kd"),
        ("control.tip_gain=1e12", "control.tip_gain"),
    ] {
        let (code, _, err) = sim(set);
        assert_eq!(code, Some(2), "{set}: {err}");
        assert!(
            err.starts_with(&format!("error: --set {set}: {key}")) || err.contains(key),
            "{err}"
        );
    }
    let (code, _, err) = sim("control.kp=1e4");
    assert_eq!(code, Some(0), "{err}");
}

/// `[motor]` constants whose products leave the range the model can use failed at step 1024
/// with exit 1 (`resistance = 1e-300`, `torque_constant = 1e300`: back-EMF dampings of 1.8e299
/// and 9e300 N m s/rad). Now exit 2 before any step: by the loop's fastest pole against what the
/// exact propagator holds (`|s| h <= 1/eps`), or, for `gear_ratio = 1e200` (damping inf), by
/// the derived-constant check naming `back-EMF damping`.
#[test]
fn absurd_motor_constants_are_refused_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let q = scenario("quanser-closed-loop.toml");
    let q = q.to_str().unwrap();
    for (set, key, what) in [
        (
            "motor.resistance=1e-300",
            "motor.resistance",
            "fastest pole",
        ),
        (
            "motor.gear_ratio=1e200",
            "motor.gear_ratio",
            "back-EMF damping",
        ),
        (
            "motor.torque_constant=1e300",
            "motor.torque_constant",
            "fastest pole",
        ),
    ] {
        let (code, _, err) = run_in(
            tmp.path(),
            &[
                "simulate",
                "-q",
                q,
                "--set",
                "simulation.duration=0.01",
                "--set",
                set,
                "-o",
                "o",
            ],
        );
        assert_eq!(code, Some(2), "{set}: {err}");
        assert!(err.contains(key) && err.contains(what), "{set}: {err}");
        assert!(!tmp.path().join("o").exists());
    }
}

/// `statespace --approximate --band 1e-300:1e-290` exited 0 reporting a worst FRF error of 0
/// in its band (the rigid mode's `1/s^2` against itself, under- and overflowing), while the
/// error over the arm's frequencies was 11: a band that misses the arm's frequencies is
/// refused, exit 2, naming them; one that contains them runs.
#[test]
fn an_oustaloup_band_beside_the_arm_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = crate::common::bin::seed();
    let s = seed.to_str().unwrap();
    for band in ["1e-300:1e-290", "1e3:1e8", "1e-9:1e-3"] {
        let (code, _, err) = run_in(
            tmp.path(),
            &["statespace", "-q", s, "--approximate", "--band", band],
        );
        assert_eq!(code, Some(2), "{band}: {err}");
        assert!(
            err.contains("misses the arm's frequencies"),
            "{band}: {err}"
        );
    }
    let (code, _, err) = run_in(
        tmp.path(),
        &["statespace", "-q", s, "--approximate", "--band", "1:1e3"],
    );
    assert_eq!(code, Some(0), "{err}");
}

/// State feedback `u = -K x + k_r r` with an absurd gain on the rigid mode's angle: refused
/// naming `control.gains` (the term `K_q . b / J` of the same polynomial); small gains run.
#[test]
fn absurd_state_gains_are_refused_naming_the_gains() {
    let tmp = tempfile::tempdir().unwrap();
    let sf = "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nreference_gain = 0.0\n";
    let file = scenario_with(tmp.path(), "seed-eb-fractional.toml", sf);
    let f = file.to_str().unwrap();
    for (gains, code) in [
        ("1e12, 0, 0, 0, 0, 0, 0, 0", 2),
        ("3, 0, 0, 0, 0.2, 0, 0, 0", 0),
    ] {
        std::fs::write(tmp.path().join("K.csv"), format!("{gains}\n")).unwrap();
        let (got, _, err) = run_in(
            tmp.path(),
            &[
                "simulate",
                "-q",
                f,
                "--set",
                "simulation.duration=0.1",
                "-o",
                "out",
            ],
        );
        assert_eq!(got, Some(code), "{gains}: {err}");
        if code == 2 {
            assert!(
                err.contains("control.gains") && err.contains("fastest pole"),
                "{err}"
            );
        }
    }
}

/// The seed arm with 45 modes at `joint.order = 0.6789` over 0.01 s fails the energy balance
/// at `t = 2 h` (a residual of 7 % of the run's largest energy). That is the run's own error,
/// not a false alarm: it falls with the step (1.3e-5 J at `h/2` against 3.7e-5 J) and the run
/// passes at `h/4`. The hint blamed the joint damper's mode (`|s| h = 0.000`); it now says to
/// shorten the step or use fewer modes.
#[test]
fn an_energy_error_of_a_resolved_damper_names_the_step_and_the_modes() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = crate::common::bin::seed();
    let s = seed.to_str().unwrap();
    let sim = |step: &str| {
        run_in(
            tmp.path(),
            &[
                "simulate",
                "-q",
                s,
                "--set",
                "modes.count=45",
                "--set",
                "joint.order=0.6789",
                "--set",
                "simulation.duration=0.01",
                "--set",
                step,
                "-o",
                "out",
            ],
        )
    };
    let (code, _, err) = sim("simulation.step=1e-4");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("energy balance")
            && err.contains("fewer modes")
            && !err.contains("no longer damps"),
        "{err}"
    );
    let (code, _, err) = sim("simulation.step=2.5e-5");
    assert_eq!(code, Some(0), "{err}");
}
