//! The controller in the loop of the fractional damper (issue 12, MODEL.md section 6): the loop
//! closes inside the `trapezoidal` and `gl` steps of eb-fractional
//! ([`flexlink::integrate::eb_fractional::simulate_controlled`]). Checked against answers
//! computed another way: a PD without kd against the open-loop arm whose joint spring carries
//! kp (the same linear system), the order of the trapezoidal loop with kd by step halving, the
//! sampled loop against the continuous one at the zero-order hold's first order, the saturated
//! phase against the open-loop run under the limit torque, and the loop's poles against the
//! open-loop poles of the arm with `c + kp`.

use flexlink::arm::Arm;
use flexlink::control::Controller;
use flexlink::fractional::HistoryMode;
use flexlink::input::Input;
use flexlink::integrate::eb_fractional::{simulate, simulate_controlled};
use flexlink::integrate::{InitialState, Method, NoObserver, StepOptions, Trajectory};
use flexlink::model::eb_fractional::EbFractionalModel;

use crate::common::arms::{joint, seed_arm};
use crate::common::orders::{assert_orders, assert_successive_orders};

/// The seed arm (rigid + 3 modes, `xi = 0.01`) with the seed's joint `c = 2`, `d = 0.5` at
/// order `alpha`.
fn arm(alpha: f64) -> EbFractionalModel {
    seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, alpha))
}

/// A PD / PID on the hub angle of `m` (no tip or strain gain).
fn pid(m: &EbFractionalModel, kp: f64, ki: f64, kd: f64) -> Controller {
    let n = m.mode_count();
    Controller::pid(
        [kp, ki, kd, 0.0, 0.0],
        &m.root_slope,
        &m.tip_displacement,
        m.length,
        &vec![0.0; n],
        None,
        None,
    )
}

fn opts(method: Method, step: f64, duration: f64, every: usize) -> StepOptions {
    StepOptions {
        step,
        duration,
        method,
        history: HistoryMode::Fast,
        every,
    }
}

fn step(amplitude: f64) -> Input {
    Input::Step {
        amplitude,
        start: 0.0,
    }
}

fn closed(m: &EbFractionalModel, c: &Controller, r: &Input, o: &StepOptions) -> Trajectory {
    let rest = InitialState::at_rest(m.mode_count());
    simulate_controlled(m, c, r, &Input::None, &rest, o, &mut NoObserver)
        .unwrap()
        .0
}

/// The hub angle and the tip deflection of every kept sample.
fn outputs(m: &EbFractionalModel, t: &Trajectory) -> (Vec<f64>, Vec<f64>) {
    let th: Vec<f64> = t.q.iter().map(|q| m.hub_angle(q)).collect();
    let w =
        t.q.iter()
            .map(|q| m.tip_position(q) - m.length * m.hub_angle(q))
            .collect();
    (th, w)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |e, (x, y)| e.max((x - y).abs()))
}

fn peak(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |e, x| e.max(x.abs()))
}

/// PD with `kd = 0` on a step `r` equals the open-loop arm with the joint spring `c + kp`
/// driven by `kp r` (MODEL.md section 6: `kp (r - theta) - c theta = kp r - (c + kp) theta`).
/// The controller is evaluated at the step's end inside the implicit solve, so the two runs
/// are the same recurrence with the terms grouped differently: they differ by round-off,
/// `~eps` per step carried by a stable recurrence, `N eps ~ 1e-12` relative over `N = 5000`
/// steps; `1e-10` leaves a factor 100 for the growth through the history sums. Both methods,
/// `alpha = 0.5` and `0.3`.
#[test]
fn pd_without_kd_is_the_open_loop_arm_with_the_spring_c_plus_kp() {
    let (kp, r) = (3.0, 0.1);
    for alpha in [0.5, 0.3] {
        for method in [Method::Trapezoidal, Method::Gl] {
            let m = arm(alpha);
            let o = opts(method, 2e-4, 1.0, 5);
            let c = closed(&m, &pid(&m, kp, 0.0, 0.0), &step(r), &o);
            let mut spring = m.clone();
            spring.joint.stiffness += kp;
            let rest = InitialState::at_rest(m.mode_count());
            let open = simulate(&spring, &step(kp * r), &rest, &o, &mut NoObserver).unwrap();
            let ((tc, wc), (to, wo)) = (outputs(&m, &c), outputs(&m, &open));
            let eth = max_diff(&tc, &to) / peak(&to);
            let ew = max_diff(&wc, &wo) / peak(&wo);
            let ej = max_diff(&c.joint_torque, &open.joint_torque) / peak(&open.joint_torque);
            println!("alpha {alpha} {method:?}: hub {eth:.1e}, tip deflection {ew:.1e}, joint torque {ej:.1e}");
            assert!(eth < 1e-10 && ew < 1e-10 && ej < 1e-10, "{eth} {ew} {ej}");
        }
    }
}

/// PD with `kd > 0`, and PID, at `alpha = 0.5`: the derivative and the integral are evaluated
/// inside the trapezoidal step (implicitly, the integral by the trapezoidal rule too), so the
/// loop keeps the trapezoidal CQ's order 2. From rest under a step
/// reference the hub angle starts as `t^2`, where the trapezoidal CQ needs no starting
/// weights; the differences between runs at `h, h/2, h/4, h/8` then fall by 4 per halving,
/// and by Richardson the run at `h/4` is within a third of its difference to `h/8` of the
/// limit. Observed orders must be `2 +- 0.15`: the next error term of the trapezoidal CQ
/// from rest is `O(h^(4 - alpha))` against the `O(h^2)` one, which moves the order of a
/// halving by less than `2^-1.5 / ln 2 ~ 0.5` times their ratio, itself `(omega h)^1.5 < 0.3`
/// at `h = 1e-3` for the fastest mode that the step excites (observed: within 0.02).
#[test]
fn pd_with_kd_converges_at_order_2() {
    let m = arm(0.5);
    for (law, ctl) in [
        ("PD", pid(&m, 3.0, 0.0, 0.2)),
        ("PID", pid(&m, 3.0, 2.0, 0.2)),
    ] {
        converges_at_order_2(&m, law, &ctl);
    }
}

fn converges_at_order_2(m: &EbFractionalModel, law: &str, ctl: &Controller) {
    let hs = [1e-3, 5e-4, 2.5e-4, 1.25e-4];
    let runs: Vec<[Vec<f64>; 2]> = hs
        .iter()
        .map(|h| {
            let every = (1e-3_f64 / h).round() as usize;
            let (hub, tip) = outputs(
                m,
                &closed(
                    m,
                    ctl,
                    &step(0.1),
                    &opts(Method::Trapezoidal, *h, 0.5, every),
                ),
            );
            [hub, tip]
        })
        .collect();
    assert_successive_orders(
        &format!("{law}, alpha 0.5"),
        ["hub angle", "tip deflection"],
        &runs,
        2.0,
        0.15,
    );
}

/// The sampled loop (zero-order hold at `f_s`, the plant at `h`) converges to the continuous
/// loop at first order in `T = 1/f_s`: the hold delays the command by `T/2` on average, a
/// first-order perturbation (Franklin, Powell and Workman, *Digital Control of Dynamic
/// Systems*, sec. 6.2). The plant step `h = 5e-5` is the same in every run (the sample
/// period 32 to 4 steps), so the difference is the hold's (the trapezoidal error of the
/// plant, `O(h^2)`, is common to both up to `O(h^2)` terms far below). Orders over
/// `f_s = 625 .. 5000` Hz must be `1 +- 0.1`: the next term is smaller by `omega T`, under
/// 0.07 at 625 Hz for the loop's dominant poles (|s| < 40 rad/s).
#[test]
fn the_sampled_loop_converges_to_the_continuous_loop_at_first_order() {
    let m = arm(0.5);
    let o = opts(Method::Trapezoidal, 5e-5, 0.5, 40);
    let cont = pid(&m, 3.0, 0.0, 0.2);
    let (th_c, _) = outputs(&m, &closed(&m, &cont, &step(0.1), &o));
    let mut errs = Vec::new();
    for rate in [625.0, 1250.0, 2500.0, 5000.0] {
        let mut s = cont.clone();
        s.sample_steps = Some((1.0 / (rate * o.step)).round() as usize);
        let (th, _) = outputs(&m, &closed(&m, &s, &step(0.1), &o));
        errs.push(max_diff(&th, &th_c) / peak(&th_c));
    }
    assert_orders(&errs, 1.0, 0.1, "sampled vs continuous");
}

/// A torque limit the command exceeds at first: while it saturates the loop applies the
/// constant torque `u_max`, so up to the first sample where the command falls back within
/// the limit the run is the open-loop run under the step `u_max` (same stepper, same steps:
/// equal to round-off, `1e-12` relative); the applied torque never exceeds the limit; and a
/// limit that is never reached changes nothing (the same numbers).
#[test]
fn the_saturated_loop_is_the_open_loop_under_the_limit_torque() {
    let m = arm(0.5);
    let o = opts(Method::Trapezoidal, 2e-4, 0.6, 1);
    let rest = InitialState::at_rest(m.mode_count());
    // the command starts at kp r = 0.3 and settles at kp c r / (c + kp) = 0.12
    let limit = 0.2;
    let mut ctl = pid(&m, 3.0, 0.0, 0.2);
    ctl.limit = Some(limit);
    let (traj, trace) = simulate_controlled(
        &m,
        &ctl,
        &step(0.1),
        &Input::None,
        &rest,
        &o,
        &mut NoObserver,
    )
    .unwrap();
    assert!(trace.applied.iter().all(|u| u.abs() <= limit));
    let free = trace
        .command
        .iter()
        .position(|u| u.abs() < limit)
        .expect("the command falls within the limit");
    assert!(free > 10, "saturated for {free} samples only");
    let open = simulate(&m, &step(limit), &rest, &o, &mut NoObserver).unwrap();
    let (th, _) = outputs(&m, &traj);
    let (th_o, _) = outputs(&m, &open);
    let e = max_diff(&th[..free], &th_o[..free]) / peak(&th_o[..free]);
    println!("saturated for {free} samples; hub angle vs the open loop under u_max: {e:.1e}");
    assert!(e < 1e-12, "{e}");

    let unsat = closed(&m, &pid(&m, 3.0, 0.0, 0.2), &step(0.1), &o);
    let mut wide = pid(&m, 3.0, 0.0, 0.2);
    wide.limit = Some(1e3);
    let limited = closed(&m, &wide, &step(0.1), &o);
    assert_eq!(unsat.q, limited.q);
}

/// The poles of the loop of a hub PD without kd on a fractional damper are the open-loop
/// poles of the arm with the spring `c + kp` ([`Arm::loop_poles`]: the same pole finder on
/// the same characteristic function, so to round-off). With a kd they are computed as well.
#[test]
fn loop_poles_of_a_hub_pd_are_the_arm_with_c_plus_kp() {
    let m = arm(0.5);
    let kp = 3.0;
    let ctl = pid(&m, kp, 0.0, 0.0);
    let poles = Arm::EbFractional(m.clone()).loop_poles(&ctl).unwrap();
    let mut spring = m.clone();
    spring.joint.stiffness += kp;
    let open = flexlink::arm::eb_try_poles(&spring).unwrap();
    assert_eq!(poles.len(), open.len());
    for (p, q) in poles.iter().zip(&open) {
        assert!((p.s - q.s).norm() <= 1e-12 * q.s.norm(), "{p:?} {q:?}");
    }
    // with a kd they are computed too, as the zeros of the loop's characteristic function
    // (checked in tests/physics/control_poles.rs)
    let with_kd = Arm::EbFractional(m.clone())
        .loop_poles(&pid(&m, kp, 0.0, 0.1))
        .unwrap();
    assert_ne!(with_kd, poles);
}

/// A motor's back-EMF on a fractional joint is the viscous hub damper `b_e = eta k_t k_m
/// K_g^2 / R_m` in parallel with it (MODEL.md section 6), added inside the step
/// ([`Controller::hub_damping`]): a PD with the back-EMF `b_e` is the same linear system as the
/// PD with `kd + b_e` and no back-EMF (`-kd theta' - b_e theta'`), so the two runs agree to
/// round-off (`1e-10`, as for `c + kp` above), for both methods. The joint torque carries the
/// back-EMF (it acts at the hub, as the viscous joint of `alpha = 1` does), so it equals the
/// folded run's, whose applied torque carries it instead: the applied torques differ by
/// `b_e theta'`.
#[test]
fn the_back_emf_on_a_fractional_joint_is_a_viscous_hub_damper() {
    let m = arm(0.5);
    let b_e = 0.15;
    for method in [Method::Trapezoidal, Method::Gl] {
        let o = opts(method, 2e-4, 1.0, 5);
        let mut motor = pid(&m, 3.0, 0.0, 0.1);
        motor.hub_damping = b_e;
        let with_emf = closed(&m, &motor, &step(0.1), &o);
        let folded = closed(&m, &pid(&m, 3.0, 0.0, 0.1 + b_e), &step(0.1), &o);
        let ((a, _), (b, _)) = (outputs(&m, &with_emf), outputs(&m, &folded));
        let e = max_diff(&a, &b) / peak(&b);
        println!("{method:?}: back-EMF vs kd + b_e: hub {e:.1e}");
        assert!(e < 1e-10, "{e}");
        let ej =
            max_diff(&with_emf.joint_torque, &folded.joint_torque) / peak(&folded.joint_torque);
        let emf: Vec<f64> = with_emf.dq.iter().map(|v| b_e * m.hub_angle(v)).collect();
        let du: Vec<f64> = with_emf
            .input
            .iter()
            .zip(&folded.input)
            .map(|(a, b)| a - b)
            .collect();
        let eu = max_diff(&du, &emf) / peak(&folded.input);
        println!("{method:?}: joint torque {ej:.1e}, applied - folded - b_e theta' {eu:.1e}");
        assert!(ej < 1e-10 && eu < 1e-10, "{ej} {eu}");
    }
}

/// The frequency response of the loop on the modes ([`Arm::loop_response`], transfer-function
/// algebra) against two other computations: at `alpha = 1` the resolvent `C (sI - A_cl)^-1 B_r`
/// of the loop's state space ([`Arm::closed_loop`], a PID with kd and a tip gain: every term of
/// the law), to `1e-9` relative (both exact; an LU of a balanced 9 x 9 system loses at most
/// `~1e-12`); at `alpha = 0.5` a hub PD without kd against `kp` times the tip response of the
/// arm with the joint spring `c + kp` ([`EbFractionalModel::closed_loop`]), where only `Z(s)`
/// differs, to `1e-12`.
#[test]
fn the_loop_frf_is_the_state_space_resolvent_and_the_spring_arm() {
    use num_complex::Complex64;
    let freqs = [0.05, 1.0, 4.3, 16.0, 40.0];
    let m1 = arm(1.0);
    let mut ctl = pid(&m1, 3.0, 2.0, 0.2);
    let n = m1.mode_count();
    for i in 0..n {
        ctl.state_gain[i] += 1.5 * (m1.tip_displacement[i] - m1.length * m1.root_slope[i]);
    }
    let a1 = Arm::EbFractional(m1.clone());
    let ss = a1.closed_loop(&ctl).unwrap();
    for f in freqs {
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
        let y = a1.loop_response(&ctl, s).unwrap();
        let r = ss.frequency_response(s);
        for k in 0..3 {
            let e = (y[k] - r[k]).norm() / r[k].norm();
            assert!(e < 1e-9, "{f} Hz, output {k}: {e:e}");
        }
    }
    let m = arm(0.5);
    let kp = 3.0;
    let mut spring = m.clone();
    spring.joint.stiffness += kp;
    let a = Arm::EbFractional(m.clone());
    for f in freqs {
        let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
        let y = a.loop_response(&pid(&m, kp, 0.0, 0.0), s).unwrap();
        let (_, tip) = spring.closed_loop(s);
        let e = (y[1] - kp * tip).norm() / (kp * tip).norm();
        assert!(e < 1e-12, "{f} Hz: {e:e}");
    }
}

/// The sampled, saturated PID inside the modal stepper against an independent implementation:
/// at `alpha = 1` the arm's closed loop ([`Arm::simulate_controlled`]) is the exact
/// discrete-time loop (the plant propagated exactly over each step, the controller on the
/// samples with the same hold, rectangle-rule integral and conditional anti-windup), while
/// [`simulate_controlled`] of the stepper runs the same loop through the trapezoidal rule.
/// With the sample period fixed (`T = 2 ms`) the difference is the trapezoidal error of the
/// plant between samples: order 2 as the step halves (`2 +- 0.2`; the held torque has no
/// jumps inside a step, so nothing lowers it), while the saturation and the integral are the
/// same decisions on the same samples.
#[test]
fn the_sampled_saturated_pid_is_the_exact_discrete_loop() {
    let m = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, 1.0));
    let mut ctl = pid(&m, 3.0, 2.0, 0.2);
    ctl.limit = Some(0.2);
    let rest = InitialState::at_rest(m.mode_count());
    let mut errs = Vec::new();
    for h in [2e-4, 1e-4, 5e-5] {
        let o = opts(Method::Trapezoidal, h, 0.6, (2e-3_f64 / h).round() as usize);
        let mut c = ctl.clone();
        c.sample_steps = Some((2e-3_f64 / h).round() as usize);
        let exact = Arm::EbFractional(m.clone())
            .simulate_controlled(&c, &step(0.1), &Input::None, &rest, &o, &mut NoObserver)
            .unwrap();
        let (stepped, trace) =
            simulate_controlled(&m, &c, &step(0.1), &Input::None, &rest, &o, &mut NoObserver)
                .unwrap();
        assert!(
            trace.applied.iter().any(|u| u.abs() == 0.2),
            "the limit is reached"
        );
        let (th, _) = outputs(&m, &stepped);
        errs.push(max_diff(&th, &exact.hub_angle) / peak(&exact.hub_angle));
    }
    assert_orders(
        &errs,
        2.0,
        0.2,
        "sampled PID, stepper vs exact discrete loop",
    );
}
