//! Validation of the time-stepping-free oracle (MODEL.md section 4) against answers computed
//! other ways: the matrix exponential at `alpha = 1`, the forward Laplace transform of the
//! computed response against `Y(s)/s`, the Taylor expansion at `t = 0+`, the large-time
//! asymptotic expansion, continuity in `alpha`, and the commensurate state space `A_r`.

use crate::common::arms::{eb_arm, joint};
use crate::common::oracle::{self, OracleError, StepOracle};
use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::model::input::Input;
use flexlink::poles::{self, PoleError};
use flexlink::quadrature::gauss_legendre;
use num_complex::Complex64;

const PI: f64 = std::f64::consts::PI;

/// A realistic arm: rigid mode + 4 flexible modes at 20, 60, 150, 300 rad/s, J = 0.3,
/// c = 2, d = 0.5.
fn arm(order: f64) -> EbFractionalModel {
    eb_arm(
        &[0.0, 20.0, 60.0, 150.0, 300.0],
        &[0.0, 0.01, 0.015, 0.02, 0.005],
        &[1.0, 2.0, 4.0, 6.5, 9.0],
        &[0.96, -0.35, 0.25, -0.2, 0.15],
        0.3,
        joint(2.0, 0.5, order),
    )
}

/// A lightly damped arm: small modal damping, weak joint damper, small root slopes, so the
/// closed-loop flexible poles sit close to the imaginary axis (damping ratios ~1e-3).
fn light(order: f64) -> EbFractionalModel {
    eb_arm(
        &[0.0, 25.0, 80.0, 170.0],
        &[0.0, 0.002, 0.001, 0.003],
        &[1.0, 1.2, 0.8, 0.5],
        &[0.96, -0.3, 0.2, -0.1],
        0.3,
        joint(2.0, 0.02, order),
    )
}

fn outputs(s: &oracle::ExactSample) -> [f64; 3] {
    [s.hub_angle, s.tip_position, s.joint_torque]
}

/// `[Y_theta, Y_tip, Y_torque](s)` from the model's own transfer functions (principal branch).
fn transfer(model: &EbFractionalModel, s: Complex64) -> [Complex64; 3] {
    let (yt, yw) = model.closed_loop(s);
    let (g, _) = model.open_loop(s);
    let j = &model.joint;
    let torque = 1.0 / (1.0 + (j.stiffness + j.damping * s.powf(j.order)) * g);
    [yt, yw, torque]
}

#[test]
fn alpha_one_residues_equal_matrix_exponential() {
    // Both are exact up to rounding. The residue sum carries ~u * sum|res| ~ 1e-16 of the
    // scale; the scaled matrix exponential (Pade + squaring, ||M t|| <= ~2e3) carries
    // ~u * ||M t|| ~ 2e-13 relative to the peak at worst. 1e-10 of the peak leaves a factor
    // ~500 for the conditioning of e^{Mt}, which is not normal.
    for model in [arm(1.0), light(1.0)] {
        let times: Vec<f64> = (0..2000).map(|i| i as f64 * 2.5e-3).collect();
        let a = oracle::step_response(&model, &times).unwrap();
        let b = oracle::ode_step_response(&model, &times).unwrap();
        for o in 0..3 {
            let peak = a.iter().map(|x| outputs(x)[o].abs()).fold(0.0, f64::max);
            let err = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (outputs(x)[o] - outputs(y)[o]).abs())
                .fold(0.0, f64::max);
            println!(
                "output {o}: max |residue - expm| / peak = {:.2e}",
                err / peak
            );
            assert!(err <= 1e-10 * peak, "output {o}: {err:e} vs peak {peak}");
        }
    }
}

/// `∫_0^T e^{-st} (y(t) - y(inf)) dt` by composite 16-point Gauss-Legendre: geometric panels
/// (ratio 2) on `[1e-9, 1e-3]` for the fractional-power behaviour at `t = 0+`, `[0, 1e-9]` as
/// one panel, then panels of width `h <= 0.005` (a quarter of the shortest period, 2 pi/300).
fn forward_laplace(oracle: &StepOracle, s: Complex64, t_end: f64) -> [Complex64; 3] {
    let (x, w) = gauss_legendre(16);
    let fin = oracle.static_term();
    let mut edges: Vec<f64> = vec![0.0, 1e-9];
    while *edges.last().unwrap() < 1e-3 {
        let e = edges.last().unwrap() * 2.0;
        edges.push(e.min(1e-3));
    }
    let n = ((t_end - 1e-3) / 0.005).ceil() as usize;
    for i in 1..=n {
        edges.push(1e-3 + (t_end - 1e-3) * i as f64 / n as f64);
    }
    let mut sum = [Complex64::new(0.0, 0.0); 3];
    for p in edges.windows(2) {
        let (mid, half) = (0.5 * (p[0] + p[1]), 0.5 * (p[1] - p[0]));
        for (xi, wi) in x.iter().zip(&w) {
            let t = mid + half * xi;
            let y = oracle.values(t);
            let k = half * wi * (-s * t).exp();
            for o in 0..3 {
                sum[o] += k * (y[o] - fin[o]);
            }
        }
    }
    sum
}

#[test]
fn fractional_step_response_transforms_back_to_y_over_s() {
    // For Re s = sigma the tail beyond T = 40/sigma is at most sup|y - y(inf)| e^{-40}/sigma
    // ~ 4e-18 * scale / sigma. The 16-point panels integrate the oscillations (omega h / 2
    // <= 0.75) to round-off. So the transform carries the oracle's own pointwise error times
    // 1/sigma: its branch-cut estimate (~1e-16 of the scale) plus the rounding of the residue
    // sum (~1e-15 of the scale). 1e-12 * scale / sigma bounds both with a margin of 100.
    let cases = [
        (arm(0.3), "arm 0.3"),
        (arm(0.5), "arm 0.5"),
        (arm(0.8), "arm 0.8"),
        (light(0.5), "light 0.5"),
    ];
    for (model, name) in cases {
        let oracle = StepOracle::new(&model).unwrap();
        let fin = oracle.static_term();
        for s in [
            Complex64::new(2.0, 0.0),
            Complex64::new(5.0, 0.0),
            Complex64::new(20.0, 0.0),
            Complex64::new(100.0, 0.0),
            Complex64::new(5.0, 40.0),
        ] {
            let t_end = 40.0 / s.re;
            let got = forward_laplace(&oracle, s, t_end);
            let y = transfer(&model, s);
            for o in 0..3 {
                let want = (y[o] - fin[o]) / s;
                let scale = (y[o].norm() + fin[o].abs()) / s.norm();
                let rel = (got[o] - want).norm() / scale;
                println!("{name} s={s} output {o}: rel err {rel:.2e}");
                assert!(
                    rel <= 1e-12,
                    "{name} s={s} output {o}: {got:?} vs {want}, rel {rel:e}"
                );
            }
        }
    }
}

#[test]
fn continuous_as_alpha_tends_to_one() {
    // y depends analytically on alpha (Y(s) does, for every s on the Bromwich line), so
    // y_alpha - y_1 = a (1 - alpha) + b (1 - alpha)^2 + ...: the difference at 1 - alpha = 2e-3 is
    // twice the one at 1e-3 up to 2 b 1e-6, i.e. a relative 1e-3 b/a. The reference at alpha = 1 is
    // the matrix exponential, and alpha = 0.999, 0.998 (denominators 1000 and 500) go through the
    // continuation-in-alpha root finder, not the companion matrix.
    for model_of in [arm as fn(f64) -> EbFractionalModel, light] {
        let times: Vec<f64> = (0..400).map(|i| i as f64 * 0.0125).collect();
        let exact = oracle::ode_step_response(&model_of(1.0), &times).unwrap();
        let y1 = oracle::step_response(&model_of(0.999), &times).unwrap();
        let y2 = oracle::step_response(&model_of(0.998), &times).unwrap();
        for o in 0..3 {
            let peak = exact
                .iter()
                .map(|x| outputs(x)[o].abs())
                .fold(0.0, f64::max);
            let (mut d1max, mut dev) = (0.0_f64, 0.0_f64);
            for i in 0..times.len() {
                let d1 = outputs(&y1[i])[o] - outputs(&exact[i])[o];
                let d2 = outputs(&y2[i])[o] - outputs(&exact[i])[o];
                d1max = d1max.max(d1.abs());
                dev = dev.max((d2 - 2.0 * d1).abs());
            }
            println!(
                "output {o}: max|y_0.999 - y_1|/peak = {:.2e}, max|d2 - 2 d1|/max|d1| = {:.2e}",
                d1max / peak,
                dev / d1max
            );
            assert!(d1max <= 1e-2 * peak, "output {o}: {d1max} vs peak {peak}");
            assert!(
                dev <= 2e-2 * d1max,
                "output {o}: not first order in 1 - alpha: {dev} vs {d1max}"
            );
        }
    }
}

#[test]
fn initial_behaviour_matches_taylor_expansion() {
    // From rest with T_j = 1 - c theta - d D^alpha theta, each mode is a damped oscillator driven
    // by b_i/J T_j; with beta_i = b_i^2 / J, B = sum beta_i:
    // theta = B t^2/2 - sum(beta 2 xi omega) t^3/6 - d B^2 t^{4-alpha}/Gamma(5-alpha)
    //         + [sum beta (4 xi^2 omega^2 - omega^2) - c B^2] t^4/24 + O(t^{5-alpha}, t^{6-2 alpha}, t^5 omega^3).
    // (x'' + 2 xi omega x' + omega^2 x = 1 from rest: x = t^2/2 - 2 xi omega t^3/6 + (4 xi^2 - 1) omega^2 t^4/24;
    // D^alpha t^2/2 = t^{2-alpha}/Gamma(3-alpha).) The t^{4-alpha} term is compared after
    // subtracting the others; the neglected terms are, relative to it, of order
    // 2 xi omega t, d B t^{2-alpha} Gamma(5-alpha)/Gamma(7-2 alpha), omega_max^2 t^2 (see the bound).
    for (alpha, gamma) in [(0.5, 105.0 * PI.sqrt() / 16.0), (1.0, 6.0)] {
        let model = arm(alpha);
        let jm = model.modal_mass;
        let beta: Vec<f64> = model.root_slope.iter().map(|b| b * b / jm).collect();
        let bsum: f64 = beta.iter().sum();
        let (c, d) = (model.joint.stiffness, model.joint.damping);
        let t3: f64 = (0..5)
            .map(|i| beta[i] * 2.0 * model.damping_ratio[i] * model.omega[i])
            .sum();
        let t4: f64 = (0..5)
            .map(|i| {
                let xw = model.damping_ratio[i] * model.omega[i];
                beta[i] * (4.0 * xw * xw - model.omega[i] * model.omega[i])
            })
            .sum::<f64>()
            - c * bsum * bsum;
        let oracle = StepOracle::new(&model).unwrap();
        for t in [3e-5, 1e-4] {
            let theta = oracle.values(t)[0];
            let rest = theta - bsum * t * t / 2.0 + t3 * t.powi(3) / 6.0 - t4 * t.powi(4) / 24.0;
            let want = -d * bsum * bsum * t.powf(4.0 - alpha) / gamma;
            let wmax: f64 = 300.0;
            let bound = 2.0
                * (t3 / bsum * t + d * bsum * t.powf(2.0 - alpha) + wmax * wmax * t * t)
                + 1e-15 / want.abs();
            let rel = (rest / want - 1.0).abs();
            println!("alpha {alpha} t {t}: theta = {theta:e}, t^(4-alpha) term rel err {rel:.2e} (bound {bound:.1e})");
            assert!(rel <= bound, "alpha {alpha} t {t}: {rest:e} vs {want:e}");
        }
        // theta''(0+) = sum b_i^2 / J: the leading term alone at t = 1e-6, where the next terms
        // are, relative to it, t3 t / (3 B) and 2 d B t^{2-alpha} / Gamma(5-alpha) (bound: twice
        // their sum).
        let t: f64 = 1e-6;
        let ratio = oracle.values(t)[0] / (bsum * t * t / 2.0);
        let next = t3 * t / (3.0 * bsum) + 2.0 * d * bsum * t.powf(2.0 - alpha) / gamma;
        println!(
            "alpha {alpha}: theta(1e-6) / (B t^2/2) - 1 = {:.2e}, next terms {next:.2e}",
            ratio - 1.0
        );
        assert!((ratio - 1.0).abs() <= 2.0 * next, "ratio {ratio}");
        // the joint torque starts at tau = 1 (direct feedthrough)
        assert!((oracle.values(0.0)[2] - 1.0).abs() < 1e-13);
    }
}

#[test]
fn final_value_and_algebraic_decay_at_alpha_one_half() {
    // Near s = 0, Y_theta = (1/c) / (1 + (d/c) s^{1/2} + s^2/(c beta_R) + O(s^4)), beta_R = b_0^2/J.
    // Expanding and inverting term by term (integer powers of s give nothing for t > 0):
    // theta(t) - 1/c = -(d/c^2) t^{-1/2}/Gamma(1/2) - (d^3/c^4) t^{-3/2}/Gamma(-1/2) + O(t^{-5/2})
    //               = -(d/c^2) t^{-1/2}/sqrt(pi) [1 - (d^2/(2 c^2)) t^{-1} + O(t^{-2})].
    // The O(t^{-2}) coefficient is ~0.25 here (from the u^2 cross term 2 (d/c) s^{5/2}/(c beta_R)
    // over Gamma(-3/2)); the bound allows 1. The poles contribute e^{-0.28 t} ~ 0.
    let model = arm(0.5);
    let (c, d) = (model.joint.stiffness, model.joint.damping);
    let oracle = StepOracle::new(&model).unwrap();
    assert!((oracle.static_term()[0] - 1.0 / c).abs() < 1e-15);
    for t in [300.0, 1e3, 1e4, 1e5] {
        let theta = oracle.values(t)[0];
        let lead = -(d / (c * c)) / (PI * t).sqrt();
        let ratio = (theta - 1.0 / c) / lead;
        let want = 1.0 - d * d / (2.0 * c * c * t);
        println!("t {t}: (theta - 1/c)/lead = {ratio:.12}, expansion {want:.12}");
        assert!(
            (ratio - want).abs() <= 1.0 / (t * t) + 1e-15 / lead.abs(),
            "t {t}: {ratio} vs {want}"
        );
    }
}

/// `phi(s) / phi'(s)` with `phi = 1 + K G` (principal branch), `phi'` by a central difference
/// (only to size the Newton correction of an `A_r` eigenvalue, not for any result).
fn newton_correction(model: &EbFractionalModel, s: Complex64) -> Complex64 {
    let (f, _) = poles::characteristic(model, s);
    let h = 1e-6 * s.norm();
    let (fp, _) = poles::characteristic(model, s + h);
    let (fm, _) = poles::characteristic(model, s - h);
    f / ((fp - fm) / (2.0 * h))
}

#[test]
fn poles_match_the_commensurate_state_space_and_zero_the_characteristic_function() {
    // The companion poles are refined by Newton's method, so |phi| is at round-off: relative
    // residual 1e-12 (brief: ~1e-10). The A_r eigenvalues are not refined: the distance to the
    // refined pole must be what one Newton step from the A_r pole predicts, |phi/phi'|, up to a
    // factor 2 (Newton's step is exact to first order) plus round-off 1e-13 |s|.
    for model in [
        arm(1.0),
        arm(0.8),
        arm(0.5),
        arm(0.3),
        light(0.5),
        light(0.25),
        light(0.75),
    ] {
        let alpha = model.joint.order;
        let mine = poles::poles(&model).unwrap();
        let ss = model.commensurate_state_space(20).unwrap();
        let theirs: Vec<Complex64> = ss.poles().unwrap().iter().map(|p| p.s).collect();
        assert_eq!(
            mine.len(),
            theirs.len(),
            "alpha {alpha}: {mine:?} vs {theirs:?}"
        );
        let mut worst_res = 0.0_f64;
        let mut worst_dist = 0.0_f64;
        for p in &mine {
            let (f, scale) = poles::characteristic(&model, *p);
            worst_res = worst_res.max(f.norm() / scale);
            assert!(
                f.norm() <= 1e-12 * scale,
                "alpha {alpha}: pole {p} residual {}",
                f.norm() / scale
            );
            let q = theirs
                .iter()
                .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
                .unwrap();
            let dist = (q - p).norm();
            worst_dist = worst_dist.max(dist / p.norm());
            let allowed = 2.0 * newton_correction(&model, *q).norm() + 1e-13 * p.norm();
            assert!(
                dist <= allowed,
                "alpha {alpha}: {p} vs A_r {q}: {dist:e} > {allowed:e}"
            );
        }
        println!("alpha {alpha}: {} poles, max rel residual {worst_res:.1e}, max |s - s_Ar|/|s| {worst_dist:.1e}", mine.len());
    }
}

#[test]
fn piecewise_constant_inputs_superpose_steps() {
    // T_j = tau - c theta - d D^alpha theta with theta and D^alpha theta continuous, so the joint
    // torque jumps by exactly the jump of the input at each switching time (checked against
    // Input::value), and before the first switch everything is at rest. Across +-1e-9 s the
    // continuous part moves by at most |T_j'| 2e-9 ~ 1e-6 (|T_j'| <~ d B t^{-alpha} ...); the
    // tolerance is 1e-5 of the amplitude.
    let model = arm(0.5);
    let inputs = [
        Input::Step {
            amplitude: 0.7,
            start: 0.05,
        },
        Input::Pulse {
            amplitude: -1.5,
            start: 0.1,
            duration: 0.2,
        },
        Input::BangBang {
            amplitude: 2.0,
            start: 0.0,
            duration: 0.5,
        },
    ];
    for input in &inputs {
        let switches: Vec<f64> = match input {
            Input::Step { start, .. } => vec![*start],
            Input::Pulse {
                start, duration, ..
            } => vec![*start, start + duration],
            Input::BangBang {
                start, duration, ..
            } => vec![*start, start + duration / 2.0, start + duration],
            _ => unreachable!(),
        };
        let mut times = vec![-0.1, switches[0] - 1e-3];
        for &t in &switches {
            times.extend([t - 1e-9, t + 1e-9, t - 1e-6, t + 1e-6]);
        }
        let y = oracle::response(&model, input, &times).unwrap();
        assert_eq!(outputs(&y[0]), [0.0; 3]);
        assert_eq!(outputs(&y[1]), [0.0; 3]);
        for (k, &t) in switches.iter().enumerate() {
            let (before, after) = (&y[2 + 4 * k], &y[3 + 4 * k]);
            let wide = y[5 + 4 * k].hub_angle - y[4 + 4 * k].hub_angle;
            let jump = input.value(t + 1e-9) - input.value(t - 1e-9);
            let got = after.joint_torque - before.joint_torque;
            assert!(
                (got - jump).abs() <= 1e-5 * jump.abs(),
                "{input:?} at {t}: {got} vs {jump}"
            );
            // no jump in the angle: theta is C^1, so its change over 2e-9 s is at most ~1e-3 of
            // that over 2e-6 s (1e-3 where theta' != 0, 1e-6 where theta ~ t^2); a jump would make
            // the two equal. Allowance 2e-3 plus round-off 1e-15.
            let narrow = after.hub_angle - before.hub_angle;
            println!("{input:?} at {t}: torque jump {got} (input {jump}), angle change {narrow:.2e} (1e-3 x wide {:.2e})", 1e-3 * wide);
            assert!(
                narrow.abs() <= 2e-3 * wide.abs() + 1e-15,
                "{narrow} vs {wide}"
            );
        }
    }
    // a step of amplitude a starting at t0 is a times the unit-step response shifted by t0
    let times = [0.3, 0.7, 1.9];
    let unit = oracle::step_response(&model, &times.map(|t| t - 0.05)).unwrap();
    let got = oracle::response(&model, &inputs[0], &times).unwrap();
    for (u, g) in unit.iter().zip(&got) {
        for o in 0..3 {
            assert!((0.7 * outputs(u)[o] - outputs(g)[o]).abs() <= 1e-15);
        }
    }
    let none = oracle::response(&model, &Input::None, &times).unwrap();
    assert!(none.iter().all(|s| outputs(s) == [0.0; 3]));
}

#[test]
fn refuses_what_it_cannot_answer() {
    let sine = Input::Sine {
        amplitude: 1.0,
        start: 0.0,
        frequency: 3.0,
    };
    assert_eq!(
        oracle::response(&arm(0.5), &sine, &[0.1]).unwrap_err(),
        OracleError::UnsupportedInput("sine")
    );
    let mut free = arm(0.5);
    free.joint.stiffness = 0.0;
    assert_eq!(
        oracle::step_response(&free, &[0.1]).unwrap_err(),
        OracleError::NoStaticTerm
    );
    assert_eq!(
        oracle::step_response(&arm(1.5), &[0.1]).unwrap_err(),
        OracleError::Poles(PoleError::InvalidOrder(1.5))
    );
    assert_eq!(
        oracle::ode_step_response(&arm(0.5), &[0.1]).unwrap_err(),
        OracleError::NotViscous(0.5)
    );
    assert!(matches!(
        oracle::step_response(&arm(0.5), &[f64::NAN]),
        Err(OracleError::InvalidTime(_))
    ));
    // the matrix exponential needs no static term: with c = 0 at alpha = 1 the rigid mode drifts
    // at theta' -> 1/d (torque balance tau = d theta' once the transients die out)
    free.joint.order = 1.0;
    let y = oracle::ode_step_response(&free, &[20.0, 21.0]).unwrap();
    assert!(((y[1].hub_angle - y[0].hub_angle) - 1.0 / free.joint.damping).abs() < 1e-9);
}

/// Robustness sweep over `alpha` (companion and continuation paths) and joint damping `d`
/// for both arms: every case must build and its transform at `s = 5 + 3i` must match.
/// Heavy (~70 s in release, the `alpha = 0.05` cases need ~1e4 branch-cut nodes), hence ignored.
/// Recorded (release, 2026-12-12): all 90 cases pass with relative Laplace error <= 1.1e-13,
/// branch-cut error estimates <= 7e-15; a case (oracle set-up plus the 8000-point forward
/// transform) takes 2-7 ms at alpha = 1, 0.2-0.7 s for 0.2 <= alpha < 1, up to 5.6 s at 0.05.
#[test]
#[ignore]
fn sweep_alpha_and_damping() {
    for d in [0.02, 0.5, 5.0] {
        for alpha in [
            0.05,
            0.1,
            0.2,
            1.0 / 3.0,
            0.37,
            0.45,
            0.5,
            0.61,
            2.0 / 3.0,
            0.75,
            0.9,
            0.95,
            0.99,
            0.999,
            1.0,
        ] {
            for (name, mut model) in [("arm", arm(alpha)), ("light", light(alpha))] {
                model.joint.damping = d;
                let t0 = std::time::Instant::now();
                match StepOracle::new(&model) {
                    Ok(o) => {
                        let s = Complex64::new(5.0, 3.0);
                        let got = forward_laplace(&o, s, 8.0);
                        let y = transfer(&model, s);
                        let fin = o.static_term();
                        let rel = (0..3)
                            .map(|k| {
                                (got[k] - (y[k] - fin[k]) / s).norm()
                                    / ((y[k].norm() + fin[k].abs()) / s.norm())
                            })
                            .fold(0.0, f64::max);
                        assert!(rel <= 1e-12, "{name} d={d} alpha={alpha}: {rel:e}");
                        println!("{name} d={d} alpha={alpha:.4}: {} poles, {} nodes, err est {:.1e}, laplace rel {rel:.1e}, {:?}", o.poles().len(), o.branch_nodes(), o.branch_error_estimate().iter().fold(0.0_f64, |a, &b| a.max(b)), t0.elapsed());
                    }
                    Err(e) => panic!("{name} d={d} alpha={alpha:.4}: {e}"),
                }
            }
        }
    }
}

/// Timing of `step_response` at 2000 time points for the 5-mode arm (release build:
/// `cargo test --release --test physics oracle::timing -- --ignored --nocapture`).
#[test]
#[ignore]
fn timing_step_response_2000_points() {
    let times: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
    for alpha in [1.0, 0.8, 0.5, 0.3, 0.999, 0.1] {
        let model = arm(alpha);
        let t0 = std::time::Instant::now();
        let reps = 5;
        for _ in 0..reps {
            std::hint::black_box(oracle::step_response(&model, &times).unwrap());
        }
        let set_up = std::time::Instant::now();
        std::hint::black_box(StepOracle::new(&model).unwrap());
        println!(
            "alpha {alpha}: step_response(2000 points) {:.2?} (set-up alone {:.2?})",
            t0.elapsed() / reps,
            set_up.elapsed()
        );
    }
}

/// Fixed Talbot inversion (Abate and Valko 2004): `f(t) ~ (r/M) [F(r) e^{rt}/2 + sum_{k=1}^{M-1}
/// Re(e^{t s_k} F(s_k) (1 + i sigma_k))]`, `s_k = r theta_k (cot theta_k + i)`,
/// `sigma_k = theta_k + (theta_k cot theta_k - 1) cot theta_k`, `theta_k = k pi/M`, `r = 2M/(5t)`.
fn talbot(f: impl Fn(Complex64) -> Complex64, t: f64, m: usize) -> f64 {
    let r = 2.0 * m as f64 / (5.0 * t);
    let mut sum = 0.5 * (f(Complex64::new(r, 0.0)) * (r * t).exp()).re;
    for k in 1..m {
        let th = k as f64 * PI / m as f64;
        let cot = 1.0 / th.tan();
        let s = Complex64::new(r * th * cot, r * th);
        let sigma = th + (th * cot - 1.0) * cot;
        sum += ((s * t).exp() * f(s) * Complex64::new(1.0, sigma)).re;
    }
    r / m as f64 * sum
}

/// MODEL.md section 4 warns that generic numerical Laplace inversion is silently wrong here. The
/// Talbot contour crosses the imaginary axis at `|Im s| ~ r pi = 2 pi M / (5 t)`: lightly damped
/// poles above it are not enclosed, and their residues are lost. On a well-damped system
/// (rigid mode with the fractional joint, one heavily damped mode) the same code agrees with the
/// oracle, which validates both; on the lightly damped arm it is wrong by far more than 1e-3
/// of the peak, while the oracle matches the matrix exponential to ~1e-13.
/// Recorded (t = 0.1..4 s, M = 32): well damped, hub angle, max error 3.1e-11 of the peak;
/// lightly damped arm (alpha = 1, poles near 25, 80, 170 rad/s, damping ratios ~1e-3), tip
/// position, max error 7.1e-3 of the peak (the oracle: 1.5e-14).
#[test]
fn talbot_inversion_fails_on_lightly_damped_modes() {
    let m = 32;
    // well damped: Talbot converges like 10^{-0.6 M}, limited by round-off ~1e-10 at M = 32
    let mut smooth = light(0.5);
    smooth.omega.truncate(2);
    smooth.damping_ratio = vec![0.0, 0.7];
    smooth.root_slope.truncate(2);
    smooth.tip_displacement.truncate(2);
    smooth.omega[1] = 5.0;
    smooth.joint.damping = 1.0;
    let oracle = StepOracle::new(&smooth).unwrap();
    let times: Vec<f64> = (1..=40).map(|i| i as f64 * 0.1).collect();
    let peak = times
        .iter()
        .map(|&t| oracle.values(t)[0].abs())
        .fold(0.0, f64::max);
    let err = times
        .iter()
        .map(|&t| (talbot(|s| smooth.closed_loop(s).0 / s, t, m) - oracle.values(t)[0]).abs())
        .fold(0.0, f64::max);
    println!(
        "well damped: Talbot vs oracle max error / peak = {:.1e}",
        err / peak
    );
    assert!(err <= 1e-8 * peak);

    let arm = light(1.0);
    let exact = oracle::ode_step_response(&arm, &times).unwrap();
    let peak = exact
        .iter()
        .map(|x| x.tip_position.abs())
        .fold(0.0, f64::max);
    let err = times
        .iter()
        .zip(&exact)
        .map(|(&t, x)| (talbot(|s| arm.closed_loop(s).1 / s, t, m) - x.tip_position).abs())
        .fold(0.0, f64::max);
    let ours = oracle::step_response(&arm, &times).unwrap();
    let our_err = ours
        .iter()
        .zip(&exact)
        .map(|(a, b)| (a.tip_position - b.tip_position).abs())
        .fold(0.0, f64::max);
    println!(
        "lightly damped: Talbot max error / peak = {:.1e}, oracle {:.1e}",
        err / peak,
        our_err / peak
    );
    assert!(err > 1e-3 * peak, "Talbot unexpectedly accurate: {err}");
    assert!(our_err < 1e-10 * peak);
}

/// The branch-cut integrand in its cancellation-free form (`common::oracle::branch`) against a
/// direct evaluation with the model's own `closed_loop` at `s = -r - 0i` (principal powf,
/// arg = -pi): they agree to the rounding of the direct form, ~u |Y| / |Im Y| relative (1e-9
/// covers |Im Y|/|Y| > 1e-6 here).
#[test]
fn integrand_is_minus_im_y_over_pi_r_on_the_lower_side_of_the_cut() {
    use crate::common::oracle::branch::integrand;
    use flexlink::poles::Plant;
    for order in [0.3, 0.5, 0.9] {
        let m = eb_arm(
            &[0.0, 30.0, 90.0],
            &[0.0, 0.01, 0.02],
            &[1.0, 2.5, 4.0],
            &[0.96, -0.4, 0.2],
            0.3,
            joint(2.0, 0.5, order),
        );
        let plant = Plant::new(&m).unwrap();
        for r in [1e-6, 0.3, 2.0, 29.0, 100.0, 1e4] {
            let s = Complex64::new(-r, -0.0);
            let (yt, yw) = m.closed_loop(s);
            let (g, _) = m.open_loop(s);
            let torque = 1.0 / (1.0 + (2.0 + 0.5 * s.powf(order)) * g);
            let want = [yt, yw, torque].map(|y| -y.im / (PI * r));
            let got = integrand(&plant, r);
            for o in 0..3 {
                assert!(
                    (got[o] - want[o]).abs() <= 1e-9 * want[o].abs(),
                    "order {order} r {r} output {o}: {} vs {}",
                    got[o],
                    want[o]
                );
            }
        }
    }
}
