//! Sum-of-exponentials compression of the Grunwald-Letnikov weights (MODEL.md section 2: the
//! O(N log N) kernel-compression history), after Jiang, Zhang, Zhang and Zhang (2017) and Baffet
//! and Hesthaven (2017), here for the discrete weights themselves.
//!
//! **Representation.** For `0 < alpha < 1` the weights `b_j = Gamma(j - alpha) / (Gamma(-alpha)
//! Gamma(j + 1))` are moments of a positive measure: with the Beta integral
//! `Gamma(j-alpha)/Gamma(j+1) = 1/Gamma(1+alpha) int_0^1 s^(j-1-alpha) (1-s)^alpha ds`, the
//! reflection `Gamma(-alpha) Gamma(1+alpha) = -pi / sin(pi alpha)` and `s = e^-u`,
//! ```text
//! b_j = -(sin(pi alpha)/pi) int_0^inf e^(-(j - alpha) u) (1 - e^-u)^alpha du,   j >= 1.
//! ```
//! A quadrature `u_k, omega_k` of that integral gives `b_j ~ sum_k C_k r_k^j`, `r_k = e^(-u_k)`,
//! `C_k = -(sin(pi alpha)/pi) omega_k e^(alpha u_k) (1 - e^(-u_k))^alpha`, all `C_k < 0`.
//!
//! **Quadrature** for the lags `J <= j <= N` (`J` = [`NEAR`], the near field summed directly):
//! - `[0, delta]`, `delta = 1/N`: Gauss-Jacobi with the weight `u^alpha` (Golub-Welsch), the
//!   integrand `e^(-(j-alpha)u) ((1-e^-u)/u)^alpha` being smooth there and `(j - alpha) u <= 1`.
//! - `[delta, U]`, `U = 40 / (J - 1)`: geometric intervals of ratio 2, Gauss-Legendre on each.
//! - `(U, inf)` dropped: its share is `<= e^(-(j-alpha) U) / (j - alpha)`, relatively
//!   `<~ e^(-39) J^alpha / Gamma(1+alpha) < 1e-15` of `|b_j| ~ Gamma(1+alpha)^-1 ... j^(-1-alpha)`.
//!
//! The node counts ([`JACOBI_NODES`], [`LEGENDRE_NODES`]) were chosen by the measured maximum
//! relative error `max_{J<=j<=N} |b~_j - b_j| / |b_j|` (unit test `soe_weights_relative_error`,
//! every `j` up to `N = 10^6`, and sampled `j` up to `10^8`): below [`WEIGHT_TOLERANCE`]. The same
//! error is measured at construction on a geometric sample of `j` ([`Soe::weight_error`]).
//!
//! **What it buys for the history sum.** All `b_j` (`j >= 1`) have one sign and
//! `sum_{j>=1} |b_j| = 1` (`sum_j b_j = 0`, `b_0 = 1`), so the far-field error of a lag sum is
//! `|sum_j (b~_j - b_j) x_{n-j}| <= eps_w sum_j |b_j| |x_{n-j}| <= eps_w max |x|`, with
//! `eps_w` the relative weight error. Rounding: the recurrences `H_k <- r_k H_k + x` and the
//! sum `sum_k C_k r_k^J H_k` have terms of one sign, error `~ K eps max|x|`.
//!
//! Memory `O((K + J) d)`, `K = JACOBI_NODES + LEGENDRE_NODES log2(U N)` (about 400 at `N = 1e7`);
//! work `O(K d)` per step.

/// Lags `1..NEAR-1` are summed directly from a ring buffer.
pub const NEAR: usize = 64;
/// Gauss-Jacobi nodes on `[0, 1/N]`.
pub const JACOBI_NODES: usize = 12;
/// Gauss-Legendre nodes per dyadic interval.
pub const LEGENDRE_NODES: usize = 12;
/// Stated bound on the relative error of the compressed weights, `|b~_j - b_j| / |b_j|`,
/// `NEAR <= j <= N` (measured, see the module docs: at most 9.2e-12 over every `j <= 10^6` for
/// `alpha` in {0.1, 1/3, 0.5, 0.9, 0.99}, largest near `j = N`, against the recurrence
/// [`super::grunwald_letnikov_weights`], whose own rounding grows with `j`).
pub const WEIGHT_TOLERANCE: f64 = 5e-11;

/// The exponentials `(r_k, C_k)` with `b_j ~ sum_k C_k r_k^j` for `NEAR <= j <= steps`.
pub fn exponentials(alpha: f64, steps: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(alpha > 0.0 && alpha < 1.0, "soe: 0 < alpha < 1");
    let n = steps.max(NEAR) as f64;
    let delta = 1.0 / n;
    let upper = 40.0 / (NEAR as f64 - 1.0);
    let pref = -(std::f64::consts::PI * alpha).sin() / std::f64::consts::PI;
    let (mut r, mut c) = (Vec::new(), Vec::new());
    // [0, delta], weight u^alpha: u = delta (1 + x)/2, u^alpha du = (delta/2)^(1+alpha) (1+x)^alpha dx
    let (xj, wj) = gauss_jacobi(JACOBI_NODES, alpha);
    let scale = (delta / 2.0).powf(1.0 + alpha);
    for (x, w) in xj.iter().zip(&wj) {
        let u = delta * (1.0 + x) / 2.0;
        let g = (-(-u).exp_m1() / u).powf(alpha);
        r.push((-u).exp());
        c.push(pref * w * scale * (alpha * u).exp() * g);
    }
    let (xl, wl) = gauss_legendre(LEGENDRE_NODES);
    let mut a = delta;
    while a < upper {
        let b = 2.0 * a;
        let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
        for (x, w) in xl.iter().zip(&wl) {
            let u = -(-(mid + half * x)).exp().ln();
            r.push((-u).exp());
            c.push(pref * w * half * (alpha * u).exp() * (-(-u).exp_m1()).powf(alpha));
        }
        a = b;
    }
    (r, c)
}

/// Number of exponentials [`exponentials`] returns for `steps`.
pub fn exponential_count(steps: usize) -> usize {
    let delta = 1.0 / steps.max(NEAR) as f64;
    let upper = 40.0 / (NEAR as f64 - 1.0);
    let mut a = delta;
    let mut intervals = 0;
    while a < upper {
        a *= 2.0;
        intervals += 1;
    }
    JACOBI_NODES + LEGENDRE_NODES * intervals
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`: Newton on the three-term recurrence of
/// `P_q` from the Chebyshev-like guesses `cos(pi (i - 1/4)/(q + 1/2))` (nodes to round-off).
pub fn gauss_legendre(q: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut w) = (vec![0.0; q], vec![0.0; q]);
    for i in 0..q {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=q {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = q as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Gauss-Jacobi nodes and weights on `[-1, 1]` for the weight `(1 + x)^beta` by Golub-Welsch:
/// the eigenvalues of the Jacobi matrix of the recurrence (`a = 0`, `b = beta`)
/// `alpha_n = (b^2 - a^2)/((2n+a+b)(2n+a+b+2))`,
/// `beta_n = 4n(n+a)(n+b)(n+a+b)/((2n+a+b)^2 (2n+a+b+1)(2n+a+b-1))`, weights
/// `mu_0 v_0k^2`, `mu_0 = 2^(a+b+1) Gamma(a+1) Gamma(b+1)/Gamma(a+b+2)`.
pub fn gauss_jacobi(q: usize, beta: f64) -> (Vec<f64>, Vec<f64>) {
    let a = 0.0;
    let b = beta;
    let mut m = nalgebra::DMatrix::<f64>::zeros(q, q);
    for n in 0..q {
        let s = 2.0 * n as f64 + a + b;
        m[(n, n)] = (b * b - a * a) / (s * (s + 2.0));
        if n + 1 < q {
            let k = (n + 1) as f64;
            let s = 2.0 * k + a + b;
            let bn = 4.0 * k * (k + a) * (k + b) * (k + a + b) / (s * s * (s + 1.0) * (s - 1.0));
            m[(n, n + 1)] = bn.sqrt();
            m[(n + 1, n)] = bn.sqrt();
        }
    }
    use super::gamma;
    let mu0 = 2f64.powf(a + b + 1.0) * gamma(a + 1.0) * gamma(b + 1.0) / gamma(a + b + 2.0);
    let eig = m.symmetric_eigen();
    let mut pairs: Vec<(f64, f64)> = (0..q)
        .map(|k| (eig.eigenvalues[k], mu0 * eig.eigenvectors[(0, k)].powi(2)))
        .collect();
    pairs.sort_by(|p, q| p.0.total_cmp(&q.0));
    pairs.into_iter().unzip()
}

/// The online far-field sum `sum_{j=NEAR..n} b~_j x_{n-j}` as `sum_k C_k r_k^NEAR H_k`,
/// `H_k(n) = sum_{m <= n-NEAR} r_k^(n-NEAR-m) x_m`, updated by `H_k <- r_k H_k + x_{n+1-NEAR}`.
/// The update and the sum are one pass over the `H_k` (stored per component, contiguous in `k`,
/// so that the loop vectorises); the sum is kept for the next lag sum.
#[derive(Clone, Debug)]
pub struct Soe {
    r: Vec<f64>,
    /// `C_k r_k^NEAR`.
    coef: Vec<f64>,
    /// `H_k` of component `c` at `c * K + k`.
    state: Vec<f64>,
    /// `sum_k C_k r_k^NEAR H_k` per component, as of the last fold.
    far: Vec<f64>,
    weight_error: f64,
}

impl Soe {
    /// The compressed far field of the GL weights of order `alpha` for `steps` steps.
    pub fn new(alpha: f64, steps: usize, dim: usize) -> Self {
        let (r, c) = exponentials(alpha, steps);
        let coef: Vec<f64> = r
            .iter()
            .zip(&c)
            .map(|(r, c)| c * r.powi(NEAR as i32))
            .collect();
        let weight_error = sampled_error(alpha, steps, &r, &c);
        Soe {
            state: vec![0.0; r.len() * dim],
            far: vec![0.0; dim],
            r,
            coef,
            weight_error,
        }
    }

    /// Number of exponentials `K`.
    pub fn len(&self) -> usize {
        self.r.len()
    }

    /// Whether there are none (never, for `0 < alpha < 1`).
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }

    /// Maximum relative weight error `|b~_j - b_j| / |b_j|` measured at construction on a
    /// geometric sample of about 30 lags per decade of `[NEAR, steps]`, against the recurrence.
    pub fn weight_error(&self) -> f64 {
        self.weight_error
    }

    /// Fold `x_m` (the value leaving the near field) into every `H_k`, and form the far sum.
    pub fn fold(&mut self, x: &[f64]) {
        let k = self.r.len();
        for (c, xc) in x.iter().enumerate() {
            let h = &mut self.state[c * k..(c + 1) * k];
            let mut s = [0.0; 4];
            let mut hs = h.chunks_exact_mut(4);
            let mut rs = self.r.chunks_exact(4);
            let mut cs = self.coef.chunks_exact(4);
            for ((h4, r4), c4) in (&mut hs).zip(&mut rs).zip(&mut cs) {
                for i in 0..4 {
                    h4[i] = r4[i] * h4[i] + xc;
                    s[i] += c4[i] * h4[i];
                }
            }
            let mut tail = 0.0;
            for ((hv, rv), cv) in hs
                .into_remainder()
                .iter_mut()
                .zip(rs.remainder())
                .zip(cs.remainder())
            {
                *hv = rv * *hv + xc;
                tail += cv * *hv;
            }
            self.far[c] = (s[0] + s[1]) + (s[2] + s[3]) + tail;
        }
    }

    /// `out += sum_k C_k r_k^NEAR H_k`.
    pub fn add_far(&self, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(&self.far) {
            *o += f;
        }
    }

    /// Bytes held (the exponentials and the states).
    pub fn bytes(&self) -> usize {
        8 * (2 * self.r.len() + self.state.len() + self.far.len())
    }
}

/// `max |sum_k c_k r_k^j - b_j| / |b_j|` over a geometric sample of `j` in `[NEAR, steps]`, the
/// `b_j` by the GL recurrence streamed (O(steps) time, O(1) memory).
fn sampled_error(alpha: f64, steps: usize, r: &[f64], c: &[f64]) -> f64 {
    let mut b = 1.0;
    let mut next = NEAR as f64;
    let mut worst: f64 = 0.0;
    for j in 1..=steps {
        b *= 1.0 - (1.0 + alpha) / j as f64;
        if j >= NEAR && (j as f64 >= next || j == steps) {
            let approx: f64 = r.iter().zip(c).map(|(r, c)| c * r.powi(j as i32)).sum();
            worst = worst.max(((approx - b) / b).abs());
            next = (next * 1.08).max(j as f64 + 1.0);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fractional::grunwald_letnikov_weights;

    #[test]
    fn quadratures_integrate_polynomials() {
        let (x, w) = gauss_legendre(16);
        // int_-1^1 x^30 dx = 2/31, exact for degree <= 31
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(30)).sum();
        assert!((s - 2.0 / 31.0).abs() < 1e-15, "{s}");
        let beta = 0.5;
        let (x, w) = gauss_jacobi(16, beta);
        // int_-1^1 (1+x)^beta (1+x)^5 dx = 2^(6+beta)/(6+beta)
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * (1.0 + x).powi(5)).sum();
        let exact = 2f64.powf(6.0 + beta) / (6.0 + beta);
        assert!((s - exact).abs() < 1e-13 * exact, "{s} {exact}");
    }

    /// Every lag up to 2e5 for several orders (1e6 measured once, module docs): the stated
    /// [`WEIGHT_TOLERANCE`].
    #[test]
    fn soe_weights_relative_error() {
        let steps = std::env::var("SOE_STEPS").map_or(200_000, |s| s.parse().unwrap_or(200_000));
        for &alpha in &[0.1, 1.0 / 3.0, 0.5, 0.9, 0.99] {
            let b = grunwald_letnikov_weights(alpha, steps);
            let (r, c) = exponentials(alpha, steps);
            // b~_j by powers updated multiplicatively (r_k^j), every j
            let mut p: Vec<f64> = r.iter().map(|r| r.powi(NEAR as i32)).collect();
            let mut worst: f64 = 0.0;
            let mut wj = 0;
            for (j, bj) in b.iter().enumerate().skip(NEAR) {
                if j > NEAR {
                    p.iter_mut().zip(&r).for_each(|(p, r)| *p *= r);
                }
                let approx: f64 = p.iter().zip(&c).map(|(p, c)| p * c).sum();
                let e = ((approx - bj) / bj).abs();
                if e > worst {
                    worst = e;
                    wj = j;
                }
            }
            eprintln!(
                "alpha {alpha}: K = {}, max rel error {worst:.2e} at j = {wj}",
                r.len()
            );
            assert!(
                worst < WEIGHT_TOLERANCE,
                "alpha {alpha}: {worst:e} at j = {wj}"
            );
            let soe = Soe::new(alpha, steps, 1);
            assert!(soe.weight_error() < WEIGHT_TOLERANCE);
            assert_eq!(soe.len(), exponential_count(steps));
        }
    }
}
