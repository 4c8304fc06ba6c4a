//! A small MATLAB Level 5 MAT-file writer: [`write_mat5`] of [`MatVariable`]s, real
//! double matrices only, uncompressed.
//!
//! The `matfile` crate only reads; this writer exists for test fixtures and for users
//! converting simulated logs into the seed's `.mat` layout. It deliberately does not
//! write compressed elements, complex, sparse, cell, struct, char or integer arrays.
//!
//! Layout (MathWorks, "MAT-File Format", Level 5): a 128-byte header (116 bytes of
//! text, 8 bytes of subsystem offset, version 0x0100, endian indicator `IM` for
//! little-endian), then one `miMATRIX` element per variable holding, each padded to
//! 8 bytes: array flags (`miUINT32`, class `mxDOUBLE_CLASS`), dimensions (`miINT32`,
//! rows and columns), name (`miINT8`) and the real part (`miDOUBLE`, column-major).

use std::io::Write;

use crate::mat_v5::{MI_DOUBLE, MI_INT8, MI_INT32, MI_MATRIX, MI_UINT32, MX_DOUBLE_CLASS};

/// One real double matrix to write.
#[derive(Debug, Clone, PartialEq)]
pub struct MatVariable {
    /// MATLAB variable name: a letter, then letters, digits or `_`; at most 63 characters.
    pub name: String,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// `rows * cols` values in column-major order (the first index varies fastest).
    pub data: Vec<f64>,
}

impl MatVariable {
    /// An `n x 1` column vector.
    pub fn column(name: &str, data: Vec<f64>) -> Self {
        Self {
            name: name.to_owned(),
            rows: data.len(),
            cols: 1,
            data,
        }
    }

    /// A 1 x 1 scalar.
    pub fn scalar(name: &str, value: f64) -> Self {
        Self {
            name: name.to_owned(),
            rows: 1,
            cols: 1,
            data: vec![value],
        }
    }

    /// A `rows x cols` matrix from its values in row-major order (stored column-major); the
    /// length must be `rows * cols`, else [`Mat5Error::Shape`] names the variable.
    pub fn from_row_major(
        name: &str,
        rows: usize,
        cols: usize,
        values: Vec<f64>,
    ) -> Result<Self, Mat5Error> {
        if values.len() != rows * cols {
            return Err(Mat5Error::Shape {
                name: name.to_owned(),
                message: format!("{} values for {rows} x {cols}", values.len()),
            });
        }
        let mut data = Vec::with_capacity(values.len());
        for col in 0..cols {
            data.extend((0..rows).map(|row| values[row * cols + col]));
        }
        Ok(Self {
            name: name.to_owned(),
            rows,
            cols,
            data,
        })
    }

    /// A matrix from its rows (row-major input, stored column-major); every row
    /// must have `cols` entries, else [`Mat5Error::Shape`] names the variable.
    pub fn from_rows(name: &str, cols: usize, rows: &[Vec<f64>]) -> Result<Self, Mat5Error> {
        if let Some(bad) = rows.iter().position(|row| row.len() != cols) {
            return Err(Mat5Error::Shape {
                name: name.to_owned(),
                message: format!(
                    "row {} has {} values, expected {cols}",
                    bad + 1,
                    rows[bad].len()
                ),
            });
        }
        let mut data = Vec::with_capacity(rows.len() * cols);
        for col in 0..cols {
            data.extend(rows.iter().map(|row| row[col]));
        }
        Ok(Self {
            name: name.to_owned(),
            rows: rows.len(),
            cols,
            data,
        })
    }
}

/// Why a MAT file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum Mat5Error {
    /// The name is not a valid MATLAB identifier.
    #[error(
        "`{name}` is not a valid MATLAB variable name (a letter, then letters, digits or _, at most 63)"
    )]
    InvalidName {
        /// The offending name.
        name: String,
    },
    /// The data does not match the declared shape.
    #[error("variable `{name}`: {message}")]
    Shape {
        /// The variable.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A variable is too large for a Level 5 element (more than 2^31 - 1 per dimension or 4 GiB of data).
    #[error("variable `{name}` is too large for a MAT v5 element")]
    TooLarge {
        /// The variable.
        name: String,
    },
    /// Writing failed.
    #[error("cannot write MAT file: {0}")]
    Io(#[from] std::io::Error),
}

/// Writes `variables` as a little-endian, uncompressed Level 5 MAT file.
///
/// Every variable is checked before anything is written, so a bad variable leaves
/// the writer untouched.
pub fn write_mat5<W: Write>(mut writer: W, variables: &[MatVariable]) -> Result<(), Mat5Error> {
    let mut bytes = header();
    for variable in variables {
        check(variable)?;
    }
    for variable in variables {
        matrix_element(&mut bytes, variable)?;
    }
    writer.write_all(&bytes)?;
    writer.flush()?;
    Ok(())
}

const HEADER_TEXT_BYTES: usize = 116;

/// The 128-byte file header.
fn header() -> Vec<u8> {
    let mut text = b"MATLAB 5.0 MAT-file, written by bikeloop estimator::mat5".to_vec();
    text.resize(HEADER_TEXT_BYTES, b' ');
    let mut bytes = text;
    bytes.extend_from_slice(&[0u8; 8]); // subsystem data offset: none
    bytes.extend_from_slice(&0x0100u16.to_le_bytes()); // version
    bytes.extend_from_slice(b"IM"); // endian indicator 'MI' written little-endian
    bytes
}

fn check(variable: &MatVariable) -> Result<(), Mat5Error> {
    let name = &variable.name;
    let mut chars = name.chars();
    let valid_name = chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name.len() <= 63;
    if !valid_name {
        return Err(Mat5Error::InvalidName { name: name.clone() });
    }
    let expected = variable.rows.checked_mul(variable.cols);
    if expected != Some(variable.data.len()) {
        return Err(Mat5Error::Shape {
            name: name.clone(),
            message: format!(
                "{}x{} needs {} values, got {}",
                variable.rows,
                variable.cols,
                variable.rows.saturating_mul(variable.cols),
                variable.data.len()
            ),
        });
    }
    let too_large = i32::try_from(variable.rows).is_err()
        || i32::try_from(variable.cols).is_err()
        || variable
            .data
            .len()
            .checked_mul(8)
            .and_then(|b| b.checked_add(128))
            .is_none_or(|b| u32::try_from(b).is_err());
    if too_large {
        return Err(Mat5Error::TooLarge { name: name.clone() });
    }
    Ok(())
}

/// One `miMATRIX` element: tag, flags, dimensions, name, real part.
fn matrix_element(out: &mut Vec<u8>, variable: &MatVariable) -> Result<(), Mat5Error> {
    let mut body = Vec::new();
    // Array flags: class in the low byte, no complex/global/logical bits; nzmax 0.
    let mut flags = MX_DOUBLE_CLASS.to_le_bytes().to_vec();
    flags.extend_from_slice(&0u32.to_le_bytes());
    sub_element(&mut body, MI_UINT32, &flags);
    let too_large = || Mat5Error::TooLarge {
        name: variable.name.clone(),
    };
    let rows = i32::try_from(variable.rows).map_err(|_| too_large())?;
    let cols = i32::try_from(variable.cols).map_err(|_| too_large())?;
    let mut dims = rows.to_le_bytes().to_vec();
    dims.extend_from_slice(&cols.to_le_bytes());
    sub_element(&mut body, MI_INT32, &dims);
    sub_element(&mut body, MI_INT8, variable.name.as_bytes());
    let real: Vec<u8> = variable.data.iter().flat_map(|x| x.to_le_bytes()).collect();
    sub_element(&mut body, MI_DOUBLE, &real);
    let size = u32::try_from(body.len()).map_err(|_| too_large())?;
    out.extend_from_slice(&MI_MATRIX.to_le_bytes());
    out.extend_from_slice(&size.to_le_bytes());
    out.extend_from_slice(&body);
    Ok(())
}

/// A sub-element in the long format (8-byte tag), padded to a multiple of 8 bytes.
/// Payloads are bounded by [`check`], so the length fits in a `u32`.
fn sub_element(out: &mut Vec<u8>, data_type: u32, payload: &[u8]) {
    out.extend_from_slice(&data_type.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    let padding = (8 - payload.len() % 8) % 8;
    out.extend(std::iter::repeat_n(0u8, padding));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doubles(array: &matfile::Array) -> Vec<f64> {
        match array.data() {
            matfile::NumericData::Double { real, imag: None } => real.clone(),
            other => panic!("not real double: {other:?}"),
        }
    }

    #[test]
    fn round_trip_through_matfile() {
        let m =
            MatVariable::from_rows("r", 3, &[vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.5]]).unwrap();
        assert_eq!(m.data, vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.5]);
        let vars = vec![
            MatVariable::column("t", vec![0.0, 0.1, 0.2]),
            m,
            MatVariable::scalar("d", -0.25),
            MatVariable::column("a_long_variable_name_9", vec![f64::MAX, f64::MIN_POSITIVE]),
            MatVariable {
                name: "empty".into(),
                rows: 0,
                cols: 0,
                data: vec![],
            },
        ];
        let mut bytes = Vec::new();
        write_mat5(&mut bytes, &vars).unwrap();
        assert_eq!(bytes.len() % 8, 0);
        assert_eq!(&bytes[126..128], b"IM");
        let file = matfile::MatFile::parse(bytes.as_slice()).unwrap();
        assert_eq!(file.arrays().len(), vars.len());
        for var in &vars {
            let array = file.find_by_name(&var.name).unwrap();
            assert_eq!(array.size(), &vec![var.rows, var.cols], "{}", var.name);
            assert_eq!(doubles(array), var.data, "{}", var.name);
        }
    }

    #[test]
    fn bad_variables_write_nothing() {
        let mut bytes = Vec::new();
        let bad_name = MatVariable::scalar("1x", 0.0);
        assert!(matches!(
            write_mat5(&mut bytes, &[bad_name]),
            Err(Mat5Error::InvalidName { .. })
        ));
        let bad_shape = MatVariable {
            name: "x".into(),
            rows: 2,
            cols: 2,
            data: vec![1.0],
        };
        let err = write_mat5(&mut bytes, &[bad_shape]).unwrap_err();
        assert!(
            err.to_string().contains("2x2 needs 4 values, got 1"),
            "{err}"
        );
        assert!(bytes.is_empty());
        assert!(MatVariable::from_rows("b", 2, &[vec![1.0]]).is_err());
    }
}
