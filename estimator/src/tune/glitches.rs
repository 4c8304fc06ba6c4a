//! Step 2 of [`crate::tune`]: the truth heading glitches, [`heading_glitches`].
//!
//! # Step 2: truth heading glitches
//!
//! The MRCLAM Vicon heading has isolated samples that are off by up to π (27 in robot
//! 1, most next to the ±π wrap). A sample is a glitch when the median over
//! `i = 1..=`[`GLITCH_NEIGHBOURS`] of its offset from the midpoint of the headings `i`
//! samples before and after it (wrapped) exceeds `glitch_threshold_rad` (0.2 rad). A
//! turn at a steady rate has its midpoint on the sample, so only a heading out of line
//! with both sides counts, whatever the turn rate and the sample rate; the median
//! ignores a neighbouring glitch. Glitch samples are left out of the odometry windows'
//! end points, of the measurement residuals and of the scoring of heading and NEES (x
//! and y are still scored there); the report counts them. The filter never sees the
//! truth, so nothing else changes.

use geometry::wrap_angle;

use super::robust::median;
use crate::dataset::Dataset;

/// Neighbours on each side a sample's truth heading is compared with.
pub const GLITCH_NEIGHBOURS: usize = 5;

/// Marks the truth heading glitches of `dataset` (module doc, step 2): `true` at a
/// valid truth sample whose heading is more than `threshold_rad` from the median of its
/// symmetric neighbours' midpoints.
pub fn heading_glitches(dataset: &Dataset, threshold_rad: f64) -> Vec<bool> {
    let n = dataset.n_samples();
    (0..n)
        .map(|k| {
            let Some(here) = dataset.truth(k) else {
                return false;
            };
            let mut offsets: Vec<f64> = (1..=GLITCH_NEIGHBOURS)
                .filter(|&i| i <= k && k + i < n)
                .filter_map(|i| {
                    let (before, after) = (dataset.truth(k - i)?, dataset.truth(k + i)?);
                    let midpoint =
                        before.heading + 0.5 * wrap_angle(after.heading - before.heading);
                    Some(wrap_angle(here.heading - midpoint))
                })
                .collect();
            if offsets.len() < 2 {
                return false;
            }
            median(&mut offsets).abs() > threshold_rad
        })
        .collect()
}
