//! Writing a [`Dataset`] as a `bikeloop dataset v1` CSV file: [`write_dataset_csv`]
//! (column order, metadata order and number formatting as in the format's description,
//! [`crate::dataset_csv`]).

use std::io::{BufWriter, Write};

use super::{MAGIC, PER_LANDMARK_KEYS, SCALAR_KEYS, SCAN_KEY, VECTOR_COLUMNS};
use crate::dataset::Dataset;
use crate::mat5::MatVariable;

/// Writes `dataset` as a `bikeloop dataset v1` CSV (see [`crate::dataset_csv`]). The
/// writer is buffered here; IO errors are returned as they come.
pub fn write_dataset_csv<W: Write>(w: W, dataset: &Dataset) -> std::io::Result<()> {
    let variables = dataset.to_variables();
    let find = |name: &str| variables.iter().find(|v| v.name == name);
    let mut w = BufWriter::new(w);

    writeln!(w, "{MAGIC}")?;
    if let Some(map) = find("l") {
        let l = map.rows;
        for j in 0..l.min(map.data.len() / 2) {
            writeln!(
                w,
                "# landmark {} {} {}",
                j + 1,
                map.data[j],
                map.data[l + j]
            )?;
        }
    }
    for key in SCALAR_KEYS.iter().chain(&PER_LANDMARK_KEYS) {
        if let Some(variable) = find(key) {
            write!(w, "# {key}")?;
            for value in &variable.data {
                write!(w, " {value}")?;
            }
            writeln!(w)?;
        }
    }
    if let Some(scan) = find(SCAN_KEY) {
        let rows = scan.rows;
        for row in 0..rows {
            write!(w, "# {SCAN_KEY}")?;
            for column in 0..scan.cols {
                write!(w, " {}", scan.data[column * rows + row])?;
            }
            writeln!(w)?;
        }
    }

    let n = dataset.n_samples();
    let mut columns: Vec<(String, &[f64])> = VECTOR_COLUMNS
        .iter()
        .filter_map(|&name| find(name).map(|v| (name.to_owned(), v.data.as_slice())))
        .collect();
    if let (Some(r), Some(b)) = (find("r"), find("b")) {
        for j in 0..r.cols.min(b.cols) {
            columns.push((format!("r{}", j + 1), column_of(r, j)));
            columns.push((format!("b{}", j + 1), column_of(b, j)));
        }
    }

    let names: Vec<&str> = columns.iter().map(|(name, _)| name.as_str()).collect();
    writeln!(w, "{}", names.join(","))?;
    for k in 0..n {
        for (i, (_, values)) in columns.iter().enumerate() {
            let separator = if i == 0 { "" } else { "," };
            match values.get(k) {
                Some(value) => write!(w, "{separator}{value}")?,
                None => write!(w, "{separator}NaN")?,
            }
        }
        writeln!(w)?;
    }
    w.flush()
}

/// Column `j` of the column-major matrix `variable` (empty if out of range).
fn column_of(variable: &MatVariable, j: usize) -> &[f64] {
    let n = variable.rows;
    variable.data.get(j * n..(j + 1) * n).unwrap_or(&[])
}
