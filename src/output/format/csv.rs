//! CSV: a header row of column names, then one line per row, numbers in shortest round-trip
//! form (SPEC.md "Output files").

use std::io::Write;

use super::{Cell, Exporter, Listing};
use crate::output::{fmt_num, OutputError, Table};

/// The CSV exporter of a [`Listing`]: its CSV fields only.
pub struct CsvExporter;

/// A cell as CSV text.
fn cell(c: &Cell) -> String {
    match c {
        Cell::Int(i) => i.to_string(),
        Cell::Num(x) => fmt_num(*x),
        Cell::Bool(b) => b.to_string(),
        Cell::Empty => String::new(),
    }
}

impl Exporter for CsvExporter {
    fn render(&self, listing: &Listing) -> Result<String, OutputError> {
        let shown: Vec<usize> = (0..listing.fields.len())
            .filter(|&j| listing.fields[j].csv)
            .collect();
        let header: Vec<&str> = shown
            .iter()
            .map(|&j| listing.fields[j].column.name)
            .collect();
        let mut s = header.join(",") + "\n";
        for row in &listing.rows {
            let line: Vec<String> = shown.iter().map(|&j| cell(&row.cells[j])).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
        Ok(s)
    }
}

/// Write a numeric [`Table`] as CSV: its integer columns as integers, the rest in shortest
/// round-trip form.
pub fn write_table(w: &mut dyn Write, t: &Table) -> std::io::Result<()> {
    writeln!(w, "{}", t.header.join(","))?;
    let mut line = String::new();
    for row in &t.rows {
        write_row(w, row, &t.integer_columns, &mut line)?;
    }
    Ok(())
}

/// Write one row of a numeric table as a CSV line ([`write_table`]'s form), `line` a reused
/// buffer: a streamed table ([`crate::output::run_files::SeriesWriter`]) is written row by row.
pub fn write_row(
    w: &mut dyn Write,
    row: &[f64],
    integer_columns: &[usize],
    line: &mut String,
) -> std::io::Result<()> {
    line.clear();
    for (j, x) in row.iter().enumerate() {
        if j > 0 {
            line.push(',');
        }
        let c = if integer_columns.contains(&j) {
            Cell::Int(*x as i64)
        } else {
            Cell::Num(*x)
        };
        line.push_str(&cell(&c));
    }
    line.push('\n');
    w.write_all(line.as_bytes())
}

/// A numeric [`Table`] as CSV text.
pub fn table_string(t: &Table) -> String {
    let mut buf = Vec::new();
    // writing into memory cannot fail
    let _ = write_table(&mut buf, t);
    String::from_utf8(buf).unwrap_or_default()
}
