//! Model `eb-fractional` (MODEL.md section 2, seed 000): Euler-Bernoulli link pinned to the hub,
//! free-joint modes (rigid mode first), and a fractional Kelvin-Voigt joint element.
//!
//! Modal equations (seed eq. 13 with the joint feedback of eq. 15-16), `i = 0..n`:
//! ```text
//! q_i'' + 2 xi_i omega_i q_i' + omega_i^2 q_i = b_i / J * T_j(t),   b_i = Phi_i'(0)
//! T_j = tau(t) - c theta - d D^alpha theta,                         theta = sum_i b_i q_i
//! ```

use num_complex::Complex64;

use super::commensurate::commensurate_form;

// Old homes of the shared pieces, kept for the callers outside the model layer.
pub use super::commensurate::CommensurateStateSpace;
pub use super::pole::Pole;
pub use crate::fractional::commensurate_order;
pub use crate::joint::{Derivative, FractionalJoint};

/// The assembled modal system of model `eb-fractional`. Index 0 is the rigid mode
/// (`omega_0 = 0`, `b_0 = Phi_0'(0) = 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct EbFractionalModel {
    /// `omega_i`, rad/s.
    pub omega: Vec<f64>,
    /// `xi_i` (0 for the rigid mode).
    pub damping_ratio: Vec<f64>,
    /// `b_i = Phi_i'(0)`, the root slope of each mode.
    pub root_slope: Vec<f64>,
    /// `Phi_i(L)`, the tip displacement of each mode, m.
    pub tip_displacement: Vec<f64>,
    /// Modal mass `J`, kg m^2.
    pub modal_mass: f64,
    /// `L`, m.
    pub length: f64,
    /// The joint element.
    pub joint: FractionalJoint,
    /// Which derivative.
    pub derivative: Derivative,
}

impl EbFractionalModel {
    /// Number of modal coordinates, rigid mode included.
    pub fn mode_count(&self) -> usize {
        self.omega.len()
    }

    /// Hub angle `theta = sum_i Phi_i'(0) q_i`.
    pub fn hub_angle(&self, q: &[f64]) -> f64 {
        self.root_slope.iter().zip(q).map(|(b, q)| b * q).sum()
    }

    /// The modal accelerations of the modal equations (module docs) given the joint torque
    /// `T_j`: `q_i'' = b_i T_j / J - 2 xi_i omega_i q_i' - omega_i^2 q_i`.
    pub fn acceleration(&self, q: &[f64], dq: &[f64], joint_torque: f64) -> Vec<f64> {
        (0..self.mode_count())
            .map(|i| {
                let w = self.omega[i];
                self.root_slope[i] * joint_torque / self.modal_mass
                    - 2.0 * self.damping_ratio[i] * w * dq[i]
                    - w * w * q[i]
            })
            .collect()
    }

    /// The modal equations as an ODE `dx/dt = A x + B tau` on `x = [q, q']` where they are one
    /// (a viscous joint, `alpha = 1`, or no damper): `A = [[0, I], [-W2 - c b b^T / J,
    /// -2 Xi W - d b b^T / J]]`, `B = [0; b / J]` (the modal equations of the module docs with
    /// `D^1 theta = theta'`). `None` for a fractional damper.
    pub fn ode_state_space(&self) -> Option<(nalgebra::DMatrix<f64>, nalgebra::DVector<f64>)> {
        let viscous = self.joint.order == 1.0 || self.joint.damping == 0.0;
        if !viscous {
            return None;
        }
        let n = self.mode_count();
        let jm = self.modal_mass;
        let b = &self.root_slope;
        let (c, d) = (self.joint.stiffness, self.joint.damping);
        let mut a = nalgebra::DMatrix::zeros(2 * n, 2 * n);
        let mut bb = nalgebra::DVector::zeros(2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            a[(n + i, i)] -= self.omega[i] * self.omega[i];
            a[(n + i, n + i)] -= 2.0 * self.damping_ratio[i] * self.omega[i];
            for j in 0..n {
                a[(n + i, j)] -= c * b[i] * b[j] / jm;
                a[(n + i, n + j)] -= d * b[i] * b[j] / jm;
            }
            bb[n + i] = b[i] / jm;
        }
        Some((a, bb))
    }

    /// Tip position `w(L) = sum_i Phi_i(L) q_i`, m.
    pub fn tip_position(&self, q: &[f64]) -> f64 {
        self.tip_displacement
            .iter()
            .zip(q)
            .map(|(p, q)| p * q)
            .sum()
    }

    /// Open-loop transfer functions from the joint torque `T_j` to the hub angle and to the tip
    /// position: `G_theta(s) = sum_i b_i^2 / (J (s^2 + 2 xi_i omega_i s + omega_i^2))`,
    /// `G_tip(s) = sum_i Phi_i(L) b_i / (J (...))`.
    pub fn open_loop(&self, s: Complex64) -> (Complex64, Complex64) {
        let mut g_theta = Complex64::new(0.0, 0.0);
        let mut g_tip = Complex64::new(0.0, 0.0);
        for i in 0..self.mode_count() {
            let w = self.omega[i];
            let den = (s * s + 2.0 * self.damping_ratio[i] * w * s + w * w) * self.modal_mass;
            g_theta += self.root_slope[i] * self.root_slope[i] / den;
            g_tip += self.tip_displacement[i] * self.root_slope[i] / den;
        }
        (g_theta, g_tip)
    }

    /// Closed-loop transfer functions from the motor torque `tau` to `(theta, w(L))`:
    /// `Y(s) = G(s) / (1 + Z(s) G_theta(s))`, `Z(s) = c + d s^alpha` the joint impedance
    /// ([`FractionalJoint::impedance`], principal branch of `s^alpha`).
    pub fn closed_loop(&self, s: Complex64) -> (Complex64, Complex64) {
        let (g_theta, g_tip) = self.open_loop(s);
        let k = 1.0 + self.joint.impedance(s) * g_theta;
        (g_theta / k, g_tip / k)
    }

    /// If `alpha = k/m` with `m <= max_denominator`, the pair `(k, m)` in lowest terms.
    pub fn commensurate_order(&self, max_denominator: u32) -> Option<(u32, u32)> {
        commensurate_order(self.joint.order, max_denominator)
    }

    /// The commensurate state space of seed 000 eq. 17-23 (errata of MODEL.md section 5
    /// corrected), generalised from `alpha = 1/2` to `alpha = k/m`.
    ///
    /// Per mode the state is `[q_i, D^{1/m} q_i, ..., D^{(2m-1)/m} q_i]` (for `m = 2`:
    /// `[q_i, D^{1/2} q_i, q_i', D^{3/2} q_i]`), so `D^{1/m}` of the last slot is `q_i''`.
    /// `D^{1/m} x = A_r x + b tau`, `A_r = A - b r^T`, `w(L) = c^T x`, where
    /// `r^T x = c theta + d D^alpha theta` has `c b_j` in slot 0 and `d b_j` in slot `k` of mode
    /// `j`, `b` has `b_i / J` in the last slot of mode `i`, and the last row of mode `i` reads,
    /// in the block of mode `j`, `-omega_i^2 delta_ij - b_i b_j c / J` in slot 0,
    /// `-b_i b_j d / J` in slot `k`, `-2 xi_i omega_i delta_ij` in slot `m` (the slot of `q'`).
    pub fn commensurate_state_space(&self, max_denominator: u32) -> Option<CommensurateStateSpace> {
        let order = self.commensurate_order(max_denominator)?;
        let xi = &self.damping_ratio;
        let omega = &self.omega;
        Some(commensurate_form(
            order,
            &self.omega,
            |i, j| if i == j { 2.0 * xi[i] * omega[i] } else { 0.0 },
            &self.root_slope,
            &self.tip_displacement,
            self.modal_mass,
            &self.joint,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_mode_model(order: f64) -> EbFractionalModel {
        EbFractionalModel {
            omega: vec![0.0, 30.0],
            damping_ratio: vec![0.0, 0.01],
            root_slope: vec![1.0, 2.5],
            tip_displacement: vec![0.96, -0.4],
            modal_mass: 0.3,
            length: 0.96,
            joint: FractionalJoint {
                stiffness: 2.0,
                damping: 0.5,
                order,
            },
            derivative: Derivative::Caputo,
        }
    }

    #[test]
    fn state_space_matches_seed_eq_22_with_errata() {
        let m = two_mode_model(0.5);
        let ss = m.commensurate_state_space(8).unwrap();
        assert_eq!(ss.a_r.nrows(), 8);
        let (c, d, j) = (2.0, 0.5, 0.3);
        let b = [1.0, 2.5];
        // Row 3 (mode 0's D^{3/2} row) and row 7 (mode 1's), written out by hand.
        let row3 = [
            -b[0] * b[0] * c / j,
            -b[0] * b[0] * d / j,
            0.0,
            0.0,
            -b[0] * b[1] * c / j,
            -b[0] * b[1] * d / j,
            0.0,
            0.0,
        ];
        let row7 = [
            -b[1] * b[0] * c / j,
            -b[1] * b[0] * d / j,
            0.0,
            0.0,
            -900.0 - b[1] * b[1] * c / j,
            -b[1] * b[1] * d / j,
            -2.0 * 0.01 * 30.0,
            0.0,
        ];
        for col in 0..8 {
            assert!(
                (ss.a_r[(3, col)] - row3[col]).abs() < 1e-14,
                "row 3 col {col}"
            );
            assert!(
                (ss.a_r[(7, col)] - row7[col]).abs() < 1e-12,
                "row 7 col {col}"
            );
        }
        for blk in 0..2 {
            for s in 0..3 {
                assert_eq!(ss.a_r[(4 * blk + s, 4 * blk + s + 1)], 1.0);
            }
        }
        assert_eq!(ss.b[3], 1.0 / j);
        assert_eq!(ss.b[7], 2.5 / j);
        assert_eq!(ss.state_names[..4], ["q0", "D^1/2 q0", "dq0", "D^3/2 q0"]);
    }

    #[test]
    fn poles_zero_the_characteristic_function() {
        for order in [0.5, 1.0 / 3.0, 0.75, 1.0] {
            let m = two_mode_model(order);
            let ss = m.commensurate_state_space(8).unwrap();
            let poles = ss.poles().unwrap();
            assert!(!poles.is_empty());
            for p in poles {
                let (g, _) = m.open_loop(p.s);
                let f = 1.0 + m.joint.impedance(p.s) * g;
                // relative to the size of the terms
                let scale = 1.0 + (m.joint.impedance(p.s) * g).norm();
                assert!(
                    f.norm() < 1e-8 * scale,
                    "order {order} pole {} residual {}",
                    p.s,
                    f.norm()
                );
            }
        }
    }
}
