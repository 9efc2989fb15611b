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
use flexlink::control::Controller;
use flexlink::model::oustaloup::{self as ou, FastFrf, Oustaloup};
use flexlink::model::timoshenko_kv::LinearStateSpace;
use nalgebra::DMatrix;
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

/// The loops checked on the seed arm `m` (a subset of `control_poles.rs`'s: every kind of
/// term): hub PD with kd, PID, PD + tip, PID + tip + back-EMF, full state feedback.
fn loop_laws(
    m: &flexlink::model::eb_fractional::EbFractionalModel,
) -> Vec<(&'static str, Controller)> {
    let n = m.mode_count();
    let strain = [0.0, 1.3e-3, -4.1e-3, 7.7e-3];
    let pid = |g: [f64; 5]| {
        Controller::pid(
            g,
            &m.root_slope,
            &m.tip_displacement,
            m.length,
            &strain,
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
        ("pd-tip-strain", pid([4.0, 0.0, 0.2, 20.0, 300.0])),
        ("pid-tip-emf", emf),
        ("state", state),
    ]
}

/// `Phi(s) = 1 + (c + d s^alpha + b_e s + k_i / s) G_theta + sum_i (K_q,i + s K_v,i) b_i / (J D_i)`,
/// the exact loop's characteristic function, and `G_theta = sum_i b_i^2 / (J D_i)`, written
/// here from the modal data (MODEL.md section 6; the loop's torque balance).
fn loop_phi(
    m: &flexlink::model::eb_fractional::EbFractionalModel,
    ctl: &Controller,
    s: Complex64,
) -> (Complex64, Complex64) {
    let n = m.mode_count();
    let j = &m.joint;
    let z = j.stiffness + j.damping * s.powf(j.order) + ctl.hub_damping * s + ctl.integral_gain / s;
    let (mut g, mut l) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
    for i in 0..n {
        let w = m.omega[i];
        let den = (s * s + 2.0 * m.damping_ratio[i] * w * s + w * w) * m.modal_mass;
        let b = m.root_slope[i];
        g += b * b / den;
        l += (ctl.state_gain[i] + s * ctl.state_gain[n + i]) * b / den;
    }
    (1.0 + z * g + l, g)
}

/// The principal-sheet poles (`Im s >= 0`) of a commensurate matrix `a` of base order `1/m`:
/// its eigenvalues `mu` with `|arg mu| < pi/m`, `s = mu^m`, on `S a S^-1` with `S = scale`.
fn commensurate_poles(a: &DMatrix<f64>, scale: &[f64], m: u32) -> Vec<Complex64> {
    let n = a.nrows();
    let b = DMatrix::from_fn(n, n, |i, j| a[(i, j)] * scale[i] / scale[j]);
    let lim = std::f64::consts::PI / m as f64;
    b.complex_eigenvalues()
        .iter()
        .filter(|mu| mu.arg().abs() < lim - 1e-12)
        .map(|mu| mu.powf(m as f64))
        .filter(|s| s.im >= -1e-9 * s.norm())
        .collect()
}

/// The largest distance, relative to `|p|`, from each of `want` to the nearest of `got`, with
/// the two counts equal.
fn worst_match(what: &str, got: &[Complex64], want: &[Complex64]) -> f64 {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    want.iter()
        .map(|p| {
            got.iter()
                .map(|g| (g - p).norm() / p.norm().max(1e-300))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// `statespace --closed-loop` on a fractional damper of order `k/m`
/// ([`flexlink::model::commensurate::CommensurateStateSpace::close`]) against three answers
/// computed another way:
/// - the matrix: the commensurate closed loop assembled here, independently, from the
///   exported open-loop `A_r`, `b` (`K_q,i` on slot 0 of mode `i`, `K_v,i + b_e b_i` on slot
///   `m` (`q_i'`), the integral as the chain `z, D^1/m z, .., D^(m-1)/m z` whose last
///   `D^1/m` is `r - theta`, `k_i z` in the torque; the `alpha = 1/2` construction of
///   `control_poles.rs` for any `m`): equal to 1e-15 of its largest entry (the same products);
/// - its poles: the principal-sheet eigenvalues `mu^m` (Matignon) against the loop's own pole
///   finder ([`eb_loop_poles_until`], zeros of `1 + K_L G + H`, Newton to 1e-11 on it), to
///   1e-10 relative: the eigenvalues of the balanced matrix (slot `s` of mode `i` scaled by
///   `omega_i^{-s/m}`, entries `~omega^{1/m}`) carry `~n eps kappa` with a well-conditioned
///   simple spectrum, measured below 1e-11;
/// - its transfer function `C (lambda I - A_r)^-1 b`, `lambda = s^{1/m}` (Caputo from rest),
///   against the loop's transfer-function algebra ([`Arm::loop_response`]) to 1e-9 (one LU of
///   a balanced system, as `control_fractional.rs` compares its resolvent).
#[test]
fn the_commensurate_closed_loop_is_the_fractional_loop() {
    use flexlink::arm::eb_loop_poles_until;
    for (k, m) in [(1u32, 2u32), (1, 3), (3, 4), (2, 5)] {
        let model = seed_arm(
            [0.0, 0.01, 0.01, 0.01],
            joint(2.0, 0.5, k as f64 / m as f64),
        );
        let ss = model.commensurate_state_space(16).unwrap();
        let modes = model.mode_count();
        let mu = m as usize;
        let per = 2 * mu;
        for (name, ctl) in loop_laws(&model) {
            let l = ss.close(&ctl, model.length);
            // the construction written here
            let integ = ctl.integral_gain != 0.0;
            let base = per * modes;
            let size = base + if integ { mu } else { 0 };
            let mut own = DMatrix::<f64>::zeros(size, size);
            for r in 0..base {
                for c in 0..base {
                    own[(r, c)] = ss.a_r[(r, c)];
                }
            }
            for i in 0..modes {
                let kq = ctl.state_gain[i];
                let kv = ctl.state_gain[modes + i] + ctl.hub_damping * model.root_slope[i];
                for r in 0..base {
                    own[(r, per * i)] -= ss.b[r] * kq;
                    own[(r, per * i + mu)] -= ss.b[r] * kv;
                }
            }
            if integ {
                for j in 0..mu - 1 {
                    own[(base + j, base + j + 1)] = 1.0;
                }
                for i in 0..modes {
                    own[(base + mu - 1, per * i)] = -model.root_slope[i];
                }
                for r in 0..base {
                    own[(r, base)] = ss.b[r] * ctl.integral_gain;
                }
            }
            let diff = (&l.a_r - &own).amax();
            assert!(diff <= 1e-15 * own.amax(), "{k}/{m} {name}: {diff:e}");
            // the poles
            let scale: Vec<f64> = (0..size)
                .map(|r| {
                    if r < base {
                        let w = model.omega[r / per];
                        let w = if w > 0.0 { w } else { 1.0 };
                        w.powf(-((r % per) as f64) / m as f64)
                    } else {
                        1.0
                    }
                })
                .collect();
            let got = commensurate_poles(&l.a_r, &scale, m);
            let want: Vec<Complex64> = eb_loop_poles_until(&model, &ctl, None)
                .unwrap()
                .iter()
                .map(|p| p.s)
                .collect();
            let e = worst_match(&format!("{k}/{m} {name}"), &got, &want);
            println!(
                "{k}/{m} {name}: {} poles, worst relative distance {e:.2e}",
                want.len()
            );
            assert!(e <= 1e-10, "{k}/{m} {name}: {e:e}");
            // the transfer function
            let arm = Arm::EbFractional(model.clone());
            for w in [0.3, 3.0, 27.0, 100.0, 900.0] {
                let s = Complex64::new(0.0, w);
                let lambda = s.powf(1.0 / m as f64);
                let mat = DMatrix::<Complex64>::from_fn(size, size, |i, j| {
                    let v = Complex64::new(-l.a_r[(i, j)], 0.0);
                    if i == j {
                        v + lambda
                    } else {
                        v
                    }
                });
                let rhs = nalgebra::DVector::<Complex64>::from_fn(size, |i, _| l.b[i].into());
                let x = mat.lu().solve(&rhs).unwrap();
                let exact = arm.loop_response(&ctl, s).unwrap();
                for (o, y) in exact.iter().enumerate().take(2) {
                    let ya: Complex64 = (0..size).map(|j| x[j] * l.c[(o, j)]).sum();
                    let r = (ya - y).norm() / y.norm();
                    assert!(r <= 1e-9, "{k}/{m} {name} output {o} at {w} rad/s: {r:e}");
                }
            }
        }
    }
}

/// `statespace --approximate --closed-loop` ([`Arm::approximate_closed_loop`]): the loop of the
/// approximated arm differs from the exact fractional loop by the filter's own error weighted
/// by the damper's share of the loop. With `Phi` the exact loop's characteristic function
/// ([`loop_phi`], written here) and `Delta = d (H(s) - s^alpha)`, the approximation's is
/// `Phi + Delta G_theta` and every output over the reference carries the same factor:
/// `Y_a / Y - 1 = -Delta G_theta / (Phi + Delta G_theta)` (the open loop's identity, README,
/// with the controller's terms in `Phi`). Checked on the exported matrices' resolvent (LU)
/// against [`Arm::loop_response`] (the exact loop's transfer-function algebra) to the LU's
/// round-off bound [`round_off`] (x 100, as the open-loop test) on the arm's band. So the
/// worst relative error is `max |T_cl| |eps|`, `eps = H / s^alpha - 1` the filter's error
/// (bounded by its ripple mid-band), printed. The eigenvalues: each exact loop pole with an
/// imaginary part, inside the band, is an eigenvalue of the exported `A` moved by the first-
/// order shift `-Delta G_theta / Phi'` (Newton's step on `Phi + Delta G_theta`, `Phi'` by a
/// central difference of step `1e-6 |s|`, error `~1e-12 |s|`): the distance to it is at most
/// 10 % of the shift (second order in the shift) plus 1e-10 |s| (the eigenvalues' round-off),
/// for the poles whose shift is below 1 % of their distance to the cut (`Im s`, the nearest
/// singularity of the perturbation: the second-order term is then ~1 % of the first). The
/// others (near-cut poles, or poles far off the imaginary axis where the filter fits `s^alpha`
/// worse) are printed: their eigenvalue is off by more than first order predicts.
#[test]
fn the_approximate_closed_loop_is_the_exact_loop_times_the_filters_error() {
    for alpha in [0.5, 0.3] {
        let arm = arm(alpha);
        let Arm::EbFractional(model) = &arm else {
            unreachable!()
        };
        let (plant, freqs) = arm.fractional_plant().unwrap();
        let (lo, hi) = ou::default_band(&freqs).unwrap();
        let n = ou::order_for_ripple(alpha, lo, hi, ou::DEFAULT_RIPPLE);
        let filter = Oustaloup::new(alpha, lo, hi, n).unwrap();
        assert!(plant.fractional_feedback.is_some());
        let d = model.joint.damping;
        let lu_round_off = |a: &DMatrix<f64>| round_off(a);
        for (name, ctl) in loop_laws(model) {
            let l = arm.approximate_closed_loop(filter.clone(), &ctl).unwrap();
            let bound = lu_round_off(&l.a);
            let mut worst = (0.0f64, 0.0);
            for w in grid(2.9, 230.0, 40.0) {
                let s = Complex64::new(0.0, w);
                let ya = l.frequency_response(s);
                let y = arm.loop_response(&ctl, s).unwrap();
                let (phi, g) = loop_phi(model, &ctl, s);
                let delta = d * (filter.eval(s) - s.powf(alpha));
                let predicted = -delta * g / (phi + delta * g);
                for o in 0..2 {
                    let e = ya[o] / y[o] - 1.0;
                    let tol = 100.0 * bound(w) + 1e-9 * predicted.norm();
                    assert!(
                        (e - predicted).norm() <= tol,
                        "{alpha} {name} output {o} at {w}: {e} vs {predicted} (tol {tol:e})"
                    );
                    if e.norm() > worst.0 {
                        worst = (e.norm(), w);
                    }
                }
            }
            println!(
                "alpha {alpha} {name}: worst relative FRF error over the arm {:.3e} at {:.1} rad/s",
                worst.0, worst.1
            );
            // the poles inside the band
            let eig: Vec<Complex64> = {
                let k = l.a.nrows();
                let s = &l.scale;
                DMatrix::from_fn(k, k, |i, j| l.a[(i, j)] * s[i] / s[j])
                    .complex_eigenvalues()
                    .iter()
                    .copied()
                    .collect()
            };
            let exact = flexlink::arm::eb_loop_poles_until(model, &ctl, None).unwrap();
            let mut checked = 0;
            for p in exact.iter().map(|p| p.s) {
                if p.im <= 0.0 || p.norm() < lo || p.norm() > hi {
                    continue;
                }
                let h = 1e-6 * p.norm();
                let dphi = |s: Complex64| loop_phi(model, &ctl, s).0;
                let slope = (dphi(p + h) - dphi(p - h)) / (2.0 * h);
                let (_, g) = loop_phi(model, &ctl, p);
                let delta = d * (filter.eval(p) - p.powf(alpha));
                let shift = -delta * g / slope;
                // first order holds where the shift is small against the distance to the
                // cut of s^alpha (the negative real axis, where H has its poles and zeros
                // instead): other poles are only roughly approximated (printed)
                if shift.norm() > 0.01 * p.im {
                    println!(
                        "  pole {p:.6}: |shift| {:.2e} > Im/100, not checked",
                        shift.norm()
                    );
                    continue;
                }
                let near = eig
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
                    .unwrap();
                let miss = (near - p - shift).norm();
                println!(
                    "  pole {p:.6}: eigenvalue {near:.6}, |shift| {:.2e}, miss {miss:.2e}",
                    shift.norm()
                );
                assert!(
                    miss <= 0.1 * shift.norm() + 1e-10 * p.norm(),
                    "{alpha} {name} pole {p}: eigenvalue {near}, predicted shift {shift}"
                );
                checked += 1;
            }
            assert!(checked >= 3, "{alpha} {name}: {checked} poles checked");
        }
    }
}
