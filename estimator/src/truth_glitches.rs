//! Glitches of a dataset's true heading: [`heading_glitches`], which the replay's scores
//! and the noise identification of [`crate::tune`](mod@crate::tune) leave out of everything that uses the
//! true heading.
//!
//! # Rule
//!
//! The MRCLAM Vicon heading has isolated samples that are off by up to π (27 in robot
//! 1, most next to the ±π wrap). A sample is a glitch when the median over
//! `i = 1..=`[`GLITCH_NEIGHBOURS`] of its offset from the midpoint of the headings `i`
//! samples before and after it (wrapped) exceeds `threshold_rad`
//! ([`GLITCH_THRESHOLD_RAD`], 0.2 rad by default) and also exceeds the median of how far
//! those headings are apart. A turn at a steady rate has its midpoint on the sample, so
//! only a heading out of line with both sides counts, whatever the turn rate and the
//! sample rate; the median ignores a neighbouring glitch; and a step of the heading that
//! stays (a kidnapped robot turned on the spot) is out of line with one side only (its
//! offset is half the step, its sides a whole step apart), so it is no glitch.
//! Glitch samples are left out of the scores of heading and NEES (x and y are still
//! scored there) and of the noise identification; the reports count them. The filter
//! never sees the truth, so nothing else changes.

use geometry::wrap_angle;

use crate::dataset::Dataset;
use crate::tune::robust::median;

/// Neighbours on each side a sample's truth heading is compared with.
pub const GLITCH_NEIGHBOURS: usize = 5;

/// The default threshold of [`heading_glitches`] \[rad\] (module doc).
pub const GLITCH_THRESHOLD_RAD: f64 = 0.2;

/// Marks the truth heading glitches of `dataset` (module doc): `true` at a valid truth
/// sample out of line with its symmetric neighbours by more than `threshold_rad`.
pub fn heading_glitches(dataset: &Dataset, threshold_rad: f64) -> Vec<bool> {
    let n = dataset.n_samples();
    (0..n)
        .map(|k| {
            let Some(here) = dataset.truth(k) else {
                return false;
            };
            let (mut offsets, mut spans): (Vec<f64>, Vec<f64>) = (1..=GLITCH_NEIGHBOURS)
                .filter(|&i| i <= k && k + i < n)
                .filter_map(|i| {
                    let (before, after) = (dataset.truth(k - i)?, dataset.truth(k + i)?);
                    let span = wrap_angle(after.heading - before.heading);
                    let midpoint = before.heading + 0.5 * span;
                    Some((wrap_angle(here.heading - midpoint), span.abs()))
                })
                .unzip();
            if offsets.len() < 2 {
                return false;
            }
            let offset = median(&mut offsets).abs();
            offset > threshold_rad && offset > median(&mut spans)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mat5::MatVariable;

    fn with_headings(headings: &[f64]) -> Dataset {
        let n = headings.len();
        let variables = vec![
            MatVariable::column("t", (0..n).map(|k| k as f64 * 0.02).collect()),
            MatVariable::column("v", vec![0.0; n]),
            MatVariable::column("om", vec![0.0; n]),
            MatVariable::column("r", vec![0.0; n]),
            MatVariable::column("b", vec![0.0; n]),
            MatVariable::from_rows("l", 2, &[vec![1.0, 1.0]]).expect("l"),
            MatVariable::column("x_true", vec![0.0; n]),
            MatVariable::column("y_true", vec![0.0; n]),
            MatVariable::column("th_true", headings.to_vec()),
        ];
        Dataset::from_variables(&variables, "test").expect("dataset")
    }

    /// An isolated sample off by 3 rad is a glitch, on a fast turn too; a step of the
    /// heading that stays is not (a kidnapped robot turned on the spot).
    #[test]
    fn isolated_samples_are_glitches_and_steps_are_not() {
        let mut turning: Vec<f64> = (0..40).map(|k| 0.02 * k as f64).collect();
        turning[20] += 3.0;
        let marked = heading_glitches(&with_headings(&turning), GLITCH_THRESHOLD_RAD);
        assert_eq!(marked.iter().filter(|&&g| g).count(), 1);
        assert!(marked[20]);
        let step: Vec<f64> = (0..40).map(|k| if k < 20 { 0.0 } else { 1.5 }).collect();
        let marked = heading_glitches(&with_headings(&step), GLITCH_THRESHOLD_RAD);
        assert!(marked.iter().all(|&g| !g), "{marked:?}");
    }
}
