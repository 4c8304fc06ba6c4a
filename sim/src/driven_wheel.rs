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
//! the Illinois variant of regula falsi (Dowell & Jarratt, BIT 11, 1971): it keeps a bracket,
//! so it cannot diverge, and converges superlinearly. The encoder angle advances by `ω⁺ dt`.
//!
//! The first bracket it tries is narrow: the last step's change carried forward, ± the larger
//! of 1e-4 rad/s and half that change. Between steps the root moves smoothly, so it nearly
//! always holds the root and the solve takes about 3.4 tyre evaluations a step on the seed
//! mission; the whole admissible bracket took 8.8. When the narrow bracket misses (a new
//! command, a kidnap), the solve goes on from its end on the root's side out to the
//! admissible bound. It stops when the bracket is narrower than 1e-10 rad/s, or when the
//! secant through the bracket puts the root that close to the last probe (an estimate: a
//! secant steeper than `h` there understates the distance).
//!
//! Deliberately absent: back-EMF (torque does not fall with speed), gear backlash, and the
//! motor's reaction on the body (it acts about the horizontal wheel axle, not about yaw).

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::error::{check_non_negative, check_physical};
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
        check_physical(&format!("{key}.max_torque_nm"), self.max_torque_nm)?;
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
/// The solve stops when the root is within this of its last probe [rad/s] (see [`illinois`]).
const SOLVE_TOLERANCE_RADPS: f64 = 1e-10;
/// The first bracket tried reaches at least this far either side of the predicted root [rad/s].
const WARM_HALF_WIDTH_RADPS: f64 = 1e-4;
/// ... and at least this many times the last step's change.
const WARM_WIDTH_PER_CHANGE: f64 = 0.5;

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
    /// The last step's change of the spin rate [rad/s]: where the next solve looks first.
    pub last_change_radps: f64,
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
        // Each probe keeps the force it used: the force at the solution is the last one
        // evaluated there, not evaluated again (by the solve or by its caller).
        let probe = |omega_next: f64| {
            let force = tyre_force(omega_next * radius);
            Probe {
                omega_radps: omega_next,
                residual: inertia * (omega_next - omega) / dt_s
                    - self.motor_torque(motor, target_omega_radps, omega_next)
                    + radius * force.longitudinal_n,
                force,
            }
        };
        let reach = dt_s * (motor.max_torque_nm + radius * max_force_n.abs()) / inertia;
        let (admissible_low, admissible_high) = (omega - reach, omega + reach);
        let solvable = matches!(
            admissible_low.partial_cmp(&admissible_high),
            Some(std::cmp::Ordering::Less)
        );
        let solution = if !solvable {
            // A NaN state or parameter: stay, as a step that could not be solved.
            probe(omega)
        } else {
            // First a narrow bracket around the last step's change carried forward. If the
            // root is not inside it, the side it is on, out to the admissible bound.
            let predicted = (omega + self.last_change_radps).clamp(admissible_low, admissible_high);
            let half_width =
                WARM_HALF_WIDTH_RADPS.max(WARM_WIDTH_PER_CHANGE * self.last_change_radps.abs());
            let warm_low = probe((predicted - half_width).max(admissible_low));
            let warm_high = probe((predicted + half_width).min(admissible_high));
            let (low, high) = if Probe::bracket(&warm_low, &warm_high) {
                (warm_low, warm_high)
            } else if warm_low.residual >= 0.0 {
                (probe(admissible_low), warm_low)
            } else if warm_high.residual <= 0.0 {
                (warm_high, probe(admissible_high))
            } else {
                (probe(admissible_low), probe(admissible_high))
            };
            if Probe::bracket(&low, &high) {
                illinois(&probe, low, high)
            } else if low.residual >= 0.0 {
                low
            } else if high.residual <= 0.0 {
                high
            } else {
                // A residual is NaN: stay, as a step that could not be solved.
                probe(omega)
            }
        };
        let omega_next = solution.omega_radps;
        self.last_change_radps = if (omega_next - omega).is_finite() {
            omega_next - omega
        } else {
            0.0
        };
        self.omega_radps = omega_next;
        self.angle_rad += omega_next * dt_s;
        self.motor_torque_nm = self.motor_torque(motor, target_omega_radps, omega_next);
        solution.force
    }
}

/// One evaluation of the spin residual `h`: where, its value, and the tyre force it used.
#[derive(Clone, Copy)]
struct Probe<F> {
    omega_radps: f64,
    residual: f64,
    force: F,
}

impl<F> Probe<F> {
    /// True if the root lies strictly between `low` and `high`.
    fn bracket(low: &Probe<F>, high: &Probe<F>) -> bool {
        low.residual < 0.0 && high.residual > 0.0
    }
}

/// The Illinois variant of regula falsi (Dowell & Jarratt, BIT 11, 1971) on a bracket
/// `h(low) < 0 < h(high)`: regula falsi that halves the stale end's residual when an end
/// repeats. It stops when a probe is the root to the bit, when the bracket is narrower than
/// [`SOLVE_TOLERANCE_RADPS`], when the secant through the bracket puts the root less than that
/// from the last probe, or after [`MAX_SOLVE_ITERATIONS`], and returns the last probe.
fn illinois<F: Copy>(probe: &impl Fn(f64) -> Probe<F>, low: Probe<F>, high: Probe<F>) -> Probe<F> {
    let (mut low, mut h_low) = (low.omega_radps, low.residual);
    let (mut high, mut h_high) = (high.omega_radps, high.residual);
    let mut last_moved = 0i8;
    let mut solution = probe((low * h_high - high * h_low) / (h_high - h_low));
    for _ in 0..MAX_SOLVE_ITERATIONS {
        let (omega_next, h) = (solution.omega_radps, solution.residual);
        if h == 0.0 {
            break;
        }
        let slope = (h_high - h_low) / (high - low);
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
        if high - low < SOLVE_TOLERANCE_RADPS || (h / slope).abs() < SOLVE_TOLERANCE_RADPS {
            break;
        }
        solution = probe((low * h_high - high * h_low) / (h_high - h_low));
    }
    solution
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

    /// The seed robot's rear tyre on a dry floor at `forward_mps`, as the world evaluates it.
    fn seed_tyre(forward_mps: f64) -> impl Fn(f64) -> TyreForce {
        use crate::tyre::{StabilityBound, TyreContact, TyreModel};
        let bound = StabilityBound {
            inv_mass_longitudinal_per_kg: 0.05,
            inv_mass_lateral_per_kg: 0.05,
            dt_s: 0.005,
        };
        move |surface_mps| {
            let contact = TyreContact {
                velocity_longitudinal_mps: forward_mps,
                velocity_lateral_mps: 0.02,
                wheel_surface_speed_mps: Some(surface_mps),
                normal_load_n: 49.0,
                mu: 0.9,
            };
            TyreModel::default().force(&contact, &bound)
        }
    }

    /// The backward-Euler residual of a step from `before` to `wheel`'s new spin rate.
    fn residual_after(
        motor: &MotorConfig,
        target: f64,
        before: f64,
        wheel: &DrivenWheel,
        tyre: &impl Fn(f64) -> TyreForce,
    ) -> f64 {
        let after = wheel.omega_radps;
        WHEEL.inertia_kgm2 * (after - before) / 0.005 - wheel.motor_torque(motor, target, after)
            + WHEEL.radius_m * tyre(after * WHEEL.radius_m).longitudinal_n
    }

    #[test]
    fn a_cruising_wheel_solves_in_a_few_tyre_evaluations_a_step() {
        // A speed loop settling at 50 rad/s while the ground speeds up: each step's root lies
        // near the last step's change carried forward, so the narrow first bracket holds it.
        let motor = MotorConfig::default();
        let mut wheel = DrivenWheel {
            omega_radps: 40.0,
            ..DrivenWheel::default()
        };
        let evaluations = std::cell::Cell::new(0u32);
        let steps = 400;
        for step in 0..steps {
            let tyre = seed_tyre(3.0 + 0.002 * step as f64);
            let counted = |surface_mps: f64| {
                evaluations.set(evaluations.get() + 1);
                tyre(surface_mps)
            };
            let before = wheel.omega_radps;
            wheel.integrate_speed_error(&motor, 50.0, 0.005);
            wheel.spin_implicit(&motor, 50.0, WHEEL, 0.005, 0.9 * 49.0, counted);
            let residual = residual_after(&motor, 50.0, before, &wheel, &tyre);
            assert!(residual.abs() < 1e-8, "step {step}: residual {residual}");
        }
        // The whole admissible bracket alone costs two evaluations and about seven
        // iterations a step.
        let per_step = f64::from(evaluations.get()) / f64::from(steps);
        assert!(per_step < 4.0, "{per_step} tyre evaluations a step");
    }

    #[test]
    fn a_jump_of_the_target_leaves_the_narrow_bracket_and_still_solves() {
        let motor = MotorConfig::default();
        let tyre = seed_tyre(3.0);
        let mut wheel = DrivenWheel::default();
        let evaluations = std::cell::Cell::new(0u32);
        let counted = |surface_mps: f64| {
            evaluations.set(evaluations.get() + 1);
            tyre(surface_mps)
        };
        let targets = [30.0, 30.0, 30.0, -20.0, -20.0, 60.0, 0.0];
        for (step, target) in targets.into_iter().enumerate() {
            let before = wheel.omega_radps;
            evaluations.set(0);
            wheel.integrate_speed_error(&motor, target, 0.005);
            let force = wheel.spin_implicit(&motor, target, WHEEL, 0.005, 0.9 * 49.0, counted);
            let residual = residual_after(&motor, target, before, &wheel, &tyre);
            assert!(residual.abs() < 1e-8, "step {step}: residual {residual}");
            // The force handed back is the tyre's at the new spin, to the bit (the world
            // applies it without evaluating the tyre again).
            assert_eq!(
                force,
                tyre(wheel.omega_radps * WHEEL.radius_m),
                "step {step}"
            );
            if step == 3 || step == 5 {
                // The target jumped: the narrow bracket (2 probes) missed, and the solve went
                // on beyond it.
                assert!(
                    evaluations.get() >= 4,
                    "step {step}: {} probes",
                    evaluations.get()
                );
            }
        }
    }

    #[test]
    fn a_root_beyond_the_admissible_bracket_gives_its_bound() {
        // A tyre that pushes 1000 N whatever the slip, against a bound of 10 N: the residual
        // is positive across the bracket, and the solve returns its lower end, as before.
        let motor = MotorConfig::default();
        let reach = 0.005 * (motor.max_torque_nm + WHEEL.radius_m * 10.0) / WHEEL.inertia_kgm2;
        for (force_n, expected) in [(1000.0, 20.0 - reach), (-1000.0, 20.0 + reach)] {
            let mut wheel = DrivenWheel {
                omega_radps: 20.0,
                ..DrivenWheel::default()
            };
            wheel.spin_implicit(&motor, 20.0, WHEEL, 0.005, 10.0, longitudinal(|_| force_n));
            assert_eq!(wheel.omega_radps, expected, "tyre force {force_n} N");
        }
    }

    #[test]
    fn the_solution_is_the_root_to_the_solve_tolerance() {
        // Against the root found by bisection to the last bit, from a spread of states.
        let motor = MotorConfig::default();
        for (omega, ground, target, last_change) in [
            (30.0, 3.0, 31.0, 0.0),
            (30.0, 3.0, 31.0, 0.4),
            (5.0, 0.1, 60.0, -2.0),
            (50.0, 4.9, 0.0, 0.0),
            (-10.0, -1.0, 10.0, 1e-3),
        ] {
            let tyre = seed_tyre(ground);
            let start = DrivenWheel {
                omega_radps: omega,
                last_change_radps: last_change,
                ..DrivenWheel::default()
            };
            let mut solved = start;
            solved.spin_implicit(&motor, target, WHEEL, 0.005, 0.9 * 49.0, &tyre);
            let h = |after: f64| {
                let probe = DrivenWheel {
                    omega_radps: after,
                    ..start
                };
                residual_after(&motor, target, omega, &probe, &tyre)
            };
            let (mut low, mut high) = (omega - 1e3, omega + 1e3);
            for _ in 0..200 {
                let middle = 0.5 * (low + high);
                if h(middle) < 0.0 {
                    low = middle;
                } else {
                    high = middle;
                }
            }
            let error = solved.omega_radps - 0.5 * (low + high);
            assert!(
                error.abs() < 1e-9,
                "from {omega} rad/s: off the root by {error}"
            );
        }
    }

    #[test]
    fn a_nan_state_stays_where_it_is_instead_of_panicking() {
        // Regression: the narrow bracket's clamp panicked on NaN bounds.
        let motor = MotorConfig::default();
        let tyre = longitudinal(|surface| (1000.0 * surface).clamp(-10.0, 10.0));
        let mut wheel = DrivenWheel {
            omega_radps: 20.0,
            ..DrivenWheel::default()
        };
        wheel.spin_implicit(&motor, 30.0, WHEEL, 0.005, f64::NAN, &tyre);
        assert_eq!(wheel.omega_radps, 20.0);
        assert_eq!(wheel.last_change_radps, 0.0);
        wheel.omega_radps = f64::NAN;
        wheel.spin_implicit(&motor, 30.0, WHEEL, 0.005, 10.0, &tyre);
        assert!(wheel.omega_radps.is_nan());
    }
}
