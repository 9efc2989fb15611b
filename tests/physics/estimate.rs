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

/// `max_o max_t |a_o - b_o| / max_t |b_o|` over hub angle and tip deflection.
fn true_error(a: &RunResult, b: &RunResult) -> f64 {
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

const SEED: [&str; 3] = [
    "simulation.duration=0.4",
    "simulation.step=1.0e-3",
    "output.every=2",
];

fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(more).copied().collect()
}

#[test]
fn eb_fractional_trapezoidal_and_gl_against_the_exact_method() {
    let exact = scenario_run(None, &with(&SEED, &["simulation.method=exact"]));
    assert_eq!(
        exact.estimated_error,
        Some(flexlink::estimate::EXACT_ACCURACY)
    );
    for method in ["trapezoidal", "gl"] {
        let set = format!("simulation.method={method}");
        let r = scenario_run(None, &with(&SEED, &[set.as_str()]));
        within_factor_3(method, r.estimated_error.unwrap(), true_error(&r, &exact));
    }
}
