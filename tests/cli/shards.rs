//! A sweep spread over shards run by GNU parallel (README "Sweeps", issue 14 item 5): the
//! shards' rows, merged by the README's shell line, equal the single-machine sweep (every column
//! but `wall_s`). Skipped with a message where `parallel` is not installed (`.ci/run` installs
//! the Debian package when it can).

use crate::common::bin::seed;
use std::process::Command;

const ARGS: [&str; 10] = [
    "--quiet",
    "--no-series",
    "--vary",
    "joint.stiffness=1:3:1",
    "--vary",
    "joint.damping=0.1,0.5",
    "--set",
    "simulation.duration=0.05",
    "--set",
    "simulation.step=1e-3",
];

/// The rows of a `sweep.csv` without its `wall_s` column.
fn rows_without_wall(text: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_s").unwrap();
    std::iter::once(header.iter().map(|s| s.to_string()).collect())
        .chain(lines.map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, s)| s.to_owned())
                .collect()
        }))
        .collect()
}

#[test]
fn shards_run_by_gnu_parallel_merge_into_the_single_sweep() {
    let has_parallel = Command::new("parallel")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_parallel {
        eprintln!("SKIPPED: GNU parallel is not installed (apt-get install parallel)");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_flexlink");
    let seed = seed();
    let single = tmp.path().join("single");
    let status = Command::new(bin)
        .args(["sweep", seed.to_str().unwrap(), "-j", "1", "-o"])
        .arg(&single)
        .args(ARGS)
        .status()
        .unwrap();
    assert!(status.success());
    // three shards, two at a time, into one folder (each has its own partial file and lock)
    let shards = tmp.path().join("shards");
    let status = Command::new("parallel")
        .args(["--will-cite", "-j", "2", "--halt", "now,fail=1"])
        .arg(bin)
        .args([
            "sweep",
            seed.to_str().unwrap(),
            "-j",
            "1",
            "--shard",
            "{}/3",
            "-o",
        ])
        .arg(&shards)
        .args(ARGS)
        .args([":::", "1", "2", "3"])
        .status()
        .unwrap();
    assert!(status.success(), "parallel: {status}");
    // the README's merge line
    let merged = Command::new("sh")
        .current_dir(&shards)
        .args([
            "-c",
            "{ head -n1 sweep-1-of-3.csv; tail -q -n +2 sweep-*-of-3.csv | sort -t, -k1,1n; }",
        ])
        .output()
        .unwrap();
    assert!(merged.status.success());
    let whole = std::fs::read_to_string(single.join("sweep.csv")).unwrap();
    let merged = String::from_utf8(merged.stdout).unwrap();
    let (a, b) = (rows_without_wall(&whole), rows_without_wall(&merged));
    assert_eq!(a.len(), 7, "header + 6 runs");
    assert_eq!(a, b);
}
