//! The aligned table of the terminal: the listing's heading, a header line, one line per row
//! (fields right-aligned, separated by two spaces), then its footer.

use super::{Cell, Exporter, Listing, TableStyle};
use crate::output::OutputError;

/// The table exporter of a [`Listing`]: its table fields only.
pub struct TableExporter;

fn cell(c: &Cell, style: &TableStyle) -> String {
    let (w, p) = (style.width, style.precision);
    match c {
        Cell::Int(i) => format!("{i:>w$}"),
        Cell::Num(x) => format!("{x:>w$.p$}"),
        Cell::Bool(b) => format!("{b:>w$}"),
        Cell::Empty => format!("{:>w$}", ""),
    }
}

impl Exporter for TableExporter {
    fn render(&self, listing: &Listing) -> Result<String, OutputError> {
        let shown: Vec<(usize, TableStyle)> = listing
            .fields
            .iter()
            .enumerate()
            .filter_map(|(j, f)| f.table.map(|t| (j, t)))
            .collect();
        let mut s = listing.heading.clone();
        let header: Vec<String> = shown
            .iter()
            .map(|(j, t)| {
                let label = t.label.unwrap_or(listing.fields[*j].column.name);
                format!("{label:>w$}", w = t.width)
            })
            .collect();
        s.push_str(&header.join("  "));
        s.push('\n');
        for row in &listing.rows {
            let cells: Vec<String> = match (&row.note, shown.first()) {
                (Some(note), Some((j, t))) => vec![cell(&row.cells[*j], t), note.clone()],
                _ => shown.iter().map(|(j, t)| cell(&row.cells[*j], t)).collect(),
            };
            s.push_str(&cells.join("  "));
            s.push('\n');
        }
        s.push_str(&listing.footer);
        Ok(s)
    }
}
