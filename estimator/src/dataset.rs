//! A recorded localisation run in the seed's `.mat` layout: [`Dataset`], the noise
//! variances a file may carry ([`DatasetNoise`]) and [`DatasetError`].
//!
//! This is the one place in the crate that reads files: MAT v5, compressed or not,
//! through the `matfile` crate, guarded by a structural walk of the file that turns
//! truncated and crafted files into errors instead of missing variables or panics;
//! and the CSV form of [`crate::dataset_csv`], whose text it hands to that module,
//! which turns it into the same variables. A file is read as CSV when its extension
//! is `.csv` (any case) or its first line is that format's `# bikeloop dataset …`,
//! else as a MAT file. It checks names, shapes and values and reports the variable
//! and file at fault; it does not run the filter (see [`crate::replay`](mod@crate::replay)).
//!
//! Variables (the seed's names; MATLAB `load a; load b` semantics: several files are
//! merged and a later file's variable replaces an earlier one of the same name):
//!
//! | name | shape | meaning | |
//! |---|---|---|---|
//! | `t` | N×1 or 1×N | time \[s\], strictly increasing | required |
//! | `v`, `om` | N×1 or 1×N | odometry speed \[m/s\], turn rate \[rad/s\] at each sample | required |
//! | `r`, `b` | N×L | range \[m\] (0 = not seen), bearing \[rad\] to each landmark | required |
//! | `l` | L×2 | landmark positions \[m\] | required |
//! | `x_true`, `y_true`, `th_true` | N-vectors | ground truth | optional, all or none |
//! | `true_valid` | N-vector of 0/1 | 1 where the truth is valid | optional |
//! | `d` | 1×1 | lidar offset ahead of the centre \[m\] | optional |
//! | `v_var`, `om_var` | 1×1 | odometry noise variances | optional |
//! | `r_var`, `b_var` | 1×1 or L-vector | measurement noise variances | optional |
//!
//! Sample and landmark numbers in messages are 1-based (the MATLAB row and column),
//! so they can be looked up in the file directly. Other variables are ignored.

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use geometry::{Point, Pose};

use crate::dataset_csv;
use crate::mat_scan::{self, Problem};
use crate::mat5::MatVariable;

/// Variables a replay cannot do without.
const REQUIRED: [&str; 6] = ["t", "v", "om", "r", "b", "l"];

/// A validated recorded run: inputs, observations, map and optional truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    t_s: Vec<f64>,
    v_mps: Vec<f64>,
    omega_radps: Vec<f64>,
    /// N×L, row-major (one row per sample).
    range_m: Vec<f64>,
    /// N×L, row-major.
    bearing_rad: Vec<f64>,
    landmarks: Vec<Point>,
    truth: Option<Truth>,
    lidar_offset_m: Option<f64>,
    noise: DatasetNoise,
    origin: Vec<String>,
}

/// Noise variances carried by the file, if any (`v_var`, `om_var`, `r_var`, `b_var`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DatasetNoise {
    /// Odometry speed variance \[(m/s)²\].
    pub v_var: Option<f64>,
    /// Odometry turn-rate variance \[(rad/s)²\].
    pub om_var: Option<f64>,
    /// Range variance per landmark \[m²\] (a scalar in the file is repeated for every landmark).
    pub r_var: Option<Vec<f64>>,
    /// Bearing variance per landmark \[rad²\] (a scalar in the file is repeated for every landmark).
    pub b_var: Option<Vec<f64>>,
}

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

    /// Builds a dataset from in-memory variables (same names and rules as
    /// [`Dataset::load`]); `origin` names them in messages, like a file name.
    pub fn from_variables(
        variables: &[MatVariable],
        origin: &str,
    ) -> Result<Dataset, DatasetError> {
        let mut set = Variables::default();
        set.insert_variables(variables, origin)?;
        Self::from_variables_set(set)
    }

    /// The dataset as `.mat` variables in the seed's layout (for [`crate::mat5::write_mat5`]).
    pub fn to_variables(&self) -> Vec<MatVariable> {
        let (n, l) = (self.n_samples(), self.n_landmarks());
        let column_major = |row_major: &[f64]| -> Vec<f64> {
            (0..l)
                .flat_map(|j| (0..n).map(move |k| row_major[k * l + j]))
                .collect()
        };
        let mut variables = vec![
            MatVariable::column("t", self.t_s.clone()),
            MatVariable::column("v", self.v_mps.clone()),
            MatVariable::column("om", self.omega_radps.clone()),
            MatVariable {
                name: "r".into(),
                rows: n,
                cols: l,
                data: column_major(&self.range_m),
            },
            MatVariable {
                name: "b".into(),
                rows: n,
                cols: l,
                data: column_major(&self.bearing_rad),
            },
            MatVariable {
                name: "l".into(),
                rows: l,
                cols: 2,
                data: self
                    .landmarks
                    .iter()
                    .map(|p| p.x)
                    .chain(self.landmarks.iter().map(|p| p.y))
                    .collect(),
            },
        ];
        if let Some(truth) = &self.truth {
            variables.push(MatVariable::column(
                "x_true",
                truth.poses.iter().map(|p| p.x).collect(),
            ));
            variables.push(MatVariable::column(
                "y_true",
                truth.poses.iter().map(|p| p.y).collect(),
            ));
            variables.push(MatVariable::column(
                "th_true",
                truth.poses.iter().map(|p| p.heading).collect(),
            ));
            variables.push(MatVariable::column(
                "true_valid",
                truth
                    .valid
                    .iter()
                    .map(|&v| if v { 1.0 } else { 0.0 })
                    .collect(),
            ));
        }
        if let Some(d) = self.lidar_offset_m {
            variables.push(MatVariable::scalar("d", d));
        }
        if let Some(v_var) = self.noise.v_var {
            variables.push(MatVariable::scalar("v_var", v_var));
        }
        if let Some(om_var) = self.noise.om_var {
            variables.push(MatVariable::scalar("om_var", om_var));
        }
        if let Some(r_var) = &self.noise.r_var {
            variables.push(MatVariable::column("r_var", r_var.clone()));
        }
        if let Some(b_var) = &self.noise.b_var {
            variables.push(MatVariable::column("b_var", b_var.clone()));
        }
        variables
    }

    /// The samples `range` of the dataset (inputs, observations and truth of those rows;
    /// map, lidar offset and noise as they are), e.g. the tuning and the held-out part of
    /// [`crate::tune::tune`]. `None` for an empty range or one past the end.
    pub fn samples(&self, range: std::ops::Range<usize>) -> Option<Dataset> {
        if range.is_empty() || range.end > self.n_samples() {
            return None;
        }
        let l = self.n_landmarks();
        let rows = range.start * l..range.end * l;
        Some(Dataset {
            t_s: self.t_s[range.clone()].to_vec(),
            v_mps: self.v_mps[range.clone()].to_vec(),
            omega_radps: self.omega_radps[range.clone()].to_vec(),
            range_m: self.range_m[rows.clone()].to_vec(),
            bearing_rad: self.bearing_rad[rows].to_vec(),
            landmarks: self.landmarks.clone(),
            truth: self.truth.as_ref().map(|truth| Truth {
                poses: truth.poses[range.clone()].to_vec(),
                valid: truth.valid[range.clone()].to_vec(),
            }),
            lidar_offset_m: self.lidar_offset_m,
            noise: self.noise.clone(),
            origin: self
                .origin
                .iter()
                .map(|o| format!("{o} [samples {}..{}]", range.start + 1, range.end))
                .collect(),
        })
    }

    /// Number of samples N.
    pub fn n_samples(&self) -> usize {
        self.t_s.len()
    }

    /// Number of landmarks L.
    pub fn n_landmarks(&self) -> usize {
        self.landmarks.len()
    }

    /// Sample times \[s\], strictly increasing.
    pub fn t_s(&self) -> &[f64] {
        &self.t_s
    }

    /// Odometry speed at each sample \[m/s\].
    pub fn v_mps(&self) -> &[f64] {
        &self.v_mps
    }

    /// Odometry turn rate at each sample \[rad/s\].
    pub fn omega_radps(&self) -> &[f64] {
        &self.omega_radps
    }

    /// Range to landmark `j` (0-based) at sample `k` (0-based) \[m\]; 0 = not seen.
    /// `None` when out of bounds.
    pub fn range_m(&self, k: usize, j: usize) -> Option<f64> {
        self.cell(&self.range_m, k, j)
    }

    /// Bearing to landmark `j` at sample `k` \[rad\] (meaningful where the range is > 0).
    pub fn bearing_rad(&self, k: usize, j: usize) -> Option<f64> {
        self.cell(&self.bearing_rad, k, j)
    }

    /// The landmarks seen at sample `k`: `(j, range_m, bearing_rad)` for every
    /// 0-based landmark index `j` with a range > 0. Empty when `k` is out of bounds.
    pub fn observations(&self, k: usize) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
        let l = self.n_landmarks();
        let row = if k < self.n_samples() {
            k * l..(k + 1) * l
        } else {
            0..0
        };
        self.range_m[row.clone()]
            .iter()
            .zip(&self.bearing_rad[row])
            .enumerate()
            .filter(|(_, (r, _))| **r > 0.0)
            .map(|(j, (r, b))| (j, *r, *b))
    }

    /// Landmark positions \[m\], index `j` is landmark `j + 1` of the file.
    pub fn landmarks(&self) -> &[Point] {
        &self.landmarks
    }

    /// True when the dataset has ground truth.
    pub fn has_truth(&self) -> bool {
        self.truth.is_some()
    }

    /// The true pose at sample `k` when there is truth and it is valid there.
    pub fn truth(&self, k: usize) -> Option<Pose> {
        let truth = self.truth.as_ref()?;
        truth
            .valid
            .get(k)
            .copied()
            .unwrap_or(false)
            .then(|| truth.poses[k])
    }

    /// True when the dataset has ground truth that is valid at one sample at least.
    pub fn has_valid_truth(&self) -> bool {
        self.first_valid_truth().is_some()
    }

    /// The true pose at the first sample where the truth is valid; `None` without
    /// truth or when `true_valid` is 0 everywhere (then a replay needs a start pose).
    pub fn first_valid_truth(&self) -> Option<Pose> {
        (0..self.n_samples()).find_map(|k| self.truth(k))
    }

    /// Lidar offset `d` from the file \[m\], if given.
    pub fn lidar_offset_m(&self) -> Option<f64> {
        self.lidar_offset_m
    }

    /// Noise variances from the file.
    pub fn noise(&self) -> &DatasetNoise {
        &self.noise
    }

    /// The files (or in-memory origins) the dataset was read from, in load order.
    pub fn origin(&self) -> &[String] {
        &self.origin
    }

    fn cell(&self, matrix: &[f64], k: usize, j: usize) -> Option<f64> {
        let l = self.n_landmarks();
        (k < self.n_samples() && j < l).then(|| matrix[k * l + j])
    }

    /// Validation and assembly, in dependency order: time, inputs, observations, map,
    /// truth, optional scalars.
    fn from_variables_set(set: Variables) -> Result<Dataset, DatasetError> {
        for name in REQUIRED {
            set.require(name)?;
        }
        let t = set.require("t")?;
        let t_s = t.vector("t", None)?;
        if t_s.is_empty() {
            return Err(t.shape_error("t", "is empty; it needs at least one sample".into()));
        }
        let n = t_s.len();
        t.check_finite("t", &t_s)?;
        if let Some(k) = (1..n).find(|&k| t_s[k] <= t_s[k - 1]) {
            return Err(DatasetError::NotIncreasing {
                file: t.file.clone(),
                sample: k + 1,
                t: t_s[k],
                previous: t_s[k - 1],
            });
        }
        let v_mps = set.input_vector("v", n)?;
        let omega_radps = set.input_vector("om", n)?;

        let r = set.require("r")?;
        if r.rows != n {
            return Err(r.shape_error(
                "r",
                format!("is {}x{} but `t` has {n} samples", r.rows, r.cols),
            ));
        }
        let l = r.cols;
        let b = set.require("b")?;
        if (b.rows, b.cols) != (r.rows, r.cols) {
            return Err(b.shape_error(
                "b",
                format!("is {}x{} but `r` is {}x{}", b.rows, b.cols, r.rows, r.cols),
            ));
        }
        let range_m = r.row_major("r")?;
        let bearing_rad = b.row_major("b")?;
        if let Some(index) = range_m.iter().position(|&x| x < 0.0) {
            return Err(DatasetError::Invalid {
                variable: "r".into(),
                file: r.file.clone(),
                message: format!(
                    "has a negative range ({}) at sample {}, landmark {}; use 0 for \"not seen\"",
                    range_m[index],
                    index / l.max(1) + 1,
                    index % l.max(1) + 1
                ),
            });
        }

        let map = set.require("l")?;
        if map.cols != 2 {
            return Err(map.shape_error(
                "l",
                format!(
                    "is {}x{} but must be Lx2 (x, y of each landmark)",
                    map.rows, map.cols
                ),
            ));
        }
        if map.rows != l {
            return Err(map.shape_error(
                "l",
                format!("is {}x2 but `r` has {l} landmarks (columns)", map.rows),
            ));
        }
        let landmarks: Vec<Point> = (0..l)
            .map(|j| Point::new(map.data[j], map.data[l + j]))
            .collect();
        if let Some(j) = landmarks.iter().position(|p| !p.is_finite()) {
            return Err(DatasetError::NonFinite {
                variable: "l".into(),
                file: map.file.clone(),
                location: format!("landmark {}", j + 1),
            });
        }

        let truth = set.truth(n)?;
        let lidar_offset_m = set.optional_scalar("d", false)?;
        let noise = DatasetNoise {
            v_var: set.optional_scalar("v_var", true)?,
            om_var: set.optional_scalar("om_var", true)?,
            r_var: set.optional_per_landmark("r_var", l)?,
            b_var: set.optional_per_landmark("b_var", l)?,
        };
        Ok(Dataset {
            t_s,
            v_mps,
            omega_radps,
            range_m,
            bearing_rad,
            landmarks,
            truth,
            lidar_offset_m,
            noise,
            origin: set.origins,
        })
    }
}

/// Ground truth with its validity mask.
#[derive(Debug, Clone, PartialEq)]
struct Truth {
    poses: Vec<Pose>,
    valid: Vec<bool>,
}

/// One matrix as read, column-major, with the file it came from.
#[derive(Debug, Clone)]
struct Variable {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
    file: String,
}

impl Variable {
    fn shape_error(&self, name: &str, message: String) -> DatasetError {
        DatasetError::Shape {
            variable: name.to_owned(),
            file: self.file.clone(),
            message,
        }
    }

    /// The values of an N×1 or 1×N variable; `expected` is `(length, what it must match)`.
    fn vector(
        &self,
        name: &str,
        expected: Option<(usize, &str)>,
    ) -> Result<Vec<f64>, DatasetError> {
        let is_vector = self.rows == 1 || self.cols == 1 || self.data.is_empty();
        let len = self.data.len();
        match expected {
            Some((n, what)) if !is_vector || len != n => Err(self.shape_error(
                name,
                format!("is {}x{} but {what} has {n} samples", self.rows, self.cols),
            )),
            None if !is_vector => Err(self.shape_error(
                name,
                format!(
                    "is {}x{} but must be a vector (Nx1 or 1xN)",
                    self.rows, self.cols
                ),
            )),
            _ => Ok(self.data.clone()),
        }
    }

    fn check_finite(&self, name: &str, values: &[f64]) -> Result<(), DatasetError> {
        match values.iter().position(|x| !x.is_finite()) {
            Some(k) => Err(DatasetError::NonFinite {
                variable: name.to_owned(),
                file: self.file.clone(),
                location: format!("sample {}", k + 1),
            }),
            None => Ok(()),
        }
    }

    /// The N×L matrix in row-major order, every value finite.
    fn row_major(&self, name: &str) -> Result<Vec<f64>, DatasetError> {
        let (n, l) = (self.rows, self.cols);
        let mut out = vec![0.0; n * l];
        for j in 0..l {
            for k in 0..n {
                let value = self.data[j * n + k];
                if !value.is_finite() {
                    return Err(DatasetError::NonFinite {
                        variable: name.to_owned(),
                        file: self.file.clone(),
                        location: format!("sample {}, landmark {}", k + 1, j + 1),
                    });
                }
                out[k * l + j] = value;
            }
        }
        Ok(out)
    }
}

/// The merged variables of all files.
#[derive(Debug, Default)]
struct Variables {
    by_name: BTreeMap<String, Variable>,
    origins: Vec<String>,
}

impl Variables {
    fn insert(&mut self, name: String, variable: Variable) {
        self.by_name.insert(name, variable);
    }

    /// In-memory variables (or a CSV file's), named `origin` in messages.
    fn insert_variables(
        &mut self,
        variables: &[MatVariable],
        origin: &str,
    ) -> Result<(), DatasetError> {
        self.origins.push(origin.to_owned());
        for variable in variables {
            if variable.rows.checked_mul(variable.cols) != Some(variable.data.len()) {
                return Err(DatasetError::Shape {
                    variable: variable.name.clone(),
                    file: origin.to_owned(),
                    message: format!(
                        "is declared {}x{} but has {} values",
                        variable.rows,
                        variable.cols,
                        variable.data.len()
                    ),
                });
            }
            self.insert(
                variable.name.clone(),
                Variable {
                    rows: variable.rows,
                    cols: variable.cols,
                    data: variable.data.clone(),
                    file: origin.to_owned(),
                },
            );
        }
        Ok(())
    }

    fn insert_file(&mut self, path: &Path, mat: &matfile::MatFile) -> Result<(), DatasetError> {
        let file = path.display().to_string();
        self.origins.push(file.clone());
        for array in mat.arrays() {
            let unsupported = |what: String| DatasetError::Unsupported {
                variable: array.name().to_owned(),
                file: file.clone(),
                what,
            };
            let size = array.size();
            // The reader turns each i32 dimension into a usize with `as`: a negative one
            // comes back above i32::MAX, and `as i32` recovers what the file says.
            let declared: Vec<String> = size.iter().map(|&d| (d as i32).to_string()).collect();
            let declared = declared.join("x");
            if size.iter().any(|&d| i32::try_from(d).is_err()) {
                return Err(DatasetError::Corrupt {
                    file: path.to_path_buf(),
                    message: format!(
                        "variable `{}` declares dimensions {declared}; a dimension cannot be negative",
                        array.name()
                    ),
                });
            }
            if size.len() != 2 {
                return Err(unsupported(format!(
                    "{}-dimensional ({declared})",
                    size.len()
                )));
            }
            let data = real_f64(array.data()).ok_or_else(|| unsupported("complex".to_owned()))?;
            if size[0].checked_mul(size[1]) != Some(data.len()) {
                return Err(DatasetError::Corrupt {
                    file: path.to_path_buf(),
                    message: format!(
                        "variable `{}` declares dimensions {declared} but holds {} values",
                        array.name(),
                        data.len()
                    ),
                });
            }
            self.insert(
                array.name().to_owned(),
                Variable {
                    rows: size[0],
                    cols: size[1],
                    data,
                    file: file.clone(),
                },
            );
        }
        Ok(())
    }

    fn get(&self, name: &str) -> Option<&Variable> {
        self.by_name.get(name)
    }

    fn require(&self, name: &str) -> Result<&Variable, DatasetError> {
        self.get(name).ok_or_else(|| DatasetError::Missing {
            variable: name.to_owned(),
            files: self.origins.join(", "),
        })
    }

    /// A required input vector of length `n`, finite.
    fn input_vector(&self, name: &str, n: usize) -> Result<Vec<f64>, DatasetError> {
        let variable = self.require(name)?;
        let values = variable.vector(name, Some((n, "`t`")))?;
        variable.check_finite(name, &values)?;
        Ok(values)
    }

    /// `x_true`, `y_true`, `th_true` (all or none) and `true_valid`.
    fn truth(&self, n: usize) -> Result<Option<Truth>, DatasetError> {
        let names = ["x_true", "y_true", "th_true"];
        let present: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| self.get(n).is_some())
            .collect();
        let valid_var = self.get("true_valid");
        if present.is_empty() {
            return match valid_var {
                Some(var) => Err(DatasetError::Invalid {
                    variable: "true_valid".into(),
                    file: var.file.clone(),
                    message: "is given without x_true, y_true, th_true".into(),
                }),
                None => Ok(None),
            };
        }
        if present.len() != names.len() {
            let missing: Vec<&str> = names
                .iter()
                .copied()
                .filter(|n| !present.contains(n))
                .collect();
            return Err(DatasetError::IncompleteTruth {
                missing: missing.join("`, `"),
                files: self.origins.join(", "),
            });
        }
        let mut columns = Vec::with_capacity(3);
        for name in names {
            let var = self.require(name)?;
            columns.push((name, var, var.vector(name, Some((n, "`t`")))?));
        }
        let valid = match valid_var {
            None => vec![true; n],
            Some(var) => {
                let values = var.vector("true_valid", Some((n, "`t`")))?;
                if let Some(k) = values.iter().position(|&x| x != 0.0 && x != 1.0) {
                    return Err(DatasetError::Invalid {
                        variable: "true_valid".into(),
                        file: var.file.clone(),
                        message: format!("must be 0 or 1 (got {} at sample {})", values[k], k + 1),
                    });
                }
                values.iter().map(|&x| x == 1.0).collect()
            }
        };
        for (name, var, values) in &columns {
            if let Some(k) = (0..n).find(|&k| valid[k] && !values[k].is_finite()) {
                return Err(DatasetError::NonFinite {
                    variable: (*name).to_owned(),
                    file: var.file.clone(),
                    location: format!("sample {} (marked valid)", k + 1),
                });
            }
        }
        let poses = (0..n)
            .map(|k| Pose::new(columns[0].2[k], columns[1].2[k], columns[2].2[k]))
            .collect();
        Ok(Some(Truth { poses, valid }))
    }

    /// An optional 1×1 variable; `variance` requires it finite and > 0, else finite.
    fn optional_scalar(&self, name: &str, variance: bool) -> Result<Option<f64>, DatasetError> {
        let Some(var) = self.get(name) else {
            return Ok(None);
        };
        if var.data.len() != 1 {
            return Err(var.shape_error(
                name,
                format!("is {}x{} but must be a scalar (1x1)", var.rows, var.cols),
            ));
        }
        let value = var.data[0];
        check_value(var, name, value, variance, None)?;
        Ok(Some(value))
    }

    /// An optional 1×1 or L-vector of variances, expanded to L values.
    fn optional_per_landmark(
        &self,
        name: &str,
        l: usize,
    ) -> Result<Option<Vec<f64>>, DatasetError> {
        let Some(var) = self.get(name) else {
            return Ok(None);
        };
        let values = if var.data.len() == 1 {
            vec![var.data[0]; l]
        } else if (var.rows == 1 || var.cols == 1) && var.data.len() == l {
            var.data.clone()
        } else {
            return Err(var.shape_error(
                name,
                format!(
                    "is {}x{} but must be a scalar or one value per landmark ({l})",
                    var.rows, var.cols
                ),
            ));
        };
        for (j, value) in values.iter().enumerate() {
            check_value(var, name, *value, true, Some(j))?;
        }
        Ok(Some(values))
    }
}

fn check_value(
    var: &Variable,
    name: &str,
    value: f64,
    variance: bool,
    landmark: Option<usize>,
) -> Result<(), DatasetError> {
    let at = landmark
        .map(|j| format!(" for landmark {}", j + 1))
        .unwrap_or_default();
    if !value.is_finite() {
        return Err(DatasetError::NonFinite {
            variable: name.to_owned(),
            file: var.file.clone(),
            location: if at.is_empty() {
                "its only element".into()
            } else {
                at.trim_start().into()
            },
        });
    }
    if variance && value <= 0.0 {
        return Err(DatasetError::Invalid {
            variable: name.to_owned(),
            file: var.file.clone(),
            message: format!("must be a variance > 0 (got {value}{at})"),
        });
    }
    Ok(())
}

/// The column part of a [`DatasetError::Csv`] message (empty without a column).
fn column_suffix(column: Option<&str>) -> String {
    column
        .map(|name| format!(", column `{name}`"))
        .unwrap_or_default()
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

/// The real part of any numeric class as `f64`; `None` for complex data.
fn real_f64(data: &matfile::NumericData) -> Option<Vec<f64>> {
    use matfile::NumericData as N;
    fn widen<T: Copy + Into<f64>>(real: &[T]) -> Vec<f64> {
        real.iter().map(|&x| x.into()).collect()
    }
    match data {
        N::Double { real, imag: None } => Some(real.clone()),
        N::Single { real, imag: None } => Some(widen(real)),
        N::Int8 { real, imag: None } => Some(widen(real)),
        N::UInt8 { real, imag: None } => Some(widen(real)),
        N::Int16 { real, imag: None } => Some(widen(real)),
        N::UInt16 { real, imag: None } => Some(widen(real)),
        N::Int32 { real, imag: None } => Some(widen(real)),
        N::UInt32 { real, imag: None } => Some(widen(real)),
        N::Int64 { real, imag: None } => Some(real.iter().map(|&x| x as f64).collect()),
        N::UInt64 { real, imag: None } => Some(real.iter().map(|&x| x as f64).collect()),
        _ => None,
    }
}
