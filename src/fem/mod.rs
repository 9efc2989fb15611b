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

/// Cholesky factor `A = L L^T` of a symmetric positive definite banded matrix of semi-bandwidth
/// `b` (Golub & Van Loan, Matrix Computations, 4th ed., algorithm 4.3.5): `O(n b^2)` work, and
/// `L` keeps the band, so solves with it are `O(n b)`. Row `i` of `L` holds columns
/// `i - b ..= i` at `l[i (b + 1) + j + b - i]`.
pub(crate) struct BandCholesky {
    n: usize,
    b: usize,
    l: Vec<f64>,
}

impl BandCholesky {
    /// Factor the matrix whose entries in the band are `a(i, j)` (`|i - j| <= b`); `None` if a
    /// pivot is not positive and finite (the matrix is not positive definite).
    pub(crate) fn new(a: impl Fn(usize, usize) -> f64, n: usize, b: usize) -> Option<Self> {
        let mut f = BandCholesky {
            n,
            b,
            l: vec![0.0; n * (b + 1)],
        };
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let mut s = a(i, j);
                for k in i.saturating_sub(b)..j {
                    s -= f.at(i, k) * f.at(j, k);
                }
                let v = if i == j {
                    if !(s > 0.0 && s.is_finite()) {
                        return None;
                    }
                    s.sqrt()
                } else {
                    s / f.at(j, j)
                };
                let idx = i * (b + 1) + j + b - i;
                f.l[idx] = v;
            }
        }
        Some(f)
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.l[i * (self.b + 1) + j + self.b - i]
    }

    /// `x <- L^-1 x` (forward substitution, `O(n b)`).
    pub(crate) fn solve_lower(&self, x: &mut [f64]) {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.b);
            let s = (lo..i).fold(x[i], |s, k| s - self.at(i, k) * x[k]);
            x[i] = s / self.at(i, i);
        }
    }

    /// `x <- L^-T x` (back substitution, `O(n b)`).
    pub(crate) fn solve_upper(&self, x: &mut [f64]) {
        for i in (0..self.n).rev() {
            let hi = (i + 1 + self.b).min(self.n);
            let s = ((i + 1)..hi).fold(x[i], |s, k| s - self.at(k, i) * x[k]);
            x[i] = s / self.at(i, i);
        }
    }
}

/// The largest `wanted` eigenvalues `nu_1 >= nu_2 >= ...` of `C = L^-1 M L^-T` (`K + sigma M =
/// L L^T`, `M` banded of semi-bandwidth `b` with entries `m(i, j)`), i.e. the lowest modes of
/// `K x = s M x` with `nu = 1 / (s + sigma)`, and their pencil eigenvectors `x = L^-T y`
/// (`|y| = 1`, so `x^T M x = nu`).
///
/// Lanczos with full reorthogonalisation (Golub & Van Loan, section 10.1; Parlett, The Symmetric
/// Eigenvalue Problem, chapter 13), `C` applied through the banded factor (`O(n b)` a step, no
/// dense `n x n` matrix): `m` steps cost `O(n m^2)` (reorthogonalisation, twice) and the Ritz
/// values of the `m x m` tridiagonal `T_m` are the eigenvalues of the dense reduction to the
/// residual bound `|r_i| = beta_m |s_{m,i}|`. A Ritz pair is accepted when `|r_i| <= 8 eps
/// nu_1` (the dense solver's own absolute accuracy, `eps |C|`); the basis grows until all
/// `wanted` are accepted, at most to `m = n`, where `T_n` is similar to `C` and its eigenvalues
/// are all of `C`'s (an invariant subspace found earlier is continued with a fresh vector
/// orthogonal to it). Typically `m` is about `2 wanted + 60`.
pub(crate) fn lowest_modes(
    chol: &BandCholesky,
    m: impl Fn(usize, usize) -> f64,
    wanted: usize,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let (n, b) = (chol.n, chol.b);
    let apply = |y: &[f64]| -> Vec<f64> {
        let mut t = y.to_vec();
        chol.solve_upper(&mut t);
        let mut u: Vec<f64> = (0..n)
            .map(|i| {
                let (lo, hi) = (i.saturating_sub(b), (i + b).min(n - 1));
                (lo..=hi).map(|j| m(i, j) * t[j]).sum()
            })
            .collect();
        chol.solve_lower(&mut u);
        u
    };
    let dot = |a: &[f64], c: &[f64]| -> f64 { a.iter().zip(c).map(|(x, y)| x * y).sum() };
    // Remove the basis' components from `w` (classical Gram-Schmidt, twice: "twice is
    // enough", Giraud et al. 2005), returning its norm.
    let orthogonalise = |basis: &[Vec<f64>], w: &mut Vec<f64>| -> f64 {
        for _ in 0..2 {
            let c: Vec<f64> = basis.iter().map(|q| dot(q, w)).collect();
            for (q, ci) in basis.iter().zip(&c) {
                for (wi, qi) in w.iter_mut().zip(q) {
                    *wi -= ci * qi;
                }
            }
        }
        dot(w, w).sqrt()
    };
    // A deterministic start with every mode present: smooth plus a non-periodic sequence.
    let fresh = |seed: usize| -> Vec<f64> {
        (0..n)
            .map(|i| 1.0 + ((i * 7 + seed * 13 + 1) as f64 * 0.618_033_988_75).sin())
            .collect()
    };
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(n.min(2 * wanted + 64));
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut q = fresh(0);
    let norm = dot(&q, &q).sqrt();
    q.iter_mut().for_each(|x| *x /= norm);
    let mut seed = 1;
    loop {
        let mut w = apply(&q);
        alpha.push(dot(&q, &w));
        basis.push(q);
        let norm = orthogonalise(&basis, &mut w);
        let steps = basis.len();
        let check = steps == n || (steps >= wanted && (steps - wanted).is_multiple_of(16));
        if check {
            let t = nalgebra::DMatrix::from_fn(steps, steps, |i, j| {
                if i == j {
                    alpha[i]
                } else if i.abs_diff(j) == 1 {
                    beta[i.min(j)]
                } else {
                    0.0
                }
            });
            let eig = t.symmetric_eigen();
            let mut order: Vec<usize> = (0..steps).collect();
            order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
            let top = eig.eigenvalues[order[0]].abs();
            let tol = 8.0 * f64::EPSILON * top;
            let done = steps == n
                || order
                    .iter()
                    .take(wanted)
                    .all(|&i| (norm * eig.eigenvectors[(steps - 1, i)]).abs() <= tol);
            if done {
                let values = order.iter().take(wanted).map(|&i| eig.eigenvalues[i]);
                let vectors = order.iter().take(wanted).map(|&i| {
                    let s = eig.eigenvectors.column(i);
                    let mut y = vec![0.0; n];
                    for (qk, sk) in basis.iter().zip(s.iter()) {
                        for (yi, qi) in y.iter_mut().zip(qk) {
                            *yi += sk * qi;
                        }
                    }
                    chol.solve_upper(&mut y);
                    y
                });
                return (values.collect(), vectors.collect());
            }
        }
        // Continue the basis: the new Lanczos vector, or (an invariant subspace was found) a
        // fresh vector orthogonal to it, with beta = 0 (T then splits into blocks).
        if norm > 8.0 * f64::EPSILON * alpha[0].abs() {
            beta.push(norm);
            q = w.into_iter().map(|x| x / norm).collect();
        } else {
            beta.push(0.0);
            let mut v = fresh(seed);
            seed += 1;
            let nv = orthogonalise(&basis, &mut v);
            q = v.into_iter().map(|x| x / nv).collect();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A banded pencil like the FE ones: a stiffness `K` (second differences squared, graded)
    /// and a positive definite mass `M` with one very heavy end freedom (close eigenvalues).
    fn pencil(n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let k = DMatrix::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 6.0 + (i as f64 * 0.3).sin(),
            1 => -4.0,
            2 => 1.0,
            _ => 0.0,
        });
        let m = DMatrix::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 if i == n - 1 => 1e4,
            0 => 4.0 + (i as f64).cos(),
            1 => 1.0,
            3 => 0.1,
            _ => 0.0,
        });
        (k, m)
    }

    #[test]
    fn band_cholesky_solves_against_dense() {
        let (k, m) = pencil(40);
        let a = &k + &m;
        let f = BandCholesky::new(|i, j| a[(i, j)], 40, 3).expect("positive definite");
        let dense = a.clone().cholesky().expect("positive definite").l();
        let b: Vec<f64> = (0..40).map(|i| (i as f64 * 0.7).cos()).collect();
        let (mut x, mut y) = (b.clone(), b.clone());
        f.solve_lower(&mut x);
        f.solve_upper(&mut y);
        let xd = dense.solve_lower_triangular(&DMatrix::from_vec(40, 1, b.clone()));
        let yd = dense
            .transpose()
            .solve_upper_triangular(&DMatrix::from_vec(40, 1, b));
        let (xd, yd) = (xd.expect("regular"), yd.expect("regular"));
        for i in 0..40 {
            assert!((x[i] - xd[i]).abs() <= 1e-13 * xd.amax(), "{i}");
            assert!((y[i] - yd[i]).abs() <= 1e-13 * yd.amax(), "{i}");
        }
        assert!(BandCholesky::new(|i, j| -a[(i, j)], 40, 3).is_none());
    }

    /// The Lanczos eigenpairs against the dense reduction `L^-1 M L^-T` and nalgebra's
    /// `SymmetricEigen` (the solver it replaced): eigenvalues to the dense solver's own
    /// accuracy `8 eps nu_1` (both are backward stable to `eps |C|`, `|C| = nu_1`), and each
    /// vector satisfies `K x = s M x` to the same relative residual.
    #[test]
    fn lanczos_matches_the_dense_reduction() {
        let n = 150;
        let (k, m) = pencil(n);
        let a = &k + &m;
        let f = BandCholesky::new(|i, j| a[(i, j)], n, 3).expect("positive definite");
        for wanted in [1, 10, 60, n] {
            let (nus, xs) = lowest_modes(&f, |i, j| m[(i, j)], wanted);
            let l = a.clone().cholesky().expect("positive definite").l();
            let c1 = l.solve_lower_triangular(&m).expect("regular");
            let c = l.solve_lower_triangular(&c1.transpose()).expect("regular");
            let mut dense: Vec<f64> = c.symmetric_eigenvalues().iter().copied().collect();
            dense.sort_by(|x, y| y.total_cmp(x));
            // The accepted Ritz residual 8 eps nu_1, plus the rounding of C as formed here by two
            // triangular solves (a random walk of about sqrt(n) roundings of size eps nu_1 each).
            let tol = (8.0 + 2.0 * (n as f64).sqrt()) * f64::EPSILON * dense[0];
            assert_eq!(nus.len(), wanted);
            for (i, (nu, x)) in nus.iter().zip(&xs).enumerate() {
                assert!(
                    (nu - dense[i]).abs() <= tol,
                    "{wanted}: {i}: {nu} vs {}",
                    dense[i]
                );
                // y = L^T x is a unit eigenvector of C: |C y - nu y| <= tol.
                let y = l.transpose() * DMatrix::from_vec(n, 1, x.clone());
                assert!(
                    (y.norm() - 1.0).abs() <= 1e-12,
                    "{wanted}: {i}: |y| = {}",
                    y.norm()
                );
                let r = &c * &y - &y * *nu;
                assert!(r.norm() <= tol, "{wanted}: {i}: {}", r.norm());
            }
        }
    }
}
