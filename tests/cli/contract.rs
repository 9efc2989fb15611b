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

/// The long options of `flexlink CMD --help` (`-o, --output <DIR>` gives `output`), and its
/// short-to-long map, without the global ones (`--help`, `--version`, `--quiet`).
fn help_options(cmd: &str) -> (std::collections::BTreeSet<String>, Vec<(String, String)>) {
    let (code, out, err) = run(&[cmd, "--help"]);
    assert_eq!(code, Some(0), "{cmd}: {err}");
    let mut long = std::collections::BTreeSet::new();
    let mut short = Vec::new();
    for line in out.lines() {
        let l = line.trim_start();
        let (s, rest) = match l.strip_prefix('-') {
            Some(r) if !r.starts_with('-') && r.len() > 3 && &r[1..3] == ", " => {
                (Some(r[..1].to_owned()), &r[3..])
            }
            _ => (None, l),
        };
        let Some(name) = rest.strip_prefix("--") else {
            continue;
        };
        let name: String = name
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        if ["help", "version", "quiet"].contains(&name.as_str()) {
            continue;
        }
        if let Some(s) = s {
            short.push((s, name.clone()));
        }
        long.insert(name);
    }
    (long, short)
}

/// README "Commands": the synopsis lines of each command (`flexlink CMD ...` and the indented
/// lines after it) name exactly the options of `flexlink CMD --help`, and the same commands.
#[test]
fn readme_commands_section_matches_help() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let section = readme
        .split("\n## Commands\n")
        .nth(1)
        .expect("README has a Commands section");
    let block = section
        .split("```\n")
        .nth(1)
        .expect("a code block of synopses");
    let mut synopses: Vec<(String, String)> = Vec::new();
    for line in block.lines() {
        if let Some(rest) = line.strip_prefix("flexlink ") {
            let cmd: String = rest.split_whitespace().next().unwrap().to_owned();
            synopses.push((cmd, rest.split('#').next().unwrap().to_owned()));
        } else if let Some(last) = synopses.last_mut() {
            last.1.push(' ');
            last.1.push_str(line.split('#').next().unwrap());
        }
    }
    let (_, top, _) = run(&["--help"]);
    let commands: Vec<String> = top
        .split("Commands:")
        .nth(1)
        .unwrap()
        .split("Options:")
        .next()
        .unwrap()
        .lines()
        // a command at two spaces, wrapped descriptions further in
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .filter(|c| c != "help")
        .collect();
    let named: Vec<String> = synopses.iter().map(|s| s.0.clone()).collect();
    assert_eq!(named, commands, "README synopses vs flexlink --help");
    for (cmd, text) in &synopses {
        let (want, short) = help_options(cmd);
        let mut got = std::collections::BTreeSet::new();
        for word in text.split(|c: char| c.is_whitespace() || "[]|.".contains(c)) {
            if let Some(name) = word.strip_prefix("--") {
                let name = name.split('=').next().unwrap();
                if name != "quiet" {
                    got.insert(name.to_owned());
                }
            } else if let Some(s) = word.strip_prefix('-').filter(|s| s.len() == 1) {
                let long = short.iter().find(|(k, _)| k == s);
                let long = long.unwrap_or_else(|| panic!("{cmd}: README -{s} is not in --help"));
                got.insert(long.1.clone());
            }
        }
        assert_eq!(
            got, want,
            "README synopsis of `flexlink {cmd}` vs its --help"
        );
    }
}

/// `check -` reads the scenario from standard input; an error there names `<stdin>`.
#[test]
fn check_reads_stdin() {
    let template = run(&["init"]).1;
    let out = crate::common::bin::flexlink()
        .args(["check", "-"])
        .write_stdin(template)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("model = \"eb-fractional\""));
    let out = crate::common::bin::flexlink()
        .args(["check", "-"])
        .write_stdin("version = 1\nmodel = \"eb-fractional\"\n[joint]\nstifness = 1\n")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("<stdin>:4") && err.contains("stiffness"),
        "{err}"
    );
}

/// Every command that writes a file says `wrote PATH` on stderr, and `--quiet` silences it.
#[test]
fn every_written_file_is_announced() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_owned();
    let cases: Vec<(Vec<String>, Vec<String>)> = vec![
        (
            vec![
                "modes".into(),
                "-o".into(),
                p("m.csv"),
                "--shapes".into(),
                p("s.csv"),
            ],
            vec![p("m.csv"), p("s.csv")],
        ),
        (
            vec![
                "frf".into(),
                "--points".into(),
                "20".into(),
                "-o".into(),
                p("f.csv"),
                "--plot".into(),
            ],
            vec![p("f.csv"), p("f.svg")],
        ),
        (
            vec!["statespace".into(), "-o".into(), p("ss.json")],
            vec![p("ss.json")],
        ),
        (vec!["init".into(), p("t.toml")], vec![p("t.toml")]),
    ];
    for (args, files) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = run(&a);
        assert_eq!(code, Some(0), "{a:?}: {err}");
        for f in &files {
            assert!(err.contains(&format!("wrote {f}")), "{a:?}: {err}");
            std::fs::remove_file(f).unwrap();
        }
        let mut q = a.clone();
        q.push("--quiet");
        let (code, _, err) = run(&q);
        assert_eq!(code, Some(0), "{q:?}: {err}");
        assert!(!err.contains("wrote"), "{q:?}: {err}");
        for f in &files {
            std::fs::remove_file(f).unwrap();
        }
    }
}

/// The sweep's progress bar, under a pseudo-terminal (stderr a tty, from `openpty`): labelled
/// `sweep`, counting runs, with the elapsed time, and cleared before the closing line.
#[test]
fn progress_bar_is_labelled_under_a_pseudo_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let seed = scenarios().join("seed-eb-fractional.toml");
    let out = dir.path().join("sw");
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_flexlink"));
    cmd.args([
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.stiffness=1:3:1",
        "--set",
        "simulation.duration=0.2",
        "--set",
        "simulation.step=1e-3",
        "--no-series",
        "-j",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    let (code, text) = crate::common::pty::spawn_on_pty(cmd).finish();
    assert_eq!(code, Some(0), "{text:?}");
    assert!(text.contains("sweep ["), "{text:?}");
    assert!(
        text.contains("/3 runs") && text.contains("elapsed"),
        "{text:?}"
    );
    // the closing line is not on the bar's line: the bar is cleared first
    let last = text.trim_end().rsplit(['\r', '\n']).next().unwrap();
    assert!(last.contains("3 runs (0 failed); wrote"), "{text:?}");
}

/// A varied value no combination accepts is named by its `--vary`, not as a `--set`; `modes
/// --spin` on a pinned hub says that its mode 0 is not the rigid mode.
#[test]
fn sweep_errors_name_the_vary_and_spin_modes_say_how_they_are_numbered() {
    let dir = tempfile::tempdir().unwrap();
    let seed = scenarios().join("seed-eb-fractional.toml");
    let o = dir.path().join("sw");
    let (code, _, err) = run(&[
        "sweep",
        seed.to_str().unwrap(),
        "--vary",
        "joint.order=-1,-2",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--vary joint.order=-1") && !err.contains("--set"),
        "{err}"
    );
    let (code, out, err) = run(&["modes", "--spin", "10"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("clamped-free"), "{out}");
    assert!(err.contains("mode 0 is the first flexible mode"), "{err}");
}

/// Table inputs: `;` or tab separators, other header names through `input.columns` (extra
/// columns ignored), and a bad cell named by its line of the file.
#[test]
fn table_inputs_take_other_separators_and_column_names() {
    let dir = tempfile::tempdir().unwrap();
    let seed = std::fs::read_to_string(scenarios().join("seed-eb-fractional.toml")).unwrap();
    let input = "[input]\nkind = \"step\"\namplitude = 0.1\nstart = 0.0\n";
    assert!(seed.contains(input));
    let write = |name: &str, table: &str, columns: &str| {
        std::fs::write(dir.path().join(format!("{name}.csv")), table).unwrap();
        let scn = seed.replace(
            input,
            &format!("[input]\nkind = \"table\"\nfile = \"{name}.csv\"\n{columns}"),
        );
        let p = dir.path().join(format!("{name}.toml"));
        std::fs::write(&p, scn).unwrap();
        p.to_str().unwrap().to_owned()
    };
    let semi = write("semi", "time_s;value\n0;0\n0.5;0.1\n", "");
    let (code, out, err) = run(&["check", &semi]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("file = \"semi.csv\""), "{out}");
    let tab = write(
        "tab",
        "t\tnote\ttau\n0\t1\t0\n0.5\t2\t0.1\n",
        "columns = [\"t\", \"tau\"]\n",
    );
    let (code, out, err) = run(&["check", &tab]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("columns = [\"t\", \"tau\"]"), "{out}");
    let bad = write(
        "bad",
        "t,tau\n0,0\n0.5,0.1\n0.7,oops\n",
        "columns = [\"t\", \"tau\"]\n",
    );
    let (code, _, err) = run(&["check", &bad]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("line 4") && err.contains("oops"), "{err}");
    let unnamed = write("unnamed", "t,tau\n0,0\n", "");
    let (code, _, err) = run(&["check", &unnamed]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("time_s,value") && err.contains("input.columns"),
        "{err}"
    );
}
