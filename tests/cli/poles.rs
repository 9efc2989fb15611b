//! `modes --poles` and `simulate`'s `poles.csv` of model timoshenko-kv at the fractional joint
//! orders issue 18 lists as failing (0.4, 0.8: the commensurate companion was too badly
//! scaled; 0.7904: not k/m with m <= 100): the characteristic-function finder answers.

use crate::common::bin::{ok, scenario};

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
