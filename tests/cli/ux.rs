//! Issue 16 leftovers: man pages, completions that offer scenario keys, and the interrupt
//! message on a clean line under a pseudo-terminal.

use std::time::Duration;

use crate::common::bin::{ok, run, scenarios};
use crate::common::files::signal;
use crate::common::pty::{screen, spawn_on_pty};

/// The commands `flexlink --help` lists (its `Commands:` section, less `help`).
fn commands() -> Vec<String> {
    let help = ok(&["--help"]);
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        // a wrapped description is indented further than the command names
        .filter(|l| !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_owned)
        .collect()
}

/// `flexlink man DIR` writes `flexlink.1` and one page per command that `--help` lists, each
/// a man page (`.TH` header naming it) giving the command's options as `--help` does.
#[test]
fn man_writes_a_page_for_flexlink_and_each_command() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("man1");
    ok(&["man", out.to_str().unwrap(), "--quiet"]);
    let mut expected: Vec<String> = commands()
        .iter()
        .map(|c| format!("flexlink-{c}.1"))
        .collect();
    assert!(expected.len() >= 10, "{expected:?}");
    expected.push("flexlink.1".to_owned());
    expected.sort();
    let mut found: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    assert_eq!(found, expected);
    let top = std::fs::read_to_string(out.join("flexlink.1")).unwrap();
    assert!(
        top.starts_with(".ie") || top.contains(".TH flexlink"),
        "{top}"
    );
    assert!(top.contains("simulate"), "{top}");
    let sweep = std::fs::read_to_string(out.join("flexlink-sweep.1")).unwrap();
    assert!(sweep.contains(".TH flexlink-sweep"), "{sweep}");
    // every long option of `sweep --help` is in its page (roff escapes `-` as `\-`)
    let help = ok(&["sweep", "--help"]);
    for opt in help
        .split_whitespace()
        .filter(|w| w.starts_with("--") && w.len() > 2)
    {
        let opt = opt.trim_end_matches(',');
        assert!(
            sweep.contains(&opt.replace('-', "\\-")),
            "{opt} not in the sweep page"
        );
    }
}

/// The bash completions offer the scenario keys for `--set` / `--vary` (as `KEY=`) and
/// `--free` (as `KEY`), and every key offered is one the scenario reader knows: a `--set` of
/// it is never an "unknown key" (a wrong value at worst).
#[test]
fn bash_completions_offer_scenario_keys() {
    let script = ok(&["completions", "bash"]);
    assert!(script.contains("joint.stiffness="), "no joint.stiffness=");
    assert!(
        script.contains("beam.section.width="),
        "no beam.section.width="
    );
    // the words offered after `--set`: the `compgen -W "..."` list holding `joint.stiffness=`
    let list = script
        .split("compgen -W \"")
        .map(|s| s.split('"').next().unwrap())
        .find(|w| w.split_whitespace().any(|k| k == "joint.stiffness="))
        .unwrap();
    let keys: Vec<&str> = list
        .split_whitespace()
        .map(|k| k.trim_end_matches('='))
        .collect();
    assert!(keys.len() >= 60, "{keys:?}");
    assert!(
        script.split("compgen -W \"").any(|s| s
            .split('"')
            .next()
            .unwrap()
            .split_whitespace()
            .any(|k| k == "joint.stiffness")),
        "--free offers no bare keys"
    );
    // bash itself completes `flexlink simulate --set joint.sti` to the key
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("flexlink.bash");
    std::fs::write(&file, &script).unwrap();
    let probe = format!(
        "source '{}'; COMP_WORDS=(flexlink simulate --set joint.sti); COMP_CWORD=3; \
         COMP_LINE='flexlink simulate --set joint.sti'; COMP_POINT=${{#COMP_LINE}}; \
         _flexlink flexlink joint.sti --set; echo \"${{COMPREPLY[@]}}\"",
        file.display()
    );
    let out = std::process::Command::new("bash")
        .args(["--norc", "--noprofile", "-c", &probe])
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "joint.stiffness=",
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seed = scenarios().join("seed-eb-fractional.toml");
    for key in keys {
        let (_, _, err) = run(&[
            "check",
            seed.to_str().unwrap(),
            "--set",
            &format!("{key}=not-a-value"),
        ]);
        assert!(!err.contains("unknown key"), "{key}: {err}");
    }
}

/// `args` under a pseudo-terminal, interrupted (SIGINT, as Ctrl-C) once its bar shows: exit 1,
/// and the screen holds the message on a line of its own and no bar (the bar is cleared
/// before the message).
fn interrupted_on_a_terminal(args: &[&str]) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_flexlink"));
    cmd.args(args);
    let p = spawn_on_pty(cmd);
    assert!(
        p.wait_for("elapsed", Duration::from_secs(60)),
        "no bar: {:?}",
        p.text()
    );
    signal(p.child.id(), "-INT");
    let (code, text) = p.finish();
    assert_eq!(code, Some(1), "{text:?}");
    let shown = screen(&text);
    let line = shown
        .iter()
        .find(|l| l.contains("interrupted"))
        .unwrap_or_else(|| panic!("{shown:?} from {text:?}"));
    assert!(
        line.starts_with("error: interrupted"),
        "{shown:?} from {text:?}"
    );
    assert!(
        shown.iter().all(|l| !l.contains("elapsed")),
        "a bar is left on the screen: {shown:?} from {text:?}"
    );
}

/// Ctrl-C during a sweep (its bar shows from the start) and during a simulation (its bar
/// shows after half a second; 1e6 steps with the O(N^2) direct history last minutes, so the
/// run cannot end before its bar shows however fast the machine).
#[test]
fn interrupt_message_is_not_printed_on_the_bar() {
    let dir = tempfile::tempdir().unwrap();
    let seed = scenarios().join("seed-eb-fractional.toml");
    let seed = seed.to_str().unwrap();
    let sweep = dir.path().join("sw");
    interrupted_on_a_terminal(&[
        "sweep",
        seed,
        "--vary",
        "joint.stiffness=1:2000:1",
        "--set",
        "simulation.duration=0.2",
        "--set",
        "simulation.step=1e-3",
        "--no-series",
        "-j",
        "1",
        "-o",
        sweep.to_str().unwrap(),
    ]);
    let sim = dir.path().join("sim");
    interrupted_on_a_terminal(&[
        "simulate",
        seed,
        "--set",
        "simulation.duration=10",
        "--set",
        "simulation.step=1e-5",
        "--set",
        "simulation.history=direct",
        "-o",
        sim.to_str().unwrap(),
    ]);
}
