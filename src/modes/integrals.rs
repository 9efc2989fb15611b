//! Modal integrals of a [`ModeSet`] (MODEL.md section 3) by composite Gauss-Legendre quadrature,
//! for every [`ModeShape`] variant through [`ModeShape::eval`].
//!
//! Rule: 16-point Gauss-Legendre panels, at most half the shortest wavelength `pi / k_max` long,
//! `k_max = sqrt(max |s|)` the largest wavenumber of the characteristic quadratic at the highest
//! frequency of the set (module [`super::timoshenko`]). The error of an `n`-point rule on a panel
//! where the integrand (a product of two modes, wavenumber `<= 2 k_max`, times a polynomial of
//! degree `<= 2`) turns by `2 k_max h <= 2 pi` is below `(2 pi)^{2n} (n!)^4 / ((2n+1) ((2n)!)^3)`
//! `~ 1e-28` for `n = 16`: the integrals are exact to round-off. For piecewise shapes
//! ([`ModeShape::Piecewise`]) that ask for it ([`super::PiecewiseShape::aligned_elements`]: the
//! Timoshenko finite-element shapes, polynomials of degree 3) the panels are aligned with the
//! elements, where the rule is exact. Other piecewise shapes (the Euler-Bernoulli Hermite
//! elements) are integrated across their element boundaries and are only as accurate as that
//! allows.
//!
//! Indices run over all modes of the set, the rigid mode included.

use super::timoshenko::Field;
use super::{ModeSet, ModeShape, ShapePoint};
use crate::quadrature::composite;
use nalgebra::{DMatrix, DVector};

/// The shapes of a mode set tabulated at the quadrature nodes, and the integrals built on them.
#[derive(Clone, Debug)]
pub struct ModalIntegrals<'a> {
    set: &'a ModeSet,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    /// `values[i][k]`: mode `i` at node `k`.
    values: Vec<Vec<ShapePoint>>,
    /// Mode `i` at `x = 0` and `x = L`.
    ends: Vec<(ShapePoint, ShapePoint)>,
}

/// Number of panels of the default rule (module docs).
fn default_panels(set: &ModeSet) -> usize {
    let link = &set.link;
    let field = Field::of(link);
    let top = set.modes.iter().map(|m| m.omega).fold(0.0, f64::max);
    let k = if top > 0.0 {
        field.max_wavenumber(top)
    } else {
        0.0
    };
    let mut panels = (k * link.length / std::f64::consts::PI).ceil() as usize + 1;
    let elements = set
        .modes
        .iter()
        .filter_map(|m| match &m.shape {
            ModeShape::Piecewise(s) => s.aligned_elements(),
            _ => None,
        })
        .max();
    if let Some(e) = elements {
        panels = e * panels.div_ceil(e);
    }
    panels
}

impl<'a> ModalIntegrals<'a> {
    /// Tabulate with the default rule (module docs).
    pub fn new(set: &'a ModeSet) -> Self {
        Self::with_rule(set, default_panels(set), 16)
    }

    /// Tabulate with `panels` equal panels of `points` Gauss-Legendre nodes on `[0, L]`.
    pub fn with_rule(set: &'a ModeSet, panels: usize, points: usize) -> Self {
        let l = set.link.length;
        let (nodes, weights) = composite(0.0, l, panels.max(1), points.max(1));
        let values = set
            .modes
            .iter()
            .map(|m| nodes.iter().map(|&x| m.shape.eval(x)).collect())
            .collect();
        let ends = set
            .modes
            .iter()
            .map(|m| (m.shape.eval(0.0), m.shape.eval(l)))
            .collect();
        ModalIntegrals {
            set,
            nodes,
            weights,
            values,
            ends,
        }
    }

    /// Number of modes.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the set has no modes.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// `∫_0^L weight(x) f(mode i, x) g(mode j, x) dx` as a symmetric matrix.
    fn matrix(&self, integrand: impl Fn(f64, &ShapePoint, &ShapePoint) -> f64) -> DMatrix<f64> {
        let n = self.len();
        let mut m = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in i..n {
                let v: f64 = (0..self.nodes.len())
                    .map(|k| {
                        self.weights[k]
                            * integrand(self.nodes[k], &self.values[i][k], &self.values[j][k])
                    })
                    .sum();
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        m
    }

    /// The full mass inner product of modes `i` and `j` (MODEL.md section 1):
    /// `<i, j> = ∫ rho A Phi_i Phi_j + ∫ rho I Psi_i Psi_j + J_h Psi_i(0) Psi_j(0)
    ///  + M_p Phi_i(L) Phi_j(L) + J_p Psi_i(L) Psi_j(L)` (`rho I` only with rotary inertia);
    /// `J delta_ij` for a normalised set.
    pub fn inner_product(&self, i: usize, j: usize) -> f64 {
        let link = &self.set.link;
        let (mu, rho_i) = (link.mass_per_length(), link.rotary_inertia_per_length());
        let field: f64 = (0..self.nodes.len())
            .map(|k| {
                let (a, b) = (&self.values[i][k], &self.values[j][k]);
                self.weights[k] * (mu * a.phi * b.phi + rho_i * a.psi * b.psi)
            })
            .sum();
        let ((a0, al), (b0, bl)) = (self.ends[i], self.ends[j]);
        field
            + link.hub_inertia * a0.psi * b0.psi
            + link.tip_mass * al.phi * bl.phi
            + link.tip_inertia * al.psi * bl.psi
    }

    /// The matrix of [`Self::inner_product`] (`J I` for a normalised set).
    pub fn mass_matrix(&self) -> DMatrix<f64> {
        let n = self.len();
        DMatrix::from_fn(n, n, |i, j| self.inner_product(i, j))
    }

    /// The strain-energy matrix `∫ E I Psi_i' Psi_j' + ∫ kGA (Phi_i' - Psi_i)(Phi_j' - Psi_j)
    /// + c Psi_i(0) Psi_j(0)` (shear term only with shear deformation), MODEL.md section 1;
    /// `J diag(omega_i^2)` for a normalised set.
    pub fn stiffness_matrix(&self) -> DMatrix<f64> {
        let link = &self.set.link;
        let ei = link.flexural_rigidity();
        let kga = link.shear_rigidity();
        let shear = if kga.is_finite() { kga } else { 0.0 };
        let mut m = self
            .matrix(|_, a, b| ei * a.dpsi * b.dpsi + shear * (a.dphi - a.psi) * (b.dphi - b.psi));
        let c = self.set.joint_stiffness;
        for i in 0..self.len() {
            for j in 0..self.len() {
                m[(i, j)] += c * self.ends[i].0.psi * self.ends[j].0.psi;
            }
        }
        m
    }

    /// `∫_0^L Psi_i' Psi_j' dx` (Kelvin-Voigt damping, `H = K_D I` times it; MODEL.md section 3).
    pub fn curvature_matrix(&self) -> DMatrix<f64> {
        self.matrix(|_, a, b| a.dpsi * b.dpsi)
    }

    /// `∫_0^L Phi_i Phi_j dx` (air damping, `H = c_a` times it; MODEL.md section 3).
    pub fn displacement_matrix(&self) -> DMatrix<f64> {
        self.matrix(|_, a, b| a.phi * b.phi)
    }

    /// `∫_0^L rho A x Phi_i dx`.
    pub fn first_moment(&self) -> DVector<f64> {
        let mu = self.set.link.mass_per_length();
        DVector::from_fn(self.len(), |i, _| {
            (0..self.nodes.len())
                .map(|k| self.weights[k] * mu * self.nodes[k] * self.values[i][k].phi)
                .sum()
        })
    }

    /// The inertial coupling of the clamped hub (MODEL.md section 3):
    /// `r_i = ∫ rho A x Phi_i + ∫ rho I Psi_i + M_p L Phi_i(L) + J_p Psi_i(L)`;
    /// it is the inner product with the rigid mode `(x, 1)` less the hub term, so it vanishes
    /// for the flexible modes of a pinned link.
    pub fn coupling_vector(&self) -> DVector<f64> {
        let link = &self.set.link;
        let (mu, rho_i, l) = (
            link.mass_per_length(),
            link.rotary_inertia_per_length(),
            link.length,
        );
        DVector::from_fn(self.len(), |i, _| {
            let field: f64 = (0..self.nodes.len())
                .map(|k| {
                    let v = &self.values[i][k];
                    self.weights[k] * (mu * self.nodes[k] * v.phi + rho_i * v.psi)
                })
                .sum();
            let tip = self.ends[i].1;
            field + link.tip_mass * l * tip.phi + link.tip_inertia * tip.psi
        })
    }

    /// Centrifugal softening `(M_w)_ij = ∫ rho A Phi_i Phi_j dx + M_p Phi_i(L) Phi_j(L)`
    /// (MODEL.md section 3).
    pub fn centrifugal_matrix(&self) -> DMatrix<f64> {
        let link = &self.set.link;
        let mu = link.mass_per_length();
        let mut m = self.matrix(|_, a, b| mu * a.phi * b.phi);
        for i in 0..self.len() {
            for j in 0..self.len() {
                m[(i, j)] += link.tip_mass * self.ends[i].1.phi * self.ends[j].1.phi;
            }
        }
        m
    }

    /// Geometric stiffening `(K_g)_ij = ∫ P(x) Phi_i' Phi_j' dx` with the centrifugal tension per
    /// unit `eta'^2`, `P(x) = ∫_x^L rho A s ds + M_p L = rho A (L^2 - x^2)/2 + M_p L`
    /// (MODEL.md section 3).
    pub fn geometric_stiffness_matrix(&self) -> DMatrix<f64> {
        let link = &self.set.link;
        let (mu, l, mp) = (link.mass_per_length(), link.length, link.tip_mass);
        self.matrix(|x, a, b| (mu * (l * l - x * x) / 2.0 + mp * l) * a.dphi * b.dphi)
    }

    /// `M_e = M_w - K_g` (MODEL.md section 3).
    pub fn effective_centrifugal_matrix(&self) -> DMatrix<f64> {
        self.centrifugal_matrix() - self.geometric_stiffness_matrix()
    }
}
