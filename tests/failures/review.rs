//! A hostile review of what landed with the streamed runs, the fractional controller, the
//! Oustaloup export and the fractional damper of the rotating-frame model: each test is a
//! defect found through the binary, fixed (README "Guarantees"; SPEC.md exit codes).

use crate::common::bin::{run_in, scenario, seed};
use std::time::Duration;

use crate::common::files::{finish, mkfifo, spawn};

/// `-o` naming a FIFO, a regular file or a dangling symlink (all in the test's folder): the
/// run is refused at once (exit 1, nothing computed) with what is there, not `File exists`.
#[test]
fn an_output_that_is_not_a_folder_is_named_for_what_it_is() {
    let tmp = tempfile::tempdir().unwrap();
    mkfifo(&tmp.path().join("fifo"));
    std::fs::write(tmp.path().join("file"), "the user's").unwrap();
    std::os::unix::fs::symlink("nowhere", tmp.path().join("dangling")).unwrap();
    let seed = seed();
    for (name, what) in [
        ("fifo", "a FIFO"),
        ("file", "a file"),
        ("dangling", "a symlink to nothing"),
    ] {
        let (code, _, err) = run_in(
            tmp.path(),
            &["simulate", "--quiet", seed.to_str().unwrap(), "-o", name],
        );
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}: exists and is {what}, not a folder")),
            "{err}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("file")).unwrap(),
        "the user's"
    );
}

/// `statespace --approximate --band` over 24 decades exited 0 with a worst FRF error of 340 %
/// (the resolvent's round-off `(HI/LO) eps`); from `HI/LO = 1/eps` it is refused, exit 2,
/// naming `--band`, and a wide band below that is still accepted.
#[test]
fn an_oustaloup_band_beyond_double_precision_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let s = seed.to_str().unwrap();
    let args = |band: &'static str| ["statespace", "--quiet", s, "--approximate", "--band", band];
    let (code, _, err) = run_in(tmp.path(), &args("1e-12:1e12"));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--band 1e-12:1e12") && err.contains("double precision"),
        "{err}"
    );
    let (code, _, err) = run_in(tmp.path(), &args("1e-4:1e12"));
    assert_eq!(code, Some(2), "{err}");
    // far from the arm: the measured error was NaN (exit 0), the matrix check said `column
    // column 9 is inf`
    for band in ["1e150:1e160", "1e290:1e300"] {
        let (code, _, err) = run_in(tmp.path(), &args(band));
        assert_eq!(code, Some(2), "{band}: {err}");
        assert!(
            err.contains("--band") && !err.contains("column column"),
            "{err}"
        );
    }
    let (code, out, err) = run_in(tmp.path(), &args("1e-6:1e6"));
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("\"matrices\""), "{out}");
}

/// A fractional joint damper on a clamped timoshenko-kv hub: `simulate` exited 1 (a failure
/// while running) and printed its reason twice; it is the scenario's choice, so exit 2, once.
#[test]
fn a_fractional_damper_on_a_clamped_hub_is_the_users_input() {
    let tmp = tempfile::tempdir().unwrap();
    let arm = scenario("timoshenko-kv-arm.toml");
    for dynamics in ["linear", "nonlinear"] {
        let (code, _, err) = run_in(
            tmp.path(),
            &[
                "simulate",
                "--quiet",
                arm.to_str().unwrap(),
                "-o",
                "out",
                "--set",
                "hub.boundary=clamped",
                "--set",
                "joint.order=0.5",
                "--set",
                "joint.damping=0.5",
                "--set",
                &format!("simulation.dynamics={dynamics}"),
            ],
        );
        assert_eq!(code, Some(2), "{dynamics}: {err}");
        assert_eq!(err.matches("joint.order = 0.5").count(), 1, "{err}");
        assert!(err.contains("hub.boundary = \"pinned\""), "{err}");
        assert!(!tmp.path().join("out").exists());
    }
}

/// `[reference]` without a `control.law` was accepted in silence: the run is open loop and
/// never reads it. It is now a warning naming `reference` (and the run is unchanged).
#[test]
fn a_reference_without_a_control_law_is_warned_of() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let base = [
        "simulate",
        seed.to_str().unwrap(),
        "-o",
        "out",
        "--set",
        "simulation.duration=0.01",
    ];
    let with = |extra: &[&'static str]| {
        let args: Vec<&str> = base.iter().copied().chain(extra.iter().copied()).collect();
        run_in(tmp.path(), &args)
    };
    for extra in [
        &["--set", "reference.kind=step"][..],
        &["--set", "reference.kind=step", "--set", "control.law=none"],
    ] {
        let (code, _, err) = with(extra);
        assert_eq!(code, Some(0), "{err}");
        assert!(
            err.contains("reference: has no effect without a control.law"),
            "{extra:?}: {err}"
        );
    }
    let (code, _, err) = with(&["--set", "reference.kind=step", "--set", "control.law=pd"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("has no effect"), "{err}");
}

/// A sweep into the folder a `simulate` is writing (or the other way round) was not refused:
/// the sweep exited 0 and the run's set swap then removed its `sweep.csv` and `run-NNNN/`. The
/// sweep now shares the folder's lock with its shards only: each is refused while the other
/// runs (exit 1, "in use"), and the first one's files stay.
#[test]
fn a_sweep_and_a_run_into_one_folder_exclude_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let s = seed.to_str().unwrap();
    let short = ["--set", "simulation.duration=0.01"];
    let sweep = |slow: bool| {
        let env = if slow {
            vec![("FLEXLINK_SLOW_RUN_MS", "700".to_string())]
        } else {
            vec![]
        };
        let args = [
            "sweep",
            "--quiet",
            s,
            "-o",
            "c",
            "--vary",
            "joint.stiffness=1,2",
            "-j",
            "1",
        ];
        let args: Vec<&str> = args.iter().chain(short.iter()).copied().collect();
        spawn(&args, &env, Some(tmp.path()))
    };
    let simulate = |pause: bool| {
        let env = if pause {
            vec![("FLEXLINK_PAUSE_WRITE_AT", "1".to_string())]
        } else {
            vec![]
        };
        let args = ["simulate", "--quiet", s, "-o", "c"];
        let args: Vec<&str> = args.iter().chain(short.iter()).copied().collect();
        spawn(&args, &env, Some(tmp.path()))
    };
    let limit = Duration::from_secs(60);
    let wait_for = |what: &str| {
        let p = tmp.path().join("c");
        let start = std::time::Instant::now();
        while !p.is_dir() && start.elapsed() < limit {
            std::thread::sleep(Duration::from_millis(10));
        }
        std::thread::sleep(Duration::from_millis(300));
        assert!(p.is_dir(), "{what}");
    };
    // a sweep running, then a simulate
    let first = sweep(true);
    wait_for("the sweep's folder");
    let (code, err) = finish(simulate(false), limit);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("in use"), "{err}");
    let (code, err) = finish(first, limit);
    assert_eq!(code, Some(0), "{err}");
    assert!(tmp.path().join("c/sweep.csv").is_file());
    assert!(tmp.path().join("c/run-0002/tip.csv").is_file());
    // a simulate running (paused inside its first file), then a sweep
    std::fs::remove_dir_all(tmp.path().join("c")).unwrap();
    let first = simulate(true);
    wait_for("the run's folder");
    let (code, err) = finish(sweep(false), limit);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("in use"), "{err}");
    let (code, err) = finish(first, limit);
    assert_eq!(code, Some(0), "{err}");
    assert!(tmp.path().join("c/tip.csv").is_file());
}

/// A sampled PD whose gain makes the discrete loop unstable (kp = 1e4 N m/rad at 1 kHz on the
/// seed arm) diverges at t = 0.405 s: exit 1, and the advice now names the controller, not only
/// the step, damping and joint (a smaller step does not help a loop unstable at its sampling).
#[test]
fn an_unstable_sampled_loop_is_told_to_look_at_the_controller() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let (code, _, err) = run_in(
        tmp.path(),
        &[
            "simulate",
            "--quiet",
            seed.to_str().unwrap(),
            "-o",
            "out",
            "--set",
            "simulation.duration=0.5",
            "--set",
            "control.law=pd",
            "--set",
            "control.kp=1e4",
            "--set",
            "control.sample_rate=1000",
            "--set",
            "reference.kind=step",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("became non-finite at t = "), "{err}");
    assert!(err.contains("control.sample_rate"), "{err}");
    assert!(!tmp.path().join("out").exists());
}
