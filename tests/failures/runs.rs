//! Failure behaviour (issue 7): unwritable outputs, interruption. A clear message, exit code 1
//! (failure while running), and no truncated or half-written file.

use assert_cmd::cargo::CommandCargoExt;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn unwritable_output_directory_is_exit_1_with_the_path() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let target = file.join("out");
    let out = Command::cargo_bin("flexlink")
        .unwrap()
        .args([
            "simulate",
            "--quiet",
            "-o",
            target.to_str().unwrap(),
            "--set",
            "simulation.duration=0.01",
            "--set",
            "simulation.step=1e-3",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot write") && err.contains("a-file"),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1);
}

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// A long run interrupted by SIGINT or SIGTERM: exit 1, the message, and nothing in the output
/// directory (a run writes nothing until it has succeeded; a file being written is removed).
#[test]
fn interrupted_runs_leave_nothing_behind() {
    for sig in ["-INT", "-TERM"] {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("out");
        let child = Command::cargo_bin("flexlink")
            .unwrap()
            .args([
                "simulate",
                "--quiet",
                "-o",
                target.to_str().unwrap(),
                "--set",
                "simulation.duration=300",
                "--set",
                "simulation.step=1e-5",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(700));
        signal(child.id(), sig);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{sig}: {err}");
        assert!(err.contains("interrupted"), "{err}");
        assert!(
            !target.exists() || std::fs::read_dir(&target).unwrap().next().is_none(),
            "{sig}: files left"
        );
    }
}

/// Regression: the closed-loop poles of a free joint (no spring, no damper) at a fractional
/// order looped forever in nalgebra's uncapped eigenvalue iteration on the nilpotent blocks of
/// the rigid mode. Now: a capped Schur iteration, the no-damper case solved as an ODE, and one
/// pole at the origin.
#[test]
fn free_joint_poles_terminate() {
    for sets in [
        vec!["joint.stiffness=0", "joint.damping=0", "joint.order=0.5"],
        vec!["joint.stiffness=0", "joint.order=0.7"],
    ] {
        let mut args = vec!["modes", "--poles", "--format", "csv"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let mut child = Command::cargo_bin("flexlink")
            .unwrap()
            .args(&args)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                panic!("{sets:?}: modes --poles did not finish in 60 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        assert!(status.success(), "{sets:?}");
        let mut out = String::new();
        std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut out).unwrap();
        let origin = out
            .lines()
            .skip(1)
            .filter(|l| {
                l.starts_with(|c: char| c.is_ascii_digit())
                    && l.split(',').nth(1) == Some("0.0")
                    && l.split(',').nth(2) == Some("0.0")
            })
            .count();
        assert_eq!(origin, 1, "{sets:?}: {out}");
    }
}
