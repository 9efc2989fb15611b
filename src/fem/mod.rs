//! Independent finite-element models of the link, the oracle the exact mode solvers are
//! tested against (MODEL.md section 4).
//!
//! [`eb`]: Euler-Bernoulli Hermite cubic elements with consistent mass and the hub and tip
//! lumped terms.

pub mod eb;
pub mod timoshenko;

use crate::beam::{Link, Theory};
use crate::modes::{ModeError, ModeSet, PiecewiseShape, ShapePoint};

/// A finite-element mode shape on a uniform mesh of `displacement.len() - 1` elements: nodal
/// displacements `Phi(x_i)` (m) and rotations `Psi(x_i) = Phi'(x_i)`, already scaled to modal
/// mass `J`, interpolated by Hermite cubics (so `Psi = Phi'` inside each element).
#[derive(Clone, Debug, PartialEq)]
pub struct FemShape {
    /// Link length `L`, m; nodes at `x_i = i L / elements`.
    pub length: f64,
    /// Nodal displacements `Phi(x_i)`, m per unit modal coordinate.
    pub displacement: Vec<f64>,
    /// Nodal rotations `Phi'(x_i)`, per unit modal coordinate.
    pub rotation: Vec<f64>,
}

impl FemShape {
    /// Number of elements.
    pub fn elements(&self) -> usize {
        self.displacement.len().saturating_sub(1)
    }

    /// Evaluate at `x` (m, clamped to `[0, L]`) by Hermite cubic interpolation of the element
    /// holding `x`: `phi = Phi`, `dphi = psi = Phi'`, `dpsi = Phi''` (piecewise linear).
    pub fn eval(&self, x: f64) -> ShapePoint {
        let n = self.elements();
        if n == 0 {
            return ShapePoint::default();
        }
        let h = self.length / n as f64;
        let x = x.clamp(0.0, self.length);
        let e = ((x / h).floor() as usize).min(n - 1);
        let z = (x - e as f64 * h) / h;
        let (w0, t0) = (self.displacement[e], self.rotation[e]);
        let (w1, t1) = (self.displacement[e + 1], self.rotation[e + 1]);
        let (z2, z3) = (z * z, z * z * z);
        let phi = w0 * (1.0 - 3.0 * z2 + 2.0 * z3)
            + t0 * h * (z - 2.0 * z2 + z3)
            + w1 * (3.0 * z2 - 2.0 * z3)
            + t1 * h * (z3 - z2);
        let dphi = w0 * (6.0 * z2 - 6.0 * z) / h
            + t0 * (1.0 - 4.0 * z + 3.0 * z2)
            + w1 * (6.0 * z - 6.0 * z2) / h
            + t1 * (3.0 * z2 - 2.0 * z);
        let ddphi = w0 * (12.0 * z - 6.0) / (h * h)
            + t0 * (6.0 * z - 4.0) / h
            + w1 * (6.0 - 12.0 * z) / (h * h)
            + t1 * (6.0 * z - 2.0) / h;
        ShapePoint {
            phi,
            dphi,
            psi: dphi,
            dpsi: ddphi,
        }
    }
}

impl PiecewiseShape for FemShape {
    fn eval(&self, x: f64) -> ShapePoint {
        FemShape::eval(self, x)
    }

    /// `None`: the modal integrals of these shapes have always been taken across the element
    /// boundaries (their numbers are the reference of the cross-checks).
    fn aligned_elements(&self) -> Option<usize> {
        None
    }
}

/// Solve `count` flexible modes with `elements` finite elements, dispatching on the link's
/// theory. The mode layout is that of [`crate::modes::solve_exact`]: rigid mode first for a
/// pinned root with `joint_stiffness == 0`; `count + 1` modes with a joint spring; `count` for a
/// clamped root.
pub fn solve(
    link: &Link,
    count: usize,
    joint_stiffness: f64,
    elements: usize,
) -> Result<ModeSet, ModeError> {
    match link.theory {
        Theory::EulerBernoulli => eb::solve(link, count, joint_stiffness, elements),
        _ => timoshenko::solve(link, count, joint_stiffness, elements),
    }
}
