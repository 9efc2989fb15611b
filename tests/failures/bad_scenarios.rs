//! The corpus of bad scenarios in tests/bad/: each file's first line says `# expect: KEY`.
//! Every one must exit with code 2, name the key and its location in the message, and write
//! nothing (SPEC.md "Exit codes").

use crate::common::bin::{flexlink, run};
use std::path::Path;

#[test]
fn every_bad_scenario_is_refused_with_its_key_and_writes_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let mut count = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
    {
        let text = std::fs::read_to_string(&path).unwrap();
        let key = text
            .lines()
            .next()
            .unwrap()
            .trim_start_matches("# expect:")
            .trim()
            .to_owned();
        let out = tempfile::tempdir().unwrap();
        let target = out.path().join("run");
        for args in [
            vec!["check".to_owned(), path.display().to_string()],
            vec![
                "simulate".to_owned(),
                path.display().to_string(),
                "-o".to_owned(),
                target.display().to_string(),
                "--quiet".to_owned(),
            ],
        ] {
            let assert = flexlink().args(&args).assert();
            let output = assert.get_output();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(
                output.status.code(),
                Some(2),
                "{}: {args:?} exit {:?}, stderr: {stderr}",
                path.display(),
                output.status.code()
            );
            assert!(
                stderr.contains(&key),
                "{}: message does not name `{key}`: {stderr}",
                path.display()
            );
            assert!(
                stderr.contains(&*path.file_name().unwrap().to_string_lossy()),
                "{}: message does not name the file: {stderr}",
                path.display()
            );
            assert!(!stderr.contains("panicked"), "{stderr}");
            assert!(
                output.stdout.is_empty(),
                "{}: wrote to stdout",
                path.display()
            );
            assert!(
                !target.exists(),
                "{}: created the output directory",
                path.display()
            );
        }
        count += 1;
    }
    assert!(count >= 20, "only {count} bad scenarios");
}

#[test]
fn errors_point_at_line_and_column() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let check = |name: &str| run(&["check", dir.join(name).to_str().unwrap()]).2;
    let stderr = check("negative-length.toml");
    // line 1 is the expect comment, line 2 model, line 3 [beam], line 4 `length = -0.96`
    assert!(
        stderr.contains("negative-length.toml:4:1: beam.length"),
        "{stderr}"
    );
    let stderr = check("string-for-number.toml");
    assert!(
        stderr.contains("string-for-number.toml:5:11: beam.density"),
        "{stderr}"
    );
}

/// `flexlink ARGS...`: exit code and stderr.
fn code_and_stderr(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, stderr) = run(args);
    (code, stderr)
}

fn bad(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/bad")
        .join(name)
        .display()
        .to_string()
}

const SEED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/seed-eb-fractional.toml"
);

#[test]
fn errors_show_the_line_with_a_caret_under_the_span() {
    let (code, err) = code_and_stderr(&["check", &bad("negative-length.toml")]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("\n  |\n4 | length = -0.96\n  | ^^^^^^^^^^^^^^"),
        "{err}"
    );
    // a wrong type underlines the value
    let (_, err) = code_and_stderr(&["check", &bad("string-for-number.toml")]);
    assert!(
        err.contains("5 | density = \"2710\"\n  |           ^^^^^^"),
        "{err}"
    );
    // a TOML syntax error too
    let (code, err) = code_and_stderr(&["check", &bad("not-toml.toml")]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not-toml.toml:2:23: not valid TOML"), "{err}");
    assert!(err.contains("2 | model = \"eb-fractional\n"), "{err}");
}

#[test]
fn unknown_keys_and_values_suggest_the_nearest_name() {
    let (_, err) = code_and_stderr(&["check", &bad("misspelt-key.toml")]);
    assert!(
        err.contains("joint.stifness: unknown key `stifness`: did you mean `stiffness`?"),
        "{err}"
    );
    let (code, err) = code_and_stderr(&["check", SEED, "--set", "input.kind=stepp"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("did you mean \"step\"?"), "{err}");
    // nothing near: no suggestion, the valid names
    let (_, err) = code_and_stderr(&["check", &bad("unknown-top-key.toml")]);
    assert!(!err.contains("did you mean"), "{err}");
    assert!(err.contains("the top level takes `version`"), "{err}");
}

#[test]
fn every_mistake_is_reported_at_once_sorted_by_line() {
    let (code, err) = code_and_stderr(&["check", &bad("incomplete.toml")]);
    assert_eq!(code, Some(2));
    let keys = [
        "incomplete.toml:3:2: beam.length",
        "incomplete.toml:3:2: beam.density",
        "incomplete.toml:3:2: beam.youngs_modulus",
        "incomplete.toml:7:1: joint.stifness",
        "incomplete.toml:9:9: modes.count",
        "incomplete.toml:11:10: simulation.method",
    ];
    let at: Vec<usize> = keys
        .iter()
        .map(|k| err.find(k).unwrap_or_else(|| panic!("no `{k}` in {err}")))
        .collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "not in order: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.matches("\nerror: ").count(), keys.len(), "{err}");
    assert!(err.contains("6 mistakes in the scenario"), "{err}");
}

#[test]
fn types_are_named_in_words_and_exact_floats_are_whole_numbers() {
    for (set, expect) in [
        (
            "modes.count=1.5",
            "expected a whole number, found the number 1.5",
        ),
        (
            "beam.length=\"x\"",
            "expected a number, found \"x\" in quotes",
        ),
        (
            "simulation.geometric_stiffening=1",
            "expected true or false",
        ),
    ] {
        let (code, err) = code_and_stderr(&["check", SEED, "--set", set]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(expect), "{set}: {err}");
        for jargon in ["f64", "i64", "invalid type", "floating point"] {
            assert!(!err.contains(jargon), "{set}: {err}");
        }
    }
    let out = flexlink()
        .args([
            "check",
            SEED,
            "--set",
            "output.every=1e2",
            "--set",
            "modes.count=8.0",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("every = 100") && text.contains("count = 8"),
        "{text}"
    );
}

#[test]
fn values_from_the_command_line_are_blamed_on_the_argument() {
    // input.frequency is missing because --set made the input a sine
    let (code, err) = code_and_stderr(&["check", SEED, "--set", "input.kind=sine"]);
    assert_eq!(code, Some(2));
    assert!(
        err.starts_with("error: --set input.kind=sine: input.frequency: is required"),
        "{err}"
    );
    assert!(!err.contains(".toml:"), "{err}");
    // a table made by --set
    let (code, err) = code_and_stderr(&["check", SEED, "--set", "a.b.c.d=1"]);
    assert_eq!(code, Some(2));
    assert!(
        err.starts_with("error: --set a.b.c.d=1: a: unknown key"),
        "{err}"
    );
    // an option that sets a key is named as that option
    let source = flexlink::scenario::Source::read(Path::new(SEED)).unwrap();
    let e = flexlink::scenario::load_with(
        &source,
        &[],
        &[flexlink::scenario::Override::new(
            "modes.count",
            "0",
            "--count",
        )],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "--count 0: modes.count: must be at least 1, got 0"
    );
}

#[test]
fn keys_that_do_not_apply_are_warnings_naming_the_key() {
    let source = flexlink::scenario::Source::read(Path::new(SEED)).unwrap();
    let loaded = flexlink::scenario::load_with(&source, &[], &[]).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let sets = ["input.frequency=2".to_owned(), "input.rate=1".to_owned()];
    let loaded = flexlink::scenario::load_with(&source, &sets, &[]).unwrap();
    let keys: Vec<_> = loaded
        .warnings
        .iter()
        .map(|w| w.key.clone().unwrap())
        .collect();
    assert_eq!(keys, ["input.frequency", "input.rate"]);
    assert_eq!(
        loaded.warnings[0].to_string(),
        "--set input.frequency=2: input.frequency: does not apply to input.kind = \"step\" and is ignored"
    );
    // in the file: the line with a caret
    let text = source
        .text
        .replace("kind = \"step\"", "kind = \"step\"\nrate = 3.0");
    let loaded = flexlink::scenario::load_with(
        &flexlink::scenario::Source {
            text,
            path: source.path.clone(),
        },
        &[],
        &[],
    )
    .unwrap();
    let w = loaded.warnings[0].to_string();
    assert!(
        w.contains("input.rate: does not apply") && w.contains("| rate = 3.0\n"),
        "{w}"
    );
    // every shipped scenario and template loads without a warning
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")).unwrap()
    {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let source = flexlink::scenario::Source::read(&path).unwrap();
            let loaded = flexlink::scenario::load_with(&source, &[], &[]).unwrap();
            assert!(
                loaded.warnings.is_empty(),
                "{}: {:?}",
                path.display(),
                loaded.warnings
            );
        }
    }
}
