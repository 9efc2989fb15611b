//! Diagnostics of a scenario: what is wrong (a typed [`Problem`]), about which dotted key, and
//! where ([`Location`]: a file position with the source line and a caret under the span, as
//! rustc and toml print them; or the command-line argument that put the value there).

use std::fmt;
use std::path::PathBuf;

/// Where a diagnostic points.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// A position in the scenario file (1-based line and column), with the line to show.
    File {
        /// The file, or `built-in scenario`.
        label: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        /// The source line and the span under it.
        excerpt: Excerpt,
    },
    /// The file as a whole (a missing table with nowhere to point).
    Whole {
        /// The file, or `built-in scenario`.
        label: String,
    },
    /// A command-line argument that set the value: `--set KEY=VALUE`, or an option such as
    /// `--count 0`.
    Argument {
        /// The argument as the user wrote it.
        arg: String,
        /// Its position among the edits (for sorting).
        index: usize,
    },
}

impl Location {
    /// The order of diagnostics: file positions by line and column, then the file as a whole,
    /// then command-line arguments in order.
    fn sort_key(&self) -> (u8, usize, usize) {
        match self {
            Location::File { line, column, .. } => (0, *line, *column),
            Location::Whole { .. } => (1, 0, 0),
            Location::Argument { index, .. } => (2, *index, 0),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File {
                label,
                line,
                column,
                ..
            } => write!(f, "{label}:{line}:{column}"),
            Location::Whole { label } => f.write_str(label),
            Location::Argument { arg, .. } => f.write_str(arg),
        }
    }
}

/// One source line and the span to underline in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Excerpt {
    /// The line, without its newline.
    pub text: String,
    /// 0-based character column where the span starts.
    pub start: usize,
    /// Span length in characters (at least 1, clipped to the line).
    pub len: usize,
}

impl Excerpt {
    /// The excerpt of byte span `span` of `text`: its first line, underlined from the span's
    /// start to its end or the end of the line.
    pub fn of(text: &str, span: std::ops::Range<usize>) -> Excerpt {
        let start = span.start.min(text.len());
        let start = (0..=start)
            .rev()
            .find(|i| text.is_char_boundary(*i))
            .unwrap_or(0);
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
        let line = text[line_start..line_end].trim_end_matches('\r');
        let col = text[line_start..start].chars().count();
        let end = span.end.clamp(start, (line_start + line.len()).max(start));
        let end = (end..=text.len())
            .find(|i| text.is_char_boundary(*i))
            .unwrap_or(text.len());
        let len = text[start..end].chars().count().max(1);
        Excerpt {
            // a tab would shift the caret: shown as one space
            text: line.replace('\t', " "),
            start: col,
            len,
        }
    }
}

/// What is wrong, with its typed cause where there is one.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// The text is not TOML.
    #[error("not valid TOML: {}", .0.message().trim())]
    Syntax(#[source] toml_edit::TomlError),
    /// A key the schema does not have.
    #[error("unknown key `{key}`{}", alternatives(.suggestion.map(|s| format!("`{s}`")), format!("{table} takes {}", backticked(.expected))))]
    UnknownKey {
        /// The key as written (last part).
        key: String,
        /// `the top level` or `[joint]`.
        table: String,
        /// The keys of that table.
        expected: Vec<&'static str>,
        /// The nearest of them, if one is near.
        suggestion: Option<&'static str>,
    },
    /// A value of the wrong type.
    #[error("expected {expected}, found {found}")]
    WrongType {
        /// `a number`, `a whole number`, `text in quotes`, ...
        expected: &'static str,
        /// What was written, in words.
        found: String,
    },
    /// A string not among the names the key takes.
    #[error("unknown value \"{value}\"{}", alternatives(.suggestion.as_ref().map(|s| format!("\"{s}\"")), format!("expected one of {}", quoted(.expected))))]
    UnknownValue {
        /// As written.
        value: String,
        /// The names the key takes.
        expected: Vec<String>,
        /// The nearest of them, if one is near.
        suggestion: Option<String>,
    },
    /// The `input.file` table cannot be used.
    #[error("{}: {source}", path.display())]
    Table {
        /// The table file, resolved against the scenario's folder.
        path: PathBuf,
        /// What is wrong with it.
        #[source]
        source: TableError,
    },
    /// A value out of range, inconsistent with another, missing, or a key that does not apply.
    #[error("{0}")]
    Check(String),
}

/// What is wrong with an input table (`input.file`).
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The CSV reader failed (cannot open, bad quoting, ragged rows).
    #[error("cannot read: {0}")]
    Csv(#[from] csv::Error),
    /// The file cannot be opened or read (the OS error, never its contents).
    #[error("cannot read: {0}")]
    Open(std::io::Error),
    /// Not a regular file (a FIFO, a device, a folder): refused before reading.
    #[error("is not a regular file (a FIFO, device or folder is never read)")]
    NotRegular,
    /// Larger than the cap.
    #[error(
        "is {bytes} bytes, more than the limit of {} bytes (64 MiB)",
        crate::scenario::validate::MAX_TABLE_BYTES
    )]
    TooLarge {
        /// Its size, bytes.
        bytes: u64,
    },
    /// The header does not name the time and value columns (`time_s,value`, or
    /// `input.columns`); a short escaped excerpt only when it looks like CSV.
    #[error("the header must name the columns `{expected}` (input.columns sets other names){}", .found.as_ref().map_or_else(|| ", and the first line is not a CSV row (not shown)".to_owned(), |e| format!(", found `{e}`")))]
    Header {
        /// The names looked for, comma-separated.
        expected: String,
        /// The header line, when it can be shown.
        found: Option<String>,
    },
    /// A cell is not a number.
    #[error("line {row}: `{text}` is not a number")]
    NotANumber {
        /// 1-based line of the file.
        row: usize,
        /// The cell.
        text: String,
    },
    /// A cell is infinite or NaN.
    #[error("line {row}: {value} is not finite")]
    NotFinite {
        /// 1-based line of the file.
        row: usize,
        /// The value.
        value: f64,
    },
    /// Times do not increase strictly.
    #[error("line {row}: times must increase strictly ({time} after {last})")]
    NotIncreasing {
        /// 1-based line of the file.
        row: usize,
        /// This row's time.
        time: f64,
        /// The previous row's time.
        last: f64,
    },
    /// No data row.
    #[error("the table has no rows")]
    Empty,
}

/// `: did you mean X? (the valid names)`, or `; the valid names`.
fn alternatives(suggestion: Option<String>, valid: String) -> String {
    match suggestion {
        Some(s) => format!(": did you mean {s}? ({valid})"),
        None => format!("; {valid}"),
    }
}

fn backticked(names: &[&str]) -> String {
    let v: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    v.join(", ")
}

fn quoted(names: &[String]) -> String {
    let v: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    v.join(", ")
}

/// One diagnostic: a problem about a key, at a location.
#[derive(Debug)]
pub struct Diagnostic {
    /// Dotted key, where one is known.
    pub key: Option<String>,
    /// What is wrong.
    pub problem: Problem,
    /// Where.
    pub location: Location,
}

impl Diagnostic {
    /// One line: `location: key: problem`.
    pub fn summary(&self) -> String {
        match &self.key {
            Some(k) => format!("{}: {k}: {}", self.location, self.problem),
            None => format!("{}: {}", self.location, self.problem),
        }
    }
}

/// The summary line, then (for a file position) the source line with a caret under the span:
///
/// ```text
/// arm.toml:4:1: beam.length: must be positive, got -0.96
///   |
/// 4 | length = -0.96
///   | ^^^^^^^^^^^^^^
/// ```
impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.summary())?;
        if let Location::File { line, excerpt, .. } = &self.location {
            let number = line.to_string();
            let pad = " ".repeat(number.len());
            write!(
                f,
                "\n{pad} |\n{number} | {}\n{pad} | {}{}",
                excerpt.text,
                " ".repeat(excerpt.start),
                "^".repeat(excerpt.len)
            )?;
        }
        Ok(())
    }
}

/// Every error of one scenario, sorted by where they are.
#[derive(Debug)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// Sort by location (file line and column, then the file, then command-line arguments);
    /// the order of checks is kept among equal locations.
    pub fn sorted(mut v: Vec<Diagnostic>) -> Diagnostics {
        v.sort_by_key(|d| d.location.sort_key());
        Diagnostics(v)
    }
}

/// Each diagnostic in full; from the second on, each starts with `error: ` (the binary writes
/// the first one's), and a count closes a list of more than one.
impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("\nerror: ")?;
            }
            write!(f, "{d}")?;
        }
        if self.0.len() > 1 {
            write!(f, "\nerror: {} mistakes in the scenario", self.0.len())?;
        }
        Ok(())
    }
}

/// Levenshtein edit distance (insertions, deletions, substitutions), by characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// The nearest of `options` to `word`, if it is within a third of the word's length (at least
/// one edit): `stifness` -> `stiffness`, `stepp` -> `step`, `colour` -> none.
pub fn nearest<'o>(word: &str, options: &[&'o str]) -> Option<&'o str> {
    let limit = (word.chars().count() / 3).max(1);
    options
        .iter()
        .map(|o| (edit_distance(word, o), *o))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, o)| o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_near_names_only() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        let keys = ["stiffness", "damping", "order"];
        assert_eq!(nearest("stifness", &keys), Some("stiffness"));
        assert_eq!(nearest("colour", &keys), None);
        let kinds = ["none", "step", "pulse"];
        assert_eq!(nearest("stepp", &kinds), Some("step"));
    }

    #[test]
    fn excerpt_underlines_the_span() {
        let text = "a = 1\nlength = -0.96\n";
        let e = Excerpt::of(text, 6..20);
        assert_eq!((e.text.as_str(), e.start, e.len), ("length = -0.96", 0, 14));
        let e = Excerpt::of(text, 15..100);
        assert_eq!((e.start, e.len), (9, 5));
        // a span on the `\r` of a CRLF line, an empty text, a span past the end
        let e = Excerpt::of("a = 1\r\nb = 2\r\n", 5..7);
        assert_eq!((e.text.as_str(), e.start, e.len), ("a = 1", 5, 1));
        assert_eq!(Excerpt::of("", 0..0).len, 1);
        assert_eq!(Excerpt::of("é = 1", 1..30).text, "é = 1");
    }
}
