//! [`Shard`]: the K-th of N deterministic slices of a sweep's run grid (`--shard K/N`).
//!
//! Run `i` of the plan (setting-major, seed-minor) belongs to shard `i mod N`: every run is in
//! exactly one shard, the slice depends only on the grid (never on timing or on the machine),
//! and dealing the runs out round-robin gives each shard the same mix of settings, so shards
//! of a grid whose settings differ in cost still take about as long. Shards count from 0, as
//! Slurm's `--array=0-(N-1)` and Kubernetes' `JOB_COMPLETION_INDEX` do.
//!
//! `--shard auto` reads K and N from the scheduler's variables, which the shell passes in as
//! a lookup function: this file reads no environment itself.

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::plan::{RunSpec, SweepPlan};

/// The K-th of N slices of a run grid (0 <= K < N).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K: which slice, from 0.
    pub index: usize,
    /// N: how many slices.
    pub count: usize,
}

/// The Slurm job-array variables `--shard auto` reads, in the order it tries them.
pub const SLURM_VARIABLES: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
];

/// The Kubernetes Indexed Job variable `--shard auto` reads (N comes from `--shards`).
pub const KUBERNETES_INDEX: &str = "JOB_COMPLETION_INDEX";

impl Shard {
    /// The whole grid as one shard (an unsharded sweep).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Parses `K/N` (0 <= K < N).
    pub fn parse(arg: &str) -> Result<Shard, SweepError> {
        let error = |message: String| SweepError::Shard {
            arg: format!("--shard {arg}"),
            message,
        };
        let (k, n) = arg.split_once('/').ok_or_else(|| {
            error("expected K/N (the K-th of N slices, K from 0 to N-1) or `auto`".to_owned())
        })?;
        let number = |text: &str, what: &str| {
            text.trim()
                .parse::<usize>()
                .map_err(|_| error(format!("{what} must be a whole number, got {text:?}")))
        };
        Shard::new(number(k, "K")?, number(n, "N")?).map_err(error)
    }

    /// K and N from the scheduler's environment, looked up with `var`: a Slurm job array
    /// (`SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT`, or with `SLURM_ARRAY_TASK_MIN`
    /// and `_MAX`), else a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, with N from
    /// `shards`, the `--shards` flag). `shards`, when given, must agree with Slurm's count.
    pub fn from_env(
        var: impl Fn(&str) -> Option<String>,
        shards: Option<usize>,
    ) -> Result<Shard, SweepError> {
        let error = |arg: &str, message: String| SweepError::Shard {
            arg: arg.to_owned(),
            message,
        };
        let number = |name: &str| -> Result<Option<usize>, SweepError> {
            match var(name) {
                None => Ok(None),
                Some(text) => text.trim().parse::<usize>().map(Some).map_err(|_| {
                    error(
                        name,
                        format!("is {text:?}, not a whole number: is this a job-array task?"),
                    )
                }),
            }
        };
        if let Some(task_id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?;
            let max = number("SLURM_ARRAY_TASK_MAX")?;
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let count = match (number("SLURM_ARRAY_TASK_COUNT")?, min, max) {
                (Some(count), _, _) => count,
                (None, Some(min), Some(max)) if max >= min => (max - min) / step + 1,
                _ => {
                    return Err(error(
                        "--shard auto",
                        "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor \
                         SLURM_ARRAY_TASK_MIN/MAX are: submit with sbatch --array=0-(N-1)"
                            .to_owned(),
                    ));
                }
            };
            let min = min.unwrap_or(0);
            let contiguous = task_id >= min
                && (task_id - min) % step == 0
                && max.is_none_or(|max| max >= min && (max - min) / step + 1 == count);
            if !contiguous {
                return Err(error(
                    "--shard auto",
                    format!(
                        "the Slurm array is not one range (task {task_id}, min {min}, max {}, \
                         count {count}, step {step}): submit with sbatch --array=0-{}",
                        max.map_or_else(|| "?".to_owned(), |m| m.to_string()),
                        count.saturating_sub(1)
                    ),
                ));
            }
            let shard = Shard::new((task_id - min) / step, count)
                .map_err(|message| error("--shard auto (Slurm)", message))?;
            if let Some(shards) = shards.filter(|&n| n != count) {
                return Err(error(
                    "--shards",
                    format!(
                        "says {shards} but the Slurm array has {count} tasks: drop --shards \
                         or submit --array=0-{}",
                        shards.saturating_sub(1)
                    ),
                ));
            }
            return Ok(shard);
        }
        if let Some(index) = number(KUBERNETES_INDEX)? {
            let count = shards.ok_or_else(|| {
                error(
                    "--shard auto",
                    "JOB_COMPLETION_INDEX is set (a Kubernetes Indexed Job) but not the shard \
                     count: add --shards N, N being the Job's completions"
                        .to_owned(),
                )
            })?;
            return Shard::new(index, count)
                .map_err(|message| error("--shard auto (JOB_COMPLETION_INDEX)", message));
        }
        Err(error(
            "--shard auto",
            "no scheduler variables: neither SLURM_ARRAY_TASK_ID (a Slurm job array task) \
             nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set. Run it inside an \
             array task, or give the slice yourself with --shard K/N"
                .to_owned(),
        ))
    }

    /// `K/N` checked: N >= 1 and K < N.
    fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 {
            return Err("N must be at least 1".to_owned());
        }
        if index >= count {
            return Err(format!(
                "K = {index} is not below N = {count}: shards count from 0, so K is 0 to {}",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether run `run` (its index in the plan) is in this shard.
    pub fn contains(&self, run: usize) -> bool {
        run % self.count == self.index
    }

    /// The runs of `plan` in this shard, in plan order.
    pub fn runs(&self, plan: &SweepPlan) -> Vec<RunSpec> {
        (self.index..plan.run_count())
            .step_by(self.count)
            .filter_map(|index| plan.run(index))
            .collect()
    }

    /// How many of `total` runs this shard has.
    pub fn len_of(&self, total: usize) -> usize {
        total.saturating_sub(self.index).div_ceil(self.count)
    }

    /// The shard's folder inside the sweep's folder: `shard-K-of-N`, K zero-padded to the
    /// width of N so that the folders list in order.
    pub fn folder_name(&self) -> String {
        let width = self.count.to_string().len();
        format!("shard-{:0width$}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_plans::seed_plan;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect();
        move |name| map.get(name).cloned()
    }

    #[test]
    fn parses_k_of_n_and_refuses_the_rest() {
        assert_eq!(
            Shard::parse("2/3").expect("shard"),
            Shard { index: 2, count: 3 }
        );
        for bad in ["3/3", "0/0", "1", "a/3", "-1/3", "1/", "/3", "1/3/4"] {
            let err = Shard::parse(bad).expect_err(bad).to_string();
            assert!(err.contains("--shard"), "{bad}: {err}");
        }
        assert!(
            Shard::parse("3/3")
                .expect_err("K = N")
                .to_string()
                .contains("0 to 2")
        );
    }

    #[test]
    fn every_run_is_in_exactly_one_shard_of_an_uneven_grid() {
        let plan = seed_plan(&["controller.gain=1,2,4"], "0..5").expect("plan");
        for count in 1..=17 {
            let mut seen = vec![0usize; plan.run_count()];
            for index in 0..count {
                let shard = Shard { index, count };
                let runs = shard.runs(&plan);
                assert_eq!(runs.len(), shard.len_of(plan.run_count()));
                for run in runs {
                    assert!(shard.contains(run.index));
                    assert_eq!(plan.run(run.index).map(|r| r.seed), Some(run.seed));
                    seen[run.index] += 1;
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "{count}: {seen:?}");
        }
        // 15 runs in 4 shards: 4, 4, 4, 3.
        let sizes: Vec<usize> = (0..4)
            .map(|index| Shard { index, count: 4 }.runs(&plan).len())
            .collect();
        assert_eq!(sizes, vec![4, 4, 4, 3]);
    }

    #[test]
    fn slurm_array_variables() {
        let shard = |pairs: &[(&str, &str)], shards| Shard::from_env(env(pairs), shards);
        let two_of_four = Shard { index: 2, count: 4 };
        let count = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard(&count, None).expect("count"), two_of_four);
        assert_eq!(shard(&count, Some(4)).expect("agrees"), two_of_four);
        assert!(
            shard(&count, Some(5))
                .expect_err("disagrees")
                .to_string()
                .contains("--shards")
        );
        // --array=1-4: task 3 is the third slice.
        let min_max = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
        ];
        assert_eq!(shard(&min_max, None).expect("min/max"), two_of_four);
        // --array=0-6:2 (tasks 0, 2, 4, 6): task 4 is slice 2.
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard(&stepped, None).expect("stepped"), two_of_four);
        // --array=1,3,7: not one range.
        let gaps = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(
            shard(&gaps, None)
                .expect_err("gaps")
                .to_string()
                .contains("one range")
        );
        let alone = [("SLURM_ARRAY_TASK_ID", "2")];
        assert!(
            shard(&alone, None)
                .expect_err("no count")
                .to_string()
                .contains("SLURM_ARRAY_TASK_COUNT")
        );
        let garbage = [
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(
            shard(&garbage, None)
                .expect_err("garbage")
                .to_string()
                .contains("SLURM_ARRAY_TASK_ID")
        );
    }

    #[test]
    fn kubernetes_index_needs_the_count_and_nothing_set_is_an_error() {
        let k8s = [("JOB_COMPLETION_INDEX", "1")];
        assert_eq!(
            Shard::from_env(env(&k8s), Some(3)).expect("k8s"),
            Shard { index: 1, count: 3 }
        );
        let err = Shard::from_env(env(&k8s), None).expect_err("no N");
        assert!(err.to_string().contains("--shards N"), "{err}");
        assert!(Shard::from_env(env(&k8s), Some(1)).is_err(), "index 1 of 1");
        let err = Shard::from_env(env(&[]), None).expect_err("nothing set");
        let message = err.to_string();
        assert!(
            message.contains("SLURM_ARRAY_TASK_ID") && message.contains("JOB_COMPLETION_INDEX"),
            "{message}"
        );
    }

    #[test]
    fn folder_names_sort() {
        assert_eq!(
            Shard {
                index: 3,
                count: 12
            }
            .folder_name(),
            "shard-03-of-12"
        );
        assert_eq!(Shard::WHOLE.folder_name(), "shard-0-of-1");
    }
}
