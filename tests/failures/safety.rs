//! Issue 15, the safety items: diverging runs refused by the energy balance (3), bounded pole
//! time (4), `input.file` limits (6), non-finite outputs (9), and the smaller argument checks
//! (10). Each reproduces the defect through the binary; every file lives in a temp folder.

use crate::common::bin::{flexlink, run};
use std::path::Path;
use std::time::Duration;

/// A table scenario reading `file` (written beside it in `dir`).
fn table_scenario(dir: &Path, file: &str) -> String {
    let p = dir.join("s.toml");
    let text = std::fs::read_to_string(crate::common::bin::seed())
        .unwrap()
        .replace(
            "kind = \"step\"",
            &format!("kind = \"table\"\nfile = \"{file}\""),
        )
        .replace("amplitude = 0.1\n", "")
        .replace("start = 0.0\n", "");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

fn check_fails(scn: &str) -> (Option<i32>, String) {
    let out = flexlink()
        .args(["check", scn])
        .timeout(Duration::from_secs(30))
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn huge_joint_damper_is_refused_by_the_energy_balance_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let d = dir.to_str().unwrap();
    for damping in ["1e15", "1e14"] {
        let (code, _, err) = run(&[
            "simulate",
            "--quiet",
            "-o",
            d,
            "--set",
            &format!("joint.damping={damping}"),
            "--set",
            "simulation.duration=1",
        ]);
        assert_eq!(code, Some(1), "{damping}: {err}");
        assert!(
            err.contains("energy balance") || err.contains("damper produced"),
            "{err}"
        );
        assert!(err.contains("joint.damping"), "says what to change: {err}");
        assert!(!dir.join("tip.csv").exists());
    }
}

#[test]
fn seed_arm_passes_the_energy_balance() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("o");
    let (code, _, err) = run(&["simulate", "--quiet", "-o", d.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn input_file_fifo_is_refused_without_blocking() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mkfifo unavailable: skipped");
        return;
    }
    let (code, err) = check_fails(&table_scenario(tmp.path(), "fifo.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("not a regular file") && err.contains("input.file"),
        "{err}"
    );
}

#[test]
fn input_file_device_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dev = tmp.path().join("zero.csv");
    // a /dev/zero-like node made in the temp folder (needs root; skipped otherwise)
    let made = std::process::Command::new("mknod")
        .arg(&dev)
        .args(["c", "1", "5"])
        .status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mknod not permitted: skipped");
        return;
    }
    let (code, err) = check_fails(&table_scenario(tmp.path(), "zero.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a regular file"), "{err}");
}

#[test]
fn input_file_larger_than_64_mib_is_refused_before_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let f = std::fs::File::create(tmp.path().join("big.csv")).unwrap();
    f.set_len(64 * 1024 * 1024 + 1).unwrap(); // sparse
    let (code, err) = check_fails(&table_scenario(tmp.path(), "big.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("more than the limit of 67108864 bytes"),
        "{err}"
    );
}

#[test]
fn input_file_contents_are_not_echoed_unless_a_short_csv_excerpt() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("secret.csv"),
        "root:$6$verysecrethash:19000:0:99999:7:::\nx\n",
    )
    .unwrap();
    let (code, err) = check_fails(&table_scenario(tmp.path(), "secret.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        !err.contains("verysecret") && !err.contains("root:"),
        "{err}"
    );
    std::fs::write(tmp.path().join("bad.csv"), "time,val\n0,1\n").unwrap();
    let (code, err) = check_fails(&table_scenario(tmp.path(), "bad.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("found `time,val`"), "{err}");
    let long = format!("time_s,value\n0,{}\n", "x".repeat(200));
    std::fs::write(tmp.path().join("long.csv"), long).unwrap();
    let (code, err) = check_fails(&table_scenario(tmp.path(), "long.csv"));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("...") && !err.contains(&"x".repeat(41)),
        "{err}"
    );
}

#[test]
fn duration_not_a_multiple_of_the_step_is_refused() {
    let (code, _, err) = run(&[
        "check",
        "--set",
        "simulation.duration=1",
        "--set",
        "simulation.step=0.6",
        crate::common::bin::seed().to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("simulation.duration") && err.contains("simulation.step"),
        "{err}"
    );
}

/// The 30-minute fuzz run (issue 15) found `gl-state-space` at `joint.order = 0.9` (`m = 10`)
/// with 320 modes: 6420 dense states, 82 s for 500 steps (57 s of it the set-up's `O(N^3)`
/// factorisation). It is refused before the run, naming `simulation.method` and the way out;
/// the largest state space it takes (2040 states: 101 modes at `m = 10`) and `m = 2` at the
/// 400-mode cap (1604 states) pass the check.
#[test]
fn a_gl_state_space_beyond_its_state_limit_is_refused() {
    let seed = crate::common::bin::seed();
    let check = |modes: &str, order: &str| {
        run(&[
            "check",
            "--set",
            "simulation.method=gl-state-space",
            "--set",
            modes,
            "--set",
            order,
            seed.to_str().unwrap(),
        ])
    };
    let (code, _, err) = check("modes.count=320", "joint.order=0.9");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("simulation.method") && err.contains("6420 states") && err.contains("\"gl\""),
        "{err}"
    );
    for (modes, order) in [
        ("modes.count=101", "joint.order=0.9"),
        ("modes.count=400", "joint.order=0.5"),
    ] {
        let (code, _, err) = check(modes, order);
        assert_eq!(code, Some(0), "{modes} {order}: {err}");
    }
}

#[test]
fn frf_refuses_absurd_points_and_frequencies_and_clamped_hubs() {
    for args in [
        vec!["frf", "--points", "100000000"],
        vec!["frf", "--from", "1e-80"],
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(!out.contains("NaN"), "{out}");
    }
    let kv = crate::common::bin::scenario("timoshenko-kv-arm.toml");
    let (code, _, err) = run(&["frf", kv.to_str().unwrap(), "--set", "hub.boundary=clamped"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn modes_spin_overflow_is_not_a_result() {
    let (code, out, err) = run(&["modes", "--spin", "1e300"]);
    assert_ne!(code, Some(0), "{out}");
    assert!(!out.contains("NaN"), "{out}");
    assert!(!err.is_empty());
}

#[test]
fn non_finite_run_is_exit_1_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("o");
    let kv = crate::common::bin::scenario("timoshenko-kv-arm.toml");
    let (code, _, err) = run(&[
        "simulate",
        "--quiet",
        kv.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--set",
        "initial.hub_angle=1.7e308",
        "--set",
        "simulation.duration=0.01",
    ]);
    assert!(code == Some(1) || code == Some(2), "{err}");
    assert!(!dir.join("tip.csv").exists());
}

#[test]
fn fem_counts_beyond_its_resolution_are_a_bad_request() {
    let (code, _, err) = run(&["modes", "--method", "fem", "--count", "400"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--method fem") && err.contains("123"), "{err}");
    let (code, _, err) = run(&[
        "modes", "--method", "fem", "--count", "123", "--format", "csv",
    ]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn simulate_never_waits_on_poles_beyond_the_budget() {
    // 58 s of CPU without finishing before the pole budget (issue 15 item 4)
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("o");
    let out = flexlink()
        .args([
            "simulate",
            "--quiet",
            "-o",
            dir.to_str().unwrap(),
            "--set",
            "modes.count=45",
            "--set",
            "joint.order=0.123456",
            "--set",
            "simulation.duration=0.01",
        ])
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"poles_computed\""), "{summary}");
}

#[test]
fn out_of_range_number_in_set_says_out_of_range() {
    let (code, _, err) = run(&[
        "check",
        "--set",
        "joint.stiffness=1e400",
        crate::common::bin::seed().to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("out of range") && err.contains("joint.stiffness"),
        "{err}"
    );
}

/// Valid runs that start away from rest (an initial hub angle against the spring, an initial
/// modal velocity, Riemann-Liouville from `theta(0) != 0`) pass the energy balance: the
/// review found them refused with exit 1 when the tolerance had no floor.
#[test]
fn runs_from_an_initial_state_pass_the_energy_balance() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("out");
    let d = d.to_str().unwrap();
    for sets in [
        &["initial.hub_angle=0.1", "joint.order=0.1"][..],
        &["initial.hub_angle=0.1", "joint.order=1.0"],
        &["initial.hub_angle=0.1", "simulation.method=gl"],
        &[
            "initial.hub_angle=0.1",
            "joint.order=0.9",
            "simulation.derivative=riemann-liouville",
        ],
        &[
            "initial.modal_velocities=[0.1,0,0,0]",
            "input.kind=none",
            "simulation.method=gl",
        ],
    ] {
        let mut args = vec![
            "simulate",
            "--quiet",
            "-o",
            d,
            "--set",
            "simulation.duration=0.5",
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        let (code, _, err) = run(&args);
        assert_eq!(code, Some(0), "{sets:?}: {err}");
    }
}

/// `gl-state-space` at an order that is not `k/m` with `m <= 10` is a bad scenario (exit 2,
/// naming `simulation.method`), not a run failure: found by the review, exit 1 before.
#[test]
fn gl_state_space_at_a_non_commensurate_order_is_a_bad_scenario() {
    let (code, _, err) = run(&[
        "check",
        crate::common::bin::seed().to_str().unwrap(),
        "--set",
        "simulation.method=gl-state-space",
        "--set",
        "joint.order=0.37",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("simulation.method"), "{err}");
}

/// The fuzzer's hang (issue 15 item 4, found by `fuzz_run` on this code): Riemann-Liouville from
/// `theta(0) != 0` at `joint.order = 0.0297` ran 45 s (release) in the exact response's branch
/// cut, whose quadrature reached down to `r = 1e-280` (its tail is `O(r^alpha)`), then wrote
/// NaN (exit 1). Now the exact response refuses orders whose tail it cannot resolve, the run
/// falls back to the stepper's own Riemann-Liouville term (finite, exit 0), and `exact` says
/// why (exit 1) at once.
#[test]
fn tiny_orders_do_not_hang_the_exact_response() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rl");
    let seed = crate::common::bin::seed();
    let out_s = out.to_str().unwrap();
    let started = std::time::Instant::now();
    let (code, _, err) = run(&[
        "simulate",
        "-q",
        "-o",
        out_s,
        seed.to_str().unwrap(),
        "--set",
        "initial.hub_angle=0.7149",
        "--set",
        "joint.order=0.029671771922816365",
        "--set",
        "simulation.derivative=\"riemann-liouville\"",
        "--set",
        "simulation.duration=0.05",
    ]);
    assert_eq!(code, Some(0), "{err}");
    // (debug build: the old code took minutes here)
    assert!(started.elapsed() < Duration::from_secs(60));
    let tip = std::fs::read_to_string(out.join("tip.csv")).unwrap();
    assert!(tip.lines().count() > 2);
    assert!(!tip.contains("NaN") && !tip.contains("inf"));
    let (code, _, err) = run(&[
        "simulate",
        "-q",
        "-o",
        dir.path().join("ex").to_str().unwrap(),
        seed.to_str().unwrap(),
        "--set",
        "joint.order=0.03",
        "--set",
        "simulation.method=\"exact\"",
        "--set",
        "simulation.duration=0.05",
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("below the exact method's range"), "{err}");
    assert!(!dir.path().join("ex").exists());
}

/// The fuzzer's second hang (issue 15 item 4): the nonlinear model at 300-386 modes failed
/// Newton after ~1800 steps (a barely excited high mode cannot meet the per-component
/// tolerance under the rounding of the coupled large ones) after 39-96 s of refactoring; now
/// a stalled correction at the rounding level of its block is accepted, the run passes its
/// energy balance and takes 7 s (300 modes) / 17 s (386), release. Heavy in debug: run with
/// `cargo test --release --test failures -- --ignored many_mode_nonlinear`.
#[test]
#[ignore]
fn many_mode_nonlinear_runs_finish() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("nl");
    let arm = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/timoshenko-kv-arm.toml");
    let started = std::time::Instant::now();
    let (code, _, err) = run(&[
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        arm.to_str().unwrap(),
        "--set",
        "hub.inertia=1.6619889741099936",
        "--set",
        "simulation.step=2.117746717492588e-5",
        "--set",
        "modes.count=300",
        "--set",
        "simulation.dynamics=\"nonlinear\"",
        "--set",
        "beam.length=6.456321907538392",
        "--set",
        "simulation.duration=0.05",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(started.elapsed() < Duration::from_secs(60));
}
