//! The fractional joint damper inside the implicit-midpoint step of the pinned rotating-frame
//! model (issue 17 item 1).
//!
//! # Scheme
//!
//! The damper's torque is `d D^alpha theta`. At the grid points `D^alpha theta` is Lubich's
//! trapezoidal convolution quadrature (generating function `(2 (1 - z) / (1 + z))^alpha`, the
//! weights, factorised two-component Grunwald-Letnikov history, fast history and starting weights
//! of the linear `trapezoidal` steppers, [`crate::integrate::cq::CqJoint`]) on the Caputo
//! variable `u = theta - theta(0)`:
//! ```text
//! D_{n+1} = kappa theta_{n+1} - f_{n+1},   kappa = h^-alpha (2^alpha + w_self),
//! ```
//! where `f_{n+1}` holds the history sum over `u_0..u_n` and the starting-weight terms of the
//! earlier steps: both are known before the step (a sum over past values), only the current
//! weight `kappa theta_{n+1}` depends on the unknown state. The midpoint rule needs the torque
//! at `t_{n+1/2}`; it takes the mean of the two grid values, second order like the rule:
//! ```text
//! D_{n+1/2} = (D_n + D_{n+1}) / 2 = A + kappa theta_{n+1/2},   A = (D_n - f_{n+1} - kappa theta_n) / 2
//! ```
//! (`theta_{n+1} = 2 theta_{n+1/2} - theta_n`: the hub angle is linear in the state). So over
//! one step the damper is a spring `d kappa` on the midpoint hub angle plus the known torque
//! `-d A`: `T_j = (tau - d A) - (c + d kappa) theta_{n+1/2}` ([`super::JointLaw`]), which enters
//! the Newton residual and its Jacobian exactly like the viscous law (no new Jacobian terms).
//! At `alpha = 1` the rule is the viscous one: the trapezoidal CQ of order 1 is
//! `D_{n+1} = (2/h)(theta_{n+1} - theta_n) - D_n`, so `D_{n+1/2} = (theta_{n+1} - theta_n) / h`,
//! which is the midpoint rule's `theta'(y_{n+1/2})` (`eta_{n+1} - eta_n = h eta'_{n+1/2}` and
//! `delta_{n+1} - delta_n = h delta'_{n+1/2}` hold exactly).
//!
//! Riemann-Liouville from `theta(0) != 0` adds the known `theta(0) t^-alpha / Gamma(1 - alpha)`
//! to `D^alpha theta`; its mean over the step is its exact integral over the step divided by `h`
//! ([`crate::integrate::cq::RlTerm`]).
//!
//! **Passivity.** The damper's discrete work `sum_n d D_{n+1/2} (theta_{n+1} - theta_n)` is a
//! quadratic form in the increments whose symbol on `|z| = 1` is
//! `(1 + z)/2 delta(z)^alpha conj(1 - z) = i sin(phi) (2 |tan(phi/2)|)^alpha e^(-i alpha pi/2 sgn phi)`,
//! of real part `|sin phi| (2 |tan(phi/2)|)^alpha cos((1 - alpha) pi / 2) >= 0`: the damper
//! takes energy out of the discrete motion, as the continuous one does.
//!
//! Cost per step: the history sums (O(log N) amortised with the fast history) and O(1).

use crate::fractional::{trapezoidal_weights, History, HistoryMode, StartingWeights};
use crate::integrate::cq::{CqJoint, RlTerm};
use crate::joint::{Derivative, FractionalJoint};

use super::JointLaw;

/// Exponents of the starting weights (`u = a_1 t + a_2 t^2 + a_3 t^(3 - alpha) + ...` when the
/// hub starts moving; those of the linear timoshenko-kv `trapezoidal` stepper).
fn start_exponents(alpha: f64) -> [f64; 3] {
    [1.0, 2.0, 3.0 - alpha]
}

/// The damper's state over a run: the history of `u`, the last `D_n` and the constants of the
/// step in progress.
pub(super) struct FractionalDamper {
    /// `d`, N m s^alpha/rad.
    damping: f64,
    /// `h`, s.
    h: f64,
    /// `theta(0)`, rad.
    theta0: f64,
    /// The CQ constants of a unit damper (`c = 0`, `d = 1`), so that its "torque" is
    /// `-D^alpha theta`.
    cq: CqJoint,
    two_a: f64,
    hist: History,
    start: Option<StartingWeights>,
    u_start: Vec<f64>,
    lag: [f64; 2],
    rl: RlTerm,
    /// `D_n` (Caputo part) at the last accepted step.
    current: f64,
    /// `kappa`, `f` and `(-1)^(n+1)` of the step in progress.
    kappa: f64,
    f: f64,
    sign: f64,
}

impl FractionalDamper {
    /// The damper of `joint` (`alpha < 1`, `d > 0`) under `derivative` for `steps` steps of
    /// `h` from the hub angle `theta0` and rate `theta_rate0`.
    pub(super) fn new(
        joint: FractionalJoint,
        derivative: Derivative,
        h: f64,
        steps: usize,
        (theta0, theta_rate0): (f64, f64),
        mode: HistoryMode,
    ) -> Self {
        let alpha = joint.order;
        let unit = FractionalJoint {
            stiffness: 0.0,
            damping: 1.0,
            order: alpha,
        };
        let cq = CqJoint::new(unit, h, theta0);
        let mut hist = History::grunwald_letnikov(alpha, steps + 1, 2, mode);
        hist.push(&[0.0, 0.0]);
        let start = (theta_rate0 != 0.0 && steps > 0).then(|| {
            StartingWeights::new(
                &trapezoidal_weights(alpha, steps),
                alpha,
                &start_exponents(alpha),
            )
        });
        let s_count = start.as_ref().map_or(0, |s| s.count());
        FractionalDamper {
            damping: joint.damping,
            h,
            theta0,
            two_a: cq.two_a(),
            cq,
            hist,
            start,
            u_start: vec![0.0; s_count + 1],
            lag: [0.0, 0.0],
            rl: RlTerm::new(derivative, alpha, theta0),
            current: 0.0,
            kappa: 0.0,
            f: 0.0,
            sign: 1.0,
        }
    }

    /// The joint law over step `n1` (from `t0` to `t0 + h`) at the motor torque `tau` with the
    /// spring `c`, starting from the hub angle `theta_n` (module docs).
    pub(super) fn midpoint_law(
        &mut self,
        n1: usize,
        t0: f64,
        tau: f64,
        c: f64,
        theta_n: f64,
    ) -> JointLaw {
        self.hist.lag_sum(&mut self.lag);
        self.sign = if n1.is_multiple_of(2) { 1.0 } else { -1.0 };
        let history = self.two_a * self.lag[0] - self.sign * self.lag[1];
        let (f, qq) = self
            .cq
            .feedback(self.start.as_ref(), &self.u_start, n1, history, 0.0, 0.0);
        // the unit damper's torque at the step end is f - qq s with theta' = h/2 s: so
        // -D' = f - kappa theta', kappa = qq / (h/2)
        self.kappa = qq / (0.5 * self.h);
        self.f = f;
        let a = 0.5 * (self.current - f - self.kappa * theta_n);
        let rl_mean = self.rl.integral(t0, t0 + self.h) / self.h;
        let d = self.damping;
        JointLaw {
            tau: tau - d * (a + rl_mean),
            c: c + d * self.kappa,
            d: 0.0,
        }
    }

    /// Accept step `n1` with the hub angle `theta1` at its end: `D_{n+1}` and the history.
    pub(super) fn finish(&mut self, n1: usize, theta1: f64) {
        self.current = self.kappa * theta1 - self.f;
        let u = theta1 - self.theta0;
        let y = self.two_a * (u + self.lag[0]) - self.sign * self.lag[1];
        self.hist.push(&[u, self.sign * y]);
        if n1 < self.u_start.len() {
            self.u_start[n1] = u;
        }
    }

    /// `D^alpha theta` at `t`, the last accepted step's time (the Riemann-Liouville term
    /// included), rad/s^alpha.
    pub(super) fn derivative(&self, t: f64) -> f64 {
        self.current + self.rl.value(t)
    }

    /// The joint law at a grid point `t` (the last accepted step's), for the torque and the
    /// accelerations of a sample: `T_j = tau - c theta - d D^alpha theta` with `D^alpha theta`
    /// known.
    pub(super) fn law_at(&self, t: f64, tau: f64, c: f64) -> JointLaw {
        JointLaw {
            tau: tau - self.damping * self.derivative(t),
            c,
            d: 0.0,
        }
    }
}
