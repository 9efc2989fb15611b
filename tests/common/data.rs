//! Reading what the binary writes: CSV tables and the matrices of a `statespace` export.

use flexlink::output::statespace::StateSpaceExport;
use nalgebra::DMatrix;
use std::path::Path;

/// A CSV file as its header and rows of strings.
pub fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rdr = csv::Reader::from_path(p).unwrap();
    let header = rdr.headers().unwrap().iter().map(str::to_owned).collect();
    let rows = rdr
        .records()
        .map(|r| r.unwrap().iter().map(str::to_owned).collect())
        .collect();
    (header, rows)
}

/// CSV text with a header and numeric rows, split on commas.
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The numeric rows of a CSV file (header skipped).
pub fn read_csv_numbers(p: &Path) -> Vec<Vec<f64>> {
    parse_csv(&std::fs::read_to_string(p).unwrap()).1
}

/// A named matrix of a state-space export.
pub fn matrix(e: &StateSpaceExport, name: &str) -> DMatrix<f64> {
    let m = e.matrix(name).unwrap();
    DMatrix::from_fn(m.rows.len(), m.rows[0].len(), |i, j| m.rows[i][j])
}
