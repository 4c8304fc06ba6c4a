//! A [`Dataset`] from named variables: the merged set of a load's files or of
//! in-memory [`MatVariable`]s, checked (names, shapes, values; messages name the
//! variable and the file) and assembled by [`Dataset::from_variables`], which every
//! way of loading a dataset ends in.

use std::collections::BTreeMap;
use std::path::Path;

use geometry::{Point, Pose};

use super::{Dataset, DatasetError, DatasetNoise, Scans, Truth};
use crate::mat5::MatVariable;

/// Variables a replay cannot do without.
const REQUIRED: [&str; 6] = ["t", "v", "om", "r", "b", "l"];

impl Dataset {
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

    /// Validation and assembly, in dependency order: time, inputs, observations, map,
    /// truth, optional scalars.
    pub(crate) fn from_variables_set(set: Variables) -> Result<Dataset, DatasetError> {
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
        let odometry_held = set.odometry_held(n)?;
        let scans = set.scans(n, l)?;
        let lidar_offset_m = set.optional_scalar("d", false)?;
        let initial_estimate = set.initial_estimate()?;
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
            odometry_held,
            scans,
            lidar_offset_m,
            initial_estimate,
            noise,
            origin: set.origins,
        })
    }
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

    /// An N-vector of 0/1 as flags (`name` in messages).
    fn flags(&self, name: &str, n: usize) -> Result<Vec<bool>, DatasetError> {
        let values = self.vector(name, Some((n, "`t`")))?;
        if let Some(k) = values.iter().position(|&x| x != 0.0 && x != 1.0) {
            return Err(DatasetError::Invalid {
                variable: name.into(),
                file: self.file.clone(),
                message: format!("must be 0 or 1 (got {} at sample {})", values[k], k + 1),
            });
        }
        Ok(values.iter().map(|&x| x == 1.0).collect())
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
pub(crate) struct Variables {
    by_name: BTreeMap<String, Variable>,
    origins: Vec<String>,
}

impl Variables {
    fn insert(&mut self, name: String, variable: Variable) {
        self.by_name.insert(name, variable);
    }

    /// In-memory variables (or a CSV file's), named `origin` in messages.
    pub(crate) fn insert_variables(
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

    pub(crate) fn insert_file(
        &mut self,
        path: &Path,
        mat: &matfile::MatFile,
    ) -> Result<(), DatasetError> {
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
            Some(var) => var.flags("true_valid", n)?,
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

    /// The optional `odometry_held`: an N-vector of 0/1, 1 where the recorded filter did not
    /// get that row's odometry and held the previous one.
    fn odometry_held(&self, n: usize) -> Result<Option<Vec<bool>>, DatasetError> {
        self.get("odometry_held")
            .map(|var| var.flags("odometry_held", n))
            .transpose()
    }

    /// The optional `scan`: K×4 rows `[sample, landmark, range_m, bearing_rad]` (sample and
    /// landmark 1-based), every observation of each sample it names, in the order the
    /// recorded filter fused them.
    fn scans(&self, n: usize, l: usize) -> Result<Scans, DatasetError> {
        let Some(var) = self.get("scan") else {
            return Ok(Scans::new());
        };
        if var.cols != 4 && !var.data.is_empty() {
            return Err(var.shape_error(
                "scan",
                format!(
                    "is {}x{} but must be Kx4 (sample, landmark, range, bearing per row)",
                    var.rows, var.cols
                ),
            ));
        }
        let bad = |row: usize, message: String| DatasetError::Invalid {
            variable: "scan".into(),
            file: var.file.clone(),
            message: format!("row {}: {message}", row + 1),
        };
        let mut scans = Scans::new();
        for row in 0..var.rows {
            let cell = |c: usize| var.data[c * var.rows + row];
            let (sample, landmark, range_m, bearing_rad) = (cell(0), cell(1), cell(2), cell(3));
            let index = |value: f64, count: usize| {
                (value.fract() == 0.0 && value >= 1.0 && value <= count as f64)
                    .then(|| value as usize - 1)
            };
            let k = index(sample, n)
                .ok_or_else(|| bad(row, format!("the sample {sample} is not one of 1..{n}")))?;
            let j = index(landmark, l)
                .ok_or_else(|| bad(row, format!("the landmark {landmark} is not one of 1..{l}")))?;
            if !(range_m.is_finite() && range_m > 0.0 && bearing_rad.is_finite()) {
                return Err(bad(
                    row,
                    format!(
                        "range {range_m} and bearing {bearing_rad} must be finite, the range > 0"
                    ),
                ));
            }
            scans.entry(k).or_default().push((j, range_m, bearing_rad));
        }
        Ok(scans)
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

    /// The optional start pose `x_init`, `y_init`, `th_init`: all three or none.
    fn initial_estimate(&self) -> Result<Option<Pose>, DatasetError> {
        const NAMES: [&str; 3] = ["x_init", "y_init", "th_init"];
        let values = [
            self.optional_scalar(NAMES[0], false)?,
            self.optional_scalar(NAMES[1], false)?,
            self.optional_scalar(NAMES[2], false)?,
        ];
        match values {
            [Some(x), Some(y), Some(heading)] => Ok(Some(Pose::new(x, y, heading))),
            [None, None, None] => Ok(None),
            _ => {
                let missing: Vec<String> = NAMES
                    .iter()
                    .zip(values)
                    .filter(|(_, value)| value.is_none())
                    .map(|(name, _)| format!("`{name}`"))
                    .collect();
                let Some((name, var)) = NAMES
                    .iter()
                    .find_map(|name| self.get(name).map(|var| (*name, var)))
                else {
                    return Ok(None);
                };
                Err(var.shape_error(
                    name,
                    format!(
                        "is given without {}: the start pose needs x_init, y_init and th_init \
                         together (or none of them)",
                        missing.join(", ")
                    ),
                ))
            }
        }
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
