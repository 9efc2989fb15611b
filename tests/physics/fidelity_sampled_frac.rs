//! Sampled and saturated loops on the FRACTIONAL joint against an exact answer (issue 12:
//! `control.sample_rate`, `control.torque_limit`; MODEL.md section 6), eb-fractional and
//! timoshenko-kv linear, Caputo and Riemann-Liouville (`joint.derivative`, SPEC.md).
//!
//! **The independent answer.** The plant is linear and time-invariant (its memory included),
//! and with a zero-order hold its torque is piecewise constant, `u_k` on `[kT, (k+1)T)`. So at
//! the sample instants, by superposition of torque steps,
//! ```text
//! y(kT) = y_free(kT) + sum_{j<k} (u_j - u_{j-1}) y_step((k-j)T),     u_{-1} = 0,
//! ```
//! for `y = theta`, `y = theta'` and the tip position `y = w(L)`, with `y_free` the zero-input response from `theta(0) =
//! theta_0` (a rigid rotation, `q'(0) = 0`) and `y_step` the unit torque-step response from
//! rest, each at multiples of `T` only. Both come from the Laplace transform of the open-loop
//! plant (the joint `K(s) = c + d s^alpha` included, `G_p = Theta / U`): `G_p = G / (1 + K G)`
//! with eb-fractional's modal `G` (`EbFractionalModel::open_loop`), timoshenko-kv's
//! `TimoshenkoKvModel::transfer` (as `fidelity_rl.rs`, `fidelity_rl_tk.rs`, whose oracles were
//! validated on these transforms), and
//! ```text
//! L[theta_step] = G_p / s,    L[theta_step'] = G_p,
//! L[theta_free] = theta_0 / s + G_p (I - K theta_0 / s),   L[theta_free'] = G_p (s I - K theta_0),
//! ```
//! `I = d s^(alpha - 1) theta_0` for Caputo (`L[D^alpha theta] = s^alpha Theta - s^(alpha-1)
//! theta_0`), `0` for Riemann-Liouville (a bounded `theta` has no initial term), each inverted by
//! the Fourier series on the Bromwich line (`common::oracle::pde::fourier_inverse`) with its
//! asymptotic series (`G_p ~ beta / s^2 + gamma / s^3`, `beta = b.b / J`, and the joint's
//! fractional powers) taken out as powers of `s + a` and added back in closed form
//! ([`Asymptote`]). No time stepping, no poles, no residues.
//!
//! The controller then gives `u_k` from the samples, by the words of SPEC.md / MODEL.md section
//! 6: `u_k = sat(kp e_k - kd theta'_k + ki z_k - k_w (w(L) - L theta)_k)`, `e_k = r(kT) -
//! theta(kT)` (derivative on the measurement: the measured `theta'`; `k_w` the tip gain), the
//! clip `clamp(u, -u_max, u_max)`, and the integral held "while saturated and the error would
//! drive it further" (`u_k != cmd_k` and `e_k cmd_k > 0`), else `z_{k+1} = z_k + T e_k` (the
//! rectangle sum: the one freedom MODEL.md leaves, the rule `src/integrate/closed_loop.rs`
//! documents; were it another rule, the `alpha = 1` check against flexlink's exact loop below
//! would fail at the first sample after saturation). This covers saturation and anti-windup
//! exactly; a decision is safe when its margin (`| |cmd| - u_max |`, `|e|` where saturated)
//! exceeds the compared command's error, asserted below.
//!
//! **Validation of the oracle.** At `alpha = 1` (a viscous joint: finite state) against the
//! exact discrete loop computed here, `x_{k+1} = e^{AT} x_k + int_0^T e^{As} ds B u_k` from the
//! exported state space (`ode_state_space`, `state_space`) by a matrix exponential (Van Loan),
//! the same law on the samples; and against flexlink's own exact sampled loop
//! (`Method::Exact`, `closed_loop`): both to 1e-9 of `theta_0` and of the peak tip (measured
//! 2.2e-11 .. 4.3e-11, the law's commands to 2e-11 N m). At each `alpha < 1` by its truncation
//! (terms `K/2` against `K`: at most 1.1e-10 of the scale, measured; below 1e-3 of every
//! compared error, asserted). A law without the anti-windup in the oracle leaves flexlink 2 %
//! to 35 % of the scale away at every step (orders 0.00: measured once, by hand).
//!
//! **The claim.** flexlink's `trapezoidal` loop (samples aligned: `T / h` whole) converges to
//! the oracle at the stepper's order 2 (observed orders in [1.75, 2.6], the band of
//! tests/physics/steppers_vs_oracle.rs), saturated and with the integrator held, for Caputo
//! from rest under a reference step and Riemann-Liouville from `theta(0) = 0.1`. Measured at
//! `h = T/20 .. T/160`: hub angle 1.99 .. 2.05, tip 1.92 .. 2.01 (eb-fractional 0.5, 0.7904,
//! timoshenko-kv 0.5), 11 to 27 of the 41 samples saturated; with tip feedback (timoshenko-kv
//! 0.5, 16 saturated) hub 1.955 .. 1.997, tip 2.006 .. 2.056. In release at 0.3, 0.7, 0.9 (both
//! models) and 0.7904 (timoshenko-kv), with tip feedback at 0.5 (eb-fractional), `h = T/40 ..
//! T/640`: hub 1.986 .. 2.021, tip 1.987 .. 2.016 (eb-fractional RL at 0.9 the lowest, 1.987
//! rising to 1.992).
//!
//! **The size of the error** (4e-4 of `theta_0` at `T/20`, `alpha = 0.5`, against 2e-5 at
//! `alpha = 1` through the same stepper) is the trapezoidal convolution quadrature's on a torque
//! step: measured once on the open-loop unit step of the seed arm at `h = T/20`, 1.33e-4
//! rad/(N m) at `alpha = 0.5`, 2.3e-5 at 0.7904, 6.3e-6 at 1, the same to 2e-12 (relative)
//! whether the step is at `t = 0` or at `t = 0.1 s` (an interior jump costs the scheme nothing
//! more), superposed over the loop's torque jumps (their sum `sum |u_j - u_(j-1)|`, 0.33 to 1.40
//! N m, is printed by the order tests).

use crate::common::arms::{joint, seed_arm};
use crate::common::oracle::pde::fourier_inverse;
use crate::common::orders::observed_orders;
use crate::fidelity_rl_tk::rl_arm;
use flexlink::arm::Arm;
use flexlink::control::Controller;
use flexlink::fractional::{gamma, HistoryMode};
use flexlink::integrate::{
    eb_fractional, timoshenko_kv, InitialState, Method, NoObserver, StepOptions,
};
use flexlink::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};
use flexlink::model::input::Input;
use flexlink::model::timoshenko_kv::TimoshenkoKvModel;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// The run, and the Bromwich series' `t_max`, s.
const DURATION: f64 = 0.4;
/// The sample period `T` (100 Hz), s.
const PERIOD: f64 = 0.01;
/// Samples after `t = 0` in the run.
const SAMPLES: usize = 40;
/// `theta(0)` of the Riemann-Liouville case, and the reference step of the Caputo case, rad.
const THETA0: f64 = 0.1;
/// The torque limit, N m: below the loop's first command `kp * 0.1 = 0.5`.
const LIMIT: f64 = 0.3;
/// The shift `a` of the subtracted asymptotes, 1/s.
const DECAY: f64 = 25.0;
/// The Bromwich series' terms (validated by the truncation test at half of them).
const TERMS: usize = 100_000;
/// The tip gain `k_w` of the third case, N m/m, on `-(w(L) - L theta)`.
const TIP_GAIN: f64 = 20.0;
/// The PID `(kp, ki, kd)`: N m/rad, N m/(rad s), N m s/rad.
const GAINS: (f64, f64, f64) = (5.0, 20.0, 0.02);

/// The plant seen by the held torque.
#[derive(Clone)]
enum Plant {
    Eb(EbFractionalModel),
    Tk(TimoshenkoKvModel),
}

impl Plant {
    /// The seed arm (rigid + 3 modes, 1 % modal damping) with the joint `(2, 0.5, alpha)`.
    fn eb(alpha: f64, derivative: Derivative) -> Self {
        let mut m = seed_arm([0.0, 0.01, 0.01, 0.01], joint(2.0, 0.5, alpha));
        m.derivative = derivative;
        Plant::Eb(m)
    }
    /// `fidelity_rl_tk.rs`'s Timoshenko arm (3 modes, Kelvin-Voigt and air damping), `c = 2`.
    fn tk(alpha: f64, derivative: Derivative) -> Self {
        let mut m = rl_arm(2.0, alpha);
        m.derivative = derivative;
        Plant::Tk(m)
    }
    fn name(&self) -> &'static str {
        match self {
            Plant::Eb(_) => "eb-fractional",
            Plant::Tk(_) => "timoshenko-kv",
        }
    }
    fn joint(&self) -> FractionalJoint {
        match self {
            Plant::Eb(m) => m.joint,
            Plant::Tk(m) => m.joint,
        }
    }
    /// Whether the initial term is Caputo's (also every `alpha = 1`).
    fn caputo(&self) -> bool {
        let d = match self {
            Plant::Eb(m) => m.derivative,
            Plant::Tk(m) => m.derivative,
        };
        d == Derivative::Caputo || self.joint().order == 1.0
    }
    /// The hub gains `b`, the tip gains, the length, the modal mass `J`.
    fn gains(&self) -> (&[f64], &[f64], f64, f64) {
        match self {
            Plant::Eb(m) => (&m.root_slope, &m.tip_displacement, m.length, m.modal_mass),
            Plant::Tk(m) => (
                &m.root_rotation,
                &m.tip_displacement,
                m.length,
                m.modal_mass,
            ),
        }
    }
    /// `beta = b.b / J`: `G_p ~ beta / s^2`.
    fn beta(&self) -> f64 {
        self.coefficients(self.gains().0).0
    }
    /// `(beta_y, gamma_y)` of `G_y = beta_y s^-2 + gamma_y s^-3 + ...`, the arm without its joint
    /// from the torque to the output `y = o . q` (`o = b`: the hub angle; `Phi(L)`: the tip):
    /// `beta_y = o.b / J`, `gamma_y = -o.H.b / J^2`, `H` the damping matrix of the modal
    /// equations `J q'' + H q' + J W2 q = b T` (`2 xi omega J` on eb-fractional's diagonal).
    fn coefficients(&self, o: &[f64]) -> (f64, f64) {
        let (b, _, _, jm) = self.gains();
        let n = b.len();
        let h = |i: usize, k: usize| match self {
            Plant::Eb(m) if i == k => 2.0 * m.damping_ratio[i] * m.omega[i] * jm,
            Plant::Eb(_) => 0.0,
            Plant::Tk(m) => m.damping[(i, k)],
        };
        let ob: f64 = (0..n).map(|i| o[i] * b[i]).sum();
        let ohb: f64 = (0..n)
            .flat_map(|i| (0..n).map(move |k| (i, k)))
            .map(|(i, k)| o[i] * h(i, k) * b[k])
            .sum();
        (ob / jm, -ohb / (jm * jm))
    }
    /// `G_p(s)`: the motor torque to the hub angle and to the tip position, joint included.
    fn gp(&self, s: Complex64) -> [Complex64; 2] {
        match self {
            Plant::Eb(m) => {
                let (g, g_tip) = m.open_loop(s);
                let phi = 1.0 + m.joint.impedance(s) * g;
                [g / phi, g_tip / phi]
            }
            Plant::Tk(m) => {
                let t = m.transfer(s);
                [t[0], t[1]]
            }
        }
    }
    /// The exported state space `x' = A x + B tau` (`alpha = 1`).
    fn state_space(&self) -> (DMatrix<f64>, DVector<f64>) {
        match self {
            Plant::Eb(m) => m.ode_state_space().expect("a viscous joint"),
            Plant::Tk(m) => {
                let ss = m.state_space();
                (ss.a, ss.b)
            }
        }
    }
    fn arm(&self) -> Arm {
        match self {
            Plant::Eb(m) => Arm::EbFractional(m.clone()),
            Plant::Tk(m) => Arm::TimoshenkoKv(m.clone()),
        }
    }
    fn mode_count(&self) -> usize {
        self.gains().0.len()
    }
}

/// A plant's constructor from `alpha` and the derivative ([`Plant::eb`], [`Plant::tk`]).
type MakePlant = fn(f64, Derivative) -> Plant;

/// A case: the plant, `theta(0)` and the reference step (from `t = 0`).
struct Case {
    plant: Plant,
    theta0: f64,
    reference: f64,
    /// The law's tip gain `k_w`, N m/m.
    tip_gain: f64,
}

impl Case {
    fn label(&self) -> String {
        let j = self.plant.joint();
        let d = if self.plant.caputo() { "Caputo" } else { "RL" };
        format!(
            "{} alpha {} {d}, theta0 {}, r {}, k_w {}",
            self.plant.name(),
            j.order,
            self.theta0,
            self.reference,
            self.tip_gain
        )
    }
    /// The reference as flexlink's input.
    fn reference_input(&self) -> Input {
        if self.reference == 0.0 {
            Input::None
        } else {
            Input::Step {
                amplitude: self.reference,
                start: 0.0,
            }
        }
    }
}

/// `[theta, theta', w(L)]` at `t_k = k T`, `k = 0..=SAMPLES`, of the free and the unit-step
/// responses.
struct Responses {
    free: Vec<[f64; 3]>,
    step: Vec<[f64; 3]>,
}

fn sample_times() -> Vec<f64> {
    (0..=SAMPLES).map(|k| k as f64 * PERIOD).collect()
}

/// An asymptotic series `sum c_m s^(p_m)` (`p_m < 0`) of a transform, taken out of the Bromwich
/// series and added back in closed form. Each power is written in shifted powers, `s^p = (s+a)^p
/// (1 - a/(s+a))^p = sum_n binom(p, n) (-a)^n (s+a)^(p-n)` (`n <= 2`, the rest `O(s^(p-3))`),
/// bounded in time (`L^-1[(s+a)^q] = t^(-q-1) e^(-at) / Gamma(-q)`), so it does not alias.
/// Whatever the coefficients, the subtraction and the addition cancel: they only speed up the
/// series (its truncation is measured, [`assert_converges`]).
struct Asymptote(Vec<(f64, f64)>);

impl Asymptote {
    /// The shifted terms `(coefficient, q)`.
    fn shifted(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for &(c, p) in &self.0 {
            if c == 0.0 {
                continue;
            }
            let mut binom = 1.0;
            for n in 0..3 {
                out.push((c * binom * (-DECAY).powi(n), p - n as f64));
                binom *= (p - n as f64) / (n as f64 + 1.0);
            }
        }
        out
    }
    fn transform(terms: &[(f64, f64)], s: Complex64) -> Complex64 {
        terms.iter().map(|&(c, q)| c * (s + DECAY).powf(q)).sum()
    }
    fn inverse(terms: &[(f64, f64)], t: f64) -> f64 {
        terms
            .iter()
            .map(|&(c, q)| c * t.powf(-q - 1.0) * (-DECAY * t).exp() / gamma(-q))
            .sum()
    }
}

/// The responses of the module docs by the Bromwich series with `terms` terms, each less its
/// asymptotic series ([`Asymptote`]). With `G = beta s^-2 + gamma s^-3 + ...` the arm without the
/// joint (`gamma = -b.H.b / J^2`, `H` the damping matrix: `2 xi omega J` on eb-fractional's
/// diagonal) and `K_e = K` for Riemann-Liouville, `c` for Caputo (where `I - K theta_0 / s = -c
/// theta_0 / s`), the free rate is `-theta_0 K_e G_p` and `K_e G_p = K_e G - K G K_e G + ...`:
/// ```text
/// K_e G_p = d_e beta s^(alpha-2) + c beta s^-2 + d_e gamma s^(alpha-3) + c gamma s^-3
///           - d_e^2 beta^2 s^(2 alpha-4) + O(s^(alpha-4)),      d_e = d (RL), 0 (Caputo),
/// ```
/// the free angle's the same over `s`; the step's `G_p = beta s^-2 + gamma s^-3 +
/// O(s^(alpha-4))` and `G_p / s`. The remainders decay like `s^-3` or faster.
fn responses(plant: &Plant, theta0: f64, terms: usize) -> Responses {
    let j = plant.joint();
    let (c, d, alpha) = (j.stiffness, j.damping, j.order);
    let caputo = plant.caputo();
    let d_e = if caputo { 0.0 } else { d };
    let beta = plant.beta();
    let (hub, tip, ..) = plant.gains();
    // the rigid rotation's tip, `Phi_0(L) theta_0`
    let tip0 = tip[0] * theta0;
    // per output (hub angle, tip): the step's `G_p / s`, `G_p` (rate), the free response's
    // `-theta_0 K_e G_p / s`, and the free rate `-theta_0 K_e G_p` (the hub's only)
    let mut series: Vec<Vec<(f64, f64)>> = Vec::new();
    for o in [hub, tip] {
        let (b_y, g_y) = plant.coefficients(o);
        let rate = [
            (-theta0 * d_e * b_y, alpha - 2.0),
            (-theta0 * c * b_y, -2.0),
            (-theta0 * d_e * g_y, alpha - 3.0),
            (-theta0 * c * g_y, -3.0),
            (theta0 * d_e * d_e * beta * b_y, 2.0 * alpha - 4.0),
        ];
        series.push(Asymptote(vec![(b_y, -3.0), (g_y, -4.0)]).shifted());
        series.push(Asymptote(vec![(b_y, -2.0), (g_y, -3.0)]).shifted());
        series.push(Asymptote(rate.iter().map(|&(k, p)| (k, p - 1.0)).collect()).shifted());
        series.push(Asymptote(rate.to_vec()).shifted());
    }
    // outputs: step theta, theta', tip; free theta, theta', tip (series index of each)
    let index = [0, 1, 4, 2, 3, 6];
    let f = |s: Complex64| {
        let [g, g_tip] = plant.gp(s);
        let k = j.impedance(s);
        let initial = if caputo {
            d * s.powf(alpha - 1.0) * theta0
        } else {
            Complex64::new(0.0, 0.0)
        };
        let exact = [
            g / s,
            g,
            g_tip / s,
            g * (initial - k * theta0 / s),
            g * (s * initial - k * theta0),
            g_tip * (initial - k * theta0 / s),
        ];
        std::array::from_fn::<Complex64, 6, _>(|o| {
            exact[o] - Asymptote::transform(&series[index[o]], s)
        })
    };
    let times = sample_times();
    let v = fourier_inverse(f, &times, DURATION, terms);
    let mut free = Vec::with_capacity(times.len());
    let mut step = Vec::with_capacity(times.len());
    for (&t, v) in times.iter().zip(&v) {
        if t == 0.0 {
            free.push([theta0, 0.0, tip0]);
            step.push([0.0; 3]);
            continue;
        }
        let back = |o: usize| v[o] + Asymptote::inverse(&series[index[o]], t);
        step.push([back(0), back(1), back(2)]);
        free.push([theta0 + back(3), back(4), tip0 + back(5)]);
    }
    Responses { free, step }
}

/// The sampled PID of SPEC.md / MODEL.md section 6 (module docs), written from their words.
struct Law {
    kp: f64,
    ki: f64,
    kd: f64,
    limit: f64,
    reference: f64,
    /// `k_w`, N m/m, on `-(w(L) - L theta)` (the tip deflection), and `L`.
    tip_gain: f64,
    length: f64,
    /// `z_k`.
    z: f64,
}

/// One sample of [`Law`].
struct Sample {
    command: f64,
    applied: f64,
    saturated: bool,
    /// The smallest distance of a decision from its switch: `| |cmd| - u_max |`, and `|e|`
    /// where saturated with an integrator.
    margin: f64,
}

impl Law {
    fn new(case: &Case) -> Self {
        let (kp, ki, kd) = GAINS;
        Law {
            kp,
            ki,
            kd,
            limit: LIMIT,
            reference: case.reference,
            tip_gain: case.tip_gain,
            length: case.plant.gains().2,
            z: 0.0,
        }
    }
    /// `u_k` from `theta(kT)`, `theta'(kT)`, `w(L, kT)`; then `z` advanced (or held:
    /// anti-windup).
    fn sample(&mut self, theta: f64, rate: f64, tip: f64) -> Sample {
        let e = self.reference - theta;
        let deflection = tip - self.length * theta;
        let cmd = self.kp * e - self.kd * rate + self.ki * self.z - self.tip_gain * deflection;
        let applied = cmd.clamp(-self.limit, self.limit);
        let saturated = applied != cmd;
        let mut margin = (cmd.abs() - self.limit).abs();
        if saturated && self.ki != 0.0 {
            margin = margin.min(e.abs());
        }
        if !(saturated && e * cmd > 0.0) {
            self.z += PERIOD * e;
        }
        Sample {
            command: cmd,
            applied,
            saturated,
            margin,
        }
    }
}

/// The sampled loop's outputs at `t_k`.
#[derive(Debug)]
struct Loop {
    theta: Vec<f64>,
    tip: Vec<f64>,
    command: Vec<f64>,
    applied: Vec<f64>,
    saturated: Vec<bool>,
    margin: f64,
}

impl Loop {
    fn record(&mut self, theta: f64, tip: f64, s: &Sample) {
        self.theta.push(theta);
        self.tip.push(tip);
        self.command.push(s.command);
        self.applied.push(s.applied);
        self.saturated.push(s.saturated);
        self.margin = self.margin.min(s.margin);
    }
    fn new() -> Self {
        Loop {
            theta: Vec::new(),
            tip: Vec::new(),
            command: Vec::new(),
            applied: Vec::new(),
            saturated: Vec::new(),
            margin: f64::INFINITY,
        }
    }
}

/// The oracle: the law on the superposed responses (module docs). O(K^2) for `K` samples.
fn superposed_loop(resp: &Responses, case: &Case) -> Loop {
    let mut law = Law::new(case);
    let mut out = Loop::new();
    let mut jumps: Vec<f64> = Vec::new();
    let mut previous = 0.0;
    for k in 0..resp.free.len() {
        let [mut theta, mut rate, mut tip] = resp.free[k];
        for (j, du) in jumps.iter().enumerate() {
            theta += du * resp.step[k - j][0];
            rate += du * resp.step[k - j][1];
            tip += du * resp.step[k - j][2];
        }
        let s = law.sample(theta, rate, tip);
        jumps.push(s.applied - previous);
        previous = s.applied;
        out.record(theta, tip, &s);
    }
    out
}

/// The exact discrete loop at `alpha = 1`: `x_{k+1} = Phi x_k + Gamma u_k`, `[Phi, Gamma]` the
/// top block row of `exp([[A, B], [0, 0]] T)` (Van Loan 1978), `x_0 = theta_0 e_0`.
fn exponential_loop(case: &Case) -> Loop {
    let (plant, theta0) = (&case.plant, case.theta0);
    let (a, b) = plant.state_space();
    let n = a.nrows();
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(&a * PERIOD));
    m.view_mut((0, n), (n, 1)).copy_from(&(&b * PERIOD));
    let e = m.exp();
    let phi = e.view((0, 0), (n, n)).into_owned();
    let gam = e.view((0, n), (n, 1)).into_owned();
    let (hub, phi_l, ..) = plant.gains();
    let nm = hub.len();
    let mut x = DVector::<f64>::zeros(n);
    x[0] = theta0;
    let mut law = Law::new(case);
    let mut out = Loop::new();
    for _ in 0..=SAMPLES {
        let theta: f64 = (0..nm).map(|i| hub[i] * x[i]).sum();
        let rate: f64 = (0..nm).map(|i| hub[i] * x[nm + i]).sum();
        let tip: f64 = (0..nm).map(|i| phi_l[i] * x[i]).sum();
        let s = law.sample(theta, rate, tip);
        out.record(theta, tip, &s);
        x = &phi * &x + &gam * s.applied;
    }
    out
}

/// flexlink's sampled, saturated PID on `case` at step `h` (`T / h` whole), method `method`:
/// the hub angle, the tip position, the command and the applied torque at the samples.
fn flexlink_loop(case: &Case, h: f64, method: Method) -> [Vec<f64>; 4] {
    let every = (PERIOD / h).round() as usize;
    assert!((every as f64 * h - PERIOD).abs() < 1e-15, "samples aligned");
    let (b, tip, length, _) = case.plant.gains();
    let n = b.len();
    let (kp, ki, kd) = GAINS;
    let ctl = Controller::pid(
        [kp, ki, kd, case.tip_gain, 0.0],
        b,
        tip,
        length,
        &vec![0.0; n],
        Some(every),
        Some(LIMIT),
    );
    let mut initial = InitialState::at_rest(case.plant.mode_count());
    initial.q[0] = case.theta0;
    let opts = StepOptions {
        step: h,
        duration: DURATION,
        method,
        history: HistoryMode::Fast,
        every,
    };
    let reference = case.reference_input();
    let none = Input::None;
    let mut obs = NoObserver;
    // the trapezoidal stepper itself (the arm would take the exact loop at `alpha = 1`); the
    // arm's loop for `Method::Exact`
    let (traj, trace) = match (&case.plant, method) {
        (Plant::Eb(m), Method::Trapezoidal) => eb_fractional::simulate_controlled(
            m, &ctl, &reference, &none, &initial, &opts, &mut obs,
        ),
        (Plant::Tk(m), Method::Trapezoidal) => timoshenko_kv::simulate_controlled(
            m, &ctl, &reference, &none, &initial, &opts, &mut obs,
        ),
        _ => {
            let series = case
                .plant
                .arm()
                .simulate_controlled(&ctl, &reference, &none, &initial, &opts, &mut obs)
                .unwrap();
            Ok((series.modal, series.control.unwrap()))
        }
    }
    .unwrap();
    let (b, phi_l, ..) = case.plant.gains();
    let output = |o: &[f64]| -> Vec<f64> {
        traj.q
            .iter()
            .map(|q| q.iter().zip(o).map(|(q, o)| q * o).sum())
            .collect()
    };
    let (theta, tip) = (output(b), output(phi_l));
    assert_eq!(theta.len(), SAMPLES + 1);
    [theta, tip, trace.command, trace.applied]
}

/// `max |a - b|`.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `max |a|`: the scale of the tip.
fn peak(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The scale of the hub angle: `theta_0` or the reference step.
fn scale(case: &Case) -> f64 {
    case.theta0.abs().max(case.reference.abs())
}

/// The issue's cases at `alpha`'s of `plants`: Caputo from rest under the reference step
/// `theta_0`, Riemann-Liouville from `theta(0) = theta_0` regulated to 0.
fn cases(plants: &[(MakePlant, f64)]) -> Vec<Case> {
    let mut out = Vec::new();
    for &(make, alpha) in plants {
        out.push(Case {
            plant: make(alpha, Derivative::Caputo),
            theta0: 0.0,
            reference: THETA0,
            tip_gain: 0.0,
        });
        out.push(Case {
            plant: make(alpha, Derivative::RiemannLiouville),
            theta0: THETA0,
            reference: 0.0,
            tip_gain: 0.0,
        });
    }
    out
}

/// The tip-feedback case: Riemann-Liouville from `theta(0) = theta_0` to the step `theta_0 / 2`
/// with the tip gain [`TIP_GAIN`] besides the PID.
fn tip_case(make: MakePlant, alpha: f64) -> Case {
    Case {
        plant: make(alpha, Derivative::RiemannLiouville),
        theta0: THETA0,
        reference: THETA0 / 2.0,
        tip_gain: TIP_GAIN,
    }
}

/// The issue's plants: eb-fractional at 0.5 and 0.7904, timoshenko-kv at 0.5.
fn issue_plants() -> Vec<(MakePlant, f64)> {
    vec![(Plant::eb, 0.5), (Plant::eb, 0.7904), (Plant::tk, 0.5)]
}

/// The oracle at `alpha = 1` (viscous joint) against the matrix exponential of the exported
/// state space and against flexlink's exact sampled loop (`Method::Exact` at `h = T / 10`), both
/// cases, both models: hub angle and tip to 1e-9 of their scales (`theta_0` or the step; the
/// peak tip). The bound: each Bromwich response is good to about 1e-11 of its peak (aliasing
/// `1.4e-11`; the truncation, measured at `alpha < 1` by [`assert_converges`], is smaller), and a
/// sample superposes the free response and the step responses weighted by the torque jumps,
/// `sum_j |u_j - u_(j-1)|` at most 1.4 N m (printed by the order test), of a step response
/// bounded by about `2/c = 1` rad/(N m) (the joint spring `c = 2`): at most some 1e-10 of the
/// scale, 1e-9 with a margin of 10. Saturation must be active, the same samples saturated in
/// both, and the decision margins above the command's difference (else a flipped decision could
/// hide).
#[test]
fn the_superposition_oracle_is_the_exact_discrete_loop_at_alpha_one() {
    let mut all = cases(&[(Plant::eb, 1.0), (Plant::tk, 1.0)]);
    all.push(tip_case(Plant::eb, 1.0));
    all.push(tip_case(Plant::tk, 1.0));
    for case in all {
        let label = case.label();
        let oracle = superposed_loop(&responses(&case.plant, case.theta0, TERMS), &case);
        let expm = exponential_loop(&case);
        let [exact, tip, command, _] = flexlink_loop(&case, PERIOD / 10.0, Method::Exact);
        let sc = scale(&case);
        let tip_sc = peak(&oracle.tip);
        let e1 = (max_diff(&oracle.theta, &expm.theta) / sc)
            .max(max_diff(&oracle.tip, &expm.tip) / tip_sc);
        let e2 = (max_diff(&oracle.theta, &exact) / sc).max(max_diff(&oracle.tip, &tip) / tip_sc);
        let eu = max_diff(&oracle.command, &command);
        let sat = oracle.saturated.iter().filter(|s| **s).count();
        eprintln!(
            "{label}: Bromwich superposition - expm loop {e1:.2e}, - flexlink exact {e2:.2e}, \
             command {eu:.2e} N m; saturated {sat}/{} samples, margin {:.2e} N m",
            SAMPLES + 1,
            oracle.margin
        );
        assert!(e1 < 1e-9 && e2 < 1e-9, "{label}: {e1:e} {e2:e}");
        assert!(oracle.saturated == expm.saturated, "{label}");
        assert!(
            sat > 0 || case.tip_gain != 0.0,
            "{label}: the limit is reached"
        );
        assert!(oracle.margin > eu, "{label}: margin");
    }
}

/// The steps `h = T / k` of the order test: `T/20 .. T/160` (at `T/10` a saturation decision
/// of the eb-fractional Riemann-Liouville case at 0.5 flips: its command error, 1.4e-2 N m, is
/// above that decision's margin, 2.7e-3 N m).
const DIVISIONS: [f64; 4] = [20.0, 40.0, 80.0, 160.0];

/// flexlink's trapezoidal sampled, saturated PID at `h = T/20 .. T/160` against the oracle, each
/// case of the issue: observed orders in [1.75, 2.6]; at every step the same samples saturated
/// as the oracle's and the command's error below every decision's margin (so the compared runs
/// take the oracle's branches). The oracle's truncation (`K/2` against `K` terms) must be below
/// 1e-3 of the smallest compared error: it then moves an observed order by less than
/// `log2(1.001 / 0.999) = 3e-3`. The viscous joint (`alpha = 1`, where the oracle is the exact
/// loop) is run alongside through the same stepper, for the size of the stepper's error; and a
/// PID with tip feedback ([`tip_case`]) on timoshenko-kv at 0.5.
#[test]
fn sampled_saturated_fractional_loops_converge_to_the_exact_answer_at_order_two() {
    let mut plants = issue_plants();
    plants.push((Plant::eb, 1.0));
    let mut all = cases(&plants);
    all.push(tip_case(Plant::tk, 0.5));
    assert_converges(all, &DIVISIONS);
}

/// The orders at more joint orders (0.3, 0.7, 0.9 on both models, 0.7904 on timoshenko-kv) and
/// steps `h = T/40 .. T/640` (at `T/20` the command error of timoshenko-kv's RL cases at 0.7
/// and 0.9, 1.4e-3 and 3.5e-3 N m, is above a decision margin, 1.2e-3 and 1.8e-3 N m), and the
/// tip-feedback case on eb-fractional at 0.5 (its decision margin, 5.9e-4 N m, is below its
/// command error at `T/20`; at 0.7904 the margin, 2.8e-4 N m, is below it at `T/40` too), with
/// the checks of
/// [`sampled_saturated_fractional_loops_converge_to_the_exact_answer_at_order_two`]. Release
/// (`cargo test --release --test physics -- --ignored sampled_saturated`).
#[test]
#[ignore = "release: 15 cases x 5 steps"]
fn sampled_saturated_loops_at_more_orders_converge_at_order_two() {
    let mut plants: Vec<(MakePlant, f64)> = Vec::new();
    for alpha in [0.3, 0.7, 0.9] {
        plants.push((Plant::eb, alpha));
        plants.push((Plant::tk, alpha));
    }
    plants.push((Plant::tk, 0.7904));
    let mut all = cases(&plants);
    all.push(tip_case(Plant::eb, 0.5));
    assert_converges(all, &[40.0, 80.0, 160.0, 320.0, 640.0]);
}

/// The checks of the order tests (their docs) for each of `cases`, at `h = T / k` for `k` in
/// `divisions`.
fn assert_converges(cases: Vec<Case>, divisions: &[f64]) {
    let mut bad = Vec::new();
    for case in cases {
        let label = case.label();
        let oracle = superposed_loop(&responses(&case.plant, case.theta0, TERMS), &case);
        let half = superposed_loop(&responses(&case.plant, case.theta0, TERMS / 2), &case);
        let tip_sc = peak(&oracle.tip);
        let truncation = (max_diff(&half.theta, &oracle.theta) / scale(&case))
            .max(max_diff(&half.tip, &oracle.tip) / tip_sc);
        let sat = oracle.saturated.iter().filter(|s| **s).count();
        let variation: f64 = (0..oracle.applied.len())
            .map(|k| (oracle.applied[k] - if k == 0 { 0.0 } else { oracle.applied[k - 1] }).abs())
            .sum();
        let (mut errors, mut tip_errors) = (Vec::new(), Vec::new());
        let mut command_error: f64 = 0.0;
        for &k in divisions {
            let [theta, tip, command, applied] =
                flexlink_loop(&case, PERIOD / k, Method::Trapezoidal);
            errors.push(max_diff(&theta, &oracle.theta) / scale(&case));
            tip_errors.push(max_diff(&tip, &oracle.tip) / tip_sc);
            command_error = command_error.max(max_diff(&command, &oracle.command));
            let flex_sat: Vec<bool> = applied.iter().map(|u| u.abs() == LIMIT).collect();
            if flex_sat != oracle.saturated {
                bad.push(format!("{label}: saturated samples differ at h = T/{k}"));
            }
        }
        let orders = observed_orders(&errors);
        let tip_orders = observed_orders(&tip_errors);
        eprintln!(
            "{label}: errors {errors:?}, orders {orders:.3?}, tip errors {tip_errors:?}, tip \
             orders {tip_orders:.3?}; oracle K/2 -> K {truncation:.1e}; \
             saturated {sat}/{} samples, sum |du| {variation:.2} N m, margin {:.2e} N m, \
             command error {command_error:.2e} N m",
            SAMPLES + 1,
            oracle.margin
        );
        if !orders
            .iter()
            .chain(&tip_orders)
            .all(|o| (1.75..=2.6).contains(o))
        {
            bad.push(format!("{label}: orders {orders:?}, tip {tip_orders:?}"));
        }
        if sat == 0 || oracle.margin < command_error {
            bad.push(format!(
                "{label}: saturated {sat}, margin {} < {command_error}",
                oracle.margin
            ));
        }
        let smallest = errors
            .iter()
            .chain(&tip_errors)
            .fold(f64::INFINITY, |a, &b| a.min(b));
        if truncation > 1e-3 * smallest {
            bad.push(format!(
                "{label}: truncation {truncation:e} vs {smallest:e}"
            ));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
