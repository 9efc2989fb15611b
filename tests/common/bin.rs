//! Running the `flexlink` binary and finding the shipped scenarios.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

/// The `flexlink` binary of this package.
pub fn flexlink() -> Command {
    Command::cargo_bin("flexlink").unwrap()
}

/// `scenarios/` of the package.
pub fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// A shipped scenario by file name.
pub fn scenario(name: &str) -> PathBuf {
    scenarios().join(name)
}

/// The shipped scenario `file` copied into `dir` as `loop.toml`, with `extra` (TOML tables)
/// appended.
pub fn scenario_with(dir: &Path, file: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario(file)).unwrap();
    let path = dir.join("loop.toml");
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path
}

/// The seed scenario, `scenarios/seed-eb-fractional.toml`.
pub fn seed() -> PathBuf {
    scenario("seed-eb-fractional.toml")
}

/// Run the binary: exit code, stdout, stderr.
pub fn run(args: &[&str]) -> (Option<i32>, String, String) {
    outcome(flexlink().args(args).output().unwrap())
}

/// [`run`] with `dir` as the working directory (for default output folders and `-o` names
/// relative to it).
pub fn run_in(dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    outcome(flexlink().args(args).current_dir(dir).output().unwrap())
}

fn outcome(out: std::process::Output) -> (Option<i32>, String, String) {
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Run the binary, assert exit code 0 (showing stderr otherwise), return stdout.
pub fn ok(args: &[&str]) -> String {
    let out = flexlink().args(args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
