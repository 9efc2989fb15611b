//! One formatter per format (as hyperfine's exporters): a command builds a [`Listing`], typed
//! rows of the columns of [`crate::output::columns`] with the facts around them, and
//! [`Format::render`] turns it into an aligned table ([`table`]), CSV ([`csv`]) or one JSON
//! object ([`json`]). No formatter knows which command it prints.

pub mod csv;
pub mod json;
pub mod table;

use super::{Column, OutputError};

/// One value of a row.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// An integer (a row number).
    Int(i64),
    /// A number, written in shortest round-trip form (JSON `null` if not finite).
    Num(f64),
    /// A truth value.
    Bool(bool),
    /// No value: empty in CSV, `null` in JSON.
    Empty,
}

impl Cell {
    /// A number, or [`Cell::Empty`] where it is not finite.
    pub fn finite(x: f64) -> Cell {
        if x.is_finite() {
            Cell::Num(x)
        } else {
            Cell::Empty
        }
    }
}

/// How a field shows in the aligned table: right-aligned in `width` characters, numbers with
/// `precision` decimals, headed by `label` (the column's name if `None`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableStyle {
    /// Header text, if not the column name.
    pub label: Option<&'static str>,
    /// Width of the field.
    pub width: usize,
    /// Decimals of a number.
    pub precision: usize,
}

/// A column of a listing and the formats that show it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    /// The column (CSV header, JSON key).
    pub column: Column,
    /// Its style in the table format, `None` to leave it out of the table.
    pub table: Option<TableStyle>,
    /// Shown in CSV.
    pub csv: bool,
    /// Shown in JSON.
    pub json: bool,
}

impl Field {
    /// A field of every format, `width` wide with `precision` decimals in the table.
    pub const fn all(column: Column, width: usize, precision: usize) -> Self {
        Field {
            column,
            table: Some(TableStyle {
                label: None,
                width,
                precision,
            }),
            csv: true,
            json: true,
        }
    }
    /// Leave the field out of the table.
    pub const fn no_table(mut self) -> Self {
        self.table = None;
        self
    }
    /// Leave the field out of CSV.
    pub const fn no_csv(mut self) -> Self {
        self.csv = false;
        self
    }
    /// Leave the field out of JSON.
    pub const fn no_json(mut self) -> Self {
        self.json = false;
        self
    }
    /// Head the field by `label` in the table.
    pub const fn labelled(mut self, label: &'static str) -> Self {
        if let Some(t) = &mut self.table {
            t.label = Some(label);
        }
        self
    }
}

/// One row of a listing: a cell per field; `note`, where given, replaces every cell but the
/// first in the table format (a divergent mode, for example).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// One cell per field of the listing.
    pub cells: Vec<Cell>,
    /// The table's text for this row after its first cell.
    pub note: Option<String>,
}

impl From<Vec<Cell>> for Row {
    fn from(cells: Vec<Cell>) -> Self {
        Row { cells, note: None }
    }
}

/// What a command prints: rows of fields, and the facts around them.
#[derive(Clone, Debug, Default)]
pub struct Listing {
    /// The fields, in order.
    pub fields: Vec<Field>,
    /// The rows.
    pub rows: Vec<Row>,
    /// Text above the table (table format only).
    pub heading: String,
    /// Text below the table (table format only).
    pub footer: String,
    /// Top-level keys of the JSON object besides the rows.
    pub facts: serde_json::Map<String, serde_json::Value>,
    /// JSON key of the array of rows.
    pub rows_key: &'static str,
}

impl Listing {
    /// A listing of `fields` with `rows`, the JSON array under `rows_key`.
    pub fn new(fields: Vec<Field>, rows: Vec<Row>, rows_key: &'static str) -> Self {
        Listing {
            fields,
            rows,
            rows_key,
            ..Listing::default()
        }
    }
    /// Add a JSON fact.
    pub fn fact(mut self, key: &str, value: impl Into<serde_json::Value>) -> Self {
        self.facts.insert(key.to_owned(), value.into());
        self
    }
}

/// An exporter of a listing in one format.
pub trait Exporter {
    /// The listing as text.
    ///
    /// # Errors
    /// [`OutputError::Json`] if serialising fails.
    fn render(&self, listing: &Listing) -> Result<String, OutputError>;
}

/// The formats of a listing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Aligned table with the facts ([`table::TableExporter`]).
    Table,
    /// CSV, header row first, nothing else ([`csv::CsvExporter`]).
    Csv,
    /// One JSON object ([`json::JsonExporter`]).
    Json,
}

impl Format {
    /// The exporter of this format.
    pub fn exporter(self) -> &'static dyn Exporter {
        match self {
            Format::Table => &table::TableExporter,
            Format::Csv => &csv::CsvExporter,
            Format::Json => &json::JsonExporter,
        }
    }

    /// Render `listing` in this format.
    ///
    /// # Errors
    /// As [`Exporter::render`].
    pub fn render(self, listing: &Listing) -> Result<String, OutputError> {
        self.exporter().render(listing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listing() -> Listing {
        let fields = vec![
            Field::all(Column::integer("mode", ""), 5, 0),
            Field::all(Column::real("omega_rad_s", "rad/s"), 10, 3),
            Field::all(Column::real("hidden", ""), 4, 1)
                .no_table()
                .no_csv(),
        ];
        let rows = vec![
            Row::from(vec![Cell::Int(0), Cell::Num(0.5), Cell::Bool(true)]),
            Row {
                cells: vec![Cell::Int(1), Cell::Empty, Cell::Empty],
                note: Some("UNSTABLE".into()),
            },
        ];
        let mut l = Listing::new(fields, rows, "modes").fact("scenario", "arm");
        l.heading = "arm\n".into();
        l
    }

    #[test]
    fn one_listing_in_three_formats() {
        let l = listing();
        assert_eq!(
            Format::Table.render(&l).unwrap(),
            "arm\n mode  omega_rad_s\n    0       0.500\n    1  UNSTABLE\n"
        );
        assert_eq!(
            Format::Csv.render(&l).unwrap(),
            "mode,omega_rad_s\n0,0.5\n1,\n"
        );
        let j: serde_json::Value = serde_json::from_str(&Format::Json.render(&l).unwrap()).unwrap();
        assert_eq!(j["scenario"], "arm");
        assert_eq!(j["modes"][0]["omega_rad_s"], 0.5);
        assert_eq!(j["modes"][0]["hidden"], true);
        assert!(j["modes"][1]["omega_rad_s"].is_null());
    }

    /// Issue 16: `-0.0` and tiny values are kept, not flushed or cleaned: CSV and JSON write
    /// the shortest text that reads back to the same bits, sign of zero included (a signed
    /// zero is an IEEE value the computation produced; `0.1 + 0.2` stays `0.30000000000000004`).
    #[test]
    fn signed_zeros_and_tiny_numbers_round_trip_in_csv_and_json() {
        let xs = [-0.0, 0.0, -6.1e-17, 5e-324, 0.1 + 0.2];
        let fields = vec![Field::all(Column::real("x", ""), 8, 3)];
        let rows = xs.iter().map(|&x| Row::from(vec![Cell::Num(x)])).collect();
        let l = Listing::new(fields, rows, "rows");
        let csv = Format::Csv.render(&l).unwrap();
        let from_csv: Vec<f64> = csv.lines().skip(1).map(|v| v.parse().unwrap()).collect();
        assert_eq!(csv.lines().nth(1), Some("-0.0"), "{csv}");
        let j: serde_json::Value = serde_json::from_str(&Format::Json.render(&l).unwrap()).unwrap();
        let from_json: Vec<f64> = (0..xs.len())
            .map(|i| j["rows"][i]["x"].as_f64().unwrap())
            .collect();
        for (i, x) in xs.iter().enumerate() {
            assert_eq!(from_csv[i].to_bits(), x.to_bits(), "csv {x:?}");
            assert_eq!(from_json[i].to_bits(), x.to_bits(), "json {x:?}");
        }
    }
}
