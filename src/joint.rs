//! The joint element between the hub and the base (MODEL.md sections 1 and 2): a spring `c` in
//! parallel with a fractional-order damper `d D^alpha`, `0 < alpha <= 1` (`alpha = 1` is an
//! ordinary viscous damper). Its one law, in the time and in the Laplace domain:
//! ```text
//! T_j = tau(t) - c theta - d D^alpha theta          (joint torque on the link, MODEL.md section 1)
//! Z(s) = c + d s^alpha                              (joint impedance, principal branch of s^alpha)
//! ```
//! Every model and stepper computes the joint torque and the impedance through
//! [`FractionalJoint::torque`] and [`FractionalJoint::impedance`].

use num_complex::Complex64;

/// Which fractional derivative `D^alpha` means (MODEL.md section 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Derivative {
    /// Caputo (the default): `D^alpha` of `theta - theta(0)` in Riemann-Liouville terms.
    Caputo,
    /// Riemann-Liouville, acting on `theta` itself.
    RiemannLiouville,
}

/// The joint element: spring `c` in parallel with a fractional damper `d D^alpha`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FractionalJoint {
    /// `c`, N m/rad.
    pub stiffness: f64,
    /// `d`, N m s^alpha/rad.
    pub damping: f64,
    /// `alpha`, `0 < alpha <= 1`.
    pub order: f64,
}

impl FractionalJoint {
    /// A viscous joint (`alpha = 1`): spring `c`, damper `d`.
    pub fn viscous(stiffness: f64, damping: f64) -> Self {
        FractionalJoint {
            stiffness,
            damping,
            order: 1.0,
        }
    }

    /// The joint torque `T_j = tau - c theta - d D^alpha theta` (MODEL.md section 1) from the
    /// motor torque `tau`, the hub angle `theta` and its derivative `d_alpha_theta = D^alpha theta`
    /// (`theta'` for `alpha = 1`).
    pub fn torque(&self, tau: f64, theta: f64, d_alpha_theta: f64) -> f64 {
        tau - self.stiffness * theta - self.damping * d_alpha_theta
    }

    /// The motor torque that gives the joint torque `t_j`: the law of [`Self::torque`] solved for
    /// `tau = T_j + c theta + d D^alpha theta`.
    pub fn motor_torque(&self, t_j: f64, theta: f64, d_alpha_theta: f64) -> f64 {
        t_j + self.stiffness * theta + self.damping * d_alpha_theta
    }

    /// The joint impedance `Z(s) = c + d s^alpha` (MODEL.md section 2; principal branch of
    /// `s^alpha`): the Laplace transform of `c theta + d D^alpha theta` over `theta`.
    pub fn impedance(&self, s: Complex64) -> Complex64 {
        self.stiffness + self.damping * s.powf(self.order)
    }

    /// Whether the damper is viscous (`alpha = 1`).
    pub fn is_viscous(&self) -> bool {
        self.order == 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impedance_at_order_one_is_spring_plus_viscous_damper() {
        let j = FractionalJoint::viscous(2.0, 0.5);
        let s = Complex64::new(0.3, 4.0);
        assert!((j.impedance(s) - (2.0 + 0.5 * s)).norm() < 1e-15);
        let t = j.torque(1.0, 0.2, 0.4);
        assert_eq!(t, 1.0 - 0.4 - 0.2);
        assert!((j.motor_torque(t, 0.2, 0.4) - 1.0).abs() < 1e-15);
    }
}
