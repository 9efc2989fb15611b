//! Riemann-Liouville from `theta(0) != 0` at order 2 (issue 17 item 6) where the exact response
//! of `tests/physics/exact_method.rs` (`c > 0`) does not reach: the free joint spring `c = 0`.
//!
//! **The independent answer.** Unforced, from `q(0) = theta_0 e_0` (a rigid rotation, `b_0 = 1`),
//! `q'(0) = 0`: the RL transform of a bounded `theta` has no initial term, so the modal
//! equations give `Theta(s) = theta_0 / s + G T`, `T = -(c + d s^alpha) Theta`, hence
//! `Theta = theta_0 / (s phi(s))`, `phi = 1 + K G` -- also for `c = 0`, where `1/phi ~ s^(2 -
//! alpha) / (d beta_0) -> 0` at `s -> 0` (the damper's memory of `theta = 0` before `t = 0`
//! pulls the arm back: `theta -> 0`). It is inverted here by the Fourier series on the Bromwich
//! line (`common::oracle::pde::fourier_inverse`, Durbin/Crump: no poles, no branch cut, no
//! residues), of `1/(s phi) = 1/s - K G / (s phi)`; the second term decays like
//! `d beta s^(alpha - 3)`, so the series' truncation falls like `K^(alpha - 3)` and is measured
//! below (terms `K` against `K/2`), as is the oracle against the residue oracle at `c > 0`.
//!
//! **The claim.** The trapezoidal stepper (Caputo run + the exact response to the RL term,
//! whose rigid mode has the constant `1 / (d b_0)`: `flexlink::exact`) converges at order 2:
//! observed orders in [1.75, 2.6] (the bounds of tests/physics/steppers_vs_oracle.rs), where
//! stepping the singular term gives `2 - alpha` (1.7 .. 1.1).

use crate::common::arms::{joint, seed_arm};
use crate::common::oracle::{self, pde::fourier_inverse};
use crate::common::orders::observed_orders;
use flexlink::fractional::{gamma, HistoryMode};
use flexlink::integrate::{simulate, InitialState, Method, NoObserver, StepOptions};
use flexlink::model::eb_fractional::{Derivative, EbFractionalModel};
use flexlink::model::input::Input;
use num_complex::Complex64;

const DURATION: f64 = 0.4;
const THETA0: f64 = 0.1;
/// The shift `a` of the subtracted asymptote ([`bromwich`]), 1/s.
const DECAY: f64 = 25.0;
/// The motor torque of the order test: smooth at `t = 0` (`sin` starts at 0), N m.
const SINE: Input = Input::Sine {
    amplitude: 0.05,
    start: 0.0,
    frequency: 3.0,
};

/// `theta(t) = L^-1[theta_0 / (s phi) + G U / phi]` (`U` the transform of `input`: none or
/// [`SINE`]) at `times` by the Bromwich Fourier series with `terms` terms. Of `theta_0 / (s
/// phi) = theta_0 (1/s - K G / (s phi))` the series gets `K G / (s phi)` less its leading term
/// `d beta s^(alpha - 3)` (`beta = sum b_i^2 / J`, `phi -> 1`, `G ~ beta / s^2`), taken as
/// `d beta (s + a)^(alpha - 3)` and added back as `d beta t^(2 - alpha) e^(-a t) / Gamma(3 -
/// alpha)` (the shift `a` keeps it bounded, so it does not alias: the series' aliasing is
/// `e^-25` times the function a period later); the remainder decays like `s^(alpha - 4)` and
/// `s^(2 alpha - 5)` at worst, `G U / phi` like `s^-4`.
fn bromwich(model: &EbFractionalModel, input: &Input, times: &[f64], terms: usize) -> Vec<f64> {
    let beta: f64 = model.root_slope.iter().map(|b| b * b).sum::<f64>() / model.modal_mass;
    let (d, alpha) = (model.joint.damping, model.joint.order);
    let w = match input {
        Input::None => None,
        Input::Sine {
            amplitude,
            frequency,
            start,
        } if *start == 0.0 => Some((*amplitude, 2.0 * std::f64::consts::PI * frequency)),
        _ => panic!("bromwich: no input or a sine from t = 0"),
    };
    let f = |s: Complex64| {
        let (g, _) = model.open_loop(s);
        let kg = model.joint.impedance(s) * g;
        let phi = 1.0 + kg;
        let forced = w.map_or(Complex64::new(0.0, 0.0), |(a, w)| {
            g * a * w / ((s * s + w * w) * phi)
        });
        [THETA0 * (kg / (s * phi) - d * beta * (s + DECAY).powf(alpha - 3.0)) - forced]
    };
    let asymptote =
        |t: f64| d * beta * t.powf(2.0 - alpha) * (-DECAY * t).exp() / gamma(3.0 - alpha);
    fourier_inverse(f, times, DURATION, terms)
        .into_iter()
        .zip(times)
        .map(|(v, &t)| {
            if t > 0.0 {
                THETA0 * (1.0 - asymptote(t)) - v[0]
            } else {
                THETA0
            }
        })
        .collect()
}

fn rl_arm(c: f64, alpha: f64) -> EbFractionalModel {
    let mut model = seed_arm([0.0, 0.01, 0.01, 0.01], joint(c, 0.5, alpha));
    model.derivative = Derivative::RiemannLiouville;
    model
}

/// Max over the kept samples (every 0.02 s) of `|theta - oracle|`, relative to `theta_0`, of
/// the trapezoidal run at step `h` from `theta(0) = theta_0` under `input`.
fn error_at(model: &EbFractionalModel, input: &Input, h: f64, oracle: &[f64]) -> f64 {
    let opts = StepOptions {
        step: h,
        duration: DURATION,
        method: Method::Trapezoidal,
        history: HistoryMode::Fast,
        every: (0.02 / h).round() as usize,
    };
    let init = InitialState {
        q: vec![THETA0, 0.0, 0.0, 0.0],
        dq: vec![0.0; 4],
    };
    let traj = simulate(model, input, &init, &opts, &mut NoObserver).unwrap();
    assert_eq!(traj.time.len(), oracle.len());
    traj.q
        .iter()
        .zip(oracle)
        .map(|(q, e)| (model.hub_angle(q) - e).abs())
        .fold(0.0, f64::max)
        / THETA0
}

fn sample_times() -> Vec<f64> {
    (0..=20).map(|k| k as f64 * 0.02).collect()
}

/// The Bromwich oracle against the residue oracle (`common::oracle::StepOracle`, `theta_0`
/// times the torque's step response) at `c = 2`, and its own truncation (terms `K` against
/// `K/2`) at `c = 0`, with and without the sine: below 1e-9 of `theta_0`.
#[test]
fn the_bromwich_oracle_agrees_with_the_residue_oracle_and_converges() {
    let times = sample_times();
    for alpha in [0.3, 0.5, 0.7, 0.9] {
        let model = rl_arm(2.0, alpha);
        let residue = oracle::StepOracle::new(&model).unwrap();
        let b = bromwich(&model, &Input::None, &times, 100_000);
        let worst = times
            .iter()
            .zip(&b)
            .map(|(&t, v)| (v - THETA0 * residue.values(t)[2]).abs())
            .fold(0.0, f64::max)
            / THETA0;
        let free = rl_arm(0.0, alpha);
        let mut change: f64 = 0.0;
        for input in [Input::None, SINE] {
            let (a, b) = (
                bromwich(&free, &input, &times, 50_000),
                bromwich(&free, &input, &times, 100_000),
            );
            change = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs() / THETA0)
                .fold(change, f64::max);
        }
        eprintln!("alpha {alpha}: Bromwich - residues (c = 2) {worst:.2e}, K 5e4 -> 1e5 (c = 0) {change:.2e}");
        assert!(
            worst < 1e-9 && change < 1e-9,
            "alpha {alpha}: {worst:e} {change:e}"
        );
    }
}

/// Unforced with a free spring the Caputo run stays at `theta_0` (no spring, nothing moves),
/// so the run is the exact response to the Riemann-Liouville term alone: it must equal the
/// Bromwich answer to the two methods' accuracies (exact method `1e-10` of peak, Bromwich
/// `1e-9` above), at every step.
#[test]
fn the_free_spring_riemann_liouville_term_is_exact() {
    let times = sample_times();
    for alpha in [0.3, 0.5, 0.7, 0.9] {
        let model = rl_arm(0.0, alpha);
        let oracle = bromwich(&model, &Input::None, &times, 100_000);
        let e = error_at(&model, &Input::None, 1e-3, &oracle);
        eprintln!("RL c = 0 unforced, alpha {alpha}: {e:.2e}");
        assert!(e < 2e-9, "alpha {alpha}: {e:e}");
    }
}

/// Under a sine torque the Caputo run moves and carries the step error: observed order 2.
#[test]
fn riemann_liouville_with_a_free_joint_spring_converges_at_order_two() {
    let times = sample_times();
    for alpha in [0.3, 0.5, 0.7, 0.9] {
        let model = rl_arm(0.0, alpha);
        let oracle = bromwich(&model, &SINE, &times, 100_000);
        let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
            .iter()
            .map(|&h| error_at(&model, &SINE, h, &oracle))
            .collect();
        let orders = observed_orders(&errors);
        eprintln!("RL c = 0 sine, alpha {alpha}: errors {errors:?}, orders {orders:?}");
        for o in orders {
            assert!((1.75..=2.6).contains(&o), "alpha {alpha}: order {o}");
        }
    }
}
