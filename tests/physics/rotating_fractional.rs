//! The fractional joint damper in the nonlinear (rotating-frame) pinned model (issue 17 item 1)
//! and the energy balance the stepper accumulates (issue 15 item 3).

use crate::rotating::{max_abs, params, template_arm};
use flexlink::beam::Theory;
use flexlink::fractional::HistoryMode;
use flexlink::integrate::nonlinear::{
    simulate_pinned_nonlinear, RotatingInitial, RotatingTrajectory,
};
use flexlink::integrate::{InitialState, Method, NoObserver, StepOptions};
use flexlink::joint::{Derivative, FractionalJoint};
use flexlink::model::input::Input;
use flexlink::model::rotating::{RotatingModel, RotatingParameters};
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::modes::{solve_exact, ModeSet};

const MODES: usize = 3;

/// The template arm with Kelvin-Voigt damping, a joint spring `c = 2` and a fractional damper
/// `d`, order `alpha`; `stiffening` keeps `K_g`.
fn arm(alpha: f64, d: f64, kd: f64, stiffening: bool) -> (ModeSet, RotatingParameters) {
    let set = solve_exact(&template_arm(Theory::Timoshenko), MODES, 0.0).unwrap();
    let p = RotatingParameters {
        joint_order: alpha,
        derivative: Derivative::Caputo,
        ..params(kd, 0.3, 2.0, d, stiffening)
    };
    (set, p)
}

fn opts(step: f64, duration: f64, history: HistoryMode) -> StepOptions {
    StepOptions {
        method: Method::ImplicitMidpoint,
        history,
        step,
        duration,
        every: 1,
    }
}

fn nonlinear(
    set: &ModeSet,
    p: &RotatingParameters,
    torque: &Input,
    init: &RotatingInitial,
    o: StepOptions,
) -> RotatingTrajectory {
    let model = RotatingModel::new(set, p).unwrap();
    let traj = simulate_pinned_nonlinear(&model, torque, init, o, &mut NoObserver).unwrap();
    traj.verify(&model, o.step).unwrap();
    traj
}

/// A smooth torque: a sine at 3 Hz (below the first flexible mode, 60 Hz).
fn sine(amplitude: f64) -> Input {
    Input::Sine {
        amplitude,
        start: 0.0,
        frequency: 3.0,
    }
}

/// Small motion: the nonlinear stepper with the fractional damper equals the linear
/// timoshenko-kv `trapezoidal` stepper (the same CQ weights and history) to `O(h^2)`. A sine
/// torque of 1e-6 N m moves the hub by ~1e-6 rad, so the rotating-frame terms (quadratic in
/// the motion) are ~1e-6 of the linear ones, far below the two schemes' `C h^2`. Both are
/// second order with different constants (midpoint against trapezoidal rule), so their
/// difference halves by 4 with `h` (ratio in [3, 5]: the next terms are `O(h^3)` from the
/// convolution quadrature's start, ~`h` of the leading one) and is small against the motion.
#[test]
fn small_motion_limit_is_the_linear_fractional_stepper() {
    for alpha in [0.5, 0.8] {
        let (set, p) = arm(alpha, 0.05, 2e7, true);
        let joint = FractionalJoint {
            stiffness: p.joint_stiffness,
            damping: p.joint_damping,
            order: alpha,
        };
        let linear = TimoshenkoKvModel::new(
            &set,
            p.kelvin_voigt,
            p.air_damping,
            joint,
            Derivative::Caputo,
        )
        .unwrap();
        let torque = sine(1e-6);
        let duration = 0.2;
        let mut diffs = Vec::new();
        for h in [1e-4, 5e-5] {
            let o = opts(h, duration, HistoryMode::Fast);
            let nl = nonlinear(&set, &p, &torque, &RotatingInitial::at_rest(MODES), o);
            let mut lo = o;
            lo.method = Method::Trapezoidal;
            let init = InitialState {
                q: vec![0.0; MODES + 1],
                dq: vec![0.0; MODES + 1],
            };
            let lt = flexlink::integrate::timoshenko_kv::simulate(
                &linear,
                &torque,
                &init,
                &lo,
                &mut NoObserver,
            )
            .unwrap();
            assert_eq!(lt.time.len(), nl.time.len());
            let peak = max_abs(&nl.hub_angle);
            let diff =
                lt.q.iter()
                    .zip(&nl.hub_angle)
                    .map(|(q, th)| (linear.hub_angle(q) - th).abs())
                    .fold(0.0, f64::max);
            println!(
                "alpha {alpha}, h {h:.0e}: peak hub angle {peak:.3e} rad, |nonlinear - linear| {:.3e} of it",
                diff / peak
            );
            assert!(diff < 1e-3 * peak, "{diff:e} of {peak:e}");
            diffs.push(diff);
        }
        let ratio = diffs[0] / diffs[1];
        println!("alpha {alpha}: ratio of the differences at h and h/2 {ratio:.3}");
        assert!((3.0..=5.0).contains(&ratio), "ratio {ratio}: {diffs:?}");
    }
}

/// Observed order against a run at a quarter step: with `e(h) = |x_h - x_{h/4}|` at the end,
/// an order-`p` scheme has `e(h) / e(h/2) = (1 - 4^-p) / (2^-p - 4^-p) = 2^p + 1`, so
/// `p = log2(e(h)/e(h/2) - 1)`. A large motion (the hub turns ~1 rad, the frame rate reaches
/// ~10 rad/s: the rotating-frame terms matter), with and without geometric stiffening, the
/// default (fast) history: p within [1.8, 2.2] (the `O(h^3)` terms at these steps).
#[test]
fn observed_order_two_against_a_quarter_step() {
    for stiffening in [true, false] {
        let (set, p) = arm(0.6, 0.05, 2e7, stiffening);
        let torque = Input::BangBang {
            amplitude: 5.0,
            start: 0.0,
            duration: 0.2,
        };
        let end = |h: f64| {
            let t = nonlinear(
                &set,
                &p,
                &torque,
                &RotatingInitial::at_rest(MODES),
                opts(h, 0.25, HistoryMode::Fast),
            );
            (
                *t.hub_angle.last().unwrap(),
                *t.frame_tip_deflection.last().unwrap(),
                max_abs(&t.frame_rate),
            )
        };
        let h = 2e-4;
        let (a1, w1, rate) = end(h);
        let (a2, w2, _) = end(h / 2.0);
        let (a4, w4, _) = end(h / 4.0);
        for (what, x1, x2, x4) in [("hub angle", a1, a2, a4), ("tip deflection", w1, w2, w4)] {
            let order = ((x1 - x4).abs() / (x2 - x4).abs() - 1.0).log2();
            println!(
                "stiffening {stiffening}: {what} {x4:.6e}, peak frame rate {rate:.2} rad/s, \
                 errors {:.2e} {:.2e}, order {order:.3}",
                (x1 - x4).abs(),
                (x2 - x4).abs()
            );
            assert!((1.8..=2.2).contains(&order), "{what}: order {order}");
        }
        assert!(a4.abs() > 0.3 && rate > 3.0, "the motion must be large");
    }
}

/// A free swing with the damper on: the hub starts at 2 rad/s with the first flexible mode
/// deflected, no torque, no Kelvin-Voigt or air damping. The energy must never increase beyond
/// the stepper's own energy error, measured on the same swing without the damper (the midpoint
/// rule conserves only quadratic invariants; with the configuration-dependent inertia its
/// energy oscillates by `O(h^2)` about the true value, bounded, no drift); and the damper must
/// have taken a substantial part of it. Both orders, Caputo, with geometric stiffening.
#[test]
fn free_swing_with_the_damper_never_gains_energy() {
    let swing = |alpha: f64, d: f64| {
        let (set, p) = arm(alpha, d, 0.0, true);
        let p = RotatingParameters {
            air_damping: 0.0,
            joint_stiffness: 0.0,
            ..p
        };
        let init = RotatingInitial {
            frame_rate: 2.0,
            delta: vec![1e-3, 0.0, 0.0],
            ..RotatingInitial::at_rest(MODES)
        };
        nonlinear(
            &set,
            &p,
            &Input::None,
            &init,
            opts(1e-4, 0.5, HistoryMode::Fast),
        )
    };
    let rise = |e: &[f64]| {
        let mut low = e[0];
        let mut worst: f64 = 0.0;
        for &v in e {
            worst = worst.max(v - low);
            low = low.min(v);
        }
        worst
    };
    let free = swing(0.5, 0.0);
    let e0 = free.energy[0];
    let scheme = free
        .energy
        .iter()
        .map(|e| (e - e0).abs())
        .fold(0.0, f64::max);
    for alpha in [0.3, 0.7] {
        let t = swing(alpha, 0.02);
        let r = rise(&t.energy);
        let lost = (t.energy[0] - t.energy.last().unwrap()) / t.energy[0];
        println!(
            "alpha {alpha}: energy {:.4e} J, largest rise {r:.2e} J, undamped scheme error \
             {scheme:.2e} J, the damper took {:.1} %",
            t.energy[0],
            100.0 * lost
        );
        assert!(r <= scheme.max(16.0 * f64::EPSILON * e0), "rise {r:e}");
        assert!(lost > 0.05, "the damper took only {lost}");
    }
}

/// The stepper's energy balance (work of the motor against stored + dissipated: joint damper,
/// Kelvin-Voigt, air) closes to the scheme's accuracy: its largest residual relative to the
/// run's largest energy falls by 4 when `h` halves (second order; ratio in [3, 5]) and is below
/// 1e-3, well inside the 1 % floor of the check; the damper's work is positive.
#[test]
fn energy_balance_closes_to_the_scheme_accuracy() {
    for stiffening in [true, false] {
        let (set, p) = arm(0.5, 0.05, 2e7, stiffening);
        let mut rel = Vec::new();
        for h in [2e-4, 1e-4] {
            let t = nonlinear(
                &set,
                &p,
                &sine(0.3),
                &RotatingInitial::at_rest(MODES),
                opts(h, 0.5, HistoryMode::Fast),
            );
            let b = t.balance;
            assert!(b.checked && b.failure.is_none(), "{b:?}");
            rel.push(b.worst_residual / b.scale);
            println!(
                "stiffening {stiffening}, h {h:.0e}: residual {:.3e} of {:.3e} J, peak hub rate {:.2} rad/s",
                b.worst_residual / b.scale,
                b.scale,
                max_abs(&t.hub_rate)
            );
        }
        let ratio = rel[0] / rel[1];
        assert!((3.0..=5.0).contains(&ratio), "ratio {ratio}: {rel:?}");
        assert!(rel[1] < 1e-3, "{rel:?}");
    }
}

/// The history modes agree: the fast (FFT) and sum-of-exponentials histories against the
/// direct sum, to the tolerance of the history itself (1e-9 of peak, [`HistoryMode`]).
#[test]
fn history_modes_agree() {
    let (set, p) = arm(0.5, 0.05, 2e7, true);
    let run = |mode| {
        nonlinear(
            &set,
            &p,
            &sine(0.3),
            &RotatingInitial::at_rest(MODES),
            opts(2e-4, 0.4, mode),
        )
        .hub_angle
    };
    let direct = run(HistoryMode::Direct);
    let peak = max_abs(&direct);
    for mode in [HistoryMode::Fast, HistoryMode::Soe] {
        let other = run(mode);
        let diff = direct
            .iter()
            .zip(&other)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-9 * peak, "{mode:?}: {diff:e} of {peak:e}");
    }
}

/// The rotating model's balance uses the floor of the linear models' balance.
#[test]
fn the_balance_floor_is_the_sanity_floor() {
    assert_eq!(
        flexlink::integrate::nonlinear::ENERGY_FLOOR,
        flexlink::sanity::ENERGY_FLOOR
    );
}

/// The pinned stepper keeps its Newton matrix across steps (issue 14 item 7): over a slew of
/// 3000 steps at 16 and 32 modes it factors far fewer times than it steps, at about two
/// iterations per step.
#[test]
fn the_newton_matrix_is_kept_across_steps() {
    for n in [16, 32] {
        let set = solve_exact(&template_arm(Theory::Timoshenko), n, 0.0).unwrap();
        let p = RotatingParameters {
            joint_order: 0.5,
            ..params(2e7, 0.0, 2.0, 0.05, true)
        };
        let t = nonlinear(
            &set,
            &p,
            &Input::BangBang {
                amplitude: 0.5,
                start: 0.0,
                duration: 0.02,
            },
            &RotatingInitial::at_rest(n),
            StepOptions {
                every: 10,
                ..opts(1e-5, 0.03, HistoryMode::Fast)
            },
        );
        let (iterations, factorisations) = t.newton;
        println!("{n} modes, {} steps: {iterations} Newton iterations, {factorisations} LU factorisations", t.steps);
        assert!(
            factorisations * 10 <= t.steps,
            "{factorisations} of {}",
            t.steps
        );
    }
}
