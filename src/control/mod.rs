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
