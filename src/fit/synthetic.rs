//! Seeded noise for synthetic "measured" data (the shipped example log, the fit's tests): a
//! reproducible standard normal sequence without a new dependency.
//!
//! Uniforms from SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
//! generators", OOPSLA 2014; every 64-bit seed gives a full-period sequence), 53 bits each, in
//! `(0, 1)`; normals by the Box-Muller transform `z = sqrt(-2 ln u1) cos(2 pi u2)` (Box and
//! Muller 1958), one per pair of uniforms.

/// A seeded standard normal sequence.
#[derive(Clone, Debug)]
pub struct Gaussian {
    state: u64,
}

impl Gaussian {
    /// The sequence of `seed`.
    pub fn new(seed: u64) -> Self {
        Gaussian { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in `(0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and variance of 10^5 normals within 5 standard errors of 0 and 1 (the standard
    /// error of the mean is `1/sqrt(n)`, of the variance `sqrt(2/n)`).
    #[test]
    fn the_normals_have_unit_variance() {
        let mut g = Gaussian::new(7);
        let n = 100_000;
        let z: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        let nf = n as f64;
        assert!(mean.abs() < 5.0 / nf.sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "{var}");
        assert_eq!(Gaussian::new(7).normal(), z[0], "reproducible");
    }
}
