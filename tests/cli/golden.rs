//! The restructuring guard (issue 11): every case of `tests/golden/cases.txt` is run through the
//! binary and its stdout, exit code and files are compared with the outputs recorded before the
//! restructuring (`tests/golden/record.sh`, binary of commit a1733e0).
//!
//! Numbers agree to `1e-12` relative: `|a - b| <= 1e-12 max(|a|, |b|, scale)`, where `scale` is
//! the largest magnitude of the CSV column (so that round-off around a zero crossing of a
//! column is measured against the column, not against the zero) and `0` for a number in free
//! text. Text that is not a number must be identical. CSV columns are matched by header name,
//! so columns appended later (SPEC.md's sensor columns) do not break the guard; JSON objects
//! may gain keys. Wall-clock times (`wall_time_s`, `wall_s`) are not compared.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

const REL: f64 = 1e-12;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// One case: its name and its arguments, split as the shell does for `cases.txt`'s simple
/// syntax (whitespace-separated words, double quotes removed).
fn cases() -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(golden_dir().join("cases.txt")).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (name, args) = l.split_once('|').unwrap();
            let words = args
                .split_whitespace()
                .map(|w| w.replace('"', ""))
                .collect();
            (name.trim().to_owned(), words)
        })
        .collect()
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    a == b || (a - b).abs() <= REL * a.abs().max(b.abs()).max(scale)
}

/// Compare free text word by word: numbers to [`REL`], everything else exactly.
fn compare_text(want: &str, got: &str, what: &str) -> Result<(), String> {
    let split = |s: &str| -> Vec<String> {
        s.split(|c: char| c.is_whitespace() || ",=[]()\"".contains(c))
            .filter(|w| !w.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let (w, g) = (split(want), split(got));
    if w.len() != g.len() {
        return Err(format!(
            "{what}: {} words recorded, {} now",
            w.len(),
            g.len()
        ));
    }
    for (i, (a, b)) in w.iter().zip(&g).enumerate() {
        let same = match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(x), Ok(y)) => close(x, y, 0.0) || (x.is_nan() && y.is_nan()),
            _ => a == b,
        };
        if !same {
            return Err(format!("{what}: word {i}: recorded {a:?}, now {b:?}"));
        }
    }
    Ok(())
}

fn compare_csv(want: &str, got: &str, what: &str) -> Result<(), String> {
    let read = |s: &str| -> (Vec<String>, Vec<Vec<String>>) {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(s.as_bytes());
        let mut rows: Vec<Vec<String>> = r
            .records()
            .map(|rec| rec.unwrap().iter().map(str::to_owned).collect())
            .collect();
        if rows.is_empty() {
            return (vec![], vec![]);
        }
        let header = rows.remove(0);
        (header, rows)
    };
    let (wh, wr) = read(want);
    let (gh, gr) = read(got);
    // headerless matrices (statespace CSV) have numeric first rows: compare as text
    if wh.iter().any(|h| h.parse::<f64>().is_ok()) {
        return compare_text(want, got, what);
    }
    if wr.len() != gr.len() {
        return Err(format!(
            "{what}: {} rows recorded, {} now",
            wr.len(),
            gr.len()
        ));
    }
    for (j, name) in wh.iter().enumerate() {
        if name == "wall_s" {
            continue;
        }
        let Some(k) = gh.iter().position(|h| h == name) else {
            return Err(format!("{what}: column {name} is gone"));
        };
        let scale = wr
            .iter()
            .filter_map(|r| r[j].parse::<f64>().ok())
            .fold(
                0.0_f64,
                |m, x| if x.is_finite() { m.max(x.abs()) } else { m },
            );
        for (i, (a, b)) in wr.iter().zip(&gr).enumerate() {
            let (a, b) = (&a[j], &b[k]);
            let same = match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(y)) => close(x, y, scale) || (x.is_nan() && y.is_nan()),
                _ => a == b,
            };
            if !same {
                return Err(format!(
                    "{what}: row {i} column {name}: recorded {a}, now {b}"
                ));
            }
        }
    }
    Ok(())
}

fn compare_json(
    want: &serde_json::Value,
    got: &serde_json::Value,
    path: &str,
) -> Result<(), String> {
    use serde_json::Value;
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            for (k, v) in w {
                if k == "wall_time_s" || k == "wall_s" {
                    continue;
                }
                let gv = g.get(k).ok_or_else(|| format!("{path}.{k} is gone"))?;
                compare_json(v, gv, &format!("{path}.{k}"))?;
            }
            Ok(())
        }
        (Value::Array(w), Value::Array(g)) => {
            if w.len() != g.len() {
                return Err(format!(
                    "{path}: {} items recorded, {} now",
                    w.len(),
                    g.len()
                ));
            }
            // a matrix is compared against its largest entry
            let scale = w
                .iter()
                .flat_map(|v| match v {
                    Value::Array(r) => r.iter().filter_map(Value::as_f64).collect::<Vec<_>>(),
                    v => v.as_f64().into_iter().collect(),
                })
                .fold(0.0_f64, |m, x| m.max(x.abs()));
            for (i, (a, b)) in w.iter().zip(g).enumerate() {
                match (a.as_f64(), b.as_f64()) {
                    (Some(x), Some(y)) if !close(x, y, scale) => {
                        return Err(format!("{path}[{i}]: recorded {x}, now {y}"))
                    }
                    (Some(_), Some(_)) => {}
                    _ => match (a, b) {
                        (Value::Array(ra), Value::Array(rb)) if ra.len() == rb.len() => {
                            for (jj, (x, y)) in ra.iter().zip(rb).enumerate() {
                                match (x.as_f64(), y.as_f64()) {
                                    (Some(x), Some(y)) if !close(x, y, scale) => {
                                        return Err(format!(
                                            "{path}[{i}][{jj}]: recorded {x}, now {y}"
                                        ))
                                    }
                                    (Some(_), Some(_)) => {}
                                    _ => compare_json(x, y, &format!("{path}[{i}][{jj}]"))?,
                                }
                            }
                        }
                        _ => compare_json(a, b, &format!("{path}[{i}]"))?,
                    },
                }
            }
            Ok(())
        }
        (Value::Number(a), Value::Number(b)) => {
            let (x, y) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            if close(x, y, 0.0) {
                Ok(())
            } else {
                Err(format!("{path}: recorded {x}, now {y}"))
            }
        }
        (a, b) if a == b => Ok(()),
        (a, b) => Err(format!("{path}: recorded {a}, now {b}")),
    }
}

fn compare_file(want: &Path, got: &Path, what: &str) -> Result<(), String> {
    let w = std::fs::read_to_string(want).unwrap();
    let g = std::fs::read_to_string(got).map_err(|e| format!("{what}: {e}"))?;
    match want.extension().and_then(|e| e.to_str()) {
        Some("csv") => compare_csv(&w, &g, what),
        Some("json") => compare_json(
            &serde_json::from_str(&w).unwrap(),
            &serde_json::from_str(&g).map_err(|e| format!("{what}: {e}"))?,
            what,
        ),
        _ => compare_text(&w, &g, what),
    }
}

fn files_under(dir: &Path) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out
}

fn run_case(name: &str, args: &[String]) -> Result<(), String> {
    let recorded = golden_dir().join(name);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let args: Vec<String> = args
        .iter()
        .map(|a| a.replace("{out}", out.to_str().unwrap()))
        .collect();
    let run = Command::new(env!("CARGO_BIN_EXE_flexlink"))
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let exit: i32 = std::fs::read_to_string(recorded.join("exit.txt"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    if run.status.code() != Some(exit) {
        return Err(format!(
            "{name}: exit {:?}, recorded {exit}; stderr: {}",
            run.status.code(),
            String::from_utf8_lossy(&run.stderr)
        ));
    }
    let stdout = String::from_utf8_lossy(&run.stdout);
    let want = std::fs::read_to_string(recorded.join("stdout.txt")).unwrap();
    let kind = if args.iter().any(|a| a == "json") {
        "json"
    } else if args.iter().any(|a| a == "csv") || args.first().is_some_and(|c| c == "frf") {
        "csv"
    } else {
        "text"
    };
    match kind {
        "json" if !want.trim().is_empty() => compare_json(
            &serde_json::from_str(&want).unwrap(),
            &serde_json::from_str(&stdout).map_err(|e| format!("{name}: stdout: {e}"))?,
            &format!("{name}: stdout"),
        )?,
        "csv" if !want.trim().is_empty() => {
            compare_csv(&want, &stdout, &format!("{name}: stdout"))?
        }
        _ => compare_text(&want, &stdout, &format!("{name}: stdout"))?,
    }
    let files = recorded.join("files");
    if files.is_dir() {
        let (want_set, got_set) = if out.is_file() {
            (files_under(&files), BTreeSet::from([PathBuf::from("out")]))
        } else {
            (files_under(&files), files_under(&out))
        };
        if want_set != got_set {
            return Err(format!(
                "{name}: files recorded {want_set:?}, now {got_set:?}"
            ));
        }
        for f in &want_set {
            let got = if out.is_file() {
                out.clone()
            } else {
                out.join(f)
            };
            compare_file(&files.join(f), &got, &format!("{name}: {}", f.display()))?;
        }
    }
    Ok(())
}

#[test]
fn every_golden_case_reproduces_the_recorded_outputs() {
    let cases = cases();
    assert!(cases.len() >= 40, "cases.txt lost its cases");
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(name, args)| run_case(name, args).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} golden cases differ:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn the_comparison_catches_a_change_beyond_the_tolerance() {
    // the guard itself: 1e-12 relative passes, 1e-10 does not; text must match
    assert!(compare_csv("a,b\n1.0,2.0\n", "a,b\n1.0000000000001,2.0\n", "t").is_ok());
    assert!(compare_csv("a,b\n1.0,2.0\n", "a,b\n1.0000000001,2.0\n", "t").is_err());
    assert!(compare_csv("a,b\n1.0,2.0\n", "b,a,c\n2.0,1.0,9\n", "t").is_ok());
    assert!(compare_csv("a\n1.0\n", "b\n1.0\n", "t").is_err());
    assert!(compare_text("mode 1 2.5", "mode 1 2.5000001", "t").is_err());
    assert!(compare_text("mode 1 2.5", "node 1 2.5", "t").is_err());
    let j = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap();
    assert!(compare_json(
        &j(r#"{"x":[1.0,2.0],"wall_s":1}"#),
        &j(r#"{"x":[1.0,2.0],"wall_s":3,"y":0}"#),
        "t"
    )
    .is_ok());
    assert!(compare_json(&j(r#"{"x":[1.0,2.0]}"#), &j(r#"{"x":[1.0,2.1]}"#), "t").is_err());
}
