//! `statespace --approximate` (issue 12 item 6): the integer-order model with the joint's
//! `s^alpha` replaced by Oustaloup's filter ([`flexlink::model::oustaloup`]) against the exact
//! eb-fractional transfer function ([`Arm::transfer`], the modal closed loop).
//!
//! The error is predicted exactly: every output of the approximation is the exact one times
//! `1 - T_d eps` (`eps = H / s^alpha - 1` the filter's own error, `T_d` the damper's share of the
//! loop, module docs), so `|Y_a/Y - 1| <= |T_d| max_band |eps|`. The matrices' response is
//! computed by LU of `jwI - A` ([`LinearStateSpace::frequency_response`]), independent of the
//! modal formula of `Arm::transfer`; its relative round-off is bounded by
//! `kappa(jwI - A) eps_mach` with `kappa ~ (rho(A) + w) / min(w, min |lambda(A)|)`
//! ([`round_off`]; 1e8 at the bottom of the default band, where the filter's slowest cell is).

use crate::common::arms::{joint, seed_arm};
use flexlink::arm::Arm;
use flexlink::model::oustaloup::{self as ou, FastFrf, Oustaloup};
use flexlink::model::timoshenko_kv::LinearStateSpace;
use num_complex::Complex64;

/// `w -> eps_mach kappa(jwI - A)`, `kappa` estimated by `(rho(A) + w) / min(w, min |lambda(A)|)`.
fn round_off(a: &nalgebra::DMatrix<f64>) -> impl Fn(f64) -> f64 {
    let eig = a.complex_eigenvalues();
    let big = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let small = eig.iter().map(|z| z.norm()).fold(f64::INFINITY, f64::min);
    move |w| f64::EPSILON * (big + w) / w.min(small)
}

/// The cancellation factor of each output: the tip deflection `w(L) - L theta` is a difference
/// of two nearly equal numbers at low frequency (rigid motion), so its relative round-off is
/// that of its terms times `(|w(L)| + L |theta|) / |w(L) - L theta|`.
fn cancellation(y: &[Complex64; 3]) -> [f64; 3] {
    [1.0, 1.0, (y[1].norm() + 0.96 * y[0].norm()) / y[2].norm()]
}

fn arm(order: f64) -> Arm {
    Arm::EbFractional(seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, order)))
}

/// The default approximation of `arm` (the band and order `statespace --approximate` picks).
fn default_approximation(arm: &Arm) -> (LinearStateSpace, ou::Approximation, (f64, f64)) {
    let (plant, freqs) = arm.fractional_plant().unwrap();
    let alpha = plant.order;
    let (lo, hi) = ou::default_band(&freqs).unwrap();
    let n = ou::order_for_ripple(alpha, lo, hi, ou::DEFAULT_RIPPLE);
    let filter = Oustaloup::new(alpha, lo, hi, n).unwrap();
    let approx = ou::approximate(&plant, filter);
    (plant, approx, (lo, hi))
}

fn grid(lo: f64, hi: f64, per_decade: f64) -> Vec<f64> {
    let n = ((hi / lo).log10() * per_decade).ceil() as usize;
    (0..=n)
        .map(|k| lo * (hi / lo).powf(k as f64 / n as f64))
        .collect()
}

#[test]
fn the_exported_frf_is_the_exact_one_times_the_filters_own_error() {
    for alpha in [0.5, 0.3, 0.123456, 0.9] {
        let arm = arm(alpha);
        let (plant, approx, (lo, hi)) = default_approximation(&arm);
        let filter = approx.filter.clone().unwrap();
        let eps_max = grid(lo, hi, 40.0)
            .iter()
            .map(|w| filter.relative_error(Complex64::new(0.0, *w)).norm())
            .fold(0.0, f64::max);
        let mut worst = 0.0f64;
        let kappa_eps = round_off(&approx.system.a);
        for w in grid(lo, hi, 40.0) {
            let s = Complex64::new(0.0, w);
            let exact = arm.transfer(s).unwrap();
            let ours = approx.system.frequency_response(s);
            let t_d = ou::damper_share(&plant, &filter, s);
            let predicted = (t_d * filter.relative_error(s)).norm();
            let amp = cancellation(&exact);
            for k in 0..3 {
                let round_off = kappa_eps(w) * amp[k];
                let rel = (ours[k] - exact[k]).norm() / exact[k].norm();
                // the identity Y_a / Y - 1 = -T_d eps: the matrices are the filter, exactly
                assert!(
                    (rel - predicted).abs() <= round_off,
                    "alpha {alpha} w {w} output {k}: {rel} vs predicted {predicted}"
                );
                // and the bound from the filter's worst error over the band
                assert!(
                    rel <= t_d.norm() * eps_max + round_off,
                    "alpha {alpha} w {w}: {rel} > {} * {eps_max}",
                    t_d.norm()
                );
                worst = worst.max(rel);
            }
        }
        assert!(worst > 0.0);
    }
}

/// Over the arm's own frequencies (its modes and joint corners, 3 decades inside each band
/// edge) the default approximation is good to 1e-3 relative: the edge error there is about
/// `alpha 10^-3` (first order in `w / w_h`) and the ripple 1e-4.
#[test]
fn the_default_approximation_is_good_to_1e_3_over_the_arm() {
    for alpha in [0.5, 0.3, 0.123456, 0.9] {
        let arm = arm(alpha);
        let (_, approx, _) = default_approximation(&arm);
        let (_, freqs) = arm.fractional_plant().unwrap();
        let lo = freqs
            .iter()
            .copied()
            .filter(|w| *w > 0.0)
            .fold(f64::INFINITY, f64::min);
        let hi = freqs.iter().copied().fold(0.0, f64::max);
        let fast = FastFrf::new(&approx.system);
        let e = ou::worst_error(&fast, &|s| arm.transfer(s), lo, hi);
        assert!(e.worst < 1e-3, "alpha {alpha}: {e:?}");
    }
}

#[test]
fn the_approximation_is_stable() {
    for alpha in [0.5, 0.3, 0.123456, 0.9, 0.999] {
        let (_, approx, _) = default_approximation(&arm(alpha));
        let eig = approx.system.a.complex_eigenvalues();
        let worst = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        assert!(
            worst < 0.0,
            "alpha {alpha}: eigenvalue with real part {worst}"
        );
    }
}

/// The Hessenberg response the reports use equals the LU one of the tests.
#[test]
fn the_fast_frf_equals_the_lu_one() {
    let (_, approx, (lo, hi)) = default_approximation(&arm(0.5));
    let fast = FastFrf::new(&approx.system);
    let kappa_eps = round_off(&approx.system.a);
    for w in grid(lo / 10.0, hi * 10.0, 10.0) {
        let s = Complex64::new(0.0, w);
        let a = fast.eval(s);
        let b = approx.system.frequency_response(s);
        let amp = cancellation(&b);
        for k in 0..3 {
            assert!(
                (a[k] - b[k]).norm() <= 2.0 * kappa_eps(w) * amp[k] * b[k].norm(),
                "w {w}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }
}

/// `alpha = 1` or `d = 0`: nothing to approximate; the exact ODE of the modal equations.
#[test]
fn a_viscous_joint_or_no_damper_gives_the_exact_ode() {
    for (c, d, alpha) in [(2.0, 0.5, 1.0), (2.0, 0.0, 0.5)] {
        let m = seed_arm([0.0, 0.01, 0.01, 0.01], joint(c, d, alpha));
        let (plant, _) = Arm::EbFractional(m.clone()).fractional_plant().unwrap();
        assert!(plant.fractional_feedback.is_none());
        let filter = Oustaloup::new(0.5, 1.0, 10.0, 3).unwrap();
        let approx = ou::approximate(&plant, filter);
        assert!(approx.filter.is_none());
        let (a, b) = m.ode_state_space().unwrap();
        assert_eq!(approx.system.a, a);
        assert_eq!(approx.system.b, b);
    }
}
