//! `flexlink fit` (SPEC.md "Fitting", issue 13): adjust free scenario keys so that the
//! scenario's model reproduces measured data, with standard errors.
//!
//! - [`data`]: the measured CSV (time-domain log or frequency response), checked;
//! - [`problem`]: the scenario at a parameter vector, run or evaluated at the data's abscissae,
//!   and the weighted residuals;
//! - [`lm`]: the bounded Levenberg-Marquardt solver with its finite-difference Jacobian;
//! - [`report`]: `fit.json`, `fitted.toml`, `fit.csv` and `fit.svg`.
//!
//! **The estimate.** Weighted least squares: minimise `S(x) = sum_c sum_k ((m_ck(x) - y_ck) /
//! sigma_c)^2` over the box of the free keys' bounds, `c` the fitted columns, `k` the rows.
//! `sigma_c` is the column's noise level: given by `--sigma COLUMN=VALUE`, or estimated from
//! the residual (first pass weighted by the column's RMS size, then `sigma_c` = the column's RMS
//! residual, at least [`ROUNDING`] times the column's RMS, refitted from there; repeated while
//! any `sigma_c` moves by more than 10 %, at most three passes: iteratively reweighted least
//! squares).
//!
//! **The uncertainty** (the classic linearisation, e.g. Seber and Wild, "Nonlinear
//! Regression", 1989, section 2.1): `Cov(x) = s^2 (J^T J)^-1` with `J` the Jacobian of the
//! weighted residuals at the optimum (central differences) and `s^2 = S / (N - p)` the
//! residual variance (`N` values, `p` parameters); `std_error_j = sqrt(Cov_jj)`, the
//! correlation `Cov_ij / (std_i std_j)`. A parameter is reported as not identifiable from the
//! data when `J^T J` is near singular (condition number of its scaled form above `1e10`),
//! when it correlates with another beyond `|r| > 0.99`, or when its standard error exceeds
//! its estimate.
//!
//! **Starts.** With `joint.order` free, the cost has local minima in `alpha` (the fractional
//! damper trades `d` against `alpha`): besides the scenario's start the fit starts from
//! `alpha = 0.25, 0.5, 0.75, 1` (inside the bounds, away from the given start), runs
//! [`SCREEN_ITERATIONS`] iterations from each in parallel, and continues from the lowest cost.
//!
//! **Cost.** One model evaluation is one run of the scenario over the data's duration (time
//! domain, `O(steps)` for the fast history) or one transfer-function evaluation per frequency
//! (frequency domain); one iteration is `p` evaluations for the Jacobian (in parallel) and one
//! or a few for the trial step.

pub mod data;
pub mod lm;
pub mod plot;
pub mod problem;
pub mod report;
pub mod synthetic;

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::scenario::{self, Override, Scenario, ScenarioError, Source};
use data::{Data, DataError};
use problem::{EvalError, Problem};

/// Iterations run from each extra start before the best is continued.
pub const SCREEN_ITERATIONS: usize = 4;
/// Default of `--max-iterations`.
pub const DEFAULT_MAX_ITERATIONS: usize = 100;
/// `|corr|` above which two parameters are reported as not separately identifiable.
pub const CORRELATION_LIMIT: f64 = 0.99;
/// Relative size below which a residual is rounding: a column reproduced to `1e-9` of its RMS
/// (a long simulation's accumulated rounding is far above `eps`) counts as fitted exactly,
/// and an estimated noise level is never taken below it.
pub const ROUNDING: f64 = 1e-9;
/// Condition number of the scaled `J^T J` above which it is reported near singular.
pub const CONDITION_LIMIT: f64 = 1e10;

/// One `--free KEY[=LO:HI]`.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeArg {
    /// The dotted key.
    pub key: String,
    /// `LO:HI` if given.
    pub bounds: Option<(f64, f64)>,
}

/// What a fit is asked.
#[derive(Clone, Debug)]
pub struct FitRequest {
    /// The scenario.
    pub source: Source,
    /// `--set` edits.
    pub sets: Vec<String>,
    /// `--data FILE`.
    pub data: PathBuf,
    /// `--free` keys.
    pub free: Vec<FreeArg>,
    /// `--column OURS=THEIRS`.
    pub columns: Vec<(String, String)>,
    /// `--sigma COLUMN=VALUE`.
    pub sigmas: Vec<(String, f64)>,
    /// `--max-iterations`.
    pub max_iterations: usize,
}

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A bad argument (exit 2).
    #[error("{0}")]
    Argument(String),
    /// Bad data (exit 2).
    #[error(transparent)]
    Data(#[from] DataError),
    /// A bad scenario (exit 2).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The model cannot be evaluated at the start (exit 1).
    #[error("the model cannot be evaluated at the start ({start}): {source}")]
    Start {
        /// The starting values.
        start: String,
        /// Why.
        source: EvalError,
    },
}

impl FitError {
    /// Whether the error is the user's input (exit 2) rather than a failed run (exit 1).
    pub fn is_usage(&self) -> bool {
        !matches!(self, FitError::Start { .. })
    }
}

/// One free key's result (`fit.json` `parameters`).
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The dotted key.
    pub key: String,
    /// The estimate.
    pub estimate: f64,
    /// Its standard error (module docs); `inf` where `J^T J` is singular.
    pub std_error: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// The starting value (the scenario's).
    pub initial: f64,
}

/// A fitted column's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnFit {
    /// Our name.
    pub name: String,
    /// RMS of `model - data`.
    pub rms_residual: f64,
    /// The weight's `sigma_c`.
    pub sigma: f64,
    /// Whether `sigma_c` was given (`--sigma`) or estimated.
    pub sigma_given: bool,
}

/// The outcome of a fit.
#[derive(Clone, Debug)]
pub struct FitOutcome {
    /// Whether the optimiser converged.
    pub converged: bool,
    /// Which test ended it ([`lm::Report::reason`]).
    pub reason: &'static str,
    /// Iterations (Jacobians) along the path to the estimate: the chosen start's, and those of
    /// the reweighting passes.
    pub iterations: usize,
    /// Model evaluations, all passes and starts.
    pub evaluations: usize,
    /// `S` at the estimate, with the final weights.
    pub cost: f64,
    /// Per column.
    pub columns: Vec<ColumnFit>,
    /// Per free key.
    pub parameters: Vec<Parameter>,
    /// Correlation matrix in the order of `parameters`.
    pub correlation: DMatrix<f64>,
    /// Identifiability and sampling warnings.
    pub warnings: Vec<String>,
    /// The data.
    pub data: Data,
    /// The model at the estimate, per column and row.
    pub model: Vec<Vec<f64>>,
    /// `model - data` per column and row (phase wrapped).
    pub residuals: Vec<Vec<f64>>,
    /// The scenario with the estimates (without the fit's duration and sampling).
    pub fitted: Scenario,
    /// The starts tried (parameter vectors).
    pub starts: Vec<Vec<f64>>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Parse `--free KEY` or `--free KEY=LO:HI`.
///
/// # Errors
/// [`FitError::Argument`] naming the argument.
pub fn parse_free(arg: &str) -> Result<FreeArg, FitError> {
    let bad = |why: &str| FitError::Argument(format!("--free {arg}: {why}"));
    let (key, bounds) = match arg.split_once('=') {
        None => (arg.trim(), None),
        Some((k, b)) => {
            let (lo, hi) = b
                .split_once(':')
                .ok_or_else(|| bad("bounds are LO:HI, for example --free joint.damping=0.1:2"))?;
            let num = |s: &str| {
                s.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| !v.is_nan())
                    .ok_or_else(|| bad(&format!("`{s}` is not a number")))
            };
            let (lo, hi) = (num(lo)?, num(hi)?);
            if lo >= hi {
                return Err(bad("LO must be below HI"));
            }
            (k.trim(), Some((lo, hi)))
        }
    };
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad(
            "the key must be a dotted scenario key such as joint.damping",
        ));
    }
    Ok(FreeArg {
        key: key.to_owned(),
        bounds,
    })
}

/// Parse `NAME=VALUE` of `--column` (`OURS=THEIRS`) or `--sigma` (`COLUMN=VALUE`).
///
/// # Errors
/// [`FitError::Argument`] naming the flag.
pub fn parse_pair(flag: &str, arg: &str) -> Result<(String, String), FitError> {
    arg.split_once('=')
        .map(|(a, b)| (a.trim().to_owned(), b.trim().to_owned()))
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .ok_or_else(|| FitError::Argument(format!("{flag} {arg}: expected NAME=VALUE")))
}

/// Parse `--sigma COLUMN=VALUE`.
///
/// # Errors
/// [`FitError::Argument`] naming the argument.
pub fn parse_sigma(arg: &str) -> Result<(String, f64), FitError> {
    let (c, v) = parse_pair("--sigma", arg)?;
    match v.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok((c, s)),
        _ => Err(FitError::Argument(format!(
            "--sigma {arg}: the noise level must be a positive number in the column's unit"
        ))),
    }
}

/// The value of `key` in the resolved scenario, if it is a real number.
fn resolved_value(scn: &Scenario, key: &str) -> Result<f64, FitError> {
    let text = scn.to_toml();
    let doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| FitError::Argument(format!("internal: the resolved scenario: {e}")))?;
    let mut item = doc.as_item();
    for part in key.split('.') {
        item = item.get(part).ok_or_else(|| {
            FitError::Argument(format!(
                "--free {key}: the scenario has no key {key} (flexlink check SCENARIO prints the resolved keys)"
            ))
        })?;
    }
    match item.as_value() {
        Some(toml_edit::Value::Float(f)) => Ok(*f.value()),
        Some(toml_edit::Value::Integer(i)) => Err(FitError::Argument(format!(
            "--free {key}: {key} = {} is a whole number (a count); a fit adjusts real-valued keys",
            i.value()
        ))),
        Some(v) => Err(FitError::Argument(format!(
            "--free {key}: {key} = {} is not a number; a fit adjusts numeric keys",
            v.to_string().trim()
        ))),
        None => Err(FitError::Argument(format!(
            "--free {key}: {key} is a table, not a number"
        ))),
    }
}

/// The key's valid range as the scenario's validation sees it, probed at a few values
/// (documented in the README): below, `-inf` if the negated start is accepted, else `0` (a
/// closed bound if `0` is accepted, else an open one that the fit approaches but validation
/// keeps it off); above, `+inf` if `10^6` times the start is accepted, else `1` if that is
/// accepted (`joint.order`). Anything else needs `LO:HI`.
fn default_bounds(
    source: &Source,
    sets: &[String],
    key: &str,
    x0: f64,
) -> Result<(f64, f64), FitError> {
    let ok = |v: f64| {
        scenario::load_with(
            source,
            sets,
            &[Override::with_origin(key, format!("{v:?}"), "probe")],
        )
        .is_ok()
    };
    let lower = if x0 > 0.0 && ok(-x0) || x0 <= 0.0 && ok(-(x0.abs() + 1.0) * 1e6) {
        f64::NEG_INFINITY
    } else {
        0.0_f64.min(x0)
    };
    let big = x0.abs().max(1.0) * 1e6;
    let upper = if ok(big) {
        f64::INFINITY
    } else if x0 <= 1.0 && ok(1.0) {
        1.0
    } else {
        return Err(FitError::Argument(format!(
            "--free {key}: the valid range of {key} could not be found from the scenario; give it as --free {key}=LO:HI"
        )));
    };
    Ok((lower, upper))
}

/// Run the fit.
///
/// # Errors
/// [`FitError`]: bad arguments, data or scenario, or a model that cannot be evaluated at the
/// start.
pub fn fit(req: &FitRequest) -> Result<FitOutcome, FitError> {
    let clock = Instant::now();
    let base = scenario::load_with(&req.source, &req.sets, &[])?.scenario;
    if req.free.is_empty() {
        return Err(FitError::Argument(
            "no --free key: name the keys to fit, for example --free joint.damping".into(),
        ));
    }
    let mut keys: Vec<String> = Vec::new();
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    let mut x0 = Vec::new();
    for f in &req.free {
        if keys.contains(&f.key) {
            return Err(FitError::Argument(format!("--free {}: given twice", f.key)));
        }
        let v = resolved_value(&base, &f.key)?;
        let (lo, hi) = match f.bounds {
            Some(b) => b,
            None => default_bounds(&req.source, &req.sets, &f.key, v)?,
        };
        if !(lo <= v && v <= hi) {
            return Err(FitError::Argument(format!(
                "--free {}={lo:?}:{hi:?}: the start {} = {v:?} (the scenario's value) is outside the bounds; widen them or --set {}=VALUE inside",
                f.key, f.key, f.key
            )));
        }
        keys.push(f.key.clone());
        lower.push(lo);
        upper.push(hi);
        x0.push(v);
    }
    for (ours, _) in &req.columns {
        let accepted = [data::time_columns(), data::frequency_columns()].concat();
        if !accepted.contains(&ours.as_str())
            && ours != data::Domain::Time.abscissa()
            && ours != data::Domain::Frequency.abscissa()
        {
            return Err(FitError::Argument(format!(
                "--column {ours}=...: `{ours}` is not a column flexlink fits; accepted: time_s, frequency_hz, {}",
                accepted.join(", ")
            )));
        }
    }
    let data = data::read(&req.data, &req.columns)?;
    let mut given = vec![None; data.columns.len()];
    for (c, s) in &req.sigmas {
        let Some(j) = data.columns.iter().position(|d| &d.name == c) else {
            return Err(FitError::Argument(format!(
                "--sigma {c}={s}: {} has no fitted column {c}; its fitted columns: {}",
                data.path.display(),
                data.columns
                    .iter()
                    .map(|d| d.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        given[j] = Some(*s);
    }
    if data.len() <= keys.len() {
        return Err(FitError::Argument(format!(
            "{} measured values for {} free keys: a fit needs more values than keys",
            data.len(),
            keys.len()
        )));
    }
    let mut problem = Problem::new(&req.source, &req.sets, &keys, &data, &base);
    // first weights: the given sigma, else the column's RMS size
    let scale: Vec<f64> = data
        .columns
        .iter()
        .map(|col| {
            let rms =
                (col.values.iter().map(|v| v * v).sum::<f64>() / col.values.len() as f64).sqrt();
            if rms > 0.0 {
                rms
            } else {
                1.0
            }
        })
        .collect();
    for j in 0..data.columns.len() {
        problem.sigma[j] = given[j].unwrap_or(scale[j]);
    }
    // the residual counts as zero when every column is reproduced to ROUNDING of its size
    let zero_cost = |sigma: &[f64]| -> f64 {
        (0..sigma.len())
            .map(|j| data.abscissa.len() as f64 * (ROUNDING * scale[j] / sigma[j]).powi(2))
            .sum()
    };
    let typical: Vec<f64> = (0..keys.len())
        .map(|j| {
            if x0[j] != 0.0 {
                x0[j].abs()
            } else if (upper[j] - lower[j]).is_finite() {
                0.1 * (upper[j] - lower[j])
            } else {
                1.0
            }
        })
        .collect();
    let bounds = lm::Bounds {
        lower: lower.clone(),
        upper: upper.clone(),
        typical,
    };
    let mut opts = lm::Options {
        max_iterations: req.max_iterations,
        zero_cost: zero_cost(&problem.sigma),
        ..lm::Options::default()
    };
    let start_err = |x: &[f64], e: EvalError| FitError::Start {
        start: keys
            .iter()
            .zip(x)
            .map(|(k, v)| format!("{k} = {v:?}"))
            .collect::<Vec<_>>()
            .join(", "),
        source: e,
    };
    // the starts (module docs)
    let mut starts = vec![x0.clone()];
    if let Some(a) = keys.iter().position(|k| k == "joint.order") {
        for alpha in [0.25, 0.5, 0.75, 1.0] {
            if (lower[a]..=upper[a]).contains(&alpha) && (alpha - x0[a]).abs() > 0.1 {
                let mut s = x0.clone();
                s[a] = alpha;
                starts.push(s);
            }
        }
    }
    let mut evaluations = 0;
    let mut report = if starts.len() == 1 {
        lm::minimize(&problem, &x0, &bounds, &opts).map_err(|e| start_err(&x0, e))?
    } else {
        let screen = lm::Options {
            max_iterations: SCREEN_ITERATIONS.min(opts.max_iterations),
            ..opts
        };
        let screened: Vec<_> = starts
            .par_iter()
            .map(|s| lm::minimize(&problem, s, &bounds, &screen))
            .collect();
        let mut best: Option<lm::Report> = None;
        let mut first_err = None;
        for r in screened {
            match r {
                Ok(r) => {
                    evaluations += r.evaluations;
                    if best.as_ref().is_none_or(|b| r.cost < b.cost) {
                        best = Some(r);
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        let Some(best) = best else {
            return Err(start_err(&x0, first_err.expect("a start failed")));
        };
        if best.converged {
            best
        } else {
            let mut cont = lm::minimize(&problem, &best.x, &bounds, &opts)
                .map_err(|e| start_err(&best.x, e))?;
            cont.iterations += best.iterations;
            cont
        }
    };
    evaluations += report.evaluations;
    let mut iterations = report.iterations;
    // reweighting passes (module docs)
    let estimate_sigma = given.iter().any(Option::is_none);
    if estimate_sigma {
        for _pass in 0..3 {
            let (m, _) = problem
                .model(&report.x)
                .map_err(|e| start_err(&report.x, e))?;
            let raw = problem.raw_residuals(&m);
            let mut moved = false;
            for (j, r) in raw.iter().enumerate() {
                if given[j].is_some() {
                    continue;
                }
                let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
                // a floor for a model that reproduces its data to rounding
                let s = rms.max(ROUNDING * scale[j]);
                if (s / problem.sigma[j] - 1.0).abs() > 0.1 {
                    moved = true;
                }
                problem.sigma[j] = s;
            }
            if !moved || data.columns.len() == 1 {
                break;
            }
            let x = report.x.clone();
            opts.zero_cost = zero_cost(&problem.sigma);
            report = lm::minimize(&problem, &x, &bounds, &opts).map_err(|e| start_err(&x, e))?;
            evaluations += report.evaluations;
            iterations += report.iterations;
        }
    }
    // the final residuals with the final weights, the Jacobian at the optimum
    let x = report.x.clone();
    let (model, interp) = problem.model(&x).map_err(|e| start_err(&x, e))?;
    let residuals = problem.raw_residuals(&model);
    let r: Vec<f64> = lm::Residuals::residuals(&problem, &x).map_err(|e| start_err(&x, e))?;
    let cost: f64 = r.iter().map(|v| v * v).sum();
    let (jac, ev) = lm::central_jacobian(&problem, &x, &r, &bounds);
    evaluations += ev;
    let n = data.len();
    let p = keys.len();
    let s2 = cost / (n - p) as f64;
    let (cov, cond) = covariance(&jac, s2);
    let mut warnings: Vec<String> = data.ignored.clone();
    if cond > CONDITION_LIMIT {
        warnings.push(format!(
            "J^T J is near singular (condition number {cond:.3e} of its scaled form): the data do not determine every free key; fix some of them or add data that excites them"
        ));
    }
    let std: Vec<f64> = (0..p).map(|j| cov[(j, j)].max(0.0).sqrt()).collect();
    let mut correlation = DMatrix::from_element(p, p, f64::NAN);
    for i in 0..p {
        for j in 0..p {
            correlation[(i, j)] = if i == j {
                1.0
            } else {
                cov[(i, j)] / (std[i] * std[j])
            };
        }
    }
    for i in 0..p {
        for j in i + 1..p {
            let c = correlation[(i, j)];
            if c.abs() > CORRELATION_LIMIT {
                warnings.push(format!(
                    "{} and {} are correlated by {c:.4}: the data determine a combination of them, not each",
                    keys[i], keys[j]
                ));
            }
        }
        if std[i].is_nan() || std[i] > x[i].abs() {
            warnings.push(format!(
                "{}: the standard error {:.3e} exceeds the estimate {:.3e}: not identifiable from these data",
                keys[i], std[i], x[i]
            ));
        }
        let at_bound = x[i] == lower[i] || x[i] == upper[i];
        if at_bound {
            warnings.push(format!(
                "{} = {:?} is at its bound: the optimum may lie beyond it",
                keys[i], x[i]
            ));
        }
    }
    let mut columns = Vec::new();
    for (j, col) in data.columns.iter().enumerate() {
        let rms =
            (residuals[j].iter().map(|v| v * v).sum::<f64>() / residuals[j].len() as f64).sqrt();
        if interp[j] > 0.1 * problem.sigma[j] {
            warnings.push(format!(
                "{}: linear interpolation between steps may be off by up to {:.3e} (h^2/8 max|y''|), above a tenth of the noise level {:.3e}; reduce simulation.step or sample the log on the step grid",
                col.name, interp[j], problem.sigma[j]
            ));
        }
        columns.push(ColumnFit {
            name: col.name.clone(),
            rms_residual: rms,
            sigma: problem.sigma[j],
            sigma_given: given[j].is_some(),
        });
    }
    if !report.converged {
        warnings.push(format!(
            "the optimiser did not converge ({}) after {} iterations; raise --max-iterations or start closer (--set KEY=VALUE)",
            report.reason, iterations
        ));
    }
    let fitted = scenario::load_with(&req.source, &req.sets, &problem.overrides(&x))?.scenario;
    let parameters = (0..p)
        .map(|j| Parameter {
            key: keys[j].clone(),
            estimate: x[j],
            std_error: std[j],
            lower: lower[j],
            upper: upper[j],
            initial: x0[j],
        })
        .collect();
    Ok(FitOutcome {
        converged: report.converged,
        reason: report.reason,
        iterations,
        evaluations,
        cost,
        columns,
        parameters,
        correlation,
        warnings,
        data: data.clone(),
        model,
        residuals,
        fitted,
        starts,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// `s^2 (J^T J)^-1` and the condition number of `J^T J` scaled to unit diagonal; a singular
/// `J^T J` gives infinite variances.
fn covariance(jac: &DMatrix<f64>, s2: f64) -> (DMatrix<f64>, f64) {
    let p = jac.ncols();
    let a = jac.tr_mul(jac);
    let d: Vec<f64> = (0..p).map(|j| a[(j, j)].sqrt()).collect();
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return (DMatrix::from_element(p, p, f64::INFINITY), f64::INFINITY);
    }
    let scaled = DMatrix::from_fn(p, p, |i, j| a[(i, j)] / (d[i] * d[j]));
    let eig = scaled.clone().symmetric_eigen().eigenvalues;
    let (lo, hi) = eig
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(l, h), &e| (l.min(e), h.max(e)));
    let cond = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    match scaled.cholesky() {
        Some(ch) => {
            let inv = ch.inverse();
            (
                DMatrix::from_fn(p, p, |i, j| s2 * inv[(i, j)] / (d[i] * d[j])),
                cond,
            )
        }
        None => (DMatrix::from_element(p, p, f64::INFINITY), f64::INFINITY),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_keys_and_pairs_parse() {
        assert_eq!(
            parse_free("joint.damping=0.1:2").unwrap(),
            FreeArg {
                key: "joint.damping".into(),
                bounds: Some((0.1, 2.0))
            }
        );
        assert_eq!(parse_free("joint.order").unwrap().bounds, None);
        assert!(parse_free("joint.order=1:0.5").is_err());
        assert!(parse_free("joint.order=x").is_err());
        assert!(parse_sigma("hub_angle_rad=-1").is_err());
        assert_eq!(parse_sigma("hub_angle_rad=1e-4").unwrap().1, 1e-4);
    }

    /// The covariance of a straight-line fit `y = a + b t` against its closed form
    /// `s^2 (X^T X)^-1`.
    #[test]
    fn the_covariance_is_the_linear_regression_one() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let jac = DMatrix::from_fn(4, 2, |i, j| if j == 0 { 1.0 } else { t[i] });
        let (cov, cond) = covariance(&jac, 2.0);
        // X^T X = [[4, 6], [6, 14]], det 20, inverse [[14, -6], [-6, 4]] / 20
        assert!((cov[(0, 0)] - 2.0 * 14.0 / 20.0).abs() < 1e-14);
        assert!((cov[(0, 1)] + 2.0 * 6.0 / 20.0).abs() < 1e-14);
        assert!((cov[(1, 1)] - 2.0 * 4.0 / 20.0).abs() < 1e-14);
        assert!(cond > 1.0 && cond.is_finite());
    }
}
