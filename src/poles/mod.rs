//! The closed-loop poles of model `eb-fractional` on the principal sheet, found without the
//! commensurate state space (MODEL.md sections 2 and 4).
//!
//! The poles are the zeros of the characteristic function
//! ```text
//! phi(s) = 1 + (c + d s^alpha) G(s),   G(s) = sum_i (Phi_i'(0)^2 / J) / (s^2 + 2 xi_i omega_i s + omega_i^2)
//! ```
//! with `|arg s| < pi` (MODEL.md section 4: "the zeros of `1 + (c + d s^alpha) G(s)`; for
//! `alpha = k/m` all of them come from the eigenvalues of the companion linearisation in
//! `mu = s^{1/m}`"). [`poles`] finds them all: companion roots of the cleared polynomial in
//! `mu = s^{1/m}` for a commensurate order, continuation in `alpha` from a nearby commensurate
//! order otherwise, each refined by Newton's method on the regular form of [`Plant`], and for
//! `alpha < 1` counted by the argument principle. [`characteristic`] evaluates `phi` with the
//! scale of its rounding error: the residual with which `arm::eb_poles` polishes (and filters)
//! the eigenvalues of `A_r`.
//!
//! The plant ([`Plant`], [`Eval`]) and the refined roots ([`all_poles`], [`Root`]) are public so
//! that an exact step response (static term + residues + branch cut, the oracle of the tests) can
//! be built on them.

mod plant;
mod poly;
mod roots;
pub mod timoshenko;

pub use plant::{Eval, LoopGains, Plant};
pub use roots::{all_poles, all_poles_until, count_zeros, count_zeros_until, Root};

use num_complex::Complex64;

use crate::model::eb_fractional::EbFractionalModel;
use crate::model::timoshenko_kv::TimoshenkoKvModel;

/// Why the poles cannot be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoleError {
    /// The arm is not linear time-invariant (a rotating frame): it has no poles.
    #[error("the arm is not linear time-invariant: it has no closed-loop poles")]
    NotLti,
    /// The modal data are inconsistent or out of range.
    #[error("invalid model: {0}")]
    InvalidModel(String),
    /// The joint order is outside `(0, 1]`.
    #[error("joint order alpha = {0} is outside (0, 1]")]
    InvalidOrder(f64),
    /// The closed loop has a pole at `s = 0`.
    #[error("the closed loop has a pole at s = 0 (1 + c G(0) = 0)")]
    PoleAtOrigin,
    /// Newton's method did not converge from a seed.
    #[error("Newton's method did not converge to a pole from the seed s = {seed}")]
    NewtonFailed {
        /// The seed.
        seed: Complex64,
    },
    /// A zero of the characteristic function was found but fails a check.
    #[error("the pole s = {pole} is not verified: {check}")]
    Unverified {
        /// The pole.
        pole: Complex64,
        /// The check it failed, with its numbers.
        check: String,
    },
    /// The path of a pole along the homotopy `phi_t = 1 + t K G` could not be followed.
    #[error(
        "the pole that starts at the free-joint pole s = {seed} could not be followed past \
         gain t = {gain} of the joint (homotopy 1 + t K G, t from 0 to 1)"
    )]
    TrackingFailed {
        /// The start of the path (`t = 0`, or the small gain of a rigid pair).
        seed: Complex64,
        /// The gain where the step size fell below its floor.
        gain: f64,
    },
    /// The root finder lost or duplicated a pole.
    #[error("pole finding failed: {0}")]
    RootFinding(String),
    /// The search passed its deadline ([`poles_until`]) and was given up.
    #[error("the pole search passed its time budget and was given up")]
    Cancelled,
    /// The argument principle disagrees with the poles found.
    #[error(
        "the argument principle counts {counted} poles on the principal sheet, the root finder \
         found {found}"
    )]
    PoleCount {
        /// From the argument principle.
        counted: usize,
        /// From the root finder.
        found: usize,
    },
}

/// Whether a refined root lies on the real axis: `Im z = 0` exactly (real seed, real Newton
/// iteration), or for `alpha = 1` (`z = Log s`) on the negative real axis `|Im z| = pi`.
pub fn is_real(plant: &Plant, root: &Root) -> bool {
    root.z.im == 0.0 || (plant.alpha == 1.0 && root.z.im.abs() == std::f64::consts::PI)
}

/// The closed-loop poles on the principal sheet (upper half plane and real axis, sorted by
/// imaginary then real part): the zeros of `1 + (c + d s^alpha) G(s)` with `|arg s| < pi`, from
/// the companion linearisation in `mu = s^{1/m}` refined by Newton's method, independent of `A_r`
/// (MODEL.md section 4).
pub fn poles(model: &EbFractionalModel) -> Result<Vec<Complex64>, PoleError> {
    poles_until(model, None)
}

/// [`poles`], given up with [`PoleError::Cancelled`] once `until` has passed: every loop of
/// the search whose length is not fixed in advance checks it, so a caller with a time budget
/// (`simulate`'s pole thread) gets its thread back within one path step or contour piece.
pub fn poles_until(
    model: &EbFractionalModel,
    until: Option<std::time::Instant>,
) -> Result<Vec<Complex64>, PoleError> {
    let plant = Plant::new(model)?;
    Ok(upper_half(&plant, all_poles_until(&plant, until)?))
}

/// The poles of a closed loop on an eb-fractional model: the principal-sheet zeros (upper
/// half plane and real axis, sorted by imaginary then real part) of
/// `phi(s) = 1 + K_L(s) G(s) + H(s)` ([`LoopGains`], [`Plant::with_loop`]) by the joint's search
/// ([`all_poles_until`]), and whether the loop keeps the free rigid rotation's pole at `s = 0`
/// (not a zero of `phi`; the caller reports it).
///
/// # Errors
/// As [`poles_until`], and [`PoleError::InvalidModel`] for gains that do not fit the plant.
pub fn loop_poles_until(
    model: &EbFractionalModel,
    gains: LoopGains,
    until: Option<std::time::Instant>,
) -> Result<(Vec<Complex64>, bool), PoleError> {
    let plant = Plant::new(model)?.with_loop(gains)?;
    let free = roots::free_rotation(&plant);
    Ok((upper_half(&plant, all_poles_until(&plant, until)?), free))
}

/// The poles of [`all_poles_until`] in the upper half plane and on the real axis, sorted by
/// imaginary then real part.
fn upper_half(plant: &Plant, roots: Vec<Root>) -> Vec<Complex64> {
    let mut out: Vec<Complex64> = roots
        .into_iter()
        .filter_map(|r| {
            if is_real(plant, &r) {
                Some(Complex64::new(r.s.re, 0.0))
            } else if r.z.im > 0.0 {
                Some(r.s)
            } else {
                None
            }
        })
        .collect();
    out.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    out
}

/// The closed-loop poles of a `timoshenko-kv` model on the principal sheet (upper half plane
/// and real axis, sorted by imaginary then real part): the zeros of
/// `det(J s^2 I + s H + J W2 + (c + d s^alpha) b b^T)`, i.e. of `1 + (c + d s^alpha) G(s)`,
/// `G = b^T Z_0^-1 b`, found by the eb-fractional search on [`Plant::timoshenko`] (homotopy
/// from the free-joint poles, Newton, argument-principle count), each then polished and
/// verified on `Z(s)` itself ([`timoshenko::polish_and_verify`], each within its own disc,
/// [`timoshenko::polish_reach`]: the polished poles are distinct and as many as the count,
/// which a duplicate check guards); the closed-loop poles of
/// the overdamped free-joint poles the joint barely moves off the cut are found one by one on
/// `Z(s)` ([`timoshenko::near_cut_pole`]). With air damping `G` has the drag term
/// `(beta + eta s) / (s (s + p))` of the rigid rotation and the drag pole `-p` on the cut
/// ([`timoshenko`] module docs). For `0 < alpha < 1` and
/// `d != 0` (the ODE of `alpha = 1` has its eigenvalues); a free joint spring's pole at the
/// origin is not among them (the caller reports it).
///
/// # Errors
/// The [`PoleError`] naming the pole and the check it failed, or [`PoleError::Cancelled`].
pub fn timoshenko_poles_until(
    model: &TimoshenkoKvModel,
    until: Option<std::time::Instant>,
) -> Result<Vec<Complex64>, PoleError> {
    let (plant, near_cut) = timoshenko::timoshenko_plant(model)?;
    let h2 = timoshenko::damping_norm(model);
    let raw = upper_half(&plant, all_poles_until(&plant, until)?);
    // each pole polished in its own disc (timoshenko::polish_reach): distinct, none lost
    let mut out = (0..raw.len())
        .map(|i| {
            let reach = timoshenko::polish_reach(&raw, &near_cut, i);
            timoshenko::polish_and_verify_with(model, raw[i], h2, reach)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let starts: Vec<Complex64> = raw
        .iter()
        .copied()
        .chain(near_cut.iter().map(|&l| Complex64::new(l, 0.0)))
        .collect();
    let cut_only: Vec<f64> = Vec::new();
    for (j, &l) in near_cut.iter().enumerate() {
        let reach = timoshenko::polish_reach(&starts, &cut_only, raw.len() + j);
        if let Some(s) = timoshenko::near_cut_pole_with(model, l, h2, reach)? {
            out.push(s);
        }
    }
    out.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    // the discs are disjoint, so this only guards the proof: two poles must not meet
    distinct(&out, "the joint")?;
    Ok(out)
}

/// [`PoleError::RootFinding`] if two of `poles` are within `1e-9 |s|` (of `max(|s|, 1)`) of
/// each other: a pole polished onto another (`what` names the system). O(n^2).
fn distinct(poles: &[Complex64], what: &str) -> Result<(), PoleError> {
    for (i, p) in poles.iter().enumerate() {
        if poles[..i]
            .iter()
            .any(|q| (p - q).norm() <= 1e-9 * p.norm().max(1.0))
        {
            return Err(PoleError::RootFinding(format!(
                "two poles of {what} were polished onto the same s = {p}"
            )));
        }
    }
    Ok(())
}

/// The poles of a closed loop on a `timoshenko-kv` model with a fractional damper
/// ([`timoshenko::HubLoop`]): the principal-sheet zeros (upper half plane and real axis,
/// sorted by imaginary then real part) of `det Z_L(s)`,
/// `Z_L = J s^2 I + s H + J W2 + b (K_L b + K_q + s K_v)^T`, i.e. of
/// `phi = 1 + K_L G + H` on [`timoshenko::timoshenko_loop_plant`] by the joint's search
/// ([`all_poles_until`]: complex gain homotopy, Newton, argument-principle count), each
/// polished and verified on `Z_L(s)` itself ([`timoshenko::loop_polish_and_verify`]), and
/// the overdamped free-joint poles next to the cut followed on `Z_L(s)`
/// ([`timoshenko::loop_near_cut_pole`]); and whether the loop keeps the free rigid rotation's
/// pole at `s = 0` (not a zero of `phi`; the caller reports it).
///
/// # Errors
/// As [`timoshenko_poles_until`], and [`PoleError::InvalidModel`] for gains that do not fit.
pub fn timoshenko_loop_poles_until(
    model: &TimoshenkoKvModel,
    hub: &timoshenko::HubLoop,
    until: Option<std::time::Instant>,
) -> Result<(Vec<Complex64>, bool), PoleError> {
    let (plant, near_cut) = timoshenko::timoshenko_loop_plant(model, hub)?;
    let free = roots::free_rotation(&plant);
    let mut out = upper_half(&plant, all_poles_until(&plant, until)?)
        .into_iter()
        .map(|s| timoshenko::loop_polish_and_verify(model, hub, s))
        .collect::<Result<Vec<_>, _>>()?;
    for l in near_cut {
        if let Some(s) = timoshenko::loop_near_cut_pole(model, hub, l)? {
            out.push(s);
        }
    }
    out.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    // the polish on Z_L moves further than the joint's: two poles must not meet
    for (i, p) in out.iter().enumerate() {
        if out[..i]
            .iter()
            .any(|q| (p - q).norm() <= 1e-9 * p.norm().max(1.0))
        {
            return Err(PoleError::RootFinding(format!(
                "two poles of the loop were polished onto the same s = {p}"
            )));
        }
    }
    Ok((out, free))
}

/// The characteristic function `phi(s) = 1 + (c + d s^alpha) G_theta(s)` (MODEL.md section 4;
/// principal branch, from `EbFractionalModel::open_loop`) and the scale of its rounding error,
/// `1 + |K| sum_i beta_i (|s|^2 + 2 xi_i omega_i |s| + omega_i^2) / |D_i(s)|^2`
/// (each `D_i` is computed with an error `~u` times the sum of the magnitudes of its terms,
/// which `G` amplifies by `beta_i / |D_i|^2`): `|phi| / scale` is the relative residual, ~`u` at
/// an exact zero even where a pole sits close to an open-loop pole.
pub fn characteristic(model: &EbFractionalModel, s: Complex64) -> (Complex64, f64) {
    let (g, _) = model.open_loop(s);
    let k = model.joint.stiffness + model.joint.damping * s.powf(model.joint.order);
    let mut spread = 0.0;
    for i in 0..model.mode_count() {
        let w = model.omega[i];
        let two_xw = 2.0 * model.damping_ratio[i] * w;
        let di = s * s + two_xw * s + w * w;
        let terms = s.norm_sqr() + two_xw * s.norm() + w * w;
        spread += model.root_slope[i].powi(2) / model.modal_mass * terms / di.norm_sqr();
    }
    (1.0 + k * g, 1.0 + (k * g).norm() + k.norm() * spread)
}
