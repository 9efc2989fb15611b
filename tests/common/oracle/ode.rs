//! The exact step response for `alpha = 1` (viscous joint) by the matrix exponential, an
//! oracle independent of the poles and residues (MODEL.md section 4: "for alpha = 1 the model
//! is an ODE: the matrix exponential is exact").
//!
//! With `alpha = 1`, `D^1 theta = theta'` and the modal equations of MODEL.md section 2 read, for
//! the state `x = [q, q']` (`N` modes each),
//! ```text
//! q'' = -Omega^2 q - 2 Xi Omega q' + (b / J) (tau - c b^T q - d b^T q'),
//! x' = A x + B tau,   A = [[0, I], [-Omega^2 - c b b^T / J, -2 Xi Omega - d b b^T / J]],  B = [0; b/J].
//! ```
//! For a unit step from rest, `x(t) = ∫_0^t e^{A u} du B`, the last column of `e^{M t}` with the
//! augmented matrix `M = [[A, B], [0, 0]]` (Van Loan's block trick; no inverse of `A`, so it also
//! holds for `c = 0`). To keep the exponential well conditioned the displacement of flexible mode
//! `i` is scaled by `omega_i` (state `omega_i q_i`), which makes each modal block
//! `[[0, omega], [-omega, -2 xi omega]]` of norm `~omega` instead of `omega^2`.
//! Outputs: `theta = b^T q`, `w(L) = Phi(L)^T q`, `T_j = 1 - c theta - d theta'`.

use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::poles::Plant;
use nalgebra::DMatrix;

use super::{ExactSample, OracleError};

/// Exact step response (unit motor torque step at `t = 0`, from rest) of a model with
/// `alpha = 1` via the matrix exponential. Samples at `t < 0` are at rest (zero torque), at
/// `t >= 0` they are the right limits (joint torque 1 at `t = 0`).
pub fn ode_step_response(
    model: &EbFractionalModel,
    times: &[f64],
) -> Result<Vec<ExactSample>, OracleError> {
    let plant = Plant::new(model)?;
    if plant.alpha != 1.0 {
        return Err(OracleError::NotViscous(plant.alpha));
    }
    let n = model.mode_count();
    let jm = model.modal_mass;
    let (c, d) = (model.joint.stiffness, model.joint.damping);
    let b = &model.root_slope;
    // scale of the displacement coordinate of each mode: y_i = sigma_i q_i
    let sigma: Vec<f64> = model
        .omega
        .iter()
        .map(|&w| if w > 0.0 { w } else { 1.0 })
        .collect();
    let mut m = DMatrix::<f64>::zeros(2 * n + 1, 2 * n + 1);
    for i in 0..n {
        // y_i' = sigma_i q_i'
        m[(i, n + i)] = sigma[i];
        // q_i'' = -omega_i^2 q_i - 2 xi omega q_i' - (b_i/J)(c sum_j b_j q_j + d sum_j b_j q_j') + b_i/J tau
        m[(n + i, i)] -= model.omega[i] * model.omega[i] / sigma[i];
        m[(n + i, n + i)] -= 2.0 * model.damping_ratio[i] * model.omega[i];
        for j in 0..n {
            m[(n + i, j)] -= b[i] * b[j] * c / jm / sigma[j];
            m[(n + i, n + j)] -= b[i] * b[j] * d / jm;
        }
        m[(n + i, 2 * n)] = b[i] / jm;
    }
    let mut out = Vec::with_capacity(times.len());
    for &t in times {
        if !t.is_finite() {
            return Err(OracleError::InvalidTime(t));
        }
        if t < 0.0 {
            out.push(ExactSample {
                time: t,
                hub_angle: 0.0,
                tip_position: 0.0,
                joint_torque: 0.0,
            });
            continue;
        }
        let e = (&m * t).exp();
        let (mut theta, mut tip, mut rate) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let q = e[(i, 2 * n)] / sigma[i];
            theta += b[i] * q;
            tip += model.tip_displacement[i] * q;
            rate += b[i] * e[(n + i, 2 * n)];
        }
        out.push(ExactSample {
            time: t,
            hub_angle: theta,
            tip_position: tip,
            joint_torque: 1.0 - c * theta - d * rate,
        });
    }
    Ok(out)
}
