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

/// `flexlink ARGS` under a 60 s limit (a hang fails the test instead of blocking it): exit code
/// and stderr.
fn bounded(args: &[&str], env: &[(&str, String)]) -> (Option<i32>, String) {
    finish(spawn(args, env, None), Duration::from_secs(60))
}

/// Audit item 1: an extreme inertia or mass no longer hangs nalgebra's SVD (it did on the
/// overflowing `omega^2 J_h` of `hub.inertia = 1e300`) nor exits 1 on an energy balance whose
/// stored energy underflowed (eb-fractional): it is exit 2 naming the key and the largest value
/// taken, `1e100` times the beam's own inertia `rho A L^3 / 3` (mass `rho A L` for the tip mass;
/// over `K_g^2` for the rotor). The timoshenko-kv arm's own inertia is
/// `2700 * 1e-4 * 0.5^3 / 3 = 1.125e-2 kg m^2`, so the limit is `1.125e98`. Tiny and subnormal
/// values run (the capped SVD once stalled on them with a zero threshold: a guard of this test).
#[test]
fn extreme_inertias_are_exit_2_naming_the_key_and_tiny_ones_run() {
    let tk = crate::common::bin::scenario("timoshenko-kv-arm.toml");
    let eb = crate::common::bin::scenario("seed-eb-fractional.toml");
    let quanser = crate::common::bin::scenario("quanser-closed-loop.toml");
    let cases: [(&Path, &str, &[&str]); 6] = [
        (&tk, "hub.inertia=1e300", &["hub.inertia", "1.125e98"]),
        (&tk, "hub.inertia=1.2e98", &["hub.inertia", "1.125e98"]),
        (&tk, "tip.mass=1e300", &["tip.mass", "1.350e99"]),
        (&tk, "tip.inertia=1e300", &["tip.inertia"]),
        (&eb, "hub.inertia=1e300", &["hub.inertia"]),
        (
            &quanser,
            "motor.rotor_inertia=1e300",
            &["motor.rotor_inertia"],
        ),
    ];
    for (path, set, want) in cases {
        for command in ["modes", "check"] {
            let (code, stderr) = bounded(&[command, path.to_str().unwrap(), "--set", set], &[]);
            assert_eq!(code, Some(2), "{command} {set}: {stderr}");
            assert!(!stderr.contains("panicked"), "{set}: {stderr}");
            for w in want {
                assert!(stderr.contains(w), "{set}: {w:?} not in {stderr}");
            }
        }
    }
    for set in [
        "hub.inertia=1e98",
        "hub.inertia=1e-300",
        "hub.inertia=5e-324",
        "tip.mass=5e-324",
        "tip.inertia=1e98",
        "tip.inertia=5e-324",
    ] {
        let (code, stderr) = bounded(&["modes", tk.to_str().unwrap(), "--set", set], &[]);
        assert_eq!(code, Some(0), "{set}: {stderr}");
    }
}

/// Audit item 2 (issue 18 item 3): a `simulate` whose poles are not computed exits 0 and says
/// why, on stderr and in `summary.json`'s `warnings`, next to `poles_computed: false`. The
/// budget case is forced with `FLEXLINK_POLE_BUDGET=0`; the stiff 20-mode fractional joint
/// (`c = 1e7`, `d = 0.5`, `alpha = 1/2`, the stop note's unverified pole) is checked for
/// consistency: poles computed with no warning, or not with the pole's own reason.
#[test]
fn poles_not_computed_say_why() {
    let tk = crate::common::bin::scenario("timoshenko-kv-arm.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("budget");
    let (code, stderr) = bounded(
        &[
            "simulate",
            tk.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--set",
            "simulation.duration=0.01",
        ],
        &[("FLEXLINK_POLE_BUDGET", "0".into())],
    );
    assert_eq!(code, Some(0), "{stderr}");
    let summary = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let s = summary(&out);
    assert_eq!(s["poles_computed"], false, "{s}");
    let line = "warning: poles not computed: the search did not finish within its budget of 0 s";
    assert!(stderr.contains(line), "{stderr}");
    let w = s["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().starts_with(&line[9..])),
        "{w:?}"
    );
    let out = dir.path().join("stiff");
    let (code, stderr) = bounded(
        &[
            "simulate",
            tk.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--set",
            "simulation.duration=0.01",
            "--set",
            "modes.count=20",
            "--set",
            "joint.damping=0.5",
            "--set",
            "joint.stiffness=1e7",
            "--set",
            "joint.order=0.5",
        ],
        &[],
    );
    assert_eq!(code, Some(0), "{stderr}");
    let s = summary(&out);
    let said = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.starts_with("poles not computed: "))
        .count();
    if s["poles_computed"] == false {
        assert_eq!(said, 1, "{s}");
        assert!(
            stderr.contains("warning: poles not computed: the pole s = "),
            "{stderr}"
        );
    } else {
        assert_eq!(said, 0, "{s}");
    }
}

/// Audit item 3: a header row of a gains file must be the state names `flexlink statespace`
/// prints for the model (read here from its `states.csv`, the independent side): the same
/// names run, the swapped `[dq, q]` order that used to apply gains positionally to the wrong
/// states is exit 2 naming `control.gains`, the header found and the names expected.
#[test]
fn a_gains_header_must_be_the_statespace_state_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", STATE);
    let row = "0.5,0,0,0,0,0.05,0,0,0,0\n";
    // (the scenario is validated, its gains file read, before the matrices are written)
    std::fs::write(dir.path().join("K.csv"), row).unwrap();
    let ss = dir.path().join("ss");
    let (code, _, stderr) = run(&[
        "statespace",
        "-q",
        path.to_str().unwrap(),
        "--format",
        "csv",
        "-o",
        ss.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let names: Vec<String> = std::fs::read_to_string(ss.join("states.csv"))
        .unwrap()
        .lines()
        .map(|l| l.trim().to_owned())
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(names.len(), 10, "{names:?}");
    std::fs::write(
        dir.path().join("K.csv"),
        format!("{}\n{row}", names.join(",")),
    )
    .unwrap();
    let (code, stderr, out) = simulate(dir.path(), &path, &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(out.join("control.csv").is_file());
    let swapped: Vec<&str> = names[5..]
        .iter()
        .chain(&names[..5])
        .map(|s| s.as_str())
        .collect();
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::write(
        dir.path().join("K.csv"),
        format!("{}\n{row}", swapped.join(",")),
    )
    .unwrap();
    let (code, stderr, out) = simulate(dir.path(), &path, &[]);
    let found = format!("[{}]", swapped.join(", "));
    let expected = format!("[{}]", names.join(", "));
    refused(
        "swapped header",
        code,
        &stderr,
        &out,
        &["control.gains", &found, &expected],
    );
}

/// Audit item 4: keys the run does not read are accepted (SPEC.md makes none an error) with a
/// warning naming them: gains of another law, a shaper with nothing to shape (stderr and
/// `summary.json`), a shaper whose last impulse (a ZV at 0.1 Hz: `t_2 = 1/(2 f) = 5 s`, the
/// closed form) falls after the 0.05 s run. A law's own keys give no warning.
#[test]
fn ignored_control_keys_and_idle_shapers_warn() {
    let cases: [(&str, &[&str], &[&str]); 5] = [
        (
            "[control]\nlaw = \"none\"\nkp = 2.0\ntip_gain = 1.0\n",
            &["control.kp: has no effect with control.law = \"none\"", "control.tip_gain"],
            &[],
        ),
        (
            "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nkd = 0.1\nstrain_gain = 1.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n",
            &["control.kd: has no effect with control.law = \"state-feedback\"", "control.strain_gain"],
            &[],
        ),
        (
            "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.1\nreference_gain = 2.0\nshaper = \"zv\"\n",
            &["control.reference_gain: has no effect with control.law = \"pd\""],
            &["control.shaper has no effect: the loop has no [reference] to shape"],
        ),
        (
            "[control]\nlaw = \"none\"\nshaper = \"zv\"\nshaper_frequency = 1.0\n\n[input]\nkind = \"none\"\n",
            &[],
            &["control.shaper has no effect: the open-loop run has no [input] to shape"],
        ),
        (
            "[control]\nlaw = \"none\"\nshaper = \"zv\"\nshaper_frequency = 0.1\n",
            &[],
            &["control.shaper's last impulse is at t = 5.000000 s, after the run's end"],
        ),
    ];
    for (extra, validation, run_warnings) in cases {
        let dir = tempfile::tempdir().unwrap();
        // the timoshenko-kv arm's own [input] is a bang-bang: replace it where the case has one
        let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", "");
        let text = std::fs::read_to_string(&path).unwrap();
        let text = if extra.contains("[input]") {
            let start = text.find("[input]").unwrap();
            let end = start + text[start..].find("\n\n").unwrap();
            format!("{}{}", &text[..start], &text[end..])
        } else {
            text
        };
        std::fs::write(&path, format!("{text}\n{extra}")).unwrap();
        std::fs::write(dir.path().join("K.csv"), "0.5,0,0,0,0,0.05,0,0,0,0\n").unwrap();
        let out = dir.path().join("out");
        let (code, _, stderr) = run(&[
            "simulate",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--set",
            "simulation.duration=0.05",
        ]);
        assert_eq!(code, Some(0), "{extra}: {stderr}");
        for w in validation.iter().chain(run_warnings.iter()) {
            assert!(stderr.contains(w), "{extra}: {w:?} not in {stderr}");
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let listed: Vec<&str> = summary["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str())
            .collect();
        for w in run_warnings.iter() {
            assert!(
                listed.iter().any(|l| l.starts_with(w)),
                "{w:?} not in {listed:?}"
            );
        }
        // a law's own keys are not warned about
        for own in [
            "control.kp: has no effect with control.law = \"pd\"",
            "control.gains: has no effect",
        ] {
            assert!(!stderr.contains(own), "{extra}: {stderr}");
        }
    }
}

/// Audit item 5: `control.sample_rate = 1e300` is refused in exponent form (not 301 digits),
/// and a sweep plot of a metric null in every run (overshoot of open-loop runs: no step
/// reference) says so instead of "the table has no rows".
#[test]
fn huge_numbers_print_short_and_an_all_null_metric_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let pd = "[control]\nlaw = \"pd\"\nkp = 2.0\nkd = 0.1\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n";
    let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", pd);
    let (code, _, stderr) = run(&[
        "check",
        path.to_str().unwrap(),
        "--set",
        "control.sample_rate=1e300",
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("the sample period 1/1e300 s"), "{stderr}");
    assert!(!stderr.contains("0000000000"), "{stderr}");
    let tk = crate::common::bin::scenario("timoshenko-kv-arm.toml");
    let out = dir.path().join("sweep");
    let (code, _, stderr) = run(&[
        "sweep",
        "-q",
        tk.to_str().unwrap(),
        "--vary",
        "joint.damping=0,0.01",
        "--set",
        "simulation.duration=0.02",
        "--plot",
        "--metric",
        "overshoot",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("is null in every run (2 runs"), "{stderr}");
    assert!(!stderr.contains("has no rows"), "{stderr}");
}
