//! Model `timoshenko-kv`, linear dynamics (MODEL.md section 3, seed 001): a link of any of the
//! four theories pinned to the hub, free-joint modes (rigid mode first), Kelvin-Voigt and air
//! damping, and the joint element of model `eb-fractional`.
//!
//! Modal equations (MODEL.md section 3), `q = [q_0..q_n]`, `W2 = diag(omega_i^2)`:
//! ```text
//! J q'' + H q' + J W2 q = Psi(0) T_j(t),      T_j = tau - c theta - d D^alpha theta,
//! H_ij = K_D I ∫ Psi_i' Psi_j' dx + c_a ∫ Phi_i Phi_j dx       (dense: damping couples the modes)
//! theta = sum_i Psi_i(0) q_i,   w(L) = sum_i Phi_i(L) q_i,   elastic tip deflection w(L) - L theta
//! ```
//! With the Kelvin-Voigt moment `M = E I psi' + K_D I psi'_t` the Rayleigh dissipation function is
//! `1/2 ∫ K_D I psi_t'^2 + 1/2 ∫ c_a w_t^2`, whose Hessian in `q'` is `H` (positive semidefinite).
//!
//! **State space** ([`TimoshenkoKvModel::state_space`], the one code path the exact stepper and
//! `flexlink statespace` share): `x = [q, q']`, input the motor torque `tau`,
//! ```text
//! dx/dt = A x + B u,  y = C x + D u,  y = [theta, w(L), w(L) - L theta],
//! A = [[0, I], [-W2 - c b b^T / J, -H / J - d b b^T / J]],  B = [0; b / J],  b = Psi(0),
//! C = [[b^T, 0], [Phi(L)^T, 0], [Phi(L)^T - L b^T, 0]],  D = 0.
//! ```
//! For `alpha = 1` the viscous joint is folded into `A` as written. For `alpha < 1` only the
//! spring is folded in; the damper stays outside as a fractional feedback:
//! `dx/dt = A x + B (tau - d D^alpha theta)` ([`LinearStateSpace::fractional_feedback`]).

// The modal loops run over parallel arrays (omega, b, Phi(L), H): indices read best.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::beam::RootBoundary;
use crate::fractional::commensurate_order;
use crate::joint::{Derivative, FractionalJoint};
use crate::model::commensurate::{commensurate_form, CommensurateStateSpace};
use crate::model::pole::Pole;
use crate::modes::integrals::ModalIntegrals;
use crate::modes::ModeSet;

/// Why a [`TimoshenkoKvModel`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimoshenkoKvError {
    /// The mode set does not fit the linear torque-driven model: it needs the free-joint modes
    /// of a pinned hub.
    #[error(
        "the linear torque-driven timoshenko-kv model needs the free-joint modes of a pinned hub \
         (rigid mode first)"
    )]
    NotFreeJointModes,
    /// A parameter is out of range.
    #[error("invalid {key}: {reason}")]
    Invalid {
        /// The scenario key.
        key: &'static str,
        /// Why.
        reason: String,
    },
}

/// The assembled linear modal system of model `timoshenko-kv` (MODEL.md section 3). Index 0 is
/// the rigid mode (`omega_0 = 0`, `Psi_0(0) = 1`, `Phi_0 = x`).
#[derive(Clone, Debug, PartialEq)]
pub struct TimoshenkoKvModel {
    /// `omega_i`, rad/s.
    pub omega: Vec<f64>,
    /// `b_i = Psi_i(0)`, the root rotation of each mode (the joint torque's input gain).
    pub root_rotation: Vec<f64>,
    /// `Phi_i(L)`, m.
    pub tip_displacement: Vec<f64>,
    /// The damping matrix `H`, N m s (symmetric, positive semidefinite).
    pub damping: DMatrix<f64>,
    /// Modal mass `J`, kg m^2.
    pub modal_mass: f64,
    /// `L`, m.
    pub length: f64,
    /// The joint element.
    pub joint: FractionalJoint,
    /// Which fractional derivative.
    pub derivative: Derivative,
}

/// `dx/dt = A x + B u`, `y = C x + D u` (module docs). `u` is the motor torque `tau`, N m.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearStateSpace {
    /// `A`, `2(n+1) x 2(n+1)`.
    pub a: DMatrix<f64>,
    /// `B`, `2(n+1) x 1`.
    pub b: DVector<f64>,
    /// `C`, `3 x 2(n+1)`: hub angle, tip position, tip deflection.
    pub c: DMatrix<f64>,
    /// `D`, `3 x 1` (zero).
    pub d: DVector<f64>,
    /// Joint order `alpha`.
    pub order: f64,
    /// For `alpha < 1`: the row `f = d [b^T, 0]` of the fractional damper, the plant input being
    /// `tau - D^alpha (f x)`. `None` for `alpha = 1` (folded into `A`).
    pub fractional_feedback: Option<DVector<f64>>,
    /// `q0..qn, dq0..dqn`.
    pub state_names: Vec<String>,
    /// `tau`.
    pub input_names: Vec<String>,
    /// `hub_angle, tip_position, tip_deflection`.
    pub output_names: Vec<String>,
}

impl LinearStateSpace {
    /// Number of states `2(n+1)`.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// The frequency response `Y(s)/U(s)` of the three outputs from these matrices:
    /// `G(s) = C (s I - A)^-1 B + D`; with a fractional damper
    /// `Y = G / (1 + d s^alpha G_theta)`, `G_theta = f (s I - A)^-1 B / d` (principal branch).
    /// One complex LU of `s I - A`.
    pub fn frequency_response(&self, s: Complex64) -> [Complex64; 3] {
        let n = self.states();
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j {
                v + s
            } else {
                v
            }
        });
        let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(self.b[i], 0.0));
        let x = m
            .lu()
            .solve(&rhs)
            .unwrap_or_else(|| DVector::from_element(n, Complex64::new(f64::NAN, f64::NAN)));
        let mut y = [Complex64::new(0.0, 0.0); 3];
        for (k, yk) in y.iter_mut().enumerate() {
            *yk = (0..n).map(|j| x[j] * self.c[(k, j)]).sum::<Complex64>() + self.d[k];
        }
        if let Some(f) = &self.fractional_feedback {
            let g_f: Complex64 = (0..n).map(|j| x[j] * f[j]).sum();
            let k = Complex64::new(1.0, 0.0) + s.powf(self.order) * g_f;
            y.iter_mut().for_each(|v| *v /= k);
        }
        y
    }

    /// Eigenvalues of `A`, computed on the similarity `S A S^-1` with `S` scaling the
    /// displacement of mode `i` by `sigma_i` (`omega_i`, 1 for the rigid mode), which balances
    /// the modal blocks `[[0, 1], [-omega^2, ...]]` to norm `~omega` (eigenvalues unchanged).
    pub fn eigenvalues(&self, sigma: &[f64]) -> Vec<Complex64> {
        scaled(&self.a, sigma)
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect()
    }
}

/// `S A S^-1`, `S = diag(sigma, 1)` (see [`LinearStateSpace::eigenvalues`]).
pub fn scaled(a: &DMatrix<f64>, sigma: &[f64]) -> DMatrix<f64> {
    let m = sigma.len();
    let s = |i: usize| if i < m { sigma[i] } else { 1.0 };
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * s(i) / s(j))
}

impl TimoshenkoKvModel {
    /// The damping matrix of MODEL.md section 3,
    /// `H_ij = K_D I ∫ Psi_i' Psi_j' dx + c_a ∫ Phi_i Phi_j dx`, by the round-off-exact
    /// quadrature of [`ModalIntegrals`].
    pub fn damping_matrix(set: &ModeSet, kelvin_voigt: f64, air_damping: f64) -> DMatrix<f64> {
        let ints = ModalIntegrals::new(set);
        let n = set.modes.len();
        let mut h = DMatrix::zeros(n, n);
        if kelvin_voigt != 0.0 {
            h += ints.curvature_matrix() * (kelvin_voigt * set.link.second_moment);
        }
        if air_damping != 0.0 {
            h += ints.displacement_matrix() * air_damping;
        }
        h
    }

    /// Assemble the model from the free-joint modes of a pinned link (rigid mode first),
    /// `K_D` (Pa s), `c_a` (N s/m^2) and the joint.
    ///
    /// # Errors
    /// [`TimoshenkoKvError::NotFreeJointModes`] for a clamped hub or a set without its rigid mode;
    /// [`TimoshenkoKvError::Invalid`] for negative damping or an order outside `(0, 1]`.
    pub fn new(
        set: &ModeSet,
        kelvin_voigt: f64,
        air_damping: f64,
        joint: FractionalJoint,
        derivative: Derivative,
    ) -> Result<Self, TimoshenkoKvError> {
        if set.link.root != RootBoundary::Pinned || !set.has_rigid_mode() {
            return Err(TimoshenkoKvError::NotFreeJointModes);
        }
        for (key, v) in [
            ("beam.kelvin_voigt", kelvin_voigt),
            ("beam.air_damping", air_damping),
            ("joint.stiffness", joint.stiffness),
            ("joint.damping", joint.damping),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(TimoshenkoKvError::Invalid {
                    key,
                    reason: format!("{v} must be finite and non-negative"),
                });
            }
        }
        if !(joint.order > 0.0 && joint.order <= 1.0) {
            return Err(TimoshenkoKvError::Invalid {
                key: "joint.order",
                reason: format!("{} is not in (0, 1]", joint.order),
            });
        }
        let l = set.link.length;
        Ok(TimoshenkoKvModel {
            omega: set.modes.iter().map(|m| m.omega).collect(),
            root_rotation: set.modes.iter().map(|m| m.root_rotation()).collect(),
            tip_displacement: set.modes.iter().map(|m| m.shape.eval(l).phi).collect(),
            damping: Self::damping_matrix(set, kelvin_voigt, air_damping),
            modal_mass: set.modal_mass,
            length: l,
            joint,
            derivative,
        })
    }

    /// Number of modal coordinates, rigid mode included.
    pub fn mode_count(&self) -> usize {
        self.omega.len()
    }

    /// Hub angle `theta = sum_i Psi_i(0) q_i`.
    pub fn hub_angle(&self, q: &[f64]) -> f64 {
        self.root_rotation.iter().zip(q).map(|(b, q)| b * q).sum()
    }

    /// The modal accelerations of the modal equations (module docs) given the joint torque
    /// `T_j`: `q'' = (Psi(0) T_j - H q') / J - W2 q`.
    pub fn acceleration(&self, q: &[f64], dq: &[f64], joint_torque: f64) -> Vec<f64> {
        let n = self.mode_count();
        let jm = self.modal_mass;
        (0..n)
            .map(|i| {
                let hd: f64 = (0..n).map(|j| self.damping[(i, j)] * dq[j]).sum();
                (self.root_rotation[i] * joint_torque - hd) / jm
                    - self.omega[i] * self.omega[i] * q[i]
            })
            .collect()
    }

    /// Tip position `w(L) = sum_i Phi_i(L) q_i`, m.
    pub fn tip_position(&self, q: &[f64]) -> f64 {
        self.tip_displacement
            .iter()
            .zip(q)
            .map(|(p, q)| p * q)
            .sum()
    }

    /// Balancing scale of each displacement coordinate: `omega_i`, 1 for the rigid mode.
    pub fn balancing_scale(&self) -> Vec<f64> {
        self.omega
            .iter()
            .map(|&w| if w > 0.0 { w } else { 1.0 })
            .collect()
    }

    /// Mechanical energy `E = 1/2 J |q'|^2 + 1/2 J sum omega_i^2 q_i^2 + 1/2 c theta^2`, J
    /// (MODEL.md section 1 in modal coordinates: `T = 1/2 q'^T (J I) q'`, `V = 1/2 q^T (J W2) q`
    /// + the joint spring). `dE/dt = -q'^T H q' - d theta' D^alpha theta + tau theta'`.
    pub fn energy(&self, q: &[f64], dq: &[f64]) -> f64 {
        let jm = self.modal_mass;
        let kin: f64 = dq.iter().map(|v| v * v).sum();
        let pot: f64 = self.omega.iter().zip(q).map(|(w, q)| w * w * q * q).sum();
        let th = self.hub_angle(q);
        0.5 * jm * (kin + pot) + 0.5 * self.joint.stiffness * th * th
    }

    /// The state space of the module docs (the one code path for the exact stepper, the
    /// pole computation and `flexlink statespace`).
    pub fn state_space(&self) -> LinearStateSpace {
        let n = self.mode_count();
        let jm = self.modal_mass;
        let b = &self.root_rotation;
        let (c, d) = (self.joint.stiffness, self.joint.damping);
        let viscous = self.joint.order == 1.0;
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut bb = DVector::zeros(2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            a[(n + i, i)] -= self.omega[i] * self.omega[i];
            for j in 0..n {
                a[(n + i, j)] -= c * b[i] * b[j] / jm;
                a[(n + i, n + j)] -= self.damping[(i, j)] / jm;
                if viscous {
                    a[(n + i, n + j)] -= d * b[i] * b[j] / jm;
                }
            }
            bb[n + i] = b[i] / jm;
        }
        let mut cm = DMatrix::zeros(3, 2 * n);
        for j in 0..n {
            cm[(0, j)] = b[j];
            cm[(1, j)] = self.tip_displacement[j];
            cm[(2, j)] = self.tip_displacement[j] - self.length * b[j];
        }
        let fractional_feedback = (!viscous).then(|| {
            let mut f = DVector::zeros(2 * n);
            for j in 0..n {
                f[j] = d * b[j];
            }
            f
        });
        let mut names: Vec<String> = (0..n).map(|i| format!("q{i}")).collect();
        names.extend((0..n).map(|i| format!("dq{i}")));
        LinearStateSpace {
            a,
            b: bb,
            c: cm,
            d: DVector::zeros(3),
            order: self.joint.order,
            fractional_feedback,
            state_names: names,
            input_names: vec!["tau".into()],
            output_names: vec![
                "hub_angle".into(),
                "tip_position".into(),
                "tip_deflection".into(),
            ],
        }
    }

    /// The transfer functions from the motor torque to `[theta, w(L), w(L) - L theta]`, from the
    /// modal equations directly (not through [`Self::state_space`]): with
    /// `Z(s) = s^2 J I + s H + J W2 + (c + d s^alpha) b b^T`, `X = Z^-1 b`,
    /// `theta = b^T X`, `w(L) = Phi(L)^T X` (the joint impedance `c + d s^alpha` of
    /// [`FractionalJoint::impedance`], principal branch of `s^alpha`).
    pub fn transfer(&self, s: Complex64) -> [Complex64; 3] {
        let n = self.mode_count();
        let jm = self.modal_mass;
        let b = &self.root_rotation;
        let k = self.joint.impedance(s);
        let z = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let diag = if i == j {
                (s * s + self.omega[i] * self.omega[i]) * jm
            } else {
                Complex64::new(0.0, 0.0)
            };
            diag + s * self.damping[(i, j)] + k * (b[i] * b[j])
        });
        let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(b[i], 0.0));
        let x = z
            .lu()
            .solve(&rhs)
            .unwrap_or_else(|| DVector::from_element(n, Complex64::new(f64::NAN, f64::NAN)));
        let th: Complex64 = (0..n).map(|i| x[i] * b[i]).sum();
        let tip: Complex64 = (0..n).map(|i| x[i] * self.tip_displacement[i]).sum();
        [th, tip, tip - th * self.length]
    }

    /// If `alpha = k/m` with `m <= max_denominator`, the pair `(k, m)` in lowest terms.
    pub fn commensurate_order(&self, max_denominator: u32) -> Option<(u32, u32)> {
        commensurate_order(self.joint.order, max_denominator)
    }

    /// The commensurate state space `D^{1/m} x = A_r x + b tau` for `alpha = k/m` (the form of
    /// `EbFractionalModel::commensurate_state_space` with the dense damping matrix): per mode
    /// `[q_i, D^{1/m} q_i, ..., D^{(2m-1)/m} q_i]`, and the last row of mode `i` reads, in the
    /// block of mode `j`, `-omega_i^2 delta_ij - b_i b_j c / J` in slot 0, `-b_i b_j d / J` in
    /// slot `k`, `-H_ij / J` in slot `m` (the slot of `q'`). Used for the poles.
    pub fn commensurate_state_space(&self, max_denominator: u32) -> Option<CommensurateStateSpace> {
        let order = self.commensurate_order(max_denominator)?;
        let jm = self.modal_mass;
        Some(commensurate_form(
            order,
            &self.omega,
            |i, j| self.damping[(i, j)] / jm,
            &self.root_rotation,
            &self.tip_displacement,
            jm,
            &self.joint,
        ))
    }

    /// Closed-loop poles (upper half plane and real axis, sorted by imaginary then real part).
    ///
    /// For `alpha = 1`, or without a damper (`d = 0`, where the order does not matter): the
    /// eigenvalues of `A` ([`Self::state_space`] on the balanced `S A S^-1`), those below the
    /// solver's resolution `100 eps |S A S^-1|` (the double pole of a free rigid mode) set to 0.
    /// For `alpha = k/m`, `m <= max_denominator` and at most `max_states` commensurate states:
    /// the principal-sheet eigenvalues `mu` (`|arg mu| < pi/m`) of the balanced commensurate
    /// `A_r` (slot `s` of mode `i` scaled by `omega_i^{-s/m}`, every entry then `~omega^{1/m}`),
    /// mapped to `s = mu^m`. `None` otherwise, or if the Schur iteration does not converge in
    /// `100 n` sweeps (it need not on the large Jordan blocks of a free rigid mode at high `m`).
    pub fn poles(&self, max_denominator: u32, max_states: usize) -> Option<Vec<Pole>> {
        let ode = self.joint.order == 1.0 || self.joint.damping == 0.0;
        let sigma = self.balancing_scale();
        let mut poles: Vec<Complex64> = if ode {
            let mut model = self.clone();
            model.joint.order = 1.0;
            let a = scaled(&model.state_space().a, &sigma);
            let floor = 100.0 * f64::EPSILON * a.norm();
            let eig = match bounded_eigenvalues(a.clone()) {
                Some(eig) => eig,
                None => {
                    if let Some(flexible) = self.free_rigid_deflated() {
                        // det Z(s) = J s^2 det Z_ff(s): the free rigid mode's double zero, exact
                        let mut poles = flexible.poles(max_denominator, max_states)?;
                        poles.push(Pole {
                            s: Complex64::new(0.0, 0.0),
                        });
                        poles.sort_by(|a, b| {
                            a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re))
                        });
                        return Some(poles);
                    }
                    bounded_eigenvalues(interleaved(&a, self.mode_count()))?
                }
            };
            eig.into_iter()
                .map(|s| {
                    if s.norm() < floor {
                        Complex64::new(0.0, 0.0)
                    } else {
                        s
                    }
                })
                .collect()
        } else {
            let (_, m) = self.commensurate_order(max_denominator)?;
            let m = m as usize;
            if 2 * m * self.mode_count() > max_states {
                return None;
            }
            let ss = self.commensurate_state_space(max_denominator)?;
            let per = 2 * m;
            let scale: Vec<f64> = (0..ss.a_r.nrows())
                .map(|k| sigma[k / per].powf(-((k % per) as f64) / m as f64))
                .collect();
            let a = DMatrix::from_fn(ss.a_r.nrows(), ss.a_r.ncols(), |i, j| {
                ss.a_r[(i, j)] * scale[i] / scale[j]
            });
            let lim = std::f64::consts::PI / m as f64;
            bounded_eigenvalues(a)?
                .into_iter()
                .filter(|mu| mu.arg().abs() < lim - 1e-12)
                .map(|mu| mu.powf(m as f64))
                .collect()
        };
        poles.retain(|s| s.im >= -1e-9 * s.norm().max(1.0));
        poles.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
        Some(poles.into_iter().map(|s| Pole { s }).collect())
    }
}

impl TimoshenkoKvModel {
    /// The model without its free rigid mode, where that mode decouples exactly: no joint
    /// (`c = d = 0`), one mode with `omega_r = 0` whose row and column of `H` are zero (no air
    /// damping, [`crate::poles::timoshenko::rigid_mode_coupled`]). Then row and column `r` of
    /// `Z(s) = J s^2 I + s H + J W2 + (c + d s^alpha) b b^T` are `J s^2 e_r`, so
    /// `det Z(s) = J s^2 det Z_ff(s)` (cofactor expansion along row `r`): the poles are the
    /// double zero, exact, and those of the flexible modes' `Z_ff`. `None` otherwise. The Schur
    /// iteration on the full `A` need not converge on the rigid mode's 2x2 Jordan block
    /// (measured: 20 modes of `quanser-flexgage.toml`, 42 states, no convergence in 4200
    /// sweeps).
    fn free_rigid_deflated(&self) -> Option<TimoshenkoKvModel> {
        let n = self.mode_count();
        if self.joint.stiffness != 0.0 || self.joint.damping != 0.0 {
            return None;
        }
        let rigid: Vec<usize> = (0..n).filter(|&i| self.omega[i] == 0.0).collect();
        let &[r] = rigid.as_slice() else {
            return None;
        };
        if (0..n).any(|j| self.damping[(r, j)] != 0.0 || self.damping[(j, r)] != 0.0) {
            return None;
        }
        let keep: Vec<usize> = (0..n).filter(|&i| i != r).collect();
        let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let mut out = self.clone();
        out.omega = pick(&self.omega);
        out.root_rotation = pick(&self.root_rotation);
        out.tip_displacement = pick(&self.tip_displacement);
        out.damping = DMatrix::from_fn(keep.len(), keep.len(), |i, j| {
            self.damping[(keep[i], keep[j])]
        });
        Some(out)
    }
}

/// `P A P^T` for the permutation that orders the states `[q_1, q_1', q_2, q_2', ...]` (the
/// first `2n` of `a`, `[q, q']`, any further ones kept last): an exact similarity (entries
/// moved, none computed), so the same eigenvalues, given to the Schur iteration in an order
/// where a (near-)diagonal modal `Z` is (near-)block diagonal. nalgebra's Francis iteration
/// has no exceptional shift, and on the `[q, q']` order of an undamped free joint it need not
/// converge (measured: 45 modes of `quanser-flexgage.toml`, 92 states, after deflating the
/// rigid mode: 88 states, no convergence in `100 n` sweeps).
fn interleaved(a: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    let dim = a.nrows();
    let perm: Vec<usize> = (0..n).flat_map(|i| [i, n + i]).chain(2 * n..dim).collect();
    DMatrix::from_fn(dim, dim, |i, j| a[(perm[i], perm[j])])
}

/// Eigenvalues by the real Schur form with at most `100 n` iterations (nalgebra's
/// `complex_eigenvalues` iterates without bound); `None` if it does not converge.
fn bounded_eigenvalues(a: DMatrix<f64>) -> Option<Vec<Complex64>> {
    let n = a.nrows();
    nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 100 * n.max(1))
        .map(|s| s.complex_eigenvalues().iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(order: f64) -> TimoshenkoKvModel {
        TimoshenkoKvModel {
            omega: vec![0.0, 30.0, 120.0],
            root_rotation: vec![1.0, 2.5, 4.0],
            tip_displacement: vec![0.5, -0.3, 0.2],
            damping: DMatrix::from_row_slice(
                3,
                3,
                &[0.01, 0.002, 0.0, 0.002, 0.05, 0.01, 0.0, 0.01, 0.4],
            ),
            modal_mass: 0.3,
            length: 0.5,
            joint: FractionalJoint {
                stiffness: 2.0,
                damping: 0.5,
                order,
            },
            derivative: Derivative::Caputo,
        }
    }

    #[test]
    fn state_space_and_modal_transfer_functions_agree() {
        for order in [1.0, 0.5] {
            let m = model(order);
            let ss = m.state_space();
            for s in [Complex64::new(0.3, 10.0), Complex64::new(-2.0, 125.0)] {
                let a = ss.frequency_response(s);
                let b = m.transfer(s);
                for k in 0..3 {
                    // two LU solves of systems with condition ~1e3: agreement to ~1e-12
                    assert!(
                        (a[k] - b[k]).norm() < 1e-11 * b[k].norm(),
                        "{order} {s} {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn poles_zero_the_dynamic_stiffness() {
        for order in [1.0, 0.5, 1.0 / 3.0] {
            let m = model(order);
            let poles = m.poles(16, 2000).unwrap();
            assert!(poles.len() >= 3, "{order}: {poles:?}");
            for p in poles {
                // |transfer| blows up at a pole: its inverse is small relative to the scale J|s|^2
                let y = m.transfer(p.s)[0];
                assert!(
                    1.0 / y.norm() < 1e-8 * m.modal_mass * p.s.norm().powi(2).max(1.0),
                    "{order}: pole {} gives |G| = {}",
                    p.s,
                    y.norm()
                );
            }
        }
    }

    #[test]
    fn commensurate_form_at_order_one_is_the_state_space() {
        let m = model(1.0);
        let mut from_a = m.poles(1, 100).unwrap();
        let mut cm = m.model_commensurate_poles();
        from_a.sort_by(|a, b| a.s.im.total_cmp(&b.s.im));
        cm.sort_by(|a, b| a.s.im.total_cmp(&b.s.im));
        assert_eq!(from_a.len(), cm.len());
        for (a, b) in from_a.iter().zip(&cm) {
            assert!((a.s - b.s).norm() < 1e-9 * a.s.norm().max(1.0));
        }
    }

    impl TimoshenkoKvModel {
        fn model_commensurate_poles(&self) -> Vec<Pole> {
            self.commensurate_state_space(1).unwrap().poles().unwrap()
        }
    }
}
