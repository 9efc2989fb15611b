//! The exact step response of model `eb-fractional`, computed without time stepping: the oracle
//! of the tests (MODEL.md section 4). Test-only: it is compiled into the test crates alone and
//! builds on the library's public pole finder ([`flexlink::poles`]).
//!
//! # The step response of model `eb-fractional` (MODEL.md sections 2 and 4)
//!
//! The motor torque `tau` reaches the outputs through
//! `Y(s) = [G, G_tip, 1] / (1 + (c + d s^alpha) G(s))` (hub angle, tip position, joint torque;
//! see `EbFractionalModel::closed_loop`). For a unit step at `t = 0` from rest, for `t > 0`,
//! ```text
//! y(t) = Y(0)                                                   static term (final value)
//!      + sum_k Res_{s = s_k} e^{st} Y(s)/s                      poles on the principal sheet
//!      - (1/pi) ∫_0^inf e^{-rt} Im Y(r e^{-i pi}) / r dr        branch cut, alpha < 1 only
//! ```
//! (derivation in the source of `branch.rs` beside this file). The residues are
//! `e^{s_k t} num(s_k) / (s_k psi'(s_k))` at the simple zeros `s_k` of the characteristic
//! function `psi` ([`flexlink::poles::Plant`]), with the analytic derivative `psi'`. The conjugate pole
//! `conj s_k` contributes the conjugate, so each complex pair gives `2 Re`.
//!
//! The joint torque `T_j = tau - c theta - d D^alpha theta` has the transfer function
//! `1/(1 + K G)`, which tends to 1 as `s -> inf` (direct feedthrough of `tau`): `T_j(0+) = 1`.
//! `Y_torque(s)/s = P(s) / (s F(s))` is still strictly proper (for `alpha = 1` the degrees of
//! `P` and `F` are equal) so the same three terms represent it for `t > 0`, and the formula is
//! continuous at `t = 0+`, where it gives 1. Samples at `t = 0` are right limits (the state is
//! at rest, the torque is already 1), at `t < 0` everything is zero.
//!
//! Poles: see [`flexlink::poles`] (companion linearisation in `mu = s^{1/m}`, Newton refinement,
//! argument-principle count). For `alpha = 1` there is no cut and [`ode_step_response`]
//! (matrix exponential) gives an independent answer.
//!
//! Caputo and Riemann-Liouville derivatives agree from rest, so `model.derivative` does not
//! matter here.
//!
//! Limitations: a rigid mode needs `c != 0` (for `c = 0` the response grows without bound and
//! there is no static term: [`OracleError::NoStaticTerm`]); poles must be simple; modal
//! damping ratios must be below 1 (no open-loop poles on the cut).

// Loops over the three outputs `o = 0..3` index several parallel arrays; they read better as
// index loops.
#![allow(clippy::needless_range_loop)]

pub mod branch;
mod ode;
pub mod pde;

// used by the physics crate only
#[allow(unused_imports)]
pub use ode::ode_step_response;

use flexlink::model::eb_fractional::EbFractionalModel;
use flexlink::model::input::Input;
use flexlink::poles::{self, Plant, PoleError};
use num_complex::Complex64;

/// One exact sample of the response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactSample {
    /// `t`, s.
    pub time: f64,
    /// Hub angle `theta`, rad.
    pub hub_angle: f64,
    /// Tip position `w(L)`, m.
    pub tip_position: f64,
    /// Joint torque `T_j = tau - c theta - d D^alpha theta`, N m.
    pub joint_torque: f64,
}

/// Why the oracle cannot answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OracleError {
    /// The plant is invalid or its poles cannot be found.
    #[error(transparent)]
    Poles(#[from] PoleError),
    /// Rigid mode with a free joint spring.
    #[error(
        "joint stiffness c = 0 with a rigid mode: the step response grows without bound and has \
         no static term; the residue oracle needs c != 0"
    )]
    NoStaticTerm,
    /// The input is not a sum of delayed steps.
    #[error(
        "input `{0}` is not a sum of delayed steps; the oracle supports none, step, pulse and \
         bang-bang inputs"
    )]
    UnsupportedInput(&'static str),
    /// The matrix-exponential oracle needs `alpha = 1`.
    #[error("the matrix-exponential oracle needs a viscous joint (alpha = 1), got alpha = {0}")]
    NotViscous(f64),
    /// A sample time is not finite.
    #[error("sample time {0} is not finite")]
    InvalidTime(f64),
}

/// One pole in the upper half plane (or on the real axis) with the residues of
/// `e^{st} Y(s)/s` (without the `e^{st}`) for the three outputs.
#[derive(Clone, Copy, Debug)]
struct PoleTerm {
    s: Complex64,
    residue: [Complex64; 3],
    /// 2 for a complex pole (its conjugate counted with it), 1 for a real one.
    weight: f64,
}

/// The precomputed exact unit-step response of a model: poles, residues, static term and
/// branch-cut quadrature. Evaluating it at a time costs one complex exponential per pole and
/// one real exponential per branch-cut node with `r t < 60`.
#[derive(Clone, Debug)]
pub struct StepOracle {
    terms: Vec<PoleTerm>,
    static_term: [f64; 3],
    branch: Option<branch::BranchCut>,
}

impl StepOracle {
    /// Find the poles and residues and set up the branch-cut quadrature (MODEL.md section 4).
    pub fn new(model: &EbFractionalModel) -> Result<StepOracle, OracleError> {
        let plant = Plant::new(model)?;
        let static_term = static_gain(&plant)?;
        let found = poles::all_poles(&plant)?;
        let mut terms = Vec::new();
        for root in found {
            let s = root.s;
            let real = poles::is_real(&plant, &root);
            if !real && root.z.im < 0.0 {
                continue;
            }
            let e = if plant.alpha == 1.0 {
                plant.eval(s, s, Complex64::new(1.0, 0.0), plant.nearest_mode(s))
            } else {
                plant.eval_z(root.z, plant.nearest_mode(s)).1
            };
            let den = s * e.dpsi_ds;
            let mut residue = e.num.map(|n| n / den);
            let s = if real {
                residue = residue.map(|r| Complex64::new(r.re, 0.0));
                Complex64::new(s.re, 0.0)
            } else {
                s
            };
            terms.push(PoleTerm {
                s,
                residue,
                weight: if real { 1.0 } else { 2.0 },
            });
        }
        terms.sort_by(|a, b| a.s.im.total_cmp(&b.s.im).then(a.s.re.total_cmp(&b.s.re)));
        let branch = (plant.alpha < 1.0).then(|| {
            let mut scale = static_term.map(f64::abs);
            for t in &terms {
                for o in 0..3 {
                    scale[o] += t.weight * t.residue[o].norm();
                }
            }
            // the torque starts at 1 whatever the rest
            scale[2] = scale[2].max(1.0);
            branch::BranchCut::new(&plant, scale)
        });
        Ok(StepOracle {
            terms,
            static_term,
            branch,
        })
    }

    /// The closed-loop poles on the principal sheet, upper half plane and real axis, sorted by
    /// imaginary then real part.
    pub fn poles(&self) -> Vec<Complex64> {
        self.terms.iter().map(|t| t.s).collect()
    }

    /// The final values `Y(0)` of `[hub angle, tip position, joint torque]`.
    pub fn static_term(&self) -> [f64; 3] {
        self.static_term
    }

    /// Estimated absolute error of the branch-cut quadrature for `[hub angle, tip position,
    /// joint torque]` (zero for `alpha = 1`).
    pub fn branch_error_estimate(&self) -> [f64; 3] {
        self.branch.as_ref().map_or([0.0; 3], |b| b.error)
    }

    /// Number of branch-cut quadrature nodes (zero for `alpha = 1`).
    pub fn branch_nodes(&self) -> usize {
        self.branch.as_ref().map_or(0, |b| b.len())
    }

    /// `[theta, w(L), T_j]` of the unit-step response at `t` (zero for `t < 0`, right limit at
    /// `t = 0`).
    pub fn values(&self, t: f64) -> [f64; 3] {
        if t < 0.0 {
            return [0.0; 3];
        }
        let mut y = self.static_term;
        for term in &self.terms {
            let e = (term.s * t).exp();
            for o in 0..3 {
                y[o] += term.weight * (term.residue[o] * e).re;
            }
        }
        if let Some(b) = &self.branch {
            let v = b.at(t);
            for o in 0..3 {
                y[o] += v[o];
            }
        }
        y
    }

    /// The unit-step response at `t` as a sample.
    pub fn sample(&self, t: f64) -> ExactSample {
        let [hub_angle, tip_position, joint_torque] = self.values(t);
        ExactSample {
            time: t,
            hub_angle,
            tip_position,
            joint_torque,
        }
    }
}

/// The static gains `lim_{s->0} Y(s)` of the three outputs: the residue of `Y(s)/s` at the
/// origin, i.e. the final value of the step response (MODEL.md section 4).
///
/// With rigid modes (`omega_i = 0`, set `R`), `G ~ beta_R / s^2`, so
/// `Y_theta(0) = 1/c`, `Y_tip(0) = (gamma_R / beta_R) / c`, `Y_torque(0) = 0`; this needs
/// `c != 0` (for `c = 0` the rigid mode makes the response grow without bound) and
/// `beta_R > 0`. Without rigid modes, `Y(0) = G(0) / (1 + c G(0))`.
fn static_gain(plant: &Plant) -> Result<[f64; 3], OracleError> {
    let (mut beta_r, mut gamma_r, mut g0, mut gt0) = (0.0, 0.0, 0.0, 0.0);
    let mut rigid = false;
    for i in 0..plant.modes() {
        if plant.omega2[i] == 0.0 {
            rigid = true;
            beta_r += plant.beta[i];
            gamma_r += plant.gamma[i];
        } else {
            g0 += plant.beta[i] / plant.omega2[i];
            gt0 += plant.gamma[i] / plant.omega2[i];
        }
    }
    if rigid {
        if beta_r == 0.0 {
            return Err(OracleError::Poles(PoleError::InvalidModel(
                "a rigid mode has zero root slope: it is not driven by the joint and the \
                 response has a double pole at s = 0"
                    .into(),
            )));
        }
        if plant.c == 0.0 {
            return Err(OracleError::NoStaticTerm);
        }
        Ok([1.0 / plant.c, gamma_r / beta_r / plant.c, 0.0])
    } else {
        let den = 1.0 + plant.c * g0;
        if den.abs() < 1e-14 * (1.0 + (plant.c * g0).abs()) {
            return Err(PoleError::PoleAtOrigin.into());
        }
        Ok([g0 / den, gt0 / den, 1.0 / den])
    }
}

fn check_times(times: &[f64]) -> Result<(), OracleError> {
    match times.iter().find(|t| !t.is_finite()) {
        Some(&t) => Err(OracleError::InvalidTime(t)),
        None => Ok(()),
    }
}

/// Exact response to a unit motor-torque step at `t = 0` from rest (MODEL.md section 4):
/// static term + residues at the principal-sheet poles + branch-cut integral.
pub fn step_response(
    model: &EbFractionalModel,
    times: &[f64],
) -> Result<Vec<ExactSample>, OracleError> {
    check_times(times)?;
    let oracle = StepOracle::new(model)?;
    Ok(times.iter().map(|&t| oracle.sample(t)).collect())
}

/// The input as a sum of delayed steps `sum_j a_j H(t - t_j)`.
fn as_steps(input: &Input) -> Result<Vec<(f64, f64)>, OracleError> {
    Ok(match input {
        Input::None => Vec::new(),
        Input::Step { amplitude, start } => vec![(*amplitude, *start)],
        Input::Pulse {
            amplitude,
            start,
            duration,
        } => vec![(*amplitude, *start), (-amplitude, start + duration)],
        Input::BangBang {
            amplitude,
            start,
            duration,
        } => vec![
            (*amplitude, *start),
            (-2.0 * amplitude, start + 0.5 * duration),
            (*amplitude, start + duration),
        ],
        Input::Sine { .. } => return Err(OracleError::UnsupportedInput("sine")),
        Input::SpinUp { .. } => return Err(OracleError::UnsupportedInput("spin-up")),
        Input::Table { .. } => return Err(OracleError::UnsupportedInput("table")),
        // a shaped input: each delayed, scaled copy of the base's steps
        Input::Shaped { base, impulses } => {
            let steps = as_steps(base)?;
            impulses
                .iter()
                .flat_map(|(ti, ai)| steps.iter().map(move |(a, t)| (ai * a, t + ti)))
                .collect()
        }
    })
}

/// Exact response to a motor torque that is a sum of delayed steps (`None`, `Step`, `Pulse`,
/// `BangBang`), by superposition of shifted unit-step responses (the model is linear and time
/// invariant). At a switching instant the sample is the right limit, as `Input::value` is.
pub fn response(
    model: &EbFractionalModel,
    input: &Input,
    times: &[f64],
) -> Result<Vec<ExactSample>, OracleError> {
    check_times(times)?;
    let steps = as_steps(input)?;
    let oracle = if steps.is_empty() {
        None
    } else {
        Some(StepOracle::new(model)?)
    };
    Ok(times
        .iter()
        .map(|&t| {
            let mut y = [0.0; 3];
            if let Some(o) = &oracle {
                for &(a, t0) in &steps {
                    let v = o.values(t - t0);
                    for k in 0..3 {
                        y[k] += a * v[k];
                    }
                }
            }
            ExactSample {
                time: t,
                hub_angle: y[0],
                tip_position: y[1],
                joint_torque: y[2],
            }
        })
        .collect())
}
