//! Divergence detection from the filter's own innovations: [`DivergenceMonitor`],
//! its configuration [`DivergenceConfig`] and its verdict [`DivergenceStatus`].
//!
//! It deliberately does not read a clock (the caller passes sim time with every
//! outcome), does not touch the filter and does not relocalise: it only says when the
//! estimate can no longer be trusted, so that the caller re-initialises it
//! ([`crate::relocalise::relocalise`], [`crate::ekf::Ekf::reinitialise`]).
//!
//! # Rule
//!
//! For a consistent filter the NIS of each observation is χ²(2)-distributed, so an
//! observation is *out of bounds* (NIS above the gate threshold, gated or not) with
//! probability `1 - p` (1 % for the default 99 % gate), independently from one
//! observation to the next (Bar-Shalom, Li & Kirubarajan, *Estimation with
//! Applications to Tracking and Navigation*, Wiley 2001, sec. 5.4: the NIS is the
//! filter-consistency test available online, without ground truth). After a
//! kidnapping or a spin-out the estimate lies beyond the gate and almost every
//! observation is out of bounds. The monitor declares divergence at time `t` when
//! the observations with sim time in `(t - window_s, t]`
//!
//! - number at least `min_observations`, and
//! - at least `min_out_of_bounds_fraction` of them are out of bounds.
//!
//! With the defaults (1 s, 10 observations, 0.8) a consistent filter at the 1 % rate
//! would need ≥ 8 of 10 (or more) independent 1 % events: probability below 1e-13
//! per window. After a kidnapping with dense observations (several per scan at
//! 10 Hz) the window fills with out-of-bounds observations and the rule fires about
//! `min_out_of_bounds_fraction × window_s` (≈ 0.8 s) after the jump. Observations
//! the filter found invalid carry no NIS and are ignored. Once declared, divergence
//! stays declared (so the caller can retry relocalisation on every following scan)
//! until [`DivergenceMonitor::reset`].

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::config_error::ConfigError;
use crate::ekf::CorrectionOutcome;

/// The `[estimator.divergence]` section: when the NIS says the filter has diverged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceConfig {
    /// Whether divergence is detected at all (off: [`DivergenceMonitor::observe`] never fires).
    pub enabled: bool,
    /// Length of the sliding window of observations \[s\] (sim time).
    pub window_s: f64,
    /// Fewest observations the window must hold before it can declare divergence.
    pub min_observations: usize,
    /// Fraction of the window's observations that must be out of bounds, in (0, 1].
    pub min_out_of_bounds_fraction: f64,
    /// Fewest distinct landmarks one scan must show for the estimator to re-initialise
    /// from it (at least 2: two fix a pose, with a 1-dof residual check; more check it
    /// better). Default 2: the seed route often shows only two posts at a time.
    pub relocalise_min_landmarks: usize,
}

impl Default for DivergenceConfig {
    /// On; 1 s window, at least 10 observations, at least 80 % out of bounds.
    fn default() -> Self {
        Self {
            enabled: true,
            window_s: 1.0,
            min_observations: 10,
            min_out_of_bounds_fraction: 0.8,
            relocalise_min_landmarks: 2,
        }
    }
}

impl DivergenceConfig {
    /// Checks every value; the error names the key and what is allowed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            return Err(invalid(
                "estimator.divergence.window_s",
                "a finite duration > 0 in seconds",
                self.window_s.to_string(),
            ));
        }
        if self.min_observations == 0 {
            return Err(invalid(
                "estimator.divergence.min_observations",
                "at least 1",
                self.min_observations.to_string(),
            ));
        }
        if self.relocalise_min_landmarks < 2 {
            return Err(invalid(
                "estimator.divergence.relocalise_min_landmarks",
                "at least 2 (two landmarks fix a pose; 3 also check it)",
                self.relocalise_min_landmarks.to_string(),
            ));
        }
        let f = self.min_out_of_bounds_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return Err(invalid(
                "estimator.divergence.min_out_of_bounds_fraction",
                "a fraction in (0, 1] such as 0.8",
                f.to_string(),
            ));
        }
        Ok(())
    }
}

/// What the monitor concluded after an observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DivergenceStatus {
    /// No divergence declared.
    Consistent,
    /// Divergence has been declared (and stays so until [`DivergenceMonitor::reset`]).
    Diverged {
        /// Sim time of the observation at which it was declared \[s\].
        declared_at_s: f64,
    },
}

/// Sliding-window NIS monitor; see the module doc for the rule.
#[derive(Debug, Clone, PartialEq)]
pub struct DivergenceMonitor {
    config: DivergenceConfig,
    nis_threshold: f64,
    /// `(sim time, out of bounds)` of the observations in the window, oldest first.
    window: VecDeque<(f64, bool)>,
    out_of_bounds: usize,
    declared_at_s: Option<f64>,
    declarations: u64,
}

impl DivergenceMonitor {
    /// A monitor with `config` calling an observation out of bounds when its NIS
    /// exceeds `nis_threshold` (normally [`crate::ekf::Gate::threshold`] of the filter's
    /// gate; with the gate off, the 99 % value 9.21).
    pub fn new(config: DivergenceConfig, nis_threshold: f64) -> Self {
        Self {
            config,
            nis_threshold,
            window: VecDeque::new(),
            out_of_bounds: 0,
            declared_at_s: None,
            declarations: 0,
        }
    }

    /// Feeds the outcome of one [`crate::ekf::Ekf::correct`] at sim time `t_s`.
    ///
    /// Invalid outcomes and non-finite times are ignored. A time earlier than the
    /// newest one in the window (a rewound clock) clears the window first.
    pub fn observe(&mut self, t_s: f64, outcome: &CorrectionOutcome) -> DivergenceStatus {
        let nis = match *outcome {
            CorrectionOutcome::Accepted { nis, .. } | CorrectionOutcome::Gated { nis } => nis,
            CorrectionOutcome::Invalid => return self.status(),
        };
        if !self.config.enabled || !t_s.is_finite() {
            return self.status();
        }
        if self.window.back().is_some_and(|&(newest, _)| t_s < newest) {
            self.clear_window();
        }
        let out = matches!(outcome, CorrectionOutcome::Gated { .. })
            || nis.is_nan()
            || nis > self.nis_threshold;
        self.window.push_back((t_s, out));
        self.out_of_bounds += usize::from(out);
        self.drop_older_than(t_s - self.config.window_s);
        if self.declared_at_s.is_none() && self.window_says_diverged() {
            self.declared_at_s = Some(t_s);
            self.declarations += 1;
        }
        self.status()
    }

    /// The current verdict.
    pub fn status(&self) -> DivergenceStatus {
        match self.declared_at_s {
            Some(declared_at_s) => DivergenceStatus::Diverged { declared_at_s },
            None => DivergenceStatus::Consistent,
        }
    }

    /// Whether divergence is declared.
    pub fn is_diverged(&self) -> bool {
        self.declared_at_s.is_some()
    }

    /// Forgets the window and the declaration (call after re-initialising the filter).
    pub fn reset(&mut self) {
        self.clear_window();
        self.declared_at_s = None;
    }

    /// How many times divergence has been declared since construction.
    pub fn declarations(&self) -> u64 {
        self.declarations
    }

    /// `(observations, out of bounds)` currently in the window.
    pub fn window_counts(&self) -> (usize, usize) {
        (self.window.len(), self.out_of_bounds)
    }

    /// The configuration the monitor was built with.
    pub fn config(&self) -> &DivergenceConfig {
        &self.config
    }

    /// Keeps only observations with time `> oldest_kept_after_s`.
    fn drop_older_than(&mut self, oldest_kept_after_s: f64) {
        while let Some(&(t, out)) = self.window.front() {
            if t > oldest_kept_after_s {
                break;
            }
            self.window.pop_front();
            self.out_of_bounds -= usize::from(out);
        }
    }

    fn window_says_diverged(&self) -> bool {
        let n = self.window.len();
        n >= self.config.min_observations
            && self.out_of_bounds as f64 >= self.config.min_out_of_bounds_fraction * n as f64
    }

    fn clear_window(&mut self) {
        self.window.clear();
        self.out_of_bounds = 0;
    }
}

fn invalid(key: &str, requirement: &'static str, got: String) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_owned(),
        requirement,
        got,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const THRESHOLD: f64 = 9.21;

    fn gated() -> CorrectionOutcome {
        CorrectionOutcome::Gated { nis: 50.0 }
    }

    fn accepted() -> CorrectionOutcome {
        CorrectionOutcome::Accepted {
            nis: 1.0,
            inflated: false,
        }
    }

    #[test]
    fn fires_when_the_window_is_mostly_out_of_bounds() {
        let mut monitor = DivergenceMonitor::new(DivergenceConfig::default(), THRESHOLD);
        // 9 gated observations: too few.
        for k in 0..9 {
            let status = monitor.observe(0.1 * k as f64, &gated());
            assert_eq!(status, DivergenceStatus::Consistent);
        }
        // The 10th fires.
        assert_eq!(
            monitor.observe(0.9, &gated()),
            DivergenceStatus::Diverged { declared_at_s: 0.9 }
        );
        // Latched, even through good observations, until reset.
        assert!(matches!(
            monitor.observe(1.0, &accepted()),
            DivergenceStatus::Diverged { .. }
        ));
        monitor.reset();
        assert_eq!(monitor.status(), DivergenceStatus::Consistent);
        assert_eq!(monitor.window_counts(), (0, 0));
        assert_eq!(monitor.declarations(), 1);
    }

    #[test]
    fn fraction_and_window_length_are_respected() {
        let mut monitor = DivergenceMonitor::new(DivergenceConfig::default(), THRESHOLD);
        // 3 of every 5 out of bounds, interleaved (no 10+ run of observations
        // reaches 80 %): never fires.
        for k in 0..200 {
            let outcome = if k % 5 % 2 == 0 { gated() } else { accepted() };
            monitor.observe(0.05 * k as f64, &outcome);
        }
        assert!(!monitor.is_diverged());
        // Accepted with NIS above the threshold (gate off) counts as out of bounds;
        // invalid outcomes are ignored. Sparse: one per 0.5 s, window of 1 s holds 2.
        let mut sparse = DivergenceMonitor::new(DivergenceConfig::default(), THRESHOLD);
        for k in 0..50 {
            sparse.observe(
                0.5 * k as f64,
                &CorrectionOutcome::Accepted {
                    nis: 30.0,
                    inflated: false,
                },
            );
            sparse.observe(0.5 * k as f64, &CorrectionOutcome::Invalid);
        }
        assert_eq!(sparse.window_counts(), (2, 2));
        assert!(!sparse.is_diverged());
        // Disabled never fires.
        let off = DivergenceConfig {
            enabled: false,
            ..DivergenceConfig::default()
        };
        let mut monitor = DivergenceMonitor::new(off, THRESHOLD);
        for k in 0..100 {
            monitor.observe(0.01 * k as f64, &gated());
        }
        assert!(!monitor.is_diverged());
    }

    #[test]
    fn validation_names_the_key() {
        assert!(DivergenceConfig::default().validate().is_ok());
        let err = DivergenceConfig {
            min_out_of_bounds_fraction: 1.5,
            ..DivergenceConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "estimator.divergence.min_out_of_bounds_fraction must be a fraction in (0, 1] such as 0.8 (got 1.5)"
        );
        let err = DivergenceConfig {
            window_s: 0.0,
            ..DivergenceConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains("window_s"), "{err}");
    }
}
