//! Reading dataset files: [`Dataset::load`] tells a CSV file from a MAT file, hands
//! CSV text to [`crate::dataset_csv`] and MAT bytes to the `matfile` reader, guarded by
//! the structural walk of [`crate::mat_scan`], and merges what they hold in order.

use std::panic::AssertUnwindSafe;
use std::path::Path;

use super::variables::Variables;
use super::{Dataset, DatasetError};
use crate::dataset_csv;
use crate::mat_scan::{self, Problem};

impl Dataset {
    /// Loads and merges `paths` in order (a later file's variable replaces an earlier
    /// one of the same name), then validates. `.mat` and `.csv` files
    /// ([`crate::dataset_csv`]) may be mixed: a CSV file is turned into the same
    /// variables first.
    pub fn load<P: AsRef<Path>>(paths: &[P]) -> Result<Dataset, DatasetError> {
        if paths.is_empty() {
            return Err(DatasetError::NoFiles);
        }
        let mut variables = Variables::default();
        for path in paths {
            let path = path.as_ref();
            let bytes = std::fs::read(path).map_err(|source| DatasetError::Io {
                file: path.to_path_buf(),
                source,
            })?;
            if is_csv(path, &bytes) {
                let csv = dataset_csv::variables_from_csv_bytes(&bytes, path)?;
                variables.insert_variables(&csv, &path.display().to_string())?;
            } else {
                let file = parse_mat(path, &bytes)?;
                variables.insert_file(path, &file)?;
            }
        }
        Self::from_variables_set(variables)
    }
}

/// A `.csv` extension (any case), or a CSV dataset's first line whatever the name.
fn is_csv(path: &Path, bytes: &[u8]) -> bool {
    let csv_extension = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    csv_extension || dataset_csv::looks_like_csv(bytes)
}

/// `bytes` of `path` through the `matfile` reader, guarded: the structure is walked
/// first ([`crate::mat_scan`]: truncation, impossible sizes and dimensions of
/// uncompressed variables), and a panic of the reader itself (reachable through
/// crafted compressed variables, which the walk cannot open) becomes
/// [`DatasetError::Corrupt`]. The default panic hook still prints the reader's panic
/// message to stderr in that case.
fn parse_mat(path: &Path, bytes: &[u8]) -> Result<matfile::MatFile, DatasetError> {
    mat_scan::scan(bytes).map_err(|problem| match problem {
        Problem::Truncated {
            element,
            offset,
            needed,
            available,
        } => DatasetError::Truncated {
            file: path.to_path_buf(),
            variable: element,
            offset,
            needed,
            available,
        },
        Problem::Corrupt(message) => DatasetError::Corrupt {
            file: path.to_path_buf(),
            message,
        },
    })?;
    let parsed = std::panic::catch_unwind(AssertUnwindSafe(|| matfile::MatFile::parse(bytes)));
    match parsed {
        Ok(Ok(file)) => Ok(file),
        Ok(Err(source)) => Err(DatasetError::Parse {
            file: path.to_path_buf(),
            hint: parse_hint(bytes).to_owned(),
            source,
        }),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".to_owned());
            Err(DatasetError::Corrupt {
                file: path.to_path_buf(),
                message: format!(
                    "the MAT reader failed on it ({what}); a size or dimension in it is impossible"
                ),
            })
        }
    }
}

/// What a file the reader rejects looks like, for [`DatasetError::Parse`].
fn parse_hint(bytes: &[u8]) -> &'static str {
    const V73: &str = "is a MATLAB v7.3 (HDF5) .mat file, which is not supported: \
                       save it as a v5/v7 MAT file (MATLAB: save(..., '-v7'))";
    const OTHER: &str = "is not a readable MATLAB v5/v7 .mat file \
                         (v7.3/HDF5 files are not supported: save with -v7)";
    const EMPTY: &str = "is empty, not a MATLAB v5/v7 .mat file \
                         (v7.3/HDF5 files are not supported either: save with -v7)";
    const HDF5_SIGNATURE: &[u8] = b"\x89HDF\r\n\x1a\n";
    if bytes.is_empty() {
        return EMPTY;
    }
    let says_v73 = bytes.starts_with(b"MATLAB 7.3");
    let hdf5_at_512 = bytes.get(512..520) == Some(HDF5_SIGNATURE);
    let version_2 = bytes.get(124..126) == Some(&[0x00, 0x02][..]);
    if says_v73 || hdf5_at_512 || version_2 || bytes.starts_with(HDF5_SIGNATURE) {
        V73
    } else {
        OTHER
    }
}
