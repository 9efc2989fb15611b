//! The files of a fit (SPEC.md "Fitting"), written as one set into the output folder
//! ([`crate::output::write_set`]: all from this fit or all from the one before):
//!
//! - `fit.json`: `converged`, `iterations`, `cost`, `rms_residual` (per column),
//!   `parameters` (`{key, estimate, std_error, lower, upper, initial}`), `correlation` (in the
//!   order of `parameters`), `warnings`; besides, `sigma` (per column, the weights' noise
//!   levels), `evaluations`, `reason`, `starts`, `domain`, `data`, `wall_time_s`. A bound that
//!   is absent (infinite) and a standard error that does not exist (singular `J^T J`) are
//!   `null`.
//! - `fitted.toml`: the resolved scenario with the estimates (what `flexlink check` prints
//!   for it, so `check` accepts it);
//! - `fit.csv`: `time_s` or `frequency_hz`, then `<column>_measured, <column>_model,
//!   <column>_residual` per fitted column;
//! - `fit.svg` with `--plot` ([`super::plot`]).

use std::path::Path;

use super::FitOutcome;
use crate::output::{self, format, OutputError, Table};

/// `fit.csv` of an outcome.
pub fn fit_table(o: &FitOutcome) -> Table {
    let mut header = vec![o.data.domain.abscissa().to_owned()];
    for c in &o.data.columns {
        for suffix in ["measured", "model", "residual"] {
            header.push(format!("{}_{suffix}", c.name));
        }
    }
    let mut t = Table::new(header);
    for (k, x) in o.data.abscissa.iter().enumerate() {
        let mut row = vec![*x];
        for (j, c) in o.data.columns.iter().enumerate() {
            row.extend([c.values[k], o.model[j][k], o.residuals[j][k]]);
        }
        t.rows.push(row);
    }
    t
}

/// `fit.json` of an outcome.
pub fn fit_json(o: &FitOutcome) -> serde_json::Value {
    let per_column =
        |f: &dyn Fn(&super::ColumnFit) -> f64| -> serde_json::Map<String, serde_json::Value> {
            o.columns
                .iter()
                .map(|c| (c.name.clone(), f(c).into()))
                .collect()
        };
    let parameters: Vec<serde_json::Value> = o
        .parameters
        .iter()
        .map(|p| {
            serde_json::json!({
                "key": p.key,
                "estimate": p.estimate,
                "std_error": p.std_error,
                "lower": p.lower,
                "upper": p.upper,
                "initial": p.initial,
            })
        })
        .collect();
    let n = o.parameters.len();
    let correlation: Vec<Vec<serde_json::Value>> = (0..n)
        .map(|i| (0..n).map(|j| o.correlation[(i, j)].into()).collect())
        .collect();
    serde_json::json!({
        "flexlink_version": env!("CARGO_PKG_VERSION"),
        "scenario": o.fitted.name,
        "data": o.data.path.display().to_string(),
        "domain": match o.data.domain {
            super::data::Domain::Time => "time",
            super::data::Domain::Frequency => "frequency",
        },
        "converged": o.converged,
        "reason": o.reason,
        "iterations": o.iterations,
        "evaluations": o.evaluations,
        "starts": o.starts.len(),
        "cost": o.cost,
        "rms_residual": per_column(&|c| c.rms_residual),
        "sigma": per_column(&|c| c.sigma),
        "parameters": parameters,
        "correlation": correlation,
        "warnings": o.warnings,
        "wall_time_s": o.wall_s,
    })
}

/// Write `fit.json`, `fitted.toml`, `fit.csv` (and `fit.svg` with `plot`) into `dir` as one
/// set.
///
/// # Errors
/// [`OutputError`] for the plot or the first file that cannot be written; `dir` is then as
/// before.
pub fn write(o: &FitOutcome, dir: &Path, plot: bool) -> Result<(), OutputError> {
    let table = fit_table(o);
    let json = serde_json::to_string_pretty(&fit_json(o))? + "\n";
    let toml = o.fitted.to_toml();
    let svg = if plot {
        Some(super::plot::fit_svg(o)?)
    } else {
        None
    };
    output::write_set(dir, |d| {
        let text = |name: &str, t: &str| output::write_new(d, name, |w| w.write_all(t.as_bytes()));
        text("fit.json", &json)?;
        text("fitted.toml", &toml)?;
        output::write_new(d, "fit.csv", |w| format::csv::write_table(w, &table))?;
        if let Some(svg) = &svg {
            text("fit.svg", svg)?;
        }
        Ok(())
    })
}
