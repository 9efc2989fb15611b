//! Folder snapshots and process helpers of the file-safety tests (tests/failures/fault_injection.rs,
//! files.rs, sweeps.rs): what a folder holds, whether it is one complete set, signals.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::cargo::CommandCargoExt;

/// Everything under `dir`: relative path -> content (`<symlink to X>` for a symlink, `<dir>`
/// for a folder), with the `wall_time_s` line of `summary.json` and the `wall_s` column of a
/// sweep CSV blanked (they differ between identical runs). Lock files are left out.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let rel = p.strip_prefix(root).unwrap().to_owned();
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(".flexlink-") && name.ends_with(".lock") {
            continue;
        }
        let meta = std::fs::symlink_metadata(&p).unwrap();
        if meta.file_type().is_symlink() {
            out.insert(
                rel,
                format!("<symlink to {:?}>", std::fs::read_link(&p).unwrap()),
            );
        } else if meta.is_dir() {
            out.insert(rel, "<dir>".into());
            walk(root, &p, out);
        } else {
            let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
            out.insert(rel, blank_wall_time(&name, &text));
        }
    }
}

fn blank_wall_time(name: &str, text: &str) -> String {
    if name == "summary.json" {
        return text
            .lines()
            .filter(|l| !l.contains("\"wall_time_s\""))
            .collect::<Vec<_>>()
            .join("\n");
    }
    if name.starts_with("sweep") && name.ends_with(".csv") {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let wall = header.iter().position(|h| *h == "wall_s");
        let mut out = vec![header.join(",")];
        for l in lines {
            let mut f: Vec<&str> = l.split(',').collect();
            if let Some(j) = wall {
                if j < f.len() {
                    f[j] = "";
                }
            }
            out.push(f.join(","));
        }
        return out.join("\n");
    }
    text.to_owned()
}

/// Names in `dir` that are flexlink temporaries (`.NAME.flexlink-PID-RANDOM`).
pub fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(".flexlink-") && !n.ends_with(".lock"))
                .collect()
        })
        .unwrap_or_default()
}

/// Send `sig` (`-INT`, `-TERM`, `-KILL`) to `pid`.
pub fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Start the binary with `args` and `env` (stdout and stderr piped).
pub fn spawn(args: &[&str], env: &[(&str, String)], cwd: Option<&Path>) -> Child {
    let mut c = Command::cargo_bin("flexlink").unwrap();
    c.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    c.spawn().unwrap()
}

/// Wait for `child` at most `limit`: exit code (None for a signal) and stderr.
pub fn finish(child: Child, limit: Duration) -> (Option<i32>, String) {
    let start = Instant::now();
    let mut child = child;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("the run did not finish in {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Make a node with `mknod` (a device node for the tests, inside a temporary folder); false
/// when not permitted (not root).
pub fn mknod(path: &Path, kind: &str, major: u32, minor: u32) -> bool {
    Command::new("mknod")
        .arg(path)
        .arg(kind)
        .arg(major.to_string())
        .arg(minor.to_string())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Make a FIFO.
pub fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

/// A small pseudo-random sequence (xorshift), seeded from the clock unless
/// `FLEXLINK_TEST_SEED` is set; the seed is printed so that a failure can be replayed.
pub struct Rng(u64);

impl Rng {
    /// A new sequence.
    pub fn new() -> Self {
        let seed = std::env::var("FLEXLINK_TEST_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| {
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .unwrap()
                    .as_nanos() as u64
                    | 1
            });
        eprintln!("FLEXLINK_TEST_SEED={seed}");
        Rng(seed)
    }

    /// A number in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % n
    }
}
