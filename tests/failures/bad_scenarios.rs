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
