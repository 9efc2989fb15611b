//! The measured data of `flexlink fit` (SPEC.md "Fitting"): a CSV file with a header row.
//!
//! - Time domain: a `time_s` column (seconds from the start of the run, `>= 0`, strictly
//!   increasing, any spacing) and any of the output columns of `tip.csv`
//!   ([`crate::output::columns::tip::COLUMNS`], the one definition of those names, sensor
//!   columns included); `input` is the scenario's own input, not an output, and is ignored.
//! - Frequency domain: `frequency_hz` (positive, strictly increasing) with `magnitude_db` and
//!   optionally `phase_deg` (the columns of `frf.csv`), or `real` and `imag`: tip position over
//!   motor torque.
//!
//! `--column OURS=THEIRS` renames a log's header `THEIRS` to our `OURS`. Every problem is an
//! error naming the file and, where there is one, the line and the column: a missing abscissa,
//! unknown columns (with the accepted names), a cell that is not a finite number, times that do
//! not increase.

use std::path::{Path, PathBuf};

use crate::output::columns::{frf, tip};

/// `real`: the real part of tip position over motor torque, m/(N m).
pub const REAL: &str = "real";
/// `imag`: the imaginary part of tip position over motor torque, m/(N m).
pub const IMAG: &str = "imag";

/// Which kind of data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Domain {
    /// `time_s` and outputs of `tip.csv`.
    Time,
    /// `frequency_hz` and a frequency response.
    Frequency,
}

impl Domain {
    /// The abscissa's column name.
    pub fn abscissa(self) -> &'static str {
        match self {
            Domain::Time => tip::TIME.name,
            Domain::Frequency => frf::FREQUENCY.name,
        }
    }
}

/// One measured column, by our name.
#[derive(Clone, Debug, PartialEq)]
pub struct DataColumn {
    /// Our name (a `tip.csv` column, or `magnitude_db, phase_deg, real, imag`).
    pub name: String,
    /// The header in the file (differs from `name` under `--column`).
    pub header: String,
    /// One value per row.
    pub values: Vec<f64>,
}

/// A measured data file, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Data {
    /// The file.
    pub path: PathBuf,
    /// Time or frequency.
    pub domain: Domain,
    /// `time_s` or `frequency_hz` of each row.
    pub abscissa: Vec<f64>,
    /// The fitted columns, in file order.
    pub columns: Vec<DataColumn>,
    /// Columns read but not fitted, and why.
    pub ignored: Vec<String>,
}

impl Data {
    /// Number of measured values (rows times fitted columns).
    pub fn len(&self) -> usize {
        self.abscissa.len() * self.columns.len()
    }
    /// Whether there is nothing to fit.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A bad data file or a bad `--column`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct DataError {
    /// The file.
    pub path: PathBuf,
    /// The 1-based line, if the problem has one.
    pub line: Option<u64>,
    /// What is wrong and what to do.
    pub message: String,
}

/// The output columns a time-domain log may hold: every `tip.csv` column but `time_s` and
/// `input`.
pub fn time_columns() -> Vec<&'static str> {
    tip::COLUMNS
        .iter()
        .map(|c| c.name)
        .filter(|n| *n != tip::TIME.name && *n != tip::INPUT.name)
        .collect()
}

/// The columns a frequency response may hold besides `frequency_hz`.
pub fn frequency_columns() -> Vec<&'static str> {
    vec![frf::MAGNITUDE.name, frf::PHASE.name, REAL, IMAG]
}

/// Read and check `path`, renaming headers by `renames` (`(ours, theirs)`, `--column`).
///
/// # Errors
/// [`DataError`] as in the module docs.
pub fn read(path: &Path, renames: &[(String, String)]) -> Result<Data, DataError> {
    let err = |line: Option<u64>, message: String| DataError {
        path: path.to_owned(),
        line,
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|e| err(None, format!("cannot read the data file: {e}")))?;
    let head = rdr
        .headers()
        .map_err(|e| err(None, format!("cannot read the header row: {e}")))?
        .clone();
    // the header's line: after the leading `#` comment lines (csv's own position skips them)
    let header_line = std::fs::read_to_string(path).map_or(1, |t| {
        1 + t
            .lines()
            .take_while(|l| l.trim_start().starts_with('#'))
            .count() as u64
    });
    let header: Vec<String> = head.iter().map(str::to_owned).collect();
    let listed = |v: &[String]| v.join(", ");
    for (ours, theirs) in renames {
        if !header.iter().any(|h| h == theirs) {
            return Err(err(
                Some(header_line),
                format!(
                    "--column {ours}={theirs}: the file has no column `{theirs}`; its columns: {}",
                    listed(&header)
                ),
            ));
        }
    }
    let names: Vec<String> = header
        .iter()
        .map(|h| {
            renames
                .iter()
                .find(|(_, theirs)| theirs == h)
                .map_or_else(|| h.clone(), |(ours, _)| ours.clone())
        })
        .collect();
    let has = |n: &str| names.iter().any(|h| h == n);
    let domain = match (has(tip::TIME.name), has(frf::FREQUENCY.name)) {
        (true, false) => Domain::Time,
        (false, true) => Domain::Frequency,
        (true, true) => {
            return Err(err(
                Some(header_line),
                "both time_s and frequency_hz: a file is either a time-domain log or a frequency response".into(),
            ))
        }
        (false, false) => {
            return Err(err(
                Some(header_line),
                format!(
                    "no time_s column (a time-domain log) and no frequency_hz column (a frequency response); the file's columns: {} (map a log's own names with --column time_s=THEIRS)",
                    listed(&header)
                ),
            ))
        }
    };
    let accepted = match domain {
        Domain::Time => time_columns(),
        Domain::Frequency => frequency_columns(),
    };
    let mut ignored = Vec::new();
    let mut unknown = Vec::new();
    let mut fitted = Vec::new();
    for (j, n) in names.iter().enumerate() {
        if n == domain.abscissa() {
            continue;
        }
        if domain == Domain::Time && n == tip::INPUT.name {
            ignored.push(format!(
                "column `{}` of {} is the scenario's input, not an output: not fitted",
                header[j],
                path.display()
            ));
        } else if accepted.contains(&n.as_str()) {
            if fitted.iter().any(|&(_, m): &(usize, &String)| m == n) {
                return Err(err(
                    Some(header_line),
                    format!("column `{n}` appears twice (after --column renames)"),
                ));
            }
            fitted.push((j, n));
        } else {
            unknown.push(header[j].clone());
        }
    }
    if !unknown.is_empty() {
        return Err(err(
            Some(header_line),
            format!(
                "unknown column{} {}; a {} file takes {} and any of: {} (map a log's own names with --column OURS=THEIRS)",
                if unknown.len() == 1 { "" } else { "s" },
                unknown.iter().map(|u| format!("`{u}`")).collect::<Vec<_>>().join(", "),
                if domain == Domain::Time { "time-domain" } else { "frequency-domain" },
                domain.abscissa(),
                accepted.join(", ")
            ),
        ));
    }
    if fitted.is_empty() {
        return Err(err(
            Some(header_line),
            format!(
                "no column to fit besides {}; give any of: {}",
                domain.abscissa(),
                accepted.join(", ")
            ),
        ));
    }
    if domain == Domain::Frequency {
        let form = |n: &str| fitted.iter().any(|(_, m)| m.as_str() == n);
        let polar = form(frf::MAGNITUDE.name) || form(frf::PHASE.name);
        let cartesian = form(REAL) || form(IMAG);
        let problem = if polar && cartesian {
            Some("give magnitude_db, phase_deg or real, imag, not both forms")
        } else if form(frf::PHASE.name) && !form(frf::MAGNITUDE.name) {
            Some("phase_deg needs magnitude_db")
        } else if cartesian && !(form(REAL) && form(IMAG)) {
            Some("real and imag go together")
        } else {
            None
        };
        if let Some(p) = problem {
            return Err(err(Some(header_line), p.into()));
        }
    }
    let x_col = names
        .iter()
        .position(|n| n == domain.abscissa())
        .unwrap_or(0);
    let mut abscissa = Vec::new();
    let mut columns: Vec<DataColumn> = fitted
        .iter()
        .map(|&(j, n)| DataColumn {
            name: n.clone(),
            header: header[j].clone(),
            values: Vec::new(),
        })
        .collect();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line());
            err(line, format!("cannot read the row: {e}"))
        })?;
        let line = rec.position().map(|p| p.line());
        let cell = |j: usize| -> Result<f64, DataError> {
            let text = rec.get(j).unwrap_or("");
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(
                    line,
                    format!(
                        "column `{}`: `{text}` is not a finite number",
                        header.get(j).map_or("?", String::as_str)
                    ),
                )),
            }
        };
        let x = cell(x_col)?;
        let name = domain.abscissa();
        match domain {
            Domain::Time if x < 0.0 => {
                return Err(err(
                    line,
                    format!("{name} = {x}: the run starts at 0 s; times must be 0 or later"),
                ))
            }
            Domain::Frequency if x <= 0.0 => {
                return Err(err(line, format!("{name} = {x}: must be positive")))
            }
            _ => {}
        }
        if let Some(&prev) = abscissa.last() {
            if x <= prev {
                return Err(err(
                    line,
                    format!("{name} = {x} does not increase (the row before has {prev}); sort the rows and remove repeated {name}"),
                ));
            }
        }
        abscissa.push(x);
        for (c, &(j, _)) in columns.iter_mut().zip(&fitted) {
            c.values.push(cell(j)?);
        }
    }
    if abscissa.len() < 2 {
        return Err(err(
            None,
            format!("{} data rows; a fit needs at least 2", abscissa.len()),
        ));
    }
    Ok(Data {
        path: path.to_owned(),
        domain,
        abscissa,
        columns,
        ignored,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempfile::TempDir, PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.csv");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn a_log_is_read_with_its_renames_and_lines() {
        let (_d, p) = file("t,defl,input\n0,0.0,0.1\n0.001,1e-3,0.1\n");
        let renames = [
            ("time_s".to_owned(), "t".to_owned()),
            ("tip_deflection_m".to_owned(), "defl".to_owned()),
        ];
        let d = read(&p, &renames).unwrap();
        assert_eq!(d.domain, Domain::Time);
        assert_eq!(d.abscissa, vec![0.0, 0.001]);
        assert_eq!(d.columns[0].name, "tip_deflection_m");
        assert_eq!(d.columns[0].values, vec![0.0, 1e-3]);
        assert_eq!(d.ignored.len(), 1);
        let e = read(&p, &[]).unwrap_err();
        assert_eq!(e.line, Some(1));
        assert!(e.message.contains("no time_s"), "{e}");
    }

    #[test]
    fn bad_rows_are_named_by_line() {
        let (_d, p) = file("time_s,hub_angle_rad\n0,0\n0.2,nan\n");
        let e = read(&p, &[]).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        let (_d, p) = file("time_s,hub_angle_rad\n0,0\n0.2,1\n0.1,2\n");
        let e = read(&p, &[]).unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        assert!(e.to_string().contains("log.csv:4"), "{e}");
        let (_d, p) = file("time_s,hub_angle_rad,strain,acc\n0,0,0,0\n");
        let e = read(&p, &[]).unwrap_err();
        assert!(e.message.contains("`strain`, `acc`"), "{e}");
        assert!(e.message.contains("tip_deflection_m"), "{e}");
        // lines count the comment lines above the header
        let (_d, p) = file("# a synthetic log\ntime_s,hub_angle_rad,x\n0,0,0\n");
        assert_eq!(read(&p, &[]).unwrap_err().line, Some(2));
        let (_d, p) = file("# a synthetic log\ntime_s,hub_angle_rad\n0,0\n0.1,inf\n");
        assert_eq!(read(&p, &[]).unwrap_err().line, Some(4));
    }
}
