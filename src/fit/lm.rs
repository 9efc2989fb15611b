//! A small bounded Levenberg-Marquardt least-squares solver: minimise `S(x) = r(x)^T r(x)` over
//! the box `lo <= x <= hi`, the residuals `r` already weighted (`r_k = (model_k - data_k) /
//! sigma_k`).
//!
//! **Why our own and not the `levenberg-marquardt` crate.** That crate (a MINPACK port) has no
//! bounds, takes the Jacobian from a sequential callback and has no notion of a trial point the
//! model refuses. Here a trial point can fail (the scenario's validation refuses the value, the
//! run diverges): the step is then rejected like one that raised the cost. The Jacobian's
//! columns are evaluated in parallel (rayon), which is what makes a fit of a time simulation
//! fast.
//!
//! **The iteration** (Marquardt 1963, with Nielsen's damping update, IMM report 1999):
//! at `x` with `J = dr/dx`, `g = J^T r`, `A = J^T J`, solve `(A + lambda D) delta = -g` with
//! `D = diag(A)` (kept at its largest value seen, as MINPACK does, so that a parameter whose
//! column vanishes at one point is not given an unbounded step), project `x + delta` onto the
//! box (a bound a step would cross is hit, the step along it kept), and accept the trial if
//! `S` drops. The gain ratio `rho = (S - S_trial) / (delta^T (lambda D delta - g))` sets the new
//! `lambda = lambda max(1/3, 1 - (2 rho - 1)^3)` on acceptance, `lambda nu`, `nu = 2 nu` on
//! rejection.
//!
//! **The Jacobian** by forward differences, `J_j = (r(x + h_j e_j) - r(x)) / h_j` with
//! `h_j = sqrt(eps) max(|x_j|, typ_j)` (`eps` the machine epsilon, `typ_j` the parameter's
//! scale): the model is deterministic and smooth in its parameters, so the error of `J` is
//! `O(sqrt(eps))` relative (truncation `h f''/2` and rounding `eps f / h` balanced). At a
//! bound the difference is taken inwards. [`central_jacobian`] (steps `eps^(1/3) max(|x|,
//! typ)`, error `O(eps^(2/3))`) gives the Jacobian at the optimum for the standard errors.
//!
//! **Convergence**: the relative step `max_j |delta_j| / max(|x_j|, typ_j) < x_tol`, or the
//! actual and predicted relative decrease of `S` both below `f_tol`, or `S` zero to rounding
//! ([`Options::zero_cost`]),
//! or, when no step lowers `S` any more, the projected scaled gradient `max_j |g_j| max(|x_j|,
//! typ_j) / S` below `g_tol` or the gain of a Gauss-Newton step `g^T A^-1 g` at the rounding
//! of `S`. Parameters at a bound that the gradient pushes outwards are held there and the step
//! solved for the others (active set). Each outer iteration costs one Jacobian (`n` model evaluations in
//! parallel) and one or a few trial evaluations.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A least-squares problem: weighted residuals at a parameter vector, or why there are none.
pub trait Residuals: Sync {
    /// Why a point has no residuals (refused by validation, a run that failed).
    type Error: Send;
    /// `r(x)`, always of the same length.
    ///
    /// # Errors
    /// The problem's own error for a point it cannot evaluate.
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, Self::Error>;
}

/// A stalled iteration whose remaining Gauss-Newton step is below this many standard errors of
/// the estimate counts as converged (see [`minimize`]).
pub const NEGLIGIBLE_STEP: f64 = 1e-3;

/// Options of [`minimize`].
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Largest number of outer iterations (Jacobians).
    pub max_iterations: usize,
    /// Relative step below which the iteration has converged.
    pub x_tol: f64,
    /// Relative decrease of `S` below which the iteration has converged.
    pub f_tol: f64,
    /// Scaled projected gradient below which a stalled iteration counts as converged.
    pub g_tol: f64,
    /// `S` at or below which the residual counts as zero (the model reproduces the data to
    /// rounding), set by the caller from its data's scale.
    pub zero_cost: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iterations: 100,
            x_tol: 1e-10,
            f_tol: 1e-14,
            g_tol: 1e-8,
            zero_cost: 0.0,
        }
    }
}

/// The box and the scale of each parameter.
#[derive(Clone, Debug)]
pub struct Bounds {
    /// Lower bounds (`-inf` for none).
    pub lower: Vec<f64>,
    /// Upper bounds (`+inf` for none).
    pub upper: Vec<f64>,
    /// The parameters' scales `typ_j > 0` (the size of a parameter near zero).
    pub typical: Vec<f64>,
}

impl Bounds {
    fn clip(&self, x: &mut [f64]) {
        for (j, v) in x.iter_mut().enumerate() {
            *v = v.clamp(self.lower[j], self.upper[j]);
        }
    }
    fn scale(&self, x: &[f64], j: usize) -> f64 {
        x[j].abs().max(self.typical[j])
    }
}

/// The outcome of [`minimize`].
#[derive(Clone, Debug)]
pub struct Report {
    /// The parameters at the end.
    pub x: Vec<f64>,
    /// `r(x)`.
    pub residuals: Vec<f64>,
    /// `S(x) = r^T r`.
    pub cost: f64,
    /// Outer iterations taken.
    pub iterations: usize,
    /// Model evaluations made.
    pub evaluations: usize,
    /// Whether a convergence test passed (module docs).
    pub converged: bool,
    /// Which test ended the iteration.
    pub reason: &'static str,
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Evaluate `r` at many points in parallel.
fn evaluate_all<P: Residuals>(p: &P, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, P::Error>> {
    points.par_iter().map(|x| p.residuals(x)).collect()
}

/// The forward-difference Jacobian at `x` with `r0 = r(x)` (module docs), its columns in
/// parallel (outwards from a bound: inwards), with the number of evaluations. A column whose
/// evaluation fails is zero (the parameter then looks unidentifiable there).
pub fn forward_jacobian<P: Residuals>(
    p: &P,
    x: &[f64],
    r0: &[f64],
    b: &Bounds,
) -> (DMatrix<f64>, usize) {
    let n = x.len();
    let points: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let h = f64::EPSILON.sqrt() * b.scale(x, j);
            let mut xp = x.to_vec();
            xp[j] = if x[j] + h <= b.upper[j] {
                x[j] + h
            } else {
                x[j] - h
            };
            xp[j] = xp[j].clamp(b.lower[j], b.upper[j]);
            xp
        })
        .collect();
    let rs = evaluate_all(p, &points);
    let mut jac = DMatrix::zeros(r0.len(), n);
    for (j, r) in rs.iter().enumerate() {
        let h = points[j][j] - x[j];
        if let (Ok(rp), true) = (r, h != 0.0) {
            for (i, (a, c)) in rp.iter().zip(r0).enumerate() {
                jac[(i, j)] = (a - c) / h;
            }
        }
    }
    (jac, n)
}

/// The central-difference Jacobian at `x` (steps `eps^(1/3) max(|x_j|, typ_j)`, module docs);
/// one-sided (forward-difference steps) where a bound is closer than the step.
pub fn central_jacobian<P: Residuals>(
    p: &P,
    x: &[f64],
    r0: &[f64],
    b: &Bounds,
) -> (DMatrix<f64>, usize) {
    let n = x.len();
    let m = r0.len();
    let mut points = Vec::with_capacity(2 * n);
    for j in 0..n {
        let h = f64::EPSILON.cbrt() * b.scale(x, j);
        let (up, down) = (x[j] + h <= b.upper[j], x[j] - h >= b.lower[j]);
        let h = if up && down {
            h
        } else {
            f64::EPSILON.sqrt() * b.scale(x, j)
        };
        for s in [h, -h] {
            let mut xp = x.to_vec();
            xp[j] = (x[j] + s).clamp(b.lower[j], b.upper[j]);
            points.push(xp);
        }
    }
    let rs = evaluate_all(p, &points);
    let mut jac = DMatrix::zeros(m, n);
    for j in 0..n {
        let (xp, xm) = (points[2 * j][j], points[2 * j + 1][j]);
        let col: Option<Vec<f64>> = match (&rs[2 * j], &rs[2 * j + 1]) {
            (Ok(rp), Ok(rm)) if xp > xm => Some(
                rp.iter()
                    .zip(rm)
                    .map(|(a, c)| (a - c) / (xp - xm))
                    .collect(),
            ),
            (Ok(rp), _) if xp > x[j] => Some(
                rp.iter()
                    .zip(r0)
                    .map(|(a, c)| (a - c) / (xp - x[j]))
                    .collect(),
            ),
            (_, Ok(rm)) if xm < x[j] => Some(
                r0.iter()
                    .zip(rm)
                    .map(|(a, c)| (a - c) / (x[j] - xm))
                    .collect(),
            ),
            _ => None,
        };
        if let Some(col) = col {
            for (i, v) in col.into_iter().enumerate() {
                jac[(i, j)] = v;
            }
        }
    }
    (jac, points.len())
}

/// Minimise `r^T r` over the box from `x0` (module docs).
///
/// # Errors
/// The problem's error at `x0`: there is nothing to start from.
pub fn minimize<P: Residuals>(
    p: &P,
    x0: &[f64],
    b: &Bounds,
    opts: &Options,
) -> Result<Report, P::Error> {
    let n = x0.len();
    let mut x = x0.to_vec();
    b.clip(&mut x);
    let mut r = p.residuals(&x)?;
    let mut s = cost(&r);
    let mut evaluations = 1;
    let mut lambda = -1.0_f64;
    let mut nu = 2.0;
    let mut diag = vec![0.0_f64; n];
    let tiny = f64::MIN_POSITIVE.sqrt();
    let done = |x: Vec<f64>, r, s, it, ev, conv, reason| Report {
        x,
        residuals: r,
        cost: s,
        iterations: it,
        evaluations: ev,
        converged: conv,
        reason,
    };
    for iteration in 1..=opts.max_iterations {
        if s <= opts.zero_cost.max(tiny) {
            return Ok(done(
                x,
                r,
                s,
                iteration - 1,
                evaluations,
                true,
                "zero residual",
            ));
        }
        let (jac, ev) = forward_jacobian(p, &x, &r, b);
        evaluations += ev;
        let rv = DVector::from_column_slice(&r);
        let g = jac.tr_mul(&rv);
        let a = jac.tr_mul(&jac);
        for j in 0..n {
            diag[j] = diag[j].max(a[(j, j)]).max(tiny);
        }
        if lambda < 0.0 {
            lambda = 1e-3 * (0..n).map(|j| a[(j, j)]).fold(0.0, f64::max).max(tiny);
            lambda /= diag.iter().copied().fold(0.0, f64::max);
        }
        // the active bounds: a parameter at a bound that the descent direction -g pushes out
        // of the box is held there, and the step solved for the others (so that the coupling
        // in A does not bend their step by a component the projection then removes)
        let active: Vec<bool> = (0..n)
            .map(|j| (x[j] <= b.lower[j] && g[j] > 0.0) || (x[j] >= b.upper[j] && g[j] < 0.0))
            .collect();
        let free: Vec<usize> = (0..n).filter(|&j| !active[j]).collect();
        // the projected gradient: the components of the active bounds vanish
        let grad_scaled = free
            .iter()
            .map(|&j| g[j].abs() * b.scale(&x, j))
            .fold(0.0, f64::max);
        if grad_scaled <= opts.g_tol * s.max(tiny) {
            return Ok(done(x, r, s, iteration, evaluations, true, "gradient"));
        }
        // what a Gauss-Newton step could still gain, `g^T A^-1 g` over the free parameters:
        // at or below the rounding of `S` when no step lowers `S` any more, the iterate is
        // as good as the arithmetic allows
        let gain = {
            let k = free.len();
            let m = DMatrix::from_fn(k, k, |i, j| a[(free[i], free[j])]);
            let gf = DVector::from_iterator(k, free.iter().map(|&j| g[j]));
            m.cholesky()
                .map_or(f64::INFINITY, |c| gf.dot(&c.solve(&gf)))
        };
        let rounding = opts.f_tol.max(64.0 * f64::EPSILON) * s;
        // statistically negligible: with the covariance s^2 A^-1 of the estimate
        // (s^2 = S / (m - n)), `gain / s^2 = g^T A^-1 g / s^2` is the squared length of the
        // remaining Gauss-Newton step in standard errors; below (1e-3)^2 the step cannot move
        // an estimate by a thousandth of its error bar, so a stall there is a converged fit
        // (a forward-difference gradient is never exactly zero at the minimum)
        let dof = r.len().saturating_sub(n).max(1) as f64;
        let negligible = gain <= NEGLIGIBLE_STEP * NEGLIGIBLE_STEP * s / dof;
        loop {
            let k = free.len();
            let mut m = DMatrix::from_fn(k, k, |i, j| a[(free[i], free[j])]);
            for (i, &j) in free.iter().enumerate() {
                m[(i, i)] += lambda * diag[j];
            }
            let Some(chol) = m.cholesky() else {
                lambda *= nu;
                nu *= 2.0;
                if lambda > 1e20 {
                    return Ok(done(x, r, s, iteration, evaluations, false, "singular"));
                }
                continue;
            };
            let rhs = DVector::from_iterator(k, free.iter().map(|&j| -g[j]));
            let reduced = chol.solve(&rhs);
            let mut delta = vec![0.0; n];
            for (i, &j) in free.iter().enumerate() {
                delta[j] = reduced[i];
            }
            let mut xt: Vec<f64> = (0..n).map(|j| x[j] + delta[j]).collect();
            b.clip(&mut xt);
            let step: Vec<f64> = (0..n).map(|j| xt[j] - x[j]).collect();
            let rel_step = (0..n)
                .map(|j| step[j].abs() / b.scale(&x, j))
                .fold(0.0, f64::max);
            let predicted: f64 = (0..n)
                .map(|j| step[j] * (lambda * diag[j] * step[j] - g[j]))
                .sum();
            let trial = p.residuals(&xt);
            evaluations += 1;
            let accepted = match trial {
                Ok(rt) => {
                    let st = cost(&rt);
                    if st < s {
                        let rho = (s - st) / predicted.max(tiny);
                        let decrease = (s - st) / s;
                        let small = decrease < opts.f_tol && predicted / s < opts.f_tol;
                        x = xt;
                        r = rt;
                        s = st;
                        lambda *= (1.0_f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                        nu = 2.0;
                        if rel_step < opts.x_tol {
                            return Ok(done(x, r, s, iteration, evaluations, true, "step"));
                        }
                        if small {
                            return Ok(done(x, r, s, iteration, evaluations, true, "cost"));
                        }
                        true
                    } else {
                        if rel_step < opts.x_tol * 1e-3 {
                            // the step no longer moves the parameters: as far as S goes
                            let conv = grad_scaled <= opts.g_tol * s.max(tiny)
                                || gain <= rounding
                                || negligible;
                            return Ok(done(x, r, s, iteration, evaluations, conv, "stalled"));
                        }
                        false
                    }
                }
                Err(_) => false,
            };
            if accepted {
                break;
            }
            lambda *= nu;
            nu *= 2.0;
            if lambda > 1e20 {
                let conv =
                    grad_scaled <= opts.g_tol * s.max(tiny) || gain <= rounding || negligible;
                return Ok(done(x, r, s, iteration, evaluations, conv, "stalled"));
            }
        }
    }
    let it = opts.max_iterations;
    Ok(done(x, r, s, it, evaluations, false, "iteration limit"))
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rosenbrock;
    impl Residuals for Rosenbrock {
        type Error = ();
        fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, ()> {
            Ok(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]])
        }
    }

    fn free(n: usize) -> Bounds {
        Bounds {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            typical: vec![1.0; n],
        }
    }

    /// Rosenbrock's valley from the classic start (-1.2, 1): the minimum (1, 1) to rounding.
    #[test]
    fn rosenbrock_reaches_its_minimum() {
        let rep = minimize(&Rosenbrock, &[-1.2, 1.0], &free(2), &Options::default()).unwrap();
        assert!(rep.converged, "{rep:?}");
        for v in &rep.x {
            assert!((v - 1.0).abs() < 1e-8, "{rep:?}");
        }
    }

    /// With the box `x_0 <= 0.5` the constrained minimum is on the bound: `x = (0.5, 0.25)`
    /// (on `x_0 = 0.5` the cost `100 (x_1 - 0.25)^2 + 0.25` is least at `x_1 = 0.25`).
    #[test]
    fn a_bound_is_respected_and_the_minimum_on_it_found() {
        let mut b = free(2);
        b.upper[0] = 0.5;
        let rep = minimize(&Rosenbrock, &[-1.2, 1.0], &b, &Options::default()).unwrap();
        assert!(rep.converged, "{rep:?}");
        assert_eq!(rep.x[0], 0.5);
        assert!((rep.x[1] - 0.25).abs() < 1e-8, "{rep:?}");
    }

    /// `y = a exp(-k t)` sampled without noise: `(a, k)` recovered to rounding from 40 % off;
    /// a point the model refuses (`k < 0`) only rejects the step.
    #[test]
    fn an_exponential_decay_is_recovered() {
        struct Decay(Vec<f64>, Vec<f64>);
        impl Residuals for Decay {
            type Error = &'static str;
            fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, &'static str> {
                if x[1] < 0.0 {
                    return Err("k must be positive");
                }
                Ok(self
                    .0
                    .iter()
                    .zip(&self.1)
                    .map(|(t, y)| x[0] * (-x[1] * t).exp() - y)
                    .collect())
            }
        }
        let t: Vec<f64> = (0..50).map(|k| 0.1 * k as f64).collect();
        let y = t.iter().map(|t| 2.5 * (-1.3 * t).exp()).collect();
        let p = Decay(t, y);
        let rep = minimize(&p, &[1.5, 1.8], &free(2), &Options::default()).unwrap();
        assert!(rep.converged, "{rep:?}");
        assert!((rep.x[0] / 2.5 - 1.0).abs() < 1e-10, "{rep:?}");
        assert!((rep.x[1] / 1.3 - 1.0).abs() < 1e-10, "{rep:?}");
        // the central-difference Jacobian at the optimum against the closed form
        let b = free(2);
        let (jac, _) = central_jacobian(&p, &rep.x, &rep.residuals, &b);
        for (i, t) in p.0.iter().enumerate() {
            let e = (-rep.x[1] * t).exp();
            assert!((jac[(i, 0)] - e).abs() < 1e-9);
            assert!((jac[(i, 1)] + rep.x[0] * t * e).abs() < 1e-9);
        }
    }
}
