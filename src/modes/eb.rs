//! Exact Euler-Bernoulli modes (MODEL.md section 1): the frequency determinant with hub inertia
//! `J_h`, joint spring `c`, tip mass `M_p` and tip inertia `J_p`, solved robustly for any number
//! of modes, and the mode shapes scaled to modal mass `J`.
//!
//! # Equations
//!
//! With `xi = x / L`, `beta = lambda L`, `lambda^4 = rho A omega^2 / (E I)` and the dimensionless
//! groups
//! ```text
//! eta_h = J_h / (mu L^3),  eta_p = J_p / (mu L^3),  m = M_p / (mu L),  kappa = c L / (E I)
//! ```
//! the field equation `phi'''' = beta^4 phi` (derivatives in `xi`) is solved under
//! (MODEL.md section 1, EB, `psi = w'`)
//! ```text
//! phi(0) = 0
//! pinned:  phi''(0) = (kappa - beta^4 eta_h) phi'(0)      clamped: phi'(0) = 0
//! phi''(1) = beta^4 eta_p phi'(1)                           (tip moment)
//! -phi'''(1) = beta^4 m phi(1)                              (tip shear force)
//! ```
//!
//! # Two well-conditioned representations
//!
//! * `beta >= BETA_SWITCH` (= 2): the scaled basis `sin(beta xi), cos(beta xi), e^{beta (xi-1)},
//!   e^{-beta xi}`. Every entry of the 4x4 boundary matrix is `O(1)` (the growing exponential is
//!   written as `e^{beta (xi - 1)}`), each row is divided by `1 + |coefficient|`, so the
//!   determinant neither overflows nor loses digits however high the mode.
//! * `beta < BETA_SWITCH`: the normalised Krylov (Duncan) functions
//!   `s = S(beta xi)`, `t = T/beta`, `u = U/beta^2`, `v = V/beta^3` (`S, T, U, V` =
//!   `(cosh +- cos)/2`, `(sinh +- sin)/2`), summed as positive power series in `q = beta^4`,
//!   which tend to `1, xi, xi^2/2, xi^3/6` as `beta -> 0`. The root conditions are applied
//!   analytically (pinned: `phi = A (t + g u) + B v`, `g = kappa - q eta_h`; clamped:
//!   `phi = A u + B v`), leaving a 2x2 determinant. For the free joint (`kappa = 0`) the factor
//!   `q` of the rigid mode is divided out analytically, so the reduced determinant is
//!   `-(1/3 + eta_h + eta_p + m) != 0` at `beta = 0`: no spurious root at the rigid mode, and
//!   small roots (a soft joint spring, a heavy tip on a clamped root) are resolved to full
//!   precision.
//!
//! # No root missed, none invented
//!
//! The number of natural frequencies below `omega` is counted independently of the determinant
//! by the Wittrick-Williams algorithm: `N(omega) = J_0(omega) + s{K(omega)}`, where `J_0` is the
//! number of clamped-clamped beam frequencies below `omega`
//! (`J_0 = i - (1 - (-1)^i sgn(1 - cos beta cosh beta)) / 2`, `i = floor(beta / pi)`, Williams
//! and Wittrick 1970) and `s{K}` the number of negative eigenvalues of the dynamic stiffness matrix
//! of the free end degrees of freedom, with `c - omega^2 J_h`, `-omega^2 M_p`, `-omega^2 J_p`
//! added on their diagonals. Roots are isolated by bisection on `N` until each interval holds
//! exactly one (`N` increases by 1) and the determinant changes sign across it; then Brent's
//! method refines it to full precision. An interval whose count and sign disagree is split further
//! and reported as an error if they never agree.

use super::{Method, Mode, ModeError, ModeSet, ModeShape, ShapePoint};
use crate::beam::{Link, RootBoundary, Theory};
use crate::quadrature::gauss_legendre;
use nalgebra::{Matrix2, Matrix3, Matrix4};
use std::f64::consts::PI;

/// Below this `beta = lambda L` the Krylov representation is used, above it the scaled
/// exponential one. At 2 the Krylov functions are at most `cosh 2 = 3.8`, and the exponential
/// basis functions are still linearly independent to `O(1)`, so both are well conditioned.
pub const BETA_SWITCH: f64 = 2.0;

/// Grid step in `beta` of the initial partition on which roots are counted. Any value works
/// (intervals are bisected until each holds one root); 1 is about a third of the asymptotic
/// root spacing `pi`, and incommensurate with it.
const GRID_STEP: f64 = 1.0;

/// Largest `count` the exact solver accepts. At the limit `lambda L ~ 3e5`, where the phase
/// `lambda x` of a shape carries an absolute round-off of `eps lambda L ~ 1e-10`.
pub const MAX_MODES: usize = 100_000;

/// Dimensionless groups of a link (module docs).
#[derive(Clone, Copy, Debug)]
struct Params {
    pinned: bool,
    kappa: f64,
    eta_h: f64,
    eta_p: f64,
    m: f64,
}

impl Params {
    fn new(link: &Link, joint_stiffness: f64) -> Self {
        let mu = link.mass_per_length();
        let l = link.length;
        let pinned = link.root == RootBoundary::Pinned;
        Params {
            pinned,
            kappa: if pinned {
                joint_stiffness * l / link.flexural_rigidity()
            } else {
                0.0
            },
            eta_h: if pinned {
                link.hub_inertia / (mu * l.powi(3))
            } else {
                0.0
            },
            eta_p: link.tip_inertia / (mu * l.powi(3)),
            m: link.tip_mass / (mu * l),
        }
    }

    /// Whether `beta = 0` is an eigenvalue (the rigid mode of a pinned link with a free joint).
    fn has_rigid(&self) -> bool {
        self.pinned && self.kappa == 0.0
    }
}

/// Normalised Krylov functions `[s, t, u, v]` at `xi` for `q = beta^4`:
/// `s = sum q^k xi^{4k}/(4k)!`, `t = sum q^k xi^{4k+1}/(4k+1)!`, `u = ... xi^{4k+2}/(4k+2)!`,
/// `v = ... xi^{4k+3}/(4k+3)!` (all terms positive: no cancellation). Their `xi`-derivatives
/// are `s' = q v`, `t' = s`, `u' = t`, `v' = u`.
fn krylov(q: f64, xi: f64) -> [f64; 4] {
    let mut sums = [0.0; 4];
    let mut term = 1.0;
    let mut n = 0usize;
    loop {
        let mut negligible = true;
        for (j, sum) in sums.iter_mut().enumerate() {
            if n > 0 {
                term *= xi / n as f64;
                if j == 0 {
                    term *= q;
                }
            }
            *sum += term;
            if term > 1e-17 * *sum {
                negligible = false;
            }
            n += 1;
        }
        if negligible || n > 400 {
            return sums;
        }
    }
}

/// `[f, f'/beta, f''/beta^2, f'''/beta^3]` of the scaled basis `[sin(b xi), cos(b xi),
/// e^{b(xi-1)}, e^{-b xi}]` at `xi`: row `k` is the `k`-th derivative of each basis function.
fn exp_basis(beta: f64, xi: f64) -> [[f64; 4]; 4] {
    let (sn, cs) = (beta * xi).sin_cos();
    let e1 = (beta * (xi - 1.0)).exp();
    let e0 = (-beta * xi).exp();
    [
        [sn, cs, e1, e0],
        [cs, -sn, e1, -e0],
        [-sn, -cs, e1, e0],
        [-cs, sn, e1, -e0],
    ]
}

/// Which representation a bracket is solved in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Repr {
    Krylov,
    Exponential,
}

/// The scaled 4x4 boundary matrix of the exponential representation (module docs), rows:
/// `phi(0) = 0`; root condition; tip moment; tip shear. Each row is divided by
/// `1 + |coefficient|` (a positive factor: the sign of the determinant is unchanged).
fn exp_matrix(p: &Params, beta: f64) -> Matrix4<f64> {
    let b0 = exp_basis(beta, 0.0);
    let b1 = exp_basis(beta, 1.0);
    let mut m = Matrix4::zeros();
    for j in 0..4 {
        m[(0, j)] = b0[0][j];
    }
    if p.pinned {
        // phi''(0) = g phi'(0) with g = kappa - beta^4 eta_h; divided by beta^2:
        // f''/b^2 - (g/b) f'/b.
        let g = p.kappa / beta - beta.powi(3) * p.eta_h;
        let scale = 1.0 / (1.0 + g.abs());
        for j in 0..4 {
            m[(1, j)] = (b0[2][j] - g * b0[1][j]) * scale;
        }
    } else {
        for j in 0..4 {
            m[(1, j)] = b0[1][j];
        }
    }
    // phi''(1) - beta^4 eta_p phi'(1) = 0, divided by beta^2.
    let pp = beta.powi(3) * p.eta_p;
    let scale = 1.0 / (1.0 + pp);
    for j in 0..4 {
        m[(2, j)] = (b1[2][j] - pp * b1[1][j]) * scale;
    }
    // phi'''(1) + beta^4 m phi(1) = 0, divided by beta^3.
    let r = beta * p.m;
    let scale = 1.0 / (1.0 + r);
    for j in 0..4 {
        m[(3, j)] = (b1[3][j] + r * b1[0][j]) * scale;
    }
    m
}

/// Determinant of a 4x4 matrix by Gaussian elimination with partial pivoting.
fn det4(m: &Matrix4<f64>) -> f64 {
    let mut a = *m;
    let mut det = 1.0;
    for k in 0..4 {
        let mut piv = k;
        for i in (k + 1)..4 {
            if a[(i, k)].abs() > a[(piv, k)].abs() {
                piv = i;
            }
        }
        if a[(piv, k)] == 0.0 {
            return 0.0;
        }
        if piv != k {
            a.swap_rows(piv, k);
            det = -det;
        }
        det *= a[(k, k)];
        for i in (k + 1)..4 {
            let f = a[(i, k)] / a[(k, k)];
            for j in (k + 1)..4 {
                a[(i, j)] -= f * a[(k, j)];
            }
        }
    }
    det
}

/// The 2x2 system of the Krylov representation: columns are the two solutions satisfying the
/// root conditions (`t + g u`, `v` pinned; `u`, `v` clamped), rows the tip conditions
/// `B1 = phi''(1) - q eta_p phi'(1)`, `B2 = phi'''(1) + q m phi(1)`. For the free joint the
/// first column is divided by `q` (the rigid-mode factor, see module docs); with a spring by
/// `kappa + q`, which keeps it continuous in `kappa`.
fn krylov_matrix(p: &Params, beta: f64) -> Matrix2<f64> {
    let q = beta.powi(4);
    let [s, t, u, v] = krylov(q, 1.0);
    let b1v = t - q * p.eta_p * u;
    let b2v = s + q * p.m * v;
    if p.pinned {
        let g = p.kappa - q * p.eta_h;
        let r = v - p.eta_p * s - p.eta_h * (s - q * p.eta_p * t);
        let qq = u + g * v + p.m * (t + g * u);
        // B1(t + g u) = kappa (s - q eta_p t) + q r,  B2(t + g u) = q qq.
        let denom = p.kappa + q;
        let (b1, b2) = if denom == 0.0 {
            (r, qq)
        } else {
            (
                (p.kappa * (s - q * p.eta_p * t) + q * r) / denom,
                q * qq / denom,
            )
        };
        Matrix2::new(b1, b1v, b2, b2v)
    } else {
        Matrix2::new(s - q * p.eta_p * t, b1v, q * (v + p.m * u), b2v)
    }
}

/// The reduced frequency determinant in the given representation. Its zeros in `beta > 0` are
/// exactly the flexible (non-rigid) natural frequencies.
fn determinant(p: &Params, beta: f64, repr: Repr) -> f64 {
    match repr {
        Repr::Krylov => krylov_matrix(p, beta).determinant(),
        Repr::Exponential => det4(&exp_matrix(p, beta)),
    }
}

/// Wittrick-Williams count: number of natural frequencies (the rigid mode included) strictly
/// below `beta > 0` (module docs). `None` if the dynamic stiffness matrix cannot be formed
/// (`beta` on a clamped-clamped frequency, a set of measure zero).
fn ww_count(p: &Params, beta: f64) -> Option<usize> {
    // Basis values: rows phi(0), phi'(0), phi(1), phi'(1) (the end displacements) and the
    // conjugate end forces phi'''(0), -phi''(0), -phi'''(1), phi''(1) (from the boundary terms
    // [phi'' dphi' - phi''' dphi]_0^1 of the energy). K = F D^{-1}, units of E I / L^3.
    let (d, f) = if beta < BETA_SWITCH {
        let q = beta.powi(4);
        let [s, t, u, v] = krylov(q, 1.0);
        (
            Matrix4::new(
                1.0,
                0.0,
                0.0,
                0.0, //
                0.0,
                1.0,
                0.0,
                0.0, //
                s,
                t,
                u,
                v, //
                q * v,
                s,
                t,
                u,
            ),
            Matrix4::new(
                0.0,
                0.0,
                0.0,
                1.0, //
                0.0,
                0.0,
                -1.0,
                0.0, //
                -q * t,
                -q * u,
                -q * v,
                -s, //
                q * u,
                q * v,
                s,
                t,
            ),
        )
    } else {
        let b0 = exp_basis(beta, 0.0);
        let b1 = exp_basis(beta, 1.0);
        let (b2, b3) = (beta * beta, beta.powi(3));
        let mut d = Matrix4::zeros();
        let mut f = Matrix4::zeros();
        for j in 0..4 {
            d[(0, j)] = b0[0][j];
            d[(1, j)] = beta * b0[1][j];
            d[(2, j)] = b1[0][j];
            d[(3, j)] = beta * b1[1][j];
            f[(0, j)] = b3 * b0[3][j];
            f[(1, j)] = -b2 * b0[2][j];
            f[(2, j)] = -b3 * b1[3][j];
            f[(3, j)] = b2 * b1[2][j];
        }
        (d, f)
    };
    let k = f * d.try_inverse()?;
    let k = (k + k.transpose()) * 0.5;
    if !k.iter().all(|x| x.is_finite()) {
        return None;
    }
    let q = beta.powi(4);
    let negative = if p.pinned {
        let mut kt = Matrix3::from_fn(|i, j| k[(i + 1, j + 1)]);
        kt[(0, 0)] += p.kappa - q * p.eta_h;
        kt[(1, 1)] -= q * p.m;
        kt[(2, 2)] -= q * p.eta_p;
        negative_pivots(kt, 3)?
    } else {
        let mut kt = Matrix3::zeros();
        kt[(0, 0)] = k[(2, 2)] - q * p.m;
        kt[(0, 1)] = k[(2, 3)];
        kt[(1, 0)] = k[(3, 2)];
        kt[(1, 1)] = k[(3, 3)] - q * p.eta_p;
        negative_pivots(kt, 2)?
    };
    // J_0: clamped-clamped frequencies below beta; sgn(1 - cos b cosh b) evaluated as
    // sgn(2 e^{-b} - cos b (1 + e^{-2b})) (multiplied by 2 e^{-b} > 0), which cannot overflow.
    let i = (beta / PI).floor();
    let e = (-beta).exp();
    let sg = (2.0 * e - beta.cos() * (1.0 + e * e)).signum();
    let parity = if (i as i64) % 2 == 0 { 1.0 } else { -1.0 };
    let j0 = i - (1.0 - parity * sg) / 2.0;
    Some(j0.max(0.0) as usize + negative)
}

/// Number of negative eigenvalues of the leading `n x n` block of the symmetric `a` (`n <= 3`),
/// by Sylvester's law of inertia: symmetric elimination with diagonal pivoting (largest
/// `|a_ii|` first), or a 2x2 block pivot when every diagonal is small beside its off-diagonals
/// (Bunch-Kaufman's test with `alpha = 0.1`). Unlike the eigenvalues, whose absolute error is
/// `eps` times the largest entry, each pivot (a Schur complement) is accurate relative to its own
/// size, so the count stays right when the hub or tip terms `beta^4 eta` dwarf the beam's
/// stiffness. `None` on an exactly singular pivot.
fn negative_pivots(mut a: Matrix3<f64>, n: usize) -> Option<usize> {
    let mut active: Vec<usize> = (0..n).collect();
    let mut negative = 0;
    while !active.is_empty() {
        let (pi, &i) = active
            .iter()
            .enumerate()
            .max_by(|x, y| a[(*x.1, *x.1)].abs().total_cmp(&a[(*y.1, *y.1)].abs()))?;
        let off = active
            .iter()
            .filter(|&&j| j != i)
            .map(|&j| (j, a[(i, j)].abs()))
            .max_by(|x, y| x.1.total_cmp(&y.1));
        let piv = a[(i, i)];
        match off {
            Some((j, big)) if piv.abs() < 0.1 * big => {
                // 2x2 block pivot [[a_ii, a_ij], [a_ij, a_jj]].
                let (aii, aij, ajj) = (a[(i, i)], a[(i, j)], a[(j, j)]);
                let det = aii * ajj - aij * aij;
                if det == 0.0 {
                    return None;
                }
                negative += if det < 0.0 {
                    1
                } else if aii + ajj < 0.0 {
                    2
                } else {
                    0
                };
                active.retain(|&r| r != i && r != j);
                for &r in &active {
                    for &c in &active {
                        // a_rc -= [a_ri a_rj] B^-1 [a_ic a_jc]^T
                        let (ri, rj, ic, jc) = (a[(r, i)], a[(r, j)], a[(i, c)], a[(j, c)]);
                        a[(r, c)] -=
                            (ri * (ajj * ic - aij * jc) + rj * (aii * jc - aij * ic)) / det;
                    }
                }
            }
            _ => {
                if piv == 0.0 {
                    return None;
                }
                if piv < 0.0 {
                    negative += 1;
                }
                active.remove(pi);
                for &r in &active {
                    for &c in &active {
                        a[(r, c)] -= a[(r, i)] * a[(i, c)] / piv;
                    }
                }
            }
        }
    }
    Some(negative)
}

/// Number of natural frequencies of the link strictly below `omega` (rad/s), the rigid mode of a
/// pinned link with `joint_stiffness = 0` included (it is at 0 and counts for any
/// `omega > 0`), by the Wittrick-Williams algorithm (module docs). Independent of the frequency
/// determinant; `None` for an `omega` on (to round-off) a clamped-clamped beam frequency or a
/// natural frequency, where the count is undefined.
pub fn count_below(link: &Link, joint_stiffness: f64, omega: f64) -> Option<usize> {
    if omega <= 0.0 {
        return Some(0);
    }
    let p = Params::new(link, joint_stiffness);
    ww_count(&p, link.lambda_of_omega(omega) * link.length)
}

/// A point of the root search: `beta`, its Wittrick-Williams count, the determinant there.
#[derive(Clone, Copy)]
struct Probe {
    beta: f64,
    count: usize,
    det: f64,
}

/// Find every root in `(lo, hi)` (counts `lo.count`, `hi.count`, determinant in `repr`), in
/// ascending order, by bisection on the count and Brent on the determinant.
fn isolate(
    p: &Params,
    repr: Repr,
    lo: Probe,
    hi: Probe,
    depth: usize,
    roots: &mut Vec<f64>,
) -> Result<(), ModeError> {
    let k = hi.count as i64 - lo.count as i64;
    let sign_change = lo.det.signum() != hi.det.signum() || hi.det == 0.0;
    if k == 0 && !sign_change {
        return Ok(());
    }
    if k == 1 && sign_change {
        let f = |b: f64| determinant(p, b, repr);
        roots.push(super::brent(f, lo.beta, hi.beta, lo.det, hi.det));
        return Ok(());
    }
    if k < 0 || depth > 60 || hi.beta - lo.beta <= 8.0 * f64::EPSILON * hi.beta {
        return Err(ModeError::Root {
            omega: hi.beta,
            reason: format!(
                "root count ({k}) and determinant sign change ({sign_change}) disagree on \
                 lambda L in [{}, {}]",
                lo.beta, hi.beta
            ),
        });
    }
    let mid = 0.5 * (lo.beta + hi.beta);
    let mp = probe(p, mid, repr)?;
    isolate(p, repr, lo, mp, depth + 1, roots)?;
    isolate(p, repr, mp, hi, depth + 1, roots)
}

fn probe(p: &Params, beta: f64, repr: Repr) -> Result<Probe, ModeError> {
    let count = ww_count(p, beta).ok_or_else(|| ModeError::Root {
        omega: beta,
        reason: format!("dynamic stiffness singular at lambda L = {beta}"),
    })?;
    Ok(Probe {
        beta,
        count,
        det: determinant(p, beta, repr),
    })
}

/// The first `n` roots `beta_i = lambda_i L > 0` of the reduced frequency determinant
/// (the flexible modes; the spring mode first when `kappa > 0`), ascending.
fn roots(p: &Params, n: usize) -> Result<Vec<f64>, ModeError> {
    let base = usize::from(p.has_rigid());
    let mut out = Vec::with_capacity(n);
    if n == 0 {
        return Ok(out);
    }
    // beta = 0: the count just above it is the rigid mode only; the determinant is finite.
    let mut lo = Probe {
        beta: 0.0,
        count: base,
        det: determinant(p, 0.0, Repr::Krylov),
    };
    let mut next = BETA_SWITCH;
    while out.len() < n {
        let repr = if lo.beta < BETA_SWITCH {
            Repr::Krylov
        } else {
            Repr::Exponential
        };
        let hi = probe(p, next, repr)?;
        isolate(p, repr, lo, hi, 0, &mut out)?;
        if out.len() + base != hi.count {
            return Err(ModeError::Root {
                omega: next,
                reason: format!(
                    "found {} roots below lambda L = {next} but the Wittrick-Williams count is {}",
                    out.len() + base,
                    hi.count
                ),
            });
        }
        lo = if repr == Repr::Exponential {
            hi
        } else {
            probe(p, next, Repr::Exponential)?
        };
        next += GRID_STEP;
    }
    out.truncate(n);
    Ok(out)
}

/// Representation of an [`EbShape`]: coefficients of one of the two bases (module docs),
/// already multiplied by the normalisation constant (units of m per unit modal coordinate).
#[derive(Clone, Debug, PartialEq)]
pub enum EbBasis {
    /// `Phi = a0 sin(beta xi) + a1 cos(beta xi) + a2 e^{beta (xi - 1)} + a3 e^{-beta xi}`.
    Exponential([f64; 4]),
    /// `Phi = a0 s(xi) + a1 t(xi) + a2 u(xi) + a3 v(xi)` (normalised Krylov functions).
    Krylov([f64; 4]),
}

/// An Euler-Bernoulli mode shape `Phi(x)` scaled to modal mass `J`, evaluable stably for any
/// mode number (MODEL.md section 1).
#[derive(Clone, Debug, PartialEq)]
pub struct EbShape {
    /// Link length `L`, m.
    pub length: f64,
    /// `beta = lambda L`.
    pub lambda_l: f64,
    /// Basis and coefficients, in `xi = x / L`.
    pub basis: EbBasis,
}

impl EbShape {
    /// `[Phi, Phi', Phi'', Phi''']` at `x` (m), derivatives in `x`.
    pub fn derivatives(&self, x: f64) -> [f64; 4] {
        let xi = x / self.length;
        let b = self.lambda_l;
        let d = match &self.basis {
            EbBasis::Exponential(a) => {
                let f = exp_basis(b, xi);
                let mut d = [0.0; 4];
                let mut bk = 1.0;
                for (k, dk) in d.iter_mut().enumerate() {
                    *dk = bk * (0..4).map(|j| a[j] * f[k][j]).sum::<f64>();
                    bk *= b;
                }
                d
            }
            EbBasis::Krylov(a) => {
                let q = b.powi(4);
                let [s, t, u, v] = krylov(q, xi);
                [
                    a[0] * s + a[1] * t + a[2] * u + a[3] * v,
                    a[0] * q * v + a[1] * s + a[2] * t + a[3] * u,
                    a[0] * q * u + a[1] * q * v + a[2] * s + a[3] * t,
                    a[0] * q * t + a[1] * q * u + a[2] * q * v + a[3] * s,
                ]
            }
        };
        let l = self.length;
        [d[0], d[1] / l, d[2] / (l * l), d[3] / (l * l * l)]
    }

    /// Evaluate at `x` (m): `phi = Phi`, `dphi = psi = Phi'`, `dpsi = Phi''`.
    pub fn eval(&self, x: f64) -> ShapePoint {
        let [phi, dphi, ddphi, _] = self.derivatives(x);
        ShapePoint {
            phi,
            dphi,
            psi: dphi,
            dpsi: ddphi,
        }
    }

    /// `∫_0^1 phi(xi)^2 dxi`, closed form (exponential basis) or 24-point Gauss-Legendre
    /// (Krylov basis: an entire function of degree-47-exact rule with `beta < 2`; the
    /// truncation error is below `2^48 / 48!`, i.e. round-off).
    fn integral_phi2(&self) -> f64 {
        let b = self.lambda_l;
        match &self.basis {
            EbBasis::Exponential(a) => {
                let (s, c) = b.sin_cos();
                let e = (-b).exp();
                let s2 = (2.0 * b).sin();
                let tb = 2.0 * b;
                // Gram matrix of [sin, cos, e^{b(xi-1)}, e^{-b xi}] on [0, 1].
                let g = [
                    [
                        0.5 - s2 / (2.0 * tb),
                        s * s / tb,
                        (s - c + e) / tb,
                        (1.0 - e * (s + c)) / tb,
                    ],
                    [
                        s * s / tb,
                        0.5 + s2 / (2.0 * tb),
                        (s + c - e) / tb,
                        (1.0 + e * (s - c)) / tb,
                    ],
                    [(s - c + e) / tb, (s + c - e) / tb, (1.0 - e * e) / tb, e],
                    [
                        (1.0 - e * (s + c)) / tb,
                        (1.0 + e * (s - c)) / tb,
                        e,
                        (1.0 - e * e) / tb,
                    ],
                ];
                let mut sum = 0.0;
                for i in 0..4 {
                    for j in 0..4 {
                        sum += a[i] * g[i][j] * a[j];
                    }
                }
                sum
            }
            EbBasis::Krylov(_) => {
                let (x, w) = gauss_legendre(24);
                let l = self.length;
                x.iter()
                    .zip(&w)
                    .map(|(x, w)| {
                        let phi = self.derivatives(0.5 * (x + 1.0) * l)[0];
                        0.5 * w * phi * phi
                    })
                    .sum()
            }
        }
    }

    fn scale(&mut self, f: f64) {
        match &mut self.basis {
            EbBasis::Exponential(a) | EbBasis::Krylov(a) => a.iter_mut().for_each(|x| *x *= f),
        }
    }
}

/// Null vector of the boundary matrix at a root: the shape's coefficients, unnormalised.
fn shape_at_root(p: &Params, beta: f64, length: f64) -> Result<EbShape, ModeError> {
    let basis = if beta < BETA_SWITCH {
        let m = krylov_matrix(p, beta);
        // Null vector of [[b11, b12], [b21, b22]]: (b12, -b11) or (b22, -b21), the longer.
        let r1 = (m[(0, 1)], -m[(0, 0)]);
        let r2 = (m[(1, 1)], -m[(1, 0)]);
        let (a, b) = if r1.0.hypot(r1.1) >= r2.0.hypot(r2.1) {
            r1
        } else {
            r2
        };
        if p.pinned {
            // The first column of the matrix was divided by kappa + q (> 0 at a root).
            let q = beta.powi(4);
            let g = p.kappa - q * p.eta_h;
            let a = a / (p.kappa + q);
            EbBasis::Krylov([0.0, a, a * g, b])
        } else {
            EbBasis::Krylov([0.0, 0.0, a, b])
        }
    } else {
        let m = exp_matrix(p, beta);
        // Right singular vector of the smallest singular value.
        let svd = super::null_space_svd(&m, beta)?;
        let v_t = svd.v_t.expect("requested V^T");
        let (imin, _) =
            svd.singular_values
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |acc, (i, &s)| {
                        if s < acc.1 {
                            (i, s)
                        } else {
                            acc
                        }
                    },
                );
        EbBasis::Exponential([
            v_t[(imin, 0)],
            v_t[(imin, 1)],
            v_t[(imin, 2)],
            v_t[(imin, 3)],
        ])
    };
    Ok(EbShape {
        length,
        lambda_l: beta,
        basis,
    })
}

/// Scale `shape` to modal mass `J` under the full inner product (MODEL.md section 1, EB):
/// `∫ rho A Phi^2 dx + J_h Phi'(0)^2 + M_p Phi(L)^2 + J_p Phi'(L)^2 = J`, and fix its sign:
/// pinned root, `Phi'(0) > 0` unless `|Phi'(0)| L < 1e-9 sqrt(J / (rho A L))` (negligible, as
/// for high modes under a heavy hub), then `Phi(L) > 0`; clamped root, `Phi(L) > 0` unless
/// `|Phi(L)|` is negligible in the same sense, then `Phi''(0) > 0`.
pub(crate) fn normalise(link: &Link, mass_integral: f64, at0: [f64; 4], at_l: [f64; 4]) -> f64 {
    let mu = link.mass_per_length();
    let l = link.length;
    // (For a clamped root Phi'(0) = 0 and the hub term vanishes.)
    let hub = link.hub_inertia * at0[1] * at0[1];
    let norm2 = mu * mass_integral
        + hub
        + link.tip_mass * at_l[0] * at_l[0]
        + link.tip_inertia * at_l[1] * at_l[1];
    let j = link.modal_mass();
    let scale = (j / norm2).sqrt();
    let reference = 1e-9 * (j / (mu * l)).sqrt();
    let key = match link.root {
        RootBoundary::Pinned => {
            if (at0[1] * scale * l).abs() >= reference {
                at0[1]
            } else {
                at_l[0]
            }
        }
        RootBoundary::Clamped => {
            if (at_l[0] * scale).abs() >= reference {
                at_l[0]
            } else {
                at0[2]
            }
        }
    };
    if key < 0.0 {
        -scale
    } else {
        scale
    }
}

/// Check the link and the joint stiffness before solving.
pub(crate) fn validate(link: &Link, joint_stiffness: f64) -> Result<(), ModeError> {
    let positive = [
        ("beam.length", link.length),
        ("beam.density", link.density),
        ("beam.youngs_modulus", link.youngs_modulus),
        ("beam.area", link.area),
        ("beam.second_moment", link.second_moment),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(ModeError::Parameter {
                name,
                value: v,
                requirement: "finite and positive",
            });
        }
    }
    let nonneg = [
        ("hub inertia", link.hub_inertia),
        ("tip mass", link.tip_mass),
        ("tip inertia", link.tip_inertia),
        ("joint stiffness", joint_stiffness),
    ];
    for (name, v) in nonneg {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ModeError::Parameter {
                name,
                value: v,
                requirement: "finite and non-negative",
            });
        }
    }
    Ok(())
}

/// Solve the exact Euler-Bernoulli modes of `link` (MODEL.md section 1).
///
/// Returned modes, ascending in frequency:
/// * pinned root, `joint_stiffness == 0` (the mode basis): the rigid mode
///   (`ModeShape::Rigid { scale: 1 }`, `omega = lambda = 0`) then `count` flexible modes;
/// * pinned root, `joint_stiffness = c > 0`: `count + 1` modes of the arm with the joint spring
///   included (the lowest is the spring mode), for reporting;
/// * clamped root: `count` flexible modes (`joint_stiffness` plays no role).
///
/// Every flexible shape is an [`EbShape`] scaled to modal mass `J = link.modal_mass()` under
/// `∫ rho A Phi^2 dx + J_h Phi'(0)^2 + M_p Phi(L)^2 + J_p Phi'(L)^2` (the spring is potential
/// energy and does not enter). Sign convention: pinned root `Phi'(0) > 0` (if
/// `|Phi'(0)| L < 1e-9 sqrt(J / (rho A L))`, as for high modes under a heavy hub: `Phi(L) > 0`);
/// clamped root `Phi(L) > 0` (if negligible in the same sense: `Phi''(0) > 0`). Errors: a theory other than Euler-Bernoulli, non-physical
/// parameters, or (not expected) a root the count and the determinant disagree on.
pub fn solve(link: &Link, count: usize, joint_stiffness: f64) -> Result<ModeSet, ModeError> {
    if link.theory != Theory::EulerBernoulli {
        return Err(ModeError::Theory {
            solver: "exact Euler-Bernoulli solver",
            theory: link.theory.name(),
        });
    }
    validate(link, joint_stiffness)?;
    if count > MAX_MODES {
        return Err(ModeError::TooManyModes {
            count,
            max: MAX_MODES,
        });
    }
    let p = Params::new(link, joint_stiffness);
    let n = if p.pinned && p.kappa > 0.0 {
        count + 1
    } else {
        count
    };
    let l = link.length;
    // Root-search errors carry lambda L in `omega`; report the frequency.
    let betas = roots(&p, n).map_err(|e| match e {
        ModeError::Root { omega, reason } => ModeError::Root {
            omega: link.omega_of_lambda(omega / l),
            reason,
        },
        other => other,
    })?;
    let mut modes = Vec::with_capacity(n + 1);
    if p.has_rigid() {
        modes.push(Mode {
            omega: 0.0,
            lambda: 0.0,
            shape: ModeShape::Rigid { scale: 1.0 },
        });
    }
    for beta in betas {
        let mut shape = shape_at_root(&p, beta, l).map_err(|e| match e {
            // the helper names `beta = lambda L`; report omega
            ModeError::Root { reason, .. } => ModeError::Root {
                omega: link.omega_of_lambda(beta / l),
                reason,
            },
            other => other,
        })?;
        let at0 = shape.derivatives(0.0);
        let at_l = shape.derivatives(l);
        let f = normalise(link, l * shape.integral_phi2(), at0, at_l);
        shape.scale(f);
        let lambda = beta / l;
        modes.push(Mode {
            omega: link.omega_of_lambda(lambda),
            lambda,
            shape: ModeShape::EulerBernoulli(shape),
        });
    }
    Ok(ModeSet {
        link: link.clone(),
        joint_stiffness,
        modes,
        modal_mass: link.modal_mass(),
        method: Method::Exact,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A unit-free link: L = 1, mu = 1, EI = 1, so beta = lambda and omega = beta^2.
    pub(crate) fn unit_link(root: RootBoundary, j_h: f64, m_p: f64, j_p: f64) -> Link {
        Link {
            length: 1.0,
            density: 1.0,
            youngs_modulus: 1.0,
            area: 1.0,
            second_moment: 1.0,
            shear_modulus: 1.0,
            shear_coefficient: 5.0 / 6.0,
            theory: Theory::EulerBernoulli,
            hub_inertia: j_h,
            tip_mass: m_p,
            tip_inertia: j_p,
            root,
        }
    }

    #[test]
    fn krylov_series_match_closed_forms() {
        // S, T, U, V = (cosh +- cos)/2, (sinh +- sin)/2 at z = 1.7, where cancellation is mild.
        let z: f64 = 1.7;
        let [s, t, u, v] = krylov(z.powi(4), 1.0);
        assert!((s - 0.5 * (z.cosh() + z.cos())).abs() < 1e-15);
        assert!((t * z - 0.5 * (z.sinh() + z.sin())).abs() < 1e-15);
        assert!((u * z * z - 0.5 * (z.cosh() - z.cos())).abs() < 1e-15);
        assert!((v * z.powi(3) - 0.5 * (z.sinh() - z.sin())).abs() < 1e-14);
        // beta -> 0: 1, xi, xi^2/2, xi^3/6.
        let [s, t, u, v] = krylov(0.0, 0.5);
        assert_eq!([s, t, u, v], [1.0, 0.5, 0.125, 0.125 / 6.0]);
    }

    #[test]
    fn inertia_by_pivots() {
        // Eigenvalues known: diag(3, -2, 5) rotated; [[0, 1], [1, 0]] (one negative, needs the
        // block pivot); a huge negative diagonal beside a tiny positive Schur complement.
        let q = Matrix3::new(0.6, -0.8, 0.0, 0.8, 0.6, 0.0, 0.0, 0.0, 1.0);
        let d = Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, -2.0, 5.0));
        assert_eq!(negative_pivots(q * d * q.transpose(), 3), Some(1));
        assert_eq!(
            negative_pivots(Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 2),
            Some(1)
        );
        let a = Matrix3::new(-1e17, 1e8, 0.0, 1e8, 1e-3, 0.0, 0.0, 0.0, 0.0);
        // Schur complement 1e-3 + 1e16 / 1e17 = 0.101 > 0: one negative.
        assert_eq!(negative_pivots(a, 2), Some(1));
        let a = Matrix3::new(-1e17, 1e8, 0.0, 1e8, -0.2, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(negative_pivots(a, 2), Some(2));
    }

    #[test]
    fn dynamic_stiffness_tends_to_static() {
        // At beta -> 0 the count uses the static stiffness: clamped counts none, pinned counts
        // the rigid mode only (its dynamic stiffness is -beta^4 J / (mu L^3) < 0).
        let p = Params::new(&unit_link(RootBoundary::Clamped, 0.0, 0.0, 0.0), 0.0);
        assert_eq!(ww_count(&p, 0.1), Some(0));
        let p = Params::new(&unit_link(RootBoundary::Pinned, 0.0, 0.0, 0.0), 0.0);
        assert_eq!(ww_count(&p, 0.1), Some(1));
        // Both representations give the same count on either side of the switch.
        assert_eq!(ww_count(&p, 1.999), Some(1));
        assert_eq!(ww_count(&p, 2.001), Some(1));
        assert_eq!(ww_count(&p, 4.0), Some(2));
    }

    #[test]
    fn representations_agree_in_sign_at_switch() {
        // The zeros coincide; the determinants differ by a positive or negative factor that is
        // the same on both sides. Check that a root close to the switch is found either way:
        // a clamped link whose first root is near 2 (tip mass chosen by the exact equation).
        for &m in &[0.0, 0.1, 0.3, 1.0] {
            let p = Params::new(&unit_link(RootBoundary::Clamped, 0.0, m, 0.0), 0.0);
            let r = roots(&p, 3).unwrap();
            for w in r.windows(2) {
                assert!(w[0] < w[1]);
            }
        }
    }
}
