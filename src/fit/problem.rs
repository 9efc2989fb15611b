//! The model side of a fit: the scenario with the free keys set to a parameter vector, run or
//! evaluated at the data's abscissae, and the weighted residuals `r_k = (model_k - data_k) /
//! sigma_c` of every fitted column `c` ([`super::lm::Residuals`]).
//!
//! The free keys are applied through the scenario's own edits ([`Override`], as `--set` and
//! `sweep --vary` are), so every numeric key can be free and a value the scenario refuses is
//! refused by the scenario's validation with its own message.
//!
//! **Time domain.** The run is the scenario's own (its input, its controller, its method and
//! `simulation.step` `h`) over `simulation.duration = n h`, `n = ceil(t_last / h)`. A data time
//! that is a whole number of steps (`|t / h - round(t / h)| < 1e-6`) takes that step's sample
//! exactly; the samples are then kept every `k` steps, `k` the greatest common divisor of those
//! step numbers. Any other time (irregular sampling) is linearly interpolated between the two
//! steps around it, with the error bound `h^2 / 8 max |y''|` (the classic bound for linear
//! interpolation), which [`interpolation_bound`] estimates from the second differences of the
//! model's series so that the fit can warn when it is not small against the noise.
//!
//! **Frequency domain.** `H(j 2 pi f)` of tip position over motor torque from the model
//! interface ([`crate::arm::Arm::frf`], the exact transfer function, as `flexlink frf`); the
//! residual of `magnitude_db` is `20 log10 |H| - m`, of `phase_deg` the difference wrapped to
//! `(-180, 180]` (so an unwrapped measured phase is fine), of `real`, `imag` the parts of `H`.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::data::{Data, Domain, IMAG, REAL};
use super::lm::Residuals;
use crate::build;
use crate::integrate::NoObserver;
use crate::output::columns::{frf, tip};
use crate::output::run_files::series_table;
use crate::scenario::{self, Override, Scenario, Source};

/// Why the model could not be evaluated at a parameter vector.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The scenario refuses the values.
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    /// The model cannot be built.
    #[error(transparent)]
    Build(#[from] build::BuildError),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] crate::integrate::SimulationError),
    /// The arm has no frequency response (not linear time-invariant, or a clamped hub).
    #[error("the arm has no motor-torque frequency response: {0}")]
    NoFrf(String),
    /// The model has no output of a data column's name.
    #[error("the model has no output {0}")]
    NoColumn(String),
    /// A model value is NaN or infinite.
    #[error("the model's {column} is not finite at {abscissa}")]
    NonFinite {
        /// The column.
        column: String,
        /// Where.
        abscissa: f64,
    },
}

/// How the model is sampled at the data's times.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// Every data time is a step: kept every `every` steps, data row `k` is kept sample
    /// `index[k]`.
    Aligned {
        /// `output.every`.
        every: usize,
        /// Kept-sample index of each row.
        index: Vec<usize>,
    },
    /// Some data time falls between steps: every step is kept and interpolated linearly.
    Interpolated,
}

/// The fit's model: the scenario source, the free keys, the data and the column weights.
#[derive(Debug)]
pub struct Problem<'a> {
    /// The scenario text.
    pub source: &'a Source,
    /// `--set` edits.
    pub sets: &'a [String],
    /// The free keys, in parameter order.
    pub keys: &'a [String],
    /// The data.
    pub data: &'a Data,
    /// `sigma_c` of each data column.
    pub sigma: Vec<f64>,
    /// Overrides every evaluation adds (`simulation.duration`, `output.every`).
    pub fixed: Vec<Override>,
    /// How the model is sampled (time domain).
    pub sampling: Sampling,
    /// `simulation.step`, s.
    pub step: f64,
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl<'a> Problem<'a> {
    /// The problem of `data` on the scenario `base` (loaded from `source` with `sets`).
    pub fn new(
        source: &'a Source,
        sets: &'a [String],
        keys: &'a [String],
        data: &'a Data,
        base: &Scenario,
    ) -> Self {
        let h = base.simulation.step;
        let mut fixed = Vec::new();
        let mut sampling = Sampling::Interpolated;
        if data.domain == Domain::Time {
            let last = *data.abscissa.last().unwrap_or(&0.0);
            let n = ((last / h) - 1e-6).ceil().max(1.0);
            let origin = format!("the last time_s of {}", data.path.display());
            fixed.push(Override::with_origin(
                "simulation.duration",
                format!("{:?}", n * h),
                origin,
            ));
            let steps: Option<Vec<usize>> = data
                .abscissa
                .iter()
                .map(|t| {
                    let k = t / h;
                    ((k - k.round()).abs() < 1e-6).then_some(k.round() as usize)
                })
                .collect();
            let every = steps
                .as_ref()
                .map(|s| s.iter().fold(0, |g, &k| gcd(g, k)).max(1));
            if let (Some(s), Some(every)) = (steps, every) {
                sampling = Sampling::Aligned {
                    every,
                    index: s.iter().map(|k| k / every).collect(),
                };
            }
            let every = match &sampling {
                Sampling::Aligned { every, .. } => *every,
                Sampling::Interpolated => 1,
            };
            fixed.push(Override::with_origin(
                "output.every",
                every.to_string(),
                format!("the sampling of {}", data.path.display()),
            ));
        }
        Problem {
            source,
            sets,
            keys,
            data,
            sigma: vec![1.0; data.columns.len()],
            fixed,
            sampling,
            step: h,
        }
    }

    /// The overrides that set the free keys to `x` (named `--free KEY` in errors).
    pub fn overrides(&self, x: &[f64]) -> Vec<Override> {
        self.keys
            .iter()
            .zip(x)
            .map(|(k, v)| Override::with_origin(k, format!("{v:?}"), format!("--free {k}={v:?}")))
            .collect()
    }

    /// The scenario at `x` (with the fit's own duration and sampling).
    ///
    /// # Errors
    /// The scenario's refusal.
    pub fn scenario(&self, x: &[f64]) -> Result<Scenario, scenario::ScenarioError> {
        let mut o = self.overrides(x);
        o.extend(self.fixed.iter().cloned());
        scenario::load_with(self.source, self.sets, &o).map(|l| l.scenario)
    }

    /// The model's value of every data column at every data row, and for the time domain the
    /// interpolation error bound of each column (zero where aligned).
    ///
    /// # Errors
    /// [`EvalError`].
    pub fn model(&self, x: &[f64]) -> Result<(Vec<Vec<f64>>, Vec<f64>), EvalError> {
        let scn = self.scenario(x)?;
        let out = match self.data.domain {
            Domain::Time => self.time_model(&scn)?,
            Domain::Frequency => (self.frequency_model(&scn)?, vec![0.0; self.sigma.len()]),
        };
        for (c, col) in out.0.iter().zip(&self.data.columns) {
            if let Some(k) = c.iter().position(|v| !v.is_finite()) {
                return Err(EvalError::NonFinite {
                    column: col.name.clone(),
                    abscissa: self.data.abscissa[k],
                });
            }
        }
        Ok(out)
    }

    fn time_model(&self, scn: &Scenario) -> Result<(Vec<Vec<f64>>, Vec<f64>), EvalError> {
        let sim = build::simulation(scn)?;
        let series = sim.run(&mut NoObserver)?;
        let table = series_table(&series);
        let time = table.column(&tip::TIME);
        let mut values = Vec::with_capacity(self.data.columns.len());
        let mut bounds = Vec::with_capacity(self.data.columns.len());
        for col in &self.data.columns {
            let j = table
                .position(&col.name)
                .ok_or_else(|| EvalError::NoColumn(col.name.clone()))?;
            let y: Vec<f64> = table.rows.iter().map(|r| r[j]).collect();
            match &self.sampling {
                Sampling::Aligned { index, .. } => {
                    values.push(index.iter().map(|&k| y[k.min(y.len() - 1)]).collect());
                    bounds.push(0.0);
                }
                Sampling::Interpolated => {
                    values.push(
                        self.data
                            .abscissa
                            .iter()
                            .map(|&t| interpolate(&time, &y, t, self.step))
                            .collect(),
                    );
                    bounds.push(interpolation_bound(&y));
                }
            }
        }
        Ok((values, bounds))
    }

    fn frequency_model(&self, scn: &Scenario) -> Result<Vec<Vec<f64>>, EvalError> {
        let set = build::mode_set(scn).map_err(build::BuildError::from)?;
        let arm = build::linear_arm(scn, &set)?;
        let frf_of = arm
            .frf()
            .ok_or_else(|| EvalError::NoFrf("the arm is not linear time-invariant".into()))?;
        let h: Vec<Complex64> = self
            .data
            .abscissa
            .iter()
            .map(|f| frf_of.eval(Complex64::new(0.0, 2.0 * PI * f))[1])
            .collect();
        Ok(self
            .data
            .columns
            .iter()
            .map(|c| {
                h.iter()
                    .map(|h| match c.name.as_str() {
                        n if n == frf::MAGNITUDE.name => 20.0 * h.norm().log10(),
                        n if n == frf::PHASE.name => h.arg().to_degrees(),
                        n if n == REAL => h.re,
                        n if n == IMAG => h.im,
                        _ => f64::NAN,
                    })
                    .collect()
            })
            .collect())
    }

    /// The unweighted residual `model - data` of column `c` at row `k` (a phase difference
    /// wrapped to `(-180, 180]` degrees).
    pub fn raw_residual(&self, c: usize, model: f64, data: f64) -> f64 {
        let d = model - data;
        if self.data.columns[c].name == frf::PHASE.name {
            let w = (d + 180.0).rem_euclid(360.0) - 180.0;
            if w == -180.0 {
                180.0
            } else {
                w
            }
        } else {
            d
        }
    }

    /// The unweighted residuals of every column at `x`'s model values `m`.
    pub fn raw_residuals(&self, m: &[Vec<f64>]) -> Vec<Vec<f64>> {
        m.iter()
            .enumerate()
            .map(|(c, mc)| {
                mc.iter()
                    .zip(&self.data.columns[c].values)
                    .map(|(a, b)| self.raw_residual(c, *a, *b))
                    .collect()
            })
            .collect()
    }
}

impl Residuals for Problem<'_> {
    type Error = EvalError;
    fn residuals(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        let (m, _) = self.model(x)?;
        let raw = self.raw_residuals(&m);
        Ok(raw
            .iter()
            .zip(&self.sigma)
            .flat_map(|(r, s)| r.iter().map(move |v| v / s))
            .collect())
    }
}

/// `y` (sampled at `time`, every step `h` from 0) linearly interpolated at `t`.
pub fn interpolate(time: &[f64], y: &[f64], t: f64, h: f64) -> f64 {
    let n = y.len();
    if n == 1 {
        return y[0];
    }
    let i = ((t / h).floor() as usize).min(n - 2);
    let w = (t - time[i]) / (time[i + 1] - time[i]);
    y[i] + w * (y[i + 1] - y[i])
}

/// The bound `h^2 / 8 max |y''|` of linear interpolation between steps, with `h^2 y''`
/// estimated by the second difference `y[i+1] - 2 y[i] + y[i-1]`.
pub fn interpolation_bound(y: &[f64]) -> f64 {
    y.windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .fold(0.0, f64::max)
        / 8.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Linear interpolation of the parabola `y = t^2` (`y'' = 2`) on a grid of step `h`: the
    /// chord lies `h^2 / 4` above the parabola midway between two steps, exactly the bound
    /// `h^2 / 8 max |y''|`.
    #[test]
    fn the_interpolation_bound_is_attained_by_a_parabola() {
        let h = 0.1;
        let time: Vec<f64> = (0..11).map(|k| k as f64 * h).collect();
        let y: Vec<f64> = time.iter().map(|t| t * t).collect();
        let t = 0.35;
        let err = (interpolate(&time, &y, t, h) - t * t).abs();
        let bound = interpolation_bound(&y);
        assert!((bound - h * h / 4.0).abs() < 1e-15, "{bound}");
        assert!((err - bound).abs() < 1e-12, "{err} {bound}");
    }
}
