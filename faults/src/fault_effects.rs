//! [`FaultEffects`]: what one fault did during a run, counted by whoever applied it, for
//! the run's `summary.json`.
//!
//! Counters only; what the estimator made of the faults (measurements gated, extra error)
//! is the estimator's and the scorer's to report.

use serde::{Deserialize, Serialize};

/// Counters of one fault's effect. Every counter a fault cannot touch stays 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FaultEffects {
    /// Control ticks inside the window (sensor faults; one per `apply_*` call). Not in
    /// `summary.json`: a fault's own `ticks_in_window` counts them for every kind.
    #[serde(skip)]
    pub ticks_in_window: u64,
    /// Lidar scans not delivered (`lidar-dropout`).
    pub scans_dropped: u64,
    /// Observations removed (`lidar-dropout`, `landmark-missing`).
    pub observations_removed: u64,
    /// Observations whose range or bearing was altered (biases, noise, outliers).
    pub observations_corrupted: u64,
    /// Spurious observations added (`ghost`).
    pub spurious_added: u64,
    /// Odometry samples whose value was altered (scale, biases, noise).
    pub odometry_samples_altered: u64,
    /// Samples replaced by the value from before the window (`stuck`; lidar: scans).
    pub samples_frozen: u64,
    /// Samples delivered from an earlier tick (`latency`).
    pub samples_delayed: u64,
    /// Messages seen inside the window (bus faults).
    pub messages_in_window: u64,
    /// Messages dropped (`drop`).
    pub messages_dropped: u64,
    /// Messages delivered late (`delay`).
    pub messages_delayed: u64,
}

impl FaultEffects {
    /// Adds `other`'s counts, e.g. to merge what several processes counted for one fault.
    pub fn add(&mut self, other: &FaultEffects) {
        self.ticks_in_window += other.ticks_in_window;
        self.scans_dropped += other.scans_dropped;
        self.observations_removed += other.observations_removed;
        self.observations_corrupted += other.observations_corrupted;
        self.spurious_added += other.spurious_added;
        self.odometry_samples_altered += other.odometry_samples_altered;
        self.samples_frozen += other.samples_frozen;
        self.samples_delayed += other.samples_delayed;
        self.messages_in_window += other.messages_in_window;
        self.messages_dropped += other.messages_dropped;
        self.messages_delayed += other.messages_delayed;
    }
}
