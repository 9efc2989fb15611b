//! Observed orders of convergence.

/// `log2(e_k / e_{k+1})` for errors at steps halved each time: the observed order of each halving.
pub fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

/// Assert that every observed order of `errors` (at steps or periods halved each time,
/// [`observed_orders`]) is within `tol` of `order`; prints them under `label`. Returns the orders.
pub fn assert_orders(errors: &[f64], order: f64, tol: f64, label: &str) -> Vec<f64> {
    let orders = observed_orders(errors);
    println!("{label}: differences {errors:?}, orders {orders:.3?}");
    for p in &orders {
        assert!((p - order).abs() < tol, "{label}: order {p}: {errors:?}");
    }
    orders
}

/// The step-halving check of the closed-loop tests: `runs[k]` holds the named outputs (each a
/// time series on the same output times) of the run at the `k`-th halved step. For each output,
/// the differences of successive runs, `max |x_k - x_{k+1}| / max |x_{k+1}|`, fall at `order`
/// (each observed order within `tol`, [`assert_orders`]).
pub fn assert_successive_orders<const N: usize>(
    label: &str,
    names: [&str; N],
    runs: &[[Vec<f64>; N]],
    order: f64,
    tol: f64,
) {
    for (i, name) in names.iter().enumerate() {
        let diffs: Vec<f64> = runs
            .windows(2)
            .map(|w| {
                let (a, b) = (&w[0][i], &w[1][i]);
                assert_eq!(a.len(), b.len());
                let diff = a
                    .iter()
                    .zip(b)
                    .fold(0.0f64, |e, (x, y)| e.max((x - y).abs()));
                diff / b.iter().fold(0.0f64, |e, x| e.max(x.abs()))
            })
            .collect();
        assert_orders(&diffs, order, tol, &format!("{label}, {name}"));
    }
}
