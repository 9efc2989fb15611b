//! `summary.json`'s `estimated_error` (issue 17 item 4; `flexlink::estimate`): the Richardson
//! estimate against a run at 4 h must be within a factor 3 of the true error, relative to peak
//! and worst of hub angle and tip deflection, taken against an answer computed another way:
//!
//! * eb-fractional `trapezoidal` and `gl`: the step-free `exact` method (static term + residues
//!   + branch cut, stated accuracy 1e-10 of peak, far below the errors measured here);
//! * timoshenko-kv `trapezoidal` at `alpha = 1`: the exact discrete propagator (the matrix
//!   exponential; exact for the bang-bang input, whose breakpoints are on the grid);
//! * the nonlinear rotating-frame model (`implicit-midpoint`): the same run at `h / 8`, whose
//!   own error is `1/64` of the run's (order 2), so the true error is known to 2 %.
//!
//! The factor 3 is the acceptance bound of the issue; it holds in the asymptotic range, where
//! the Richardson estimate is `e_h (1 + O(h))`.

use flexlink::integrate::NoObserver;
use flexlink::run::{run, RunResult};
use flexlink::scenario::{load, Source};

fn scenario_run(file: Option<&str>, sets: &[&str]) -> RunResult {
    let source = match file {
        None => Source::builtin(),
        Some(name) => Source::read(&crate::common::bin::scenario(name)).unwrap(),
    };
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_owned()).collect();
    let scn = load(&source, &sets).unwrap();
    run(&scn, &mut NoObserver).unwrap()
}

/// `max_o max_t |a_o - b_o| / max_t |b_o|` over hub angle and tip deflection (also the truth of
/// `fidelity_estimate.rs`).
pub(crate) fn true_error(a: &RunResult, b: &RunResult) -> f64 {
    assert_eq!(a.tip.rows.len(), b.tip.rows.len());
    ["hub_angle_rad", "tip_deflection_m"]
        .iter()
        .map(|name| {
            let (ja, jb) = (a.tip.position(name).unwrap(), b.tip.position(name).unwrap());
            let peak = b.tip.rows.iter().fold(0.0f64, |m, r| m.max(r[jb].abs()));
            a.tip
                .rows
                .iter()
                .zip(&b.tip.rows)
                .fold(0.0f64, |m, (x, y)| m.max((x[ja] - y[jb]).abs()))
                / peak
        })
        .fold(0.0, f64::max)
}

/// The estimate of `r`, checked within a factor 3 of `truth`, and warned about exactly when it
/// exceeds `flexlink::estimate::WARN_ABOVE`.
fn check(what: &str, r: &RunResult, truth: f64) {
    let estimate = r.estimated_error.unwrap();
    within_factor_3(what, estimate, truth);
    let warned = r.warnings.iter().any(|w| w.contains("estimated error"));
    assert_eq!(
        warned,
        estimate > flexlink::estimate::WARN_ABOVE,
        "{what}: {:?}",
        r.warnings
    );
}

fn within_factor_3(what: &str, estimate: f64, truth: f64) {
    eprintln!(
        "{what}: estimate {estimate:.3e}, true {truth:.3e}, ratio {:.2}",
        estimate / truth
    );
    assert!(
        estimate <= 3.0 * truth && truth <= 3.0 * estimate,
        "{what}: estimate {estimate:.3e} vs true error {truth:.3e}"
    );
}

fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(more).copied().collect()
}

#[test]
fn eb_fractional_trapezoidal_and_gl_against_the_exact_method() {
    for (h, every) in [("1.0e-3", "2"), ("2.5e-4", "8")] {
        let sets = [
            "simulation.duration=0.4".to_owned(),
            format!("simulation.step={h}"),
            format!("output.every={every}"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let exact = scenario_run(None, &with(&sets, &["simulation.method=exact"]));
        assert_eq!(
            exact.estimated_error,
            Some(flexlink::estimate::EXACT_ACCURACY)
        );
        for method in ["trapezoidal", "gl"] {
            let set = format!("simulation.method={method}");
            let r = scenario_run(None, &with(&sets, &[set.as_str()]));
            check(&format!("{method} h = {h}"), &r, true_error(&r, &exact));
        }
    }
}

#[test]
fn timoshenko_kv_trapezoidal_against_the_exact_propagator() {
    let file = Some("timoshenko-kv-arm.toml");
    for (h, every) in [("1.0e-3", "4"), ("2.5e-4", "16")] {
        let sets = [
            "simulation.duration=0.6".to_owned(),
            format!("simulation.step={h}"),
            format!("output.every={every}"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let exact = scenario_run(file, &with(&sets, &["simulation.method=exact"]));
        let r = scenario_run(file, &with(&sets, &["simulation.method=trapezoidal"]));
        let what = format!("timoshenko-kv trapezoidal h = {h}");
        check(&what, &r, true_error(&r, &exact));
    }
}

#[test]
fn nonlinear_against_a_run_at_an_eighth_of_the_step() {
    let file = Some("timoshenko-kv-arm.toml");
    let nl = ["simulation.dynamics=nonlinear", "simulation.duration=0.6"];
    for (h, fine_h) in [("1.0e-3", "1.25e-4"), ("2.5e-4", "3.125e-5")] {
        let (h, fine_h) = (
            format!("simulation.step={h}"),
            format!("simulation.step={fine_h}"),
        );
        let r = scenario_run(file, &with(&nl, &[h.as_str(), "output.every=8"]));
        let fine = scenario_run(file, &with(&nl, &[fine_h.as_str(), "output.every=64"]));
        check(&h, &r, true_error(&r, &fine));
    }
}

/// `summary.json`'s `highest_mode_share` (`flexlink::convergence`) against its definition,
/// `max_t |c_N q_N| / max_t |w(L) - L theta|` with `c_N = Phi_N(L) - L Phi_N'(0)` from the mode
/// solver and `q_N`, the tip deflection from the run's tables (the same kept samples: equal to
/// round-off), and falling as `modes.count` grows (the seed arm, 2 -> 4 -> 8 modes).
#[test]
fn highest_mode_share_is_its_definition_and_falls_with_the_count() {
    let mut shares = Vec::new();
    for count in ["2", "4", "8"] {
        let set = format!("modes.count={count}");
        let r = scenario_run(None, &["simulation.duration=0.5", set.as_str()]);
        let share = r.highest_mode_share.unwrap();
        let modes = flexlink::build::mode_set(&r.scenario).unwrap();
        let last = modes.modes.last().unwrap();
        let l = modes.link.length;
        let c_n = last.shape.eval(l).phi - l * last.root_rotation();
        let n = modes.modes.len() - 1;
        let q_n = r.modal.position(&format!("q{n}")).unwrap();
        let defl = r.tip.position("tip_deflection_m").unwrap();
        let peak = |t: &flexlink::output::Table, j: usize, c: f64| {
            t.rows
                .iter()
                .fold(0.0f64, |m, row| m.max((c * row[j]).abs()))
        };
        let expected = peak(&r.modal, q_n, c_n) / peak(&r.tip, defl, 1.0);
        eprintln!("modes.count = {count}: highest_mode_share {share:.3e}");
        assert!(
            (share - expected).abs() <= 1e-12 * expected,
            "{share} vs {expected}"
        );
        shares.push(share);
    }
    assert!(shares[1] < shares[0] && shares[2] < shares[1], "{shares:?}");
}
