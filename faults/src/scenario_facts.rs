//! [`ScenarioFacts`]: what validating a fault needs to know of the scenario and the run,
//! gathered by the caller (the scenario) so that this crate does not read scenarios.

use crate::nominal_noise::NominalNoise;

/// What validation needs to know about the scenario and the run.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioFacts {
    /// Ids of the scenario's landmarks, as the lidar reports them (1-based positions in
    /// `[[sim.landmarks]]`).
    pub landmark_ids: Vec<usize>,
    /// The mission's time limit \[s\]; every window must lie in `[0, time_limit_s)`.
    pub time_limit_s: f64,
    /// True when each node runs in its own process (`kill` and `hang` need that).
    pub multi_process: bool,
    /// The sensors' nominal noise (`noise-scale` of a noiseless sensor cannot apply).
    pub nominal: NominalNoise,
}
