//! A recorded localisation run in the seed's `.mat` layout: [`Dataset`] and its
//! accessors, the noise variances a file may carry ([`DatasetNoise`]) and
//! [`DatasetError`].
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
//! | `scan` | K×4: `sample, landmark, range, bearing` | every observation of each sample it names, in the order the recorded filter fused them (a `bikeloop run` log where a scan does not fit one column per landmark: a `ghost` observation of a landmark seen twice, or out of order); those samples' `r`, `b` rows are then not used | optional |
//! | `odometry_held` | N-vector of 0/1 | 1 where the recorded filter lost this row's odometry and held the previous row's (a `bikeloop run` log under an odometry `drop` fault; `v`, `om` then hold the held values) | optional |
//! | `d` | 1×1 | lidar offset ahead of the centre \[m\] | optional |
//! | `v_var`, `om_var` | 1×1 | odometry noise variances | optional |
//! | `r_var`, `b_var` | 1×1 or L-vector | measurement noise variances | optional |
//! | `x_init`, `y_init`, `th_init` | 1×1 each | where the recorded filter started \[m, m, rad\] (a `bikeloop run` log: its drawn initial estimate) | optional, all or none |
//!
//! Sample and landmark numbers in messages are 1-based (the MATLAB row and column),
//! so they can be looked up in the file directly. Other variables are ignored.
//!
//! This file holds the type and its accessors; the private submodules `load` (reading
//! the files), `variables` (checking the variables and assembling the dataset from
//! them, for files and in-memory variables alike) and `error` ([`DatasetError`]) the
//! rest.

use geometry::{Point, Pose};

use crate::mat5::MatVariable;

mod error;
mod load;
mod variables;

pub use error::DatasetError;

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
    /// Rows whose odometry the recorded filter lost and held (`odometry_held`).
    odometry_held: Option<Vec<bool>>,
    /// The samples whose scan `scan` lists, with their observations in order.
    scans: Scans,
    lidar_offset_m: Option<f64>,
    initial_estimate: Option<Pose>,
    noise: DatasetNoise,
    origin: Vec<String>,
}

/// Observations `(landmark j, range, bearing)` in scan order, by sample (both 0-based).
pub(crate) type Scans = std::collections::BTreeMap<usize, Vec<(usize, f64, f64)>>;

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

impl Dataset {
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
        if let Some(held) = &self.odometry_held {
            variables.push(MatVariable::column(
                "odometry_held",
                held.iter().map(|&h| if h { 1.0 } else { 0.0 }).collect(),
            ));
        }
        if !self.scans.is_empty() {
            let rows: Vec<Vec<f64>> = self
                .scans
                .iter()
                .flat_map(|(k, observations)| {
                    observations
                        .iter()
                        .map(move |&(j, r, b)| vec![(k + 1) as f64, (j + 1) as f64, r, b])
                })
                .collect();
            if let Ok(scan) = MatVariable::from_rows("scan", 4, &rows) {
                variables.push(scan);
            }
        }
        if let Some(d) = self.lidar_offset_m {
            variables.push(MatVariable::scalar("d", d));
        }
        if let Some(pose) = self.initial_estimate {
            variables.push(MatVariable::scalar("x_init", pose.x));
            variables.push(MatVariable::scalar("y_init", pose.y));
            variables.push(MatVariable::scalar("th_init", pose.heading));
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
            odometry_held: self
                .odometry_held
                .as_ref()
                .map(|held| held[range.clone()].to_vec()),
            scans: self
                .scans
                .range(range.clone())
                .map(|(k, observations)| (k - range.start, observations.clone()))
                .collect(),
            lidar_offset_m: self.lidar_offset_m,
            // The start belongs to the first sample only.
            initial_estimate: if range.start == 0 {
                self.initial_estimate
            } else {
                None
            },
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

    /// The scan of sample `k` in the order the recorded filter fused it, into `out`
    /// (cleared first): the `scan` variable's observations of that sample when it lists
    /// them, else [`Dataset::observations`] (landmark order).
    pub fn scan_into(&self, k: usize, out: &mut Vec<(usize, f64, f64)>) {
        out.clear();
        match self.scans.get(&k) {
            Some(observations) => out.extend_from_slice(observations),
            None => out.extend(self.observations(k)),
        }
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

    /// Rows whose odometry the recorded filter lost and held (`odometry_held`), if the file
    /// says: `held[k]` is true when the odometry of the period from `t[k]` to `t[k + 1]`
    /// never reached it.
    pub fn odometry_held(&self) -> Option<&[bool]> {
        self.odometry_held.as_deref()
    }

    /// Lidar offset `d` from the file \[m\], if given.
    pub fn lidar_offset_m(&self) -> Option<f64> {
        self.lidar_offset_m
    }

    /// Where the recorded filter started (`x_init`, `y_init`, `th_init`), if the file says.
    pub fn initial_estimate(&self) -> Option<Pose> {
        self.initial_estimate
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
}

/// Ground truth with its validity mask.
#[derive(Debug, Clone, PartialEq)]
struct Truth {
    poses: Vec<Pose>,
    valid: Vec<bool>,
}
