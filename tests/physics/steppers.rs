//! The three steppers of model eb-fractional against answers computed another way (MODEL.md
//! section 4): the matrix exponential at alpha = 1, Richardson convergence at alpha < 1, the
//! algebraic identity of gl and gl-state-space, energy.

#![allow(clippy::needless_range_loop)]

use crate::common::orders::observed_orders;
use flexlink::fractional::HistoryMode;
use flexlink::integrate::{
    simulate, InitialState, Method, NoObserver, Observer, SimulationError, StepOptions, Trajectory,
};
use flexlink::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};
use flexlink::model::input::Input;
use nalgebra::{DMatrix, DVector};

const EPS: f64 = f64::EPSILON;
const METHODS: [Method; 3] = [Method::Gl, Method::GlStateSpace, Method::Trapezoidal];

/// Rigid mode + two flexible modes, like a small arm.
fn model(order: f64, c: f64, d: f64, xi: [f64; 2]) -> EbFractionalModel {
    EbFractionalModel {
        omega: vec![0.0, 15.0, 60.0],
        damping_ratio: vec![0.0, xi[0], xi[1]],
        root_slope: vec![1.0, 2.0, -1.5],
        tip_displacement: vec![0.9, -0.3, 0.1],
        modal_mass: 0.5,
        length: 0.9,
        joint: FractionalJoint {
            stiffness: c,
            damping: d,
            order,
        },
        derivative: Derivative::Caputo,
    }
}

fn run(
    m: &EbFractionalModel,
    input: &Input,
    init: &InitialState,
    method: Method,
    h: f64,
    t: f64,
    every: usize,
) -> Trajectory {
    let opts = StepOptions {
        step: h,
        duration: t,
        method,
        history: HistoryMode::Fast,
        every,
    };
    simulate(m, input, init, &opts, &mut NoObserver).expect("simulation runs")
}

fn last_state(tr: &Trajectory) -> Vec<f64> {
    let k = tr.time.len() - 1;
    tr.q[k].iter().chain(tr.dq[k].iter()).copied().collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn init_moving() -> InitialState {
    InitialState {
        q: vec![0.0, 0.01, -0.002],
        dq: vec![0.5, 0.0, 0.3],
    }
}

/// Exact solution at alpha = 1: x' = F x + G tau, tau constant, by the matrix exponential of
/// the augmented matrix [[F, G tau], [0, 0]].
fn exact_alpha_one(m: &EbFractionalModel, tau: f64, init: &InitialState, t: f64) -> Vec<f64> {
    let n = m.mode_count();
    let jm = m.modal_mass;
    let (c, d) = (m.joint.stiffness, m.joint.damping);
    let mut a = DMatrix::<f64>::zeros(2 * n + 1, 2 * n + 1);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        let w = m.omega[i];
        a[(n + i, i)] -= w * w;
        a[(n + i, n + i)] -= 2.0 * m.damping_ratio[i] * w;
        for k in 0..n {
            let bb = m.root_slope[i] * m.root_slope[k] / jm;
            a[(n + i, k)] -= c * bb;
            a[(n + i, n + k)] -= d * bb;
        }
        a[(n + i, 2 * n)] = m.root_slope[i] / jm * tau;
    }
    let mut x0 = DVector::<f64>::zeros(2 * n + 1);
    for i in 0..n {
        x0[i] = init.q[i];
        x0[n + i] = init.dq[i];
    }
    x0[2 * n] = 1.0;
    let x = (a * t).exp() * x0;
    x.as_slice()[..2 * n].to_vec()
}

#[test]
fn alpha_one_converges_to_the_matrix_exponential_at_the_theoretical_order() {
    // Viscous joint (alpha = 1): the model is an ODE and the matrix exponential is exact.
    // Step torque from t = 0 and a moving initial state. The order estimates from halving h are
    // within 0.1 of the theory once backward Euler's damping of the top mode, relative
    // omega_max^2 h t = 0.07 at the coarsest grid, is small (the next error term).
    let m = model(1.0, 3.0, 0.4, [0.02, 0.01]);
    let tau = 0.7;
    let input = Input::Step {
        amplitude: tau,
        start: 0.0,
    };
    let init = init_moving();
    let t = 0.2;
    let exact = exact_alpha_one(&m, tau, &init, t);
    for method in METHODS {
        let errs: Vec<f64> = [2000, 4000, 8000, 16000]
            .iter()
            .map(|&n| {
                let tr = run(&m, &input, &init, method, t / n as f64, t, n);
                max_diff(&last_state(&tr), &exact)
            })
            .collect();
        let o = observed_orders(&errs);
        eprintln!("{method:?} alpha=1: errors {errs:?} orders {o:.3?}");
        for oi in o {
            assert!(
                (oi - method.order() as f64).abs() < 0.1,
                "{method:?}: observed order {oi}"
            );
        }
    }
}

/// Order estimates from four runs halving h: log2(|x_h - x_h/2| / |x_h/2 - x_h/4|).
fn richardson_orders(
    m: &EbFractionalModel,
    input: &Input,
    init: &InitialState,
    method: Method,
    t: f64,
    ns: &[usize],
) -> Vec<f64> {
    let finals: Vec<Vec<f64>> = ns
        .iter()
        .map(|&n| last_state(&run(m, input, init, method, t / n as f64, t, n)))
        .collect();
    let diffs: Vec<f64> = finals.windows(2).map(|w| max_diff(&w[0], &w[1])).collect();
    observed_orders(&diffs)
}

#[test]
fn fractional_orders_match_the_theory() {
    // alpha < 1: no closed form without the exact-response oracle; Richardson's estimate from
    // successive differences. Trapezoidal: order 2 from rest (solution terms t^2, t^(4-alpha))
    // and with theta'(0) != 0 (t, t^(3-alpha): the starting weights). GL: order 1.
    let input = Input::Step {
        amplitude: 0.7,
        start: 0.0,
    };
    // omega_max^2 h t = 0.07 at the coarsest grid (see above).
    let t = 0.2;
    let ns = [2000, 4000, 8000, 16000];
    for alpha in [0.3, 0.5, 0.8] {
        let m = model(alpha, 3.0, 0.4, [0.02, 0.01]);
        for (name, init) in [
            ("rest", InitialState::at_rest(3)),
            ("moving", init_moving()),
        ] {
            for method in [Method::Gl, Method::Trapezoidal] {
                let o = richardson_orders(&m, &input, &init, method, t, &ns);
                eprintln!("{method:?} alpha={alpha} {name}: orders {o:.3?}");
                for oi in o {
                    assert!(
                        (oi - method.order() as f64).abs() < 0.15,
                        "{method:?} alpha {alpha} {name}: observed order {oi}"
                    );
                }
            }
        }
    }
}

#[test]
fn joint_torque_converges_at_order_two_for_a_moving_hub() {
    // The state converges at order 2 with or without starting weights (the trapezoidal rule
    // averages the alternating error of the CQ away), but D^alpha theta itself, hence the joint
    // torque, carries that error, O(h^(2 - 2 alpha) t^(alpha-1)) for a hub that starts moving
    // (tests/physics/fractional.rs, p = 1): order 1 at alpha = 1/2. The starting weight for t^1
    // removes it; what remains comes from the t^2 part of u_1 and from t^(3-alpha), alternating
    // terms O(h^(3 - 2 alpha)) and O(h^(4 - 3 alpha)): order 2 at alpha = 1/2. (At alpha = 0.8
    // they are O(h^1.4), O(h^1.6) and of opposite signs, so successive differences do not give
    // an order: not asserted; the state is unaffected.)
    let input = Input::Step {
        amplitude: 0.7,
        start: 0.0,
    };
    let init = init_moving();
    let t = 0.2;
    {
        let alpha = 0.5;
        let m = model(alpha, 3.0, 0.4, [0.02, 0.01]);
        let torques: Vec<f64> = [2000usize, 4000, 8000, 16000]
            .iter()
            .map(|&n| {
                let tr = run(&m, &input, &init, Method::Trapezoidal, t / n as f64, t, n);
                *tr.joint_torque.last().unwrap()
            })
            .collect();
        let diffs: Vec<f64> = torques.windows(2).map(|w| (w[0] - w[1]).abs()).collect();
        let o = observed_orders(&diffs);
        eprintln!("alpha {alpha}: joint torque differences {diffs:?} orders {o:.3?}");
        for oi in o {
            assert!((oi - 2.0).abs() < 0.1, "alpha {alpha}: torque order {oi}");
        }
    }
    // the kept values at t = 0 are the initial state
    let m = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    let tr = run(&m, &Input::None, &init, Method::Trapezoidal, 1e-3, 0.01, 1);
    assert_eq!(tr.q[0], init.q);
    assert_eq!(tr.dq[0], init.dq);
    assert_eq!(tr.time.len(), 11);
}

#[test]
fn gl_and_gl_state_space_agree_to_round_off() {
    // (1-z)^(1/m) to the m-th power is 1 - z: the chained GL derivatives of the state space are
    // the backward differences of gl, so the two schemes are identical in exact arithmetic.
    // Rounding: each step solves with (h^-1/m I - A_r), error ~ cond eps |x|, accumulated over
    // N steps of a stable (non-amplifying) recursion: tol = N cond eps max|x|.
    for (alpha, m_den) in [(0.5, 2.0), (1.0 / 3.0, 3.0), (2.0 / 3.0, 3.0), (0.3, 10.0)] {
        let m = model(alpha, 3.0, 0.4, [0.02, 0.01]);
        let input = Input::Sine {
            amplitude: 0.5,
            start: 0.0,
            frequency: 3.0,
        };
        let init = init_moving();
        let (h, t) = (1e-3, 0.5);
        let a = run(&m, &input, &init, Method::Gl, h, t, 1);
        let b = run(&m, &input, &init, Method::GlStateSpace, h, t, 1);
        let ss = m.commensurate_state_space(10).unwrap();
        let mat = DMatrix::<f64>::identity(ss.a_r.nrows(), ss.a_r.nrows()) * h.powf(-1.0 / m_den)
            - &ss.a_r;
        let sv = mat.singular_values();
        let cond = sv.max() / sv.min();
        let mut scale: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for k in 0..a.time.len() {
            for i in 0..3 {
                scale = scale.max(a.q[k][i].abs()).max(a.dq[k][i].abs());
                worst = worst
                    .max((a.q[k][i] - b.q[k][i]).abs())
                    .max((a.dq[k][i] - b.dq[k][i]).abs());
            }
        }
        let n = a.time.len() as f64;
        let tol = n * cond * EPS * scale;
        eprintln!(
            "alpha {alpha}: |gl - gl-state-space| = {worst:.2e} (tol {tol:.2e}, scale {scale:.2e})"
        );
        assert!(worst <= tol, "alpha {alpha}: {worst:e} > {tol:e}");
        // joint torques agree as well
        let tw = max_diff(&a.joint_torque, &b.joint_torque);
        assert!(
            tw <= tol * (3.0 + 0.4 * h.powf(-alpha)) * 10.0,
            "torque {tw:e}"
        );
    }
}

/// Energy `1/2 J sum (dq^2 + omega^2 q^2) + 1/2 c theta^2`.
fn energies(m: &EbFractionalModel, tr: &Trajectory) -> Vec<f64> {
    (0..tr.time.len())
        .map(|k| {
            let q = &tr.q[k];
            let v = &tr.dq[k];
            let th = m.hub_angle(q);
            let modal: f64 = (0..q.len())
                .map(|i| v[i] * v[i] + m.omega[i] * m.omega[i] * q[i] * q[i])
                .sum();
            0.5 * m.modal_mass * modal + 0.5 * m.joint.stiffness * th * th
        })
        .collect()
}

#[test]
fn undamped_energy_is_conserved_to_the_method_accuracy() {
    // d = 0, xi = 0, no input. Trapezoidal = implicit midpoint on a linear system: it conserves
    // the quadratic energy exactly, up to round-off ~ N eps E. Backward Euler loses energy at
    // rate O(h): per step by a factor >= 1/(1 + w_max^2 h^2) (w_max the largest closed-loop
    // frequency); the loss halves with h (order 1).
    let m = model(0.5, 3.0, 0.0, [0.0, 0.0]);
    let init = InitialState {
        q: vec![0.1, 0.01, -0.002],
        dq: vec![0.0, 0.0, 0.0],
    };
    let t = 0.5;
    let k = {
        let n = 3;
        let mut k = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            k[(i, i)] += m.omega[i] * m.omega[i];
            for j in 0..n {
                k[(i, j)] += 3.0 * m.root_slope[i] * m.root_slope[j] / m.modal_mass;
            }
        }
        k.symmetric_eigenvalues().max().sqrt()
    };
    let n = 5000;
    let h = t / n as f64;
    let e = energies(
        &m,
        &run(&m, &Input::None, &init, Method::Trapezoidal, h, t, 1),
    );
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0];
    eprintln!("trapezoidal: max relative energy drift {drift:.2e}");
    assert!(drift <= 10.0 * n as f64 * EPS, "drift {drift:e}");
    let mut losses = Vec::new();
    for n in [5000, 10000] {
        let h = t / n as f64;
        for method in [Method::Gl, Method::GlStateSpace] {
            let e = energies(&m, &run(&m, &Input::None, &init, method, h, t, 1));
            for w in e.windows(2) {
                assert!(
                    w[1] <= w[0] * (1.0 + 1e3 * EPS),
                    "{method:?}: energy increased"
                );
            }
            let bound = 1.0 - (1.0 + k * k * h * h).powf(-(n as f64));
            let loss = 1.0 - e[e.len() - 1] / e[0];
            assert!(loss <= bound, "{method:?}: loss {loss} > {bound}");
            if method == Method::Gl {
                losses.push(loss);
            }
        }
    }
    let ratio = losses[0] / losses[1];
    eprintln!("gl: energy loss {losses:?}, ratio {ratio:.3}");
    assert!((ratio - 2.0).abs() < 0.1, "loss ratio {ratio}");
}

#[test]
fn damped_energy_never_increases() {
    // Viscous joint and modal damping: the energy is non-increasing step by step for all
    // methods (both rules dissipate exactly the discrete damping work). Fractional damper
    // (alpha = 0.5): instantaneous power can change sign, but the damper is a positive operator
    // (its discrete CQ too, Lubich), so E(t) <= E(0).
    let init = InitialState {
        q: vec![0.1, 0.01, -0.002],
        dq: vec![0.0, 0.0, 0.0],
    };
    let (h, t) = (1e-4, 0.5);
    let m1 = model(1.0, 3.0, 0.4, [0.02, 0.01]);
    for method in METHODS {
        let e = energies(&m1, &run(&m1, &Input::None, &init, method, h, t, 1));
        for (k, w) in e.windows(2).enumerate() {
            assert!(
                w[1] <= w[0] * (1.0 + 100.0 * EPS),
                "{method:?} step {k}: {} -> {}",
                w[0],
                w[1]
            );
        }
    }
    let m5 = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    for method in METHODS {
        let e = energies(&m5, &run(&m5, &Input::None, &init, method, h, t, 1));
        let worst = e.iter().copied().fold(0.0, f64::max);
        assert!(
            worst <= e[0] * (1.0 + 1e3 * EPS),
            "{method:?}: {worst} > {}",
            e[0]
        );
        assert!(e[e.len() - 1] < 0.9 * e[0], "{method:?}: no dissipation");
    }
}

#[test]
fn stiff_mode_needs_no_step_restriction() {
    // omega h = 1e3 for the stiff mode: explicit schemes need omega h < 2. All three steppers
    // stay bounded: energy never above its initial value (no input, damped).
    let mut m = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    m.omega[2] = 1e5;
    let init = InitialState {
        q: vec![0.1, 0.01, 1e-4],
        dq: vec![0.2, 0.0, 0.0],
    };
    let h = 1e-2;
    for method in METHODS {
        let tr = run(&m, &Input::None, &init, method, h, 2.0, 1);
        let e = energies(&m, &tr);
        let worst = e.iter().copied().fold(0.0, f64::max);
        assert!(
            worst <= e[0] * 1.01,
            "{method:?}: energy grew to {worst} from {}",
            e[0]
        );
    }
}

#[test]
fn caputo_and_riemann_liouville() {
    // From rest the two derivatives coincide (theta(0) = 0): identical runs.
    let mut m = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    let input = Input::Step {
        amplitude: 0.7,
        start: 0.0,
    };
    let rest = InitialState::at_rest(3);
    let a = run(&m, &input, &rest, Method::Trapezoidal, 1e-3, 0.2, 1);
    m.derivative = Derivative::RiemannLiouville;
    let b = run(&m, &input, &rest, Method::Trapezoidal, 1e-3, 0.2, 1);
    assert_eq!(a, b);
    // With theta(0) != 0 they differ by the response to -d theta(0) t^-alpha / Gamma(1-alpha);
    // all three steppers converge to the same RL solution (GL at order 1).
    let init = InitialState {
        q: vec![0.1, 0.0, 0.0],
        dq: vec![0.0; 3],
    };
    let t = 0.2;
    let fine = last_state(&run(
        &m,
        &Input::None,
        &init,
        Method::Trapezoidal,
        t / 16000.0,
        t,
        16000,
    ));
    for method in METHODS {
        let e1 = max_diff(
            &last_state(&run(&m, &Input::None, &init, method, t / 1000.0, t, 1000)),
            &fine,
        );
        let e2 = max_diff(
            &last_state(&run(&m, &Input::None, &init, method, t / 2000.0, t, 2000)),
            &fine,
        );
        let o = (e1 / e2).log2();
        eprintln!("RL {method:?}: errors {e1:.2e} {e2:.2e}, order {o:.2}");
        // GL: 1; trapezoidal: at least 2 - alpha = 1.5 (the singular forcing makes
        // q' ~ t^(1-alpha), see the module docs; at these h the O(h^2) term still dominates).
        if method == Method::Trapezoidal {
            assert!(o > 1.4, "{method:?}: RL order {o}");
        } else {
            assert!((o - 1.0).abs() < 0.15, "{method:?}: RL order {o}");
        }
    }
}

#[test]
fn fast_and_direct_history_give_the_same_run() {
    // The history sums differ by <~ (n + 16 log2 N) eps sum|w||x| per step (tests/physics/fractional.rs);
    // with sum|w| <= 2 for GL weights and a dissipative (non-amplifying) recursion, the runs
    // differ by at most N times that: tol = N (N + 16 log2 N) eps * 2 max|x|, loose but derived.
    let m = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    let input = Input::Sine {
        amplitude: 0.5,
        start: 0.0,
        frequency: 3.0,
    };
    let init = init_moving();
    let n = 3000;
    for method in METHODS {
        let mk = |history| StepOptions {
            step: 1e-4,
            duration: n as f64 * 1e-4,
            method,
            history,
            every: 1,
        };
        let a = simulate(&m, &input, &init, &mk(HistoryMode::Fast), &mut NoObserver).unwrap();
        let b = simulate(&m, &input, &init, &mk(HistoryMode::Direct), &mut NoObserver).unwrap();
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for k in 0..a.time.len() {
            worst = worst
                .max(max_diff(&a.q[k], &b.q[k]))
                .max(max_diff(&a.dq[k], &b.dq[k]));
            scale = scale.max(
                a.q[k]
                    .iter()
                    .chain(&a.dq[k])
                    .fold(0.0, |s, x| s.max(x.abs())),
            );
        }
        let nf = n as f64;
        let tol = nf * (nf + 16.0 * nf.log2()) * EPS * 2.0 * scale;
        eprintln!(
            "{method:?}: |fast - direct| = {worst:.2e} ({:.1} eps max|x|)",
            worst / (EPS * scale)
        );
        assert!(worst <= tol, "{method:?}: {worst:e} > {tol:e}");
    }
}

#[derive(Default)]
struct Counter {
    init: usize,
    steps: Vec<usize>,
    finals: usize,
}

impl Observer for Counter {
    fn observe_init(&mut self, total: usize) {
        self.init = total;
    }
    fn observe_step(&mut self, step: usize) {
        self.steps.push(step);
    }
    fn observe_final(&mut self) {
        self.finals += 1;
    }
}

#[test]
fn bookkeeping_observer_and_errors() {
    let m = model(0.5, 3.0, 0.4, [0.02, 0.01]);
    let input = Input::Step {
        amplitude: 0.7,
        start: 0.0,
    };
    let opts = StepOptions {
        step: 1e-3,
        duration: 3.0,
        method: Method::Gl,
        history: HistoryMode::Fast,
        every: 7,
    };
    let mut obs = Counter::default();
    let tr = simulate(&m, &input, &InitialState::at_rest(3), &opts, &mut obs).unwrap();
    assert_eq!(tr.steps, 3000);
    assert_eq!(obs.init, 3000);
    assert_eq!(obs.steps, vec![1024, 2048]);
    assert_eq!(obs.finals, 1);
    assert_eq!(tr.time.len(), 3000 / 7 + 2);
    assert_eq!(*tr.time.last().unwrap(), 3.0);
    assert_eq!(tr.time[1], 7e-3);

    let mut bad = m.clone();
    bad.joint.order = 0.123456;
    let err = simulate(
        &bad,
        &input,
        &InitialState::at_rest(3),
        &StepOptions {
            method: Method::GlStateSpace,
            ..opts
        },
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(matches!(err, SimulationError::Unsupported { .. }));
    assert!(err.to_string().contains("gl"), "{err}");

    let huge = Input::Step {
        amplitude: 1e308,
        start: 0.0,
    };
    for method in METHODS {
        let err = simulate(
            &m,
            &huge,
            &InitialState::at_rest(3),
            &StepOptions { method, ..opts },
            &mut NoObserver,
        )
        .unwrap_err();
        match err {
            SimulationError::NonFinite { time, .. } => assert!(time > 0.0 && time <= 3.0),
            e => panic!("{method:?}: {e}"),
        }
        assert!(err_msg(&m, &huge, method, opts).contains("reduce simulation.step"));
    }
}

fn err_msg(m: &EbFractionalModel, input: &Input, method: Method, opts: StepOptions) -> String {
    simulate(
        m,
        input,
        &InitialState::at_rest(3),
        &StepOptions { method, ..opts },
        &mut NoObserver,
    )
    .unwrap_err()
    .to_string()
}
