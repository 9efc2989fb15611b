//! The controller in the loop of the pinned rotating-frame stepper (issue 12, MODEL.md
//! section 6): [`PinnedLoop`].
//!
//! The controller reads the state in the layout of the linear models, `x = [q, q']` with
//! `q = (eta, delta)` and `q' = (eta', delta')`, `eta' = p / m(delta)` (the coordinates of
//! [`super::RotatingInitial::from_modal`]; the linearisation about rest of the rotating model is
//! the linear timoshenko-kv model on the same `q`), so a gain designed on `flexlink statespace`
//! of the linearised arm applies unchanged.
//!
//! **Continuous law.** The implicit midpoint rule is applied to the closed loop, the plant
//! augmented by the error integral `z' = r - theta_c` (`theta_c = b . q`, the controller's hub
//! angle): over a step `t_n -> t_n+1`, `t_m = t_n + h/2`,
//! ```text
//! u_m = -K_q . q_m - K_v . q'_m + k_r r(t_m) + k_i z_m,   z_m = z_n + h/2 (r(t_m) - b . q_m),
//! z_n+1 = z_n + h (r(t_m) - b . q_m),
//! ```
//! at the midpoint state `y_m = (y_n + y_n+1)/2` of the step's own Newton iteration, so
//! `u_m = u0 - k_q . q_m - K_v . q'_m` with `u0 = k_r r + k_i (z_n + h/2 r)` and
//! `k_q = K_q + k_i h/2 b` ([`Feedback`]); its Jacobian rows are the gains (with
//! `d eta'/d y` through `eta' = p/m(delta)`). No splitting between plant and controller: the
//! loop keeps the rule's order 2 (Hairer, Lubich and Wanner, *Geometric Numerical
//! Integration*, 2006, section II.1: the midpoint rule on any ODE).
//!
//! **Saturation.** If `|u_m| > u_max` the step is solved again with `u = sat(u_m)` held over it
//! (still implicit in the plant). Anti-windup: `z` is held over a saturated step where the error
//! drives the command further (`e_m u_m > 0`), as [`crate::integrate::closed_loop`] does.
//!
//! **Sampled law** (`control.sample_rate`): `u_k = sat(-K x_k + k_r r(t_k) + k_i z_k)` from the
//! state at `t_k = k T`, held over `[t_k, t_k + T)` (zero-order hold), `z_k+1 = z_k + T e_k`
//! (held while winding up). A zero-order hold is first order in `T` against the continuous loop.
//!
//! Cost per step: O(n) for the law, the gains adding no fill to the Newton matrix (the joint
//! torque's rows are already dense in `(eta, delta, p, v)`).

use crate::control::{ControlTrace, Controller};
use crate::input::Input;

/// The continuous law over one midpoint step, affine in the midpoint state:
/// `u_m = u0 - k_q . q_m - k_v . q'_m` (module docs), `q = (eta, delta)`, `q' = (eta', delta')`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Feedback {
    /// `u0 = k_r r(t_m) + k_i (z_n + h/2 r(t_m))`, N m.
    pub u0: f64,
    /// `k_q = K_q + k_i h/2 b`.
    pub kq: Vec<f64>,
    /// `k_v = K_v`.
    pub kv: Vec<f64>,
}

impl Feedback {
    /// `u0 - k_q . q - k_v . q'` for `x = [q, q']`.
    pub fn torque(&self, x: &[f64]) -> f64 {
        let nm = self.kq.len();
        self.torque_of(x[..nm].iter().copied(), x[nm..].iter().copied())
    }

    /// [`Self::torque`] of `q` and `q'` given as iterators (the Newton residual's coordinates,
    /// without collecting `x`: O(n), no allocation; the same sums in the same order).
    pub fn torque_of(&self, q: impl Iterator<Item = f64>, rate: impl Iterator<Item = f64>) -> f64 {
        let kq: f64 = self.kq.iter().zip(q).map(|(k, q)| k * q).sum();
        let kv: f64 = self.kv.iter().zip(rate).map(|(k, v)| k * v).sum();
        self.u0 - kq - kv
    }
}

/// The controller inside the pinned midpoint stepper (module docs).
pub(super) struct PinnedLoop<'a> {
    ctl: &'a Controller,
    reference: &'a Input,
    h: f64,
    /// `k_q` of [`Feedback`].
    kq: Vec<f64>,
    /// `z` at the current step's start.
    z: f64,
    /// The applied torque from the current time on (right limit), N m.
    applied: f64,
    /// The command before saturation, N m.
    command: f64,
    /// Whether the current step ran saturated.
    saturated: bool,
    /// The trace of the kept samples.
    pub trace: ControlTrace,
}

impl<'a> PinnedLoop<'a> {
    /// `ctl` following `reference` in the midpoint stepper of step `h`.
    pub fn new(ctl: &'a Controller, reference: &'a Input, h: f64) -> Self {
        let nm = ctl.hub.len();
        let kq = (0..nm)
            .map(|i| ctl.state_gain[i] + ctl.integral_gain * 0.5 * h * ctl.hub[i])
            .collect();
        PinnedLoop {
            ctl,
            reference,
            h,
            kq,
            z: 0.0,
            applied: 0.0,
            command: 0.0,
            saturated: false,
            trace: ControlTrace::default(),
        }
    }

    /// The plant's viscous hub damping beyond its joint ([`Controller::hub_damping`]).
    pub fn hub_damping(&self) -> f64 {
        self.ctl.hub_damping
    }

    fn sampled(&self) -> bool {
        self.ctl.sample_steps.is_some()
    }

    /// A sample of the sampled law at `t` from `x`: `u_k`, then `z` advanced by `T e_k` unless
    /// winding up.
    fn sample(&mut self, t: f64, x: &[f64]) {
        let r = self.reference.value(t);
        let period = self.ctl.sample_steps.unwrap_or(1) as f64 * self.h;
        self.command = self.ctl.command(x, r, self.z);
        self.applied = self.ctl.saturate(self.command);
        let e = r - self.ctl.hub_angle(x);
        let winding = self.applied != self.command && e * self.command > 0.0;
        if !winding {
            self.z += period * e;
        }
    }

    /// The applied torque at `t = 0` from the initial state `x0`.
    pub fn start(&mut self, x0: &[f64]) -> f64 {
        if self.sampled() {
            self.sample(0.0, x0);
        } else {
            self.command = self.ctl.command(x0, self.reference.value(0.0), 0.0);
            self.applied = self.ctl.saturate(self.command);
        }
        self.applied
    }

    /// The gains of the continuous law ([`Feedback`] with `u0 = 0`), built once per run;
    /// [`Self::step_law`] gives each step's `u0`.
    pub fn feedback(&self) -> Feedback {
        let nm = self.kq.len();
        Feedback {
            u0: 0.0,
            kq: self.kq.clone(),
            kv: self.ctl.state_gain[nm..].to_vec(),
        }
    }

    /// The law over the step from `t0`: `Err(u)`, a torque held over the step (a sampled law),
    /// or `Ok(u0)`, the constant term of the continuous law at the step's midpoint
    /// ([`Feedback::u0`], the gains those of [`Self::feedback`]).
    pub fn step_law(&self, t0: f64) -> Result<f64, f64> {
        if self.sampled() {
            return Err(self.applied);
        }
        let r = self.reference.value(t0 + 0.5 * self.h);
        Ok(self.ctl.reference_gain * r + self.ctl.integral_gain * (self.z + 0.5 * self.h * r))
    }

    /// The saturated torque of a continuous step whose midpoint torque was `u` (`None`: within
    /// the limit, the step stands).
    pub fn clip(&mut self, u: f64) -> Option<f64> {
        let sat = self.ctl.saturate(u);
        self.saturated = sat != u;
        self.command = u;
        self.saturated.then_some(sat)
    }

    /// Close the step from `t0` to `t1 = n1 h` with midpoint state `xm` and end state `x1`:
    /// advance `z`, take a sample of a sampled law. Returns the applied torque at `t1` as its
    /// left and right limits (for the input power of the energy balance).
    pub fn finish(&mut self, n1: usize, t0: f64, xm: &[f64], x1: &[f64]) -> (f64, f64) {
        let t1 = t0 + self.h;
        if let Some(s) = self.ctl.sample_steps {
            let left = self.applied;
            if n1.is_multiple_of(s) {
                self.sample(t1, x1);
            }
            return (left, self.applied);
        }
        let e_m = self.reference.value(t0 + 0.5 * self.h) - self.ctl.hub_angle(xm);
        let winding = self.saturated && e_m * self.command > 0.0;
        if !winding {
            self.z += self.h * e_m;
        }
        self.saturated = false;
        let left = self
            .ctl
            .saturate(self.ctl.command(x1, self.reference.left_value(t1), self.z));
        self.command = self.ctl.command(x1, self.reference.value(t1), self.z);
        self.applied = self.ctl.saturate(self.command);
        (left, self.applied)
    }

    /// Append the kept sample at `t` of the state `x` to the trace.
    pub fn record(&mut self, t: f64, x: &[f64]) {
        let r = self.reference.value(t);
        crate::integrate::record_control(
            &mut self.trace,
            crate::integrate::ControlSample {
                reference: r,
                error: r - self.ctl.hub_angle(x),
                command: self.command * self.ctl.command_unit,
                applied: self.applied,
            },
        );
    }
}
