//! The controller in the loop (issue 12, SPEC.md "Closed loop, sensors, motor", MODEL.md
//! section 6): the law as a row of gains on the modal state, the reference gain, the integral
//! gain, the sampling and the saturation; the trace of a closed-loop run (`control.csv`).
//!
//! Every law of `[control]` is linear in the measurements, and every measurement is linear in
//! the modal state `x = [q, q']` (`theta = b . q`, `theta' = b . q'`, the tip deflection
//! `(Phi(L) - L b) . q`, the strain `g . q`). So the PD / PID law
//! ```text
//! u = kp (r - theta) + ki z - kd theta' - k_w w_def - k_s eps,     z' = r - theta
//! ```
//! is `u = -K x + k_r r + k_i z` with `K = [kp b + k_w (Phi(L) - L b) + k_s g, kd b]` and
//! `k_r = kp`; state feedback is `u = -K x + k_r r` with `K` given. [`Controller`] holds that
//! form; [`crate::integrate::closed_loop`] closes the loop.

pub mod metrics;

/// A controller `u = sat(-K x + k_r r + k_i z)` on the modal state `x = [q, q']`, with the
/// integral `z = ∫ (r - theta)` of the hub-angle error (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    /// `K`, one gain per state `[q0..qn, dq0..dqn]`.
    pub state_gain: Vec<f64>,
    /// `k_r`: the gain on the reference.
    pub reference_gain: f64,
    /// `k_i`: the gain on the error integral `z` (0 without an integrator).
    pub integral_gain: f64,
    /// `b`: the hub angle `theta = b . q` of the error `r - theta`.
    pub hub: Vec<f64>,
    /// The controller's sample period in plant steps (`control.sample_rate`, zero-order
    /// hold); `None` for a continuous controller.
    pub sample_steps: Option<usize>,
    /// `torque_limit`, N m (`None`: no saturation).
    pub limit: Option<f64>,
    /// The unit of the reported command per N m of hub torque: 1, or `1 / (eta K_g k_t /
    /// R_m)` V per N m with a motor, whose voltage the controller commands ([`Self::with_motor`]).
    pub command_unit: f64,
    /// Whether the command is a motor voltage ([`Self::with_motor`]).
    pub motor: bool,
    /// A viscous damping at the hub, N m s/rad, that the plant has and its joint does not
    /// carry: the motor's back-EMF `eta k_t k_m K_g^2 / R_m` on a fractional joint damper
    /// (MODEL.md section 6; on a viscous joint it is in the joint's `d`, and this is 0).
    /// Part of the plant, not of the command: the fractional stepper adds `-b_e theta'` to
    /// the hub torque inside its implicit step ([`crate::integrate::eb_fractional::simulate_controlled`]).
    pub hub_damping: f64,
}

impl Controller {
    /// The PD / PID law of the module docs on a model with hub gains `b = Psi(0)`, tip gains
    /// `Phi(L)`, link length `L` and strain gains `g`.
    #[allow(clippy::too_many_arguments)]
    pub fn pid(
        gains: [f64; 5],
        hub: &[f64],
        tip: &[f64],
        length: f64,
        strain: &[f64],
        sample_steps: Option<usize>,
        limit: Option<f64>,
    ) -> Self {
        let [kp, ki, kd, kw, ks] = gains;
        let n = hub.len();
        let mut k = vec![0.0; 2 * n];
        for i in 0..n {
            k[i] = kp * hub[i] + kw * (tip[i] - length * hub[i]) + ks * strain[i];
            k[n + i] = kd * hub[i];
        }
        Controller {
            state_gain: k,
            reference_gain: kp,
            integral_gain: ki,
            hub: hub.to_vec(),
            sample_steps,
            limit,
            command_unit: 1.0,
            motor: false,
            hub_damping: 0.0,
        }
    }

    /// The controller whose output is a motor voltage `V` (gains in V per unit of
    /// measurement), driving the hub with `tau = g V`, `g = eta K_g k_t / R_m` (the back-EMF is
    /// in the plant as a damper): the same law in hub torque has every gain times `g`, and the
    /// voltage limit `V_max` is the torque limit `g V_max` (the smaller one with a
    /// `torque_limit`).
    pub fn with_motor(mut self, torque_per_volt: f64, voltage_limit: Option<f64>) -> Self {
        let g = torque_per_volt;
        self.state_gain.iter_mut().for_each(|k| *k *= g);
        self.reference_gain *= g;
        self.integral_gain *= g;
        self.limit = match (self.limit, voltage_limit.map(|v| v * g)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        self.command_unit = 1.0 / g;
        self.motor = true;
        self
    }

    /// `theta = b . q` of a state `x = [q, q']`.
    pub fn hub_angle(&self, x: &[f64]) -> f64 {
        self.hub.iter().zip(x).map(|(b, q)| b * q).sum()
    }

    /// The unsaturated command `-K x + k_r r + k_i z`.
    pub fn command(&self, x: &[f64], r: f64, z: f64) -> f64 {
        let kx: f64 = self.state_gain.iter().zip(x).map(|(k, x)| k * x).sum();
        -kx + self.reference_gain * r + self.integral_gain * z
    }

    /// The command after the saturation `clamp(u, -u_max, u_max)`.
    pub fn saturate(&self, u: f64) -> f64 {
        match self.limit {
            Some(m) => u.clamp(-m, m),
            None => u,
        }
    }

    /// Whether the loop is linear time-invariant: continuous and without saturation.
    pub fn is_lti(&self) -> bool {
        self.sample_steps.is_none() && self.limit.is_none()
    }
}

/// The trace of a closed-loop run, one entry per kept sample (`control.csv`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlTrace {
    /// `r(t)`, rad.
    pub reference: Vec<f64>,
    /// `r - theta`, rad.
    pub error: Vec<f64>,
    /// The controller's command before saturation, N m (V with a motor).
    pub command: Vec<f64>,
    /// The torque applied at the hub after saturation (without a disturbance `[input]`), N m.
    pub applied: Vec<f64>,
}

/// Which power of `s` a gain multiplies in the loop's high-frequency characteristic
/// polynomial `s^3 + a_1 s^2 + a_0 s + a_i` ([`fastest_loop_pole`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopOrder {
    /// A rate gain (`kd`, the back-EMF, the rate half of state gains): `a_1`.
    Damping,
    /// A displacement gain (`kp`, `tip_gain`, `strain_gain`, state gains on `q`): `a_0`.
    Stiffness,
    /// The integral gain `ki`: `a_i`.
    Integral,
}

/// One gain's share in the loop's high-frequency characteristic polynomial: `key` (the
/// scenario key to name), its power and its coefficient (1/s, 1/s^2 or 1/s^3).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopTerm {
    /// The scenario key the term comes from.
    pub key: &'static str,
    /// Its power of `s`.
    pub order: LoopOrder,
    /// Its coefficient: the gain (N m per unit of measurement) times the hub torque's
    /// high-frequency reach of that measurement.
    pub value: f64,
}

/// The loop's terms in the high-frequency characteristic polynomial (MODEL.md sections 2-3 and
/// 6). The hub torque `u` drives every modal coordinate with `q_i'' = ... + b_i u / J`
/// (`b_i = Psi_i(0)`, `J` the modal mass), and the law feeds back `u = -K x - k_i z` with `K`
/// of [`Controller::pid`]. Above the arm's modes that carry the loop the plant is the
/// free mass `q'' ~ b u / J`, so the loop's own (fastest) poles are the roots of
/// ```text
/// s^3 + a_1 s^2 + a_0 s + a_i = 0,   a_1 = (K_v . b) / J + b_e g,   a_0 = (K_q . b) / J,
/// a_i = k_i g,                        g = (b . b) / J
/// ```
/// (`g` the hub's high-frequency admittance, `1/J_inf`; `b_e` the back-EMF damping
/// `eta K_g^2 k_t k_m / R_m`, [`crate::scenario::Motor::back_emf_damping`]): the rank-one
/// loop `b K^T / J` has the single non-zero eigenvalue `K . b / J`. Each gain is listed with
/// its key; `torque_per_volt` scales the gains of a motor-voltage law. `law = None` with a
/// motor: the back-EMF alone (an open-loop run).
#[allow(clippy::too_many_arguments)]
pub fn loop_terms(
    law: Option<&crate::scenario::ControlLaw>,
    hub: &[f64],
    tip: &[f64],
    length: f64,
    strain: &[f64],
    modal_mass: f64,
    motor: Option<&crate::scenario::Motor>,
) -> Vec<LoopTerm> {
    use crate::scenario::ControlLaw;
    let n = hub.len();
    let dot = |v: &dyn Fn(usize) -> f64| (0..n).map(|i| v(i) * hub[i]).sum::<f64>() / modal_mass;
    let g = dot(&|i| hub[i]);
    let unit = motor.map_or(1.0, |m| m.torque_per_volt());
    // the motor constant that is farthest from 1 among those of a product (its key is named
    // when the product is farther from 1 than the gain it scales)
    let farthest = |shares: &[(&'static str, f64)]| {
        shares
            .iter()
            .max_by(|a, b| a.1.ln().abs().total_cmp(&b.1.ln().abs()))
            .map_or("motor.resistance", |s| s.0)
    };
    let volt_key = motor.map(|m| {
        farthest(&[
            ("motor.resistance", 1.0 / m.resistance),
            ("motor.torque_constant", m.torque_constant),
            ("motor.gear_ratio", m.gear_ratio),
        ])
    });
    let mut terms = Vec::new();
    let mut push = |key, order, value: f64| terms.push(LoopTerm { key, order, value });
    let scaled = |key: &'static str, gain: f64| match volt_key {
        Some(k) if unit.ln().abs() > gain.abs().ln().abs() => k,
        _ => key,
    };
    match law {
        Some(ControlLaw::Pid {
            kp,
            ki,
            kd,
            tip_gain,
            strain_gain,
        }) => {
            push(
                scaled("control.kp", *kp),
                LoopOrder::Stiffness,
                unit * kp * g,
            );
            push(scaled("control.kd", *kd), LoopOrder::Damping, unit * kd * g);
            push(
                scaled("control.ki", *ki),
                LoopOrder::Integral,
                unit * ki * g,
            );
            let w = dot(&|i| tip.get(i).map_or(0.0, |t| t - length * hub[i]));
            let key = scaled("control.tip_gain", *tip_gain);
            push(key, LoopOrder::Stiffness, unit * tip_gain * w);
            let e = dot(&|i| strain.get(i).copied().unwrap_or(0.0));
            let key = scaled("control.strain_gain", *strain_gain);
            push(key, LoopOrder::Stiffness, unit * strain_gain * e);
        }
        Some(ControlLaw::StateFeedback { gains, .. }) => {
            let q = dot(&|i| gains.get(i).copied().unwrap_or(0.0));
            let v = dot(&|i| gains.get(n + i).copied().unwrap_or(0.0));
            let largest = gains.iter().fold(0.0_f64, |m, k| m.max(k.abs()));
            let key = scaled("control.gains", largest);
            push(key, LoopOrder::Stiffness, unit * q);
            push(key, LoopOrder::Damping, unit * v);
        }
        None => {}
    }
    if let Some(m) = motor {
        // name the motor constant that makes the back-EMF damping largest
        let key = farthest(&[
            ("motor.resistance", 1.0 / m.resistance),
            ("motor.torque_constant", m.torque_constant),
            ("motor.back_emf_constant", m.back_emf_constant),
            ("motor.gear_ratio", m.gear_ratio * m.gear_ratio),
        ]);
        push(key, LoopOrder::Damping, m.back_emf_damping() * g);
    }
    terms
}

/// The modulus of the largest root of `s^3 + a_1 s^2 + a_0 s + a_i` ([`loop_terms`]),
/// 1/s: scaled by `R = max(|a_1|, |a_0|^(1/2), |a_i|^(1/3))` (Vieta gives `R/3 <= |s_max|`,
/// Fujiwara `|s_max| <= 2 R`), the companion matrix of the scaled polynomial has
/// coefficients of at most 1 and its eigenvalues (nalgebra's Schur form, at most 1000 QR
/// sweeps, else the bound `2 R`) are the roots over `R`. Infinite when a coefficient is not
/// finite; 0 without a loop. `O(1)`.
pub fn fastest_loop_pole(terms: &[LoopTerm]) -> f64 {
    let sum = |o: LoopOrder| {
        terms
            .iter()
            .filter(|t| t.order == o)
            .map(|t| t.value)
            .sum::<f64>()
    };
    let (a1, a0, ai) = (
        sum(LoopOrder::Damping),
        sum(LoopOrder::Stiffness),
        sum(LoopOrder::Integral),
    );
    if !(a1.is_finite() && a0.is_finite() && ai.is_finite()) {
        return f64::INFINITY;
    }
    let r = a1.abs().max(a0.abs().sqrt()).max(ai.abs().cbrt());
    if r == 0.0 || !r.is_finite() {
        return r;
    }
    // scaled in steps so that r^2 and r^3 of a subnormal or huge r do not under- or overflow
    let (c1, c0, ci) = (a1 / r, a0 / r / r, ai / r / r / r);
    if !(c1.is_finite() && c0.is_finite() && ci.is_finite()) {
        return 2.0 * r;
    }
    let companion = nalgebra::Matrix3::new(-c1, -c0, -ci, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    // a bounded QR iteration (3 x 3 converges in a few sweeps); Fujiwara's 2 R if it does not
    match companion.try_schur(f64::EPSILON, 1000) {
        Some(schur) => {
            schur
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max)
                * r
        }
        None => 2.0 * r,
    }
}

/// Largest `|s| h` of the loop's fastest pole that a stepper with the trapezoidal rule's
/// amplification factor `rho(z) = (1 + z/2) / (1 - z/2)`, `z = s h`, resolves (the
/// `trapezoidal` and `gl` steppers of the fractional loop, the implicit midpoint rule of the
/// rotating model, the hold at the step rate of a saturated loop): the series of `rho` in `z`
/// converges for `|z| < 2` only, and beyond it `rho -> -1` (a real pole with `s h < -2` gets
/// `rho < 0`: a sign-alternating ringing that is not in the physics; an oscillatory pole is
/// folded below the Nyquist frequency). The explicit hold `1 - s h` of a saturated loop is
/// unstable for a real pole beyond the same `s h = -2`; backward Euler's `1/(1 - z)` is off by
/// more than a factor 2 there.
pub const STEPPER_RESOLVED: f64 = 2.0;

/// Largest `|s| h` that the exact propagator of a linear loop (Van Loan's block exponential)
/// can hold: its backward error is about `eps |A h|`, so at `|s| h = 1/eps` the computed step
/// has no correct digit left.
pub const PROPAGATOR_RESOLVED: f64 = 1.0 / f64::EPSILON;

/// The check of the loop's fastest pole against the step (issue 15): `|s_max| h <= bound`
/// ([`fastest_loop_pole`], [`STEPPER_RESOLVED`] or [`PROPAGATOR_RESOLVED`]). On failure the
/// key of the largest term (its size measured as `|s|` alone would make it: `|a_1|`,
/// `|a_0|^(1/2)`, `|a_i|^(1/3)`) and the message with the step that would resolve the pole.
///
/// # Errors
/// `(key, reason)` when the pole is beyond the bound.
pub fn check_loop_resolution(
    terms: &[LoopTerm],
    step: f64,
    bound: f64,
    stepper: &str,
) -> Result<(), (&'static str, String)> {
    let s = fastest_loop_pole(terms);
    if s * step <= bound {
        return Ok(());
    }
    let size = |t: &LoopTerm| {
        let v = t.value.abs();
        match t.order {
            LoopOrder::Damping => v,
            LoopOrder::Stiffness => v.sqrt(),
            LoopOrder::Integral => v.cbrt(),
        }
    };
    let key = terms
        .iter()
        .max_by(|a, b| size(a).total_cmp(&size(b)))
        .map_or("control.law", |t| t.key);
    let fix = if s.is_finite() {
        format!(
            "use simulation.step <= {:.3e} s (|s| h <= {bound:e}), or lower {key}",
            bound / s
        )
    } else {
        format!("lower {key}")
    };
    Err((
        key,
        format!(
            "makes the loop's fastest pole |s| = {s:.3e} rad/s (the root of s^3 + a_1 s^2 + \
             a_0 s + a_i of the gains on the hub's high-frequency admittance), and at \
             simulation.step = {step:e} s |s| h = {:.3e} is beyond the {bound:e} that {stepper} \
             resolves: {fix}",
            s * step
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terms(a1: f64, a0: f64, ai: f64) -> Vec<LoopTerm> {
        [
            (LoopOrder::Damping, a1),
            (LoopOrder::Stiffness, a0),
            (LoopOrder::Integral, ai),
        ]
        .into_iter()
        .map(|(order, value)| LoopTerm {
            key: "control.kp",
            order,
            value,
        })
        .collect()
    }

    /// Against closed forms: a complex pair of `s^2 + a_1 s + a_0` has `|s|^2 = a_0`;
    /// `(s + 1)(s + 10)(s + 100)` has 100; a real pair `s^2 + 1e8 s + 1` has `1e8` (to
    /// `1e-16` relative); the companion's backward error `eps R` gives the tolerance 1e-12.
    /// Coefficients at the edges of the range (subnormal, 1e300) end at once (a subnormal
    /// `R^3` once made the QR iteration spin on NaN).
    #[test]
    fn fastest_pole_matches_closed_forms_and_ends_at_extremes() {
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(rel(fastest_loop_pole(&terms(2.0, 1e6, 0.0)), 1e3) < 1e-12);
        assert!(rel(fastest_loop_pole(&terms(111.0, 1110.0, 1000.0)), 100.0) < 1e-12);
        assert!(rel(fastest_loop_pole(&terms(1e8, 1.0, 0.0)), 1e8) < 1e-12);
        assert_eq!(fastest_loop_pole(&terms(0.0, 0.0, 0.0)), 0.0);
        for (a1, a0, ai) in [
            (1e-310, 0.0, 0.0),
            (0.0, 1e-310, 1e-320),
            (1e300, 1e300, 1e300),
        ] {
            let s = fastest_loop_pole(&terms(a1, a0, ai));
            assert!(s.is_finite() && s >= 0.0, "{a1} {a0} {ai}: {s}");
        }
        assert!(fastest_loop_pole(&terms(f64::INFINITY, 0.0, 0.0)).is_infinite());
    }
}
