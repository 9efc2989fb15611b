//! JSON: one object, the listing's facts as top-level keys and its rows as an array of objects
//! keyed by column name (SPEC.md `flexlink modes --format json`).

use serde_json::Value;

use super::{Cell, Exporter, Listing};
use crate::output::OutputError;

/// The JSON exporter of a [`Listing`]: its JSON fields only.
pub struct JsonExporter;

fn cell(c: &Cell) -> Value {
    match c {
        Cell::Int(i) => Value::from(*i),
        Cell::Num(x) => serde_json::json!(x),
        Cell::Bool(b) => Value::Bool(*b),
        Cell::Empty => Value::Null,
    }
}

impl Exporter for JsonExporter {
    fn render(&self, listing: &Listing) -> Result<String, OutputError> {
        let rows: Vec<Value> = listing
            .rows
            .iter()
            .map(|row| {
                let object = listing
                    .fields
                    .iter()
                    .zip(&row.cells)
                    .filter(|(f, _)| f.json)
                    .map(|(f, c)| (f.column.name.to_owned(), cell(c)))
                    .collect();
                Value::Object(object)
            })
            .collect();
        let mut object = listing.facts.clone();
        object.insert(listing.rows_key.to_owned(), Value::Array(rows));
        Ok(serde_json::to_string_pretty(&Value::Object(object))? + "\n")
    }
}
