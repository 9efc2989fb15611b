//! `flexlink fit` against data of known parameters (issue 13 acceptance): synthetic logs made
//! by flexlink itself ([`flexlink::fit::synthetic`]) from the seed arm's joint `c = 2`,
//! `d = 0.5`, `alpha = 0.5`, fitted from a start 40 % off.
//!
//! - Noise-free, the same model: the residual is zero at the truth, so the fit must reach it to
//!   the accuracy of the optimiser (relative `1e-6` asked; the Jacobian's `sqrt(eps)` relative
//!   error only slows Gauss-Newton, it does not move its fixed point `J^T r = 0` at `r = 0`).
//! - 1 % Gaussian noise: the truth inside the reported 3-sigma interval of every key. For a
//!   linearised Gaussian estimate one key misses with probability 0.27 %, so a seed that
//!   misses is a failure of the reported errors, not bad luck (three seeds here; forty in the
//!   `#[ignore]`d `fit_coverage_forty_seeds`, README "Fitting").
//! - Data from a finer model (5 modes, a quarter of the step) fitted with the coarse one: no
//!   warning, and the weighted residual at most that of the model error (the RMS difference
//!   of the two models at the truth, a candidate the fit can only improve on).
//! - A frequency response (magnitude and phase, and real and imaginary parts), noise-free:
//!   the truth to `1e-6`.

use crate::common::fit::{joint_fit, quick_sets, seed_scenario, write_log, START, TRUTH};
use flexlink::fit::synthetic::{frequency_log, time_log};
use flexlink::fit::FitOutcome;
use flexlink::output::records::log_space;

const COLUMNS: [&str; 2] = ["hub_angle_rad", "tip_deflection_m"];

fn relative_errors(o: &FitOutcome) -> Vec<f64> {
    o.parameters
        .iter()
        .zip(TRUTH)
        .map(|(p, t)| (p.estimate / t - 1.0).abs())
        .collect()
}

fn noisy_fit(seed: u64) -> FitOutcome {
    let dir = tempfile::tempdir().unwrap();
    let log = time_log(&seed_scenario(&quick_sets(&[])), &COLUMNS, 0.01, seed).unwrap();
    let data = write_log(dir.path(), "log.csv", &log);
    joint_fit(quick_sets(&START), &data)
}

/// Whether every key's truth lies within 3 reported standard errors.
fn covered(o: &FitOutcome) -> bool {
    o.parameters
        .iter()
        .zip(TRUTH)
        .all(|(p, t)| (p.estimate - t).abs() <= 3.0 * p.std_error)
}

#[test]
fn noise_free_data_give_the_truth_to_1e_6() {
    let dir = tempfile::tempdir().unwrap();
    let log = time_log(&seed_scenario(&quick_sets(&[])), &COLUMNS, 0.0, 0).unwrap();
    let data = write_log(dir.path(), "log.csv", &log);
    let o = joint_fit(quick_sets(&START), &data);
    assert!(o.converged, "{:?} {:?}", o.reason, o.warnings);
    let err = relative_errors(&o);
    assert!(err.iter().all(|e| *e < 1e-6), "{err:?}");
    for p in &o.parameters {
        assert_eq!(p.lower, 0.0, "{}: the valid range starts at 0", p.key);
    }
    assert_eq!(o.parameters[2].upper, 1.0, "alpha <= 1");
    assert!(o.starts.len() > 1, "joint.order free: several starts");
}

#[test]
fn with_one_percent_noise_the_truth_is_inside_three_sigma() {
    for seed in 1..=3 {
        let o = noisy_fit(seed);
        assert!(o.converged, "seed {seed}: {:?}", o.reason);
        assert!(covered(&o), "seed {seed}: {:?}", o.parameters);
        // the noise level is estimated from the residual: 1 % of each column's RMS
        for c in &o.columns {
            assert!(!c.sigma_given);
            assert!(c.sigma > 0.0 && c.rms_residual > 0.0, "{c:?}");
        }
    }
}

/// Forty seeds in release mode (README "Fitting"): the truth inside 3 sigma for at least 95 %.
#[test]
#[ignore = "forty fits: run with cargo test --release --test physics fit_coverage -- --ignored"]
fn fit_coverage_forty_seeds() {
    let hits = (100..140).filter(|&s| covered(&noisy_fit(s))).count();
    eprintln!("truth inside 3 sigma in {hits} of 40 seeds");
    assert!(hits >= 38, "{hits} of 40");
}

#[test]
fn data_of_a_finer_model_are_fitted_to_the_model_error() {
    let dir = tempfile::tempdir().unwrap();
    // the finer model: 5 flexible modes, a quarter of the step, sampled at the same 1 ms
    let fine = seed_scenario(&quick_sets(&[
        "modes.count=5",
        "simulation.step=2.5e-4",
        "output.every=4",
    ]));
    let log = time_log(&fine, &COLUMNS, 0.0, 0).unwrap();
    let data = write_log(dir.path(), "fine.csv", &log);
    let coarse = time_log(&seed_scenario(&quick_sets(&[])), &COLUMNS, 0.0, 0).unwrap();
    let o = joint_fit(quick_sets(&START), &data);
    assert!(o.converged, "{:?}", o.reason);
    assert!(o.warnings.is_empty(), "{:?}", o.warnings);
    // the weighted cost at the estimate is at most the one at the truth (the coarse model at
    // the truth is a candidate), column by column within a factor 2 of its model error
    let (mut at_fit, mut at_truth) = (0.0, 0.0);
    for (j, c) in o.columns.iter().enumerate() {
        let model_error = (log
            .rows
            .iter()
            .zip(&coarse.rows)
            .map(|(a, b)| (a[j + 1] - b[j + 1]).powi(2))
            .sum::<f64>()
            / log.rows.len() as f64)
            .sqrt();
        assert!(model_error > 0.0);
        at_fit += (c.rms_residual / c.sigma).powi(2);
        at_truth += (model_error / c.sigma).powi(2);
        assert!(
            c.rms_residual <= 2.0 * model_error,
            "{}: residual {} against the model error {model_error}",
            c.name,
            c.rms_residual
        );
    }
    assert!(at_fit <= at_truth * (1.0 + 1e-9), "{at_fit} > {at_truth}");
}

#[test]
fn a_frequency_response_gives_the_truth_to_1e_6() {
    let dir = tempfile::tempdir().unwrap();
    let truth = seed_scenario(&[]);
    let freqs = log_space(0.05, 50.0, 200);
    for cartesian in [false, true] {
        let log = frequency_log(&truth, &freqs, cartesian, 0.0, 0).unwrap();
        let data = write_log(dir.path(), "frf.csv", &log);
        let o = joint_fit(START.iter().map(|s| (*s).to_owned()).collect(), &data);
        assert!(
            o.converged,
            "{:?} {} {:?} {:?} {:?}",
            o.reason, o.cost, o.parameters, o.columns, o.iterations
        );
        let err = relative_errors(&o);
        assert!(
            err.iter().all(|e| *e < 1e-6),
            "cartesian {cartesian}: {err:?}"
        );
    }
}

/// Data that never excite the joint (no input: the arm stays at rest) determine neither `c`
/// nor `d`: the fit says so instead of reporting an estimate with a small error.
#[test]
fn data_that_never_excite_the_joint_are_reported_unidentifiable() {
    let dir = tempfile::tempdir().unwrap();
    let rest = seed_scenario(&quick_sets(&["input.amplitude=0.0"]));
    let log = time_log(&rest, &COLUMNS, 0.0, 0).unwrap();
    let data = write_log(dir.path(), "rest.csv", &log);
    let o = joint_fit(quick_sets(&["input.amplitude=0.0"]), &data);
    assert!(
        o.warnings.iter().any(|w| w.contains("near singular")),
        "{:?}",
        o.warnings
    );
    for p in &o.parameters {
        assert!(p.std_error.is_infinite(), "{p:?}");
        assert!(
            o.warnings
                .iter()
                .any(|w| w.starts_with(&p.key) && w.contains("not identifiable")),
            "{}: {:?}",
            p.key,
            o.warnings
        );
    }
}

/// Irregular sampling: rows at every 7th or 11th step of a 0.1 ms run, fitted with a 0.2 ms
/// step, so that half the times fall between steps and are interpolated. The fit converges
/// and its weighted residual is at most that of the truth (the coarse model at the truth,
/// interpolated the same way: model error plus interpolation error), a candidate it can only
/// improve on.
#[test]
fn irregularly_sampled_data_are_interpolated_and_fitted() {
    use flexlink::fit::problem::interpolate;
    let dir = tempfile::tempdir().unwrap();
    let fine = time_log(
        &seed_scenario(&quick_sets(&["simulation.step=1e-4"])),
        &COLUMNS,
        0.0,
        0,
    )
    .unwrap();
    let mut log = fine.clone();
    log.rows = fine
        .rows
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 7 == 0 || k % 11 == 0)
        .map(|(_, r)| r.clone())
        .collect();
    let data = write_log(dir.path(), "irregular.csv", &log);
    let coarse_sets = ["simulation.step=2e-4"];
    let o = joint_fit(
        quick_sets(&[START[0], START[1], START[2], coarse_sets[0]]),
        &data,
    );
    assert!(o.converged, "{:?}", o.reason);
    let coarse = time_log(&seed_scenario(&quick_sets(&coarse_sets)), &COLUMNS, 0.0, 0).unwrap();
    let ct: Vec<f64> = coarse.rows.iter().map(|r| r[0]).collect();
    let (mut at_fit, mut at_truth) = (0.0, 0.0);
    for (j, c) in o.columns.iter().enumerate() {
        let y: Vec<f64> = coarse.rows.iter().map(|r| r[j + 1]).collect();
        let e2 = log
            .rows
            .iter()
            .map(|r| (interpolate(&ct, &y, r[0], 2e-4) - r[j + 1]).powi(2))
            .sum::<f64>()
            / log.rows.len() as f64;
        at_fit += (c.rms_residual / c.sigma).powi(2);
        at_truth += e2 / c.sigma.powi(2);
    }
    assert!(at_fit <= at_truth * (1.0 + 1e-9), "{at_fit} > {at_truth}");
}
