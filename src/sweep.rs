//! Parameter sweeps (SPEC.md `flexlink sweep`): `--vary KEY=LIST` with `LIST` either `a,b,c`
//! or `start:stop:step` (inclusive), the Cartesian product of all of them, and `--shard I/N`.
//!
//! Ranges are computed in exact decimal arithmetic (integer mantissa and power-of-ten
//! exponent), so `0.1:0.3:0.1` gives exactly the values `0.1, 0.2, 0.3` as written, with no
//! drift; each value is handed to `--set` as decimal text and parsed once by TOML.

use std::path::Path;

use crate::metrics::Metrics;
use crate::output::{columns, fmt_num, Column, OutputError};
use crate::run::RunError;
use crate::scenario::{ScenarioError, Source};

/// One `--vary KEY=LIST`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Vary {
    /// Dotted scenario key.
    pub key: String,
    /// Values as TOML text, in order.
    pub values: Vec<String>,
}

/// Bad `--vary` or `--shard` arguments.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{flag} {arg}: {reason}")]
pub struct SweepArgError {
    /// `--vary` or `--shard`.
    pub flag: &'static str,
    /// The argument.
    pub arg: String,
    /// What is wrong.
    pub reason: String,
}

/// Upper bound on the number of combinations of one sweep.
pub const MAX_COMBINATIONS: usize = 1_000_000;

/// A decimal number `mantissa * 10^exponent`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Decimal {
    mantissa: i128,
    exponent: i32,
}

fn parse_decimal(s: &str) -> Option<Decimal> {
    let s = s.trim();
    let (num, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], s[i + 1..].parse::<i32>().ok()?),
        None => (s, 0),
    };
    let (neg, num) = match num.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, num.strip_prefix('+').unwrap_or(num)),
    };
    let (int, frac) = num.split_once('.').unwrap_or((num, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.chars().chain(frac.chars()).all(|c| c.is_ascii_digit()) || int.len() + frac.len() > 30 {
        return None;
    }
    // exact i128 arithmetic: keep every value below 10^36
    if exp.abs() > 30 {
        return None;
    }
    let digits = format!("{int}{frac}");
    let mut mantissa: i128 = digits.parse().ok()?;
    if neg {
        mantissa = -mantissa;
    }
    Some(Decimal {
        mantissa,
        exponent: exp - frac.len() as i32,
    })
}

fn align(d: Decimal, exponent: i32) -> Option<i128> {
    let shift = d.exponent - exponent;
    10i128
        .checked_pow(shift as u32)
        .and_then(|p| d.mantissa.checked_mul(p))
}

fn format_decimal(mantissa: i128, exponent: i32, integer_style: bool) -> String {
    if exponent >= 0 {
        let v = mantissa.saturating_mul(10i128.saturating_pow(exponent as u32));
        return if integer_style {
            format!("{v}")
        } else {
            format!("{v}.0")
        };
    }
    let neg = mantissa < 0;
    let digits = mantissa.unsigned_abs().to_string();
    let places = (-exponent) as usize;
    let padded = format!("{digits:0>width$}", width = places + 1);
    let (int, frac) = padded.split_at(padded.len() - places);
    format!("{}{int}.{frac}", if neg { "-" } else { "" })
}

/// Parse `KEY=LIST`.
pub fn parse_vary(arg: &str) -> Result<Vary, SweepArgError> {
    let bad = |reason: String| SweepArgError {
        flag: "--vary",
        arg: arg.to_owned(),
        reason,
    };
    let (key, list) = arg.split_once('=').ok_or_else(|| {
        bad(
            "expected KEY=LIST, for example joint.stiffness=1,2,4 or joint.damping=0.1:0.5:0.1"
                .into(),
        )
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad(
            "the key must be a dotted scenario key such as joint.stiffness".into(),
        ));
    }
    let list = list.trim();
    let values = if list.contains(':') {
        let parts: Vec<&str> = list.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("a range is start:stop:step".into()));
        }
        let nums: Vec<Decimal> = parts
            .iter()
            .map(|p| parse_decimal(p).ok_or_else(|| bad(format!("`{p}` is not a decimal number"))))
            .collect::<Result<_, _>>()?;
        let integer_style = parts.iter().all(|p| !p.contains(['.', 'e', 'E']));
        let e = nums.iter().map(|d| d.exponent).min().unwrap_or(0);
        let overflow = || bad("numbers too large for an exact range".into());
        let (a, b, h) = (
            align(nums[0], e).ok_or_else(overflow)?,
            align(nums[1], e).ok_or_else(overflow)?,
            align(nums[2], e).ok_or_else(overflow)?,
        );
        if h <= 0 {
            return Err(bad("the step must be positive".into()));
        }
        if b < a {
            return Err(bad("stop is below start".into()));
        }
        let n = (b - a) / h + 1;
        // compared as i128: a count past usize::MAX must not wrap below the limit
        if n > MAX_COMBINATIONS as i128 {
            return Err(bad(format!(
                "{n} values is more than the limit of {MAX_COMBINATIONS}"
            )));
        }
        (0..n)
            .map(|k| format_decimal(a + k * h, e, integer_style))
            .collect()
    } else {
        let v: Vec<String> = list.split(',').map(|s| s.trim().to_owned()).collect();
        if v.iter().any(String::is_empty) {
            return Err(bad("empty value in the list".into()));
        }
        v
    };
    Ok(Vary {
        key: key.to_owned(),
        values,
    })
}

/// The number of combinations of `varies` (the product of the list lengths), saturating.
pub fn count_combinations(varies: &[Vary]) -> u128 {
    varies
        .iter()
        .fold(1u128, |acc, v| acc.saturating_mul(v.values.len() as u128))
}

/// The Cartesian product of the varied values, the first `--vary` slowest; each combination as
/// `KEY=VALUE` strings for `--set`.
pub fn combinations(varies: &[Vary]) -> Result<Vec<Vec<String>>, SweepArgError> {
    let total = varies
        .iter()
        .try_fold(1usize, |acc, v| acc.checked_mul(v.values.len()));
    match total {
        Some(t) if t <= MAX_COMBINATIONS => {}
        _ => {
            return Err(SweepArgError {
                flag: "--vary",
                arg: varies
                    .iter()
                    .map(|v| v.key.as_str())
                    .collect::<Vec<_>>()
                    .join(" x "),
                reason: format!("more than {MAX_COMBINATIONS} combinations"),
            })
        }
    }
    let mut out: Vec<Vec<String>> = vec![vec![]];
    for v in varies {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                v.values.iter().map(move |val| {
                    let mut p = prefix.clone();
                    p.push(format!("{}={}", v.key, val));
                    p
                })
            })
            .collect();
    }
    Ok(out)
}

/// `--shard I/N`: run only every N-th combination starting at I (1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// I, 1-based.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl Shard {
    /// Parse `I/N` with `1 <= I <= N`.
    pub fn parse(arg: &str) -> Result<Shard, SweepArgError> {
        let bad = |reason: &str| SweepArgError {
            flag: "--shard",
            arg: arg.to_owned(),
            reason: reason.to_owned(),
        };
        let (i, n) = arg
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, for example 2/8"))?;
        let i: usize = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 || i == 0 || i > n {
            return Err(bad("need 1 <= I <= N"));
        }
        Ok(Shard { index: i, count: n })
    }

    /// Whether the 0-based combination `k` belongs to this shard.
    pub fn contains(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_ranges_do_not_drift() {
        let v = parse_vary("joint.damping=0.1:0.3:0.1").unwrap();
        assert_eq!(v.values, ["0.1", "0.2", "0.3"]);
        let parsed: Vec<f64> = v.values.iter().map(|s| s.parse().unwrap()).collect();
        assert_eq!(parsed, [0.1, 0.2, 0.3]);
        let v = parse_vary("x=0:1:0.1").unwrap();
        assert_eq!(v.values.len(), 11);
        assert_eq!(v.values[7], "0.7");
        assert_eq!(
            parse_vary("modes.count=2:6:2").unwrap().values,
            ["2", "4", "6"]
        );
        assert_eq!(
            parse_vary("x=1e-3:3e-3:1e-3").unwrap().values,
            ["0.001", "0.002", "0.003"]
        );
        assert_eq!(
            parse_vary("x=-0.2:0.2:0.2").unwrap().values,
            ["-0.2", "0.0", "0.2"]
        );
        // stop not on the grid: the last value is below it
        assert_eq!(
            parse_vary("x=1:2:0.3").unwrap().values,
            ["1.0", "1.3", "1.6", "1.9"]
        );
        assert_eq!(
            parse_vary("simulation.method=gl,trapezoidal")
                .unwrap()
                .values,
            ["gl", "trapezoidal"]
        );
    }

    #[test]
    fn every_metric_column_has_a_value() {
        let m = Metrics {
            peak_tip_deflection_m: 1.0,
            rms_tip_deflection_m: 2.0,
            settling_time_s: 3.0,
            final_hub_angle_rad: 4.0,
            dominant_frequency_hz: 5.0,
            min_damping_ratio: 6.0,
            closed_loop: Some(crate::control::metrics::LoopMetrics {
                rise_time_s: 8.0,
                overshoot: 9.0,
                settling_time_s: 3.0,
                residual_tip_vibration_m: 10.0,
                peak_torque_nm: 11.0,
                peak_voltage_v: 12.0,
                saturated_fraction: 13.0,
            }),
        };
        let o = SweepOutcome {
            metrics: m,
            wall_s: 7.0,
            estimated_error: Some(14.0),
        };
        let values: Vec<Option<f64>> = columns::SWEEP_METRICS.iter().map(|c| o.value(c)).collect();
        assert_eq!(values, (1..=14).map(|k| Some(k as f64)).collect::<Vec<_>>());
    }

    #[test]
    fn bad_ranges() {
        for a in [
            "x", "=1,2", "x=1:2", "x=1:0:1", "x=0:1:0", "x=a:b:c", "x=1,,2",
        ] {
            assert!(parse_vary(a).is_err(), "{a}");
        }
    }

    #[test]
    fn product_and_shards() {
        let a = parse_vary("a=1,2").unwrap();
        let b = parse_vary("b=x,y,z").unwrap();
        let c = combinations(&[a, b]).unwrap();
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], ["a=1", "b=x"]);
        assert_eq!(c[5], ["a=2", "b=z"]);
        let s = Shard::parse("2/3").unwrap();
        let mine: Vec<usize> = (0..6).filter(|k| s.contains(*k)).collect();
        assert_eq!(mine, [1, 4]);
        // every combination in exactly one shard
        for k in 0..6 {
            assert_eq!(
                (1..=3)
                    .filter(|i| Shard {
                        index: *i,
                        count: 3
                    }
                    .contains(k))
                    .count(),
                1
            );
        }
        assert!(
            Shard::parse("0/3").is_err()
                && Shard::parse("4/3").is_err()
                && Shard::parse("x").is_err()
        );
    }
}

/// A sweep that cannot start.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The thread pool of `-j`.
    #[error("cannot start the worker threads")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

/// Why one run of a sweep failed: its row of `sweep.csv` holds the message, and the sweep goes
/// on.
#[derive(Debug, thiserror::Error)]
pub enum SweepRunError {
    /// The combination is not a valid scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Its series could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// What one successful run of a sweep gives: its metrics and wall time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepOutcome {
    /// The run's metrics.
    pub metrics: Metrics,
    /// Its wall time, s.
    pub wall_s: f64,
    /// Its `estimated_error` ([`crate::run::RunResult::estimated_error`]).
    pub estimated_error: Option<f64>,
}

impl SweepOutcome {
    /// The value of the `sweep.csv` column `column` ([`columns::SWEEP_METRICS`]), by name.
    pub fn value(&self, column: &Column) -> Option<f64> {
        if *column == columns::WALL {
            Some(self.wall_s)
        } else if *column == columns::ESTIMATED_ERROR {
            self.estimated_error
        } else {
            self.metrics.value(column)
        }
    }
}

/// One row of `sweep.csv`.
#[derive(Debug)]
pub struct SweepRow {
    /// Run number, 1-based over the whole sweep (not the shard).
    pub run: usize,
    /// The varied values as given.
    pub values: Vec<String>,
    /// The metrics and the run's wall time, or the error that stopped it.
    pub outcome: Result<SweepOutcome, SweepRunError>,
}

/// Run the combinations `selected` (0-based indices into `combos`) of a sweep on `source` with
/// the user's `base_sets`, in parallel on `jobs` threads (all cores if `None`), writing each
/// run's series into `series_dir/run-NNNN/` when given (one set each,
/// [`crate::output::write_set`]). `on_row` is called with every row as its run ends, after its
/// series are in place (the caller appends it to `sweep.partial.csv`). A run that fails is a
/// row with its error; the sweep goes on.
///
/// # Errors
/// [`SweepError::Threads`] if the worker threads cannot be started.
pub fn run_sweep(
    source: &Source,
    base_sets: &[String],
    combos: &[Vec<String>],
    selected: &[usize],
    jobs: Option<usize>,
    series_dir: Option<&Path>,
    on_row: &(dyn Fn(&SweepRow) + Sync),
) -> Result<Vec<SweepRow>, SweepError> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()?;
    let one = |k: usize| -> SweepRow {
        let mut sets = base_sets.to_vec();
        sets.extend_from_slice(&combos[k]);
        let values = combos[k]
            .iter()
            .map(|kv| {
                kv.split_once('=')
                    .map_or(String::new(), |(_, v)| v.to_owned())
            })
            .collect();
        let outcome = (|| -> Result<SweepOutcome, SweepRunError> {
            let scn = crate::scenario::load(source, &sets)?;
            let result = if let Some(dir) = series_dir {
                // (the test hook's pause before the run: its folder appears with its row)
                crate::output::files::test_slow_run();
                let run_dir = dir.join(format!("run-{:04}", k + 1));
                // a symlink planted at a run folder's name is replaced, never followed
                if std::fs::symlink_metadata(&run_dir).is_ok_and(|m| m.file_type().is_symlink()) {
                    std::fs::remove_file(&run_dir).map_err(|e| OutputError::Io {
                        path: run_dir.clone(),
                        reason: e.to_string(),
                    })?;
                }
                // the series streamed into the run's set as it steps (bounded memory)
                crate::run::run_into(&scn, &mut crate::progress::Silent, &run_dir).map_err(|e| {
                    match e {
                        RunError::Output(e) => SweepRunError::Output(e),
                        e => SweepRunError::Run(e),
                    }
                })?
            } else {
                let result = crate::run::run(&scn, &mut crate::progress::Silent)?;
                crate::output::files::test_slow_run();
                result
            };
            Ok(SweepOutcome {
                metrics: result.metrics,
                wall_s: result.wall_s,
                estimated_error: result.estimated_error,
            })
        })();
        let row = SweepRow {
            run: k + 1,
            values,
            outcome,
        };
        on_row(&row);
        row
    };
    Ok(pool.install(|| selected.par_iter().map(|&k| one(k)).collect()))
}

/// The header line of `sweep.csv` ([`columns::sweep_header`]), with its newline.
pub fn header_line(keys: &[String]) -> String {
    csv_line(columns::sweep_header(keys))
}

fn csv_line<I, T>(fields: I) -> String
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut wtr = csv::Writer::from_writer(Vec::new());
    // writing into memory cannot fail
    let _ = wtr.write_record(fields);
    let bytes = wtr.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The line of `sweep.csv` of one row, with its newline: `run`, the varied values, the metrics
/// and `error` (empty for a run that succeeded; the metrics are empty for one that failed, and
/// a metric that never happens, such as a settling time, is empty too).
pub fn row_line(r: &SweepRow) -> String {
    let mut rec = vec![r.run.to_string()];
    rec.extend(r.values.iter().cloned());
    match &r.outcome {
        Ok(outcome) => {
            for c in &columns::SWEEP_METRICS {
                let x = outcome.value(c).unwrap_or(f64::NAN);
                rec.push(if x.is_finite() {
                    fmt_num(x)
                } else {
                    String::new()
                });
            }
            rec.push(String::new());
        }
        Err(e) => {
            rec.extend(std::iter::repeat_n(
                String::new(),
                columns::SWEEP_METRICS.len(),
            ));
            rec.push(e.to_string().replace(['\n', '\r'], " "));
        }
    }
    csv_line(&rec)
}

/// One finished row read back from `sweep.partial.csv`: its line as written and its fields.
#[derive(Clone, Debug, PartialEq)]
pub struct FinishedRow {
    /// Run number, 1-based.
    pub run: usize,
    /// The line, with its newline.
    pub line: String,
    /// The fields of the line.
    pub fields: Vec<String>,
}

impl FinishedRow {
    /// Whether the run failed (its `error` field is not empty).
    pub fn failed(&self) -> bool {
        self.fields.last().is_some_and(|e| !e.is_empty())
    }
}

/// Parse one line of `sweep.csv` (or of the partial file): the fields, the run number first.
pub fn parse_line(line: &str) -> Option<FinishedRow> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let rec = rdr.records().next()?.ok()?;
    let fields: Vec<String> = rec.iter().map(str::to_owned).collect();
    let run = fields.first()?.parse().ok()?;
    Some(FinishedRow {
        run,
        line: format!("{}\n", line.trim_end_matches(['\n', '\r'])),
        fields,
    })
}

/// Read `sweep.partial.csv` for `--resume`: its complete lines (a last line cut by a kill is
/// dropped), checked against this sweep: the same header, and each row's values those of its
/// run in `combos`. Returns the rows by run (the last of repeated rows wins) and the length of
/// the complete part (the file is cut there before appending).
///
/// # Errors
/// A message saying which line does not belong to this sweep.
pub fn read_partial(
    text: &str,
    keys: &[String],
    combos: &[Vec<String>],
) -> Result<(std::collections::BTreeMap<usize, FinishedRow>, usize), String> {
    let complete = text.rfind('\n').map_or(0, |i| i + 1);
    let mut lines = text[..complete].lines();
    let header = lines.next().unwrap_or_default();
    if format!("{header}\n") != header_line(keys) {
        return Err(format!(
            "its header `{header}` is not this sweep's `{}`",
            header_line(keys).trim_end()
        ));
    }
    let mut rows = std::collections::BTreeMap::new();
    for (i, line) in lines.enumerate() {
        let bad = |why: &str| format!("line {}: {why}", i + 2);
        let row = parse_line(line).ok_or_else(|| bad("not a row of sweep.csv"))?;
        let Some(combo) = row.run.checked_sub(1).and_then(|k| combos.get(k)) else {
            return Err(bad(&format!("run {} is not in this sweep", row.run)));
        };
        let values: Vec<&str> = combo
            .iter()
            .map(|kv| kv.split_once('=').map_or("", |(_, v)| v))
            .collect();
        if row.fields.len() < 1 + values.len() || row.fields[1..=values.len()] != values[..] {
            return Err(bad(&format!(
                "run {} has other values than this sweep's",
                row.run
            )));
        }
        rows.insert(row.run, row);
    }
    Ok((rows, complete))
}
