//! Exact modes of the Rayleigh, shear and Timoshenko links (MODEL.md section 1), both spectra,
//! pinned hub (inertia `J_h`, joint spring `c`) or clamped hub, tip mass `M_p` and inertia `J_p`.
//! The Euler-Bernoulli link is the limit `rho I = 0`, `kGA = inf` and is solved too (tests).
//!
//! # Field solutions
//!
//! With `g = 1/kGA` (0 without shear) the free vibration at `omega` obeys (MODEL.md section 1)
//! `kGA (w'' - psi') + rho A omega^2 w = 0`, `E I psi'' + kGA (w' - psi) + rho I omega^2 psi = 0`,
//! and `e^{rx}` solutions have `s = r^2` a root of
//! `E I s^2 + omega^2 (rho I + rho A E I g) s + rho A omega^2 (rho I omega^2 g - 1) = 0`
//! (the MODEL.md quartic divided by `kGA`). Its discriminant
//! `omega^4 (rho I - rho A E I g)^2 + 4 E I rho A omega^2` is positive, so the roots are real and
//! distinct: `s_1 < 0` always, `s_2 > 0` below the cut-off `omega_c = sqrt(kGA / (rho I))`,
//! `s_2 = 0` at it and `s_2 < 0` above it (the second spectrum).
//!
//! For each root `s` the basis uses the entire functions `C(x) = cosh(sqrt(s) x)` (`cos` for
//! `s < 0`) and `S(x) = sinh(sqrt(s) x)/sqrt(s)` (`sin(..)/sqrt(-s)`), `C' = s S`, `S' = C`,
//! which stay independent through `s = 0` (`C = 1`, `S = x`). With `q = rho A omega^2 g` and
//! `p = s + q`:
//! - `A(s)`: `w = s S`, `psi = p C`;
//! - `B(s)`: `w = C`, `psi = p S`.
//!
//! `p` solves `E I p^2 + (rho I omega^2 - E I q) p - rho A omega^2 = 0` (substitute `s = p - q`),
//! so `p_1 < 0 < p_2` never vanish, and is computed from that quadratic (not as `s + q`, which
//! cancels for the shear branch at high frequency). At the cut-off `A = (0, q)`, `B = (1, q x)`:
//! independent, so the determinant has no invented root there. When `b = sqrt(s_2)` makes `b L > 1` the pair `A(s_2), B(s_2)` is replaced by the scaled
//! exponentials `E+ = (b, s + q) e^{b (x - L)}`, `E- = (-b, s + q) e^{-b x}`, bounded on `[0, L]`
//! for any `b`. Since `[A, B] = [E+, E-] M` with `det M = -e^{bL}/(2b) < 0`, the determinant in
//! the exponential basis is negated to keep one sign convention (the positive factor is dropped).
//!
//! # Frequency equation
//!
//! The 4x4 matrix of the boundary conditions acting on the basis coefficients, rows:
//! `w(0) = 0`; pinned `E I psi'(0) - (c - omega^2 J_h) psi(0) = 0` or clamped `psi(0) = 0`;
//! `E I psi'(L) - omega^2 J_p psi(L) = 0`; `V(L) - omega^2 M_p w(L) = 0` with the shear force
//! `V = kGA (w' - psi) = -rho A omega^2 u` on each fundamental solution (`w' - psi = -q u`,
//! `u = C` for `A`, `S` for `B`), which holds in the limit `kGA -> inf` too and equals the
//! Rayleigh/EB `V = -E I w''' - rho I omega^2 w'` (= `-(E I psi'' + rho I omega^2 psi)`). Each
//! row is divided by its largest entry. Mode shapes: the null vector (SVD, columns equilibrated,
//! then the best of the three-condition solutions, see `refine_null_vector`).
//!
//! # Root count (Wittrick-Williams)
//!
//! Roots are isolated by the number `N(omega)` of natural frequencies below `omega`, computed by
//! the Wittrick-Williams algorithm: `N = J_0 + s{K(omega)}`, `K` the exact dynamic stiffness of
//! the link with the hub and tip terms, reduced to the free end freedoms, `s{}` its number of
//! negative eigenvalues, and `J_0` the count of the link with both ends clamped. `J_0` follows by
//! halving: a clamped-clamped piece of length `h` is two pieces of length `h/2` joined at a node,
//! `J_0(h) = 2 J_0(h/2) + s{K_22(h/2) + K_11(h/2)}`, down to pieces short enough to have no
//! frequency below `omega`: Poincare's inequality `∫ f^2 <= (h/pi)^2 ∫ f'^2` for `w`, `psi` and
//! `w' = (w' - psi) + psi` bounds their Rayleigh quotient below by `1/max(a, b)` with
//! `a = ((h/pi)^2 rho I + 2 rho A (h/pi)^4) / (E I)`, `b = 2 rho A (h/pi)^2 / kGA`.
//! Every interval with one root is refined by Brent's method on the determinant to full precision.

use super::{Method, Mode, ModeError, ModeSet, ModeShape, ShapePoint};
use crate::beam::{Link, RootBoundary};
use crate::quadrature::gauss_legendre;
use nalgebra::{Matrix2, Matrix3, Matrix4};

/// Field constants of a uniform link, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Field {
    /// `rho A`, kg/m.
    pub mu: f64,
    /// `E I`, N m^2.
    pub ei: f64,
    /// `rho I`, kg m (0 without rotary inertia).
    pub rho_i: f64,
    /// `1 / kGA`, 1/N (0 without shear deformation).
    pub g: f64,
    /// Span, m.
    pub length: f64,
}

/// The two roots `s = r^2` of the characteristic quadratic at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Roots {
    /// `s_1 < 0` (oscillatory branch).
    pub s1: f64,
    /// `s_2`: positive below the cut-off, negative above.
    pub s2: f64,
    /// `p_1 = s_1 + q < 0`, `q = rho A omega^2 / kGA`.
    pub p1: f64,
    /// `p_2 = s_2 + q > 0`.
    pub p2: f64,
}

impl Field {
    pub(crate) fn of(link: &Link) -> Self {
        let kga = link.shear_rigidity();
        Field {
            mu: link.mass_per_length(),
            ei: link.flexural_rigidity(),
            rho_i: link.rotary_inertia_per_length(),
            g: if kga.is_finite() { 1.0 / kga } else { 0.0 },
            length: link.length,
        }
    }

    fn with_length(self, length: f64) -> Self {
        Field { length, ..self }
    }

    /// Roots of `E I s^2 + omega^2 (rho I + rho A E I g) s + rho A omega^2 (rho I omega^2 g - 1)`,
    /// the larger one by Vieta's product so that it is accurate through the cut-off; and the
    /// shifted roots `p = s + q` from their own quadratic (substitute `s = p - q`):
    /// `E I p^2 + (rho I omega^2 - E I q) p - rho A omega^2 = 0`, whose roots have product
    /// `-rho A omega^2 / (E I) < 0`, so `p_1 < 0 < p_2`, free of the cancellation in `s + q`
    /// (severe for the shear branch at high frequency, where `s_1 -> -q`).
    pub(crate) fn roots(&self, omega: f64) -> Roots {
        let w2 = omega * omega;
        let b = w2 * (self.rho_i + self.mu * self.ei * self.g);
        let c = self.mu * w2 * (self.rho_i * w2 * self.g - 1.0);
        let d = w2 * w2 * (self.rho_i - self.mu * self.ei * self.g).powi(2)
            + 4.0 * self.ei * self.mu * w2;
        let s1 = -(b + d.sqrt()) / (2.0 * self.ei);
        let s2 = c / (self.ei * s1);
        let q = self.mu * w2 * self.g;
        let bp = self.rho_i * w2 - self.ei * q;
        let dp = (bp * bp + 4.0 * self.ei * self.mu * w2).sqrt();
        let prod = -self.mu * w2 / self.ei;
        let (p1, p2) = if bp >= 0.0 {
            let p1 = -(bp + dp) / (2.0 * self.ei);
            (p1, prod / p1)
        } else {
            let p2 = (dp - bp) / (2.0 * self.ei);
            (prod / p2, p2)
        };
        Roots { s1, s2, p1, p2 }
    }

    /// Largest wavenumber `sqrt(max |s|)` at `omega`, 1/m (sets quadrature panels).
    pub(crate) fn max_wavenumber(&self, omega: f64) -> f64 {
        let r = self.roots(omega);
        r.s1.abs().max(r.s2.abs()).sqrt()
    }

    /// Lower bound `1/max(a, b)` on `omega^2` of a clamped-clamped piece of length `h`.
    fn clamped_bound(&self, h: f64) -> f64 {
        let t = (h / std::f64::consts::PI).powi(2);
        let a = (t * self.rho_i + 2.0 * self.mu * t * t) / self.ei;
        let b = 2.0 * self.mu * t * self.g;
        1.0 / a.max(b)
    }
}

/// `(C(x), S(x))` for the root `s` (series for `|s x^2| < 1e-2`, error below `z^7/14!`).
fn cs(s: f64, x: f64) -> (f64, f64) {
    let z = s * x * x;
    if z.abs() < 1e-2 {
        let c = 1.0
            + z / 2.0
                * (1.0
                    + z / 12.0
                        * (1.0
                            + z / 30.0 * (1.0 + z / 56.0 * (1.0 + z / 90.0 * (1.0 + z / 132.0)))));
        let sf = x
            * (1.0
                + z / 6.0
                    * (1.0
                        + z / 20.0
                            * (1.0
                                + z / 42.0
                                    * (1.0 + z / 72.0 * (1.0 + z / 110.0 * (1.0 + z / 156.0))))));
        (c, sf)
    } else if s > 0.0 {
        let b = s.sqrt();
        ((b * x).cosh(), (b * x).sinh() / b)
    } else {
        let a = (-s).sqrt();
        ((a * x).cos(), (a * x).sin() / a)
    }
}

/// One fundamental solution (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    A,
    B,
    Plus,
    Minus,
}

/// `[w, w', psi, psi', psi'', u]` of the fundamental solution `kind` for root `s` (`p = s + q`)
/// at `x`, with the shear force `V = kGA (w' - psi) = -rho A omega^2 u`: `w' - psi = -q u` for
/// every kind (`u = C, S, e^{b(x-L)}, e^{-bx}`), and `kGA q = rho A omega^2`, also in the limit
/// `kGA -> inf`. (Equivalently `V = -(E I psi'' + rho I omega^2 psi)`, since
/// `p (E I s + rho I omega^2) = rho A omega^2` by the quadratic for `p`; this form avoids the
/// cancellation in `E I s + rho I omega^2`.) `span` is where the growing exponential is 1.
fn column(kind: Kind, s: f64, p: f64, x: f64, span: f64) -> [f64; 6] {
    match kind {
        Kind::A => {
            let (c, sf) = cs(s, x);
            [s * sf, s * c, p * c, p * s * sf, p * s * c, c]
        }
        Kind::B => {
            let (c, sf) = cs(s, x);
            [c, s * sf, p * sf, p * c, p * s * sf, sf]
        }
        Kind::Plus => {
            let b = s.sqrt();
            let e = (b * (x - span)).exp();
            [b * e, s * e, p * e, p * b * e, p * s * e, e]
        }
        Kind::Minus => {
            let b = s.sqrt();
            let e = (-b * x).exp();
            [-b * e, s * e, p * e, -p * b * e, p * s * e, e]
        }
    }
}

/// Whether the exponential basis is used for a span at these roots.
fn exponential(r: &Roots, span: f64) -> bool {
    r.s2 > 0.0 && r.s2.sqrt() * span > 1.0
}

/// The four fundamental solutions as `(kind, s, p)`.
fn basis(r: &Roots, exp: bool) -> [(Kind, f64, f64); 4] {
    let (a, b) = if exp {
        (Kind::Plus, Kind::Minus)
    } else {
        (Kind::A, Kind::B)
    };
    [
        (Kind::A, r.s1, r.p1),
        (Kind::B, r.s1, r.p1),
        (a, r.s2, r.p2),
        (b, r.s2, r.p2),
    ]
}

/// The boundary-value problem: field, root condition, hub, tip and joint spring.
#[derive(Clone, Copy, Debug)]
struct Problem {
    field: Field,
    root: RootBoundary,
    hub_inertia: f64,
    tip_mass: f64,
    tip_inertia: f64,
    joint_stiffness: f64,
}

impl Problem {
    fn of(link: &Link, joint_stiffness: f64) -> Self {
        Problem {
            field: Field::of(link),
            root: link.root,
            hub_inertia: link.hub_inertia,
            tip_mass: link.tip_mass,
            tip_inertia: link.tip_inertia,
            joint_stiffness,
        }
    }

    /// Boundary-condition matrix, rows scaled to unit largest entry (module docs).
    fn bc_matrix(&self, omega: f64, exp: bool) -> Matrix4<f64> {
        let f = &self.field;
        let l = f.length;
        let w2 = omega * omega;
        let r = f.roots(omega);
        let mut m = Matrix4::zeros();
        for (j, &(kind, s, p)) in basis(&r, exp).iter().enumerate() {
            let y0 = column(kind, s, p, 0.0, l);
            let yl = column(kind, s, p, l, l);
            m[(0, j)] = y0[0];
            m[(1, j)] = match self.root {
                RootBoundary::Pinned => {
                    f.ei * y0[3] - (self.joint_stiffness - w2 * self.hub_inertia) * y0[2]
                }
                RootBoundary::Clamped => y0[2],
            };
            m[(2, j)] = f.ei * yl[3] - w2 * self.tip_inertia * yl[2];
            let v = -f.mu * w2 * yl[5];
            m[(3, j)] = v - w2 * self.tip_mass * yl[0];
        }
        for i in 0..4 {
            let big = m.row(i).amax();
            if big > 0.0 {
                m.row_mut(i).scale_mut(1.0 / big);
            }
        }
        m
    }

    /// Frequency determinant in the given basis, with the sign convention of the `C, S` basis.
    fn determinant(&self, omega: f64, exp: bool) -> f64 {
        let d = self.bc_matrix(omega, exp).determinant();
        if exp {
            -d
        } else {
            d
        }
    }

    /// Number of natural frequencies strictly below `omega` (Wittrick-Williams, module docs);
    /// `None` if `omega` is a clamped-clamped frequency of one of the pieces.
    fn count_below(&self, omega: f64) -> Option<usize> {
        let f = &self.field;
        let w2 = omega * omega;
        let mut h = f.length;
        let mut levels = 0;
        while w2 >= f.clamped_bound(h) {
            h *= 0.5;
            levels += 1;
            if levels > 200 {
                return None;
            }
        }
        let mut j0 = 0usize;
        for _ in 0..levels {
            let k = member_stiffness(&f.with_length(h), omega)?;
            let mid = Matrix2::new(
                k[(2, 2)] + k[(0, 0)],
                k[(2, 3)] + k[(0, 1)],
                k[(3, 2)] + k[(1, 0)],
                k[(3, 3)] + k[(1, 1)],
            );
            j0 = 2 * j0 + negative_eigenvalues2(mid)?;
            h *= 2.0;
        }
        let mut k = member_stiffness(f, omega)?;
        k[(2, 2)] -= w2 * self.tip_mass;
        k[(3, 3)] -= w2 * self.tip_inertia;
        let s = match self.root {
            RootBoundary::Pinned => {
                k[(1, 1)] += self.joint_stiffness - w2 * self.hub_inertia;
                negative_eigenvalues3(k.fixed_view::<3, 3>(1, 1).into_owned())?
            }
            RootBoundary::Clamped => {
                negative_eigenvalues2(k.fixed_view::<2, 2>(2, 2).into_owned())?
            }
        };
        Some(j0 + s)
    }
}

/// Exact dynamic stiffness of a uniform piece (span `field.length`): end forces
/// `[-V(0), -M(0), V(h), M(h)]` (`M = E I psi'`) against end displacements
/// `[w(0), psi(0), w(h), psi(h)]`, `K = F D^-1`, symmetrised.
fn member_stiffness(field: &Field, omega: f64) -> Option<Matrix4<f64>> {
    let h = field.length;
    let w2 = omega * omega;
    let r = field.roots(omega);
    let exp = exponential(&r, h);
    let mut d = Matrix4::zeros();
    let mut fm = Matrix4::zeros();
    for (j, &(kind, s, p)) in basis(&r, exp).iter().enumerate() {
        let y0 = column(kind, s, p, 0.0, h);
        let yh = column(kind, s, p, h, h);
        d[(0, j)] = y0[0];
        d[(1, j)] = y0[2];
        d[(2, j)] = yh[0];
        d[(3, j)] = yh[2];
        let v = |y: &[f64; 6]| -field.mu * w2 * y[5];
        fm[(0, j)] = -v(&y0);
        fm[(1, j)] = -field.ei * y0[3];
        fm[(2, j)] = v(&yh);
        fm[(3, j)] = field.ei * yh[3];
    }
    // K = F D^-1  <=>  D^T K^T = F^T.
    let kt = d.transpose().lu().solve(&fm.transpose())?;
    if !kt.iter().all(|v| v.is_finite()) {
        return None;
    }
    let k = kt.transpose();
    Some((k + k.transpose()) * 0.5)
}

/// Congruence by `diag(1/sqrt|K_ii|)` keeps the inertia (Sylvester) and balances the units.
fn jacobi_scale<const N: usize>(m: &mut nalgebra::SMatrix<f64, N, N>) {
    let sc: [f64; N] = std::array::from_fn(|i| {
        let d = m[(i, i)].abs();
        if d > 0.0 {
            1.0 / d.sqrt()
        } else {
            1.0
        }
    });
    for i in 0..N {
        for j in 0..N {
            m[(i, j)] *= sc[i] * sc[j];
        }
    }
}

/// Number of negative eigenvalues; `None` for a matrix with a non-finite entry (an overflow of
/// `omega^2 J_h` or `omega^2 M_p`), on which nalgebra's uncapped symmetric QR would never end.
fn negative_eigenvalues2(mut m: Matrix2<f64>) -> Option<usize> {
    jacobi_scale(&mut m);
    m.iter().all(|v| v.is_finite()).then(|| {
        m.symmetric_eigenvalues()
            .iter()
            .filter(|&&e| e < 0.0)
            .count()
    })
}

/// As [`negative_eigenvalues2`], 3 x 3.
fn negative_eigenvalues3(mut m: Matrix3<f64>) -> Option<usize> {
    jacobi_scale(&mut m);
    m.iter().all(|v| v.is_finite()).then(|| {
        m.symmetric_eigenvalues()
            .iter()
            .filter(|&&e| e < 0.0)
            .count()
    })
}

/// Root isolation by counts and refinement (module docs).
struct RootFinder<'a> {
    problem: &'a Problem,
    /// Eigenvalue index (counted from 1) past which no root is wanted.
    target: usize,
    roots: Vec<f64>,
}

impl RootFinder<'_> {
    /// A count at `omega`, nudged off a clamped-clamped frequency of a piece if it hits one.
    fn count(&self, omega: f64) -> Result<(f64, usize), ModeError> {
        let mut w = omega;
        for _ in 0..8 {
            if let Some(n) = self.problem.count_below(w) {
                return Ok((w, n));
            }
            w *= 1.0 + 1e-9;
        }
        Err(ModeError::Root {
            omega,
            reason: "Wittrick-Williams count failed (a clamped-clamped frequency of a piece, or a dynamic stiffness that is not finite: omega^2 times hub.inertia or a tip mass or inertia overflows)".into(),
        })
    }

    fn isolate(&mut self, lo: f64, nlo: usize, hi: f64, nhi: usize) -> Result<(), ModeError> {
        if nlo >= self.target || nhi == nlo {
            return Ok(());
        }
        if nhi == nlo + 1 {
            let exp = {
                let f = &self.problem.field;
                exponential(&f.roots(lo), f.length) && exponential(&f.roots(hi), f.length)
            };
            let det = |w: f64| self.problem.determinant(w, exp);
            let (flo, fhi) = (det(lo), det(hi));
            if flo.signum() != fhi.signum() || flo == 0.0 || fhi == 0.0 {
                let w = super::brent(det, lo, hi, flo, fhi);
                self.roots.push(w);
                return Ok(());
            }
        }
        if hi - lo <= 1e-14 * hi {
            return Err(ModeError::Root {
                omega: hi,
                reason: format!(
                    "{} roots counted in [{lo}, {hi}] but not separable (multiple root?)",
                    nhi - nlo
                ),
            });
        }
        let (mid, nmid) = self.count(0.5 * (lo + hi))?;
        self.isolate(lo, nlo, mid, nmid)?;
        self.isolate(mid, nmid, hi, nhi)
    }
}

/// The positive roots `omega_{offset+1} .. omega_{offset+n}` (rad/s), ascending, `offset` the
/// number of zero frequencies (the rigid mode).
fn frequencies(problem: &Problem, n: usize, offset: usize) -> Result<Vec<f64>, ModeError> {
    let mut finder = RootFinder {
        problem,
        target: offset + n,
        roots: Vec::with_capacity(n),
    };
    let f = &problem.field;
    let guess = ((offset + n) as f64 + 1.0) * std::f64::consts::PI / f.length;
    let (mut hi, mut nhi) = finder.count(guess * guess * (f.ei / f.mu).sqrt())?;
    let mut tries = 0;
    while nhi < offset + n {
        (hi, nhi) = finder.count(2.0 * hi)?;
        tries += 1;
        if tries > 100 || !hi.is_finite() {
            return Err(ModeError::Root {
                omega: hi,
                reason: "cannot bracket the requested number of modes".into(),
            });
        }
    }
    let (mut lo, mut nlo) = (hi, nhi);
    tries = 0;
    while nlo > offset {
        (lo, nlo) = finder.count(0.5 * lo)?;
        tries += 1;
        if tries > 1000 || lo == 0.0 {
            return Err(ModeError::Root {
                omega: lo,
                reason: "cannot find a frequency below the fundamental".into(),
            });
        }
    }
    if nlo < offset {
        return Err(ModeError::Root {
            omega: lo,
            reason: format!("count {nlo} below the {offset} rigid mode(s)"),
        });
    }
    finder.isolate(lo, nlo, hi, nhi)?;
    if finder.roots.len() != n {
        return Err(ModeError::Root {
            omega: hi,
            reason: format!("found {} of {n} roots", finder.roots.len()),
        });
    }
    Ok(finder.roots)
}

/// A Rayleigh, shear, Timoshenko (or Euler-Bernoulli) mode shape scaled to modal mass `J`:
/// `(Phi, Psi) = sum_j c_j (w_j, psi_j)` over the four fundamental solutions of the module docs.
#[derive(Clone, Debug)]
pub struct TimoshenkoShape {
    kinds: [Kind; 4],
    s: [f64; 4],
    p: [f64; 4],
    coef: [f64; 4],
    length: f64,
    omega: f64,
}

impl TimoshenkoShape {
    /// Evaluate at `x` (m).
    pub fn eval(&self, x: f64) -> ShapePoint {
        let mut p = ShapePoint::default();
        for j in 0..4 {
            let y = column(self.kinds[j], self.s[j], self.p[j], x, self.length);
            p.phi += self.coef[j] * y[0];
            p.dphi += self.coef[j] * y[1];
            p.psi += self.coef[j] * y[2];
            p.dpsi += self.coef[j] * y[3];
        }
        p
    }

    /// Circular frequency of the mode, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// `Psi''(x)`, used to check the shear-force boundary condition.
    pub fn ddpsi(&self, x: f64) -> f64 {
        (0..4)
            .map(|j| self.coef[j] * column(self.kinds[j], self.s[j], self.p[j], x, self.length)[4])
            .sum()
    }
}

/// `∫ rho A Phi^2 + ∫ rho I Psi^2 + J_h Psi(0)^2 + M_p Phi(L)^2 + J_p Psi(L)^2` of a shape, by
/// composite Gauss-Legendre (16 points on panels of at most half a wavelength).
fn mass_norm(problem: &Problem, shape: &TimoshenkoShape) -> f64 {
    let f = &problem.field;
    let l = f.length;
    let k = f.max_wavenumber(shape.omega);
    let panels = (k * l / std::f64::consts::PI).ceil() as usize + 1;
    let (xg, wg) = gauss_legendre(16);
    let h = l / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for (x, w) in xg.iter().zip(&wg) {
            let v = shape.eval(mid + 0.5 * h * x);
            sum += 0.5 * h * w * (f.mu * v.phi * v.phi + f.rho_i * v.psi * v.psi);
        }
    }
    let (v0, vl) = (shape.eval(0.0), shape.eval(l));
    sum + problem.hub_inertia * v0.psi * v0.psi
        + problem.tip_mass * vl.phi * vl.phi
        + problem.tip_inertia * vl.psi * vl.psi
}

/// Sign of a shape under the convention `Psi(0) > 0` (pinned, when not negligible), else
/// `Phi(L) > 0`.
pub(crate) fn sign_convention(
    root: RootBoundary,
    length: f64,
    at0: ShapePoint,
    atl: ShapePoint,
) -> f64 {
    let tip = if atl.phi != 0.0 { atl.phi } else { atl.psi };
    let scale = atl.phi.abs() + atl.psi.abs() * length;
    let v = match root {
        RootBoundary::Pinned if at0.psi.abs() * length > 1e-8 * scale => at0.psi,
        _ => tip,
    };
    if v < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Relative residuals of the four boundary conditions for coefficients `c`: each residual over
/// the size of its terms along the link (sampled at 33 points), e.g. `|w(0)| / max |w|`,
/// `|E I psi'(L) - omega^2 J_p psi(L)| / (E I max |psi'| + omega^2 J_p max |psi|)`.
fn relative_residuals(problem: &Problem, omega: f64, exp: bool, c: &[f64; 4]) -> [f64; 4] {
    let f = &problem.field;
    let l = f.length;
    let w2 = omega * omega;
    let r = f.roots(omega);
    let b = basis(&r, exp);
    let at = |x: f64| {
        let mut y = [0.0; 6];
        for (j, &(kind, s, p)) in b.iter().enumerate() {
            let col = column(kind, s, p, x, l);
            for k in 0..6 {
                y[k] += c[j] * col[k];
            }
        }
        y
    };
    let (mut wmax, mut psimax, mut dpsimax, mut umax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..=32 {
        let y = at(l * k as f64 / 32.0);
        wmax = wmax.max(y[0].abs());
        psimax = psimax.max(y[2].abs());
        dpsimax = dpsimax.max(y[3].abs());
        umax = umax.max(y[5].abs());
    }
    let (y0, yl) = (at(0.0), at(l));
    let hub = problem.joint_stiffness - w2 * problem.hub_inertia;
    let rel = |res: f64, scale: f64| {
        if scale > 0.0 {
            res.abs() / scale
        } else {
            res.abs()
        }
    };
    [
        rel(y0[0], wmax),
        match problem.root {
            RootBoundary::Pinned => rel(
                f.ei * y0[3] - hub * y0[2],
                f.ei * dpsimax + hub.abs() * psimax,
            ),
            RootBoundary::Clamped => rel(y0[2], psimax),
        },
        rel(
            f.ei * yl[3] - w2 * problem.tip_inertia * yl[2],
            f.ei * dpsimax + w2 * problem.tip_inertia * psimax,
        ),
        rel(
            -f.mu * w2 * yl[5] - w2 * problem.tip_mass * yl[0],
            f.mu * w2 * umax + w2 * problem.tip_mass * wmax,
        ),
    ]
}

/// At a root rounded to double precision the four conditions are consistent only to the
/// rounding of `omega`, and for some modes (e.g. high shear-beam modes, where the shape is a
/// near cancellation of the fundamental solutions) that leaves ~1e-10 of the terms of some
/// condition unmet even in exact arithmetic. Of the SVD null vector and the four vectors that
/// fix its largest component and meet three conditions exactly, keep the one whose worst
/// residual, relative to the size of the condition's terms along the link, is smallest.
fn refine_null_vector(
    problem: &Problem,
    omega: f64,
    exp: bool,
    m: &Matrix4<f64>,
    colscale: &[f64; 4],
    v: [f64; 4],
) -> [f64; 4] {
    let physical = |c: &[f64; 4]| -> [f64; 4] { std::array::from_fn(|j| c[j] * colscale[j]) };
    let quality = |c: &[f64; 4]| {
        relative_residuals(problem, omega, exp, &physical(c))
            .iter()
            .fold(0.0f64, |a, &b| a.max(b))
    };
    let k = (0..4).fold(0, |b, j| if v[j].abs() > v[b].abs() { j } else { b });
    let others: Vec<usize> = (0..4).filter(|&j| j != k).collect();
    let mut best = (quality(&v), v);
    for dropped in 0..4 {
        let rows: Vec<usize> = (0..4).filter(|&i| i != dropped).collect();
        let a = Matrix3::from_fn(|i, j| m[(rows[i], others[j])]);
        let rhs = nalgebra::Vector3::from_fn(|i, _| -m[(rows[i], k)] * v[k]);
        let Some(x) = a.lu().solve(&rhs) else {
            continue;
        };
        let mut c = [0.0; 4];
        c[k] = v[k];
        for (j, &col) in others.iter().enumerate() {
            c[col] = x[j];
        }
        if c.iter().all(|x| x.is_finite()) {
            let q = quality(&c);
            if q < best.0 {
                best = (q, c);
            }
        }
    }
    physical(&best.1)
}

/// The mode shape at the natural frequency `omega`, scaled to `modal_mass`; an error (not a hang
/// in nalgebra's uncapped SVD) when the boundary matrix is not finite.
fn shape_at(problem: &Problem, omega: f64, modal_mass: f64) -> Result<TimoshenkoShape, ModeError> {
    let f = &problem.field;
    let r = f.roots(omega);
    let exp = exponential(&r, f.length);
    // Rows are scaled in `bc_matrix`; scaling the columns too makes the null vector accurate
    // relative to each coefficient (the columns differ in size by powers of the wavenumbers).
    let mut m = problem.bc_matrix(omega, exp);
    let colscale: [f64; 4] = std::array::from_fn(|j| {
        let big = m.column(j).amax();
        if big > 0.0 {
            1.0 / big
        } else {
            1.0
        }
    });
    for (j, sc) in colscale.iter().enumerate() {
        m.column_mut(j).scale_mut(*sc);
    }
    let svd = super::null_space_svd(&m, omega)?;
    let vt = svd.v_t.expect("SVD with v_t requested");
    let (imin, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, &s)| if s < acc.1 { (i, s) } else { acc },
            );
    let v: [f64; 4] = std::array::from_fn(|j| vt[(imin, j)]);
    let coef = refine_null_vector(problem, omega, exp, &m, &colscale, v);
    let b = basis(&r, exp);
    let mut shape = TimoshenkoShape {
        kinds: [b[0].0, b[1].0, b[2].0, b[3].0],
        s: [b[0].1, b[1].1, b[2].1, b[3].1],
        p: [b[0].2, b[1].2, b[2].2, b[3].2],
        coef,
        length: f.length,
        omega,
    };
    let norm = mass_norm(problem, &shape);
    let sign = sign_convention(
        problem.root,
        f.length,
        shape.eval(0.0),
        shape.eval(f.length),
    );
    let scale = sign * (modal_mass / norm).sqrt();
    for c in &mut shape.coef {
        *c *= scale;
    }
    Ok(shape)
}

/// Largest `count` the exact solver accepts (the work grows as `count^2`).
pub const MAX_MODES: usize = 100_000;

fn validate(link: &Link, joint_stiffness: f64) -> Result<(), ModeError> {
    // the checks of every theory, then the shear rigidity of the shear-deformable ones
    super::eb::validate(link, joint_stiffness)?;
    if link.theory.has_shear()
        && !(link.shear_rigidity().is_finite() && link.shear_rigidity() > 0.0)
    {
        return Err(ModeError::ShearRigidity {
            theory: link.theory.name(),
            value: link.shear_rigidity(),
        });
    }
    Ok(())
}

/// Solve `count` flexible modes of a Rayleigh, shear or Timoshenko link (Euler-Bernoulli too, as
/// the limit `rho I = 0`, `kGA = inf`).
///
/// Layout: pinned with `joint_stiffness == 0`: the rigid mode (`omega = 0`, `Phi = x`, `Psi = 1`)
/// then `count` flexible modes; pinned with a spring: `count + 1` modes (the lowest is the spring
/// mode); clamped: `count` modes. Shapes are scaled to modal mass `J = link.modal_mass()` under
/// the full inner product of MODEL.md section 1, `Psi(0) > 0` (pinned, unless negligible) or
/// `Phi(L) > 0`.
pub fn solve(link: &Link, count: usize, joint_stiffness: f64) -> Result<ModeSet, ModeError> {
    validate(link, joint_stiffness)?;
    if count > MAX_MODES {
        return Err(ModeError::TooManyModes {
            count,
            max: MAX_MODES,
        });
    }
    let problem = Problem::of(link, joint_stiffness);
    let rigid = link.root == RootBoundary::Pinned && joint_stiffness == 0.0;
    let flexible = match link.root {
        RootBoundary::Pinned if !rigid => count + 1,
        _ => count,
    };
    let offset = usize::from(rigid);
    let omegas = frequencies(&problem, flexible, offset)?;
    let modal_mass = link.modal_mass();
    let mut modes = Vec::with_capacity(flexible + offset);
    if rigid {
        modes.push(Mode {
            omega: 0.0,
            lambda: 0.0,
            shape: ModeShape::Rigid { scale: 1.0 },
        });
    }
    for w in omegas {
        modes.push(Mode {
            omega: w,
            lambda: link.lambda_of_omega(w),
            shape: ModeShape::Timoshenko(shape_at(&problem, w, modal_mass)?),
        });
    }
    Ok(ModeSet {
        link: link.clone(),
        joint_stiffness,
        modes,
        modal_mass,
        method: Method::Exact,
    })
}

/// The frequency determinant at `omega` (rad/s), sign-consistent across bases: zero exactly at
/// the natural frequencies (for tests: it must not vanish at the cut-off).
pub fn frequency_determinant(link: &Link, joint_stiffness: f64, omega: f64) -> f64 {
    let problem = Problem::of(link, joint_stiffness);
    let exp = exponential(&problem.field.roots(omega), link.length);
    problem.determinant(omega, exp)
}

/// Number of natural frequencies strictly below `omega` (rad/s), the rigid mode included, by the
/// Wittrick-Williams algorithm (module docs). `None` if `omega` is exactly a clamped-clamped
/// frequency of a sub-span.
pub fn count_below(link: &Link, joint_stiffness: f64, omega: f64) -> Option<usize> {
    Problem::of(link, joint_stiffness).count_below(omega)
}

/// The roots `(s_1, s_2)` of the characteristic quadratic at `omega` (1/m^2), module docs.
pub fn characteristic_roots(link: &Link, omega: f64) -> (f64, f64) {
    let r = Field::of(link).roots(omega);
    (r.s1, r.s2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::Theory;

    fn link(theory: Theory, root: RootBoundary) -> Link {
        Link {
            length: 1.0,
            density: 2700.0,
            youngs_modulus: 70e9,
            area: 1e-3,
            second_moment: 1e-3 * 0.02f64.powi(2),
            shear_modulus: 26e9,
            shear_coefficient: 0.85,
            theory,
            hub_inertia: 0.01,
            tip_mass: 0.1,
            tip_inertia: 1e-4,
            root,
        }
    }

    #[test]
    fn series_matches_closed_form() {
        for &s in &[1e-3, -1e-3, 5e-3, -5e-3] {
            let x = 1.0;
            let (c, sf) = cs(s, x);
            let (c2, s2) = if s > 0.0 {
                let b = f64::sqrt(s);
                ((b * x).cosh(), (b * x).sinh() / b)
            } else {
                let a = f64::sqrt(-s);
                ((a * x).cos(), (a * x).sin() / a)
            };
            // Series truncation z^7/14! ~ 1e-32; both sides round to a few ulp.
            assert!((c - c2).abs() < 4.0 * f64::EPSILON && (sf - s2).abs() < 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn bases_agree_in_sign() {
        // Where both bases are valid the determinants differ by the positive factor e^{bL}/(2b).
        let l = link(Theory::Timoshenko, RootBoundary::Pinned);
        let p = Problem::of(&l, 0.0);
        for i in 1..400 {
            let w = 50.0 * i as f64;
            let r = p.field.roots(w);
            if r.s2 > 0.0 && r.s2.sqrt() * l.length > 1.0 && r.s2.sqrt() * l.length < 20.0 {
                let (a, b) = (p.determinant(w, false), p.determinant(w, true));
                if a.abs() > 1e-6 {
                    assert_eq!(a.signum(), b.signum(), "omega {w}");
                }
            }
        }
    }

    #[test]
    fn roots_satisfy_quadratic() {
        let l = link(Theory::Timoshenko, RootBoundary::Clamped);
        let f = Field::of(&l);
        let wc = l.cutoff().unwrap();
        for &w in &[0.1 * wc, wc, 3.0 * wc] {
            let r = f.roots(w);
            let w2 = w * w;
            for s in [r.s1, r.s2] {
                let v = f.ei * s * s
                    + w2 * (f.rho_i + f.mu * f.ei * f.g) * s
                    + f.mu * w2 * (f.rho_i * w2 * f.g - 1.0);
                let scale = f.ei * s * s
                    + w2 * (f.rho_i + f.mu * f.ei * f.g) * s.abs()
                    + f.mu * w2 * (f.rho_i * w2 * f.g + 1.0);
                assert!(v.abs() < 1e-14 * scale);
            }
        }
        assert!(f.roots(wc).s2.abs() < 1e-12 * f.roots(wc).s1.abs());
    }
}
