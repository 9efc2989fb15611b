//! Natural modes of the link: frequencies, shapes normalised to modal mass `J`, and the values
//! the models need (MODEL.md section 1).
//!
//! The exact solvers live in [`eb`] (Euler-Bernoulli) and [`timoshenko`] (Rayleigh, shear,
//! Timoshenko). The independent finite-element cross-check (module `fem`, above this one) fills
//! [`ModeShape::Piecewise`] with its own shapes through the [`PiecewiseShape`] trait: this
//! module knows nothing of it.

pub mod eb;
pub mod integrals;
pub mod timoshenko;

use std::sync::Arc;

use crate::beam::{Link, RootBoundary, Theory};

/// Values of one mode shape at a point `x` of the link.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShapePoint {
    /// Transverse displacement `Phi(x)`.
    pub phi: f64,
    /// Slope `Phi'(x)`.
    pub dphi: f64,
    /// Cross-section rotation `Psi(x)` (`= Phi'` for EB and Rayleigh).
    pub psi: f64,
    /// `Psi'(x)` (the curvature; bending moment is `E I Psi'`).
    pub dpsi: f64,
}

/// A mode shape, evaluable anywhere on `[0, L]`, already scaled to modal mass `J`.
#[derive(Clone, Debug)]
pub enum ModeShape {
    /// The rigid rotation of a pinned link: `Phi = s x`, `Psi = s`.
    Rigid {
        /// Scale `s` (1 when normalised to modal mass `J`).
        scale: f64,
    },
    /// An Euler-Bernoulli flexible mode.
    EulerBernoulli(eb::EbShape),
    /// A Rayleigh, shear or Timoshenko mode.
    Timoshenko(timoshenko::TimoshenkoShape),
    /// A piecewise-polynomial mode computed elsewhere, e.g. a finite-element mode (piecewise
    /// Hermite cubic, or the Timoshenko interdependent interpolation element).
    Piecewise(Arc<dyn PiecewiseShape>),
}

/// A mode shape that is a polynomial on each of a set of elements (a finite-element mode),
/// evaluable anywhere on `[0, L]`, already scaled to modal mass `J`. Implemented by the
/// finite-element solvers, which live above this module.
pub trait PiecewiseShape: std::fmt::Debug + Send + Sync {
    /// Evaluate the shape at `x` (m).
    fn eval(&self, x: f64) -> ShapePoint;

    /// The number of equal elements on `[0, L]` the modal integrals
    /// ([`integrals::ModalIntegrals`]) align their quadrature panels with, where the rule is
    /// exact on each; `None` to integrate across the element boundaries.
    fn aligned_elements(&self) -> Option<usize>;
}

impl ModeShape {
    /// Evaluate the shape at `x` (m).
    pub fn eval(&self, x: f64) -> ShapePoint {
        match self {
            ModeShape::Rigid { scale } => ShapePoint {
                phi: scale * x,
                dphi: *scale,
                psi: *scale,
                dpsi: 0.0,
            },
            ModeShape::EulerBernoulli(s) => s.eval(x),
            ModeShape::Timoshenko(s) => s.eval(x),
            ModeShape::Piecewise(s) => s.eval(x),
        }
    }
}

/// One natural mode.
#[derive(Clone, Debug)]
pub struct Mode {
    /// Circular frequency `omega`, rad/s (0 for the rigid mode).
    pub omega: f64,
    /// `lambda = (rho A omega^2 / (E I))^(1/4)`, 1/m.
    pub lambda: f64,
    /// Shape normalised to modal mass `J`.
    pub shape: ModeShape,
}

impl Mode {
    /// `Psi_i(0)`: root rotation (`Phi_i'(0)` for EB), the input gain of the joint torque.
    pub fn root_rotation(&self) -> f64 {
        self.shape.eval(0.0).psi
    }
}

/// How modes were computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Exact frequency equation (transcendental determinant).
    Exact,
    /// Finite-element model.
    Fem,
}

/// A set of modes of one link, ascending in frequency; with a pinned root and free joint the
/// rigid mode is first.
#[derive(Clone, Debug)]
pub struct ModeSet {
    /// The link the modes belong to.
    pub link: Link,
    /// Joint spring `c` the modes were computed with (0 for the mode basis).
    pub joint_stiffness: f64,
    /// The modes.
    pub modes: Vec<Mode>,
    /// Modal mass `J` every mode is scaled to.
    pub modal_mass: f64,
    /// How the modes were computed.
    pub method: Method,
}

impl ModeSet {
    /// Whether mode 0 is the rigid mode.
    pub fn has_rigid_mode(&self) -> bool {
        self.link.root == RootBoundary::Pinned && self.joint_stiffness == 0.0
    }
    /// Timoshenko cut-off frequency, rad/s, where it applies.
    pub fn cutoff(&self) -> Option<f64> {
        self.link.cutoff()
    }
}

/// Errors of the mode solvers.
#[derive(Debug, thiserror::Error)]
pub enum ModeError {
    /// The solver could not bracket or refine a root.
    #[error("mode solver failed near omega = {omega} rad/s: {reason}")]
    Root {
        /// Where it failed, rad/s.
        omega: f64,
        /// Why.
        reason: String,
    },
    /// A link or joint parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    Parameter {
        /// The parameter (`beam.length`, `hub inertia`, ...).
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be (`finite and positive`, ...).
        requirement: &'static str,
    },
    /// Several link parameters checked together are out of range.
    #[error("{0}")]
    Parameters(&'static str),
    /// A shear-deformable theory without a usable shear rigidity.
    #[error("the {theory} theory needs a positive finite k G A (got {value})")]
    ShearRigidity {
        /// The theory's name.
        theory: &'static str,
        /// `k G A`, N.
        value: f64,
    },
    /// A solver was given a link of a theory it does not handle.
    #[error("the {solver} was given a {theory} link")]
    Theory {
        /// The solver.
        solver: &'static str,
        /// The link's theory.
        theory: &'static str,
    },
    /// More modes asked than the exact solver computes.
    #[error("{count} modes asked; the exact solver computes at most {max}")]
    TooManyModes {
        /// Modes asked.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// An element count out of a finite-element model's range.
    #[error("{model} takes 1 to {max} elements, got {elements}")]
    Elements {
        /// Which model (and use).
        model: &'static str,
        /// The limit.
        max: usize,
        /// The count given.
        elements: usize,
    },
    /// More modes asked than a finite-element model has freedoms.
    #[error("{wanted} modes asked of {model} with {freedoms} {unit}; use more elements")]
    TooFewFreedoms {
        /// Modes asked.
        wanted: usize,
        /// Which model.
        model: &'static str,
        /// Its freedoms.
        freedoms: usize,
        /// What the model calls them (`degrees of freedom`, `freedoms`).
        unit: &'static str,
    },
    /// A factorisation of the finite-element matrices failed.
    #[error("{0}")]
    Factorisation(&'static str),
}

/// Solve `count` flexible modes (plus the rigid mode for a pinned root with `joint_stiffness = 0`)
/// with the exact frequency equation of the link's theory.
pub fn solve_exact(link: &Link, count: usize, joint_stiffness: f64) -> Result<ModeSet, ModeError> {
    match link.theory {
        Theory::EulerBernoulli => eb::solve(link, count, joint_stiffness),
        _ => timoshenko::solve(link, count, joint_stiffness),
    }
}

/// The SVD of a 4 x 4 boundary matrix, for its null vector. The matrix must be finite
/// (nalgebra's uncapped SVD never ends on an infinity or NaN, which an overflow of
/// `omega^2 J_h` or `omega^2 M_p` makes) and the iteration is capped at [`SVD_ITERATIONS`]. When
/// it does not converge (entries far below the largest, as an extreme tip inertia makes, stall
/// nalgebra's deflation test), it is retried with the entries below `1e-150` of the largest set
/// to zero: a perturbation of `1e-150` of the norm, far below round-off, so the null vector is
/// the same one. A matrix that converges on the first try is untouched.
pub(crate) fn null_space_svd(
    m: &nalgebra::Matrix4<f64>,
    omega: f64,
) -> Result<nalgebra::SVD<f64, nalgebra::U4, nalgebra::U4>, ModeError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(ModeError::Root {
            omega,
            reason: "the boundary-condition matrix is not finite (omega^2 times hub.inertia, \
                     the rotor's inertia at the hub or a tip mass or inertia overflows)"
                .into(),
        });
    }
    if let Some(svd) = m.try_svd(false, true, SVD_EPS, SVD_ITERATIONS) {
        return Ok(svd);
    }
    let floor = 1e-150 * m.amax();
    let flushed = m.map(|v| if v.abs() < floor { 0.0 } else { v });
    flushed
        .try_svd(false, true, SVD_EPS, SVD_ITERATIONS)
        .ok_or_else(|| ModeError::Root {
            omega,
            reason: "the SVD of the boundary-condition matrix did not converge".into(),
        })
}

/// Convergence threshold of [`null_space_svd`]: nalgebra's own for `svd()` (`5 eps`), so a
/// converging SVD is bit for bit the one `svd()` gave.
const SVD_EPS: f64 = 5.0 * f64::EPSILON;

/// Iteration cap of [`null_space_svd`]: a 4 x 4 SVD converges in a few tens.
pub(crate) const SVD_ITERATIONS: usize = 1000;

/// Brent's method (Brent 1973, "zeroin") on a bracket `[a, b]` with `f(a) f(b) <= 0`, to
/// `|b - a| <= 4 eps |b|`. The one root refiner of the exact mode solvers ([`eb`], [`timoshenko`]).
pub(crate) fn brent(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 1e-300;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut pp, mut qq);
            if a == c {
                pp = 2.0 * m * s;
                qq = 1.0 - s;
            } else {
                let q0 = fa / fc;
                let r = fb / fc;
                pp = s * (2.0 * m * q0 * (q0 - r) - (b - a) * (r - 1.0));
                qq = (q0 - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if pp > 0.0 {
                qq = -qq;
            } else {
                pp = -pp;
            }
            if 2.0 * pp < (3.0 * m * qq - (tol * qq).abs()).min((e * qq).abs()) {
                e = d;
                d = pp / qq;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
    }
    b
}
