//! The aligned table of the terminal: the listing's heading, a header line, one line per row
//! (fields right-aligned, separated by two spaces), then its footer.

use super::{Cell, Exporter, Listing, TableStyle};
use crate::output::OutputError;

/// The table exporter of a [`Listing`]: its table fields only.
pub struct TableExporter;

/// One field. The table is for reading, not reading back (CSV and JSON are exact): a number
/// that rounds to zero at the field's precision (`-0.0`, `-6.1e-17`) shows as `0.000`, with no
/// sign that would suggest a value the decimals do not show.
fn cell(c: &Cell, style: &TableStyle) -> String {
    let (w, p) = (style.width, style.precision);
    match c {
        Cell::Int(i) => format!("{i:>w$}"),
        Cell::Num(x) => {
            let text = format!("{x:.p$}");
            let text = match text.strip_prefix('-') {
                Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
                _ => text,
            };
            format!("{text:>w$}")
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_that_rounds_to_zero_has_no_sign() {
        let style = TableStyle {
            label: None,
            width: 7,
            precision: 3,
        };
        let shown = |x: f64| cell(&Cell::Num(x), &style);
        assert_eq!(shown(-0.0), "  0.000");
        assert_eq!(shown(-6.1e-17), "  0.000");
        assert_eq!(shown(-0.0004), "  0.000");
        assert_eq!(shown(-0.0005), " -0.001");
        assert_eq!(shown(-1.25), " -1.250");
        assert_eq!(shown(f64::NAN), "    NaN");
    }
}
