//! [`ControllerConfig`], the `[controller]` section of a scenario file, and the
//! [`Law`] it selects. It owns the defaults (tuned for the seed mission: v = 5 m/s,
//! turn radius ρ = 5 m, u_max = 5 m/s², κ = 2) and their validation; it deliberately
//! does not know the path or the vehicle speed, so it cannot check that the lead
//! angle suits the path's arcs (see [`ControllerConfig::lead_angle_deg`]).

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// The guidance law the [`crate::PathFollower`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// Carrot chasing (Sujit, Saripalli & Sousa 2014, Algorithms 1 and 2). `"carrot"`.
    #[default]
    Carrot,
    /// The nonlinear guidance law of Park, Deyst & How (2004). `"nlgl"`.
    Nlgl,
}

/// Tuning of the path follower: the `[controller]` section of a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Which guidance law to use (`"carrot"` or `"nlgl"`).
    pub law: Law,
    /// Carrot chasing on lines: carrot distance δ [m] ahead of the robot's
    /// projection on the line. Default 5 m (one turn radius: the heading loop then
    /// settles in about δ / v = 1 s without overshoot). Must be > 0.
    pub carrot_distance: f64,
    /// Carrot chasing on arcs: lead angle λ [deg] of the carrot ahead of the
    /// robot's polar angle about the arc's centre. Must be in (0, 180).
    ///
    /// On the arc, the carrot is a chord of angle λ ahead, so the commanded turn
    /// rate is κ λ / 2, while the arc needs v / ρ. The carrot law therefore only
    /// tracks an orbit without steady-state offset when λ = 2 v / (κ ρ); a smaller
    /// λ settles outside the arc, a larger one inside (or, if u_max forbids that,
    /// with no margin left). The default, 1 rad = 57.2958°, is that value for the
    /// seed (v = 5 m/s, κ = 2, ρ = 5 m). Re-derive it when you change v, κ or ρ.
    pub lead_angle_deg: f64,
    /// Carrot chasing: gain κ [1/s] of `u = κ · wrap(ψ_d − ψ) · v`. Default 2 (the seed's). Must be > 0.
    pub gain: f64,
    /// Lateral acceleration limit u_max [m/s²] for both laws. Default 5 (the seed's). Must be > 0.
    pub max_lateral_accel: f64,
    /// NLGL look-ahead distance L1 [m]. Must be > 0; keep it below the diameter 2ρ
    /// of the path's arcs, or the L1 circle cannot meet them.
    ///
    /// L1 trades two things (seed numbers, v = 5 m/s, u_max = 5 m/s², dt = 0.01 s):
    /// - NLGL starts each turn about L1/2 early (its target is already on the next
    ///   segment), which shows as a heading error where the curvature flips at a
    ///   waypoint (the seed's waypoint 4, left arc into right arc): −5° at
    ///   L1 = 1 m, −7.9° at 1.5 m, −10.4° at 2 m, −19° at 5 m.
    /// - Far from the path (|e| > L1) the target is only L1 ahead of the closest
    ///   point, so the approach is steep and overshoots: from a 3 m offset, 1.2 m at
    ///   L1 = 1 m, 0.7 m at 1.5 m, 0.25 m at 2 m, 0.12 m at 2.5 m.
    ///
    /// A shorter L1 is also stiffer (line natural frequency √2·v/L1) and more
    /// sensitive to estimate noise. The default, 1.5 m, keeps the seed mission
    /// within 8° at every waypoint.
    pub lookahead_m: f64,
    /// Both laws: point with the course χ (the direction of the velocity, read from the
    /// track of the estimates) while the sideslip it implies, |χ − ψ|, is at most this
    /// [deg], and with the body heading ψ beyond it, when the robot slides (and below
    /// 0.5 m/s, or before the estimate has moved 1 m). Must be in [0, 180].
    ///
    /// In a slide the yaw-rate command no longer turns the velocity, and a law pointing
    /// with the course keeps yawing and spins the robot out; the heading law does not.
    /// The default, 5°, is above the seed's sideslip while the tyres grip (under 2° in
    /// 99 % of its control ticks) and well below the tyres' peak slip angle (14.7°).
    /// 0 points with the heading always (the laws as Sujit et al. write them for still
    /// air); 180 with the course whenever it is known (see the `course` module docs for
    /// what that does on `scenarios/slip-wp1.toml`).
    pub max_course_sideslip_deg: f64,
    /// Ask the planner for a new path from the current estimate when the cross-track error
    /// exceeds this [m] (after a slide, a spin or a kidnapping); 0 turns re-planning off.
    /// Default 10 m: far beyond normal tracking errors (the seed mission stays under 1 m).
    pub replan_distance_m: f64,
    /// An estimate older than this [s] (sim time) is stale: the controller brakes to a stop
    /// until a fresh one arrives (dropped or delayed estimates, a stalled estimator).
    /// Default 0.5 s: 25 control ticks at 50 Hz.
    pub stale_estimate_s: f64,
}

/// Longest `stale_estimate_s` [s]: the planner keeps the estimates of this long (at up
/// to 100 Hz control) to re-plan from.
pub const MAX_STALE_ESTIMATE_S: f64 = 10.0;

/// The seed's 1 rad lead angle in degrees: λ = 2 v / (κ ρ) with v = 5, κ = 2, ρ = 5.
const SEED_LEAD_ANGLE_DEG: f64 = 57.295_779_513_082_32;

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            law: Law::Carrot,
            carrot_distance: 5.0,
            lead_angle_deg: SEED_LEAD_ANGLE_DEG,
            gain: 2.0,
            max_lateral_accel: 5.0,
            lookahead_m: 1.5,
            max_course_sideslip_deg: 5.0,
            replan_distance_m: 10.0,
            stale_estimate_s: 0.5,
        }
    }
}

impl ControllerConfig {
    /// Checks every value; the error names the key (`controller.gain`, ...) and the allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("controller.carrot_distance", self.carrot_distance)?;
        let lead = self.lead_angle_deg;
        if !(lead.is_finite() && lead > 0.0 && lead < 180.0) {
            return Err(ConfigError::OutOfRange {
                key: "controller.lead_angle_deg",
                allowed: "in (0, 180) degrees",
                value: lead,
            });
        }
        positive("controller.gain", self.gain)?;
        positive("controller.max_lateral_accel", self.max_lateral_accel)?;
        positive("controller.lookahead_m", self.lookahead_m)?;
        let sideslip = self.max_course_sideslip_deg;
        if !(0.0..=180.0).contains(&sideslip) {
            return Err(ConfigError::OutOfRange {
                key: "controller.max_course_sideslip_deg",
                allowed: "in [0, 180] degrees",
                value: sideslip,
            });
        }
        if !(self.replan_distance_m.is_finite() && self.replan_distance_m >= 0.0) {
            return Err(ConfigError::OutOfRange {
                key: "controller.replan_distance_m",
                allowed: ">= 0 and finite (0 = never re-plan)",
                value: self.replan_distance_m,
            });
        }
        if !(self.stale_estimate_s > 0.0 && self.stale_estimate_s <= MAX_STALE_ESTIMATE_S) {
            return Err(ConfigError::OutOfRange {
                key: "controller.stale_estimate_s",
                allowed: "in (0, 10] seconds",
                value: self.stale_estimate_s,
            });
        }
        Ok(())
    }
}

/// `Ok` when `value` is finite and > 0, otherwise an error naming `key`.
fn positive(key: &'static str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            key,
            allowed: "> 0 and finite",
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_the_seed() {
        let config = ControllerConfig::default();
        assert_eq!(config.validate(), Ok(()));
        assert_eq!(config.gain, 2.0);
        assert_eq!(config.max_lateral_accel, 5.0);
        // λ = 2 v / (κ ρ) = 2 · 5 / (2 · 5) = 1 rad.
        assert!((config.lead_angle_deg.to_radians() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn toml_section_uses_the_documented_keys() {
        let config: ControllerConfig =
            toml::from_str("law = \"nlgl\"\ncarrot_distance = 3.5\ngain = 1.5\n").unwrap();
        assert_eq!(config.law, Law::Nlgl);
        assert_eq!(config.carrot_distance, 3.5);
        assert_eq!(config.gain, 1.5);
        assert_eq!(config.lookahead_m, ControllerConfig::default().lookahead_m);
        let carrot: ControllerConfig = toml::from_str("law = \"carrot\"").unwrap();
        assert_eq!(carrot.law, Law::Carrot);
    }

    #[test]
    fn unknown_key_is_refused_by_name() {
        let err = toml::from_str::<ControllerConfig>("gainn = 2.0").unwrap_err();
        assert!(err.to_string().contains("gainn"), "{err}");
        let err = toml::from_str::<ControllerConfig>("law = \"pure_pursuit\"").unwrap_err();
        assert!(err.to_string().contains("pure_pursuit"), "{err}");
    }

    #[test]
    fn validate_names_the_key_and_the_value() {
        let bad_gain = ControllerConfig {
            gain: -1.0,
            ..ControllerConfig::default()
        };
        assert_eq!(
            bad_gain.validate().unwrap_err().to_string(),
            "controller.gain must be > 0 and finite (got -1)"
        );
        type Spoil = fn(&mut ControllerConfig);
        let cases: [(Spoil, &str); 4] = [
            (|c| c.lead_angle_deg = 180.0, "controller.lead_angle_deg"),
            (|c| c.lookahead_m = f64::NAN, "controller.lookahead_m"),
            (|c| c.carrot_distance = 0.0, "controller.carrot_distance"),
            (
                |c| c.max_lateral_accel = f64::INFINITY,
                "controller.max_lateral_accel",
            ),
        ];
        for (spoil, key) in cases {
            let mut bad = ControllerConfig::default();
            spoil(&mut bad);
            let message = bad.validate().unwrap_err().to_string();
            assert!(message.contains(key), "{message}");
        }
    }
}
