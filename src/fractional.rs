//! Fractional calculus numerics (MODEL.md section 2): convolution weights of the fractional
//! derivative, starting weights, and the history convolution (direct O(N^2), the oracle; fast
//! O(N log^2 N), in [`history`]).
//!
//! A convolution quadrature (CQ, Lubich 1986) approximates the derivative on the grid `t_n = n h`
//! by `D^alpha x(t_n) ~ h^-alpha sum_{j=0..n} w_j x_{n-j}`, where `w_j` are the power-series
//! coefficients of `delta(z)^alpha` and `delta` is the generating polynomial of a linear multistep
//! method:
//!
//! - backward Euler, `delta(z) = 1 - z`: the Grunwald-Letnikov weights
//!   `b_j = (-1)^j binom(alpha, j)` ([`grunwald_letnikov_weights`]), first order. The `h^-alpha`
//!   is the factor seed 000 forgot (MODEL.md erratum 4).
//! - trapezoidal rule, `delta(z) = 2 (1 - z) / (1 + z)` ([`trapezoidal_weights`]), second order.
//!   Its weights do not decay fast: the singularity of `delta(z)^alpha` at `z = -1` gives a tail
//!   `~ 4^alpha (-1)^j j^(alpha-1) / Gamma(alpha)`, so an error in the data near `t = 0` is
//!   propagated as a slowly decaying oscillation (see [`StartingWeights`]).
//!
//! **What limits the order.** For smooth `x` with `x(0) = 0`, CQ of order `p` has the error
//! `O(h^p)` at fixed `t > 0` plus, for each term `t^gamma` of the expansion of `x` at `0`, a term
//! `O(h^(gamma+1) t^(-alpha-1))` (Lubich 1986, Thm 2.4 applied with the order `-alpha`). For the
//! trapezoidal weights the alternating tail adds `O(h^(gamma+1-2 alpha) t^(alpha-1))` for every
//! `gamma` whose Abel-summed alternating sum `sum (-1)^j j^gamma` does not vanish, which is every
//! `gamma` except the even integers. The modal equations driven from rest carry `t^2`, `t^(4-alpha)`,
//! ... in `theta - theta(0)`: no term limits the order 2. A hub that starts with velocity
//! `theta'(0) != 0` carries `t` and `t^(3-alpha)`: without correction the error is
//! `O(h^(2-2 alpha))` in `D^alpha theta` (order 1 at `alpha = 1/2`, none at `alpha = 1`).
//! [`StartingWeights`] remove such terms. (In the trapezoidal stepper this alternating error is
//! averaged out of the state by the trapezoidal rule itself; the starting weights matter for
//! `D^alpha theta`, i.e. the joint torque: see `integrate::eb_fractional`.)

pub mod history;
pub mod soe;

pub use history::{history_bytes, History, HistoryMode};

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Largest denominator `m` of `alpha = k/m` that the `gl-state-space` stepper accepts (state
/// dimension `2m (n+1)`, MODEL.md section 2).
pub const MAX_STATE_SPACE_DENOMINATOR: u32 = 10;

/// If `alpha = k/m` (to 1e-12) with `1 <= m <= max_denominator`, the pair `(k, m)` with the
/// smallest `m`, i.e. in lowest terms: the commensurate order of a joint (MODEL.md section 2,
/// the state space of seed 000 eq. 17-23 has base order `1/m`).
pub fn commensurate_order(alpha: f64, max_denominator: u32) -> Option<(u32, u32)> {
    (1..=max_denominator).find_map(|m| {
        let k = (alpha * m as f64).round();
        ((alpha * m as f64 - k).abs() < 1e-12 && k >= 1.0).then_some((k as u32, m))
    })
}

/// `Gamma(x)` for real `x` (not a non-positive integer): Lanczos approximation (g = 7, 9 terms),
/// relative error about 1e-15, with the reflection formula `Gamma(x) Gamma(1-x) = pi / sin(pi x)`
/// for `x < 1/2`.
pub fn gamma(x: f64) -> f64 {
    use std::f64::consts::PI;
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        PI / ((PI * x).sin() * gamma(1.0 - x))
    } else {
        let x = x - 1.0;
        let mut a = C[0];
        let t = x + G + 0.5;
        for (i, c) in C.iter().enumerate().skip(1) {
            a += c / (x + i as f64);
        }
        (2.0 * PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
    }
}

/// Grunwald-Letnikov weights `b_0..b_n` (MODEL.md section 2, seed 000):
/// `b_0 = 1`, `b_j = (1 - (1 + alpha)/j) b_{j-1}`, i.e. `b_j = (-1)^j binom(alpha, j)`, the
/// coefficients of `(1 - z)^alpha`. Then `D^alpha x(t_n) ~ h^-alpha sum_j b_j x_{n-j}`.
/// For `0 < alpha < 1`, `b_j < 0` for `j >= 1`, `sum_j b_j = 0` and `|b_j| ~ j^(-1-alpha)`;
/// for `alpha = 1` the weights are exactly `1, -1, 0, 0, ...`.
pub fn grunwald_letnikov_weights(alpha: f64, n: usize) -> Vec<f64> {
    let mut b = Vec::with_capacity(n + 1);
    b.push(1.0);
    for j in 1..=n {
        let prev = b[j - 1];
        b.push((1.0 - (1.0 + alpha) / j as f64) * prev);
    }
    b
}

/// Weights `w_0..w_n` of Lubich's trapezoidal convolution quadrature for `D^alpha`: the
/// coefficients of `(2 (1 - z)/(1 + z))^alpha`.
///
/// Computed by J.C.P. Miller's power recurrence: `g = ((1-z)/(1+z))^alpha` satisfies
/// `(1 - z^2) g' = -2 alpha g`, so `g_0 = 1`, `g_1 = -2 alpha`,
/// `g_{j+1} = ((j - 1) g_{j-1} - 2 alpha g_j) / (j + 1)`, and `w_j = 2^alpha g_j`. O(n). The
/// recurrence is checked against a direct convolution of the binomial series of `(1-z)^alpha`
/// and `(1+z)^-alpha` in `tests/fractional.rs`.
pub fn trapezoidal_weights(alpha: f64, n: usize) -> Vec<f64> {
    let mut g = Vec::with_capacity(n + 1);
    g.push(1.0);
    if n >= 1 {
        g.push(-2.0 * alpha);
    }
    for j in 1..n {
        let next = ((j as f64 - 1.0) * g[j - 1] - 2.0 * alpha * g[j]) / (j as f64 + 1.0);
        g.push(next);
    }
    let s = 2f64.powf(alpha);
    g.iter_mut().for_each(|x| *x *= s);
    g
}

/// Coefficients `c_0..c_n` of `(1 + sign z)^p`: `c_0 = 1`, `c_j = c_{j-1} sign (p - j + 1)/j`.
pub fn binomial_series(p: f64, sign: f64, n: usize) -> Vec<f64> {
    let mut c = Vec::with_capacity(n + 1);
    c.push(1.0);
    for j in 1..=n {
        let prev = c[j - 1];
        c.push(prev * sign * (p - j as f64 + 1.0) / j as f64);
    }
    c
}

/// `D^alpha t^gamma = Gamma(gamma + 1) / Gamma(gamma + 1 - alpha) t^(gamma - alpha)` (Caputo and
/// Riemann-Liouville agree for `gamma > 0`), the exact value the starting weights reproduce.
pub fn power_derivative(alpha: f64, gamma_exp: f64, t: f64) -> f64 {
    gamma(gamma_exp + 1.0) / gamma(gamma_exp + 1.0 - alpha) * t.powf(gamma_exp - alpha)
}

/// Starting weights (Lubich 1986) that make a convolution quadrature exact for a set of powers
/// `t^gamma` (`gamma > 0`): the corrected quadrature is
/// ```text
/// D^alpha x(t_n) ~ h^-alpha [ sum_{j=0..n} w_{n-j} x_j + sum_{k=1..s_n} W_{n,k} x_k ],
/// ```
/// with `s_n = min(s, n)` and `W_{n,.}` solving, for the first `s_n` exponents,
/// `sum_k W_{n,k} k^gamma = Gamma(gamma+1)/Gamma(gamma+1-alpha) n^(gamma-alpha) - sum_j w_{n-j} j^gamma`.
/// (For `n < s` the nodes `x_1..x_n` only are used, so that no future value is needed.)
///
/// **What they buy.** Every term `t^gamma` of the solution with `gamma` in the set is
/// differentiated exactly, so the order reductions of the module docs disappear for those terms;
/// the remaining error is that of the next powers. **What limits the order then:** the terms
/// not in the set; the systems are small (s <= 3) but ill-conditioned if exponents nearly
/// coincide, which is why only the exponents the modal equations actually produce are used.
#[derive(Clone, Debug)]
pub struct StartingWeights {
    exponents: Vec<f64>,
    /// `W_{n,k}` at `n * s + (k - 1)`, `n = 0..=n_max` (row 0 is zero).
    table: Vec<f64>,
}

impl StartingWeights {
    /// Starting weights for the quadrature weights `w` (length `n_max + 1`) of order `alpha`,
    /// exact for the given `exponents`, for `n = 0..=n_max`.
    ///
    /// The sums `sum_j w_{n-j} j^gamma` are taken by two running sums for `gamma = 1` (O(N),
    /// rounding `~ eps sum_k |C_k|`), otherwise directly for `n <= 256` and by one FFT
    /// convolution (rustfft) beyond (O(N log N)). O(N s) memory.
    ///
    /// **Conditioning.** `W_{n,k}` is the small difference of `Gamma(gamma+1)/Gamma(gamma+1-alpha)
    /// n^(gamma-alpha)` and a sum of that size; the FFT rounding, `~ eps log N |w|_2 |x|_2`
    /// (`|x|_2 ~ N^(gamma+1/2)`), and `V^-1` carry that into every `W_{n,k}`. For `gamma = 1` the
    /// running sums keep it at round-off; for `gamma >= 2` and `N ~ 1e6` it swamps the weights
    /// (Diethelm, Ford, Ford and Weilbeer 2006 describe the same pitfall), so the steppers use the
    /// exponent 1 only.
    pub fn new(weights: &[f64], alpha: f64, exponents: &[f64]) -> Self {
        let s = exponents.len();
        let n_max = weights.len().saturating_sub(1);
        let mut table = vec![0.0; (n_max + 1) * s];
        if s == 0 || n_max == 0 {
            return StartingWeights {
                exponents: exponents.to_vec(),
                table,
            };
        }
        // sums[e][n] = sum_{j=0..n} w_{n-j} j^gamma_e
        let sums: Vec<Vec<f64>> = exponents
            .iter()
            .map(|&g| convolve_with_power(weights, g))
            .collect();
        let ratio: Vec<f64> = exponents
            .iter()
            .map(|&g| gamma(g + 1.0) / gamma(g + 1.0 - alpha))
            .collect();
        let vandermonde = |sn: usize| -> Vec<f64> {
            let mut mat = vec![0.0; sn * sn];
            for (e, &g) in exponents.iter().take(sn).enumerate() {
                for k in 1..=sn {
                    mat[e * sn + (k - 1)] = (k as f64).powf(g);
                }
            }
            mat
        };
        let full = vandermonde(s);
        for n in 1..=n_max {
            let sn = s.min(n);
            let mut mat = if sn == s {
                full.clone()
            } else {
                vandermonde(sn)
            };
            let mut rhs: Vec<f64> = (0..sn)
                .map(|e| ratio[e] * (n as f64).powf(exponents[e] - alpha) - sums[e][n])
                .collect();
            let sol = solve_small(&mut mat, &mut rhs, sn);
            table[n * s..n * s + sn].copy_from_slice(&sol);
        }
        StartingWeights {
            exponents: exponents.to_vec(),
            table,
        }
    }

    /// Number of starting values `s` used (the number of exponents).
    pub fn count(&self) -> usize {
        self.exponents.len()
    }

    /// The exponents the weights are exact for.
    pub fn exponents(&self) -> &[f64] {
        &self.exponents
    }

    /// `W_{n,k}`, `k = 1..=s` (zero where `k > n` or `n` beyond the table).
    pub fn weight(&self, n: usize, k: usize) -> f64 {
        let s = self.count();
        if k == 0 || k > s || n * s + k > self.table.len() {
            0.0
        } else {
            self.table[n * s + k - 1]
        }
    }
}

/// `sum_{j=0..n} w_{n-j} j^gamma` for all `n < w.len()`: direct for `n <= 256`, FFT beyond.
fn convolve_with_power(w: &[f64], gamma_exp: f64) -> Vec<f64> {
    let len = w.len();
    if gamma_exp == 1.0 {
        // sum_j w_{n-j} j = sum_{k<n} C_k, C_k = sum_{m<=k} w_m: two running sums, O(N), with
        // rounding ~ eps sum_k |C_k| instead of the FFT's eps |w|_2 |x|_2 ~ eps N^(1+alpha)
        let mut out = vec![0.0; len];
        let (mut c, mut s) = (0.0, 0.0);
        for n in 0..len {
            out[n] = s;
            c += w[n];
            s += c;
        }
        return out;
    }
    let direct_upto = len.min(257);
    let mut out = vec![0.0; len];
    for (n, o) in out.iter_mut().enumerate().take(direct_upto) {
        *o = (0..=n).map(|j| w[n - j] * (j as f64).powf(gamma_exp)).sum();
    }
    if len > direct_upto {
        let size = (2 * len).next_power_of_two();
        let scale = (len as f64).powf(gamma_exp);
        let mut a: Vec<Complex64> = (0..size)
            .map(|j| {
                let x = if j < len {
                    (j as f64 / len as f64).powf(gamma_exp)
                } else {
                    0.0
                };
                let y = if j < len { w[j] } else { 0.0 };
                Complex64::new(x, y)
            })
            .collect();
        let mut planner = FftPlanner::<f64>::new();
        planner.plan_fft_forward(size).process(&mut a);
        // a = X + i Y; X(k) = (a(k) + conj a(-k))/2, Y(k) = (a(k) - conj a(-k))/(2i)
        let mut prod = vec![Complex64::new(0.0, 0.0); size];
        for k in 0..size {
            let ak = a[k];
            let am = a[(size - k) % size].conj();
            let x = (ak + am) * 0.5;
            let y = (ak - am) * Complex64::new(0.0, -0.5);
            prod[k] = x * y;
        }
        planner.plan_fft_inverse(size).process(&mut prod);
        let norm = scale / size as f64;
        for (n, o) in out.iter_mut().enumerate().skip(direct_upto) {
            *o = prod[n].re * norm;
        }
    }
    out
}

/// Gaussian elimination with partial pivoting on a small dense system (row-major `n x n`).
fn solve_small(mat: &mut [f64], rhs: &mut [f64], n: usize) -> Vec<f64> {
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&a, &b| mat[a * n + col].abs().total_cmp(&mat[b * n + col].abs()))
            .unwrap_or(col);
        if piv != col {
            for k in 0..n {
                mat.swap(col * n + k, piv * n + k);
            }
            rhs.swap(col, piv);
        }
        let d = mat[col * n + col];
        for row in col + 1..n {
            let f = mat[row * n + col] / d;
            for k in col..n {
                mat[row * n + k] -= f * mat[col * n + k];
            }
            rhs[row] -= f * rhs[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let mut acc = rhs[row];
        for k in row + 1..n {
            acc -= mat[row * n + k] * x[k];
        }
        x[row] = acc / mat[row * n + row];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_known_values() {
        assert!((gamma(0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-14);
        assert!((gamma(5.0) - 24.0).abs() < 1e-12);
        assert!((gamma(-0.5) + 2.0 * std::f64::consts::PI.sqrt()).abs() < 1e-13);
        assert!((gamma(1.5) - 0.5 * std::f64::consts::PI.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn small_solve() {
        let mut m = vec![0.0, 2.0, 1.0, 1.0];
        let mut r = vec![4.0, 3.0];
        let x = solve_small(&mut m, &mut r, 2);
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 2.0).abs() < 1e-15);
    }
}
