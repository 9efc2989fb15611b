//! Issue 15's file and exit-code defects, each reproduced through the binary (README
//! "Guarantees"): `-o -` is stdout; a closed or full stdout is no panic; ranges past usize do
//! not panic; `name` and `-o` never write where they should not; `-j` is capped; own names the
//! run did not produce do not survive, other names are never touched; `ulimit -f` is a message
//! and exit 1; a sweep whose every run fails is exit 1.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use assert_cmd::cargo::CommandCargoExt;

use crate::common::bin::{run, run_in, seed};
use crate::common::files::{finish, mknod, snapshot, spawn, temporaries};

const SHORT: [&str; 4] = [
    "--set",
    "simulation.duration=0.01",
    "--set",
    "simulation.step=1e-3",
];

fn args<'a>(head: &[&'a str]) -> Vec<&'a str> {
    head.iter().copied().chain(SHORT).collect()
}

#[test]
fn dash_output_is_stdout() {
    let tmp = tempfile::tempdir().unwrap();
    for cmd in [
        vec!["modes", "--format", "csv", "-o", "-"],
        vec!["frf", "--points", "5", "-o", "-"],
        vec!["statespace", "--format", "json", "-o", "-"],
    ] {
        let (code, out, _) = run_in(tmp.path(), &cmd);
        assert_eq!(code, Some(0), "{cmd:?}");
        assert!(!out.is_empty(), "{cmd:?}");
    }
    assert!(
        std::fs::read_dir(tmp.path()).unwrap().next().is_none(),
        "no file named -"
    );
}

/// `-o -` for a command that writes a folder of files (`simulate`, `sweep`, `fit`) is exit 2
/// naming `-o -`, and no folder named `-` appears (the defect wrote one and said `wrote -`).
#[test]
fn dash_output_of_a_folder_command_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let seed = seed.to_str().unwrap();
    for cmd in [
        vec!["simulate", "-o", "-"],
        vec!["sweep", seed, "--vary", "joint.stiffness=1,2", "-o", "-"],
        vec![
            "fit",
            seed,
            "--data",
            "log.csv",
            "--free",
            "joint.damping",
            "-o",
            "-",
        ],
    ] {
        let (code, _, err) = run_in(tmp.path(), &cmd);
        assert_eq!(code, Some(2), "{cmd:?}: {err}");
        assert!(err.contains("-o -"), "{cmd:?}: {err}");
    }
    assert!(
        std::fs::read_dir(tmp.path()).unwrap().next().is_none(),
        "no folder named -"
    );
}

/// `completions bash | head -1`, `check ... | head -1`, `init | head -1`: the reader closes
/// the pipe early; the defect panicked (exit 101).
#[test]
fn a_closed_stdout_is_no_panic() {
    let seed = seed();
    for cmd in [
        vec!["completions", "bash"],
        vec!["check", seed.to_str().unwrap()],
        vec!["init"],
        vec!["modes", "--format", "csv"],
    ] {
        let mut child = Command::cargo_bin("flexlink")
            .unwrap()
            .args(&cmd)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{cmd:?}: {err}");
        assert!(!err.contains("panicked"), "{cmd:?}: {err}");
    }
}

/// stdout onto a full device (a `full` node, 1:7, made with mknod): exit 1 and the message,
/// no panic. Skipped when mknod is not permitted.
#[test]
fn a_full_stdout_is_exit_1_with_the_message() {
    let tmp = tempfile::tempdir().unwrap();
    let full = tmp.path().join("full");
    if !mknod(&full, "c", 1, 7) {
        eprintln!("skipped: mknod is not permitted here (not root)");
        return;
    }
    let seed = seed();
    for cmd in [
        vec!["check", seed.to_str().unwrap()],
        vec!["completions", "bash"],
        vec!["init"],
    ] {
        let out = Command::cargo_bin("flexlink")
            .unwrap()
            .args(&cmd)
            .stdout(std::fs::OpenOptions::new().write(true).open(&full).unwrap())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd:?}: {err}");
        assert!(err.contains("No space left on device"), "{cmd:?}: {err}");
    }
}

/// The defect: `18446744073709551620` values wrapped to 4 when cast to usize, then panicked
/// with `capacity overflow`.
#[test]
fn a_range_past_usize_is_refused_not_a_panic() {
    let seed = seed();
    let (code, _, err) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.stiffness=0:18446744073709551620:1",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("18446744073709551621 values"), "{err}");
}

/// `name = ".."` wrote the run into the working folder (flexlink-out/..): refused, naming
/// `name`, nothing written.
#[test]
fn a_name_that_is_not_a_plain_component_is_refused() {
    for name in ["..", ".", "a/b", "../x", ""] {
        let tmp = tempfile::tempdir().unwrap();
        let set = format!("name={name:?}");
        let (code, _, err) = run_in(tmp.path(), &args(&["simulate", "--quiet", "--set", &set]));
        assert_eq!(code, Some(2), "{name:?}: {err}");
        assert!(err.contains("name"), "{name:?}: {err}");
        assert!(
            std::fs::read_dir(tmp.path()).unwrap().next().is_none(),
            "{name:?}: something was written"
        );
    }
}

/// `simulate scenario.toml -o .` overwrote the user's commented scenario with the resolved one:
/// refused (exit 2), the file unchanged.
#[test]
fn the_output_never_replaces_the_input_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(seed()).unwrap();
    std::fs::write(tmp.path().join("scenario.toml"), &text).unwrap();
    for o in [".", "./", "../"] {
        let dir = if o.starts_with("..") {
            // the same folder, reached from a subfolder
            let sub = tmp.path().join("sub");
            std::fs::create_dir_all(&sub).unwrap();
            sub
        } else {
            tmp.path().to_owned()
        };
        let out = Command::cargo_bin("flexlink")
            .unwrap()
            .args(["simulate", "--quiet"])
            .arg(tmp.path().join("scenario.toml"))
            .args(["-o", o])
            .args(SHORT)
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "-o {o}: {err}");
        assert!(err.contains("would replace the input scenario"), "{err}");
        assert_eq!(
            std::fs::read_to_string(tmp.path().join("scenario.toml")).unwrap(),
            text
        );
    }
}

/// `-j 100000` started thousands of threads: capped at 4 x the cores, with a warning.
#[test]
fn jobs_are_capped_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let seed = seed();
    let o = tmp.path().join("sw");
    let (code, _, err) = run(&args(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.stiffness=1,2",
        "--no-series",
        "-j",
        "100000",
        "-o",
        o.to_str().unwrap(),
    ]));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("-j 100000 is more than 4 x the"), "{err}");
}

/// Own names the new run did not produce do not survive (an old `tip.svg`; `run-0004/` of an
/// earlier, larger sweep; an old `sweep.svg`); other names (a file, a folder) are never
/// touched.
#[test]
fn stale_own_names_go_other_names_stay() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let (code, _, err) = run(&args(&["simulate", "--quiet", "--plot", "-o", o]));
    assert_eq!(code, Some(0), "{err}");
    assert!(out.join("tip.svg").exists());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::create_dir(out.join("my-data")).unwrap();
    std::fs::write(out.join("my-data/x.csv"), "1").unwrap();
    let (code, _, err) = run(&args(&["simulate", "--quiet", "-o", o]));
    assert_eq!(code, Some(0), "{err}");
    assert!(!out.join("tip.svg").exists() && !out.join("modes.svg").exists());
    assert!(out.join("tip.csv").exists());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("my-data/x.csv")).unwrap(),
        "1"
    );

    let sw = tmp.path().join("sw");
    let s = sw.to_str().unwrap();
    let seed = seed();
    let sweep = |list: &str, plot: bool| {
        let mut a = args(&[
            "sweep",
            "--quiet",
            seed.to_str().unwrap(),
            "--vary",
            list,
            "-o",
            s,
        ]);
        if plot {
            a.push("--plot");
        }
        let (code, _, err) = run(&a);
        assert_eq!(code, Some(0), "{err}");
    };
    sweep("joint.stiffness=1:5:1", true);
    assert!(sw.join("run-0005").is_dir() && sw.join("sweep.svg").exists());
    std::fs::write(sw.join("notes.txt"), "mine").unwrap();
    sweep("joint.stiffness=1:3:1", false);
    assert!(sw.join("run-0003").is_dir());
    assert!(!sw.join("run-0004").exists() && !sw.join("run-0005").exists());
    assert!(!sw.join("sweep.svg").exists());
    assert_eq!(
        std::fs::read_to_string(sw.join("notes.txt")).unwrap(),
        "mine"
    );
}

/// `ulimit -f` (SIGXFSZ) killed the run silently and left a temporary: now the write fails
/// with EFBIG, exit 1 with the message, nothing half-written.
#[test]
fn a_file_size_limit_is_a_message_and_exit_1() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("flexlink");
    let script = format!(
        "ulimit -f 4; exec '{}' simulate --quiet -o out --set simulation.duration=0.5 --set simulation.step=1e-3",
        bin.display()
    );
    let out = Command::new("sh")
        .args(["-c", &script])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("File too large"), "{err}");
    assert!(temporaries(tmp.path()).is_empty());
    assert!(
        snapshot(&tmp.path().join("out")).is_empty(),
        "a file was left"
    );
}

/// A sweep whose every run fails is exit 1, with and without `--plot` (the defect: 0 without);
/// `sweep.csv` holds each run's error. The runs fail when writing their series: a regular file
/// stands where each series folder goes.
#[test]
fn a_sweep_whose_every_run_fails_is_exit_1() {
    let seed = seed();
    for plot in [false, true] {
        let tmp = tempfile::tempdir().unwrap();
        let sw = tmp.path().join("sw");
        std::fs::create_dir(&sw).unwrap();
        for k in 1..=2 {
            std::fs::write(sw.join(format!("run-{k:04}")), "in the way").unwrap();
        }
        let mut a = args(&[
            "sweep",
            "--quiet",
            seed.to_str().unwrap(),
            "--vary",
            "joint.stiffness=1,2",
            "-o",
            sw.to_str().unwrap(),
        ]);
        if plot {
            a.push("--plot");
        }
        let (code, _, err) = run(&a);
        assert_eq!(code, Some(1), "plot {plot}: {err}");
        assert!(err.contains("all 2 runs of the sweep failed"), "{err}");
        let csv = std::fs::read_to_string(sw.join("sweep.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(csv.contains("not a folder"), "{csv}");
    }
}

/// A run killed with SIGKILL while writing leaves at most a temporary folder beside the output
/// folder; the next run into it removes it.
#[test]
fn the_next_run_removes_the_temporaries_of_a_killed_one() {
    let tmp = tempfile::tempdir().unwrap();
    let a = args(&["simulate", "--quiet", "-o", "out"]);
    let child = spawn(
        &a,
        &[("FLEXLINK_PAUSE_WRITE_AT", "2".into())],
        Some(tmp.path()),
    );
    std::thread::sleep(Duration::from_millis(1200));
    crate::common::files::signal(child.id(), "-KILL");
    let (code, _) = finish(child, Duration::from_secs(60));
    assert_eq!(code, None);
    assert_eq!(temporaries(tmp.path()).len(), 1, "the killed run's folder");
    let (code, err) = finish(spawn(&a, &[], Some(tmp.path())), Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    assert!(temporaries(tmp.path()).is_empty());
    assert!(Path::new(&tmp.path().join("out/summary.json")).exists());
}
