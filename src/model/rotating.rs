//! The rotating-frame modal model of `timoshenko-kv` (MODEL.md section 3, seed 001 eq. 81-89
//! generalised to `n` modes): the nonlinear pinned hub, the clamped hub with a prescribed hub
//! angle, and the constant-rate modes of `modes --spin`.
//!
//! # Kinematics and energies (derivation)
//!
//! A frame turns with angle `eta(t)` about the hub axis. In it the point `x` of the link is at
//! `(x + u, w)` with `w = sum_i Phi_i(x) delta_i`, `psi = sum_i Psi_i delta_i` and the
//! foreshortening `u(x) = -1/2 ∫_0^x w'^2` of an inextensible link. Its inertial speed squared is
//! `(u_t - eta' w)^2 + (w_t + eta' (x + u))^2`; to second order in the deflection it is
//! `eta'^2 (x^2 + w^2 + 2 x u) + 2 eta' x w_t + w_t^2`. With
//! `∫ rho A x u dx = -1/2 ∫ P(s) w'(s)^2 ds` (exchange the order of integration,
//! `P(s) = ∫_s^L rho A x dx + M_p L` with the tip mass's `2 L u(L)`) and the hub, rotary and tip
//! inertias turning with `eta' + psi_t`:
//! ```text
//! T = 1/2 (J + delta^T M_e delta) eta'^2 + eta' <rigid, delta'> + 1/2 J |delta'|^2
//! M_e = M_w - K_g,  (M_w)_ij = ∫ rho A Phi_i Phi_j + M_p Phi_i(L) Phi_j(L),
//! (K_g)_ij = ∫ P Phi_i' Phi_j',  <rigid, delta'> = sum_i r_i delta_i' + J_h sum_i Psi_i(0) delta_i'
//! ```
//! **Pinned hub** (free-joint modes, rigid mode `(x, 1)` first): the flexible modes are orthogonal
//! to the rigid mode, so the cross term vanishes. `V = 1/2 J delta^T W2 delta + 1/2 c theta^2`,
//! hub angle `theta = eta + Psi(0)^T delta`. The joint spring is counted once, in `V`; the
//! generalised forces of `tau - d theta'` on `theta` (`d theta / d eta = 1`,
//! `d theta / d delta = Psi(0)`) together with `-dV/dq` of the spring make up
//! `T_j = tau - c theta - d theta'` on both equations. Rayleigh dissipation
//! `F = 1/2 q'^T H q'` over `q = (eta, delta)`, the rigid mode included: Kelvin-Voigt damping has
//! no rigid part (`Psi_0' = 0`), air damping acts on the inertial velocity `x eta' + w_t`, so
//! `H_00 = c_a L^3/3`, `H_0i = c_a ∫ x Phi_i` (a generalisation of MODEL.md's flexible-only `H`,
//! needed for the small-motion limit to be the linear model with its full `H`). Lagrange:
//! ```text
//! (J + delta^T M_e delta) eta'' + 2 eta' delta^T M_e delta' + H_00 eta' + H_0^T delta' = T_j
//! J delta'' + H delta' + H_0 eta' + (J W2 - eta'^2 M_e) delta                       = Psi(0) T_j
//! ```
//! (MODEL.md section 3 with `c_a = 0`). Undamped and unforced, `T + V` is conserved; with a free
//! joint (`c = d = 0`, `tau = 0`) and no air damping so is the angular momentum
//! `p = dT/d eta' = (J + delta^T M_e delta) eta'` (there is no cross term). The integrator
//! ([`crate::integrate::nonlinear`]) carries `p` as a state.
//!
//! **Clamped hub, prescribed `theta(t)`** (`eta = theta`, clamped-free modes with the tip, scaled to
//! `J`): `<rigid, delta'> = r^T delta'` with the coupling `r` of
//! [`crate::modes::integrals::ModalIntegrals::coupling_vector`] (`Psi_i(0) = 0`). Lagrange for
//! `delta`:
//! ```text
//! J delta'' + H delta' + H_0 theta' + (J W2 - theta'^2 M_e) delta = -theta'' r
//! ```
//! (MODEL.md section 3; `H_0 theta'` is the air drag of the rigid rotation, zero when `c_a = 0`),
//! and the torque the hub needs, `d/dt dT/d theta' - dT/d theta + dF/d theta'`, plus what the
//! joint element takes, is the motor torque
//! ```text
//! tau = (J + delta^T M_e delta) theta'' + 2 theta' delta^T M_e delta' + r^T delta''
//!       + H_00 theta' + H_0^T delta' + c theta + d theta'
//! ```
//! The integrator uses the momentum `J z = dT/d delta' = J delta' + theta' r` and
//! `s = delta + theta r / J` as states (`s' = z`), so that `theta''` is never needed and a jump
//! of `theta` or `theta'` (a `step` or `table` input) moves `delta` or `delta'` by the exact
//! impulse response of the truncated model (`Δdelta = -Δtheta r / J`: the link keeps its inertial
//! position while the root jumps).
//!
//! **Constant rate** `theta' = Omega` ([`spinning_eigenvalues`]): `delta = 0` is an equilibrium;
//! small motions about it obey `J delta'' + (J W2 - Omega^2 M_e) delta = 0`, so the squared
//! frequencies in the rotating frame are the eigenvalues of `(J W2 - Omega^2 M_e, J)`.
//!
//! `simulation.geometric_stiffening = false` drops `K_g` (`M_e = M_w`, the paper's model).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::beam::RootBoundary;
use crate::joint::{Derivative, FractionalJoint};
use crate::modes::integrals::ModalIntegrals;
use crate::modes::ModeSet;

/// Why a rotating model cannot be built.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum RotatingError {
    /// A fractional joint damper on a clamped hub (the prescribed hub angle's motor torque
    /// would need the damper's history; the pinned hub has it).
    #[error(
        "joint.order = {order}: a clamped hub (prescribed hub angle) supports only a viscous \
         joint damper (joint.order = 1) or joint.damping = 0; use hub.boundary = \"pinned\" \
         (linear or nonlinear dynamics) for a fractional joint"
    )]
    FractionalJoint {
        /// `alpha`.
        order: f64,
    },
    /// The mode set does not fit the hub boundary or has no flexible mode.
    #[error(transparent)]
    Modes(#[from] ModeSetMismatch),
    /// A parameter out of range.
    #[error("invalid {key}: {reason}")]
    Invalid {
        /// The scenario key.
        key: &'static str,
        /// Why.
        reason: String,
    },
}

/// How a mode set does not fit the rotating model.
#[derive(Clone, Copy, Debug, thiserror::Error, PartialEq, Eq)]
pub enum ModeSetMismatch {
    /// A pinned hub without the free-joint modes.
    #[error(
        "the rotating model of a pinned hub needs the free-joint modes (joint_stiffness = 0, \
         rigid mode first)"
    )]
    PinnedNeedsFreeJointModes,
    /// No flexible mode.
    #[error("the rotating model needs at least one flexible mode")]
    NoFlexibleMode,
    /// `modes --spin` on a pinned hub.
    #[error("modes --spin needs the clamped-free modes (hub.boundary = \"clamped\")")]
    SpinNeedsClampedModes,
}

/// The physical parameters of the rotating model besides the modes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotatingParameters {
    /// Kelvin-Voigt coefficient `K_D`, Pa s.
    pub kelvin_voigt: f64,
    /// Air damping `c_a`, N s/m^2.
    pub air_damping: f64,
    /// Joint spring `c`, N m/rad.
    pub joint_stiffness: f64,
    /// Joint damper `d`, N m s/rad.
    pub joint_damping: f64,
    /// Joint order `alpha` (`0 < alpha <= 1`; a clamped hub needs 1 where `d != 0`).
    pub joint_order: f64,
    /// Caputo or Riemann-Liouville `D^alpha` of the joint damper (`alpha < 1`).
    pub derivative: Derivative,
    /// Keep `K_g` (`simulation.geometric_stiffening`).
    pub geometric_stiffening: bool,
    /// Keep the rotating-frame terms (`delta^T M_e delta`, `eta'^2 M_e`, Coriolis); `false`
    /// gives the linear equations (`simulation.dynamics = "linear"`, useful for a clamped hub).
    pub nonlinear: bool,
}

/// The assembled rotating-frame model over the `n` flexible modes (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct RotatingModel {
    /// Pinned (torque-driven, frame angle free) or clamped (hub angle prescribed).
    pub root: RootBoundary,
    /// Modal mass `J`, kg m^2.
    pub modal_mass: f64,
    /// Link length `L`, m.
    pub length: f64,
    /// `omega_i^2` of the flexible modes, 1/s^2.
    pub omega_squared: DVector<f64>,
    /// `Psi_i(0)` (zero for a clamped hub).
    pub root_rotation: DVector<f64>,
    /// `Phi_i(L)`, m per unit coordinate.
    pub tip_displacement: DVector<f64>,
    /// `M_e = M_w - K_g` (`M_w` without stiffening; zero for linear dynamics), kg m^2.
    pub effective_centrifugal: DMatrix<f64>,
    /// `H` over the flexible modes: `K_D I ∫ Psi_i' Psi_j' + c_a ∫ Phi_i Phi_j`, N m s.
    pub damping: DMatrix<f64>,
    /// `H_00 = c_a L^3 / 3`, the air drag of the rigid rotation, N m s.
    pub rigid_damping: f64,
    /// `H_0i = c_a ∫ x Phi_i`, N m s.
    pub rigid_coupling_damping: DVector<f64>,
    /// `r_i = ∫ rho A x Phi_i + ∫ rho I Psi_i + M_p L Phi_i(L) + J_p Psi_i(L)` (zero for the
    /// flexible modes of a pinned link), kg m^2.
    pub coupling: DVector<f64>,
    /// Joint spring `c`, N m/rad.
    pub joint_stiffness: f64,
    /// Joint damper `d`, N m s^alpha/rad.
    pub joint_damping: f64,
    /// Joint order `alpha` (1: viscous).
    pub joint_order: f64,
    /// The meaning of `D^alpha` for `alpha < 1`.
    pub derivative: Derivative,
    /// Whether `K_g` is kept.
    pub geometric_stiffening: bool,
    /// Whether the rotating-frame terms are kept.
    pub nonlinear: bool,
}

/// `M_e` of the flexible modes of `set` (the last `n` modes), with or without `K_g`.
fn centrifugal(ints: &ModalIntegrals<'_>, first: usize, stiffening: bool) -> DMatrix<f64> {
    let full = if stiffening {
        ints.effective_centrifugal_matrix()
    } else {
        ints.centrifugal_matrix()
    };
    let n = full.nrows() - first;
    full.view((first, first), (n, n)).into_owned()
}

/// Index of the first flexible mode and a check that the set fits the boundary.
fn first_flexible(set: &ModeSet) -> Result<usize, RotatingError> {
    let first = match set.link.root {
        RootBoundary::Pinned => {
            if !set.has_rigid_mode() {
                return Err(ModeSetMismatch::PinnedNeedsFreeJointModes.into());
            }
            1
        }
        RootBoundary::Clamped => 0,
    };
    if set.modes.len() <= first {
        return Err(ModeSetMismatch::NoFlexibleMode.into());
    }
    Ok(first)
}

impl RotatingModel {
    /// Assemble the model from a mode set (free-joint modes for a pinned root, clamped-free
    /// modes for a clamped root) and the parameters. Refuses a fractional joint damper on a
    /// clamped hub.
    pub fn new(set: &ModeSet, p: &RotatingParameters) -> Result<Self, RotatingError> {
        if p.joint_damping != 0.0 && p.joint_order != 1.0 && set.link.root == RootBoundary::Clamped
        {
            return Err(RotatingError::FractionalJoint {
                order: p.joint_order,
            });
        }
        for (key, v) in [
            ("beam.kelvin_voigt", p.kelvin_voigt),
            ("beam.air_damping", p.air_damping),
            ("joint.stiffness", p.joint_stiffness),
            ("joint.damping", p.joint_damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RotatingError::Invalid {
                    key,
                    reason: format!("{v} must be finite and >= 0"),
                });
            }
        }
        if !(p.joint_order > 0.0 && p.joint_order <= 1.0) {
            return Err(RotatingError::Invalid {
                key: "joint.order",
                reason: format!("{} must be in (0, 1]", p.joint_order),
            });
        }
        let first = first_flexible(set)?;
        let link = &set.link;
        let ints = ModalIntegrals::new(set);
        let n = set.modes.len() - first;
        let flex = &set.modes[first..];
        let sub = |m: DMatrix<f64>| m.view((first, first), (n, n)).into_owned();
        let damping = sub(ints.curvature_matrix()) * (p.kelvin_voigt * link.second_moment)
            + sub(ints.displacement_matrix()) * p.air_damping;
        let mu = link.mass_per_length();
        let moment = ints.first_moment();
        let coupling = ints.coupling_vector();
        let effective_centrifugal = if p.nonlinear {
            centrifugal(&ints, first, p.geometric_stiffening)
        } else {
            DMatrix::zeros(n, n)
        };
        Ok(RotatingModel {
            root: link.root,
            modal_mass: set.modal_mass,
            length: link.length,
            omega_squared: DVector::from_iterator(n, flex.iter().map(|m| m.omega * m.omega)),
            root_rotation: DVector::from_iterator(n, flex.iter().map(|m| m.root_rotation())),
            tip_displacement: DVector::from_iterator(
                n,
                flex.iter().map(|m| m.shape.eval(link.length).phi),
            ),
            effective_centrifugal,
            damping,
            rigid_damping: p.air_damping * link.length.powi(3) / 3.0,
            rigid_coupling_damping: DVector::from_iterator(
                n,
                moment.iter().skip(first).map(|m| p.air_damping * m / mu),
            ),
            coupling: match link.root {
                RootBoundary::Pinned => DVector::zeros(n),
                RootBoundary::Clamped => coupling.rows(first, n).into_owned(),
            },
            joint_stiffness: p.joint_stiffness,
            joint_damping: p.joint_damping,
            joint_order: if p.joint_damping == 0.0 {
                1.0
            } else {
                p.joint_order
            },
            derivative: p.derivative,
            geometric_stiffening: p.geometric_stiffening,
            nonlinear: p.nonlinear,
        })
    }

    /// Number of flexible coordinates `n`.
    pub fn mode_count(&self) -> usize {
        self.omega_squared.len()
    }

    /// The joint element, whose law `T_j = tau - c theta - d D^alpha theta`
    /// ([`FractionalJoint::torque`]) acts on the hub angle (`alpha = 1` without a damper).
    pub fn joint(&self) -> FractionalJoint {
        FractionalJoint {
            stiffness: self.joint_stiffness,
            damping: self.joint_damping,
            order: self.joint_order,
        }
    }

    /// The configuration-dependent inertia about the hub axis, `J + delta^T M_e delta`, kg m^2.
    pub fn frame_inertia(&self, delta: &DVector<f64>) -> f64 {
        self.modal_mass + delta.dot(&(&self.effective_centrifugal * delta))
    }

    /// Hub angle `theta = eta + Psi(0)^T delta`, rad (`eta` for a clamped hub).
    pub fn hub_angle(&self, eta: f64, delta: &DVector<f64>) -> f64 {
        eta + self.root_rotation.dot(delta)
    }

    /// Tip deflection in the rotating frame, `sum_i Phi_i(L) delta_i`, m.
    pub fn frame_tip_deflection(&self, delta: &DVector<f64>) -> f64 {
        self.tip_displacement.dot(delta)
    }

    /// Total energy `T + V` of the pinned model (module docs), J:
    /// `1/2 (J + delta^T M_e delta) eta'^2 + 1/2 J |delta'|^2 + 1/2 J delta^T W2 delta
    /// + 1/2 c theta^2`; for a clamped hub with `eta = theta` the cross term
    /// `theta' r^T delta'` is added.
    pub fn energy(
        &self,
        eta: f64,
        eta_rate: f64,
        delta: &DVector<f64>,
        rate: &DVector<f64>,
    ) -> f64 {
        let j = self.modal_mass;
        let strain: f64 = delta
            .iter()
            .zip(self.omega_squared.iter())
            .map(|(d, w2)| w2 * d * d)
            .sum();
        let theta = self.hub_angle(eta, delta);
        0.5 * self.frame_inertia(delta) * eta_rate * eta_rate
            + eta_rate * self.coupling.dot(rate)
            + 0.5 * j * rate.norm_squared()
            + 0.5 * j * strain
            + 0.5 * self.joint_stiffness * theta * theta
    }

    /// Angular momentum about the hub axis conjugate to `eta`,
    /// `(J + delta^T M_e delta) eta' + r^T delta'`, kg m^2/s.
    pub fn angular_momentum(
        &self,
        eta_rate: f64,
        delta: &DVector<f64>,
        rate: &DVector<f64>,
    ) -> f64 {
        self.frame_inertia(delta) * eta_rate + self.coupling.dot(rate)
    }
}

/// Squared frequencies `omega^2` (1/s^2, ascending) of the link spinning at the constant rate
/// `omega_spin` (rad/s) about a clamped hub, in the rotating frame: the eigenvalues of
/// `(J W2 - Omega^2 M_e, J)` (module docs) over the clamped-free modes of `set`, with
/// `M_e = M_w - K_g`, or `M_w` when `stiffening` is false. A negative value is a divergent
/// (statically unstable) mode growing like `exp(sqrt(-omega^2) t)`.
///
/// `set` must have a clamped root; the count of modes sets the accuracy: this is a Rayleigh-Ritz
/// projection on the non-rotating modes, so each value converges from above as modes are added.
pub fn spinning_eigenvalues(
    set: &ModeSet,
    omega_spin: f64,
    stiffening: bool,
) -> Result<Vec<f64>, RotatingError> {
    if set.link.root != RootBoundary::Clamped {
        return Err(ModeSetMismatch::SpinNeedsClampedModes.into());
    }
    if !omega_spin.is_finite() {
        return Err(RotatingError::Invalid {
            key: "--spin",
            reason: format!("{omega_spin} rad/s must be finite"),
        });
    }
    first_flexible(set)?;
    let ints = ModalIntegrals::new(set);
    let me = centrifugal(&ints, 0, stiffening);
    let j = set.modal_mass;
    let n = set.modes.len();
    let k = DMatrix::from_fn(n, n, |a, b| {
        let diag = if a == b {
            set.modes[a].omega * set.modes[a].omega
        } else {
            0.0
        };
        diag - omega_spin * omega_spin * me[(a, b)] / j
    });
    let mut values: Vec<f64> = SymmetricEigen::new(k).eigenvalues.iter().copied().collect();
    values.sort_by(f64::total_cmp);
    Ok(values)
}

/// Frequencies (rad/s, ascending) of [`spinning_eigenvalues`]: `sqrt(omega^2)`, and `NaN` for
/// an unstable (negative) eigenvalue.
pub fn spinning_frequencies(
    set: &ModeSet,
    omega_spin: f64,
    stiffening: bool,
) -> Result<Vec<f64>, RotatingError> {
    Ok(spinning_eigenvalues(set, omega_spin, stiffening)?
        .into_iter()
        .map(|w2| if w2 >= 0.0 { w2.sqrt() } else { f64::NAN })
        .collect())
}

/// Largest tip deflection, as a fraction of the link length, for which the rotating-frame
/// model is trusted: it keeps terms to second order in the deflection (the foreshortening
/// `u = -1/2 ∫ w'^2`, the geometric stiffening), so the neglected terms are of relative size
/// `(w/L)^2`, 1 % at this limit (issue 17 item 7).
pub const VALID_DEFLECTION: f64 = 0.1;

/// The validity warning of a rotating-frame run whose largest `|tip deflection|` is
/// `deflection` at `time` on a link of `length`, `None` within [`VALID_DEFLECTION`].
pub fn validity_warning(deflection: f64, time: f64, length: f64) -> Option<String> {
    (deflection.abs() > VALID_DEFLECTION * length).then(|| {
        format!(
            "the tip deflection reaches {:.3} m = {:.0} % of the link length {length} m (at t = {time} s): \
             the rotating-frame model keeps terms to second order in the deflection and is not \
             valid beyond about {:.0} % of the length; reduce the input, or add joint or modal \
             damping",
            deflection.abs(),
            100.0 * deflection.abs() / length,
            100.0 * VALID_DEFLECTION
        )
    })
}

/// The inertial Cartesian tip position `(x, y)` of a link of length `L` whose tip is displaced
/// by `w` normal to a line through the hub at angle `angle`:
/// `x = L cos(angle) - w sin(angle)`, `y = L sin(angle) + w cos(angle)` (the tip at `(L, w)` in
/// the turned frame; MODEL.md section 1). Linear models: `angle` the hub angle `theta`, `w` the
/// tip deflection `w(L) - L theta` (relative to the hub tangent). Rotating model: `angle` the
/// frame angle `eta`, `w = sum_i Phi_i(L) delta_i` the deflection in that frame; the axial
/// foreshortening `u(L) = -1/2 ∫ w'^2` (second order in the deflection) is not included, so
/// `x^2 + y^2 = L^2 + w^2` exactly. Unlike `tip_position_m` (`w(L)`, an arc length `L theta + w`
/// for large angles) these stay within `sqrt(L^2 + w^2)` of the hub.
pub fn tip_xy(length: f64, angle: f64, w: f64) -> (f64, f64) {
    let (sin, cos) = angle.sin_cos();
    (length * cos - w * sin, length * sin + w * cos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{Link, Theory};
    use crate::modes::solve_exact;

    fn unit_link(root: RootBoundary) -> Link {
        Link {
            length: 1.0,
            density: 1.0,
            youngs_modulus: 1.0,
            area: 1.0,
            second_moment: 1.0,
            shear_modulus: f64::INFINITY,
            shear_coefficient: 5.0 / 6.0,
            theory: Theory::EulerBernoulli,
            hub_inertia: 0.0,
            tip_mass: 0.0,
            tip_inertia: 0.0,
            root,
        }
    }

    #[test]
    fn without_stiffening_the_cantilever_softens_by_omega_squared() {
        // Clamped-free EB without tip: M_w = J I, so omega^2 = omega_i^2 - Omega^2 exactly.
        let set = solve_exact(&unit_link(RootBoundary::Clamped), 3, 0.0).unwrap();
        let w2 = spinning_eigenvalues(&set, 1.0, false).unwrap();
        for (i, v) in w2.iter().enumerate() {
            let exact = set.modes[i].omega.powi(2) - 1.0;
            assert!(
                (v - exact).abs() < 1e-10 * exact.abs().max(1.0),
                "{v} {exact}"
            );
        }
    }

    #[test]
    fn fractional_joint_refused_on_a_clamped_hub_only() {
        let p = RotatingParameters {
            kelvin_voigt: 0.0,
            air_damping: 0.0,
            joint_stiffness: 0.0,
            joint_damping: 1.0,
            joint_order: 0.5,
            derivative: Derivative::Caputo,
            geometric_stiffening: true,
            nonlinear: true,
        };
        let clamped = solve_exact(&unit_link(RootBoundary::Clamped), 2, 0.0).unwrap();
        assert_eq!(
            RotatingModel::new(&clamped, &p),
            Err(RotatingError::FractionalJoint { order: 0.5 })
        );
        let set = solve_exact(&unit_link(RootBoundary::Pinned), 2, 0.0).unwrap();
        let model = RotatingModel::new(&set, &p).unwrap();
        assert_eq!(model.joint().order, 0.5);
        let bad = RotatingParameters {
            joint_order: 1.5,
            ..p
        };
        assert!(matches!(
            RotatingModel::new(&set, &bad),
            Err(RotatingError::Invalid {
                key: "joint.order",
                ..
            })
        ));
        let spin = spinning_eigenvalues(&set, 1.0, true);
        assert!(matches!(spin, Err(RotatingError::Modes(_))));
    }
}
