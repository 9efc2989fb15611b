//! The energy balance of a rotating-frame run, accumulated inside the stepper at every step in
//! O(1) memory (issue 15 item 3; the tolerance logic of [`crate::sanity`]).
//!
//! # Balance
//!
//! With the generalised forces of the module docs of [`crate::model::rotating`] (the spring in
//! `V`, the motor and the damper on the hub angle, the Rayleigh function `F = 1/2 q'^T H q'` over
//! `q = (eta, delta)` with the rigid row `H_00`, `H_0`), `dE/dt = sum_k q_k' Q_k` gives
//! ```text
//! dE/dt = tau theta' - P_d - P_m,   E = T + V  (RotatingModel::energy),
//! P_d = d D^alpha theta theta',     P_m = H_00 eta'^2 + 2 eta' H_0^T delta' + delta'^T H delta',
//! ```
//! for the pinned hub (`tau` the motor torque) and for the clamped hub (`eta = theta`
//! prescribed, `tau` the motor torque it needs, [`crate::integrate::nonlinear::simulate_clamped`];
//! the joint there is viscous). So `r(t) = E(t) - E(0) + W_d + W_m - W_in = 0`,
//! `W = ∫_0^t P dt`.
//!
//! # Quadrature and tolerance
//!
//! The works are cumulative trapezoid sums over every step, the input power at a step's start
//! with the input's right limit and at its end with its left limit (a jump of `tau` on the grid
//! costs no order). The same sums over every second step give `r_2h` at the even steps and the
//! Richardson estimate `|r_h - r_2h|` of the quadrature error (three times the error for second
//! order, one time for first). As in [`crate::sanity`], the tolerance at a step is
//! `3 max_{so far} |r_h - r_2h|` (at an odd step, the estimate of the next even step is waited
//! for) plus the round-off of the sums `16 eps (N + n) S`, and never less than
//! [`ENERGY_FLOOR`] of `S`, the largest energy or work of the run. The residual
//! also holds the stepper's own energy error (the midpoint rule conserves quadratic invariants
//! only: `O(h^2)`, bounded, for the configuration-dependent inertia), which the floor covers.
//! The damper (Caputo, or `theta(0) = 0`) must be passive: `W_d >= -tolerance`.
//!
//! Only the largest residual beyond the Richardson part and the most negative `W_d` are kept,
//! so the check costs O(1) memory; the floor, known only at the end, is applied then.

/// The smallest tolerance of the balance relative to the run's largest energy or work: the
/// floor of the linear models' balance (`crate::sanity::ENERGY_FLOOR`, 1 %; kept here so the
/// stepper layer does not reach up to the run's checks; a test keeps the two equal).
pub const ENERGY_FLOOR: f64 = 1e-2;

/// The powers and the stored energy at one grid point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Powers {
    /// `E = T + V`, J.
    pub energy: f64,
    /// `tau theta'` with the input's left limit (the end of the step before), W.
    pub input_left: f64,
    /// `tau theta'` with the input's right limit (the start of the step after), W.
    pub input_right: f64,
    /// `P_d = d D^alpha theta theta'`, W.
    pub damper: f64,
    /// `P_m`, W.
    pub modal: f64,
}

/// A failed balance: time, residual, tolerance, scale (J), or a producing damper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BalanceFailure {
    /// `|r| > tolerance`.
    Residual {
        /// s.
        time: f64,
        /// `r`, J.
        residual: f64,
        /// J.
        tolerance: f64,
        /// `S`, J.
        scale: f64,
    },
    /// `W_d < -tolerance`.
    Active {
        /// s.
        time: f64,
        /// `W_d`, J.
        work: f64,
        /// J.
        tolerance: f64,
    },
}

impl std::fmt::Display for BalanceFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BalanceFailure::Residual {
                time,
                residual,
                tolerance,
                scale,
            } => write!(
                f,
                "the energy balance fails at t = {time:.6} s: energy stored + dissipated - work \
                 of the motor = {residual:.3e} J, beyond the tolerance {tolerance:.3e} J \
                 (largest energy of the run {scale:.3e} J)"
            ),
            BalanceFailure::Active {
                time,
                work,
                tolerance,
            } => write!(
                f,
                "the joint damper produced energy: its work is {work:.3e} J at t = {time:.6} s \
                 (must be >= 0 within {tolerance:.3e} J)"
            ),
        }
    }
}

/// The outcome of a run's balance (kept in [`super::RotatingTrajectory`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BalanceSummary {
    /// Whether the balance was taken (not for a prescribed hub motion with jumps of `theta` or
    /// `theta'`, whose impulsive work no sampled quadrature sees).
    pub checked: bool,
    /// `max |r|`, J.
    pub worst_residual: f64,
    /// `S`, J.
    pub scale: f64,
    /// The failure, if any.
    pub failure: Option<BalanceFailure>,
}

/// The running balance (module docs).
#[derive(Clone, Debug)]
pub struct EnergyBalance {
    e0: f64,
    prev: Powers,
    t_prev: f64,
    even: Powers,
    t_even: f64,
    /// `[W_in, W_d, W_m]` over every step and over every second step.
    w: [f64; 3],
    w2: [f64; 3],
    count: usize,
    scale: f64,
    worst_diff: f64,
    passive: bool,
    /// `(t, r, W_d)` of an odd step waiting for the next estimate.
    pending: Option<(f64, f64, f64)>,
    /// Largest `|r|` beyond `3 max |r_h - r_2h|`: `(t, r, richardson part)`.
    candidate: Option<(f64, f64, f64)>,
    /// Most negative `W_d` beyond it: `(t, W_d, richardson part)`.
    producing: Option<(f64, f64, f64)>,
    /// `max |r|`, J.
    worst_residual: f64,
    roundoff_terms: f64,
}

impl EnergyBalance {
    /// The balance of a run of `steps` steps over `n` coordinates from `p0` at `t = 0`;
    /// `passive` whether the damper must not produce energy.
    pub fn new(p0: Powers, steps: usize, n: usize, passive: bool) -> Self {
        EnergyBalance {
            e0: p0.energy,
            prev: p0,
            t_prev: 0.0,
            even: p0,
            t_even: 0.0,
            w: [0.0; 3],
            w2: [0.0; 3],
            count: 0,
            scale: p0.energy.abs(),
            worst_diff: 0.0,
            passive,
            pending: None,
            candidate: None,
            producing: None,
            worst_residual: 0.0,
            roundoff_terms: 16.0 * f64::EPSILON * (steps + n) as f64,
        }
    }

    fn add(w: &mut [f64; 3], dt: f64, a: &Powers, b: &Powers) {
        w[0] += 0.5 * dt * (a.input_right + b.input_left);
        w[1] += 0.5 * dt * (a.damper + b.damper);
        w[2] += 0.5 * dt * (a.modal + b.modal);
    }

    fn residual(&self, e: f64, w: &[f64; 3]) -> f64 {
        e - self.e0 + w[1] + w[2] - w[0]
    }

    /// Judge one step's `r` and `W_d` against the Richardson part of the tolerance so far.
    fn judge(&mut self, t: f64, r: f64, wd: f64) {
        let rich = 3.0 * self.worst_diff + self.roundoff_terms * self.scale;
        self.worst_residual = self.worst_residual.max(r.abs());
        if r.abs() > rich && self.candidate.is_none_or(|(_, c, _)| r.abs() > c.abs()) {
            self.candidate = Some((t, r, rich));
        }
        if self.passive && -wd > rich && self.producing.is_none_or(|(_, p, _)| wd < p) {
            self.producing = Some((t, wd, rich));
        }
    }

    /// The powers `p` at the end of the next step, at time `t`.
    pub fn push(&mut self, t: f64, p: Powers) {
        self.count += 1;
        let mut w = self.w;
        Self::add(&mut w, t - self.t_prev, &self.prev, &p);
        self.w = w;
        self.scale = self
            .scale
            .max(p.energy.abs())
            .max(w[0].abs())
            .max(w[1].abs())
            .max(w[2].abs());
        let r = self.residual(p.energy, &w);
        self.prev = p;
        self.t_prev = t;
        if self.count.is_multiple_of(2) {
            let mut w2 = self.w2;
            Self::add(&mut w2, t - self.t_even, &self.even, &p);
            self.w2 = w2;
            self.even = p;
            self.t_even = t;
            let r2 = self.residual(p.energy, &w2);
            self.worst_diff = self.worst_diff.max((r - r2).abs());
            if let Some((tp, rp, wdp)) = self.pending.take() {
                self.judge(tp, rp, wdp);
            }
            self.judge(t, r, w[1]);
        } else {
            self.pending = Some((t, r, w[1]));
        }
    }

    /// The outcome, with the floor applied (module docs).
    pub fn finish(mut self) -> BalanceSummary {
        if let Some((tp, rp, wdp)) = self.pending.take() {
            self.judge(tp, rp, wdp);
        }
        let floor = ENERGY_FLOOR * self.scale;
        let failure =
            if let Some((time, r, rich)) = self.candidate.filter(|(_, r, _)| r.abs() > floor) {
                Some(BalanceFailure::Residual {
                    time,
                    residual: r,
                    tolerance: rich.max(floor),
                    scale: self.scale,
                })
            } else {
                self.producing
                    .filter(|(_, wd, _)| -wd > floor)
                    .map(|(time, work, rich)| BalanceFailure::Active {
                        time,
                        work,
                        tolerance: rich.max(floor),
                    })
            };
        BalanceSummary {
            checked: true,
            worst_residual: self.worst_residual,
            scale: self.scale,
            failure,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mass on a spring driven by a force: `E = (v^2 + x^2)/2`, `dE/dt = F v`, sampled
    /// exactly: the residual is the trapezoid error, second order, well inside the tolerance.
    /// A fake energy gain of 5 % of `S` fails.
    #[test]
    fn exact_samples_pass_and_a_gain_fails() {
        let run = |gain: f64| {
            let h = 1e-3;
            let steps = 10_000;
            let at = |t: f64| {
                // x = t sin t / 2 (resonant forcing F = cos t from rest), v = (sin t + t cos t) / 2
                let (x, v) = (0.5 * t * t.sin(), 0.5 * (t.sin() + t * t.cos()));
                let e = 0.5 * (v * v + x * x) * (1.0 + gain * t / 10.0);
                let p = t.cos() * v;
                Powers {
                    energy: e,
                    input_left: p,
                    input_right: p,
                    damper: 0.0,
                    modal: 0.0,
                }
            };
            let mut b = EnergyBalance::new(at(0.0), steps, 1, true);
            for k in 1..=steps {
                b.push(k as f64 * h, at(k as f64 * h));
            }
            b.finish()
        };
        let ok = run(0.0);
        assert!(ok.failure.is_none(), "{ok:?}");
        assert!(ok.worst_residual < 1e-6 * ok.scale, "{ok:?}");
        let bad = run(0.05);
        assert!(
            matches!(bad.failure, Some(BalanceFailure::Residual { .. })),
            "{bad:?}"
        );
    }
}
