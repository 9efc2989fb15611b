//! `modes --poles` and `simulate`'s `poles.csv` of model timoshenko-kv at the fractional joint
//! orders issue 18 lists as failing (0.4, 0.8: the commensurate companion was too badly
//! scaled; 0.7904: not k/m with m <= 100): the characteristic-function finder answers.

use crate::common::bin::{ok, scenario, scenario_with};
use crate::common::scenarios::{non_pd_state_gains, scenario_in};

#[test]
fn timoshenko_modes_poles_answer_at_fractional_orders() {
    let file = scenario("timoshenko-kv-arm.toml");
    for order in ["0.4", "0.8", "0.7904"] {
        let out = ok(&[
            "modes",
            "-q",
            "--poles",
            "--format",
            "csv",
            file.to_str().unwrap(),
            "--set",
            "joint.stiffness=2",
            "--set",
            "joint.damping=0.1",
            "--set",
            &format!("joint.order={order}"),
        ]);
        // header and the rigid pair + 4 flexible poles at least
        assert!(out.lines().count() >= 6, "{order}: {out}");
    }
}

#[test]
fn timoshenko_simulate_computes_the_poles_at_a_non_commensurate_order() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ok(&[
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        scenario("timoshenko-kv-arm.toml").to_str().unwrap(),
        "--set",
        "joint.stiffness=2",
        "--set",
        "joint.damping=0.1",
        "--set",
        "joint.order=0.7904",
        "--set",
        "simulation.duration=0.01",
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["poles_computed"], true, "{summary}");
    let poles = std::fs::read_to_string(out.join("poles.csv")).unwrap();
    assert!(poles.lines().count() >= 6, "{poles}");
}

#[test]
fn timoshenko_modes_poles_with_zeros_next_to_the_cut_exit_0() {
    // the review's failure (issue 18): 20 modes, c = 2, d = 0.5, orders 0.76-0.9 exited 1 with
    // "the argument principle counts 32 poles, the root finder found 30"; the count was wrong
    // (two zeros 1e-9 of |s| from the cut between two samples of the bank,
    // `poles::count_zeros`), the finder right
    let file = scenario("timoshenko-kv-arm.toml");
    for order in ["0.7904", "0.76", "0.85"] {
        let out = ok(&[
            "modes",
            "-q",
            "--poles",
            "--format",
            "csv",
            file.to_str().unwrap(),
            "--set",
            &format!("joint.order={order}"),
            "--set",
            "joint.damping=0.5",
            "--set",
            "joint.stiffness=2",
            "--set",
            "modes.count=20",
        ]);
        // header, the rigid pair and one per flexible mode at least
        assert!(out.lines().count() >= 22, "{order}: {out}");
    }
}

/// The fractional joint `c = 2`, `d = 0.1`, `alpha = 0.7904` (not `k/m` with a small `m`).
const FRACTIONAL: [&str; 6] = [
    "--set",
    "joint.stiffness=2",
    "--set",
    "joint.damping=0.1",
    "--set",
    "joint.order=0.7904",
];

#[test]
fn a_timoshenko_pid_with_tip_and_strain_feedback_has_its_poles_everywhere() {
    // issue 12: the fractional timoshenko-kv loop with kd, ki, tip and strain gains (and a
    // motor's back-EMF) was exit 2 naming control.law; now modes --poles, simulate's
    // poles.csv and summary.json's min_damping_ratio agree (the values are checked in
    // tests/physics/control_poles_timoshenko.rs)
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        "[control]\nlaw = \"pid\"\nkp = 4.0\nki = 1.5\nkd = 0.3\ntip_gain = 20.0\nstrain_gain = 300.0\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n",
        "[control]\nlaw = \"pd\"\nkp = 3.0\nkd = 0.05\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n\n[motor]\nresistance = 2.6\ntorque_constant = 7.68e-3\nback_emf_constant = 7.68e-3\ngear_ratio = 70.0\nefficiency = 0.9\n",
    ];
    for (k, extra) in cases.iter().enumerate() {
        let path = scenario_with(dir.path(), "timoshenko-kv-arm.toml", extra);
        let p = path.to_str().unwrap();
        let mut args = vec!["modes", "-q", "--poles", "--format", "csv", p];
        args.extend(FRACTIONAL);
        let listed = ok(&args);
        let (_, poles) = crate::common::data::parse_csv(&listed);
        // the rigid pair and one per flexible mode (4) at least
        assert!(poles.len() >= 5, "case {k}: {listed}");
        let out = dir.path().join(format!("run{k}"));
        let mut args = vec![
            "simulate",
            "-q",
            "-o",
            out.to_str().unwrap(),
            p,
            "--set",
            "simulation.duration=0.01",
        ];
        args.extend(FRACTIONAL);
        ok(&args);
        assert_eq!(
            crate::common::data::read_csv_numbers(&out.join("poles.csv")),
            poles,
            "case {k}"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["poles_computed"], true, "case {k}: {summary}");
        let min_zeta = poles.iter().map(|r| r[4]).fold(f64::INFINITY, f64::min);
        let reported = summary["metrics"]["min_damping_ratio"]
            .as_f64()
            .or_else(|| summary["min_damping_ratio"].as_f64())
            .unwrap_or_else(|| panic!("{summary}"));
        assert!(
            (reported - min_zeta).abs() <= 1e-12,
            "case {k}: {reported} vs {min_zeta}"
        );
    }
}

#[test]
fn simulate_never_waits_on_loop_poles_beyond_the_budget() {
    // issue 12: a closed loop's pole computation gets simulate's budget as the open loop's
    // does (run::pole_budget; its hook FLEXLINK_POLE_BUDGET = 0 gives up at once): the run
    // still exits 0 with its files and says poles_computed: false, poles.csv with no rows;
    // the same run with the default budget computes them
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(
        dir.path(),
        "timoshenko-kv-arm.toml",
        "[control]\nlaw = \"pid\"\nkp = 4.0\nki = 1.5\nkd = 0.3\n\n[reference]\nkind = \"step\"\namplitude = 0.1\n",
    );
    for (budget, computed) in [(Some("0"), false), (None, true)] {
        let out = dir.path().join(format!("run-{computed}"));
        let mut cmd = crate::common::bin::flexlink();
        cmd.args([
            "simulate",
            "-q",
            "-o",
            out.to_str().unwrap(),
            path.to_str().unwrap(),
            "--set",
            "simulation.duration=0.01",
        ])
        .args(FRACTIONAL);
        if let Some(b) = budget {
            cmd.env(flexlink::run::POLE_BUDGET_VAR, b);
        } else {
            cmd.env_remove(flexlink::run::POLE_BUDGET_VAR);
        }
        let o = cmd
            .timeout(std::time::Duration::from_secs(60))
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["poles_computed"], computed, "{summary}");
        let rows = crate::common::data::read_csv_numbers(&out.join("poles.csv"));
        assert_eq!(rows.is_empty(), !computed, "{rows:?}");
    }
}

/// A loop with a rate gain on an air-damped timoshenko-kv arm with the fractional damper (it
/// was exit 2 naming `beam.air_damping`): `modes --poles` answers (exit 0) with the loop's
/// poles, each verified on `Z_L` inside the finder (tests/physics/control_poles_air.rs checks
/// them against `A - B K C`, `A_r`, an SVD of `Z_L` and the argument principle), and
/// `simulate` writes the same poles to `poles.csv` with `poles_computed: true`.
#[test]
fn loop_poles_with_air_damping_are_given_by_modes_and_simulate() {
    let file = scenario("timoshenko-kv-arm.toml");
    let sets = [
        "beam.air_damping=0.5",
        "joint.order=0.5",
        "joint.damping=0.5",
        "control.law=\"pd\"",
        "control.kp=5",
        "control.kd=0.1",
    ];
    let mut args = vec![
        "modes",
        "-q",
        "--poles",
        "--format",
        "csv",
        file.to_str().unwrap(),
    ];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let listed = ok(&args);
    // header, the rigid pair (moved by kp, kd and the air) and one per flexible mode
    assert!(listed.lines().count() >= 6, "{listed}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut args = vec![
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        file.to_str().unwrap(),
        "--set",
        "simulation.duration=0.01",
    ];
    for s in &sets {
        args.extend(["--set", s]);
    }
    ok(&args);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"poles_computed\": true"), "{summary}");
    let written = crate::common::data::read_csv_numbers(&out.join("poles.csv"));
    let shown = crate::common::data::parse_csv(&listed).1;
    assert_eq!(written.len(), shown.len(), "{written:?} vs {shown:?}");
    for (w, m) in written.iter().zip(&shown) {
        // the same finder on the same model: the same real and imaginary parts
        assert_eq!(w[1..3], m[1..3], "{w:?} vs {m:?}");
    }
}

#[test]
fn a_strain_loop_on_twenty_timoshenko_modes_gives_its_poles() {
    // the reproduction of issue 12's defect (it exited 2: "the pole s = -5327.03+0i is not
    // verified"): a PD with a strain gain of 300 on 20 modes at orders 0.5 and 0.7904 exits 0
    // with a stable loop (tests/physics/control_poles_timoshenko.rs checks its poles)
    for order in ["0.5", "0.7904"] {
        let file = scenario("timoshenko-kv-arm.toml");
        let text = ok(&[
            "modes",
            file.to_str().unwrap(),
            "--poles",
            "--set",
            "modes.count=20",
            "--set",
            &format!("joint.order={order}"),
            "--set",
            "joint.damping=0.5",
            "--set",
            "control.law=pd",
            "--set",
            "control.kp=4",
            "--set",
            "control.kd=0.2",
            "--set",
            "control.strain_gain=300",
        ]);
        assert!(text.lines().next().unwrap().ends_with(": stable"), "{text}");
    }
}

#[test]
fn the_strain_loop_that_was_refused_decays_in_simulate() {
    // the independent answer to "is 49 + 17i (the refused pole at order 0.7904) a real
    // unstable pole?": the loop's poles say stable (max Re s = -7.23 at 20 modes), and the time
    // response of the same loop (bang-bang disturbance for 0.4 s, then free) decays: its tip
    // deflection's peak over [0.85, 0.95) s is below that over [0.45, 0.55) s (measured ratio
    // 0.03, a mean rate of -8.8 /s; a pole at Re s = 49 would grow it by e^20)
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ok(&[
        "simulate",
        "-q",
        "-o",
        out.to_str().unwrap(),
        scenario("timoshenko-kv-arm.toml").to_str().unwrap(),
        "--set",
        "modes.count=20",
        "--set",
        "joint.order=0.7904",
        "--set",
        "joint.damping=0.5",
        "--set",
        "control.law=pd",
        "--set",
        "control.kp=4",
        "--set",
        "control.kd=0.2",
        "--set",
        "control.strain_gain=300",
        "--set",
        "simulation.duration=1.0",
    ]);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"poles_computed\": true"), "{summary}");
    let tip = std::fs::read_to_string(out.join("tip.csv")).unwrap();
    let mut lines = tip.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head.iter().position(|c| *c == "tip_deflection_m").unwrap();
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[col])
        })
        .collect();
    let peak = |from: f64| {
        rows.iter()
            .filter(|(t, _)| *t >= from && *t < from + 0.1)
            .fold(0.0_f64, |a, (_, y)| a.max(y.abs()))
    };
    let (early, late) = (peak(0.45), peak(0.85));
    assert!(early > 0.0 && late < early, "{early:e} -> {late:e}");
}

/// Issue 18's stiff joint (20 modes, `c = 1e6`, `d = 0.5`, `alpha = 0.5`): `modes --poles`
/// exited 1 with the hub pole near `sqrt(c / J_h) = 2.24e4 rad/s` at a backward error of
/// 6.9e-8 (the polish refused a Newton step of 2.2e-6 |s|, above its 1e-6 guard); `simulate`
/// wrote `poles_computed: false`. Now every pole is verified (the command exits 0 only then;
/// the poles themselves against A, A_r and Z(s): tests/physics/poles_stiff.rs) and `simulate`
/// writes the same poles.
#[test]
fn stiff_timoshenko_joint_has_verified_poles() {
    let file = scenario("timoshenko-kv-arm.toml");
    let sets = [
        "modes.count=20",
        "joint.stiffness=1e6",
        "joint.order=0.5",
        "joint.damping=0.5",
    ];
    let mut args = vec!["modes", "-q", "--poles", "--format", "csv"];
    args.push(file.to_str().unwrap());
    for s in &sets {
        args.extend(["--set", s]);
    }
    let out = ok(&args);
    let rows: Vec<&str> = out.lines().skip(1).collect();
    // the rigid-turned-hub pair and one per flexible mode at least
    assert!(rows.len() > 20, "{out}");
    let hub = rows.iter().any(|r| {
        let f: Vec<f64> = r.split(',').filter_map(|v| v.trim().parse().ok()).collect();
        f.len() >= 3 && (f[2] - 2.236e4).abs() < 0.01 * 2.236e4
    });
    assert!(hub, "no pole near sqrt(c / J_h): {out}");
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut args = vec!["simulate", "-q", "-o", run.to_str().unwrap()];
    args.push(file.to_str().unwrap());
    args.extend(["--set", "simulation.duration=0.01"]);
    for s in &sets {
        args.extend(["--set", s]);
    }
    ok(&args);
    let summary = std::fs::read_to_string(run.join("summary.json")).unwrap();
    assert!(summary.contains("\"poles_computed\": true"), "{summary}");
    let poles = std::fs::read_to_string(run.join("poles.csv")).unwrap();
    assert_eq!(poles.lines().count(), out.lines().count(), "{poles}\n{out}");
}

#[test]
fn a_state_feedback_gains_file_on_twenty_timoshenko_modes_at_order_0_31_gives_its_poles() {
    // tests/physics/loop_grid.rs's failure through the binary (`modes --poles` refused a real
    // pole of the Kelvin-Voigt cluster near -1.1e4 at a backward error 1.04e-11..1.46e-11,
    // above the finder's 1e-11, on a main before the bordered near-cut Newton): the grid's
    // state-feedback gains file (the hub PD + kd's K plus gains on every flexible q_i, q_i')
    // on 20 modes, joint.damping 0.5, c = 0 and 7, order 0.31, exits 0 with a stable loop and
    // one row per pole (tests/physics/control_poles_timoshenko.rs checks these poles against
    // Z_L's smallest singular value, the argument principle and continuity in the order)
    let dir = tempfile::tempdir().unwrap();
    let file = "timoshenko-kv-arm.toml";
    for c in ["0", "7"] {
        let stiffness = format!("joint.stiffness={c}");
        let sets = [
            "modes.count=20",
            "joint.order=0.31",
            "joint.damping=0.5",
            &stiffness[..],
        ];
        let pd = scenario_in(
            dir.path(),
            file,
            "[control]\nlaw = \"pd\"\nkp = 4.0\nkd = 0.3\n",
            &sets,
        );
        non_pd_state_gains(&pd, &dir.path().join("K.csv"));
        let path = scenario_with(
            dir.path(),
            file,
            "[control]\nlaw = \"state-feedback\"\ngains = \"K.csv\"\nreference_gain = 4.0\n\n\
             [reference]\nkind = \"step\"\namplitude = 0.1\n",
        );
        let mut args = vec!["modes", path.to_str().unwrap(), "--poles"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let text = ok(&args);
        assert!(
            text.lines().next().unwrap().ends_with(": stable"),
            "c {c}: {text}"
        );
        let rows: Vec<f64> = text
            .lines()
            .skip(2)
            .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
            .collect();
        assert!(
            rows.len() >= 20 && rows.iter().all(|re| *re < 0.0),
            "c {c}: {text}"
        );
    }
}

/// Issue 18's ODE path: a free joint (`c = d = 0`) on the shipped Quanser rig at 20 modes
/// was exit 1 (the Schur iteration on the 42-state `A` did not converge on the free rigid
/// mode's double zero). Its poles are the free-joint eigenvalues: the rigid mode's `s = 0`
/// and, the link being undamped (no Kelvin-Voigt, no air), `+- i omega_i` with the modes'
/// frequencies of `flexlink modes` (a separate computation: the beam's eigenvalue problem,
/// no state space; the pole finder gets the same `omega_i` as the model's `W2`). Tolerance:
/// on the balanced `A` the undamped blocks are normal, `[[0, omega], [-omega, 0]]`, so by
/// Bauer-Fike (`kappa = 1`) an eigenvalue moves by at most the Schur form's backward error
/// `p(n) u ||A||_F`, `||A||_F <= sqrt(2 N) omega_max` (6.5 omega_max at 21 modes):
/// `1e-10 omega_max` allows `p(n)` up to 1.4e5, a hundred times `n^2` at `n = 40` states.
#[test]
fn quanser_free_joint_poles_are_the_modes_frequencies() {
    let file = scenario("quanser-flexgage.toml");
    let path = file.to_str().unwrap();
    let sets = ["--set", "joint.stiffness=0", "--set", "joint.damping=0"];
    let mut args = vec![
        "modes", "-q", "--poles", "--format", "csv", "--count", "20", path,
    ];
    args.extend(sets);
    let poles = ok(&args);
    let mut args = vec!["modes", "-q", "--format", "csv", "--count", "20", path];
    args.extend(sets);
    let modes = ok(&args);
    let parse = |out: &str, col: usize| -> Vec<(f64, f64)> {
        out.lines()
            .skip(1)
            .map(|r| {
                let f: Vec<f64> = r.split(',').map(|v| v.trim().parse().unwrap()).collect();
                (f[col - 1], f[col])
            })
            .collect()
    };
    let p = parse(&poles, 2); // (real, imag)
    let omega: Vec<f64> = parse(&modes, 3).into_iter().map(|(_, w)| w).collect();
    assert_eq!(p.len(), omega.len(), "{poles}\n{modes}");
    let wmax = omega.iter().fold(0.0_f64, |a, &w| a.max(w));
    assert_eq!(p[0], (0.0, 0.0), "the rigid pole at the origin: {poles}");
    for (k, (&(re, im), &w)) in p.iter().zip(&omega).enumerate() {
        let tol = 1e-10 * wmax;
        assert!(
            re.abs() <= tol && (im - w).abs() <= tol,
            "pole {k}: {re} + {im} i vs omega {w} (tol {tol:e})"
        );
    }
}
