//! Fault injection (issue 15, acceptance; README "Guarantees"): a failing writer at every file
//! of a run (disk full), SIGINT / SIGTERM / SIGKILL at random points of a run (while it computes
//! and while each file is written), two concurrent runs into one folder, a symlink planted at
//! every name flexlink writes, device and FIFO targets. After each: the output folder holds the
//! complete old set or the complete new set, nothing outside it changed, no temporary is left
//! (or, after SIGKILL, one that the next run removes), and the exit code and message are as
//! documented.
//!
//! The hooks (`FLEXLINK_FAIL_WRITE_AT=N`, `FLEXLINK_PAUSE_WRITE_AT=N`) exist in debug and test
//! builds only (src/output/files.rs).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::files::{finish, mkfifo, mknod, signal, snapshot, spawn, temporaries, Rng};

/// The files of a run with `--plot`, in the order they are written.
const SET: [&str; 8] = [
    "tip.csv",
    "modal.csv",
    "modes.csv",
    "poles.csv",
    "scenario.toml",
    "summary.json",
    "tip.svg",
    "modes.svg",
];

/// `simulate` of the built-in arm into `out` (relative to the working folder) with the joint
/// stiffness `c`: a short run, so the set is small and quick.
fn run_args(c: &str) -> Vec<String> {
    [
        "simulate",
        "--quiet",
        "--plot",
        "-o",
        "out",
        "--set",
        "simulation.duration=0.05",
        "--set",
        "simulation.step=1e-3",
        "--set",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("joint.stiffness={c}")])
    .collect()
}

/// The complete set of a run with stiffness `c`, made in a folder of its own.
fn reference(c: &str) -> BTreeMap<PathBuf, String> {
    let tmp = tempfile::tempdir().unwrap();
    let args = run_args(c);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err) = finish(spawn(&args, &[], Some(tmp.path())), Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    let snap = snapshot(&tmp.path().join("out"));
    assert_eq!(snap.len(), SET.len(), "{snap:?}");
    snap
}

/// A working folder whose `out/` holds the complete old set (stiffness 2), and a file of the
/// user's beside it.
fn with_old_set() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    let args = run_args("2");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err) = finish(spawn(&args, &[], Some(tmp.path())), Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    std::fs::write(tmp.path().join("mine.txt"), "the user's").unwrap();
    tmp
}

/// The old set, the new set, or neither (then the test fails with what the folder holds).
fn assert_old_or_new(
    out: &Path,
    old: &BTreeMap<PathBuf, String>,
    new: &BTreeMap<PathBuf, String>,
    what: &str,
) -> bool {
    let now = snapshot(out);
    assert!(
        now == *old || now == *new,
        "{what}: the folder holds a mixed set: {:?}",
        now.keys().collect::<Vec<_>>()
    );
    now == *new
}

fn assert_outside_unchanged(work: &Path, what: &str) {
    assert_eq!(
        std::fs::read_to_string(work.join("mine.txt")).unwrap(),
        "the user's",
        "{what}"
    );
    let names: Vec<String> = std::fs::read_dir(work)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, ["mine.txt", "out"], "{what}: left beside the folder");
}

/// Disk full at every file of a run (the N-th file's writer fails with ENOSPC after its first
/// bytes): exit 1, the message names the file and the OS error, the folder keeps the complete
/// old set, nothing is left beside it. With N past the last file, the run succeeds with the
/// complete new set.
#[test]
fn disk_full_at_every_file_keeps_the_old_set() {
    let old_ref = reference("2");
    let new = reference("5");
    let work = with_old_set();
    let out = work.path().join("out");
    assert_eq!(snapshot(&out), old_ref);
    let args = run_args("5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    for (n, name) in SET.iter().enumerate() {
        let env = [("FLEXLINK_FAIL_WRITE_AT", (n + 1).to_string())];
        let (code, err) = finish(
            spawn(&args, &env, Some(work.path())),
            Duration::from_secs(60),
        );
        assert_eq!(code, Some(1), "file {name}: {err}");
        assert!(
            err.contains("No space left on device") && err.contains(name),
            "file {name}: {err}"
        );
        assert_eq!(snapshot(&out), old_ref, "disk full at {name}");
        assert_outside_unchanged(work.path(), name);
    }
    let env = [("FLEXLINK_FAIL_WRITE_AT", (SET.len() + 1).to_string())];
    let (code, err) = finish(
        spawn(&args, &env, Some(work.path())),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(snapshot(&out), new);
    assert_outside_unchanged(work.path(), "after success");
}

/// SIGINT, SIGTERM and SIGKILL at random points of a run: while it computes (a random delay)
/// and while a random file of the set is being written (the writer paused there). After
/// SIGINT/SIGTERM: exit 1, "interrupted", the old set, nothing beside it. After SIGKILL: the
/// old set, at most a temporary beside it, which the next run removes.
#[test]
fn signals_at_random_points_of_a_run_leave_the_old_or_the_new_set() {
    let old_ref = reference("2");
    let new = reference("5");
    let mut rng = Rng::new();
    let args = run_args("5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    for sig in ["-INT", "-TERM", "-KILL"] {
        for trial in 0..3 {
            let work = with_old_set();
            let out = work.path().join("out");
            let (env, delay) = if trial == 0 {
                // a random delay: computing, writing or done
                (vec![], Duration::from_millis(50 + rng.below(400)))
            } else {
                // while the k-th file is being written
                let k = 1 + rng.below(SET.len() as u64);
                (
                    vec![("FLEXLINK_PAUSE_WRITE_AT", k.to_string())],
                    Duration::from_millis(1200),
                )
            };
            let what = format!("{sig} trial {trial} {env:?} after {delay:?}");
            let child = spawn(&args, &env, Some(work.path()));
            let pid = child.id();
            std::thread::sleep(delay);
            signal(pid, sig);
            let (code, err) = finish(child, Duration::from_secs(60));
            let got_new = assert_old_or_new(&out, &old_ref, &new, &what);
            if trial > 0 {
                assert!(!got_new, "{what}: signalled while writing, yet the new set");
            }
            match (sig, code) {
                // finished before the signal came
                (_, Some(0)) => assert!(got_new, "{what}"),
                // SIGKILL, or a signal before the handler was installed
                (_, None) => {
                    // at most a temporary, which the next run removes
                    let (code, e) = finish(
                        spawn(&args, &[], Some(work.path())),
                        Duration::from_secs(60),
                    );
                    assert_eq!(code, Some(0), "{what}: {e}");
                    assert_eq!(snapshot(&out), new, "{what}");
                }
                (_, Some(1)) => {
                    assert!(err.contains("interrupted"), "{what}: {err}");
                    assert!(!got_new, "{what}");
                }
                _ => panic!("{what}: exit {code:?}: {err}"),
            }
            assert_outside_unchanged(work.path(), &what);
            assert!(temporaries(&out).is_empty(), "{what}");
        }
    }
}

/// Two runs into one folder at once: the second is refused (exit 1, "in use") while the first
/// holds the folder's lock; the first ends with its complete set.
#[test]
fn a_second_concurrent_run_into_the_folder_is_refused() {
    let new = reference("5");
    let work = with_old_set();
    let out = work.path().join("out");
    let args = run_args("5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let other = run_args("7");
    let other: Vec<&str> = other.iter().map(String::as_str).collect();
    // the first pauses in its first file, holding the lock
    let first = spawn(
        &args,
        &[("FLEXLINK_PAUSE_WRITE_AT", "1".into())],
        Some(work.path()),
    );
    std::thread::sleep(Duration::from_millis(1000));
    let (code, err) = finish(
        spawn(&other, &[], Some(work.path())),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("in use by another flexlink run"), "{err}");
    let (code, err) = finish(first, Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(snapshot(&out), new);
    assert_outside_unchanged(work.path(), "concurrent");
}

/// A symlink planted at every name a run writes (pointing outside the output folder): the
/// files outside are never written; the folder ends with regular files of the new set (the
/// symlinks themselves are replaced).
#[test]
fn symlinks_at_every_name_are_never_followed() {
    let new = reference("5");
    let work = with_old_set();
    let out = work.path().join("out");
    let victims = tempfile::tempdir().unwrap();
    for name in SET {
        let victim = victims.path().join(name);
        std::fs::write(&victim, "precious").unwrap();
        std::fs::remove_file(out.join(name)).unwrap();
        std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
    }
    let args = run_args("5");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err) = finish(
        spawn(&args, &[], Some(work.path())),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    for name in SET {
        assert_eq!(
            std::fs::read_to_string(victims.path().join(name)).unwrap(),
            "precious",
            "{name} was written through its symlink"
        );
        assert!(
            std::fs::symlink_metadata(out.join(name))
                .unwrap()
                .file_type()
                .is_file(),
            "{name}"
        );
    }
    assert_eq!(snapshot(&out), new);
    // a single-file target that is a symlink to a regular file: the link itself is replaced
    let victim = victims.path().join("modes-victim.csv");
    std::fs::write(&victim, "precious").unwrap();
    let link = work.path().join("modes.csv");
    std::os::unix::fs::symlink(&victim, &link).unwrap();
    let (code, err) = finish(
        spawn(
            &["modes", "--format", "csv", "-o", link.to_str().unwrap()],
            &[],
            None,
        ),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(std::fs::symlink_metadata(&link).unwrap().is_file());
    assert!(std::fs::read_to_string(&link).unwrap().starts_with("mode,"));
}

/// A symlink planted at every name a sweep writes (`sweep.csv`, `sweep.partial.csv`,
/// `sweep.svg`, the lock file, a `run-NNNN` folder) pointing outside: nothing outside is
/// written, the sweep ends with its own files and folders.
#[test]
fn symlinks_at_every_name_of_a_sweep_are_never_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("sw");
    std::fs::create_dir(&d).unwrap();
    let victims = tempfile::tempdir().unwrap();
    for name in [
        "sweep.csv",
        "sweep.partial.csv",
        "sweep.svg",
        ".flexlink-sweep.lock",
    ] {
        let victim = victims.path().join(name);
        std::fs::write(&victim, "precious").unwrap();
        std::os::unix::fs::symlink(&victim, d.join(name)).unwrap();
    }
    let victim_dir = victims.path().join("run-0001");
    std::fs::create_dir(&victim_dir).unwrap();
    std::fs::write(victim_dir.join("tip.csv"), "precious").unwrap();
    std::os::unix::fs::symlink(&victim_dir, d.join("run-0001")).unwrap();
    let before = snapshot(victims.path());
    let seed = crate::common::bin::seed();
    let (code, err) = finish(
        spawn(
            &[
                "sweep",
                "--quiet",
                seed.to_str().unwrap(),
                "--vary",
                "joint.stiffness=1,2",
                "--plot",
                "--set",
                "simulation.duration=0.01",
                "--set",
                "simulation.step=1e-3",
                "-o",
                d.to_str().unwrap(),
            ],
            &[],
            None,
        ),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        snapshot(victims.path()),
        before,
        "written through a symlink"
    );
    assert!(std::fs::read_to_string(d.join("sweep.csv"))
        .unwrap()
        .starts_with("run,"));
    assert!(std::fs::symlink_metadata(d.join("run-0001"))
        .unwrap()
        .is_dir());
    assert!(!d.join("sweep.partial.csv").exists());
}

/// `-o` onto a FIFO streams into it (a reader gets the CSV) and the FIFO stays a FIFO; a
/// symlink to it is written through (it leads to a stream, not a file).
#[test]
fn a_fifo_target_is_written_into_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("pipe");
    mkfifo(&fifo);
    for target in [fifo.clone(), tmp.path().join("link")] {
        if target != fifo {
            std::os::unix::fs::symlink(&fifo, &target).unwrap();
        }
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
        };
        let (code, err) = finish(
            spawn(
                &["modes", "--format", "csv", "-o", target.to_str().unwrap()],
                &[],
                None,
            ),
            Duration::from_secs(60),
        );
        assert_eq!(code, Some(0), "{err}");
        let got = reader.join().unwrap();
        assert!(got.starts_with("mode,lambda_per_m"), "{got}");
        assert!(std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo());
    }
    assert!(temporaries(tmp.path()).is_empty());
}

/// `-o` onto a character device (a null device node made with mknod in the temporary folder)
/// writes into it and leaves it a device: the defect replaced `/dev/null` with a regular file.
/// Skipped (passes with a note) when mknod is not permitted (not root).
#[test]
fn a_device_target_is_written_into_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let dev = tmp.path().join("null");
    if !mknod(&dev, "c", 1, 3) {
        eprintln!("skipped: mknod is not permitted here (not root)");
        return;
    }
    for args in [
        vec!["modes", "--format", "csv", "-o"],
        vec!["frf", "--points", "5", "-o"],
        vec!["statespace", "-o"],
    ] {
        let mut a = args.clone();
        a.push(dev.to_str().unwrap());
        let (code, err) = finish(spawn(&a, &[], None), Duration::from_secs(60));
        assert_eq!(code, Some(0), "{args:?}: {err}");
        let meta = std::fs::symlink_metadata(&dev).unwrap();
        assert!(
            meta.file_type().is_char_device(),
            "{args:?} replaced the device"
        );
    }
    let names: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert_eq!(names.len(), 1, "no temporary beside the device");
}
