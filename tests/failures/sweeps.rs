//! Sweeps at scale (issue 14, item 5): the run count is said before starting and checked
//! against `--max-runs`; finished rows are appended to `sweep.partial.csv` as runs end; an
//! interrupted sweep (SIGINT or SIGKILL) keeps them, `--resume` runs only the missing ones, and
//! the final `sweep.csv` equals an uninterrupted sweep's in every column but `wall_s`; shards
//! behave the same.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::bin::{run, seed};
use crate::common::files::{finish, signal, snapshot, spawn, temporaries};

/// A sweep of 12 short runs into `dir`, with extra flags.
fn sweep_args(dir: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        seed().to_str().unwrap(),
        "--vary",
        "joint.stiffness=1:12:1",
        "--set",
        "simulation.duration=0.02",
        "--set",
        "simulation.step=1e-3",
        "-j",
        "2",
        "-o",
        dir.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn ok(args: &[String]) -> String {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = run(&a);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    err
}

fn rows(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn the_run_count_is_said_and_checked_against_max_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("sw");
    let err = ok(&sweep_args(&d, &["--no-series"]));
    assert!(err.contains("sweep: 12 runs"), "{err}");
    let a = sweep_args(&d, &["--no-series", "--max-runs", "11"]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, _, err) = run(&a);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("12 runs, more than --max-runs 11"), "{err}");
    // a shard counts its own runs
    let err = ok(&sweep_args(
        &d,
        &["--no-series", "--max-runs", "6", "--shard", "1/2"],
    ));
    assert!(
        err.contains("sweep: 6 runs (shard 1/2 of 12 combinations)"),
        "{err}"
    );
    // the default limit: 10 000
    let seed = seed();
    let (code, _, err) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.stiffness=1:1e6:1",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("1000000 runs, more than --max-runs 10000"),
        "{err}"
    );
}

/// Interrupt a sweep (SIGINT, then SIGKILL) after some runs have finished: the finished rows
/// are in `sweep.partial.csv`, `--resume` runs only the rest, and the final `sweep.csv` and the
/// series folders equal those of an uninterrupted sweep (but `wall_s`); no partial file or
/// temporary is left.
#[test]
fn an_interrupted_sweep_resumes_to_the_uninterrupted_result() {
    let reference = tempfile::tempdir().unwrap();
    let rd = reference.path().join("sw");
    ok(&sweep_args(&rd, &[]));
    assert!(!rd.join("sweep.partial.csv").exists());
    let want = snapshot(&rd);
    for shard in [None, Some("2/3")] {
        for sig in ["-INT", "-KILL"] {
            let tmp = tempfile::tempdir().unwrap();
            let d = tmp.path().join("sw");
            let mut extra = vec![];
            if let Some(s) = shard {
                extra.extend(["--shard", s]);
            }
            let args = sweep_args(&d, &extra);
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            // each run sleeps 300 ms (test hook): kill after 3 rows (2 of a shard's 4)
            let after = if shard.is_some() { 2 } else { 3 };
            let child = spawn(&a, &[("FLEXLINK_SLOW_RUN_MS", "300".into())], None);
            let pid = child.id();
            let partial = d.join(match shard {
                Some(_) => "sweep-2-of-3.partial.csv",
                None => "sweep.partial.csv",
            });
            let start = Instant::now();
            while rows(&partial) < after {
                assert!(start.elapsed() < Duration::from_secs(60), "no rows appear");
                std::thread::sleep(Duration::from_millis(20));
            }
            signal(pid, sig);
            let (code, err) = finish(child, Duration::from_secs(60));
            let before = rows(&partial);
            match sig {
                "-INT" => {
                    assert_eq!(code, Some(1), "{err}");
                    assert!(err.contains("--resume"), "{err}");
                }
                _ => assert_eq!(code, None),
            }
            let total = if shard.is_some() { 4 } else { 12 };
            assert!(
                before >= after && before < total,
                "{sig}: {before} rows kept"
            );
            let mut resumed = args.clone();
            resumed.push("--resume".into());
            let err = ok(&resumed);
            assert!(
                err.contains(&format!("sweep: {} runs", total - before)),
                "{sig}: {err}"
            );
            assert!(!partial.exists());
            assert!(temporaries(&d).is_empty());
            let got = snapshot(&d);
            match shard {
                None => assert_eq!(got, want, "{sig}"),
                Some(_) => {
                    // the shard's rows and folders are the reference's runs 2, 5, 8, 11
                    let csv = &got[Path::new("sweep-2-of-3.csv")];
                    let full = &want[Path::new("sweep.csv")];
                    let mut lines = full.lines();
                    let mut expect = vec![lines.next().unwrap().to_owned()];
                    expect.extend(
                        lines
                            .filter(|l| {
                                let r: usize = l.split(',').next().unwrap().parse().unwrap();
                                (r - 1) % 3 == 1
                            })
                            .map(str::to_owned),
                    );
                    assert_eq!(*csv, expect.join("\n"), "{sig}");
                    for (p, v) in &got {
                        if p.starts_with("run-0002") || p.starts_with("run-0011") {
                            assert_eq!(want.get(p), Some(v), "{p:?}");
                        }
                    }
                }
            }
        }
    }
}

/// `--resume` of a complete sweep runs nothing; `--resume` against another sweep's partial
/// file is refused (exit 2) rather than mixing the two.
#[test]
fn resume_checks_that_the_partial_file_is_of_this_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("sw");
    ok(&sweep_args(&d, &["--no-series"]));
    let err = ok(&sweep_args(&d, &["--no-series", "--resume"]));
    assert!(err.contains("nothing to resume"), "{err}");
    std::fs::write(
        d.join("sweep.partial.csv"),
        "run,joint.damping,peak_tip_deflection_m\n1,0.5,1\n",
    )
    .unwrap();
    let a = sweep_args(&d, &["--no-series", "--resume"]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, _, err) = run(&a);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is not of this sweep"), "{err}");
}
