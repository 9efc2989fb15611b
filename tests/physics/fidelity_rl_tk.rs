//! Riemann-Liouville from `theta(0) != 0` on the linear timoshenko-kv model at order 2 (issue 17
//! item 6; `src/integrate/timoshenko_kv.rs`, `run_trapezoidal`: the singular part of the
//! response to the RL term subtracted and added back in closed form).
//!
//! **The independent answer.** From `q(0) = theta_0 e_0` (a rigid rotation, `b_0 = 1`,
//! `omega_0 = 0`), `q'(0) = 0`, under a motor torque `U(s)`: the RL transform of a bounded
//! `theta` has no initial term, so the modal equations `(J s^2 + s H + J W2) Q = J s q_0 + H q_0 +
//! b (U - K(s) Theta)`, `K(s) = c + d s^alpha`, give
//! ```text
//! Theta = theta_0 / s + G(s) (U - K(s) theta_0 / s),   G = b . Z^-1 b,
//! Z = J (s^2 + W2) + s H + K(s) b b^T   (TimoshenkoKvModel::transfer)
//! ```
//! (`Z q_0 / s` subtracted: the `H q_0` and `J s q_0` terms cancel, `W2 q_0 = 0`). It is
//! inverted by the Fourier series on the Bromwich line (`common::oracle::pde::fourier_inverse`,
//! Durbin/Crump: no poles, no residues, no time stepping), with the leading term `-d beta theta_0
//! s^(alpha - 3)` (`beta = b.b/J`) taken out as `(s + a)^(alpha - 3)` and added back in closed
//! form, as in `fidelity_rl.rs`. The oracle is validated here against the exact propagator (the
//! matrix exponential, `Method::Exact`) at `alpha = 1`, and its truncation measured (terms `K`
//! against `K/2`) at each `alpha`.
//!
//! **The claim.** The trapezoidal stepper converges at order 2 from `theta(0) != 0` for every
//! `alpha`, with and without a joint spring, open loop and under a PD (observed orders in
//! [1.75, 2.6], the bounds of tests/physics/steppers_vs_oracle.rs), where stepping the singular
//! term gave `2 - alpha` (1.66, 1.57 at 0.7, 0.9). The oracle's error (at most 1.4e-10 of
//! `theta_0`, measured below) is 1e-5 of the smallest compared error (1.3e-5), so it moves an
//! observed order by less than 1e-4. The nonlinear model's damper (the same subtraction in the
//! rotating frame) is measured against the same oracle in the small-motion limit: order 2, open
//! loop and under a PD or a motor's back-EMF.

use crate::common::arms::joint;
use crate::common::oracle::pde::fourier_inverse;
use crate::common::orders::observed_orders;
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::fractional::{gamma, HistoryMode};
use flexlink::integrate::timoshenko_kv::simulate;
use flexlink::integrate::{InitialState, Method, NoObserver, StepOptions};
use flexlink::model::eb_fractional::{Derivative, FractionalJoint};
use flexlink::model::input::Input;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::modes;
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

/// scenarios/timoshenko-kv-arm.toml's link (aluminium 0.5 m, 20 x 5 mm) with a tip mass, 3
/// modes (the rigid one and two flexible), Kelvin-Voigt and air damping (a dense `H` that also
/// acts on the rigid mode), the joint `(c, 0.5, alpha)` under Riemann-Liouville.
pub(crate) fn rl_arm(c: f64, alpha: f64) -> TimoshenkoKvModel {
    let link = Link {
        length: 0.5,
        density: 2700.0,
        youngs_modulus: 70e9,
        area: 0.02 * 0.005,
        second_moment: 0.02 * 0.005f64.powi(3) / 12.0,
        shear_modulus: 26e9,
        shear_coefficient: 5.0 / 6.0,
        theory: Theory::Timoshenko,
        hub_inertia: 0.002,
        tip_mass: 0.1,
        tip_inertia: 1e-5,
        root: RootBoundary::Pinned,
    };
    let set = modes::solve_exact(&link, 3, 0.0).unwrap();
    let j: FractionalJoint = joint(c, 0.5, alpha);
    let m = TimoshenkoKvModel::new(&set, 7.15e6, 0.5, j, Derivative::RiemannLiouville).unwrap();
    assert!((m.root_rotation[0] - 1.0).abs() < 1e-12 && m.omega[0] == 0.0);
    m
}

/// `theta(t)` at `times` by the Bromwich Fourier series with `terms` terms (module docs): of
/// `Theta - theta_0/s = G (U - K theta_0 / s)` the series gets the transform less `-d beta theta_0
/// (s + a)^(alpha - 3)`, added back as `-d beta theta_0 t^(2 - alpha) e^(-a t) / Gamma(3 -
/// alpha)` (bounded, so it does not alias); the remainder decays like `s^(alpha - 4)`, `s^-3`
/// (the spring) and `s^(2 alpha - 5)`, `G U` like `s^-4`.
fn bromwich(model: &TimoshenkoKvModel, input: &Input, times: &[f64], terms: usize) -> Vec<f64> {
    bromwich_loop(model, THETA0, input, (0.0, 0.0), times, terms)
}

/// [`bromwich`] from `theta0`, and with a PD `u = kp (r - theta) - kd theta'` on the hub, `input`
/// then its reference `r` (`kp = kd = 0`: the open loop, `input` the motor torque). The PD is a
/// spring `kp` and a viscous damper `kd` beside the joint: `K -> K + kp + kd s`, `U = kp R + kd
/// theta_0` (`L[theta'] = s Theta - theta_0`), and `G = G_0 / (1 + K G_0)` with the arm's own
/// `G_0 = G_K / (1 - K_joint G_K)` from `transfer`'s `G_K`. The viscous `kd` adds nothing to the
/// leading term (`-kd s theta_0 / s + kd theta_0 = 0`).
fn bromwich_loop(
    model: &TimoshenkoKvModel,
    theta0: f64,
    input: &Input,
    (kp, kd): (f64, f64),
    times: &[f64],
    terms: usize,
) -> Vec<f64> {
    let closed = kp != 0.0 || kd != 0.0;
    let beta: f64 = model.root_rotation.iter().map(|b| b * b).sum::<f64>() / model.modal_mass;
    let (d, alpha) = (model.joint.damping, model.joint.order);
    // Caputo: L[D^alpha theta] = s^alpha Theta - s^(alpha - 1) theta_0, the torque's extra
    // `d s^(alpha - 1) theta_0` cancels the asymptote (then nothing is subtracted)
    let caputo = model.derivative == Derivative::Caputo;
    let lead = if caputo { 0.0 } else { d * beta };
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
        let gk = model.transfer(s)[0];
        let kj = model.joint.impedance(s);
        let r = w.map_or(Complex64::new(0.0, 0.0), |(a, w)| a * w / (s * s + w * w));
        let (g, k, u) = if closed {
            let g0 = gk / (1.0 - kj * gk);
            let k = kj + kp + kd * s;
            (g0 / (1.0 + k * g0), k, kp * r + kd * theta0)
        } else {
            (gk, kj, r)
        };
        let initial = if caputo {
            d * s.powf(alpha - 1.0) * theta0
        } else {
            Complex64::new(0.0, 0.0)
        };
        [g * (u - k * theta0 / s + initial) + lead * theta0 * (s + DECAY).powf(alpha - 3.0)]
    };
    let asymptote = |t: f64| lead * t.powf(2.0 - alpha) * (-DECAY * t).exp() / gamma(3.0 - alpha);
    fourier_inverse(f, times, DURATION, terms)
        .into_iter()
        .zip(times)
        .map(|(v, &t)| {
            if t > 0.0 {
                theta0 * (1.0 - asymptote(t)) + v[0]
            } else {
                theta0
            }
        })
        .collect()
}

fn initial(m: &TimoshenkoKvModel) -> InitialState {
    let n = m.mode_count();
    let mut q = vec![0.0; n];
    q[0] = THETA0;
    InitialState {
        q,
        dq: vec![0.0; n],
    }
}

/// The hub angle at the kept samples (every 0.02 s) of a run at step `h` with `method`.
fn hub(model: &TimoshenkoKvModel, input: &Input, method: Method, h: f64) -> Vec<f64> {
    let opts = StepOptions {
        step: h,
        duration: DURATION,
        method,
        history: HistoryMode::Fast,
        every: (0.02 / h).round() as usize,
    };
    let traj = simulate(model, input, &initial(model), &opts, &mut NoObserver).unwrap();
    traj.q.iter().map(|q| model.hub_angle(q)).collect()
}

/// `max |a - b| / theta_0`.
fn diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / THETA0
}

fn sample_times() -> Vec<f64> {
    (0..=20).map(|k| k as f64 * 0.02).collect()
}

/// The oracle in its Caputo form (`L[D^alpha theta] = s^alpha Theta - s^(alpha - 1) theta_0`,
/// the only change) at `alpha = 1` against the exact propagator, an independent answer (the
/// matrix exponential of the state space, no series), unforced from `theta_0` with the spring
/// `c = 2`: agreement to 1e-9 of `theta_0` (the exact propagator is
/// exact to round-off; the series' aliasing is 1.4e-11 of peak and its truncation is measured
/// next). Then its truncation at each `alpha < 1`, terms `5e4` against `1e5`, with and without
/// the spring, under the sine: below 1e-9 of `theta_0`.
#[test]
fn the_timoshenko_bromwich_oracle_matches_the_exact_propagator_and_converges() {
    let times = sample_times();
    let mut viscous = rl_arm(2.0, 1.0);
    viscous.derivative = Derivative::Caputo;
    let exact = hub(&viscous, &Input::None, Method::Exact, 1e-3);
    let b = bromwich(&viscous, &Input::None, &times, 100_000);
    let e = diff(&exact, &b);
    eprintln!("alpha 1: Bromwich - exact propagator {e:.2e}");
    assert!(e < 1e-9, "{e:e}");
    for alpha in [0.3, 0.5, 0.7, 0.9] {
        let mut change: f64 = 0.0;
        for c in [0.0, 2.0] {
            // the sine's run is the unforced one plus the forced part (both series share the
            // terms): its change bounds both unless they cancel
            let m = rl_arm(c, alpha);
            let (a, b) = (
                bromwich(&m, &SINE, &times, 50_000),
                bromwich(&m, &SINE, &times, 100_000),
            );
            change = change.max(diff(&a, &b));
        }
        eprintln!("alpha {alpha}: Bromwich K 5e4 -> 1e5 {change:.2e}");
        assert!(change < 1e-9, "alpha {alpha}: {change:e}");
    }
}

/// Under a sine torque from `theta_0 = 0.1`, with and without the joint spring: observed order
/// 2 of the trapezoidal stepper against the Bromwich answer at every `alpha`; and of the
/// Caputo run against the oracle's Caputo form (the Caputo stepper, unchanged, is order 2
/// (tests/physics/timoshenko_linear.rs): this validates the oracle at `alpha < 1`).
#[test]
fn timoshenko_riemann_liouville_from_a_nonzero_start_converges_at_order_two() {
    let times = sample_times();
    let mut bad = Vec::new();
    for (c, derivative) in [
        (0.0, Derivative::RiemannLiouville),
        (2.0, Derivative::RiemannLiouville),
        (2.0, Derivative::Caputo),
    ] {
        for alpha in [0.3, 0.5, 0.7, 0.9] {
            let mut model = rl_arm(c, alpha);
            model.derivative = derivative;
            let oracle = bromwich(&model, &SINE, &times, 100_000);
            let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
                .iter()
                .map(|&h| diff(&hub(&model, &SINE, Method::Trapezoidal, h), &oracle))
                .collect();
            let orders = observed_orders(&errors);
            eprintln!("timoshenko {derivative:?} c = {c}, alpha {alpha}: errors {errors:?}, orders {orders:.3?}");
            if !orders.iter().all(|o| (1.75..=2.6).contains(o)) {
                bad.push(format!(
                    "{derivative:?} c {c}, alpha {alpha}: orders {orders:?}"
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// A PD on the hub (`kp = 5`, `kd = 0.02`) following the sine reference from `theta_0`: the loop
/// closes inside the step, its law sees the true state `w + g` (`RlSingular`). Order 2 against
/// the Bromwich answer of the loop ([`bromwich_loop`]: the PD as a spring and a viscous damper).
#[test]
fn a_closed_loop_from_a_nonzero_start_converges_at_order_two() {
    use flexlink::control::Controller;
    use flexlink::integrate::timoshenko_kv::simulate_controlled;
    let times = sample_times();
    let (kp, kd) = (5.0, 0.02);
    let mut bad = Vec::new();
    for alpha in [0.5, 0.9] {
        let model = rl_arm(2.0, alpha);
        let n = model.mode_count();
        let ctl = Controller::pid(
            [kp, 0.0, kd, 0.0, 0.0],
            &model.root_rotation,
            &model.tip_displacement,
            model.length,
            &vec![0.0; n],
            None,
            None,
        );
        let oracle = bromwich_loop(&model, THETA0, &SINE, (kp, kd), &times, 100_000);
        let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
            .iter()
            .map(|&h| {
                let opts = StepOptions {
                    step: h,
                    duration: DURATION,
                    method: Method::Trapezoidal,
                    history: HistoryMode::Fast,
                    every: (0.02 / h).round() as usize,
                };
                let (traj, _) = simulate_controlled(
                    &model,
                    &ctl,
                    &SINE,
                    &Input::None,
                    &initial(&model),
                    &opts,
                    &mut NoObserver,
                )
                .unwrap();
                let th: Vec<f64> = traj.q.iter().map(|q| model.hub_angle(q)).collect();
                diff(&th, &oracle)
            })
            .collect();
        let orders = observed_orders(&errors);
        eprintln!("timoshenko RL PD loop, alpha {alpha}: errors {errors:?}, orders {orders:.3?}");
        if !orders.iter().all(|o| (1.75..=2.6).contains(o)) {
            bad.push(format!("alpha {alpha}: orders {orders:?}"));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// `max |theta / eps - oracle| / theta_0` of the nonlinear (rotating-frame) stepper in the
/// small-motion limit (`theta_0` and the torque scaled by `eps`), at each step of `steps`,
/// against the Bromwich answer of the linear modal model of the same modes under `derivative`.
fn nonlinear_errors(alpha: f64, derivative: Derivative, eps: f64, steps: &[f64]) -> Vec<f64> {
    nonlinear_loop_errors(alpha, derivative, eps, (0.0, 0.0, 0.0), steps)
}

/// [`nonlinear_errors`] with a PD `u = kp (r - theta) - kd theta'` on the hub and a motor's
/// back-EMF `-dv theta'` (`Controller::hub_damping`; all 0: the open loop), the sine the PD's
/// reference `r` (scaled by `eps`), against [`bromwich_loop`] with the damping `kd + dv` (the
/// back-EMF is a viscous hub damper, as the PD's `kd`).
fn nonlinear_loop_errors(
    alpha: f64,
    derivative: Derivative,
    eps: f64,
    (kp, kd, dv): (f64, f64, f64),
    steps: &[f64],
) -> Vec<f64> {
    use crate::rotating::template_arm;
    use flexlink::beam::Theory;
    use flexlink::control::Controller;
    use flexlink::integrate::nonlinear::{
        simulate_pinned_controlled, simulate_pinned_nonlinear, RotatingInitial,
    };
    use flexlink::model::rotating::RotatingModel;
    let times = sample_times();
    let set = modes::solve_exact(&template_arm(Theory::Timoshenko), 3, 0.0).unwrap();
    let p = rl_parameters(alpha, derivative);
    let joint = joint(p.joint_stiffness, p.joint_damping, alpha);
    let linear =
        TimoshenkoKvModel::new(&set, p.kelvin_voigt, p.air_damping, joint, derivative).unwrap();
    let oracle = bromwich_loop(&linear, THETA0, &SINE, (kp, kd + dv), &times, 100_000);
    let model = RotatingModel::new(&set, &p).unwrap();
    let closed = kp != 0.0 || kd != 0.0 || dv != 0.0;
    let hub: Vec<f64> = std::iter::once(1.0)
        .chain(model.root_rotation.iter().copied())
        .collect();
    let zeros = vec![0.0; hub.len()];
    let ctl = Controller {
        hub_damping: dv,
        ..Controller::pid(
            [kp, 0.0, kd, 0.0, 0.0],
            &hub,
            &zeros,
            0.0,
            &zeros,
            None,
            None,
        )
    };
    let torque = Input::Sine {
        amplitude: 0.05 * eps,
        start: 0.0,
        frequency: 3.0,
    };
    let nf = set.modes.len() - 1;
    let init = RotatingInitial {
        frame_angle: THETA0 * eps,
        ..RotatingInitial::at_rest(nf)
    };
    steps
        .iter()
        .map(|&h| {
            let o = StepOptions {
                step: h,
                duration: DURATION,
                method: Method::ImplicitMidpoint,
                history: HistoryMode::Fast,
                every: (0.02 / h).round() as usize,
            };
            let t = if closed {
                simulate_pinned_controlled(
                    &model,
                    &ctl,
                    &torque,
                    &Input::None,
                    &init,
                    &o,
                    &mut NoObserver,
                )
                .unwrap()
                .0
            } else {
                simulate_pinned_nonlinear(&model, &torque, &init, o, &mut NoObserver).unwrap()
            };
            let th: Vec<f64> = t.hub_angle.iter().map(|x| x / eps).collect();
            diff(&th, &oracle)
        })
        .collect()
}

/// The nonlinear (rotating-frame) stepper with the fractional damper under Riemann-Liouville
/// from `theta_0 != 0` (src/integrate/nonlinear/damper.rs, `RlSingular`: the singular response
/// subtracted), in the small-motion limit (`eps = 1e-3`; the rotating-frame terms are `O(eps)`
/// of the linear ones: at `eps = 1e-5` the errors agree to 1e-9 of `theta_0`) against the
/// Bromwich answer of the linear modal model of the same modes: observed order 2 at every
/// `alpha` (in [1.75, 2.6] as above). The steps start at `2.5e-4`: at `1e-3 .. 2.5e-4` this
/// arm's Caputo run, order 2 and unchanged, is itself pre-asymptotic (measured orders 1.55,
/// 1.38 at alpha 0.5, 0.7 for its first pair). Measured: 2.04, 2.01 / 2.03, 2.01 / 1.99, 1.99
/// / 2.05, 2.02 at alpha 0.3 / 0.5 / 0.7 / 0.9 (stepping the singular term gave 1.28, 1.41 at
/// 0.9); the Caputo runs at these steps are asserted too (1.98 .. 2.00), validating the oracle
/// for this arm. The oracle's error (below 1e-9 of `theta_0`) is 1e-4 of the finest error.
#[test]
fn the_nonlinear_damper_from_a_nonzero_start_converges_at_order_two() {
    let mut bad = Vec::new();
    for derivative in [Derivative::RiemannLiouville, Derivative::Caputo] {
        for alpha in [0.3, 0.5, 0.7, 0.9] {
            let errors = nonlinear_errors(alpha, derivative, 1e-3, &[2.5e-4, 1.25e-4, 6.25e-5]);
            let orders = observed_orders(&errors);
            eprintln!(
                "nonlinear {derivative:?}, alpha {alpha}: errors {errors:?}, orders {orders:.3?}"
            );
            if !orders.iter().all(|o| (1.75..=2.6).contains(o)) {
                bad.push(format!("{derivative:?}, alpha {alpha}: orders {orders:?}"));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The order at finer steps: four halvings from `h = 1e-3` to `6.25e-5` at alpha = 0.7 and 0.9
/// with the spring, where `2 - alpha` would show as a drift of the observed order towards 1.3
/// and 1.1 (measured: 2.21, 2.08, 2.02, 2.01 and 1.98, 1.98, 2.00, 2.00). The oracle's error
/// (1.4e-10 of `theta_0`) stays below 1e-5 of the finest error (1.8e-5).
#[test]
fn timoshenko_riemann_liouville_order_holds_at_finer_steps() {
    let times = sample_times();
    for alpha in [0.7, 0.9] {
        let model = rl_arm(2.0, alpha);
        let oracle = bromwich(&model, &SINE, &times, 100_000);
        let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5]
            .iter()
            .map(|&h| diff(&hub(&model, &SINE, Method::Trapezoidal, h), &oracle))
            .collect();
        let orders = observed_orders(&errors);
        eprintln!("finer steps, alpha {alpha}: errors {errors:?}, orders {orders:.3?}");
        for o in orders {
            assert!((1.75..=2.6).contains(&o), "alpha {alpha}: order {o}");
        }
    }
}

/// A large motion of the nonlinear model under Riemann-Liouville from `theta_0 = 0.5` rad with
/// a frame rate `1` rad/s and a deflected start (`delta_1 = 1e-3`: the centrifugal terms `R_2` of
/// `RlSingular`), under a sine torque of 0.5 N m: the successive differences of the hub angle and
/// the tip deflection (max over the kept samples) at `h = 5e-4 .. 6.25e-5` fall at order 2
/// (the ratios of successive pairs, in [1.75, 2.6] as above) at alpha 0.5 and 0.9. Without an
/// exact answer for the nonlinear motion this is a self-convergence check: the limit is taken
/// to be what the halvings converge to.
#[test]
fn a_large_nonlinear_motion_from_a_nonzero_start_self_converges_at_order_two() {
    use crate::rotating::template_arm;
    use flexlink::beam::Theory;
    use flexlink::integrate::nonlinear::simulate_pinned_nonlinear;
    use flexlink::model::rotating::RotatingModel;
    let set = modes::solve_exact(&template_arm(Theory::Timoshenko), 3, 0.0).unwrap();
    for alpha in [0.5, 0.9] {
        let p = rl_parameters(alpha, Derivative::RiemannLiouville);
        let model = RotatingModel::new(&set, &p).unwrap();
        let torque = Input::Sine {
            amplitude: 0.5,
            start: 0.0,
            frequency: 3.0,
        };
        let init = deflected_start(set.modes.len() - 1);
        let runs: Vec<[Vec<f64>; 2]> = [5e-4, 2.5e-4, 1.25e-4, 6.25e-5]
            .iter()
            .map(|&h| {
                let o = StepOptions {
                    step: h,
                    duration: DURATION,
                    method: Method::ImplicitMidpoint,
                    history: HistoryMode::Fast,
                    every: (0.02 / h).round() as usize,
                };
                let t =
                    simulate_pinned_nonlinear(&model, &torque, &init, o, &mut NoObserver).unwrap();
                [t.hub_angle, t.tip_deflection]
            })
            .collect();
        assert_large_motion_orders(&format!("large RL motion, alpha {alpha}"), &runs);
    }
}

/// A PD on the hub (`kp = 5`) of the nonlinear model from `theta_0 != 0` under
/// Riemann-Liouville, and a motor's back-EMF `d_v` (a viscous hub damper), in the small-motion
/// limit (`eps = 1e-3`) against the Bromwich answer of the linear loop ([`bromwich_loop`]) at
/// `h = 2.5e-4 .. 3.125e-5`: the loop's rate feedback on the subtracted response is a known
/// `t^(1 - alpha)` torque integrated exactly over each step (`RlSingular`, `R_3`), order 2 (in
/// [1.75, 2.6] as above). Left to the midpoint it gave `2 - alpha`: 1.16, 1.11, 1.11 at alpha
/// 0.9, `kd = 2` (1.23 at the finest pair with `kd = 0.5`; `kd = 0.02` hides it at these steps:
/// 2.04, 2.01, 2.00). Measured with it: 2.22, 2.06, 2.01 at alpha 0.9, `kd = 2`. The Caputo runs
/// at the largest rate gains are asserted too, validating the oracle for those loops.
#[test]
fn a_nonlinear_closed_loop_from_a_nonzero_start_converges_at_order_two() {
    let rl = Derivative::RiemannLiouville;
    let mut bad = Vec::new();
    for (derivative, alpha, kd, dv) in [
        (rl, 0.5, 0.02, 0.0),
        (rl, 0.9, 0.02, 0.0),
        (rl, 0.5, 2.0, 0.0),
        (rl, 0.9, 2.0, 0.0),
        (rl, 0.9, 0.0, 2.0),
        (Derivative::Caputo, 0.9, 2.0, 0.0),
        (Derivative::Caputo, 0.9, 0.0, 2.0),
    ] {
        let errors = nonlinear_loop_errors(
            alpha,
            derivative,
            1e-3,
            (5.0, kd, dv),
            &[2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5],
        );
        let orders = observed_orders(&errors);
        let case = format!("{derivative:?}, alpha {alpha}, kd {kd}, back-EMF {dv}");
        eprintln!("nonlinear PD loop, {case}: errors {errors:?}, orders {orders:.3?}");
        if !orders.iter().all(|o| (1.75..=2.6).contains(o)) {
            bad.push(format!("{case}: orders {orders:?}"));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// A large motion of the nonlinear model's PD loop (`kp = 5`, `kd = 2`, following the sine
/// reference of 0.5 rad) under Riemann-Liouville from `theta_0 = 0.5` rad, frame rate 1 rad/s,
/// deflected start (`delta_1 = 1e-3`): the successive differences of the hub angle and the tip
/// deflection at `h = 2.5e-4 .. 3.125e-5` fall at order 2 (in [1.75, 2.6] as above) at alpha
/// 0.5 and 0.9: measured 2.01, 2.01 / 1.99, 2.00 and 2.26, 2.10 / 2.27, 2.09 (hub / tip; from
/// `h = 5e-4` the first pair is pre-asymptotic at alpha 0.5, 1.73 / 1.51, and 2.38 / 2.36 at 0.9:
/// falling towards 2, not towards `2 - alpha`). With `R_3` left to the midpoint the hub angle
/// gave 1.49, 1.28 at alpha 0.9. A self-convergence check, as the open-loop one above.
#[test]
fn a_large_nonlinear_closed_loop_from_a_nonzero_start_self_converges_at_order_two() {
    use crate::rotating::template_arm;
    use flexlink::beam::Theory;
    use flexlink::control::Controller;
    use flexlink::integrate::nonlinear::simulate_pinned_controlled;
    use flexlink::model::rotating::RotatingModel;
    let set = modes::solve_exact(&template_arm(Theory::Timoshenko), 3, 0.0).unwrap();
    for alpha in [0.5, 0.9] {
        let p = rl_parameters(alpha, Derivative::RiemannLiouville);
        let model = RotatingModel::new(&set, &p).unwrap();
        let hub: Vec<f64> = std::iter::once(1.0)
            .chain(model.root_rotation.iter().copied())
            .collect();
        let zeros = vec![0.0; hub.len()];
        let ctl = Controller::pid(
            [5.0, 0.0, 2.0, 0.0, 0.0],
            &hub,
            &zeros,
            0.0,
            &zeros,
            None,
            None,
        );
        let reference = Input::Sine {
            amplitude: 0.5,
            start: 0.0,
            frequency: 3.0,
        };
        let init = deflected_start(set.modes.len() - 1);
        let runs: Vec<[Vec<f64>; 2]> = [2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5]
            .iter()
            .map(|&h| {
                let o = StepOptions {
                    step: h,
                    duration: DURATION,
                    method: Method::ImplicitMidpoint,
                    history: HistoryMode::Fast,
                    every: (0.02 / h).round() as usize,
                };
                let (t, _) = simulate_pinned_controlled(
                    &model,
                    &ctl,
                    &reference,
                    &Input::None,
                    &init,
                    &o,
                    &mut NoObserver,
                )
                .unwrap();
                [t.hub_angle, t.tip_deflection]
            })
            .collect();
        assert_large_motion_orders(&format!("large RL PD loop, alpha {alpha}"), &runs);
    }
}

/// The rotating-frame parameters of the nonlinear RL checks: the template arm's Kelvin-Voigt
/// link (`K_D = 7.15e6`), air damping 0.3, the joint `c = 2`, `d = 0.5` at order `alpha` under
/// `derivative`, geometric stiffening on (`rotating::params`).
fn rl_parameters(
    alpha: f64,
    derivative: Derivative,
) -> flexlink::model::rotating::RotatingParameters {
    flexlink::model::rotating::RotatingParameters {
        joint_order: alpha,
        derivative,
        ..crate::rotating::params(7.15e6, 0.3, 2.0, 0.5, true)
    }
}

/// The start of the large-motion checks: frame at 0.5 rad turning at 1 rad/s, the first of the
/// `nf` flexible coordinates deflected by `1e-3` (the centrifugal terms `R_2` of `RlSingular`).
fn deflected_start(nf: usize) -> flexlink::integrate::nonlinear::RotatingInitial {
    let mut delta = vec![0.0; nf];
    delta[0] = 1e-3;
    flexlink::integrate::nonlinear::RotatingInitial {
        frame_angle: 0.5,
        frame_rate: 1.0,
        delta,
        delta_rate: vec![0.0; nf],
    }
}

/// The self-convergence check of the large motions: the successive differences (max over the
/// kept samples, absolute) of the hub angle and the tip deflection (`runs[k]`, at the `k`-th
/// halved step) fall at order 2, each observed order in [1.75, 2.6] (the band above:
/// `2.175 +- 0.425`, [`crate::common::orders::assert_orders`]).
fn assert_large_motion_orders(label: &str, runs: &[[Vec<f64>; 2]]) {
    for (i, name) in ["hub angle", "tip deflection"].iter().enumerate() {
        let d: Vec<f64> = runs
            .windows(2)
            .map(|w| {
                w[0][i]
                    .iter()
                    .zip(&w[1][i])
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        crate::common::orders::assert_orders(&d, 2.175, 0.425, &format!("{label}, {name}"));
    }
}
