//! The poles of a controller's loop around the fractional damper of eb-fractional (issue 12
//! item 6): the zeros of `det(I + K(s) P(s)) = 1 + K_L(s) G(s) + H(s)`
//! ([`flexlink::poles::LoopGains`], [`flexlink::arm::eb_loop_poles_until`]). Checked against
//! answers computed another way:
//! - `alpha = 1`: the eigenvalues of `A - B K C` (with the integrator state) assembled here from
//!   the exported ODE matrices `(A, B)` and the controller's state gain;
//! - `alpha = 1/2`: the eigenvalues `mu` of the commensurate closed loop `A_r - b K_r^T`
//!   (state `[q, D^1/2 q, q', D^3/2 q]` per mode, the integrator as `[z, D^1/2 z]`) assembled
//!   here from the exported commensurate form, `s = mu^2` with `|arg mu| < pi/2`;
//! - any `alpha < 1`: each pole zeroes the characteristic function written here from the modal
//!   data (not the finder's evaluation) to 1e-10 relative, and their number is the
//!   argument principle's count;
//! - a PD without kd is the open loop with `c + kp`.

use flexlink::arm::{eb_loop_gains, eb_loop_poles_until, Arm};
use flexlink::control::Controller;
use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::poles::{count_zeros, Plant};
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::arms::{joint, seed_arm};

/// The seed arm (rigid + 3 modes, `xi = 0.01`) with `c = 2`, `d = 0.5` at order `alpha`.
fn arm(alpha: f64) -> EbFractionalModel {
    seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, alpha))
}

/// A strain row of the seed arm's modes (any fixed numbers: the law only sees a gain per mode).
const STRAIN: [f64; 4] = [0.0, 1.3e-3, -4.1e-3, 7.7e-3];

/// The laws checked: hub PD with kd, PID, PD + tip, PD + strain, PID + tip + back-EMF, and a
/// full state feedback (gains on every `q` and `q'`, some non-collocated).
fn laws(m: &EbFractionalModel) -> Vec<(&'static str, Controller)> {
    let n = m.mode_count();
    let pid = |g: [f64; 5]| {
        Controller::pid(
            g,
            &m.root_slope,
            &m.tip_displacement,
            m.length,
            &STRAIN,
            None,
            None,
        )
    };
    let mut emf = pid([3.0, 2.0, 0.2, 5.0, 0.0]);
    emf.hub_damping = 0.15;
    let mut state = pid([0.0; 5]);
    state.state_gain = vec![2.5, -0.4, 0.3, 0.05, 0.3, 0.004, -0.002, 0.001];
    state.reference_gain = 2.5;
    assert_eq!(state.state_gain.len(), 2 * n);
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

/// `phi(s) = 1 + sum_i b_i / (J D_i) [(c + d s^alpha + b_e s + k_i / s) b_i + K_q,i + s K_v,i]`
/// written from the modal data and the law (the loop's torque balance, MODEL.md section 6),
/// and the sum of the magnitudes of its terms.
fn phi(m: &EbFractionalModel, ctl: &Controller, s: Complex64) -> (Complex64, f64) {
    let n = m.mode_count();
    let j = &m.joint;
    let z = j.stiffness + j.damping * s.powf(j.order) + ctl.hub_damping * s + ctl.integral_gain / s;
    let (mut sum, mut scale) = (Complex64::new(1.0, 0.0), 1.0);
    for i in 0..n {
        let w = m.omega[i];
        let d = s * s + 2.0 * m.damping_ratio[i] * w * s + w * w;
        let b = m.root_slope[i];
        let num = z * b + ctl.state_gain[i] + s * ctl.state_gain[n + i];
        let term = b / (m.modal_mass * d) * num;
        sum += term;
        // each term's own pieces: the impedance's and the gains' magnitudes
        let mags = (j.stiffness.abs()
            + j.damping.abs() * s.norm().powf(j.order)
            + ctl.hub_damping.abs() * s.norm()
            + ctl.integral_gain.abs() / s.norm())
            * b.abs()
            + ctl.state_gain[i].abs()
            + s.norm() * ctl.state_gain[n + i].abs();
        scale += (b / (m.modal_mass * d)).norm() * mags;
    }
    (sum, scale)
}

/// The poles of the loop (upper half plane and real axis) by the finder.
fn loop_poles(m: &EbFractionalModel, ctl: &Controller) -> Vec<Complex64> {
    eb_loop_poles_until(m, ctl, None)
        .unwrap()
        .into_iter()
        .map(|p| p.s)
        .collect()
}

/// Eigenvalues with `Im >= 0` of a real matrix.
fn upper_eigenvalues(a: DMatrix<f64>) -> Vec<Complex64> {
    a.complex_eigenvalues()
        .iter()
        .copied()
        .filter(|s| s.im >= 0.0)
        .collect()
}

/// Every pole of `mine` within `tol |s|` of one of `theirs`, same number.
fn same_set(what: &str, mine: &[Complex64], theirs: &[Complex64], tol: f64) {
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
fn at_order_one_the_loop_poles_are_the_eigenvalues_of_a_minus_bkc() {
    // The closed loop x' = (A - B K) x + B k_i z, z' = -b . q (r = 0) from the exported ODE
    // (A, B) of eb-fractional at alpha = 1 (the joint folded in) and the law's K = [K_q, K_v]
    // (tip and strain rows included, and the back-EMF as the gain b_e b on q'). Tolerance
    // 1e-10 relative: the eigenvalues of a balanced 8-9 state matrix with well separated
    // eigenvalues have errors ~ u ||A|| cond ~ 1e-13; the finder's are Newton-refined zeros.
    let m = arm(1.0);
    let (a, bv) = m.ode_state_space().unwrap();
    let n = m.mode_count();
    for (name, ctl) in laws(&m) {
        let integ = ctl.integral_gain != 0.0;
        let size = 2 * n + usize::from(integ);
        let mut acl = DMatrix::<f64>::zeros(size, size);
        for r in 0..2 * n {
            for c in 0..2 * n {
                let mut k = ctl.state_gain[c];
                if c >= n {
                    k += ctl.hub_damping * m.root_slope[c - n];
                }
                acl[(r, c)] = a[(r, c)] - bv[r] * k;
            }
            if integ {
                acl[(r, 2 * n)] = bv[r] * ctl.integral_gain;
            }
        }
        if integ {
            for c in 0..n {
                acl[(2 * n, c)] = -m.root_slope[c];
            }
        }
        let theirs = upper_eigenvalues(acl);
        let mine = loop_poles(&m, &ctl);
        same_set(name, &mine, &theirs, 1e-10);
    }
}

#[test]
fn at_order_one_half_the_loop_poles_are_the_commensurate_closed_loop_eigenvalues() {
    // D^1/2 x = (A_r - b K_r^T) x on the exported commensurate form of alpha = 1/2, K_r with
    // K_q,i in slot q_i and K_v,i + b_e b_i in slot q_i'; an integral gain adds [z, D^1/2 z]
    // (D^1/2 z = w, D^1/2 w = -theta) and k_i z to the torque. Poles s = mu^2, |arg mu| < pi/2.
    // Tolerance 1e-6 relative: the eigenvalue condition of the balanced companion form
    // (tests/physics/poles.rs compares the open loop the same way).
    let m = arm(0.5);
    let ss = m.commensurate_state_space(10).unwrap();
    let n = m.mode_count();
    let per = 4;
    for (name, ctl) in laws(&m) {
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
            let kv = ctl.state_gain[n + i] + ctl.hub_damping * m.root_slope[i];
            for r in 0..base {
                acl[(r, per * i)] -= ss.b[r] * kq;
                acl[(r, per * i + 2)] -= ss.b[r] * kv;
            }
        }
        if integ {
            acl[(base, base + 1)] = 1.0;
            for i in 0..n {
                acl[(base + 1, per * i)] = -m.root_slope[i];
            }
            for r in 0..base {
                acl[(r, base)] = ss.b[r] * ctl.integral_gain;
            }
        }
        let theirs: Vec<Complex64> = acl
            .complex_eigenvalues()
            .iter()
            .filter(|mu| mu.arg().abs() < std::f64::consts::FRAC_PI_2)
            .map(|mu| mu * mu)
            .filter(|s| s.im >= 0.0)
            .collect();
        let mine = loop_poles(&m, &ctl);
        same_set(name, &mine, &theirs, 1e-6);
    }
}

#[test]
fn at_any_order_every_loop_pole_zeroes_the_characteristic_function() {
    // |phi| / scale <= 1e-10 with phi written here from the modal data (the finder accepts
    // 1e-11 on its own evaluation), and the poles (both half planes) number what the argument
    // principle counts on the finder's plant.
    for alpha in [0.3, 0.5, 0.77, 0.9] {
        let m = arm(alpha);
        for (name, ctl) in laws(&m) {
            let mine = loop_poles(&m, &ctl);
            assert!(!mine.is_empty(), "{alpha} {name}");
            for s in &mine {
                let (f, scale) = phi(&m, &ctl, *s);
                assert!(
                    f.norm() <= 1e-10 * scale,
                    "{alpha} {name}: pole {s} leaves |phi| / scale = {:.2e}",
                    f.norm() / scale
                );
            }
            let plant = Plant::new(&m)
                .unwrap()
                .with_loop(eb_loop_gains(&m, &ctl))
                .unwrap();
            let both: usize = mine.iter().map(|s| if s.im > 0.0 { 2 } else { 1 }).sum();
            assert_eq!(count_zeros(&plant).unwrap(), both, "{alpha} {name}");
        }
    }
}

#[test]
fn a_pd_without_kd_has_the_poles_of_the_open_loop_with_c_plus_kp() {
    // the generic loop (kp in the per-mode gains a_i = kp beta_i) against the joint's own
    // finder on the arm with c + kp: the same zeros; both Newton-refined, 1e-12 relative
    for alpha in [0.3, 0.5, 0.9] {
        let m = arm(alpha);
        let kp = 4.0;
        let ctl = Controller::pid(
            [kp, 0.0, 0.0, 0.0, 0.0],
            &m.root_slope,
            &m.tip_displacement,
            m.length,
            &STRAIN,
            None,
            None,
        );
        let mine = loop_poles(&m, &ctl);
        let mut spring = m.clone();
        spring.joint.stiffness += kp;
        let theirs: Vec<Complex64> = Arm::EbFractional(spring)
            .try_poles()
            .unwrap()
            .into_iter()
            .map(|p| p.s)
            .collect();
        same_set(&format!("{alpha}"), &mine, &theirs, 1e-12);
    }
}

#[test]
fn over_a_grid_of_gains_the_loop_poles_are_found_and_counted() {
    // 2 orders x 3 kp x 3 ki x 2 kd x 2 tip gains = 72 loops: every pole zeroes phi (written
    // here) to 1e-10 relative and the finder's count is the argument principle's (checked
    // inside the finder; a disagreement is an error). A real-gain homotopy lost a path on the
    // computed seed arm with kp = 4, ki = 1.5, kd = 0.3, tip 20 (tests/cli/control_poles.rs;
    // a double root on the way); the complex gain path is meant to avoid such meetings.
    let mut cases = 0;
    for alpha in [0.5, 0.8] {
        let m = arm(alpha);
        for kp in [1.0, 4.0, 10.0] {
            for ki in [0.5, 1.5, 5.0] {
                for kd in [0.0, 0.3] {
                    for kw in [0.0, 20.0] {
                        let ctl = Controller::pid(
                            [kp, ki, kd, kw, 0.0],
                            &m.root_slope,
                            &m.tip_displacement,
                            m.length,
                            &STRAIN,
                            None,
                            None,
                        );
                        let poles = eb_loop_poles_until(&m, &ctl, None).unwrap_or_else(|e| {
                            panic!("alpha {alpha} kp {kp} ki {ki} kd {kd} kw {kw}: {e}")
                        });
                        for p in &poles {
                            let (f, scale) = phi(&m, &ctl, p.s);
                            assert!(f.norm() <= 1e-10 * scale, "{alpha} {kp} {ki} {kd} {kw}");
                        }
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 72);
}

#[test]
fn near_order_one_the_loop_poles_approach_the_eigenvalues_of_the_ode_loop() {
    // continuity in alpha: at alpha = 1 - 1e-7 (homotopy, argument principle) every complex
    // pole lies within 1e-5 relative of a pole at alpha = 1 (the ODE loop's eigenvalues,
    // Arm::loop_poles through the exported closed-loop matrices): the poles move by
    // O(|d s^alpha ln s| 1e-7) relative. Real negative poles of alpha = 1 sit on the cut for
    // alpha < 1 (none of them on the principal sheet), so only this direction is checked.
    for (name, ctl) in laws(&arm(1.0)) {
        let near = arm(1.0 - 1e-7);
        // the ODE loop carries a back-EMF in the viscous joint's d (build.rs; its
        // Controller::hub_damping is 0 there)
        let mut viscous = arm(1.0);
        viscous.joint.damping += ctl.hub_damping;
        let mut ode_ctl = ctl.clone();
        ode_ctl.hub_damping = 0.0;
        let ode: Vec<Complex64> = Arm::EbFractional(viscous)
            .loop_poles(&ode_ctl)
            .unwrap()
            .into_iter()
            .map(|p| p.s)
            .collect();
        for s in loop_poles(&near, &ctl).iter().filter(|s| s.im > 0.0) {
            let q = ode
                .iter()
                .min_by(|a, b| (*a - s).norm().total_cmp(&(*b - s).norm()))
                .unwrap();
            assert!(
                (q - s).norm() <= 1e-5 * s.norm(),
                "{name}: pole {s} at 1 - 1e-7 vs {q} at 1"
            );
        }
    }
}
