//! Parlett-Reinsch balancing (used for the ODE eigenvalues of `alpha = 1`) and, for the tests,
//! polynomial roots from a balanced companion matrix; the characteristic polynomial in
//! `mu = s^{1/m}` is no longer the pole finder (MODEL.md section 4: "for alpha = k/m all of them come from the eigenvalues of the
//! companion linearisation in mu").
//!
//! Clearing the denominators of `phi = 1 + (c + d s^alpha) G(s)`:
//! ```text
//! F(s) = P(s) + (c + d s^alpha) Q(s),   P = prod_i D_i(s),   Q = sum_i beta_i prod_{j != i} D_j(s)
//! ```
//! With `alpha = k/m`, `s = mu^m`: `F(mu) = P(mu^m) + c Q(mu^m) + d mu^k Q(mu^m)`, a monic
//! polynomial of degree `2 m N` (N modes; `deg P = 2N`, `deg Q = 2N - 2`, `k <= m`). All the
//! coefficients of `P` and `Q` are sums of products of non-negative numbers, so they are computed
//! without cancellation.

use nalgebra::DMatrix;
#[cfg(test)]
use num_complex::Complex64;

#[cfg(test)]
/// Product of two polynomials (coefficients from the constant term up).
fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

#[cfg(test)]
/// All roots of a polynomial with real coefficients (constant term first, nonzero leading and
/// constant coefficients), as the eigenvalues of its companion matrix after scaling `mu` by the
/// geometric mean of the root moduli and Parlett-Reinsch balancing.
pub(crate) fn roots(coeffs: &[f64]) -> Vec<Complex64> {
    let n = coeffs.len() - 1;
    let lead = coeffs[n];
    // Scale mu = sigma nu, sigma = |a_0 / a_n|^{1/n}: the roots in nu have geometric mean modulus 1.
    let sigma = (coeffs[0] / lead).abs().powf(1.0 / n as f64);
    let sigma = if sigma.is_finite() && sigma > 0.0 {
        sigma
    } else {
        1.0
    };
    // monic in nu: nu^n + sum a_j sigma^{j-n} / a_n nu^j
    let a: Vec<f64> = (0..n)
        .map(|j| coeffs[j] / lead * sigma.powi(j as i32 - n as i32))
        .collect();
    let mut c = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        c[(i, n - 1)] = -a[i];
    }
    balance(&mut c);
    c.complex_eigenvalues()
        .iter()
        .map(|nu| nu * sigma)
        .collect()
}

/// Parlett-Reinsch balancing by powers of two (Numerical Recipes `balanc`, LAPACK `gebal`):
/// a diagonal similarity, so the eigenvalues are unchanged, that equalises the norms of each
/// row and column and so reduces the rounding error of the eigenvalues.
pub(crate) fn balance(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    let radix = 2.0_f64;
    for _sweep in 0..200 {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += a[(j, i)].abs();
                r += a[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / radix;
            while c < g {
                f *= radix;
                c *= radix * radix;
            }
            g = r * radix;
            while c > g {
                f /= radix;
                c /= radix * radix;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_known_polynomial() {
        // (x - 1)(x + 2)(x^2 + 2x + 5): roots 1, -2, -1 +- 2i
        let p = mul(&mul(&[-1.0, 1.0], &[2.0, 1.0]), &[5.0, 2.0, 1.0]);
        let mut r = roots(&p);
        r.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        let want = [
            Complex64::new(-2.0, 0.0),
            Complex64::new(-1.0, -2.0),
            Complex64::new(-1.0, 2.0),
            Complex64::new(1.0, 0.0),
        ];
        for (x, y) in r.iter().zip(&want) {
            assert!((x - y).norm() < 1e-13, "{x} vs {y}");
        }
    }

    #[test]
    fn roots_of_widely_scaled_polynomial() {
        // (x^2 + 1e-3 x + 4)(x^2 + 0.3 x + 9e4)(x^2 + 1e-2 x + 2.5e7): moduli 2, 300, 5000
        let p = mul(
            &mul(&[4.0, 1e-3, 1.0], &[9e4, 0.3, 1.0]),
            &[2.5e7, 1e-2, 1.0],
        );
        let r = roots(&p);
        for (m2, b) in [(4.0, 1e-3), (9e4, 0.3), (2.5e7, 1e-2)] {
            let want = Complex64::new(-b / 2.0, (m2 - b * b / 4.0_f64).sqrt());
            let best = r.iter().map(|x| (x - want).norm()).fold(f64::MAX, f64::min);
            // companion eigenvalues: relative error ~ u * condition; 1e-9 leaves room for it
            assert!(best < 1e-9 * want.norm(), "{want}: {best}");
        }
    }
}
