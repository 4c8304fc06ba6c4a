//! [`DriveCommand`]: what the controller asks of the robot, a forward speed and a yaw rate
//! (the seed's unicycle inputs v and ω).
//!
//! Deliberately absent: how the vehicle realises it (that is [`crate::driven_wheel`] and
//! [`crate::steering`], run by [`crate::SimWorld::step`]'s command stage).

/// A drive command, held by the world until the next one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveCommand {
    /// Commanded forward speed of the rear wheel's surface [m/s] (the speed loop's target).
    pub v_mps: f64,
    /// Commanded yaw rate [rad/s], counter-clockwise positive.
    pub omega_radps: f64,
}

impl DriveCommand {
    /// A command of `v_mps` [m/s] and `omega_radps` [rad/s].
    pub const fn new(v_mps: f64, omega_radps: f64) -> Self {
        Self { v_mps, omega_radps }
    }

    /// The command with non-finite parts replaced by 0 (stop / go straight) and the speed
    /// clamped to `±max_speed_mps`: the vehicle's safety cut-off.
    pub fn sanitised(self, max_speed_mps: f64) -> Self {
        let finite_or_zero = |value: f64| if value.is_finite() { value } else { 0.0 };
        Self {
            v_mps: finite_or_zero(self.v_mps).clamp(-max_speed_mps, max_speed_mps),
            omega_radps: finite_or_zero(self.omega_radps),
        }
    }

    /// True when both parts are finite (a command that needs no sanitising of NaN or ∞).
    pub fn is_finite(&self) -> bool {
        self.v_mps.is_finite() && self.omega_radps.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitising_stops_on_nan_and_clamps_speed() {
        assert_eq!(
            DriveCommand::new(f64::NAN, 1.0).sanitised(8.0),
            DriveCommand::new(0.0, 1.0)
        );
        assert_eq!(
            DriveCommand::new(20.0, f64::INFINITY).sanitised(8.0),
            DriveCommand::new(8.0, 0.0)
        );
        assert_eq!(
            DriveCommand::new(-3.0, -1.0).sanitised(8.0),
            DriveCommand::new(-3.0, -1.0)
        );
        assert!(!DriveCommand::new(f64::NAN, 0.0).is_finite());
    }
}
