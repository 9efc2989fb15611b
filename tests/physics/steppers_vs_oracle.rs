//! Every eb-fractional stepper against the oracle that involves no time stepping (MODEL.md
//! section 4, issue 3): static term + pole residues + branch cut, itself validated in
//! tests/physics/oracle.rs against the matrix exponential and the forward Laplace transform.
//!
//! Tolerances are derived from each method's order: halving `h` must divide the error by
//! `2^p` (observed order within [p - 0.25, p + 0.6]: the upper slack allows the error
//! constant to change sign between terms), and the error at the finer step must be below the
//! bound `C h^p` implied by the coarser one.

use crate::common::arms::{joint, seed_arm};
use crate::common::oracle;
use flexlink::fractional::HistoryMode;
use flexlink::integrate::{simulate, InitialState, Method, NoObserver, StepOptions};
use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::model::input::Input;

/// The seed arm (`common::arms::seed_arm`) with modal damping 0.01 and the seed's joint.
fn arm(order: f64) -> EbFractionalModel {
    seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, order))
}

/// Max error of hub angle and tip position over the kept samples, relative to their peaks.
fn error(model: &EbFractionalModel, input: &Input, method: Method, h: f64, duration: f64) -> f64 {
    let every = (0.005 / h).round() as usize;
    let opts = StepOptions {
        step: h,
        duration,
        method,
        history: HistoryMode::Fast,
        every,
    };
    let init = InitialState::at_rest(model.mode_count());
    let traj = simulate(model, input, &init, &opts, &mut NoObserver).unwrap();
    let exact = oracle::response(model, input, &traj.time).unwrap();
    let (mut e_th, mut e_tip, mut p_th, mut p_tip) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (k, ex) in exact.iter().enumerate() {
        let q = &traj.q[k];
        e_th = e_th.max((model.hub_angle(q) - ex.hub_angle).abs());
        e_tip = e_tip.max((model.tip_position(q) - ex.tip_position).abs());
        p_th = p_th.max(ex.hub_angle.abs());
        p_tip = p_tip.max(ex.tip_position.abs());
    }
    (e_th / p_th).max(e_tip / p_tip)
}

/// A step of 0.1 N m at `t = 0`.
const STEP: Input = Input::Step {
    amplitude: 0.1,
    start: 0.0,
};

fn check_order(
    name: &str,
    model: &EbFractionalModel,
    input: &Input,
    method: Method,
    p: f64,
    h: f64,
    max_err: f64,
) {
    check_order_over(name, model, input, method, p, h, max_err, 2.0)
}

#[allow(clippy::too_many_arguments)]
fn check_order_over(
    name: &str,
    model: &EbFractionalModel,
    input: &Input,
    method: Method,
    p: f64,
    h: f64,
    max_err: f64,
    duration: f64,
) {
    let e1 = error(model, input, method, h, duration);
    let e2 = error(model, input, method, h / 2.0, duration);
    let observed = (e1 / e2).log2();
    println!("{name}: err(h={h}) = {e1:.3e}, err(h/2) = {e2:.3e}, observed order {observed:.3}");
    assert!(
        e1 < max_err,
        "{name}: error {e1:.3e} at h = {h} above {max_err:.1e}"
    );
    assert!(
        observed > p - 0.25 && observed < p + 0.6,
        "{name}: observed order {observed:.3}, expected {p}"
    );
}

#[test]
fn trapezoidal_is_second_order_at_every_alpha() {
    for alpha in [0.3, 0.5, 0.8, 1.0] {
        check_order(
            &format!("trapezoidal alpha={alpha}"),
            &arm(alpha),
            &STEP,
            Method::Trapezoidal,
            2.0,
            1e-3,
            2e-2,
        );
    }
}

// Backward Euler damps a mode of frequency omega by exp(-omega^2 h t / 2) against the true
// exp(-xi omega t): the first-order methods are in their asymptotic regime only once
// omega_max^2 h t << 1 (228^2 * 1e-5 * 0.5 / 2 = 0.13 here); at h = 1e-3 they simply erase the
// top mode, and halving h changes little (observed "order" 0.5).
#[test]
fn gl_is_first_order_at_every_alpha() {
    for alpha in [0.3, 0.5, 0.8, 1.0] {
        check_order_over(
            &format!("gl alpha={alpha}"),
            &arm(alpha),
            &STEP,
            Method::Gl,
            1.0,
            2e-5,
            5e-3,
            0.5,
        );
    }
}

#[test]
fn gl_state_space_is_first_order_at_one_half() {
    check_order_over(
        "gl-state-space alpha=0.5",
        &arm(0.5),
        &STEP,
        Method::GlStateSpace,
        1.0,
        2e-5,
        5e-3,
        0.5,
    );
}

#[test]
fn pulse_and_bang_bang_inputs() {
    let model = arm(0.5);
    let pulse = Input::Pulse {
        amplitude: 0.1,
        start: 0.1,
        duration: 0.3,
    };
    let bang = Input::BangBang {
        amplitude: 0.1,
        start: 0.0,
        duration: 0.5,
    };
    for (name, input) in [("pulse", pulse), ("bang-bang", bang)] {
        // Inputs switching between grid points cost one order (a jump inside a step);
        // 0.1, 0.3 and 0.5 s lie on the grid of h = 1e-3 and h/2, so the order stays 2.
        check_order(
            &format!("trapezoidal {name}"),
            &model,
            &input,
            Method::Trapezoidal,
            2.0,
            1e-3,
            2e-2,
        );
    }
}
