//! Output files (SPEC.md "Output files") and what the commands print, in one place:
//!
//! - [`columns`]: every column set of SPEC.md, defined once (name, unit, integer or not);
//! - [`records`]: the typed rows the commands print (modes, poles, spinning modes) and the
//!   numeric tables of `--shapes` and `frf.csv`;
//! - [`format`](mod@format): one exporter per format (aligned table, CSV, JSON) of a [`format::Listing`];
//! - [`run_files`]: `tip.csv`, `modal.csv`, the metrics and `summary.json` of a run, and the
//!   writing of its files and plots;
//! - [`statespace`]: the named matrices of `flexlink statespace`.
//!
//! - [`files`]: how files reach the disk (temporary file or folder, then rename or swap;
//!   locks; stale temporaries; devices and stdout): README "Guarantees".
//!
//! Numbers are written in Rust's shortest round-trip form (`{:?}`), so they read back exactly.

pub mod columns;
pub mod files;
pub mod format;
pub mod records;
pub mod run_files;
pub mod statespace;

pub use columns::Column;
pub use files::{
    interrupt_and_exit, is_own_name, lock_dir, lock_file, set_interrupt_note, write_atomic,
    write_new, write_set, write_stdout,
};

use std::path::{Path, PathBuf};

/// Errors of writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An OS error while writing `path`.
    #[error("cannot write {}: {reason}", path.display())]
    Io {
        /// The destination.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// Another flexlink run is writing into the same folder.
    #[error("{} is in use by another flexlink run (it holds the folder's lock); wait for it to finish or choose another output folder", path.display())]
    Busy {
        /// The folder.
        path: PathBuf,
    },
    /// Drawing a plot.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// Serialising JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

/// Create `dir` and its parents, with a clear error.
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))
}

/// Format a number in shortest round-trip form.
pub fn fmt_num(x: f64) -> String {
    format!("{x:?}")
}

/// A table of named columns of numbers (a time series, a shape table), written as CSV with a
/// header row by [`format::csv::write_table`].
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<f64>>,
    /// Indices of the columns written as integers.
    pub integer_columns: Vec<usize>,
}

impl Table {
    /// A table with these column names, all real-valued.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
            integer_columns: Vec::new(),
        }
    }

    /// A table of these columns (names and integer columns from their definitions).
    pub fn of(columns: &[Column]) -> Self {
        Table {
            integer_columns: (0..columns.len()).filter(|&j| columns[j].integer).collect(),
            ..Table::new(columns::names(columns))
        }
    }

    /// Position of the column called `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The values of the column `column`, empty if the table has no such column.
    pub fn column(&self, column: &Column) -> Vec<f64> {
        self.position(column.name)
            .map(|j| self.rows.iter().map(|r| r[j]).collect())
            .unwrap_or_default()
    }

    /// Write as CSV atomically to `path`.
    pub fn save(&self, path: &Path) -> Result<(), OutputError> {
        write_atomic(path, |w| format::csv::write_table(w, self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for x in [0.1, 1.0 / 3.0, 1e-300, -2.5e17, 6.02214076e23, 0.0, -0.0] {
            let s = fmt_num(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        let mut t = Table::of(&[Column::integer("mode", ""), Column::real("x", "")]);
        t.rows.push(vec![0.0, 0.5]);
        t.save(&p).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "mode,x\n0,0.5\n");
        let failing = write_atomic(&dir.path().join("b.csv"), |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failing.is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}
