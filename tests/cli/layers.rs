//! The layering of issue 11, checked on the source: the physics and the steppers never see the
//! scenario schema, `modes` knows nothing of `fem`, `scenario` imports nothing above the types
//! it fills, and only the builder asks which model a scenario names (README "Architecture").

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out
}

/// Every `(file, line)` of code (comments and doc links aside) under `src/<dirs>` (a directory
/// and its `.rs` twin) containing one of `needles`.
fn offenders(dirs: &[&str], needles: &[&str]) -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    for d in dirs {
        let dir = src.join(d);
        if dir.is_dir() {
            files.extend(rust_files(&dir));
        }
        let twin = src.join(format!("{d}.rs"));
        if twin.is_file() {
            files.push(twin);
        }
    }
    let mut hits = vec![];
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = !line.trim_start().starts_with("//");
            if code && needles.iter().any(|n| line.contains(n)) {
                hits.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    hits
}

#[test]
fn physics_and_steppers_never_see_the_scenario() {
    let hits = offenders(
        &[
            "model",
            "integrate",
            "modes",
            "fem",
            "fractional",
            "poles",
            "joint",
            "input",
        ],
        &[
            "crate::scenario",
            "crate::build",
            "crate::run",
            "crate::output",
            "crate::arm",
        ],
    );
    assert!(hits.is_empty(), "{hits:#?}");
}

#[test]
fn modes_knows_nothing_of_fem() {
    let hits = offenders(&["modes"], &["crate::fem"]);
    assert!(hits.is_empty(), "{hits:#?}");
}

#[test]
fn scenario_imports_nothing_above_the_types_it_fills() {
    let hits = offenders(
        &["scenario"],
        &[
            "crate::integrate",
            "crate::model",
            "crate::run",
            "crate::arm",
            "crate::build",
            "crate::output",
            "crate::sweep",
        ],
    );
    assert!(hits.is_empty(), "{hits:#?}");
}

#[test]
fn only_the_builder_asks_which_model_a_scenario_names() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let hits: Vec<String> = rust_files(&src)
        .into_iter()
        .filter(|f| !f.ends_with("build.rs") && !f.starts_with(src.join("scenario")))
        .flat_map(|f| {
            let text = std::fs::read_to_string(&f).unwrap();
            text.lines()
                .enumerate()
                .filter(|(_, l)| !l.trim_start().starts_with("//"))
                .filter(|(_, l)| l.contains(".model ==") || l.contains("Dynamics::Nonlinear =>"))
                .map(|(i, l)| format!("{}:{}: {}", f.display(), i + 1, l.trim()))
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(hits.is_empty(), "{hits:#?}");
}
