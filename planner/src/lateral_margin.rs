//! [`LateralMargin`]: how much lateral acceleration is left for correcting
//! tracking errors when driving a turn of radius ρ at speed v.
//!
//! On an arc the vehicle needs a = v²/ρ just to stay on it; a controller can only
//! correct an error towards the inside of the arc with what is left up to the
//! vehicle's limit. It deliberately does not choose ρ, v or the limit: the
//! planner's radius is a separate setting from the vehicle's limit, and the caller
//! decides what to tell the user.

/// Relative tolerance under which the margin counts as zero (so that
/// 5 m/s on a 5 m arc at a 5 m/s² limit, or the same numbers off by rounding,
/// are "no margin").
pub const MARGIN_RELATIVE_TOLERANCE: f64 = 1e-9;

/// The lateral acceleration budget of a turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralMargin {
    /// Acceleration needed to follow the arc, v²/ρ [m/s²].
    pub required_mps2: f64,
    /// The vehicle's lateral acceleration limit [m/s²].
    pub limit_mps2: f64,
    /// What is left for corrections, limit − required [m/s²].
    pub margin_mps2: f64,
}

impl LateralMargin {
    /// True when no acceleration is left for corrections: ρ ≤ v²/a_max, i.e. the
    /// margin is ≤ 0 within a relative [`MARGIN_RELATIVE_TOLERANCE`]. Also true for
    /// NaN inputs.
    pub fn is_insufficient(&self) -> bool {
        let scale = self.limit_mps2.abs().max(self.required_mps2.abs());
        let zero_mps2 = MARGIN_RELATIVE_TOLERANCE * scale;
        self.margin_mps2.is_nan() || zero_mps2.is_nan() || self.margin_mps2 <= zero_mps2
    }
}

/// The lateral budget of driving at `speed_mps` on arcs of `turn_radius_m` with a
/// vehicle limit of `max_lateral_accel_mps2`.
pub fn lateral_accel_margin(
    turn_radius_m: f64,
    speed_mps: f64,
    max_lateral_accel_mps2: f64,
) -> LateralMargin {
    let required_mps2 = speed_mps * speed_mps / turn_radius_m;
    LateralMargin {
        required_mps2,
        limit_mps2: max_lateral_accel_mps2,
        margin_mps2: max_lateral_accel_mps2 - required_mps2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_numbers_leave_exactly_zero_margin() {
        let margin = lateral_accel_margin(5.0, 5.0, 5.0);
        assert_eq!(margin.required_mps2, 5.0);
        assert_eq!(margin.margin_mps2, 0.0);
        assert!(margin.is_insufficient());
    }

    #[test]
    fn rounding_above_zero_still_counts_as_no_margin() {
        // ρ = 0.1 + 0.2 = 0.30000000000000004, v² ≈ 0.3: required is 1 − 2e-16, so a
        // naive `margin > 0` would call this a usable margin.
        let margin = lateral_accel_margin(0.1 + 0.2, 0.3f64.sqrt(), 1.0);
        assert!(
            margin.margin_mps2 > 0.0 && margin.margin_mps2 < 1e-12,
            "{margin:?}"
        );
        assert!(margin.is_insufficient());
    }

    #[test]
    fn larger_radius_leaves_a_margin() {
        // 5 m/s on a 10 m arc needs 2.5 m/s², leaving 2.5 of 5.
        let margin = lateral_accel_margin(10.0, 5.0, 5.0);
        assert_eq!(margin.required_mps2, 2.5);
        assert_eq!(margin.margin_mps2, 2.5);
        assert!(!margin.is_insufficient());
        assert!(lateral_accel_margin(4.0, 5.0, 5.0).is_insufficient());
    }

    #[test]
    fn nan_is_insufficient() {
        assert!(lateral_accel_margin(f64::NAN, 5.0, 5.0).is_insufficient());
    }
}
