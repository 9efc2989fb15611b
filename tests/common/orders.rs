//! Observed orders of convergence.

/// `log2(e_k / e_{k+1})` for errors at steps halved each time: the observed order of each halving.
pub fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}
