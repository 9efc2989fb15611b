//! Physical sanity checks of a finished run ([`crate::run::run`] calls [`check`] before any
//! file is written): every number of the output tables is finite, and the energy balance of
//! the model holds.
//!
//! **Energy balance (eb-fractional, MODEL.md section 2).** Multiplying the modal equations
//! `J (q_i'' + 2 xi_i omega_i q_i' + omega_i^2 q_i) = b_i T_j` by `q_i'` and summing over `i`
//! (with `theta' = sum_i b_i q_i'`) gives `dE/dt = tau theta' - P_d - P_m`, where
//!
//! ```text
//! E   = J/2 sum_i (q_i'^2 + omega_i^2 q_i^2) + c theta^2 / 2     (kinetic + strain + joint spring)
//! P_d = d D^alpha theta * theta' = (tau - c theta - T_j) theta'  (the joint damper)
//! P_m = J sum_i 2 xi_i omega_i q_i'^2                            (modal damping, >= 0)
//! ```
//!
//! so `r(t) = E(t) - E(0) + W_d(t) + W_m(t) - W_in(t) = 0` with `W = int_0^t P dt` and
//! `W_in = int tau theta' dt` the motor's work. The damper is passive: for the Caputo
//! derivative `D^alpha theta = I^(1-alpha) theta'` and the fractional integral is a positive
//! operator (its kernel `t^-alpha / Gamma(1-alpha)` has the Laplace transform `s^(alpha-1)`,
//! of positive real part on the imaginary axis), so `W_d(t) = d int_0^t theta' I^(1-alpha)
//! theta' >= 0` for every `t` (for Riemann-Liouville only when `theta(0) = 0`, else the
//! initial term `theta(0) t^-alpha / Gamma(1-alpha)` is not sign-definite and only the balance
//! is checked).
//!
//! **Quadrature and tolerance.** The integrals are cumulative trapezoid sums over every step
//! (`H = h`: [`crate::run::run`] feeds every step to an [`EnergyAccumulator`] as it is
//! stepped, `O(1)` memory, as kept samples `every * h` apart would alias the high modes). For the exact trajectory `r` would then be the trapezoid
//! error, second order in `H` where the powers are smooth and first order across a jump of the
//! input; the same residual with every second sample, `r_2H`, gives the Richardson estimate
//! `|r_H - r_2H| / 3` of that error (second order; `|r_H - r_2H|` for first order). The
//! tolerance at each sample is `3 |r_H - r_2H|` (three times the larger estimate, the
//! margin for the stepper's own error, which is of the same order or smaller at the steps the
//! validation allows) plus the round-off of the sums, `16 eps (N + n) S` with `S` the largest
//! energy or work of the run, and never less than [`ENERGY_FLOOR`] of that energy. A run whose `|r|` or `-W_d` exceeds it has numbers that do not
//! obey the physics (a diverging or inaccurate step) and fails with the time and what to
//! change. Measured (issue 15): the seed arm passes at `max |r| / tol = 0.125`, 400 modes at
//! 0.23; with `joint.damping` at `h = 1e-4` the balance holds up to `1e4` and fails from
//! `3e4` (the stiff joint mode `|s| = (d / J)^(1 / (2 - alpha))` then has `|s| h > 0.3`), and
//! passes again at `h = 1e-5` up to `1e5`. Linear timoshenko-kv has the modal balance ([`check_modal`]); the rotating-frame model's
//! balance (configuration-dependent mass matrix) is accumulated inside its stepper with the
//! same tolerance rule (`src/integrate/nonlinear/balance.rs`).

/// The smallest tolerance of the balance, relative to the largest energy or work of the run.
/// The Richardson estimate bounds the error of the quadrature of the powers, not the
/// stepper's own energy error, which near a non-smooth start is larger. Measured on valid runs
/// of the seed arm (release, h = 1e-4): `initial.hub_angle = 0.1` with `gl` 1.1e-4 of the run's
/// energy; Riemann-Liouville at alpha = 0.9 with `initial.hub_angle = 0.1` (the `t^-alpha`
/// torque of the initial term) 2.6e-4; `joint.damping = 3e4` and `1e6` (a step input against
/// a stiff joint) 1.2e-4 and below 1.3e-3. Runs whose numbers are wrong are far beyond: the
/// built-in arm at `joint.damping = 1e14` (joint torque -0.02 N m where the applied 0.1 N m
/// must pass) 0.15, at `1e15` (divergence) 0.6. So the check is a test of the physics, for
/// instabilities and gross errors, with the floor at 1 % of the energy.
pub const ENERGY_FLOOR: f64 = 1e-2;

use crate::arm::Arm;
use crate::integrate::{Method, Trajectory};
use crate::joint::Derivative;
use crate::model::eb_fractional::EbFractionalModel;
use crate::model::timoshenko_kv::TimoshenkoKvModel;
use crate::output::Table;

/// Why a run's numbers cannot be trusted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SanityError {
    /// An output holds NaN or an infinity.
    #[error("{what}: column {column} is {value} at row {row}, not a result: an input is out of range or the run diverged; check the scenario's magnitudes (and for a run, try a smaller simulation.step)")]
    NonFinite {
        /// The table.
        what: String,
        /// Its column.
        column: String,
        /// The 1-based data row.
        row: usize,
        /// The value.
        value: f64,
    },
    /// The energy balance fails.
    #[error("energy balance fails at t = {time:.6} s: energy stored + dissipated - work of the motor = {residual:.3e} J, beyond the tolerance {tolerance:.3e} J (largest energy of the run {scale:.3e} J){hint}")]
    Balance {
        /// Time of the worst sample, s.
        time: f64,
        /// `r(t)`, J.
        residual: f64,
        /// Its tolerance, J.
        tolerance: f64,
        /// `S`, J.
        scale: f64,
        /// What to change.
        hint: String,
    },
    /// The joint damper produced energy.
    #[error("the joint damper produced energy: its work is {work:.3e} J at t = {time:.6} s (must be >= 0 within {tolerance:.3e} J); the numbers are not physical{hint}")]
    Active {
        /// Time, s.
        time: f64,
        /// `W_d(t)`, J.
        work: f64,
        /// Tolerance, J.
        tolerance: f64,
        /// What to change.
        hint: String,
    },
}

/// Every value of `table` is finite.
///
/// # Errors
/// [`SanityError::NonFinite`] at the first non-finite value.
pub fn finite_table(table: &Table, what: &str) -> Result<(), SanityError> {
    for (r, row) in table.rows.iter().enumerate() {
        if let Some((c, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SanityError::NonFinite {
                what: what.to_owned(),
                column: table.header.get(c).cloned().unwrap_or_default(),
                row: r + 1,
                value: *v,
            });
        }
    }
    Ok(())
}

/// The energy balance of one run: the residual `r` and damper work `W_d` at each kept sample,
/// and their tolerance (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Balance {
    /// Sample times, s.
    pub time: Vec<f64>,
    /// `r(t_k)`, J.
    pub residual: Vec<f64>,
    /// `W_d(t_k)`, J.
    pub damper_work: Vec<f64>,
    /// Tolerance at each sample, J.
    pub tolerance: Vec<f64>,
    /// `S`, J.
    pub scale: f64,
}

/// How the modal damping dissipates: `P_m = J sum_i 2 xi_i omega_i q_i'^2` (eb-fractional,
/// diagonal) or `P_m = q'^T H q'` (timoshenko-kv, `H` the dense Kelvin-Voigt and air damping
/// matrix, symmetric positive semidefinite: the Hessian of the Rayleigh function).
#[derive(Clone, Copy, Debug)]
pub enum ModalDamping<'a> {
    /// `xi_i`.
    Ratios(&'a [f64]),
    /// `H`, N m s.
    Matrix(&'a nalgebra::DMatrix<f64>),
}

/// The modal system `J (q'' + W2 q) + D q' = b T_j`, `T_j = tau - c theta - d D^alpha theta`,
/// `theta = b . q` that eb-fractional and timoshenko-kv share (MODEL.md sections 2 and 3),
/// with `D = 2 J xi omega` (diagonal) or `D = H`: multiplying by `q'` gives the same balance
/// `dE/dt = tau theta' - P_d - P_m` (module docs) with the model's `P_m` ([`ModalDamping`]).
#[derive(Clone, Copy, Debug)]
pub struct ModalSystem<'a> {
    /// `omega_i`, rad/s.
    pub omega: &'a [f64],
    /// `b_i`, the hub angle of each mode.
    pub root: &'a [f64],
    /// `J`, kg m^2.
    pub modal_mass: f64,
    /// The joint spring `c`, N m/rad.
    pub stiffness: f64,
    /// The joint damper `d` (for the hint).
    pub damping: f64,
    /// The joint order `alpha` (for the hint).
    pub order: f64,
    /// The modal damping.
    pub modal_damping: ModalDamping<'a>,
}

impl<'a> ModalSystem<'a> {
    /// The modal system of an eb-fractional model.
    pub fn eb(m: &'a EbFractionalModel) -> Self {
        ModalSystem {
            omega: &m.omega,
            root: &m.root_slope,
            modal_mass: m.modal_mass,
            stiffness: m.joint.stiffness,
            damping: m.joint.damping,
            order: m.joint.order,
            modal_damping: ModalDamping::Ratios(&m.damping_ratio),
        }
    }

    /// The modal system of a linear timoshenko-kv model.
    pub fn timoshenko(m: &'a TimoshenkoKvModel) -> Self {
        ModalSystem {
            omega: &m.omega,
            root: &m.root_rotation,
            modal_mass: m.modal_mass,
            stiffness: m.joint.stiffness,
            damping: m.joint.damping,
            order: m.joint.order,
            modal_damping: ModalDamping::Matrix(&m.damping),
        }
    }

    fn mode_count(&self) -> usize {
        self.omega.len()
    }

    fn hub_angle(&self, q: &[f64]) -> f64 {
        self.root.iter().zip(q).map(|(b, q)| b * q).sum()
    }
}

/// Powers and energy at sample `k` of `traj`: `(E, P_in, P_d, P_m)`.
fn powers(m: &ModalSystem, traj: &Trajectory, k: usize) -> [f64; 4] {
    powers_at(
        m,
        &traj.q[k],
        &traj.dq[k],
        traj.input[k],
        traj.joint_torque[k],
    )
}

/// `(E, P_in, P_d, P_m)` of the state `q, q'` with motor torque `tau` and joint torque `T_j`
/// (module docs).
fn powers_at(m: &ModalSystem, q: &[f64], dq: &[f64], tau: f64, joint_torque: f64) -> [f64; 4] {
    let c = m.stiffness;
    let j = m.modal_mass;
    let theta = m.hub_angle(q);
    let rate = m.hub_angle(dq);
    let mut e = 0.5 * c * theta * theta;
    let mut pm = 0.0;
    for i in 0..m.mode_count() {
        let w = m.omega[i];
        e += 0.5 * j * (dq[i] * dq[i] + w * w * q[i] * q[i]);
        pm += match m.modal_damping {
            ModalDamping::Ratios(xi) => j * 2.0 * xi[i] * w * dq[i] * dq[i],
            ModalDamping::Matrix(h) => {
                dq[i] * (0..m.mode_count()).map(|l| h[(i, l)] * dq[l]).sum::<f64>()
            }
        };
    }
    let pd = (tau - c * theta - joint_torque) * rate;
    [e, tau * rate, pd, pm]
}

/// `r` and `W_d` at the samples `0, stride, 2 stride, ...` by the cumulative trapezoid rule.
fn residual(m: &ModalSystem, traj: &Trajectory, stride: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let idx: Vec<usize> = (0..traj.time.len()).step_by(stride).collect();
    let p: Vec<[f64; 4]> = idx.iter().map(|&k| powers(m, traj, k)).collect();
    let (mut w_in, mut w_d, mut w_m) = (0.0, 0.0, 0.0);
    let mut r = vec![0.0; idx.len()];
    let mut wd = vec![0.0; idx.len()];
    let mut scale = p.first().map_or(0.0, |p| p[0].abs());
    for n in 1..idx.len() {
        let dt = traj.time[idx[n]] - traj.time[idx[n - 1]];
        w_in += 0.5 * dt * (p[n][1] + p[n - 1][1]);
        w_d += 0.5 * dt * (p[n][2] + p[n - 1][2]);
        w_m += 0.5 * dt * (p[n][3] + p[n - 1][3]);
        r[n] = p[n][0] - p[0][0] + w_d + w_m - w_in;
        wd[n] = w_d;
        scale = scale
            .max(p[n][0].abs())
            .max(w_in.abs())
            .max(w_d.abs())
            .max(w_m.abs());
    }
    (r, wd, scale)
}

/// The energy a first-order (backward Euler) step removes, cumulated: backward Euler on
/// `q' = v, J v' = -J omega^2 q + F` satisfies exactly
/// `E_(n+1) - E_n = h v_(n+1) F_(n+1) - J/2 sum_i ((v_(n+1) - v_n)^2 + omega_i^2 (q_(n+1) - q_n)^2)`,
/// so its energy falls short of the exact balance by the last sum (first order in `h`), which
/// is computed here from consecutive samples (every step kept).
fn backward_euler_dissipation(m: &ModalSystem, traj: &Trajectory) -> Vec<f64> {
    let mut acc = 0.0;
    let mut out = vec![0.0; traj.time.len()];
    for (k, slot) in out.iter_mut().enumerate().skip(1) {
        for i in 0..m.mode_count() {
            let dv = traj.dq[k][i] - traj.dq[k - 1][i];
            let dx = traj.q[k][i] - traj.q[k - 1][i];
            acc += 0.5 * m.modal_mass * (dv * dv + m.omega[i] * m.omega[i] * dx * dx);
            // (eb-fractional only: the timoshenko-kv steppers are second order or exact)
        }
        *slot = acc;
    }
    out
}

/// The energy balance of an eb-fractional run (module docs); `first_order` for the backward
/// Euler steppers (`gl`, `gl-state-space`), whose own energy loss
/// ([`backward_euler_dissipation`], twice it) joins the tolerance.
pub fn eb_balance(m: &EbFractionalModel, traj: &Trajectory, first_order: bool) -> Balance {
    modal_balance(&ModalSystem::eb(m), traj, first_order)
}

/// The energy balance of a run of either modal model ([`eb_balance`]).
pub fn modal_balance(m: &ModalSystem, traj: &Trajectory, first_order: bool) -> Balance {
    let (r, wd, scale) = residual(m, traj, 1);
    let numerical = if first_order {
        backward_euler_dissipation(m, traj)
    } else {
        vec![0.0; traj.time.len()]
    };
    let (r2, _, _) = residual(m, traj, 2);
    let n = traj.time.len();
    let roundoff = 16.0 * f64::EPSILON * (n + m.mode_count()) as f64 * scale;
    // r_2H at the even samples; at an odd sample the larger difference of its neighbours.
    let diff: Vec<f64> = (0..n)
        .map(|k| {
            let at = |j: usize| (r[2 * j] - r2[j]).abs();
            if k % 2 == 0 {
                at(k / 2)
            } else if 2 * (k / 2 + 1) < n {
                at(k / 2).max(at(k / 2 + 1))
            } else {
                at(k / 2)
            }
        })
        .collect();
    // the tolerance at t_k covers the largest estimate so far (errors accumulate in time)
    let mut worst = 0.0_f64;
    let tolerance = diff
        .iter()
        .zip(&numerical)
        .map(|(d, num)| {
            worst = worst.max(*d);
            (3.0 * worst + 2.0 * num + roundoff).max(ENERGY_FLOOR * scale)
        })
        .collect();
    Balance {
        time: traj.time.clone(),
        residual: r,
        damper_work: wd,
        tolerance,
        scale,
    }
}

/// The energy balance of a run whose `traj` holds every step, for the models that have one:
/// eb-fractional and linear timoshenko-kv ([`check_modal`]; the rotating model's balance, with
/// its configuration-dependent mass matrix, is accumulated inside its stepper,
/// `src/integrate/nonlinear/balance.rs`). `method` decides the first-order allowance of
/// [`eb_balance`] (`gl`, `gl-state-space`).
///
/// # Errors
/// As [`check_eb`].
pub fn check_energy(
    arm: &Arm,
    traj: &Trajectory,
    method: Method,
    step: f64,
) -> Result<(), SanityError> {
    let Some(mut acc) = EnergyAccumulator::of(arm, method, step, traj.time.len()) else {
        return Ok(());
    };
    for k in 0..traj.time.len() {
        acc.push(
            traj.time[k],
            &traj.q[k],
            &traj.dq[k],
            traj.input[k],
            traj.joint_torque[k],
        );
    }
    acc.finish()
}

/// Check the energy balance of an eb-fractional run; `passive` whether the damper must be
/// passive (Caputo, or `theta(0) = 0`); `step` the time step, for the hint; `first_order` as
/// in [`eb_balance`]. `traj` must hold every step.
///
/// # Errors
/// [`SanityError::Balance`] or [`SanityError::Active`] at the worst sample.
pub fn check_eb(
    m: &EbFractionalModel,
    traj: &Trajectory,
    derivative: Derivative,
    step: f64,
    first_order: bool,
) -> Result<Balance, SanityError> {
    check_modal(&ModalSystem::eb(m), traj, derivative, step, first_order)
}

/// What to change when the balance fails. The stiff joint mode of a large damper, `J s^2 +
/// d s^alpha = 0`, `|s| = (d/J)^(1/(2-alpha))`: above `|s| h` of about 0.3 the trapezoidal
/// convolution quadrature (not L-stable) no longer damps it (measured, module docs). Below
/// that the damper is resolved and the run's own energy error is the cause: the seed arm with
/// 45 modes at `joint.order = 0.6789` and `h = 1e-4` has a residual of 3.7e-5 J at `t = 2 h`
/// (7 % of a 0.01 s run's largest energy), 1.3e-5 J at `h/2`, and passes at `h/4` (issue 15).
fn balance_hint(m: &ModalSystem, step: f64) -> String {
    let joint_mode = (m.damping / m.modal_mass).powf(1.0 / (2.0 - m.order));
    if joint_mode * step > 0.3 {
        return format!(
            "; the joint damper's mode |s| = (d/J)^(1/(2-alpha)) = {joint_mode:.3e} rad/s has |s| h = {:.3}, and above about 0.3 the trapezoidal convolution quadrature (not L-stable) no longer damps it: use a smaller simulation.step, simulation.method = \"gl\" (backward Euler, L-stable, first order) or a smaller joint.damping (here d = {}); with more modes, a smaller step resolves the highest one",
            joint_mode * step,
            m.damping
        );
    }
    let highest = m.omega.iter().copied().fold(0.0, f64::max);
    format!(
        "; the step resolves the joint damper's mode (|s| h = {:.3}), so this is the run's own \
         energy error, which falls with the step: use a smaller simulation.step (here {step:e} s) \
         or fewer modes (the highest, omega = {highest:.3e} rad/s, has omega h = {:.3e})",
        joint_mode * step,
        highest * step
    )
}

/// [`check_eb`] for either modal model ([`ModalSystem`]).
///
/// # Errors
/// As [`check_eb`].
pub fn check_modal(
    m: &ModalSystem,
    traj: &Trajectory,
    derivative: Derivative,
    step: f64,
    first_order: bool,
) -> Result<Balance, SanityError> {
    let b = modal_balance(m, traj, first_order);
    let theta0 = traj.q.first().map_or(0.0, |q| m.hub_angle(q));
    let passive = derivative == Derivative::Caputo || theta0 == 0.0;
    if !passive {
        // Riemann-Liouville from theta(0) != 0: the damper's initial term
        // d theta(0) t^-alpha / Gamma(1 - alpha) makes its power singular at t = 0, which no
        // trapezoid sum integrates: the balance is not checked (finiteness still is)
        return Ok(b);
    }
    let hint = balance_hint(m, step);
    let worst = (0..b.time.len())
        .filter(|&k| b.residual[k].abs() > b.tolerance[k])
        .max_by(|&a, &c| {
            (b.residual[a].abs() / b.tolerance[a])
                .total_cmp(&(b.residual[c].abs() / b.tolerance[c]))
        });
    if let Some(k) = worst {
        return Err(SanityError::Balance {
            time: b.time[k],
            residual: b.residual[k],
            tolerance: b.tolerance[k],
            scale: b.scale,
            hint,
        });
    }
    if passive {
        if let Some(k) = (0..b.time.len()).find(|&k| -b.damper_work[k] > b.tolerance[k]) {
            return Err(SanityError::Active {
                time: b.time[k],
                work: b.damper_work[k],
                tolerance: b.tolerance[k],
                hint,
            });
        }
    }
    Ok(b)
}

/// Largest number of samples [`EnergyAccumulator`] holds as candidates of a failure (of each
/// kind), 65 536 (2 MB). A valid run has none (module docs: its residual stays far below the
/// tolerance); a failing one keeps its worst ones.
pub const MAX_CANDIDATES: usize = 1 << 16;

/// A sample that fails the balance (or the passivity) with the tolerance known so far.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    time: f64,
    /// `r` (or `W_d`), J.
    value: f64,
    /// `3 max_(j <= k) |r_H - r_2H| + 2 W_num`: the tolerance without round-off and floor.
    allowance: f64,
}

/// The energy balance of [`modal_balance`] and the decision of [`check_modal`], computed on
/// the fly from the samples of every step in order ([`Self::push`], `O(n)` per step for
/// eb-fractional, `O(n^2)` with a dense damping matrix; memory `O(n)` plus at most
/// [`MAX_CANDIDATES`] failing samples): the same cumulative trapezoid sums at `H` and `2H`
/// (one sample of delay for the odd samples, whose estimate takes the next even one), the
/// same backward-Euler allowance, the same tolerance. The round-off term and the floor need
/// the run's largest energy `S`, known only at its end: a sample that passes with the `S` so
/// far passes with the final one (both terms grow with `S`), so only the samples failing so
/// far are held, and decided in [`Self::finish`]. The numbers are those of [`check_modal`]
/// (the same operations in the same order; test `accumulator_matches_the_vector_balance`).
/// The sink of [`crate::run::run`], which thus needs no copy of the run.
#[derive(Debug)]
pub struct EnergyAccumulator<'a> {
    m: ModalSystem<'a>,
    derivative: Derivative,
    step: f64,
    first_order: bool,
    /// `N + 1` samples of the run (for the round-off term).
    samples: usize,
    k: usize,
    p0: [f64; 4],
    prev: (f64, [f64; 4]),
    prev_q: Vec<f64>,
    prev_dq: Vec<f64>,
    /// `W_in, W_d, W_m` at `H`, and at `2H` (the even samples).
    w1: [f64; 3],
    w2: [f64; 3],
    prev_even: (f64, [f64; 4]),
    scale: f64,
    numerical: f64,
    worst: f64,
    /// `|r_H - r_2H|` at the last even sample.
    at_even: f64,
    /// An odd sample waiting for the next even one: `(t, r, W_d, W_num)`.
    odd: Option<(f64, f64, f64, f64)>,
    theta0: f64,
    balance: Vec<Candidate>,
    active: Vec<Candidate>,
}

impl<'a> EnergyAccumulator<'a> {
    /// The accumulator of a run of `arm` with `method` (the first-order allowance of
    /// `gl`, `gl-state-space`), step `step` (for the hint) and `samples = N + 1` samples;
    /// `None` for a model without a balance (the rotating model, [`check_energy`]).
    pub fn of(arm: &'a Arm, method: Method, step: f64, samples: usize) -> Option<Self> {
        let first_order = matches!(method, Method::Gl | Method::GlStateSpace);
        let (m, derivative, order1) = match arm {
            Arm::EbFractional(m) => (ModalSystem::eb(m), m.derivative, first_order),
            Arm::TimoshenkoKv(m) => (ModalSystem::timoshenko(m), m.derivative, false),
            Arm::Rotating(_) => return None,
        };
        Some(Self::new(m, derivative, step, order1, samples))
    }

    /// The accumulator of the modal system `m` ([`check_modal`]'s arguments) for `samples`
    /// samples.
    pub fn new(
        m: ModalSystem<'a>,
        derivative: Derivative,
        step: f64,
        first_order: bool,
        samples: usize,
    ) -> Self {
        EnergyAccumulator {
            m,
            derivative,
            step,
            first_order,
            samples,
            k: 0,
            p0: [0.0; 4],
            prev: (0.0, [0.0; 4]),
            prev_q: Vec::new(),
            prev_dq: Vec::new(),
            w1: [0.0; 3],
            w2: [0.0; 3],
            prev_even: (0.0, [0.0; 4]),
            scale: 0.0,
            numerical: 0.0,
            worst: 0.0,
            at_even: 0.0,
            odd: None,
            theta0: 0.0,
            balance: Vec::new(),
            active: Vec::new(),
        }
    }

    /// The next sample (every step, in order).
    pub fn push(&mut self, t: f64, q: &[f64], dq: &[f64], tau: f64, joint_torque: f64) {
        let p = powers_at(&self.m, q, dq, tau, joint_torque);
        let k = self.k;
        self.k += 1;
        if k == 0 {
            self.p0 = p;
            self.prev = (t, p);
            self.prev_even = (t, p);
            self.scale = p[0].abs();
            self.theta0 = self.m.hub_angle(q);
            self.prev_q = q.to_vec();
            self.prev_dq = dq.to_vec();
            self.at_even = 0.0;
            self.settle(t, 0.0, 0.0, 0.0, 0.0);
            return;
        }
        let trapezoid = |w: &mut [f64; 3], dt: f64, a: &[f64; 4], b: &[f64; 4]| {
            w[0] += 0.5 * dt * (a[1] + b[1]);
            w[1] += 0.5 * dt * (a[2] + b[2]);
            w[2] += 0.5 * dt * (a[3] + b[3]);
        };
        let residual = |w: &[f64; 3], p0: &[f64; 4]| p[0] - p0[0] + w[1] + w[2] - w[0];
        let (t_prev, p_prev) = self.prev;
        trapezoid(&mut self.w1, t - t_prev, &p, &p_prev);
        let r = residual(&self.w1, &self.p0);
        let wd = self.w1[1];
        self.scale = self
            .scale
            .max(p[0].abs())
            .max(self.w1[0].abs())
            .max(self.w1[1].abs())
            .max(self.w1[2].abs());
        if self.first_order {
            for i in 0..self.m.mode_count() {
                let dv = dq[i] - self.prev_dq[i];
                let dx = q[i] - self.prev_q[i];
                self.numerical += 0.5
                    * self.m.modal_mass
                    * (dv * dv + self.m.omega[i] * self.m.omega[i] * dx * dx);
            }
            self.prev_q.copy_from_slice(q);
            self.prev_dq.copy_from_slice(dq);
        }
        self.prev = (t, p);
        if k.is_multiple_of(2) {
            let (t_e, p_e) = self.prev_even;
            trapezoid(&mut self.w2, t - t_e, &p, &p_e);
            let r2 = residual(&self.w2, &self.p0);
            self.prev_even = (t, p);
            let at = (r - r2).abs();
            if let Some((to, ro, wdo, no)) = self.odd.take() {
                let d = self.at_even.max(at);
                self.settle(to, ro, wdo, no, d);
            }
            self.at_even = at;
            self.settle(t, r, wd, self.numerical, at);
        } else {
            self.odd = Some((t, r, wd, self.numerical));
        }
    }

    /// Sample with residual `r`, damper work `wd`, allowance `num` and estimate `diff`, in
    /// sample order: held as a candidate if it fails with the tolerance so far.
    fn settle(&mut self, t: f64, r: f64, wd: f64, num: f64, diff: f64) {
        self.worst = self.worst.max(diff);
        let allowance = 3.0 * self.worst + 2.0 * num;
        let tol = self.tolerance(allowance);
        if r.abs() > tol {
            self.balance.push(Candidate {
                time: t,
                value: r,
                allowance,
            });
        }
        if -wd > tol {
            self.active.push(Candidate {
                time: t,
                value: wd,
                allowance,
            });
        }
        let (roundoff, floor) = self.terms();
        let fails = |c: &Candidate, v: f64| v > (c.allowance + roundoff).max(floor);
        if self.balance.len() >= MAX_CANDIDATES {
            self.balance.retain(|c| fails(c, c.value.abs()));
            thin(&mut self.balance);
        }
        if self.active.len() >= MAX_CANDIDATES {
            self.active.retain(|c| fails(c, -c.value));
            self.active.truncate(MAX_CANDIDATES / 2);
        }
    }

    /// The round-off term `16 eps (N + 1 + n) S` and the floor [`ENERGY_FLOOR`] `S` with the
    /// `S` so far.
    fn terms(&self) -> (f64, f64) {
        let roundoff =
            16.0 * f64::EPSILON * (self.samples + self.m.mode_count()) as f64 * self.scale;
        (roundoff, ENERGY_FLOOR * self.scale)
    }

    fn tolerance(&self, allowance: f64) -> f64 {
        let (roundoff, floor) = self.terms();
        (allowance + roundoff).max(floor)
    }

    /// The decision of [`check_modal`] once every sample is in.
    ///
    /// # Errors
    /// As [`check_modal`].
    pub fn finish(mut self) -> Result<(), SanityError> {
        if let Some((to, ro, wdo, no)) = self.odd.take() {
            let d = self.at_even;
            self.settle(to, ro, wdo, no, d);
        }
        let passive = self.derivative == Derivative::Caputo || self.theta0 == 0.0;
        if !passive {
            return Ok(());
        }
        let hint = balance_hint(&self.m, self.step);
        let worst = self
            .balance
            .iter()
            .map(|c| (c, self.tolerance(c.allowance)))
            .filter(|(c, tol)| c.value.abs() > *tol)
            .max_by(|a, b| (a.0.value.abs() / a.1).total_cmp(&(b.0.value.abs() / b.1)));
        if let Some((c, tolerance)) = worst {
            return Err(SanityError::Balance {
                time: c.time,
                residual: c.value,
                tolerance,
                scale: self.scale,
                hint,
            });
        }
        let first = self
            .active
            .iter()
            .map(|c| (c, self.tolerance(c.allowance)))
            .find(|(c, tol)| -c.value > *tol);
        if let Some((c, tolerance)) = first {
            return Err(SanityError::Active {
                time: c.time,
                work: c.value,
                tolerance,
                hint,
            });
        }
        Ok(())
    }
}

/// Halve a full candidate list after pruning: keep the worse half by `|r| / allowance` (the
/// worst sample is reported from it).
fn thin(v: &mut Vec<Candidate>) {
    if v.len() < MAX_CANDIDATES {
        return;
    }
    let ratio = |c: &Candidate| c.value.abs() / c.allowance.max(f64::MIN_POSITIVE);
    let mut r: Vec<f64> = v.iter().map(ratio).collect();
    let mid = r.len() / 2;
    let (_, cut, _) = r.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let cut = *cut;
    v.retain(|c| ratio(c) >= cut);
}

impl crate::integrate::SampleSink for EnergyAccumulator<'_> {
    fn every_step(&self) -> bool {
        true
    }

    fn keeps_in_memory(&self) -> bool {
        true
    }

    fn sample(&mut self, s: &crate::integrate::Sample<'_>, _kept: bool) {
        self.push(s.time, s.q, s.dq, s.input, s.joint_torque);
    }
}
