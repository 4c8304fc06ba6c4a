//! [`DatasetError`]: why a dataset could not be loaded, with the variable and the file
//! at fault.

use std::path::PathBuf;

/// Why a dataset could not be loaded. Messages name the variable and the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// No file was given.
    #[error("no dataset file given; the replay needs t, v, om, r, b, l")]
    NoFiles,
    /// A file could not be read.
    #[error("cannot read {file}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The IO error.
        source: std::io::Error,
    },
    /// A file is not a MAT v5 file the reader understands (e.g. not a MAT file at all,
    /// or a v7.3/HDF5 one).
    #[error("{file} {hint}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// What the file looks like and what to do, e.g. "is not a readable MATLAB
        /// v5/v7 .mat file (v7.3/HDF5 files are not supported: save with -v7)".
        hint: String,
        /// The parser's error.
        source: matfile::Error,
    },
    /// A file ends inside one of its variables (a cut-off copy or download).
    #[error(
        "{file} is truncated: it ends inside variable number {variable} (its element starts at \
         byte {offset} and needs {needed} bytes, but only {available} remain); copy or save the \
         file again"
    )]
    Truncated {
        /// The file.
        file: PathBuf,
        /// 1-based number of the variable (top-level element) the file ends in.
        variable: usize,
        /// Byte offset of that element.
        offset: u64,
        /// Bytes the element needs from `offset`.
        needed: u64,
        /// Bytes the file has from `offset`.
        available: u64,
    },
    /// A CSV dataset ([`crate::dataset_csv`]) breaks the format: no or a wrong first
    /// line, no header row, an unknown column, a row with the wrong number of fields,
    /// a field that is not a number, a malformed `#` line, range/bearing columns that
    /// do not match the landmarks.
    #[error("{file}, line {line}{}: {message}", column_suffix(column.as_deref()))]
    Csv {
        /// The file.
        file: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The column's name in the header row, for a field of a data row.
        column: Option<String>,
        /// What is wrong and, where it helps, what is expected.
        message: String,
    },
    /// A file's structure is impossible (damaged, or crafted: negative or overflowing
    /// dimensions, sizes that do not fit, or a failure inside the MAT reader).
    #[error("{file} is a damaged or crafted .mat file: {message}")]
    Corrupt {
        /// The file.
        file: PathBuf,
        /// What is wrong, naming the variable where known.
        message: String,
    },
    /// A required variable is in none of the files.
    #[error("variable `{variable}` not found in {files}; the replay needs t, v, om, r, b, l")]
    Missing {
        /// The variable.
        variable: String,
        /// The files searched, comma-separated.
        files: String,
    },
    /// Some but not all of `x_true`, `y_true`, `th_true` are given.
    #[error(
        "ground truth is incomplete: `{missing}` not found in {files}; \
         give x_true, y_true and th_true together, or none of them"
    )]
    IncompleteTruth {
        /// The missing truth variables.
        missing: String,
        /// The files searched, comma-separated.
        files: String,
    },
    /// A variable has a type the replay cannot use (complex, more than two dimensions).
    #[error("`{variable}` in {file} is {what}; the replay needs real numeric matrices")]
    Unsupported {
        /// The variable.
        variable: String,
        /// The file it came from.
        file: String,
        /// What it is.
        what: String,
    },
    /// Shapes do not fit together.
    #[error("`{variable}` in {file} {message}")]
    Shape {
        /// The variable.
        variable: String,
        /// The file it came from.
        file: String,
        /// E.g. "is 100x6 but `t` has 101 samples".
        message: String,
    },
    /// A NaN or infinity where a number is needed.
    #[error("`{variable}` in {file} has a non-finite value at {location}")]
    NonFinite {
        /// The variable.
        variable: String,
        /// The file it came from.
        file: String,
        /// E.g. "sample 17" (1-based).
        location: String,
    },
    /// Time does not strictly increase.
    #[error("`t` in {file} is not strictly increasing at sample {sample} (t={t} after {previous})")]
    NotIncreasing {
        /// The file it came from.
        file: String,
        /// 1-based sample number.
        sample: usize,
        /// The offending time \[s\].
        t: f64,
        /// The time before it \[s\].
        previous: f64,
    },
    /// A value outside what the variable allows.
    #[error("`{variable}` in {file} {message}")]
    Invalid {
        /// The variable.
        variable: String,
        /// The file it came from.
        file: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// The column part of a [`DatasetError::Csv`] message (empty without a column).
fn column_suffix(column: Option<&str>) -> String {
    column
        .map(|name| format!(", column `{name}`"))
        .unwrap_or_default()
}
