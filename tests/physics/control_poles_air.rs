//! The poles of a controller's loop around the fractional damper of timoshenko-kv on an arm
//! with air damping (issue 12): the zeros of `det Z_L(s)`,
//! `Z_L = J s^2 I + s H + J W2 + b (K_L b + K_q + s K_v)^T`, where `H` now damps the rigid
//! rotation (`H_00 > 0`) and couples it to the flexible modes, so the loop's `H(s)` has the drag
//! term `(a_0 + g_0 s) / (s (s + p))` (`src/poles/timoshenko.rs`, "The loop with air damping").
//! The seven laws of `control_poles_timoshenko.rs` at `beam.air_damping` 0.05, 0.5 and 5,
//! checked against answers computed another way:
//! - `alpha = 1`: the eigenvalues of `A - B K C` from the exported ODE matrices (air damping in
//!   `A`);
//! - `alpha = 1/2`: the commensurate closed loop from the exported `A_r`;
//! - `alpha = 0.3, 0.7904`: the smallest singular value of `Z_L` (written in
//!   `control_poles_timoshenko.rs`, not the finder's LU), the argument principle's count;
//! - the loop's `H(s)` of the plant (modal residues, the drag term from the sum rule) against
//!   `w^T Z_0(s)^-1 b` by LU, down to air damping `1e-8` where the direct residues cancel;
//! - continuity: as the air damping goes to 0 the poles tend to the no-air loop's, at the first
//!   order a simple pole's perturbation has.

use flexlink::arm::{tk_loop_gains, Arm};
use flexlink::build;
use flexlink::control::Controller;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use flexlink::poles::{count_zeros, timoshenko};
use flexlink::scenario::{self, Source};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::control_poles_timoshenko::{
    assert_verified, half_order_loop_poles, laws, loop_poles, order_one_loop_poles, residual,
    same_set,
};
use crate::common::bin::scenario;

/// The air damping values of the checks, N s/m^2: weak (the drag pole `-p` far below the
/// rigid scale), moderate and strong.
const AIRS: [f64; 3] = [0.05, 0.5, 5.0];

/// The shipped timoshenko-kv arm with `count` modes, the joint `c = 2`, `d = 0.1` at order
/// `alpha` and `beam.air_damping = air`.
fn arm(count: usize, alpha: f64, air: f64) -> TimoshenkoKvModel {
    let sets = vec![
        format!("modes.count={count}"),
        format!("joint.order={alpha}"),
        "joint.stiffness=2".to_string(),
        "joint.damping=0.1".to_string(),
        format!("beam.air_damping={air}"),
    ];
    let file = scenario("timoshenko-kv-arm.toml");
    let scn = scenario::load(&Source::read(&file).unwrap(), &sets).unwrap();
    let set = build::mode_set(&scn).unwrap();
    match build::linear_arm(&scn, &set).unwrap() {
        Arm::TimoshenkoKv(m) => m,
        other => panic!("not timoshenko-kv: {other:?}"),
    }
}

#[test]
fn air_damped_loop_poles_at_order_one_are_the_eigenvalues_of_a_minus_bkc() {
    // A has the air damping of every mode (the rigid one's H_00 and its coupling); tolerance
    // 1e-10 relative as without air (balanced 10-11 state matrices, errors ~u ||A|| cond)
    for air in AIRS {
        let m = arm(5, 1.0, air);
        assert!(
            m.damping[(0, 0)] > 0.0,
            "air {air}: the rigid mode is damped"
        );
        for (name, ctl) in laws(&m) {
            let theirs = order_one_loop_poles(&m, &ctl);
            same_set(
                &format!("air {air}, {name}"),
                &loop_poles(&m, &ctl),
                &theirs,
                1e-10,
            );
        }
    }
}

#[test]
fn air_damped_loop_poles_at_order_one_half_are_the_commensurate_closed_loop_eigenvalues() {
    // tolerance 1e-6 relative: the eigenvalue condition of the companion form, as without air
    for air in AIRS {
        let m = arm(5, 0.5, air);
        for (name, ctl) in laws(&m) {
            let theirs = half_order_loop_poles(&m, &ctl);
            same_set(
                &format!("air {air}, {name}"),
                &loop_poles(&m, &ctl),
                &theirs,
                1e-6,
            );
        }
    }
}

#[test]
fn air_damped_loop_poles_at_other_orders_make_the_loop_matrix_singular_and_are_counted() {
    // every pole: smallest singular value of Z_L <= 1e-10 of its scale (the finder accepts a
    // backward error of 1e-11 on its own product Z_L x), on the principal sheet; the poles of
    // both half planes number the argument principle's count on the loop's plant (whose
    // contour folds the drag term's s (s + p)) plus the near-cut poles found one by one
    for air in AIRS {
        for alpha in [0.3, 0.7904] {
            let m = arm(5, alpha, air);
            for (name, ctl) in laws(&m) {
                let what = format!("air {air}, alpha {alpha}, {name}");
                let mine = loop_poles(&m, &ctl);
                assert!(!mine.is_empty(), "{what}");
                assert_verified(&m, &ctl, &mine, &what);
                let hub = tk_loop_gains(&m, &ctl);
                let (plant, near_cut) = timoshenko::timoshenko_loop_plant(&m, &hub).unwrap();
                assert!(
                    (0..plant.modes()).any(|i| plant.is_drag(i)),
                    "{what}: no drag term"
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
}

/// `H(s) = sum_i (a_i + g_i s) / D_i(s)` of the loop's plant and `w(s)^T Z_0(s)^-1 b`
/// (`w = K_q + s K_v`) by an LU of `Z_0` written here.
fn loop_h(m: &TimoshenkoKvModel, ctl: &Controller, s: Complex64) -> (Complex64, Complex64) {
    let hub = tk_loop_gains(m, ctl);
    let (plant, near_cut) = timoshenko::timoshenko_loop_plant(m, &hub).unwrap();
    assert!(near_cut.is_empty(), "5 modes: no term left out of H");
    let fb = &plant.feedback;
    let modal: Complex64 = (0..plant.modes())
        .map(|i| (fb.a(i) + fb.g(i) * s) / plant.den(i, s))
        .sum();
    let n = m.mode_count();
    let z0 = DMatrix::from_fn(n, n, |i, j| {
        let diag = if i == j {
            m.modal_mass * (s * s + m.omega[i] * m.omega[i])
        } else {
            Complex64::new(0.0, 0.0)
        };
        diag + s * m.damping[(i, j)]
    });
    let b = DVector::from_fn(n, |i, _| Complex64::new(m.root_rotation[i], 0.0));
    let x = z0.lu().solve(&b).unwrap();
    let direct: Complex64 = (0..n)
        .map(|i| (hub.position[i] + s * hub.velocity[i]) * x[i])
        .sum();
    (modal, direct)
}

#[test]
fn the_loop_plant_h_with_air_damping_is_w_z0_inverse_b() {
    // the drag term's a_0 = rho_0 p (exact rigid residue) and g_0 from the sum rule: the
    // modal H equals w^T Z_0^-1 b at points around the rigid/drag scale and the modes. The
    // direct sum rho_0 + rho_d would carry an error ~u |rho_0| = u |K_q,0 b_0| / H_00, 1e-8
    // of |H| at air 1e-8. Tolerance 1e-10 relative: both sides are O(N) terms of
    // eigenvector residues with errors ~cond u (tkair's check of G met 1e-11).
    let pts = [
        Complex64::new(-0.3, 0.02),
        Complex64::new(0.5, 2.0),
        Complex64::new(-3.0, 40.0),
        Complex64::new(1.0, 600.0),
    ];
    for air in [1e-8, 1e-6, 0.05, 0.5, 50.0] {
        for alpha in [0.5, 0.7904] {
            let m = arm(5, alpha, air);
            for (name, ctl) in laws(&m) {
                for s in pts {
                    let (modal, direct) = loop_h(&m, &ctl, s);
                    let err = (modal - direct).norm() / direct.norm().max(1e-300);
                    assert!(
                        err <= 1e-10,
                        "air {air}, alpha {alpha}, {name}, s = {s}: H modal {modal} vs \
                         direct {direct} ({err:.2e})"
                    );
                }
            }
        }
    }
}

#[test]
fn air_damped_loop_poles_tend_to_the_no_air_loop_poles() {
    // a simple pole moves by O(air) (first order in the damping matrix, air damping enters
    // H linearly): at air 1e-4 and 1e-5 each no-air pole has an air pole within 1e-3 |s|,
    // and the distance falls by 10 +- 30 % per decade (the second-order term is O(air)
    // relative). Poles of the air-damped loop not matched (the drag pole's) lie below the
    // drag scale (|s| <= 100 p, p ~ H_00 / J).
    let alpha = 0.7904;
    let base = arm(5, alpha, 0.0);
    for (k, (name, ctl0)) in laws(&base).into_iter().enumerate() {
        let theirs = loop_poles(&base, &ctl0);
        let mut dist = Vec::new();
        for air in [1e-4, 1e-5] {
            let m = arm(5, alpha, air);
            let ctl = laws(&m).remove(k).1;
            let mine = loop_poles(&m, &ctl);
            let p = m.damping[(0, 0)] / m.modal_mass;
            let mut d = Vec::new();
            for q in &theirs {
                let near = mine
                    .iter()
                    .min_by(|a, b| (*a - q).norm().total_cmp(&(*b - q).norm()))
                    .unwrap();
                let rel = (near - q).norm() / q.norm();
                assert!(rel <= 1e-3, "{name}, air {air}: {q} vs {near} ({rel:.2e})");
                d.push((near - q).norm());
            }
            for s in &mine {
                let matched = theirs.iter().any(|q| (s - q).norm() <= 1e-3 * q.norm());
                assert!(
                    matched || s.norm() <= 100.0 * p,
                    "{name}, air {air}: extra pole {s} above the drag scale {p:.2e}"
                );
            }
            dist.push(d);
        }
        for (i, q) in theirs.iter().enumerate() {
            let ratio = dist[0][i] / dist[1][i];
            assert!(
                (7.0..=13.0).contains(&ratio),
                "{name}: pole {q} moves {:.3e} then {:.3e} (ratio {ratio:.2})",
                dist[0][i],
                dist[1][i]
            );
        }
    }
}

#[test]
fn air_damped_loops_the_search_once_lost_have_verified_and_counted_poles() {
    // three loops of a random CLI sweep that failed while the search was built (exit 2), each
    // now with every pole at an SVD residual <= 1e-10 of Z_L and the count of the argument
    // principle: a weak drag term (air 1e-4: the path from -p lost at a gain ~4e-15 before
    // the loop's drag gain set the step floor), the integrator's zero near -k_i / k_p (air 20,
    // kp 50, ki 0.5: not a balance with s (s + p)), and a strong drag term at alpha 0.99
    // (air 500: the outer radius near 1e77 before the sum-rule bound)
    let pid = |m: &TimoshenkoKvModel, g: [f64; 5]| {
        Controller::pid(
            g,
            &m.root_rotation,
            &m.tip_displacement,
            m.length,
            &vec![0.0; m.mode_count()],
            None,
            None,
        )
    };
    let cases: [(usize, f64, f64, f64, f64, [f64; 5]); 3] = [
        (5, 0.7904, 1e-4, 2.0, 0.5, [4.0, 1.0, 0.2, 2.0, 0.0]),
        (5, 0.5, 20.0, 0.0, 0.1, [50.0, 0.5, 0.2, 1.0, 0.0]),
        (10, 0.99, 500.0, 100.0, 5.0, [50.0, 0.0, 0.2, 1.0, 0.0]),
    ];
    for (count, alpha, air, c, d, gains) in cases {
        let mut m = arm(count, alpha, air);
        m.joint.stiffness = c;
        m.joint.damping = d;
        let ctl = pid(&m, gains);
        let what = format!("{count} modes, alpha {alpha}, air {air}, gains {gains:?}");
        let mine = loop_poles(&m, &ctl);
        for s in mine.iter().filter(|s| s.norm() != 0.0) {
            let r = residual(&m, &ctl, *s);
            assert!(r <= 1e-10, "{what}: pole {s} has residual {r:.2e}");
        }
        let hub = tk_loop_gains(&m, &ctl);
        let (plant, near_cut) = timoshenko::timoshenko_loop_plant(&m, &hub).unwrap();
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
