//! `simulation.method = "exact"` of model eb-fractional (issue 17 item 2; `flexlink::exact`)
//! against answers computed other ways (MODEL.md section 4):
//!
//! * `alpha = 1`: the matrix exponential (`common::oracle::ode_step_response`, Van Loan's block
//!   trick, no poles) to `1e-12` of the peak, and the joint law `T_j = tau - c theta - d theta'`
//!   closing on the exact method's own torque, angle and rate.
//! * `alpha < 1`: the trapezoidal stepper (second order) at `h`, `h/2`, `h/4`. In its asymptotic
//!   range the error of the finest run is `(y_{h/2} - y_{h/4}) / (2^2 - 1)`; the exact answer
//!   must lie within 1.5 times that estimate (the 1.5 allows the observed order to be 1.8 rather
//!   than 2: `3 / (2^1.8 - 1) = 1.2`, rounded up), plus [`ACCURACY`]. The Richardson
//!   extrapolations `R = y_{h/k} + (y_{h/k} - y_{h/2k}) / 3` converge at a higher order, so the
//!   better one is within the difference of the two of the answer.
//!
//! The tests' oracle (`common::oracle`) shares the pole finder (`flexlink::poles`) with the
//! product but not its quadrature, residue form or input pieces; the two checks above do not use
//! either.

use crate::common::arms::{joint, seed_arm};
use crate::common::oracle;
use flexlink::exact::ACCURACY;
use flexlink::fractional::HistoryMode;
use flexlink::integrate::{simulate, InitialState, Method, NoObserver, StepOptions, Trajectory};
use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::model::input::Input;

fn run(
    model: &EbFractionalModel,
    input: &Input,
    method: Method,
    h: f64,
    every: usize,
) -> Trajectory {
    let opts = StepOptions {
        step: h,
        duration: 0.4,
        method,
        history: HistoryMode::Fast,
        every,
    };
    let init = InitialState::at_rest(model.mode_count());
    simulate(model, input, &init, &opts, &mut NoObserver).unwrap()
}

/// `[theta, w(L)]` of every kept sample.
fn outputs(model: &EbFractionalModel, t: &Trajectory) -> Vec<[f64; 2]> {
    t.q.iter()
        .map(|q| [model.hub_angle(q), model.tip_position(q)])
        .collect()
}

/// Max over samples of `|a - b|`, relative to the peak of `peak`, worst of the two outputs.
fn distance(a: &[[f64; 2]], b: &[[f64; 2]], peak: &[[f64; 2]]) -> f64 {
    (0..2)
        .map(|o| {
            let p = peak.iter().fold(0.0f64, |m, y| m.max(y[o].abs()));
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x[o] - y[o]).abs()))
                / p
        })
        .fold(0.0, f64::max)
}

fn richardson(coarse: &[[f64; 2]], fine: &[[f64; 2]]) -> Vec<[f64; 2]> {
    coarse
        .iter()
        .zip(fine)
        .map(|(c, f)| [0, 1].map(|o| f[o] + (f[o] - c[o]) / 3.0))
        .collect()
}

#[test]
fn at_alpha_one_the_exact_method_is_the_matrix_exponential() {
    let model = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, 1.0));
    let input = Input::Pulse {
        amplitude: 0.1,
        start: 0.05,
        duration: 0.1,
    };
    let traj = run(&model, &input, Method::Exact, 1e-3, 2);
    // the pulse as two shifted unit steps of the matrix exponential
    let shifted = |t0: f64| {
        let times: Vec<f64> = traj.time.iter().map(|t| t - t0).collect();
        oracle::ode_step_response(&model, &times).unwrap()
    };
    // the end of the pulse as `Input` computes it (start + duration)
    let (on, off) = (shifted(0.05), shifted(0.05 + 0.1));
    let mut peak = [0.0f64; 3];
    let mut err = [0.0f64; 3];
    let mut law = 0.0f64;
    for k in 0..traj.time.len() {
        let want = [
            0.1 * (on[k].hub_angle - off[k].hub_angle),
            0.1 * (on[k].tip_position - off[k].tip_position),
            0.1 * (on[k].joint_torque - off[k].joint_torque),
        ];
        let q = &traj.q[k];
        let got = [
            model.hub_angle(q),
            model.tip_position(q),
            traj.joint_torque[k],
        ];
        for o in 0..3 {
            peak[o] = peak[o].max(want[o].abs());
            err[o] = err[o].max((got[o] - want[o]).abs());
        }
        let rate = model.hub_angle(&traj.dq[k]);
        let tau = input.value(traj.time[k]);
        law = law.max((traj.joint_torque[k] - (tau - 2.0 * got[0] - 0.5 * rate)).abs());
    }
    eprintln!(
        "alpha = 1: errors {:.1e} {:.1e} {:.1e} of peak, joint law {:.1e}",
        err[0] / peak[0],
        err[1] / peak[1],
        err[2] / peak[2],
        law / peak[2]
    );
    for o in 0..3 {
        assert!(
            err[o] <= 1e-12 * peak[o],
            "output {o}: {:e} of peak",
            err[o] / peak[o]
        );
    }
    assert!(law <= 1e-12 * peak[2], "joint law off by {law:e}");
}

fn against_trapezoidal(alpha: f64, input: &Input) -> (f64, f64, f64) {
    let model = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, alpha));
    let h = 4e-4;
    let exact = outputs(&model, &run(&model, input, Method::Exact, h / 4.0, 40));
    let y: Vec<Vec<[f64; 2]>> = [1, 2, 4]
        .iter()
        .map(|k| {
            outputs(
                &model,
                &run(&model, input, Method::Trapezoidal, h / *k as f64, 10 * k),
            )
        })
        .collect();
    let fine_error = distance(&exact, &y[2], &exact);
    let fine_estimate = distance(&y[1], &y[2], &exact) / 3.0;
    let (r1, r2) = (richardson(&y[0], &y[1]), richardson(&y[1], &y[2]));
    let rich_error = distance(&exact, &r2, &exact);
    let rich_estimate = distance(&r1, &r2, &exact);
    assert!(
        fine_error <= 1.5 * fine_estimate + ACCURACY,
        "alpha {alpha} {input:?}: fine-step stepper off by {fine_error:e}, its error estimate {fine_estimate:e}"
    );
    assert!(
        rich_error <= rich_estimate + ACCURACY,
        "alpha {alpha} {input:?}: Richardson off by {rich_error:e}, its estimate {rich_estimate:e}"
    );
    (fine_error, fine_estimate, rich_error)
}

#[test]
fn below_alpha_one_the_exact_method_agrees_with_the_extrapolated_stepper() {
    let inputs = [
        Input::Step {
            amplitude: 0.1,
            start: 0.0,
        },
        Input::BangBang {
            amplitude: 0.1,
            start: 0.02,
            duration: 0.2,
        },
        Input::Table {
            times: vec![0.0, 0.05, 0.1, 0.3],
            values: vec![0.0, 0.1, 0.1, -0.05],
        },
        Input::Sine {
            amplitude: 0.1,
            start: 0.0,
            frequency: 3.0,
        },
    ];
    for alpha in [0.3, 0.5, 0.9] {
        for input in &inputs {
            let (e, est, r) = against_trapezoidal(alpha, input);
            eprintln!("alpha {alpha}: fine {e:.2e} (estimate {est:.2e}), Richardson {r:.2e}");
        }
    }
}

#[test]
fn the_exact_cost_and_answer_do_not_depend_on_the_step() {
    let model = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, 0.5));
    let input = Input::Step {
        amplitude: 0.1,
        start: 0.0,
    };
    let coarse = run(&model, &input, Method::Exact, 1e-2, 1);
    let fine = run(&model, &input, Method::Exact, 1e-4, 100);
    assert_eq!(coarse.time.len(), fine.time.len());
    let (a, b) = (outputs(&model, &coarse), outputs(&model, &fine));
    assert!(distance(&a, &b, &a) <= 1e-13);
}

/// Riemann-Liouville from `theta(0) != 0` (issue 17 item 6), unforced: the RL transform has no
/// initial term for a bounded `theta`, so with `q_0(0) = theta_0` (`b_0 = 1`) the modal
/// equations give `Theta(s) = theta_0 / s + G T`, `T = -(c + d s^alpha) Theta`, hence
/// `Theta = theta_0 / (s phi(s))`: `theta(t)` is `theta_0` times the unit-step response of the
/// joint torque `1/phi`, which the tests' oracle gives. The trapezoidal stepper (Caputo run +
/// the exact response to the Riemann-Liouville term) must converge at order 2 against it
/// (observed order in [1.75, 2.6], the bounds of tests/physics/steppers_vs_oracle.rs), not at
/// the `2 - alpha` of stepping the singular term.
#[test]
fn riemann_liouville_from_an_initial_angle_converges_at_order_two() {
    use crate::common::orders::observed_orders;
    use flexlink::model::eb_fractional::Derivative;
    for alpha in [0.3, 0.5, 0.7, 0.9] {
        let mut model = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, alpha));
        model.derivative = Derivative::RiemannLiouville;
        let theta0 = 0.1;
        let oracle = oracle::StepOracle::new(&model).unwrap();
        let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
            .iter()
            .map(|&h| {
                let opts = StepOptions {
                    step: h,
                    duration: 0.4,
                    method: Method::Trapezoidal,
                    history: HistoryMode::Fast,
                    every: (0.02 / h).round() as usize,
                };
                let init = InitialState {
                    q: vec![theta0, 0.0, 0.0, 0.0],
                    dq: vec![0.0; 4],
                };
                let traj = simulate(&model, &Input::None, &init, &opts, &mut NoObserver).unwrap();
                traj.time
                    .iter()
                    .zip(&traj.q)
                    .map(|(t, q)| (model.hub_angle(q) - theta0 * oracle.values(*t)[2]).abs())
                    .fold(0.0, f64::max)
                    / theta0
            })
            .collect();
        let orders = observed_orders(&errors);
        eprintln!("RL alpha {alpha}: errors {errors:?}, orders {orders:?}");
        for o in orders {
            assert!((1.75..=2.6).contains(&o), "alpha {alpha}: order {o}");
        }
    }
}
