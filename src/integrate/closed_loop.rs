//! The closed loop of a linear ODE model (`dx/dt = A x + B tau`, a viscous joint folded into
//! `A`: timoshenko-kv and eb-fractional with `alpha = 1`) and a [`Controller`]
//! (MODEL.md section 6), stepped exactly.
//!
//! **Continuous and unsaturated: the loop folded into the linear system.** The law is linear
//! in the state, so the closed loop is the LTI system of the augmented state `X = [x, z]`,
//! `z = ∫ (r - theta)`:
//! ```text
//! X' = [[A - B K, k_i B], [-c_theta, 0]] X + [[B, 0], [0, 1]] [k_r r + tau_d, r]
//! ```
//! and is propagated by the exact discrete propagator of that system (Van Loan 1978, as the
//! open-loop `exact` stepper, [`super::timoshenko_kv::ExactPropagator`]): exact for a
//! reference and a disturbance that are piecewise linear on the grid (a step), with no
//! splitting error between the controller and the plant. This keeps the accuracy of the
//! `exact` stepper, which evaluating the controller once per step could not (that is a
//! zero-order hold at the step rate, first order in `h`).
//!
//! **Sampled (`control.sample_rate`), or saturated.** The plant is propagated exactly over
//! each step with the open-loop propagator; the controller reads the state at the sample
//! instants `t_k = k T` (`T` a whole number of steps) and holds `u_k` over `[t_k, t_k+1)`
//! (zero-order hold), so the run is the exact discrete-time loop
//! `x_{k+1} = e^{AT} x_k + ∫_0^T e^{As} ds B u_k` (plus the exactly integrated disturbance).
//! The integral is the rectangle sum `z_{k+1} = z_k + T e_k`, held while the output is
//! saturated and the error would drive it further (conditional integration, anti-windup). A
//! continuous controller with a `torque_limit` is sampled at every step: the saturated loop
//! is not linear, and that zero-order hold at the step rate is first order in `h`.

use nalgebra::{DMatrix, DVector};

use super::{InitialState, Observer, Recorder, SimulationError, StepOptions, Trajectory};
use crate::control::{ControlTrace, Controller};
use crate::input::Input;
use crate::joint::FractionalJoint;

/// Steps between two finiteness checks and calls of [`Observer::observe_step`].
const OBSERVE_EVERY: usize = 1024;

/// The exact propagator of `X' = A X + B u` over `h` for `u` linear over the step:
/// `X_{n+1} = Phi X_n + G0 u_n + G1 (u_{n+1} - u_n)`, from `exp(M h)`,
/// `M = [[A, B, 0], [0, 0, I/h], [0, 0, 0]]` (Van Loan 1978), in the balanced coordinates
/// `Y = S X` (`S = diag(scale)`).
struct Propagator {
    scale: Vec<f64>,
    phi: DMatrix<f64>,
    g0: DMatrix<f64>,
    g1: DMatrix<f64>,
}

impl Propagator {
    fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, scale: &[f64], h: f64) -> Self {
        let n = a.nrows();
        let m = b.ncols();
        let mut big = DMatrix::<f64>::zeros(n + 2 * m, n + 2 * m);
        for i in 0..n {
            for j in 0..n {
                big[(i, j)] = scale[i] * a[(i, j)] / scale[j];
            }
            for j in 0..m {
                big[(i, n + j)] = scale[i] * b[(i, j)];
            }
        }
        for j in 0..m {
            big[(n + j, n + m + j)] = 1.0 / h;
        }
        let e = (big * h).exp();
        Propagator {
            scale: scale.to_vec(),
            phi: e.view((0, 0), (n, n)).into_owned(),
            g0: e.view((0, n), (n, m)).into_owned(),
            g1: e.view((0, n + m), (n, m)).into_owned(),
        }
    }

    /// `out = Phi y + G0 u0 + G1 du`, in place (no allocation per step: O(n^2) for `n`
    /// states).
    fn step_into(&self, y: &DVector<f64>, u0: &[f64], du: &[f64], out: &mut DVector<f64>) {
        out.gemv(1.0, &self.phi, y, 0.0);
        for j in 0..u0.len() {
            out.axpy(u0[j], &self.g0.column(j), 1.0);
            out.axpy(du[j], &self.g1.column(j), 1.0);
        }
    }

    fn balance(&self, x: &[f64]) -> DVector<f64> {
        DVector::from_iterator(x.len(), x.iter().zip(&self.scale).map(|(x, s)| x * s))
    }

    fn unbalance(&self, y: &DVector<f64>) -> Vec<f64> {
        y.iter().zip(&self.scale).map(|(y, s)| y / s).collect()
    }
}

/// The linear plant of a closed loop: `dx/dt = a x + b tau` on `x = [q, q']`, the joint whose
/// torque `T_j = tau - c theta - d theta'` is recorded, and the balancing scale of the
/// displacement coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Plant<'a> {
    /// `A` (viscous joint folded in).
    pub a: &'a DMatrix<f64>,
    /// `B`.
    pub b: &'a DVector<f64>,
    /// The joint, for the recorded `T_j`.
    pub joint: FractionalJoint,
    /// The balancing scale of `q` (`omega_i`, 1 for the rigid mode).
    pub sigma: &'a [f64],
}

/// The closed loop of `plant` and a continuous, unsaturated `ctl` as one LTI system
/// (module docs): `X' = A_cl X + B_cl [k_r r + tau_d, r]` with
/// ```text
/// A_cl = [[A - B K, k_i B], [-c_theta, 0]],   B_cl = [[B, 0], [0, 1]]
/// ```
/// on `X = [x, z]`, or without the integrator state `z` (`integrator = false`, for a loop with
/// `k_i = 0`: `z` then feeds nothing back and would only add an uncontrollable pole at 0):
/// `A_cl = A - B K`, `B_cl = [B, 0]`.
pub fn loop_matrices(
    plant: Plant<'_>,
    ctl: &Controller,
    integrator: bool,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let dim = plant.a.nrows();
    let nm = dim / 2;
    let size = dim + usize::from(integrator);
    let mut a = DMatrix::<f64>::zeros(size, size);
    let mut b = DMatrix::<f64>::zeros(size, 2);
    for i in 0..dim {
        for j in 0..dim {
            a[(i, j)] = plant.a[(i, j)] - plant.b[i] * ctl.state_gain[j];
        }
        b[(i, 0)] = plant.b[i];
    }
    if integrator {
        for i in 0..dim {
            a[(i, dim)] = ctl.integral_gain * plant.b[i];
        }
        for j in 0..nm {
            a[(dim, j)] = -ctl.hub[j];
        }
        b[(dim, 1)] = 1.0;
    }
    (a, b)
}

/// Simulate the closed loop of `plant` and `controller` (module docs) from `initial`, the
/// hub-angle `reference` and the disturbance torque `disturbance` (`[input]`). The
/// trajectory's input is the total hub torque (controller after saturation plus disturbance).
///
/// # Errors
/// [`SimulationError::NonFinite`] if the state blows up.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    plant: Plant<'_>,
    controller: &Controller,
    reference: &Input,
    disturbance: &Input,
    initial: &InitialState,
    opts: &StepOptions,
    obs: &mut dyn Observer,
) -> Result<(Trajectory, ControlTrace), SimulationError> {
    let steps = opts.steps();
    obs.observe_init(steps);
    let out = run(
        plant,
        controller,
        reference,
        disturbance,
        initial,
        opts,
        steps,
        obs,
    );
    obs.observe_final();
    out
}

#[allow(clippy::too_many_arguments)]
fn run(
    plant: Plant<'_>,
    ctl: &Controller,
    reference: &Input,
    disturbance: &Input,
    initial: &InitialState,
    opts: &StepOptions,
    steps: usize,
    obs: &mut dyn Observer,
) -> Result<(Trajectory, ControlTrace), SimulationError> {
    let nm = initial.q.len();
    let dim = 2 * nm;
    let h = opts.step;
    let mut scale: Vec<f64> = (0..dim)
        .map(|i| if i < nm { plant.sigma[i] } else { 1.0 })
        .collect();
    scale.push(1.0);
    let mut x0: Vec<f64> = initial.q.iter().chain(&initial.dq).copied().collect();
    x0.push(0.0);
    let mut rec = Recorder::new(opts.every, steps);
    let mut trace = ControlTrace::default();
    let joint = plant.joint;
    let mut record = |rec: &mut Recorder, t: f64, x: &[f64], applied: f64, command: f64| {
        let r = reference.value(t);
        let total = applied + disturbance.value(t);
        let th = ctl.hub_angle(&x[..nm]);
        let rate = ctl.hub_angle(&x[nm..dim]);
        rec.record(
            t,
            &x[..nm],
            &x[nm..dim],
            total,
            joint.torque(total, th, rate),
        );
        trace.reference.push(r);
        trace.error.push(r - th);
        trace.command.push(command * ctl.command_unit);
        trace.applied.push(applied);
    };
    let non_finite = |t: f64, n: usize| SimulationError::NonFinite {
        time: t,
        step: n,
        method: "exact (closed loop)",
    };
    if ctl.is_lti() {
        let (a, b) = loop_matrices(plant, ctl, true);
        let prop = Propagator::new(&a, &b, &scale, h);
        let inputs = |t: f64, left: bool| {
            let (r, d) = if left {
                (reference.left_value(t), disturbance.left_value(t))
            } else {
                (reference.value(t), disturbance.value(t))
            };
            [ctl.reference_gain * r + d, r]
        };
        let u_of = |x: &[f64], t: f64| ctl.command(&x[..dim], reference.value(t), x[dim]);
        let mut y = prop.balance(&x0);
        let u = u_of(&x0, 0.0);
        record(&mut rec, 0.0, &x0, u, u);
        let mut u0 = inputs(0.0, false);
        let mut next = y.clone();
        for n in 0..steps {
            let n1 = n + 1;
            let t1 = n1 as f64 * h;
            let u1 = inputs(t1, true);
            prop.step_into(&y, &u0, &[u1[0] - u0[0], u1[1] - u0[1]], &mut next);
            std::mem::swap(&mut y, &mut next);
            u0 = inputs(t1, false);
            let wanted = rec.wants(n1);
            if (wanted || n1.is_multiple_of(OBSERVE_EVERY)) && !y.iter().all(|v| v.is_finite()) {
                return Err(non_finite(t1, n1));
            }
            if wanted {
                let x = prop.unbalance(&y);
                let u = u_of(&x, t1);
                record(&mut rec, t1, &x, u, u);
            }
            if n1.is_multiple_of(OBSERVE_EVERY) {
                obs.observe_step(n1);
            }
        }
    } else {
        let a = plant.a.clone();
        let b = DMatrix::from_column_slice(dim, 1, plant.b.as_slice());
        let prop = Propagator::new(&a, &b, &scale[..dim], h);
        let every = ctl.sample_steps.unwrap_or(1);
        let period = every as f64 * h;
        let mut y = prop.balance(&x0[..dim]);
        let mut next = y.clone();
        let mut z = 0.0;
        let (mut command, mut applied) = (0.0, 0.0);
        let mut d0 = disturbance.value(0.0);
        for n in 0..=steps {
            let t = n as f64 * h;
            if n % every == 0 || rec.wants(n) {
                let x = prop.unbalance(&y);
                if n % every == 0 {
                    let r = reference.value(t);
                    command = ctl.command(&x, r, z);
                    applied = ctl.saturate(command);
                    let e = r - ctl.hub_angle(&x[..nm]);
                    let winding = applied != command && e * command > 0.0;
                    if !winding {
                        z += period * e;
                    }
                }
                if rec.wants(n) {
                    record(&mut rec, t, &x, applied, command);
                }
            }
            if n == steps {
                break;
            }
            let t1 = t + h;
            let d1 = disturbance.left_value(t1);
            prop.step_into(&y, &[applied + d0], &[d1 - d0], &mut next);
            std::mem::swap(&mut y, &mut next);
            d0 = disturbance.value(t1);
            let n1 = n + 1;
            if n1.is_multiple_of(OBSERVE_EVERY) {
                if !y.iter().all(|v| v.is_finite()) {
                    return Err(non_finite(t1, n1));
                }
                obs.observe_step(n1);
            }
        }
        if !y.iter().all(|v| v.is_finite()) {
            return Err(non_finite(steps as f64 * h, steps));
        }
    }
    Ok((rec.traj, trace))
}
