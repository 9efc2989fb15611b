//! The poles of a controller's loop around the fractional damper of timoshenko-kv (issue 12):
//! the zeros of `det Z_L(s)`, `Z_L = J s^2 I + s H + J W2 + b (K_L b + K_q + s K_v)^T`,
//! `K_L = c + d s^alpha + b_e s + k_i / s` ([`flexlink::poles::timoshenko::HubLoop`],
//! [`flexlink::arm::tk_loop_poles_until`]). Checked against answers computed another way:
//! - `alpha = 1`: the eigenvalues of `A - B K C` (with the integrator state) assembled here from
//!   the exported ODE matrices `(A, B)` of `statespace` and the controller's state gain;
//! - `alpha = 1/2`: the eigenvalues `mu` of the commensurate closed loop `A_r - b K_r^T`
//!   assembled here from the exported commensurate form, `s = mu^2` with `|arg mu| < pi/2`;
//! - non-commensurate orders: each pole makes `Z_L(s)` (written here from the model's
//!   matrices) singular to 1e-10 relative by its smallest singular value (SVD, not the
//!   finder's LU), and their number is the argument principle's count;
//! - a PD without kd is the open loop with `c + kp` (the joint's own finder);
//! - `simulate`'s budget: a closed loop's poles are given up at the deadline.

use flexlink::arm::{tk_loop_gains, tk_loop_poles_until, tk_try_poles_until, Arm};
use flexlink::build;
use flexlink::control::Controller;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::poles::{count_zeros, timoshenko};
use flexlink::scenario::{self, Source};
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::bin::scenario;

/// The shipped timoshenko-kv arm (Kelvin-Voigt damping; with 20 modes the high ones are
/// overdamped, their open-loop poles on the cut) with `count` flexible modes and the joint
/// `c = 2`, `d = 0.1` at order `alpha`.
fn arm(count: usize, alpha: f64) -> TimoshenkoKvModel {
    let sets = vec![
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
        "joint.stiffness=2".to_string(),
        "joint.damping=0.1".to_string(),
    ];
    let file = scenario("timoshenko-kv-arm.toml");
    let scn = scenario::load(&Source::read(&file).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    match build::linear_arm(&scn, &set).unwrap() {
        Arm::TimoshenkoKv(m) => m,
        other => panic!("not timoshenko-kv: {other:?}"),
    }
}

/// A strain row of the modes (any fixed numbers: the law only sees a gain per mode).
pub(crate) fn strain(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                2e-3 * (1.7 * i as f64).sin()
            }
        })
        .collect()
}

/// The laws checked: hub PD with kd, PID, PD + tip, PD + strain, PID + tip, PID + tip +
/// back-EMF, and a full state feedback (gains on every `q` and `q'`, non-collocated).
pub(crate) fn laws(m: &TimoshenkoKvModel) -> Vec<(&'static str, Controller)> {
    let n = m.mode_count();
    let st = strain(n);
    let pid = |g: [f64; 5]| {
        Controller::pid(
            g,
            &m.root_rotation,
            &m.tip_displacement,
            m.length,
            &st,
            None,
            None,
        )
    };
    let mut emf = pid([3.0, 2.0, 0.2, 5.0, 0.0]);
    emf.hub_damping = 0.15;
    let mut state = pid([0.0; 5]);
    state.state_gain = (0..2 * n)
        .map(|k| {
            let i = k % n;
            let base = if k < n { 2.5 } else { 0.3 };
            base * m.root_rotation[i] + 0.05 * (0.9 * k as f64 + 0.4).cos() / (1.0 + i as f64)
        })
        .collect();
    state.reference_gain = 2.5;
    vec![
        ("pd-kd", pid([4.0, 0.0, 0.3, 0.0, 0.0])),
        ("pid", pid([4.0, 3.0, 0.3, 0.0, 0.0])),
        ("pd-tip", pid([4.0, 0.0, 0.2, 20.0, 0.0])),
        ("pd-strain", pid([4.0, 0.0, 0.2, 0.0, 300.0])),
        ("pid-tip", pid([4.0, 1.5, 0.3, 20.0, 0.0])),
        ("pid-tip-emf", emf),
        ("state", state),
    ]
}

/// `Z_L(s) = J s^2 I + s H + J W2 + b (K_L b + K_q + s K_v)^T` from the model's matrices and
/// the law (the loop's torque balance, MODEL.md sections 3 and 6).
pub(crate) fn loop_stiffness(
    m: &TimoshenkoKvModel,
    ctl: &Controller,
    s: Complex64,
) -> DMatrix<Complex64> {
    let n = m.mode_count();
    let b = &m.root_rotation;
    let k = m.joint.impedance(s) + ctl.hub_damping * s + ctl.integral_gain / s;
    DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            m.modal_mass * (s * s + m.omega[i] * m.omega[i])
        } else {
            Complex64::new(0.0, 0.0)
        };
        diag + s * m.damping[(i, j)]
            + b[i] * (k * b[j] + ctl.state_gain[j] + s * ctl.state_gain[n + j])
    })
}

/// Every pole of `poles` but the origin singular in `Z_L` to 1e-10 ([`residual`], the SVD
/// written here) and strictly inside the principal sheet (`|arg s| < pi`).
pub(crate) fn assert_verified(
    m: &TimoshenkoKvModel,
    ctl: &Controller,
    poles: &[Complex64],
    what: &str,
) {
    for s in poles.iter().filter(|s| s.norm() != 0.0) {
        let r = residual(m, ctl, *s);
        assert!(r <= 1e-10, "{what}: pole {s} has residual {r:.2e}");
        assert!(
            s.arg().abs() < std::f64::consts::PI,
            "{what}: {s} off the sheet"
        );
    }
}

/// The relative residual of `det Z_L(s) = 0` (Tisseur 2000): the smallest singular value of
/// `Z_L(s)` over the sum of the norms of its terms (Frobenius norm of `H`, an upper bound).
pub(crate) fn residual(m: &TimoshenkoKvModel, ctl: &Controller, s: Complex64) -> f64 {
    let n = m.mode_count();
    let sv = loop_stiffness(m, ctl, s).singular_values();
    let smin = sv.iter().fold(f64::INFINITY, |a, &v| a.min(v));
    let w2 = m.omega.iter().fold(0.0_f64, |a, w| a.max(w * w));
    let b2: f64 = m.root_rotation.iter().map(|v| v * v).sum();
    let k = m.joint.impedance(s) + ctl.hub_damping * s + ctl.integral_gain / s;
    let w: f64 = (0..n)
        .map(|i| (ctl.state_gain[i] + s * ctl.state_gain[n + i]).norm_sqr())
        .sum::<f64>()
        .sqrt();
    let scale = m.modal_mass * s.norm_sqr()
        + m.damping.norm() * s.norm()
        + m.modal_mass * w2
        + k.norm() * b2
        + b2.sqrt() * w;
    smin / scale
}

/// The poles of the loop (upper half plane and real axis) by the finder.
pub(crate) fn loop_poles(m: &TimoshenkoKvModel, ctl: &Controller) -> Vec<Complex64> {
    tk_loop_poles_until(m, ctl, None)
        .unwrap_or_else(|e| panic!("alpha {}: {e}", m.joint.order))
        .into_iter()
        .map(|p| p.s)
        .collect()
}

/// Every pole of `mine` within `tol |s|` of one of `theirs`, same number.
pub(crate) fn same_set(what: &str, mine: &[Complex64], theirs: &[Complex64], tol: f64) {
    assert_eq!(mine.len(), theirs.len(), "{what}: {mine:?} vs {theirs:?}");
    for p in mine {
        let q = theirs
            .iter()
            .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
            .unwrap();
        assert!(
            (q - p).norm() <= tol * p.norm().max(1.0),
            "{what}: pole {p} vs {q} ({:.2e})",
            (q - p).norm() / p.norm()
        );
    }
}

#[test]
fn timoshenko_loop_poles_at_order_one_are_the_eigenvalues_of_a_minus_bkc() {
    // x' = (A - B K) x + B k_i z, z' = -b . q (r = 0) from the exported ODE (A, B) of the arm at
    // alpha = 1 (statespace: the viscous joint folded into A) and K = [K_q, K_v + b_e b]. The
    // finder seeds from the rank-one ODE of its own modal expansion of G and H (the residues
    // of the dense pencil, paired) and refines by Newton, then on Z_L: a wrong residue or
    // pairing moves the poles. Tolerance 1e-10 relative: the eigenvalues of a balanced
    // 12-13 state matrix with separated eigenvalues have errors ~u ||A|| cond ~ 1e-13.
    let m = arm(5, 1.0);
    for (name, ctl) in laws(&m) {
        let theirs = order_one_loop_poles(&m, &ctl);
        let mine = loop_poles(&m, &ctl);
        same_set(name, &mine, &theirs, 1e-10);
    }
}

#[test]
fn timoshenko_loop_poles_at_order_one_half_are_the_commensurate_closed_loop_eigenvalues() {
    // D^1/2 x = (A_r - b K_r^T) x on the exported commensurate form of alpha = 1/2 (per mode
    // [q, D^1/2 q, q', D^3/2 q]), K_r with K_q,i in slot q_i and K_v,i + b_e b_i in slot q_i';
    // an integral gain adds [z, D^1/2 z] (D^1/2 z = w, D^1/2 w = -theta) and k_i z to the
    // torque. Poles s = mu^2, |arg mu| < pi/2. Tolerance 1e-6 relative: the eigenvalue
    // condition of the companion form (tests/physics/poles.rs compares the open loop so).
    let m = arm(5, 0.5);
    for (name, ctl) in laws(&m) {
        let theirs = half_order_loop_poles(&m, &ctl);
        let mine = loop_poles(&m, &ctl);
        same_set(name, &mine, &theirs, 1e-6);
    }
}

#[test]
fn timoshenko_loop_poles_at_any_order_make_the_loop_matrix_singular_and_are_counted() {
    // every pole: smallest singular value of Z_L (written here) <= 1e-10 of its scale (the
    // finder accepts a backward error of 1e-11 on its own product Z_L x), on the principal
    // sheet; and the poles (both half planes) number the argument principle's count on the
    // loop's plant plus the near-cut poles found one by one. 5 modes, and 20 modes whose high
    // Kelvin-Voigt terms are overdamped (open-loop poles on the cut), at d = 0.5 and 0.7904
    // the order of the review's near-cut zeros (tests/physics/poles.rs).
    let cases: [(usize, f64, f64); 4] = [
        (5, 0.3, 0.1),
        (5, 0.77, 0.1),
        (20, 0.61, 0.1),
        (20, 0.7904, 0.5),
    ];
    for (count, alpha, d) in cases {
        let mut m = arm(count, alpha);
        m.joint.damping = d;
        for (name, ctl) in laws(&m) {
            let what = format!("{count} modes, alpha {alpha}, {name}");
            let mine = loop_poles(&m, &ctl);
            assert!(!mine.is_empty(), "{what}");
            assert_verified(&m, &ctl, &mine, &what);
            let hub = tk_loop_gains(&m, &ctl);
            let (plant, near_cut) = timoshenko::timoshenko_loop_plant(&m, &hub).unwrap();
            // the 20-mode arm has terms on the cut (the loop's folded contour factor)
            assert!(
                count < 20 || (0..plant.modes()).any(|i| plant.on_cut(i)),
                "{what}"
            );
            let mut counted = count_zeros(&plant).unwrap();
            for l in near_cut {
                if let Some(s) = timoshenko::loop_near_cut_pole(&m, &hub, l).unwrap() {
                    counted += if s.im == 0.0 { 1 } else { 2 };
                }
            }
            let both: usize = mine
                .iter()
                .filter(|s| s.norm() != 0.0)
                .map(|s| if s.im > 0.0 { 2 } else { 1 })
                .sum();
            assert_eq!(counted, both, "{what}: argument principle");
        }
    }
}

#[test]
fn a_timoshenko_pd_without_kd_has_the_poles_of_the_open_loop_with_c_plus_kp() {
    // the generic loop (kp b in K_q: Z_L = Z_0 + (c + kp + d s^alpha) b b^T) against the joint's
    // own finder on the arm with c + kp (tk_try_poles_until, a different plant and homotopy):
    // both polished on the same matrix, so they agree to the poles' rounding, 1e-11 relative
    for (count, alpha) in [(5, 0.3), (5, 0.7), (20, 0.61)] {
        let m = arm(count, alpha);
        let kp = 4.0;
        let ctl = Controller::pid(
            [kp, 0.0, 0.0, 0.0, 0.0],
            &m.root_rotation,
            &m.tip_displacement,
            m.length,
            &strain(m.mode_count()),
            None,
            None,
        );
        let mine = loop_poles(&m, &ctl);
        let mut spring = m.clone();
        spring.joint.stiffness += kp;
        let theirs: Vec<Complex64> = tk_try_poles_until(&spring, None)
            .unwrap()
            .into_iter()
            .map(|p| p.s)
            .collect();
        same_set(
            &format!("{count} modes, alpha {alpha}"),
            &mine,
            &theirs,
            1e-11,
        );
    }
}

#[test]
fn a_timoshenko_loop_with_every_gain_has_poles_through_the_model_interface() {
    // Arm::loop_poles (what modes --poles, poles.csv and the sweep use) routes a fractional
    // timoshenko-kv loop with kd / ki / tip / strain / state gains to the loop's finder (it
    // was an error naming control.law); the same poles as the finder's entry point
    let m = arm(5, 0.77);
    let the_arm = Arm::TimoshenkoKv(m.clone());
    for (name, ctl) in laws(&m) {
        let via_arm: Vec<Complex64> = the_arm
            .loop_poles(&ctl)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .into_iter()
            .map(|p| p.s)
            .collect();
        assert_eq!(via_arm, loop_poles(&m, &ctl), "{name}");
    }
}

#[test]
fn a_closed_loop_pole_search_is_given_up_at_its_budget() {
    // simulate's pole thread for a closed loop (run::loop_poles_within): a zero budget gives
    // up at once (an Err naming the budget, never the open loop's poles), a budget of
    // POLE_BUDGET returns the
    // loop's poles; a search started past its deadline is Cancelled
    let m = arm(5, 0.77);
    let the_arm = Arm::TimoshenkoKv(m.clone());
    let (_, ctl) = laws(&m).remove(1);
    let started = std::time::Instant::now();
    let gave_up =
        flexlink::run::loop_poles_within(&the_arm, &ctl, std::time::Duration::ZERO).unwrap_err();
    assert!(gave_up.contains("budget of 0 s"), "{gave_up}");
    assert!(started.elapsed() < std::time::Duration::from_secs(1));
    let past = std::time::Instant::now();
    let err = the_arm.loop_poles_until(&ctl, Some(past)).unwrap_err();
    assert!(err.contains("time budget"), "{err}");
    let within =
        flexlink::run::loop_poles_within(&the_arm, &ctl, flexlink::run::POLE_BUDGET).unwrap();
    assert_eq!(within, Some(the_arm.loop_poles(&ctl).unwrap()));
}

/// The shipped arm with `count` modes, the joint `d = 0.5` at order `alpha` and the PD of the
/// defect of issue 12 (`kp = 4`, `kd = 0.2`) with `control.strain_gain = gain` on the arm's
/// own strain row (`sensors.strain_gauge`, `build::sensors`), built as the CLI builds it.
fn strain_loop(count: usize, alpha: f64, gain: f64) -> (TimoshenkoKvModel, Controller) {
    let sets = vec![
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
        "joint.damping=0.5".to_string(),
        "control.law=pd".to_string(),
        "control.kp=4".to_string(),
        "control.kd=0.2".to_string(),
        format!("control.strain_gain={gain}"),
    ];
    let file = scenario("timoshenko-kv-arm.toml");
    let scn = scenario::load(&Source::read(&file).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    let m = match build::linear_arm(&scn, &set).unwrap() {
        Arm::TimoshenkoKv(m) => m,
        other => panic!("not timoshenko-kv: {other:?}"),
    };
    let ctl = build::controller(
        scn.control.as_ref().unwrap(),
        &set,
        &build::sensors(&scn, &set),
        scn.simulation.step,
    );
    (m, ctl)
}

/// The eigenvalues (upper half plane and real axis) of `A - B K` at `alpha = 1` from the
/// exported ODE `(A, B)` and the law's state gain `K = [K_q, K_v + b_e b]` (no integrator),
/// balanced by the modal frequencies, and the Frobenius norm of the balanced matrix.
fn a_minus_bk(m: &TimoshenkoKvModel, ctl: &Controller) -> (Vec<Complex64>, f64) {
    assert_eq!(ctl.integral_gain, 0.0);
    let ss = m.state_space();
    let n = m.mode_count();
    let sigma = m.balancing_scale();
    let scale: Vec<f64> = (0..2 * n)
        .map(|k| if k < n { sigma[k] } else { 1.0 })
        .collect();
    let bal = DMatrix::from_fn(2 * n, 2 * n, |r, c| {
        let mut k = ctl.state_gain[c];
        if c >= n {
            k += ctl.hub_damping * m.root_rotation[c - n];
        }
        (ss.a[(r, c)] - ss.b[r] * k) * scale[r] / scale[c]
    });
    let norm = bal.norm();
    let eig = bal
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|s| s.im >= 0.0)
        .collect();
    (eig, norm)
}

/// The poles (upper half plane and real axis) of the commensurate closed loop `A_r - b K_r^T`
/// at `alpha = 1/2` (as the order-one-half test above, no integrator), `s = mu^2`.
fn commensurate_loop(m: &TimoshenkoKvModel, ctl: &Controller) -> Vec<Complex64> {
    let ss = m.commensurate_state_space(10).unwrap();
    let n = m.mode_count();
    let per = 4;
    let size = per * n;
    let mut acl = ss.a_r.clone();
    for i in 0..n {
        let kq = ctl.state_gain[i];
        let kv = ctl.state_gain[n + i] + ctl.hub_damping * m.root_rotation[i];
        for r in 0..size {
            acl[(r, per * i)] -= ss.b[r] * kq;
            acl[(r, per * i + 2)] -= ss.b[r] * kv;
        }
    }
    let sigma = m.balancing_scale();
    let scale: Vec<f64> = (0..size)
        .map(|k| sigma[k / per].powf(-((k % per) as f64) / 2.0))
        .collect();
    let bal = DMatrix::from_fn(size, size, |i, j| acl[(i, j)] * scale[i] / scale[j]);
    bal.complex_eigenvalues()
        .iter()
        .filter(|mu| mu.arg().abs() < std::f64::consts::FRAC_PI_2)
        .map(|mu| mu * mu)
        .filter(|s| s.im >= 0.0)
        .collect()
}

/// The argument principle's count (both half planes) of the loop's plant plus the near-cut
/// poles found one by one on `Z_L`, and the finder's poles counted the same way.
fn counted_and_found(
    m: &TimoshenkoKvModel,
    ctl: &Controller,
    mine: &[Complex64],
) -> (usize, usize) {
    let hub = tk_loop_gains(m, ctl);
    let (plant, near_cut) = timoshenko::timoshenko_loop_plant(m, &hub).unwrap();
    let mut counted = count_zeros(&plant).unwrap();
    for l in near_cut {
        if let Some(s) = timoshenko::loop_near_cut_pole(m, &hub, l).unwrap() {
            counted += if s.im == 0.0 { 1 } else { 2 };
        }
    }
    let found = mine
        .iter()
        .filter(|s| s.norm() != 0.0)
        .map(|s| if s.im > 0.0 { 2 } else { 1 })
        .sum();
    (counted, found)
}

/// The checks of one strain loop (the defect of issue 12 at `count` modes and order `alpha`):
/// at `alpha = 1` the eigenvalues of `A - B K`, at `alpha = 1/2` the commensurate loop, at
/// every order each pole singular in `Z_L` (SVD, 1e-10 as above) on the principal sheet and
/// the argument principle's count. Returns the poles.
fn check_strain_loop(count: usize, alpha: f64, gain: f64) -> Vec<Complex64> {
    let (m, ctl) = strain_loop(count, alpha, gain);
    let what = format!("{count} modes, alpha {alpha}, strain gain {gain}");
    let mine = loop_poles(&m, &ctl);
    for s in mine.iter().filter(|s| s.norm() != 0.0) {
        let r = residual(&m, &ctl, *s);
        assert!(r <= 1e-10, "{what}: pole {s} has residual {r:.2e}");
        // (alpha = 1: no cut, a real negative pole is on the only sheet; alpha < 1: a pole
        // within rounding of the cut is reported on its upper bank, `im = +0`, where its
        // residual above was evaluated: the principal branch of `s^alpha` there)
        assert!(
            alpha == 1.0 || s.im == 0.0 || s.arg().abs() < std::f64::consts::PI,
            "{what}: {s} off the sheet"
        );
    }
    if alpha == 1.0 {
        // the eigenvalues of the balanced A - B K have errors ~ u ||A_bal|| cond(s) (Wilkinson);
        // a pole of modulus |s| is compared to 1e4 u ||A_bal|| / |s| relative (a condition
        // number up to 1e4: the Kelvin-Voigt cluster's eigenvalues are close), at least 1e-10
        let (theirs, norm) = a_minus_bk(&m, &ctl);
        assert_eq!(mine.len(), theirs.len(), "{what}: {mine:?} vs {theirs:?}");
        for p in &mine {
            let q = theirs
                .iter()
                .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
                .unwrap();
            let tol = (1e4 * f64::EPSILON * norm / p.norm()).max(1e-10);
            let err = (q - p).norm() / p.norm();
            assert!(
                err <= tol,
                "{what}: pole {p} vs {q} ({err:.2e} > {tol:.2e})"
            );
        }
    } else {
        if alpha == 0.5 {
            // the commensurate form's eigenvalue condition (tolerance of the test above), on
            // the poles clear of the cut by 1e-12 |s| (about 1e4 u): at 45 modes the largest
            // overdamped poles are on the cut to rounding (the finder puts them on its upper
            // bank, im = +0), where the sign of arg mu - pi/2 of the companion's eigenvalue
            // is rounding and it drops them; those are left to the count below
            let off = |v: &[Complex64]| -> Vec<Complex64> {
                v.iter()
                    .filter(|s| s.im > 1e-12 * s.norm())
                    .copied()
                    .collect()
            };
            same_set(&what, &off(&mine), &off(&commensurate_loop(&m, &ctl)), 1e-6);
        }
        let (counted, found) = counted_and_found(&m, &ctl, &mine);
        assert_eq!(counted, found, "{what}: argument principle");
    }
    mine
}

/// Orders of the strain-loop checks (issue 12): the ODE, the commensurate order, the orders of
/// the defect and of the review's near-cut zeros, and both ends.
const STRAIN_ORDERS: [f64; 6] = [0.3, 0.5, 0.61, 0.7904, 0.99, 1.0];

#[test]
fn a_strain_loop_on_twenty_timoshenko_modes_has_verified_and_counted_poles() {
    // the defect of issue 12: a strain gain of 300 on the arm's own strain row moves the high
    // modes' Kelvin-Voigt roots (clustered near -E / K_D = -1.07e4) along the cut; the loop's
    // poles were refused ("Newton's method ... did not converge"). Every order against the
    // independent answers of check_strain_loop.
    for alpha in STRAIN_ORDERS {
        check_strain_loop(20, alpha, 300.0);
    }
}

/// The poles of `from` with no pole of `to` within `tol |s|` (the cut excluded:
/// `|arg s| < 0.99 pi`, where a pole may cross to the next sheet).
fn unmatched(from: &[Complex64], to: &[Complex64], tol: f64) -> Vec<Complex64> {
    from.iter()
        .filter(|p| p.arg().abs() < 0.99 * std::f64::consts::PI)
        .filter(|p| !to.iter().any(|q| (q - *p).norm() <= tol * p.norm()))
        .copied()
        .collect()
}

/// Continuity in the strain gain: on a grid `0 -> 300` every pole off the cut at one gain has
/// a pole within `tol |s|` at the next (no pole appears or vanishes between them), each grid
/// point checked as [`check_strain_loop`].
fn strain_gain_continuity(count: usize, alpha: f64, steps: usize, tol: f64) {
    let grid: Vec<f64> = (0..=steps)
        .map(|k| 300.0 * k as f64 / steps as f64)
        .collect();
    let poles: Vec<Vec<Complex64>> = grid
        .iter()
        .map(|&g| check_strain_loop(count, alpha, g))
        .collect();
    for k in 1..grid.len() {
        let (a, b) = (&poles[k - 1], &poles[k]);
        let lost = unmatched(a, b, tol);
        let new = unmatched(b, a, tol);
        assert!(
            lost.is_empty() && new.is_empty(),
            "{count} modes, alpha {alpha}, strain gain {} -> {}: lost {lost:?}, new {new:?}",
            grid[k - 1],
            grid[k]
        );
    }
}

#[test]
fn the_strain_loop_poles_move_continuously_with_the_strain_gain() {
    strain_gain_continuity(20, 0.7904, 6, 0.05);
}

#[test]
#[ignore = "release: 45 modes at every order and a finer gain grid (cargo test --release -- --ignored strain)"]
fn a_strain_loop_on_forty_five_timoshenko_modes_has_verified_and_counted_poles() {
    for alpha in STRAIN_ORDERS {
        check_strain_loop(45, alpha, 300.0);
    }
    for alpha in [0.3, 0.61, 0.99] {
        strain_gain_continuity(20, alpha, 12, 0.05);
    }
    strain_gain_continuity(45, 0.7904, 12, 0.05);
}

/// The eigenvalues (upper half plane and real axis) of `A - B K C` at `alpha = 1`:
/// `x' = (A - B K) x + B k_i z`, `z' = -b . q` (`r = 0`) from the exported ODE `(A, B)` of the
/// arm (`statespace`: the viscous joint folded into `A`) and `K = [K_q, K_v + b_e b]`,
/// balanced by the modal frequencies (`q_i` scaled by `omega_i`, eigenvalues unchanged).
pub(crate) fn order_one_loop_poles(m: &TimoshenkoKvModel, ctl: &Controller) -> Vec<Complex64> {
    let ss = m.state_space();
    let (a, bv) = (&ss.a, &ss.b);
    let n = m.mode_count();
    let sigma = m.balancing_scale();
    {
        let integ = ctl.integral_gain != 0.0;
        let size = 2 * n + usize::from(integ);
        let mut acl = DMatrix::<f64>::zeros(size, size);
        for r in 0..2 * n {
            for c in 0..2 * n {
                let mut k = ctl.state_gain[c];
                if c >= n {
                    k += ctl.hub_damping * m.root_rotation[c - n];
                }
                acl[(r, c)] = a[(r, c)] - bv[r] * k;
            }
            if integ {
                acl[(r, 2 * n)] = bv[r] * ctl.integral_gain;
            }
        }
        if integ {
            for c in 0..n {
                acl[(2 * n, c)] = -m.root_rotation[c];
            }
        }
        // balanced by the modal frequencies (q_i scaled by omega_i), eigenvalues unchanged
        let scale: Vec<f64> = (0..size)
            .map(|k| if k < n { sigma[k] } else { 1.0 })
            .collect();
        let bal = DMatrix::from_fn(size, size, |i, j| acl[(i, j)] * scale[i] / scale[j]);
        bal.complex_eigenvalues()
            .iter()
            .copied()
            .filter(|s| s.im >= 0.0)
            .collect()
    }
}

/// The poles `s = mu^2` (`|arg mu| < pi/2`; upper half plane and real axis) of the
/// commensurate closed loop `D^1/2 x = (A_r - b K_r^T) x` at `alpha = 1/2` on the exported
/// commensurate form (per mode `[q, D^1/2 q, q', D^3/2 q]`), `K_r` with `K_q,i` in slot `q_i`
/// and `K_v,i + b_e b_i` in slot `q_i'`; an integral gain adds `[z, D^1/2 z]`
/// (`D^1/2 z = w`, `D^1/2 w = -theta`) and `k_i z` to the torque; balanced with slot `k` of
/// mode `i` scaled by `omega_i^(-k/2)` (as the model's own `A_r` poles).
pub(crate) fn half_order_loop_poles(m: &TimoshenkoKvModel, ctl: &Controller) -> Vec<Complex64> {
    let ss = m.commensurate_state_space(10).unwrap();
    let n = m.mode_count();
    let per = 4;
    {
        let integ = ctl.integral_gain != 0.0;
        let base = per * n;
        let size = base + if integ { 2 } else { 0 };
        let mut acl = DMatrix::<f64>::zeros(size, size);
        for r in 0..base {
            for c in 0..base {
                acl[(r, c)] = ss.a_r[(r, c)];
            }
        }
        for i in 0..n {
            let kq = ctl.state_gain[i];
            let kv = ctl.state_gain[n + i] + ctl.hub_damping * m.root_rotation[i];
            for r in 0..base {
                acl[(r, per * i)] -= ss.b[r] * kq;
                acl[(r, per * i + 2)] -= ss.b[r] * kv;
            }
        }
        if integ {
            acl[(base, base + 1)] = 1.0;
            for i in 0..n {
                acl[(base + 1, per * i)] = -m.root_rotation[i];
            }
            for r in 0..base {
                acl[(r, base)] = ss.b[r] * ctl.integral_gain;
            }
        }
        // balanced: slot k of mode i scaled by omega_i^(-k/2) (as the model's own A_r poles)
        let sigma = m.balancing_scale();
        let scale: Vec<f64> = (0..size)
            .map(|k| {
                if k < base {
                    sigma[k / per].powf(-((k % per) as f64) / 2.0)
                } else {
                    1.0
                }
            })
            .collect();
        let bal = DMatrix::from_fn(size, size, |i, j| acl[(i, j)] * scale[i] / scale[j]);
        bal.complex_eigenvalues()
            .iter()
            .filter(|mu| mu.arg().abs() < std::f64::consts::FRAC_PI_2)
            .map(|mu| mu * mu)
            .filter(|s| s.im >= 0.0)
            .collect()
    }
}

#[test]
fn a_state_feedback_loop_where_the_order_grid_failed_is_verified_counted_and_continuous() {
    // tests/physics/loop_grid.rs's failure (the grid run on a main before the bordered
    // near-cut Newton, src/poles/timoshenko.rs loop_near_cut_pole): its state-feedback law
    // (K.csv: the hub PD + kd's K plus gains on every flexible q_i, q_i') on 20 modes of the
    // shipped arm, joint.damping 0.5, c = 0 and 7, at orders 0.30-0.33 (and on 45 modes at
    // 0.005-0.17): the finder refused a
    // real pole of the Kelvin-Voigt cluster near -E / K_D (-1.07e4..-1.20e4) at a backward
    // error 1.04e-11..1.46e-11 (its acceptance 1e-11), so `modes --poles` failed. Here, on the
    // grid's own spacing (0.005) at both ends of those ranges, every order is checked as the
    // grid checks it
    // (loop_grid::check_order: the finder's acceptance, the smallest singular value of Z_L
    // written independently <= 1e-10, the principal sheet, the argument principle's count)
    // and neighbouring orders by the implicit-function bound (loop_grid::continuous).
    use crate::loop_grid::{check_order, continuous, loop_scenario, write_gains, LAWS};
    let file = "timoshenko-kv-arm.toml";
    let law = LAWS.iter().find(|l| l.0 == "state").unwrap();
    let cases: [(usize, &[f64]); 3] = [
        (20, &[0.3, 0.305, 0.31, 0.315, 0.32, 0.325, 0.33]),
        (45, &[0.005, 0.01, 0.015]),
        (45, &[0.16, 0.165, 0.17]),
    ];
    for (count, orders) in cases {
        for c in ["0", "7"] {
            let dir = tempfile::tempdir().unwrap();
            let sets: Vec<String> = vec![
                format!("modes.count={count}"),
                format!("joint.stiffness={c}"),
                "joint.damping=0.5".into(),
            ];
            write_gains(dir.path(), file, &sets);
            let set = build::mode_set(&loop_scenario(dir.path(), file, law.1, &sets)).unwrap();
            let mut last: Option<crate::loop_grid::Checked> = None;
            for &alpha in orders {
                let mut s = sets.clone();
                s.push(format!("joint.order={alpha}"));
                let scn = loop_scenario(dir.path(), file, law.1, &s);
                let now = check_order(&scn, &set)
                    .unwrap_or_else(|e| panic!("{count} modes, c {c}, alpha {alpha}: {e}"));
                if let Some(prev) = &last {
                    continuous(prev, &now).unwrap_or_else(|e| panic!("{count} modes, c {c}: {e}"));
                }
                last = Some(now);
            }
        }
    }
}

/// The first-order shift `-(b.x)(K_L(lambda) b.x + w(lambda).x) / (x^T Z_free'(lambda) x)` of a
/// real free-joint eigenvalue `lambda` of `Z_free(s) = J s^2 I + s H + J W2` (`x` its real null
/// vector, by SVD; `Z_free` real symmetric at real `lambda`) under the loop's rank-one term
/// `b (K_L b + K_q + s K_v)^T` (simple-eigenvalue perturbation theory). Its imaginary part
/// comes from `Im K_L(lambda) = d |lambda|^alpha sin(pi alpha)` alone (the rest of `Z_L` is
/// real there), so its sign says the pole's side of the cut.
fn first_order_shift(m: &TimoshenkoKvModel, ctl: &Controller, lam: f64) -> Complex64 {
    let n = m.mode_count();
    let zf = DMatrix::<f64>::from_fn(n, n, |i, j| {
        let d = if i == j {
            m.modal_mass * (lam * lam + m.omega[i] * m.omega[i])
        } else {
            0.0
        };
        d + lam * m.damping[(i, j)]
    });
    let svd = zf.svd(false, true);
    let k = svd.singular_values.imin();
    let x = svd.v_t.as_ref().unwrap().row(k).transpose();
    let b = &m.root_rotation;
    let bx: f64 = (0..n).map(|i| b[i] * x[i]).sum();
    let mut dz = DMatrix::<f64>::from_fn(n, n, |i, j| m.damping[(i, j)]);
    for i in 0..n {
        dz[(i, i)] += 2.0 * m.modal_mass * lam;
    }
    let xdzx = (x.transpose() * &dz * &x)[(0, 0)];
    let sl = Complex64::new(lam, 0.0);
    let kl = m.joint.impedance(sl) + ctl.hub_damping * sl + ctl.integral_gain / sl;
    let wx: f64 = (0..n)
        .map(|i| (ctl.state_gain[i] + lam * ctl.state_gain[n + i]) * x[i])
        .sum();
    -bx * (kl * bx + wx) / xdzx
}

#[test]
fn the_formerly_refused_state_feedback_pole_is_through_the_cut_as_perturbation_theory_says() {
    // the grid's formerly failing pole (20 modes, c = 0, alpha 0.3): the old finder reported a
    // real pole at -10670.806193017783 and refused it (backward error 1.037e-11, measured with
    // x = Z_0^-1 b). The free-joint eigenvalue next to it (a slow root of an overdamped
    // Kelvin-Voigt pair, x^T Z' x > 0) shifts to first order by 2.8775e-7 - 1.1065e-11 i: its
    // real part is the old pole's (to 4e-9 rad/s; asserted to 1e-8 = 1e-12 |s|, the old
    // finder's Newton on phi / G), its imaginary part, from Im K_L alone, is
    // negative: the zero is through the cut (on the next sheet), by 1.17 times the finder's
    // axis 4 u |s| = 9.48e-12. The second-order term (~ 0.14 |shift|^2 per rad/s, the size
    // measured at this law's -47038 eigenvalue, here ~1e-14) cannot change that sign, so the
    // finder's None (bordered Newton's first step into Im s < 0) is the right answer, and the
    // count and continuity of the grid agree with it.
    use crate::loop_grid::{loop_scenario, write_gains, LAWS};
    let file = "timoshenko-kv-arm.toml";
    let law = LAWS.iter().find(|l| l.0 == "state").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let sets: Vec<String> = vec![
        "modes.count=20".into(),
        "joint.stiffness=0".into(),
        "joint.damping=0.5".into(),
    ];
    write_gains(dir.path(), file, &sets);
    let mut s = sets.clone();
    s.push("joint.order=0.3".into());
    let scn = loop_scenario(dir.path(), file, law.1, &s);
    let set = build::mode_set(&scn).unwrap();
    let Some((Arm::TimoshenkoKv(m), ctl)) = build::fractional_loop(&scn, &set).unwrap() else {
        panic!("not a timoshenko-kv fractional loop")
    };
    let hub = tk_loop_gains(&m, &ctl);
    let (_, near) = timoshenko::timoshenko_loop_plant(&m, &hub).unwrap();
    let old = -10670.806193017783;
    let lam = near
        .iter()
        .copied()
        .min_by(|a, b| (a - old).abs().total_cmp(&(b - old).abs()))
        .unwrap();
    let shift = first_order_shift(&m, &ctl, lam);
    println!("lambda {lam}, first-order shift {shift:e}");
    assert!(
        (lam + shift.re - old).abs() <= 1e-8,
        "{lam} + {shift} vs {old}"
    );
    assert!(shift.im < -4.0 * f64::EPSILON * lam.abs(), "{shift}");
    // Z_L is singular to rounding on the lip there (the zero is 1e-11 below it)
    let r = residual(&m, &ctl, Complex64::new(old, 0.0));
    assert!(r <= 1e-15, "{r:e}");
    assert_eq!(timoshenko::loop_near_cut_pole(&m, &hub, lam).unwrap(), None);
}
