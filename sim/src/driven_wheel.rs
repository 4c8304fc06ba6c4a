//! [`DrivenWheel`]: the rear wheel's spin state, its speed-controlled, torque-limited motor
//! ([`MotorConfig`]), and the implicit integration of its spin against the tyre force.
//!
//! # Model
//!
//! ```text
//! motor:  τ = sat_{±τ_max}( kp (ω_ref − ω) + ki ∫(ω_ref − ω) dt ),   ω_ref = v_cmd / r
//! spin:   I ω̇ = τ − r Fx(ω r)
//! ```
//!
//! `Fx` is the tyre's longitudinal slip force on the body (forward when the wheel spins
//! faster than the ground moves); its reaction `−r Fx` brakes the wheel. The integral is
//! conditional (it stops while the torque is saturated, unless the error would unwind it),
//! so the loop does not wind up when the wheel spins on ice or the robot is blocked.
//!
//! # Why implicit
//!
//! A wheel is light: the spin mode's time constant `I / (r² ∂Fx/∂s)` is a few milliseconds at
//! cruising speed and a fraction of one near standstill, shorter than the physics step. So the
//! spin is integrated with backward Euler, holding the body's contact velocity fixed over the
//! step. The motor's proportional term is implicit too (a motor controller runs far faster
//! than the physics step, and an explicit one would ring on a wheel spinning free): find `ω⁺` with
//!
//! ```text
//! h(ω⁺) = I (ω⁺ − ω) / dt − τ(ω⁺) + r Fx(ω⁺ r) = 0
//! ```
//!
//! `h` is increasing (the `I/dt` term dominates the gentle post-peak fall of the tyre curve;
//! `τ` falls with `ω⁺`), and since `|τ| ≤ τ_max` and `|Fx| ≤ F_max = μ N` its root lies in
//! `ω ± dt (τ_max + r F_max) / I`. The integral term is updated once per step, explicitly. The solver is
//! the Illinois variant of regula falsi on that bracket (Dowell & Jarratt, BIT 11, 1971): it
//! keeps the bracket, so it cannot diverge, and converges superlinearly. The encoder angle
//! advances by `ω⁺ dt`.
//!
//! Deliberately absent: back-EMF (torque does not fall with speed), gear backlash, and the
//! motor's reaction on the body (it acts about the horizontal wheel axle, not about yaw).

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::error::{check_non_negative, check_positive};
use crate::tyre::TyreForce;

/// The rear motor's speed loop and torque limit (`[sim.vehicle.motor]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotorConfig {
    /// Torque limit at the wheel [N m].
    pub max_torque_nm: f64,
    /// Proportional gain of the wheel-speed loop [N m per rad/s].
    pub speed_kp_nm_per_radps: f64,
    /// Integral gain of the wheel-speed loop [N m per rad].
    pub speed_ki_nm_per_rad: f64,
}

impl Default for MotorConfig {
    fn default() -> Self {
        Self {
            max_torque_nm: 6.0,
            speed_kp_nm_per_radps: 3.0,
            speed_ki_nm_per_rad: 4.0,
        }
    }
}

impl MotorConfig {
    /// Checks the parameters; `key` is the section, e.g. `sim.vehicle.motor`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check_positive(&format!("{key}.max_torque_nm"), self.max_torque_nm)?;
        check_non_negative(
            &format!("{key}.speed_kp_nm_per_radps"),
            self.speed_kp_nm_per_radps,
        )?;
        check_non_negative(
            &format!("{key}.speed_ki_nm_per_rad"),
            self.speed_ki_nm_per_rad,
        )
    }
}

/// Iteration cap of the implicit spin solve (it normally converges in well under 20).
const MAX_SOLVE_ITERATIONS: usize = 60;
/// The solve stops when the bracket is narrower than this [rad/s].
const SOLVE_TOLERANCE_RADPS: f64 = 1e-10;

/// The driven rear wheel's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DrivenWheel {
    /// Spin rate [rad/s], positive rolling forward.
    pub omega_radps: f64,
    /// Accumulated spin angle [rad] (what the encoder counts).
    pub angle_rad: f64,
    /// Integral of the speed-loop error [rad].
    pub speed_error_integral_rad: f64,
    /// The motor torque of the last step [N m].
    pub motor_torque_nm: f64,
}

impl DrivenWheel {
    /// Surface speed `ω r` [m/s].
    pub fn surface_speed_mps(&self, radius_m: f64) -> f64 {
        self.omega_radps * radius_m
    }

    /// The speed loop's integral update over `dt_s` towards `target_omega_radps`
    /// (conditional: held while the torque would saturate, unless the error unwinds it).
    /// Call once per step before [`Self::spin_implicit`].
    pub fn integrate_speed_error(
        &mut self,
        motor: &MotorConfig,
        target_omega_radps: f64,
        dt_s: f64,
    ) {
        let error = target_omega_radps - self.omega_radps;
        let integral = self.speed_error_integral_rad + error * dt_s;
        let unsaturated =
            motor.speed_kp_nm_per_radps * error + motor.speed_ki_nm_per_rad * integral;
        let unwinds = error * self.speed_error_integral_rad < 0.0;
        if unsaturated.abs() <= motor.max_torque_nm || unwinds {
            self.speed_error_integral_rad = integral;
        }
    }

    /// The motor torque [N m] at spin rate `omega_radps`: `sat(kp (ω_ref − ω) + ki ∫)`.
    pub fn motor_torque(
        &self,
        motor: &MotorConfig,
        target_omega_radps: f64,
        omega_radps: f64,
    ) -> f64 {
        (motor.speed_kp_nm_per_radps * (target_omega_radps - omega_radps)
            + motor.speed_ki_nm_per_rad * self.speed_error_integral_rad)
            .clamp(-motor.max_torque_nm, motor.max_torque_nm)
    }

    /// Advances the spin by one backward-Euler step of `dt_s` under the motor's speed loop
    /// (towards `target_omega_radps`) and the tyre force `tyre_force(surface_speed)`, whose
    /// longitudinal part is bounded by `max_force_n` in magnitude, and returns that force at
    /// the new spin rate.
    /// The motor's proportional term is implicit too: a motor controller runs far faster than
    /// the physics step. See the module doc.
    pub fn spin_implicit(
        &mut self,
        motor: &MotorConfig,
        target_omega_radps: f64,
        wheel: WheelGeometry,
        dt_s: f64,
        max_force_n: f64,
        tyre_force: impl Fn(f64) -> TyreForce,
    ) -> TyreForce {
        let omega = self.omega_radps;
        let (inertia, radius) = (wheel.inertia_kgm2, wheel.radius_m);
        // The residual and the force it used: the force at the solution is the last one
        // evaluated there, not evaluated again (by the solve or by its caller).
        let residual = |omega_next: f64| {
            let force = tyre_force(omega_next * radius);
            let h = inertia * (omega_next - omega) / dt_s
                - self.motor_torque(motor, target_omega_radps, omega_next)
                + radius * force.longitudinal_n;
            (h, force)
        };
        let reach = dt_s * (motor.max_torque_nm + radius * max_force_n.abs()) / inertia;
        let (mut low, mut high) = (omega - reach, omega + reach);
        let ((mut h_low, force_low), (mut h_high, force_high)) = (residual(low), residual(high));
        let (omega_next, force) = if h_low < 0.0 && h_high > 0.0 {
            // Illinois: regula falsi that halves the stale end's residual when an end repeats.
            let mut last_moved = 0i8;
            let mut solution = (omega, force_low);
            for _ in 0..MAX_SOLVE_ITERATIONS {
                let omega_next = (low * h_high - high * h_low) / (h_high - h_low);
                let (h, force) = residual(omega_next);
                solution = (omega_next, force);
                if h == 0.0 {
                    break;
                }
                if h < 0.0 {
                    low = omega_next;
                    h_low = h;
                    if last_moved == -1 {
                        h_high *= 0.5;
                    }
                    last_moved = -1;
                } else {
                    high = omega_next;
                    h_high = h;
                    if last_moved == 1 {
                        h_low *= 0.5;
                    }
                    last_moved = 1;
                }
                if high - low < SOLVE_TOLERANCE_RADPS {
                    break;
                }
            }
            solution
        } else if h_low >= 0.0 {
            (low, force_low)
        } else if h_high <= 0.0 {
            (high, force_high)
        } else {
            // A residual is NaN: stay, as a step that could not be solved.
            (omega, tyre_force(omega * radius))
        };
        self.omega_radps = omega_next;
        self.angle_rad += omega_next * dt_s;
        self.motor_torque_nm = self.motor_torque(motor, target_omega_radps, omega_next);
        force
    }
}

/// The wheel's spin inertia and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelGeometry {
    /// Spin inertia, drivetrain included [kg m²].
    pub inertia_kgm2: f64,
    /// Radius [m].
    pub radius_m: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHEEL: WheelGeometry = WheelGeometry {
        inertia_kgm2: 0.01,
        radius_m: 0.1,
    };

    /// A tyre whose longitudinal force is `longitudinal_n(surface_speed)`, and nothing else.
    fn longitudinal(longitudinal_n: impl Fn(f64) -> f64) -> impl Fn(f64) -> TyreForce {
        move |surface_mps| TyreForce {
            longitudinal_n: longitudinal_n(surface_mps),
            ..TyreForce::default()
        }
    }

    /// A motor that always gives `torque` (no speed feedback).
    fn constant(torque: f64) -> (MotorConfig, DrivenWheel) {
        let motor = MotorConfig {
            max_torque_nm: torque.abs().max(1e-9),
            speed_kp_nm_per_radps: 0.0,
            speed_ki_nm_per_rad: 1.0,
        };
        let wheel = DrivenWheel {
            speed_error_integral_rad: torque,
            ..DrivenWheel::default()
        };
        (motor, wheel)
    }

    #[test]
    fn unloaded_wheel_accelerates_at_torque_over_inertia() {
        let (motor, mut wheel) = constant(2.0);
        let force = wheel.spin_implicit(&motor, 0.0, WHEEL, 0.005, 0.0, |_| TyreForce::default());
        assert_eq!(force, TyreForce::default());
        assert!(
            (wheel.omega_radps - 1.0).abs() < 1e-9,
            "{}",
            wheel.omega_radps
        );
        assert!((wheel.angle_rad - 0.005).abs() < 1e-11);
        assert_eq!(wheel.motor_torque_nm, 2.0);
    }

    #[test]
    fn implicit_solve_satisfies_backward_euler_on_a_stiff_tyre() {
        // A linear tyre of 5000 N/(m/s) saturating at 80 N: r² k dt / I = 25, far beyond
        // explicit Euler's stability limit of 2.
        let tyre = longitudinal(|surface| (5000.0 * (surface - 1.0)).clamp(-80.0, 80.0));
        let dt = 0.005;
        let (motor, mut wheel) = constant(0.5);
        wheel.omega_radps = 12.0;
        for _ in 0..200 {
            let before = wheel.omega_radps;
            let force = wheel.spin_implicit(&motor, 0.0, WHEEL, dt, 80.0, &tyre);
            let residual = WHEEL.inertia_kgm2 * (wheel.omega_radps - before) / dt - 0.5
                + WHEEL.radius_m * force.longitudinal_n;
            assert!(residual.abs() < 1e-6, "residual {residual}");
        }
        // Steady state: r F = τ → F = 5 N → surface speed 1 + 5/5000 (no oscillation).
        assert!(
            (wheel.surface_speed_mps(WHEEL.radius_m) - 1.001).abs() < 1e-9,
            "{wheel:?}"
        );
    }

    #[test]
    fn wheel_spins_up_when_the_tyre_saturates() {
        // Torque 3 N m against at most 10 N * 0.1 m: the wheel must accelerate at 2 / 0.01.
        let tyre = longitudinal(|surface| (1000.0 * surface).clamp(-10.0, 10.0));
        let (motor, mut wheel) = constant(3.0);
        for _ in 0..100 {
            wheel.spin_implicit(&motor, 0.0, WHEEL, 0.005, 10.0, &tyre);
        }
        let expected = 100.0 * 0.005 * (3.0 - 1.0) / 0.01;
        assert!(
            (wheel.omega_radps - expected).abs() < 0.1,
            "{}",
            wheel.omega_radps
        );
    }

    #[test]
    fn a_stiff_speed_loop_on_a_free_wheel_settles_without_ringing() {
        // kp dt / I = 3 * 0.005 / 0.01 = 1.5: explicit Euler would ring; implicit settles.
        let motor = MotorConfig {
            max_torque_nm: 100.0,
            speed_kp_nm_per_radps: 3.0,
            speed_ki_nm_per_rad: 0.0,
        };
        let mut wheel = DrivenWheel::default();
        let mut previous_error: f64 = 10.0;
        for _ in 0..20 {
            wheel.spin_implicit(&motor, 10.0, WHEEL, 0.005, 0.0, |_| TyreForce::default());
            let error = 10.0 - wheel.omega_radps;
            assert!(
                error > 0.0 && error < previous_error,
                "monotone approach: {error}"
            );
            previous_error = error;
        }
    }

    #[test]
    fn speed_loop_saturates_without_winding_up() {
        let motor = MotorConfig::default();
        let mut wheel = DrivenWheel::default();
        for _ in 0..1000 {
            wheel.integrate_speed_error(&motor, 50.0, 0.005);
            assert_eq!(
                wheel.motor_torque(&motor, 50.0, wheel.omega_radps),
                motor.max_torque_nm
            );
        }
        // Error 50 rad/s for 5 s would integrate to 250 rad; kp e alone already exceeds the
        // limit, so conditional integration never starts.
        assert_eq!(wheel.speed_error_integral_rad, 0.0);
    }
}
