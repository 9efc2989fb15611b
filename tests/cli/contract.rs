//! The command-line contract (SPEC.md): every command and flag, exit codes, files written.

use crate::common::bin::{run, scenarios};

#[test]
fn check_prints_a_resolved_scenario_that_checks_to_itself() {
    let seed = scenarios().join("seed-eb-fractional.toml");
    let (code, first, _) = run(&["check", seed.to_str().unwrap()]);
    assert_eq!(code, Some(0));
    assert!(first.contains("model = \"eb-fractional\""));
    assert!(first.contains("[simulation]") && first.contains("derivative = \"caputo\""));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("resolved.toml");
    std::fs::write(&p, &first).unwrap();
    let (code, second, err) = run(&["check", p.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    // Same content except the name, which defaults to the file stem but was written out.
    assert_eq!(first, second);
}

#[test]
fn set_edits_before_validation() {
    let seed = scenarios().join("seed-eb-fractional.toml");
    let s = seed.to_str().unwrap();
    let (code, out, _) = run(&[
        "check",
        s,
        "--set",
        "joint.stiffness=4.5",
        "--set",
        "input.kind=pulse",
        "--set",
        "input.duration=0.2",
    ]);
    assert_eq!(code, Some(0));
    assert!(out.contains("stiffness = 4.5"));
    assert!(out.contains("kind = \"pulse\"") && out.contains("duration = 0.2"));
    let (code, _, err) = run(&["check", s, "--set", "joint.order=2"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("--set joint.order=2") && err.contains("joint.order"),
        "{err}"
    );
    let (code, _, err) = run(&["check", s, "--set", "joint.nonsense=1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("nonsense"), "{err}");
    let (code, _, err) = run(&["check", s, "--set", "no-equals-sign"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("KEY=VALUE"), "{err}");
}

#[test]
fn init_templates_are_accepted_by_check_and_never_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["eb-fractional", "timoshenko-kv"] {
        let p = dir.path().join(format!("{model}.toml"));
        let (code, _, err) = run(&["init", p.to_str().unwrap(), "--model", model]);
        assert_eq!(code, Some(0), "{err}");
        let (code, out, err) = run(&["check", p.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{model}: {err}");
        assert!(out.contains(&format!("model = \"{model}\"")));
        let (code, _, err) = run(&["init", p.to_str().unwrap(), "--model", model]);
        assert_eq!(code, Some(2), "overwrote: {err}");
    }
    let (code, out, _) = run(&["init"]);
    assert_eq!(code, Some(0));
    assert!(out.starts_with("# flexlink scenario"));
}

#[test]
fn completions_for_each_shell() {
    for shell in ["bash", "zsh", "fish"] {
        let (code, out, _) = run(&["completions", shell]);
        assert_eq!(code, Some(0));
        assert!(
            out.contains("simulate") && out.contains("statespace"),
            "{shell}"
        );
    }
    let (code, _, _) = run(&["completions", "cmd.exe"]);
    assert_eq!(code, Some(2));
}

#[test]
fn bad_command_lines_exit_2() {
    for args in [
        vec!["frobnicate"],
        vec!["modes", "--format", "xml"],
        vec!["modes", "--method", "magic"],
        vec!["check"],
        vec!["sweep", "x.toml"],
        vec!["check", "/no/such/file.toml"],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn help_and_version() {
    let (code, out, _) = run(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(out.contains("simulate") && out.contains("Examples"));
    let (code, out, _) = run(&["--version"]);
    assert_eq!(code, Some(0));
    assert!(out.contains(env!("CARGO_PKG_VERSION")));
}
