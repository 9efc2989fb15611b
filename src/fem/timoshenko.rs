//! Timoshenko finite-element model of the link, the independent oracle of the exact solver
//! (MODEL.md section 4), usable for all four theories.
//!
//! # Element
//!
//! The interdependent interpolation element (IIE; Reddy 1997, "On locking-free shear deformable
//! beam finite elements", CMAME 149; Friedman and Kosmatka 1993, Comput. Struct. 47): on an
//! element of length `h`, local coordinate `xi in [0, h]`, the static homogeneous solution of the
//! Timoshenko equations with `eps = E I / kGA`,
//! ```text
//! psi(xi) = a1 + a2 xi + a3 xi^2,   w(xi) = a0 + a1 xi + a2 xi^2/2 + a3 (xi^3/3 - 2 eps xi),
//! ```
//! so `w' - psi = -2 eps a3`, fitted to the nodal values `(w, psi)` at both ends. It is exact for
//! the static beam (no shear locking), and reduces to the Hermite cubic with `psi = w'` when
//! `eps = 0` (Rayleigh and Euler-Bernoulli). Element matrices (exact Gauss-Legendre, 4 points):
//! ```text
//! k_e = ∫ E I psi'^T psi' + kGA (w' - psi)^T (w' - psi) dxi    (the shear term is 4 E I eps h a3^2)
//! m_e = ∫ rho A w^T w + rho I psi^T psi dxi                       (consistent mass, rotary inertia)
//! ```
//! with `rho I` and `eps` zero for the theories without rotary inertia or shear. The hub and tip
//! are lumped: `+c` on `K` and `+J_h` on `M` at `psi(0)`, `+M_p` at `w(L)`, `+J_p` at `psi(L)`;
//! `w(0) = 0` always, `psi(0) = 0` for a clamped root. Being a Rayleigh-Ritz model, its
//! frequencies are upper bounds of the exact ones. They converge as `h^4` without shear
//! deformation (the Hermite cubic) but only as `h^2` with it: the element's shear strain
//! `w' - psi = -2 eps a3` is constant on each element, while inertia loading makes the true
//! shear strain vary (measured orders 2.00 and 4.00 in `tests/modes_timoshenko.rs`).
//!
//! The eigenvalue count below `omega` is the inertia of `K - omega^2 M` (Sylvester): the number
//! of negative pivots of its banded `L D L^T` factorisation.

use super::{lowest_modes, BandCholesky};
use crate::beam::{Link, RootBoundary};
use crate::modes::timoshenko::sign_convention;
use crate::modes::{Method, Mode, ModeError, ModeSet, ModeShape, PiecewiseShape, ShapePoint};
use crate::quadrature::gauss_legendre;
#[cfg(test)]
use nalgebra::DMatrix;
use nalgebra::{Matrix4, RowVector4};

/// Most elements of the eigen-solution ([`solve`]: banded Cholesky and Lanczos, `O(elements m^2)`
/// for `m` Lanczos steps, memory `O(elements m)`).
pub const MAX_DENSE_ELEMENTS: usize = 2000;
/// Most elements of the banded count ([`count_below`]; memory and work grow as `elements`).
pub const MAX_COUNT_ELEMENTS: usize = 2_000_000;

/// Half bandwidth of the assembled matrices (two freedoms per node, two nodes per element).
const BAND: usize = 3;

/// One IIE element: the map from nodal freedoms `[w1, psi1, w2, psi2]` to the coefficients
/// `a0..a3`, and the element matrices.
#[derive(Clone, Debug)]
struct Element {
    h: f64,
    eps: f64,
    coeff: Matrix4<f64>,
    stiffness: Matrix4<f64>,
    mass: Matrix4<f64>,
}

/// Coefficient rows of `w`, `w'`, `psi`, `psi'` at local `xi` (in terms of `a0..a3`).
fn rows(xi: f64, eps: f64) -> [RowVector4<f64>; 4] {
    [
        RowVector4::new(1.0, xi, xi * xi / 2.0, xi.powi(3) / 3.0 - 2.0 * eps * xi),
        RowVector4::new(0.0, 1.0, xi, xi * xi - 2.0 * eps),
        RowVector4::new(0.0, 1.0, xi, xi * xi),
        RowVector4::new(0.0, 0.0, 1.0, 2.0 * xi),
    ]
}

impl Element {
    fn new(link: &Link, h: f64) -> Self {
        let ei = link.flexural_rigidity();
        let kga = link.shear_rigidity();
        let eps = if kga.is_finite() { ei / kga } else { 0.0 };
        let mu = link.mass_per_length();
        let rho_i = link.rotary_inertia_per_length();
        let end = rows(h, eps);
        let p = Matrix4::from_rows(&[
            RowVector4::new(1.0, 0.0, 0.0, 0.0),
            RowVector4::new(0.0, 1.0, 0.0, 0.0),
            end[0],
            end[2],
        ]);
        let coeff = p
            .try_inverse()
            .expect("IIE coefficient matrix is invertible (det h^4/6 + 2 eps h^2)");
        let (xg, wg) = gauss_legendre(4);
        let mut ka = Matrix4::zeros();
        let mut ma = Matrix4::zeros();
        for (x, w) in xg.iter().zip(&wg) {
            let xi = 0.5 * h * (1.0 + x);
            let wt = 0.5 * h * w;
            let r = rows(xi, eps);
            ka += r[3].transpose() * r[3] * (wt * ei);
            ma += r[0].transpose() * r[0] * (wt * mu) + r[2].transpose() * r[2] * (wt * rho_i);
        }
        ka[(3, 3)] += 4.0 * ei * eps * h;
        Element {
            h,
            eps,
            coeff,
            stiffness: coeff.transpose() * ka * coeff,
            mass: coeff.transpose() * ma * coeff,
        }
    }
}

/// Symmetric banded matrix, upper band stored: `band[i][k] = A[i][i + k]`.
#[derive(Clone, Debug)]
struct Banded {
    band: Vec<[f64; BAND + 1]>,
}

impl Banded {
    fn zeros(n: usize) -> Self {
        Banded {
            band: vec![[0.0; BAND + 1]; n],
        }
    }
    fn n(&self) -> usize {
        self.band.len()
    }
    fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.band[i][j - i] += v;
    }
    fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        if j - i > BAND {
            0.0
        } else {
            self.band[i][j - i]
        }
    }
    #[cfg(test)]
    fn to_dense(&self) -> DMatrix<f64> {
        let n = self.n();
        DMatrix::from_fn(n, n, |i, j| {
            if i.abs_diff(j) <= BAND {
                self.get(i, j)
            } else {
                0.0
            }
        })
    }
}

/// The assembled model: stiffness and mass on the free freedoms.
struct Model {
    element: Element,
    elements: usize,
    /// Global freedom (`2 node + {0: w, 1: psi}`) of each free freedom.
    free: Vec<usize>,
    stiffness: Banded,
    mass: Banded,
}

fn validate(
    link: &Link,
    joint_stiffness: f64,
    elements: usize,
    limit: usize,
) -> Result<(), ModeError> {
    if elements == 0 || elements > limit {
        return Err(ModeError::Elements {
            model: "this use of the Timoshenko FE model",
            max: limit,
            elements,
        });
    }
    let values = [
        link.length,
        link.density,
        link.youngs_modulus,
        link.area,
        link.second_moment,
    ];
    if values.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(ModeError::Parameters(
            "length, density, E, A and I must be positive and finite",
        ));
    }
    if link.theory.has_shear()
        && !(link.shear_rigidity() > 0.0 && link.shear_rigidity().is_finite())
    {
        return Err(ModeError::Parameters("k G A must be positive and finite"));
    }
    let lumped = [
        link.hub_inertia,
        link.tip_mass,
        link.tip_inertia,
        joint_stiffness,
    ];
    if lumped.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(ModeError::Parameters(
            "hub inertia, tip mass, tip inertia and joint stiffness must be non-negative",
        ));
    }
    Ok(())
}

impl Model {
    fn new(link: &Link, joint_stiffness: f64, elements: usize) -> Self {
        let element = Element::new(link, link.length / elements as f64);
        let dofs = 2 * (elements + 1);
        let first = match link.root {
            RootBoundary::Pinned => 1,
            RootBoundary::Clamped => 2,
        };
        let free: Vec<usize> = (first..dofs).collect();
        let index = |g: usize| g.checked_sub(first);
        let mut stiffness = Banded::zeros(free.len());
        let mut mass = Banded::zeros(free.len());
        for e in 0..elements {
            for a in 0..4 {
                let Some(i) = index(2 * e + a) else { continue };
                for b in 0..4 {
                    let Some(j) = index(2 * e + b) else { continue };
                    if i <= j {
                        stiffness.add(i, j, element.stiffness[(a, b)]);
                        mass.add(i, j, element.mass[(a, b)]);
                    }
                }
            }
        }
        if let Some(i) = index(1) {
            stiffness.add(i, i, joint_stiffness);
            mass.add(i, i, link.hub_inertia);
        }
        let (wl, psil) = (dofs - 2 - first, dofs - 1 - first);
        mass.add(wl, wl, link.tip_mass);
        mass.add(psil, psil, link.tip_inertia);
        Model {
            element,
            elements,
            free,
            stiffness,
            mass,
        }
    }

    /// Negative pivots of `K - sigma M` by banded `L D L^T` without pivoting.
    fn inertia_below(&self, sigma: f64) -> usize {
        let n = self.stiffness.n();
        let a = |i: usize, j: usize| self.stiffness.get(i, j) - sigma * self.mass.get(i, j);
        // l[j][k] = L[j][j - 1 - k] for k < BAND.
        let mut l = vec![[0.0; BAND]; n];
        let mut d = vec![0.0; n];
        let mut negative = 0;
        for i in 0..n {
            let mut di = a(i, i);
            for k in i.saturating_sub(BAND)..i {
                let lik = l[i][i - 1 - k];
                di -= lik * lik * d[k];
            }
            if di == 0.0 {
                di = f64::EPSILON * a(i, i).abs().max(f64::MIN_POSITIVE);
            }
            d[i] = di;
            if di < 0.0 {
                negative += 1;
            }
            for j in (i + 1)..(i + 1 + BAND).min(n) {
                let mut v = a(j, i);
                for k in j.saturating_sub(BAND)..i {
                    v -= l[j][j - 1 - k] * l[i][i - 1 - k] * d[k];
                }
                l[j][j - 1 - i] = v / di;
            }
        }
        negative
    }
}

/// A finite-element mode shape: nodal `(w, psi)` with the IIE interpolation, scaled to modal
/// mass `J`.
#[derive(Clone, Debug)]
pub struct TimoshenkoFemShape {
    h: f64,
    eps: f64,
    coeff: Matrix4<f64>,
    /// `[w_0, psi_0, w_1, psi_1, ...]`, constrained freedoms zero.
    nodal: Vec<f64>,
}

impl TimoshenkoFemShape {
    /// Evaluate at `x` (m).
    pub fn eval(&self, x: f64) -> ShapePoint {
        let elements = self.elements();
        let e = ((x / self.h).floor().max(0.0) as usize).min(elements - 1);
        let xi = x - e as f64 * self.h;
        let d = nalgebra::Vector4::from_column_slice(&self.nodal[2 * e..2 * e + 4]);
        let a = self.coeff * d;
        let r = rows(xi, self.eps);
        ShapePoint {
            phi: (r[0] * a)[0],
            dphi: (r[1] * a)[0],
            psi: (r[2] * a)[0],
            dpsi: (r[3] * a)[0],
        }
    }

    /// Number of elements (the shape is a polynomial on each of them).
    pub fn elements(&self) -> usize {
        self.nodal.len() / 2 - 1
    }

    /// Nodal values `[w_0, psi_0, w_1, psi_1, ...]`.
    pub fn nodal(&self) -> &[f64] {
        &self.nodal
    }
}

impl PiecewiseShape for TimoshenkoFemShape {
    fn eval(&self, x: f64) -> ShapePoint {
        TimoshenkoFemShape::eval(self, x)
    }

    /// The elements: the shape is a cubic on each, where the Gauss-Legendre panels are exact.
    fn aligned_elements(&self) -> Option<usize> {
        Some(self.elements())
    }
}

/// Number of FE natural frequencies strictly below `omega` (rad/s), the rigid mode included:
/// the number of negative eigenvalues of `K - omega^2 M` (Sylvester's law of inertia).
pub fn count_below(
    link: &Link,
    joint_stiffness: f64,
    elements: usize,
    omega: f64,
) -> Result<usize, ModeError> {
    validate(link, joint_stiffness, elements, MAX_COUNT_ELEMENTS)?;
    Ok(Model::new(link, joint_stiffness, elements).inertia_below(omega * omega))
}

/// Solve `count` flexible modes with `elements` IIE elements (same layout as
/// [`crate::modes::timoshenko::solve`]: pinned with a free joint gives the rigid mode first, a
/// pinned root with a spring `count + 1` modes). Generalised symmetric eigenproblem
/// `K x = omega^2 M x` by shift-invert Cholesky reduction, shapes scaled to modal mass `J`.
pub fn solve(
    link: &Link,
    count: usize,
    joint_stiffness: f64,
    elements: usize,
) -> Result<ModeSet, ModeError> {
    validate(link, joint_stiffness, elements, MAX_DENSE_ELEMENTS)?;
    let model = Model::new(link, joint_stiffness, elements);
    let rigid = link.root == RootBoundary::Pinned && joint_stiffness == 0.0;
    let wanted = match link.root {
        RootBoundary::Pinned => count.saturating_add(1),
        RootBoundary::Clamped => count,
    };
    let n = model.free.len();
    if wanted > n {
        return Err(ModeError::TooFewFreedoms {
            wanted,
            model: "an FE model",
            freedoms: n,
            unit: "freedoms",
        });
    }
    // Shift-invert: with sigma > 0, A = K + sigma M is positive definite; the eigenvalues
    // nu = 1 / (omega^2 + sigma) of C = L^-1 M L^-T (A = L L^T) are largest for the lowest
    // modes, which Lanczos (`fem::lowest_modes`) gets to round-off relative to nu_max, instead
    // of to eps omega_max^2 (the FE model's top eigenvalue grows as elements^4).
    let sigma = link.flexural_rigidity() / (link.mass_per_length() * link.length.powi(4));
    let chol = BandCholesky::new(
        |i, j| model.stiffness.get(i, j) + sigma * model.mass.get(i, j),
        n,
        BAND,
    )
    .ok_or(ModeError::Factorisation(
        "FE matrix K + sigma M is not positive definite",
    ))?;
    let (nus, vectors) = lowest_modes(&chol, |i, j| model.mass.get(i, j), wanted);
    let modal_mass = link.modal_mass();
    let dofs = 2 * (model.elements + 1);
    let mut modes = Vec::with_capacity(wanted);
    for (rank, (&nu, x)) in nus.iter().zip(&vectors).enumerate() {
        if rigid && rank == 0 {
            modes.push(Mode {
                omega: 0.0,
                lambda: 0.0,
                shape: ModeShape::Rigid { scale: 1.0 },
            });
            continue;
        }
        // x = L^-T y has x^T M x = y^T C y = nu: divide by sqrt(nu) for unit mass.
        let v: Vec<f64> = x.iter().map(|xi| xi / nu.sqrt()).collect();
        let mut nodal = vec![0.0; dofs];
        for (i, &g) in model.free.iter().enumerate() {
            nodal[g] = v[i];
        }
        let mut shape = TimoshenkoFemShape {
            h: model.element.h,
            eps: model.element.eps,
            coeff: model.element.coeff,
            nodal,
        };
        let sign = sign_convention(
            link.root,
            link.length,
            shape.eval(0.0),
            shape.eval(link.length),
        );
        let scale = sign * modal_mass.sqrt();
        for value in &mut shape.nodal {
            *value *= scale;
        }
        let omega = (1.0 / nu - sigma).max(0.0).sqrt();
        modes.push(Mode {
            omega,
            lambda: link.lambda_of_omega(omega),
            shape: ModeShape::Piecewise(std::sync::Arc::new(shape)),
        });
    }
    Ok(ModeSet {
        link: link.clone(),
        joint_stiffness,
        modes,
        modal_mass,
        method: Method::Fem,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::Theory;

    fn link(theory: Theory) -> Link {
        Link {
            length: 1.0,
            density: 1.0,
            youngs_modulus: 1.0,
            area: 1.0,
            second_moment: 0.01,
            shear_modulus: 0.3,
            shear_coefficient: 1.0,
            theory,
            hub_inertia: 0.2,
            tip_mass: 0.3,
            tip_inertia: 0.01,
            root: RootBoundary::Pinned,
        }
    }

    #[test]
    fn static_cantilever_tip_deflection_is_exact() {
        // The IIE is exact in statics: tip load P on a cantilever gives
        // w(L) = P L^3 / (3 E I) + P L / kGA with a single element.
        let mut l = link(Theory::Timoshenko);
        l.root = RootBoundary::Clamped;
        let m = Model::new(&l, 0.0, 1);
        let k = m.stiffness.to_dense();
        let f = nalgebra::DVector::from_vec(vec![1.0, 0.0]);
        let u = k.lu().solve(&f).unwrap();
        let exact = 1.0 / (3.0 * l.flexural_rigidity()) + 1.0 / l.shear_rigidity();
        assert!((u[0] - exact).abs() < 1e-13 * exact);
    }

    #[test]
    fn rigid_mode_has_no_strain_energy() {
        // w = x, psi = 1 is in the element space and strain free.
        let l = link(Theory::Shear);
        let m = Model::new(&l, 0.0, 3);
        let k = m.stiffness.to_dense();
        let v = nalgebra::DVector::from_fn(m.free.len(), |i, _| {
            let g = m.free[i];
            if g.is_multiple_of(2) {
                (g / 2) as f64 / 3.0
            } else {
                1.0
            }
        });
        assert!((&k * &v).amax() < 1e-12 * k.amax());
    }

    #[test]
    fn banded_inertia_matches_dense() {
        let l = link(Theory::Timoshenko);
        let m = Model::new(&l, 0.5, 6);
        let (k, mm) = (m.stiffness.to_dense(), m.mass.to_dense());
        for &sigma in &[0.1, 3.0, 50.0, 900.0, 1e4] {
            let a = &k - &mm * sigma;
            let dense = a
                .symmetric_eigenvalues()
                .iter()
                .filter(|&&e| e < 0.0)
                .count();
            assert_eq!(dense, m.inertia_below(sigma), "sigma {sigma}");
        }
    }
}
