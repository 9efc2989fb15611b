//! The rotating-frame model of timoshenko-kv (MODEL.md section 3) against answers computed
//! another way: the linear model's matrix exponential (small-motion limit), the invariants of
//! the undamped motion, the rotating-cantilever frequencies of the literature, and the
//! quasi-static and exponential-growth solutions of the spin-up.

use crate::common::links::unit_link;
use flexlink::beam::{Link, RootBoundary, Theory};
use flexlink::build::simulate_scenario;
use flexlink::fractional::HistoryMode;
use flexlink::integrate::nonlinear::{
    simulate_clamped, simulate_pinned_nonlinear, RotatingInitial, RotatingTrajectory,
};
use flexlink::integrate::NoObserver;
use flexlink::integrate::{Method, StepOptions};
use flexlink::model::input::Input;
use flexlink::model::rotating::{spinning_frequencies, RotatingModel, RotatingParameters};
use flexlink::modes::integrals::ModalIntegrals;
use flexlink::modes::{solve_exact, ModeSet};
use nalgebra::{DMatrix, DVector};

/// The unit clamped Euler-Bernoulli cantilever (`L = rho A = E I = 1`).
fn unit_cantilever() -> Link {
    Link {
        shear_modulus: f64::INFINITY,
        shear_coefficient: 5.0 / 6.0,
        ..unit_link(Theory::EulerBernoulli, RootBoundary::Clamped, 1.0, 1.0)
    }
}

/// The arm of scenarios/template-timoshenko-kv.toml (steel 0.5 m, 20 x 5 mm, hub and tip).
pub(crate) fn template_arm(theory: Theory) -> Link {
    Link {
        length: 0.5,
        density: 7850.0,
        youngs_modulus: 200e9,
        area: 0.02 * 0.005,
        second_moment: 0.02 * 0.005f64.powi(3) / 12.0,
        shear_modulus: 77e9,
        shear_coefficient: 0.85,
        theory,
        hub_inertia: 0.002,
        tip_mass: 0.1,
        tip_inertia: 1e-5,
        root: RootBoundary::Pinned,
    }
}

/// The Kane-Ryan-Banerjee / Wu-Haug slewing beam of scenarios/spin-up.toml.
fn spin_up_beam() -> Link {
    Link {
        length: 8.0,
        density: 2766.67,
        youngs_modulus: 68.952e9,
        area: 7.2968e-5,
        second_moment: 8.2189e-9,
        shear_modulus: 26.0e9,
        shear_coefficient: 5.0 / 6.0,
        theory: Theory::EulerBernoulli,
        hub_inertia: 0.0,
        tip_mass: 0.0,
        tip_inertia: 0.0,
        root: RootBoundary::Clamped,
    }
}

pub(crate) fn params(kd: f64, ca: f64, c: f64, d: f64, stiffening: bool) -> RotatingParameters {
    RotatingParameters {
        kelvin_voigt: kd,
        air_damping: ca,
        joint_stiffness: c,
        joint_damping: d,
        joint_order: 1.0,
        derivative: flexlink::joint::Derivative::Caputo,
        geometric_stiffening: stiffening,
        nonlinear: true,
    }
}

pub(crate) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The linear model of MODEL.md section 3 over all modes (rigid first),
/// `J q'' + H q' + J W2 q = Psi(0) (tau - c theta - d theta')` with constant `tau`, advanced by
/// the matrix exponential of the augmented system `[q, q', tau]`; returns `(theta, w(L))` at
/// `t = k dt`, `k = 0..=count`.
fn linear_reference(
    set: &ModeSet,
    p: &RotatingParameters,
    tau: f64,
    dt: f64,
    count: usize,
) -> Vec<(f64, f64)> {
    let n = set.modes.len();
    let j = set.modal_mass;
    let ints = ModalIntegrals::new(set);
    let h = ints.curvature_matrix() * (p.kelvin_voigt * set.link.second_moment)
        + ints.displacement_matrix() * p.air_damping;
    let a = DVector::from_iterator(n, set.modes.iter().map(|m| m.root_rotation()));
    let tip = DVector::from_iterator(
        n,
        set.modes.iter().map(|m| m.shape.eval(set.link.length).phi),
    );
    let dim = 2 * n + 1;
    let mut sys = DMatrix::zeros(dim, dim);
    for i in 0..n {
        sys[(i, n + i)] = 1.0;
        for k in 0..n {
            let w2 = if i == k {
                set.modes[i].omega.powi(2)
            } else {
                0.0
            };
            sys[(n + i, k)] = -w2 - p.joint_stiffness * a[i] * a[k] / j;
            sys[(n + i, n + k)] = -(h[(i, k)] + p.joint_damping * a[i] * a[k]) / j;
        }
        sys[(n + i, 2 * n)] = a[i] / j;
    }
    let step = (sys * dt).exp();
    let mut x = DVector::zeros(dim);
    x[2 * n] = tau;
    let mut out = Vec::with_capacity(count + 1);
    for _ in 0..=count {
        let q = x.rows(0, n);
        out.push((a.dot(&q), tip.dot(&q)));
        x = &step * x;
    }
    out
}

/// Small motion: the nonlinear pinned model equals the linear one. A torque step of 1e-6 N m
/// gives hub angles ~1e-7 rad, so the rotating-frame terms (quadratic in the motion) are ~1e-7
/// of the linear ones, far below the implicit midpoint error `C h^2`. The test checks that the
/// difference from the exact linear response converges at order 2: halving `h` divides it by
/// 4 (within [3.5, 4.5]: the next error term is `O(h^4)`, and `omega_n h <= 0.3` keeps it
/// below 10 % of the leading one), and that it is small. Kelvin-Voigt, air damping, a joint
/// spring and damper are on; Timoshenko and Euler-Bernoulli links.
#[test]
fn small_motion_limit_is_the_linear_model() {
    for theory in [Theory::Timoshenko, Theory::EulerBernoulli] {
        let set = solve_exact(&template_arm(theory), 3, 0.0).unwrap();
        let p = params(2e7, 0.5, 5.0, 0.05, true);
        let model = RotatingModel::new(&set, &p).unwrap();
        let tau = 1e-6;
        let duration = 0.1;
        let mut errs = Vec::new();
        for h in [1e-4f64, 5e-5] {
            let steps = (duration / h).round() as usize;
            let every = steps / 50;
            let reference = linear_reference(&set, &p, tau, h * every as f64, 50);
            let traj = simulate_pinned_nonlinear(
                &model,
                &Input::Step {
                    amplitude: tau,
                    start: 0.0,
                },
                &RotatingInitial::at_rest(3),
                StepOptions {
                    method: Method::ImplicitMidpoint,
                    history: HistoryMode::Fast,
                    step: h,
                    duration,
                    every,
                },
                &mut NoObserver,
            )
            .unwrap();
            assert_eq!(traj.time.len(), 51);
            let peak_theta = max_abs(&traj.hub_angle);
            let peak_tip = max_abs(&traj.tip_position);
            let mut err: f64 = 0.0;
            for (k, (th, w)) in reference.iter().enumerate() {
                err = err
                    .max((traj.hub_angle[k] - th).abs() / peak_theta)
                    .max((traj.tip_position[k] - w).abs() / peak_tip);
            }
            println!(
                "{theory:?} h = {h:e}: relative error {err:.3e} (peak theta {peak_theta:.3e})"
            );
            errs.push(err);
        }
        let ratio = errs[0] / errs[1];
        assert!(
            (3.5..=4.5).contains(&ratio),
            "{theory:?}: order ratio {ratio}"
        );
        // Phase error of the midpoint rule on a mode: omega^3 h^2 t / 12; the response is
        // mostly the rigid and first flexible mode, and the observed 1e-5 at h = 5e-5 sits
        // well inside 1e-4.
        assert!(errs[1] < 1e-4, "{theory:?}: {errs:?}");
    }
}

/// Pinned, undamped, unforced, free joint, spinning at 0.6 omega_1 with a deflected link
/// (tip ~1 % of L): the implicit midpoint rule is symplectic in the canonical state
/// `(eta, delta, p, J delta')`, so the energy error is `O(h^2)` and bounded (no drift): halving
/// `h` divides the largest deviation by 4 (ratio in [3, 5]: the deviation oscillates, its
/// maximum over the run is sampled at 1/10 of the period of mode 1 and the Newton tolerance
/// 1e-12 is far below it) and the deviation in the second half of the run is no larger
/// than 1.5 x the first half's. Angular momentum `p` is a linear invariant, conserved by any
/// Runge-Kutta method to round-off: relative deviation below 1e-12 over 2000 steps (each step
/// adds `~eps |p|`). With Kelvin-Voigt damping on (internal, no torque on the hub) the angular
/// momentum is still conserved and the energy decreases.
#[test]
fn free_joint_conserves_energy_and_angular_momentum() {
    let set = solve_exact(&template_arm(Theory::Timoshenko), 3, 0.0).unwrap();
    let omega1 = set.modes[1].omega;
    let period = 2.0 * std::f64::consts::PI / omega1;
    for kd in [0.0, 2e7] {
        let model = RotatingModel::new(&set, &params(kd, 0.0, 0.0, 0.0, true)).unwrap();
        // delta_1 such that Phi_1(L) delta_1 = 0.005 m.
        let phi1 = model.tip_displacement[0];
        let init = RotatingInitial {
            frame_angle: 0.0,
            frame_rate: 0.6 * omega1,
            delta: vec![0.005 / phi1, 0.0, 0.0],
            delta_rate: vec![0.0, 0.3 * omega1 * 0.001 / phi1, 0.0],
        };
        let duration = 20.0 * period;
        let mut devs = Vec::new();
        for h in [period / 100.0, period / 200.0] {
            let steps = (duration / h).round() as usize;
            let traj = simulate_pinned_nonlinear(
                &model,
                &Input::None,
                &init,
                StepOptions {
                    method: Method::ImplicitMidpoint,
                    history: HistoryMode::Fast,
                    step: h,
                    duration: steps as f64 * h,
                    every: steps / 200,
                },
                &mut NoObserver,
            )
            .unwrap();
            let (e0, p0) = (traj.energy[0], traj.angular_momentum[0]);
            let dp = traj
                .angular_momentum
                .iter()
                .map(|p| (p - p0).abs())
                .fold(0.0, f64::max);
            assert!(
                dp <= 1e-12 * p0.abs(),
                "kd {kd}: angular momentum moved by {dp} of {p0}"
            );
            if kd > 0.0 {
                let last = *traj.energy.last().unwrap();
                assert!(
                    last < 0.999 * e0,
                    "Kelvin-Voigt damping must dissipate: {e0} -> {last}"
                );
                return;
            }
            let half = traj.energy.len() / 2;
            let dev = |s: &[f64]| s.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max) / e0;
            let (first, second) = (dev(&traj.energy[..half]), dev(&traj.energy[half..]));
            println!(
                "h = T1/{:.0}: energy deviation {first:.3e} / {second:.3e}",
                period / h
            );
            assert!(
                second <= 1.5 * first,
                "energy drifts: {first:e} then {second:e}"
            );
            devs.push(first.max(second));
        }
        let ratio = devs[0] / devs[1];
        assert!(
            (3.0..=5.0).contains(&ratio),
            "energy error order: ratio {ratio}, {devs:?}"
        );
    }
}

/// Rotating cantilever (clamped-free EB, no hub or tip), `gamma = Omega sqrt(rho A L^4/(EI))`,
/// first in-plane frequency parameter `omega sqrt(rho A L^4/(EI))` (issue 5; the chordwise
/// values: the flapwise ones of Wright et al. 1982 with `-Omega^2` softening). The unit beam
/// makes `gamma = Omega` and the parameter = `omega`. Rayleigh-Ritz on nested sets of
/// non-rotating modes: every value is an upper bound and decreases with the mode count
/// (checked to 1e-12); with 32 modes the truncation error is below `2 (f_16 - f_32)` (the
/// observed rate is ~n^-4.6, so `f_32 - f_inf ~ 0.05 (f_16 - f_32)`), and the table is rounded
/// to 4 decimals: `|f_32 - table| <= 5e-5 + 2 (f_16 - f_32)`. Without `K_g`, `M_w = J I` and
/// `omega^2 = omega_1^2 - Omega^2` exactly; unstable above `gamma = 3.5160`.
#[test]
fn rotating_cantilever_frequencies() {
    let sets: Vec<_> = [4, 8, 16, 32]
        .iter()
        .map(|&n| solve_exact(&unit_cantilever(), n, 0.0).unwrap())
        .collect();
    for (gamma, table) in [
        (0.0, 3.5160),
        (1.0, 3.5432),
        (2.0, 3.6218),
        (5.0, 4.0739),
        (10.0, 5.0490),
    ] {
        let f: Vec<f64> = sets
            .iter()
            .map(|s| spinning_frequencies(s, gamma, true).unwrap()[0])
            .collect();
        println!("gamma {gamma:4}: n = 4, 8, 16, 32 -> {f:.7?} (table {table})");
        for w in f.windows(2) {
            assert!(w[1] <= w[0] + 1e-12, "gamma {gamma}: not monotone {f:?}");
        }
        let tol = 5e-5 + 2.0 * (f[2] - f[3]);
        assert!(
            (f[3] - table).abs() <= tol,
            "gamma {gamma}: {} vs {table} (tol {tol:e})",
            f[3]
        );
    }
    for (gamma, table) in [(1.0, 3.3708), (2.0, 2.8918)] {
        let f = spinning_frequencies(&sets[0], gamma, false).unwrap()[0];
        assert!(
            (f - table).abs() <= 5e-5,
            "no K_g, gamma {gamma}: {f} vs {table}"
        );
    }
    assert!(spinning_frequencies(&sets[0], 3.51, false).unwrap()[0] > 0.0);
    assert!(spinning_frequencies(&sets[0], 3.52, false).unwrap()[0].is_nan());
    // With K_g the link stays stable at any rate.
    assert!(spinning_frequencies(&sets[0], 50.0, true).unwrap()[0] > 0.0);
}

fn spin_up(
    modes: usize,
    stiffening: bool,
    step: f64,
    duration: f64,
) -> (RotatingModel, RotatingTrajectory) {
    let set = solve_exact(&spin_up_beam(), modes, 0.0).unwrap();
    let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.0, 0.0, stiffening)).unwrap();
    let traj = simulate_clamped(
        &model,
        &Input::SpinUp {
            rate: 4.0,
            ramp_time: 15.0,
            start: 0.0,
        },
        &RotatingInitial::at_rest(modes),
        StepOptions {
            method: Method::ImplicitMidpoint,
            history: HistoryMode::Fast,
            step,
            duration,
            every: 1,
        },
        &mut NoObserver,
    )
    .unwrap();
    (model, traj)
}

/// Spin-up of the Kane-Ryan-Banerjee / Wu-Haug beam to 4 rad/s in 15 s, with `K_g`. The ramp
/// is slow against the first mode (ramp frequency `2 pi/T = 0.42` rad/s, first mode >= 2.9
/// rad/s): a one-mode oscillator forced by `theta'' = (W/T)(1 - cos(2 pi t/T))` from rest
/// follows the quasi-static solution `delta_qs = -(J W2 - theta'^2 M_e)^{-1} theta'' r` to within
/// `(omega_r/omega_1)^2 ~ 2 %` of its peak, and is left after the ramp with a free vibration
/// of that relative size. Tolerances: the peak within 5 % of the quasi-static peak, and after
/// the ramp (15-30 s, where `delta_qs = 0`) within 5 % of the peak.
#[test]
fn spin_up_with_stiffening_stays_bounded_and_settles() {
    let (model, traj) = spin_up(4, true, 0.01, 30.0);
    let j = model.modal_mass;
    let input = Input::SpinUp {
        rate: 4.0,
        ramp_time: 15.0,
        start: 0.0,
    };
    let mut qs_peak: f64 = 0.0;
    for &t in &traj.time {
        let th = input.value_and_derivatives(t);
        let k = DMatrix::from_diagonal(&(&model.omega_squared * j))
            - &model.effective_centrifugal * (th[1] * th[1]);
        let delta = k.lu().solve(&(&model.coupling * -th[2])).unwrap();
        qs_peak = qs_peak.max(model.frame_tip_deflection(&delta).abs());
    }
    // At rest (theta' = 0) the quasi-static tip deflection per unit theta'' is the cantilever
    // under the triangular load rho A x: 11 rho A L^5 / (120 E I) (beam tables).
    let k0 = DMatrix::from_diagonal(&(&model.omega_squared * j));
    let static_tip = model.frame_tip_deflection(&k0.lu().solve(&model.coupling).unwrap());
    let beam = spin_up_beam();
    let closed =
        11.0 * beam.mass_per_length() * beam.length.powi(5) / (120.0 * beam.flexural_rigidity());
    println!("static tip per unit theta'': 4 modes {static_tip:.6} m, closed form {closed:.6} m");
    // Modal truncation of a static response: the 4-mode remainder is the sum over i > 4 of
    // r_i Phi_i(L) / (J omega_i^2), terms falling like (lambda_i L)^-4 ~ 1e-4 of the first.
    assert!((static_tip - closed).abs() <= 1e-3 * closed);
    let w = &traj.frame_tip_deflection;
    let peak = max_abs(w);
    let ramp_end = traj.time.iter().position(|&t| t >= 15.0).unwrap();
    let after = max_abs(&w[ramp_end..]);
    let tau_peak = max_abs(&traj.motor_torque);
    println!("with K_g: peak {peak:.4} m (quasi-static {qs_peak:.4} m), after ramp {after:.2e} m, peak torque {tau_peak:.3} N m");
    assert!(
        (peak - qs_peak).abs() <= 0.05 * qs_peak,
        "{peak} vs {qs_peak}"
    );
    assert!(after <= 0.05 * peak, "{after} after the ramp, peak {peak}");
    // Deflection lags behind the spin: negative (opposite to the rotation) during the ramp.
    let min = w.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min < -0.9 * peak);
}

/// Without `K_g` the same spin-up diverges once `theta'` passes the first frequency
/// `omega_1 = 2.911` rad/s: at the constant rate `W = 4` after the ramp, `M_w = J I` (EB, no
/// tip) decouples the modes and the first grows like `exp(sigma t)`,
/// `sigma = sqrt(W^2 - omega_1^2)`. The log-slope of `|w(L)|` over 20-30 s must match `sigma`
/// to 1 % (the decaying `exp(-sigma t)` part is `exp(-2 sigma 5) ~ 1e-12` of it by then and the
/// stable modes are bounded, so the slope is `sigma` up to the midpoint rule's `O(h^2)`).
#[test]
fn spin_up_without_stiffening_grows_exponentially() {
    let (model, traj) = spin_up(3, false, 0.01, 30.0);
    let omega1 = (model.omega_squared[0]).sqrt();
    let sigma = (16.0 - omega1 * omega1).sqrt();
    let at = |t: f64| {
        let k = traj.time.iter().position(|&x| x >= t - 1e-9).unwrap();
        traj.frame_tip_deflection[k].abs()
    };
    let slope = (at(30.0).ln() - at(20.0).ln()) / 10.0;
    println!("without K_g: omega_1 {omega1:.4}, |w| at 15 s {:.3e} m, at 30 s {:.3e} m, growth {slope:.4} vs sigma {sigma:.4}", at(15.0), at(30.0));
    assert!((slope - sigma).abs() <= 0.01 * sigma, "{slope} vs {sigma}");
    assert!(at(30.0) > 1e3 * at(15.0));
}

/// scenarios/spin-up.toml loads, and the scenario constructors build the same run as the
/// hand-built one of [`spin_up_with_stiffening_stays_bounded_and_settles`] (same modes, step
/// and input: identical numbers).
#[test]
fn spin_up_scenario_runs() {
    use flexlink::scenario::{load, Source};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/spin-up.toml");
    let scn = load(&Source::read(&path).unwrap(), &[]).unwrap();
    let set = solve_exact(&scn.link(), scn.modes.count, 0.0).unwrap();
    let traj = simulate_scenario(&scn, &set, &mut NoObserver).unwrap();
    let (_, reference) = spin_up(4, true, 0.01, 30.0);
    assert_eq!(traj.time.len(), 3001);
    let peak = max_abs(&traj.frame_tip_deflection);
    assert!((peak - max_abs(&reference.frame_tip_deflection)).abs() <= 1e-12 * peak);

    // Without K_g and run long enough the growth exp(2.74 t) overflows: the run fails with
    // the time and the advice to turn the stiffening on.
    let scn = load(
        &Source::read(&path).unwrap(),
        &[
            "simulation.geometric_stiffening=false".into(),
            "simulation.duration=300.0".into(),
        ],
    )
    .unwrap();
    let err = simulate_scenario(&scn, &set, &mut NoObserver).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("geometric_stiffening on"), "{msg}");
    match err {
        // ln(f64::MAX) / 2.74 ~ 260 s: the state overflows between 200 and 300 s.
        flexlink::integrate::SimulationError::Failed { time, .. } => {
            assert!((200.0..300.0).contains(&time), "{time}")
        }
        e => panic!("{e}"),
    }

    // A fractional joint damper is refused with the key and the way out.
    let scn = load(
        &Source::read(&path).unwrap(),
        &["joint.damping=0.1".into(), "joint.order=0.5".into()],
    )
    .unwrap();
    let msg = simulate_scenario(&scn, &set, &mut NoObserver)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("joint.order") && msg.contains("linear"),
        "{msg}"
    );
}

/// The time stepper against the eigenvalues: the clamped link spinning at the constant rate
/// `Omega = 3 omega_1` with `K_g`, started on the first eigenvector of `(J W2 - Omega^2 M_e, J)`,
/// oscillates at the first spinning frequency. Measured from 20 periods of up-crossings of the
/// first eigen-coordinate, located by linear interpolation; the midpoint rule's frequency is
/// `(2/h) atan(omega h/2)`, low by `(omega h)^2 / 12 = 8.2e-5` relative for `omega h = 0.031`
/// (200 steps per period); the interpolation error of a crossing, `< (omega h)^2 / 8` of a
/// step, adds `< 1e-6` over 20 periods; tolerance 1.2e-4 relative.
#[test]
fn constant_rate_oscillation_matches_the_spinning_frequency() {
    let set = solve_exact(&unit_cantilever(), 3, 0.0).unwrap();
    let omega_spin = 3.0 * set.modes[0].omega;
    let f = spinning_frequencies(&set, omega_spin, true).unwrap()[0];
    let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.0, 0.0, true)).unwrap();
    let j = model.modal_mass;
    let k = DMatrix::from_diagonal(&model.omega_squared)
        - &model.effective_centrifugal * (omega_spin * omega_spin / j);
    let eig = nalgebra::SymmetricEigen::new(k);
    let first = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(first).into_owned();
    assert!((eig.eigenvalues[first].sqrt() - f).abs() < 1e-12 * f);
    let period = 2.0 * std::f64::consts::PI / f;
    let h = period / 200.0;
    let hub = Input::Table {
        times: vec![-1.0, 1e3],
        values: vec![-omega_spin, 1e3 * omega_spin],
    };
    let init = RotatingInitial {
        frame_angle: 0.0,
        frame_rate: 0.0,
        delta: (&v * 1e-3).iter().copied().collect(),
        delta_rate: vec![0.0; 3],
    };
    let traj = simulate_clamped(
        &model,
        &hub,
        &init,
        StepOptions {
            method: Method::ImplicitMidpoint,
            history: HistoryMode::Fast,
            step: h,
            duration: 21.0 * period,
            every: 1,
        },
        &mut NoObserver,
    )
    .unwrap();
    let coord: Vec<f64> = traj
        .delta
        .iter()
        .map(|d| DVector::from_column_slice(d).dot(&v))
        .collect();
    let mut crossings = Vec::new();
    for n in 1..coord.len() {
        if coord[n - 1] < 0.0 && coord[n] >= 0.0 {
            let s = coord[n - 1] / (coord[n - 1] - coord[n]);
            crossings.push(traj.time[n - 1] + s * h);
        }
    }
    let measured = 2.0 * std::f64::consts::PI * (crossings.len() - 1) as f64
        / (crossings.last().unwrap() - crossings[0]);
    println!("spinning at {omega_spin:.4}: eigenvalue {f:.6}, time domain {measured:.6}");
    assert!(crossings.len() >= 20);
    assert!((measured - f).abs() <= 1.2e-4 * f, "{measured} vs {f}");
}

/// A step of the prescribed hub angle at `t0`: the link keeps its inertial position, so the
/// rotating-frame coordinates jump by `-Δtheta r / J` and then vibrate freely (undamped,
/// `theta' = 0`): `delta_i(t) = -Δtheta r_i / J cos(omega_i (t - t0))` exactly. The midpoint
/// rule's frequency is `(2/h) atan(omega h / 2) = omega (1 - (omega h)^2 / 12 + ...)`, so mode
/// `i` is off by at most `a_i (omega_i h)^2 / 12 * omega_i (t - t0)` (amplitude `a_i`); the test
/// allows 1.1 x the sum of these bounds, relative to the largest amplitude.
#[test]
fn hub_angle_step_is_the_impulse_response() {
    let link = Link {
        tip_mass: 0.2,
        ..unit_cantilever()
    };
    let set = solve_exact(&link, 3, 0.0).unwrap();
    let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.0, 0.0, true)).unwrap();
    let j = model.modal_mass;
    let h = 0.05 / set.modes[2].omega;
    let t0 = 100.0 * h;
    let span = 2.0 * 2.0 * std::f64::consts::PI / set.modes[0].omega;
    let dtheta = 0.01;
    let traj = simulate_clamped(
        &model,
        &Input::Step {
            amplitude: dtheta,
            start: t0,
        },
        &RotatingInitial::at_rest(3),
        StepOptions {
            method: Method::ImplicitMidpoint,
            history: HistoryMode::Fast,
            step: h,
            duration: t0 + span,
            every: 1,
        },
        &mut NoObserver,
    )
    .unwrap();
    let amp: Vec<f64> = (0..3).map(|i| dtheta * model.coupling[i] / j).collect();
    let top = amp.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let bound: f64 = (0..3)
        .map(|i| {
            let w = set.modes[i].omega;
            amp[i].abs() / top * (w * h).powi(2) / 12.0 * w * span
        })
        .sum::<f64>()
        * 1.1;
    let mut worst: f64 = 0.0;
    for (k, &t) in traj.time.iter().enumerate() {
        for (i, (a, mode)) in amp.iter().zip(&set.modes).enumerate() {
            let exact = if t < t0 - 1e-12 {
                0.0
            } else {
                -a * (mode.omega * (t - t0)).cos()
            };
            worst = worst.max((traj.delta[k][i] - exact).abs() / top);
        }
    }
    println!("hub-angle step: worst relative error {worst:.2e} (bound {bound:.2e})");
    assert!(worst <= bound, "{worst} > {bound}");
}

/// The motor torque of the clamped spin-up is the rate of change of the angular momentum about
/// the hub axis, `tau = d/dt [(J + delta^T M_e delta) theta' + r^T delta']` (undamped, no joint
/// element): the output formula, which uses `delta''` from the equations of motion, against
/// a central difference of the recorded momentum (error `h^2 H'''/6 ~ 1e-5` of the peak torque
/// at `h = 0.01`, plus the midpoint rule's `O(h^2)`, same size); tolerance 1e-3 of the peak.
#[test]
fn motor_torque_is_the_rate_of_angular_momentum() {
    let (_, traj) = spin_up(4, true, 0.01, 30.0);
    let peak = max_abs(&traj.motor_torque);
    let mut worst: f64 = 0.0;
    for k in 1..traj.time.len() - 1 {
        let dh = (traj.angular_momentum[k + 1] - traj.angular_momentum[k - 1])
            / (traj.time[k + 1] - traj.time[k - 1]);
        worst = worst.max((dh - traj.motor_torque[k]).abs());
    }
    println!(
        "motor torque vs dH/dt: worst {:.2e} of the peak {peak:.3} N m",
        worst / peak
    );
    assert!(worst <= 1e-3 * peak, "{worst} of {peak}");
}

/// Pinned hub, large motion under a sine torque with a joint spring (undamped): the energy
/// balance `E(t) - E(0) = ∫ tau dtheta` (the joint spring's energy is in `E`). Both sides are
/// second order (the midpoint rule and the trapezoidal quadrature of the recorded `theta`):
/// the imbalance, relative to the work, must drop by 4 when `h` halves (ratio in [3, 5]) and
/// stay below 1e-3.
#[test]
fn pinned_energy_balance_under_torque() {
    // A slow arm (omega_1 ~ 5 rad/s) driven to hub rates of the order of omega_1 / 3, where
    // the rotating-frame terms matter.
    let link = Link {
        hub_inertia: 0.1,
        tip_mass: 0.1,
        root: RootBoundary::Pinned,
        ..unit_cantilever()
    };
    let set = solve_exact(&link, 3, 0.0).unwrap();
    let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.5, 0.0, true)).unwrap();
    let omega1 = set.modes[1].omega;
    let torque = Input::Sine {
        amplitude: 1.0,
        start: 0.0,
        frequency: 0.3 * omega1 / (2.0 * std::f64::consts::PI),
    };
    let duration = 40.0 * 2.0 * std::f64::consts::PI / omega1;
    let mut imbalance = Vec::new();
    for h in [duration / 4000.0, duration / 8000.0] {
        let traj = simulate_pinned_nonlinear(
            &model,
            &torque,
            &RotatingInitial::at_rest(3),
            StepOptions {
                method: Method::ImplicitMidpoint,
                history: HistoryMode::Fast,
                step: h,
                duration,
                every: 1,
            },
            &mut NoObserver,
        )
        .unwrap();
        let mut work = 0.0;
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for k in 1..traj.time.len() {
            work += 0.5
                * (traj.input[k] + traj.input[k - 1])
                * (traj.hub_angle[k] - traj.hub_angle[k - 1]);
            scale = scale.max(work.abs());
            worst = worst.max((traj.energy[k] - traj.energy[0] - work).abs());
        }
        println!(
            "pinned sine torque, h = {h:.2e}: omega_1 {omega1:.3}, peak hub rate {:.3} rad/s, \
             peak tip deflection {:.3e} m, imbalance {:.2e} of {scale:.3e} J",
            max_abs(&traj.hub_rate),
            max_abs(&traj.frame_tip_deflection),
            worst / scale
        );
        imbalance.push(worst / scale);
    }
    let ratio = imbalance[0] / imbalance[1];
    assert!((3.0..=5.0).contains(&ratio), "ratio {ratio}: {imbalance:?}");
    assert!(imbalance[1] < 1e-3);
}

#[test]
#[ignore = "exploration: spin-up peak against the mode count (reported in the scenario)"]
fn spin_up_mode_convergence() {
    for n in [1, 2, 3, 4, 6, 8] {
        for step in [0.01, 0.005] {
            let (_, traj) = spin_up(n, true, step, 30.0);
            let w = &traj.frame_tip_deflection;
            let k = traj.time.iter().position(|&t| t >= 15.0).unwrap();
            println!(
                "n = {n}, h = {step}: peak {:.5} m, after ramp {:.3e} m, at 30 s {:.3e} m",
                max_abs(w),
                max_abs(&w[k..]),
                w.last().unwrap()
            );
        }
    }
}

/// First spinning frequency of a clamped EB link with a tip mass and tip inertia by an
/// independent finite-element model: Hermite cubic elements, consistent mass, the centrifugal
/// softening `-Omega^2 (∫ rho A N N + M_p at the tip)` and the geometric stiffness
/// `Omega^2 ∫ P N' N'`, `P(x) = rho A (L^2 - x^2)/2 + M_p L`, every element matrix by 4-point
/// Gauss-Legendre (exact: the integrands are polynomials of degree <= 6). Eigenvalues of
/// `(K - Omega^2 (M_w - K_g), M)`, M with `J_p` on the tip rotation, 20 and 40 elements.
#[test]
fn spinning_frequency_with_tip_mass_matches_finite_elements() {
    let (mp, jp) = (0.5, 0.01);
    let link = Link {
        tip_mass: mp,
        tip_inertia: jp,
        ..unit_cantilever()
    };
    let sets: Vec<_> = [16, 32]
        .iter()
        .map(|&n| solve_exact(&link, n, 0.0).unwrap())
        .collect();
    for gamma in [0.0, 2.0, 5.0] {
        let (fe20, fe) = (
            fe_spinning_first(20, mp, jp, gamma),
            fe_spinning_first(40, mp, jp, gamma),
        );
        let f: Vec<f64> = sets
            .iter()
            .map(|s| spinning_frequencies(s, gamma, true).unwrap()[0])
            .collect();
        println!("tip mass, gamma {gamma}: modal 16/32 {f:.9?}, FE 20/40 {fe20:.9} {fe:.9}");
        // Both are Ritz upper bounds: modal error <= 2 (f_16 - f_32), FE error (O(h^4)) about
        // (fe_20 - fe_40) / 15; allow twice each, plus round-off.
        let tol = 2.0 * (f[0] - f[1]) + 2.0 * (fe20 - fe).abs() / 15.0 + 1e-12;
        assert!(
            (f[1] - fe).abs() <= tol,
            "gamma {gamma}: {} vs FE {fe} (tol {tol:e})",
            f[1]
        );
    }
}

/// First spinning frequency of the clamped unit EB link with tip mass `mp` and tip inertia `jp` by
/// `elements` Hermite cubic elements (see the test above).
fn fe_spinning_first(elements: usize, mp: f64, jp: f64, gamma: f64) -> f64 {
    let he = 1.0 / elements as f64;
    let dofs = 2 * elements;
    let (xg, wg) = flexlink::quadrature::gauss_legendre(4);
    let mut k = DMatrix::zeros(dofs, dofs);
    let mut m = DMatrix::zeros(dofs, dofs);
    let mut kg = DMatrix::zeros(dofs, dofs);
    for e in 0..elements {
        for (&xi, &wi) in xg.iter().zip(&wg) {
            let s = 0.5 * (xi + 1.0); // Gauss nodes on [-1, 1] mapped to [0, 1]
            let w = 0.5 * wi * he;
            let x = (e as f64 + s) * he;
            let n = [
                1.0 - 3.0 * s * s + 2.0 * s.powi(3),
                he * (s - 2.0 * s * s + s.powi(3)),
                3.0 * s * s - 2.0 * s.powi(3),
                he * (-s * s + s.powi(3)),
            ];
            let dn = [
                (-6.0 * s + 6.0 * s * s) / he,
                1.0 - 4.0 * s + 3.0 * s * s,
                (6.0 * s - 6.0 * s * s) / he,
                -2.0 * s + 3.0 * s * s,
            ];
            let ddn = [
                (-6.0 + 12.0 * s) / (he * he),
                (-4.0 + 6.0 * s) / he,
                (6.0 - 12.0 * s) / (he * he),
                (-2.0 + 6.0 * s) / he,
            ];
            let p = (1.0 - x * x) / 2.0 + mp;
            for a in 0..4 {
                for b in 0..4 {
                    // global dof: node e -> (2e - 2, 2e - 1), the root node's dofs removed
                    let (ga, gb) = (2 * e + a, 2 * e + b);
                    if ga < 2 || gb < 2 {
                        continue;
                    }
                    let (ga, gb) = (ga - 2, gb - 2);
                    k[(ga, gb)] += w * ddn[a] * ddn[b];
                    m[(ga, gb)] += w * n[a] * n[b];
                    kg[(ga, gb)] += w * p * dn[a] * dn[b];
                }
            }
        }
    }
    let mut mw = m.clone();
    mw[(dofs - 2, dofs - 2)] += mp;
    m[(dofs - 2, dofs - 2)] += mp;
    m[(dofs - 1, dofs - 1)] += jp;
    let chol = m.cholesky().unwrap();
    let linv = chol.l().try_inverse().unwrap();
    let a = &k - (&mw - &kg) * (gamma * gamma);
    let sym = &linv * a * linv.transpose();
    let sym = (&sym + sym.transpose()) * 0.5;
    nalgebra::SymmetricEigen::new(sym).eigenvalues.min().sqrt()
}

#[test]
#[ignore = "timing (reported): 10 modes, 1e5 steps, pinned Newton and clamped linear solve"]
fn timing_ten_modes() {
    let set = solve_exact(&template_arm(Theory::Timoshenko), 10, 0.0).unwrap();
    let model = RotatingModel::new(&set, &params(2e7, 0.5, 5.0, 0.05, true)).unwrap();
    let opts = StepOptions {
        method: Method::ImplicitMidpoint,
        history: HistoryMode::Fast,
        step: 1e-5,
        duration: 1.0,
        every: 100,
    };
    let t = std::time::Instant::now();
    let traj = simulate_pinned_nonlinear(
        &model,
        &Input::BangBang {
            amplitude: 0.5,
            start: 0.0,
            duration: 0.4,
        },
        &RotatingInitial::at_rest(10),
        opts,
        &mut NoObserver,
    )
    .unwrap();
    println!(
        "pinned, 10 modes, {} steps: {:.3} s",
        traj.steps,
        t.elapsed().as_secs_f64()
    );
    let (_, _) = (traj, ());
    let set = solve_exact(&spin_up_beam(), 10, 0.0).unwrap();
    let model = RotatingModel::new(&set, &params(0.0, 0.0, 0.0, 0.0, true)).unwrap();
    let t = std::time::Instant::now();
    let traj = simulate_clamped(
        &model,
        &Input::SpinUp {
            rate: 4.0,
            ramp_time: 15.0,
            start: 0.0,
        },
        &RotatingInitial::at_rest(10),
        StepOptions {
            method: Method::ImplicitMidpoint,
            history: HistoryMode::Fast,
            step: 3e-4,
            duration: 30.0,
            every: 100,
        },
        &mut NoObserver,
    )
    .unwrap();
    println!(
        "clamped, 10 modes, {} steps: {:.3} s",
        traj.steps,
        t.elapsed().as_secs_f64()
    );
}
