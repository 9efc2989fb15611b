//! eb-fractional arms written out as modal data, so that the tests of the steppers and of the
//! oracle do not depend on the mode solver (MODEL.md section 2).

use flexlink::model::eb_fractional::{Derivative, EbFractionalModel, FractionalJoint};

/// The joint law's constants `c`, `d`, `alpha` of `T_j = tau - c theta - d D^alpha theta`.
pub fn joint(c: f64, d: f64, order: f64) -> FractionalJoint {
    FractionalJoint {
        stiffness: c,
        damping: d,
        order,
    }
}

/// An arm of length 0.96 m (the seed's) with the Caputo derivative, from its modal data: one
/// entry per mode of `omega`, `xi`, `Phi_i'(0)`, `Phi_i(L)`, and the modal mass `J`.
pub fn eb_arm(
    omega: &[f64],
    damping_ratio: &[f64],
    root_slope: &[f64],
    tip_displacement: &[f64],
    modal_mass: f64,
    joint: FractionalJoint,
) -> EbFractionalModel {
    EbFractionalModel {
        omega: omega.to_vec(),
        damping_ratio: damping_ratio.to_vec(),
        root_slope: root_slope.to_vec(),
        tip_displacement: tip_displacement.to_vec(),
        modal_mass,
        length: 0.96,
        joint,
        derivative: Derivative::Caputo,
    }
}

/// The seed arm's modal data (rigid + 3 modes of the 0.96 m aluminium strip with a 0.2 kg tip:
/// omega = 26.9, 102.4, 228.2 rad/s), with the given modal damping ratios and joint: b_i,
/// Phi_i(L) and J are of the same orders as the solver's.
pub fn seed_arm(damping_ratio: [f64; 4], joint: FractionalJoint) -> EbFractionalModel {
    eb_arm(
        &[0.0, 26.9, 102.4, 228.2],
        &damping_ratio,
        &[1.0, 2.93, 6.98, 9.84],
        &[0.96, -0.38, 0.36, -0.33],
        0.2329,
        joint,
    )
}
