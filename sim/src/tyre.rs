//! [`TyreModel`]: the force a tyre's contact patch exerts on the robot, from the patch's
//! slip velocity, with a saturating friction law and a friction circle.
//!
//! # Model (Pacejka's magic formula with combined slip; Pacejka, *Tire and Vehicle
//! Dynamics*, 3rd ed., ch. 4, similarity method)
//!
//! In the wheel frame (x along the wheel's heading, y to its left), with `vx, vy` the
//! velocity of the contact point and `ω r` the driven wheel's surface speed:
//!
//! ```text
//! v_ref = max(|vx|, v_floor)                  low-speed regularisation
//! κx    = (vx − ω r) / v_ref                  longitudinal slip (0 for a free-rolling wheel)
//! κy    = vy / v_ref                          lateral slip (= tan of the slip angle)
//! κ     = √(κx² + κy²)
//! F     = −μ N · sin(C · atan(B κ)) · (κx, κy) / κ
//! ```
//!
//! `sin(C atan(Bκ)) ≤ 1`, so `|F| ≤ μ N` in every direction (the friction circle), and a
//! wheel that uses grip to drive has less left to corner. The curve peaks at
//! `κ* = tan(π / 2C) / B` and falls off gently beyond (C < 2). Rolling resistance adds
//! `−c_rr N · clamp(vx / v_floor, −1, 1)` along x.
//!
//! The slip ratio reported as ground truth is `−κx = (ω r − vx) / v_ref` (positive when
//! driving) and the slip angle is `atan2(vy, |vx|)` (the direction of the contact point's
//! velocity relative to the wheel plane; the force opposes it).
//!
//! # Explicit-force stability bound
//!
//! The world applies the tyre force as a constant force over one physics step of `dt`. Near
//! standstill the slip stiffness `μ N B C / v_floor` is large, and an explicit force would
//! overshoot and reverse the slip within a step (the chatter that a velocity-level friction
//! solver avoids by clamping its impulse). So each component is also bounded by the force
//! that would remove a fraction `λ` of that slip velocity in one step,
//!
//! ```text
//! |Fx| ≤ λ |vx − ω r| / (w_x dt),   |Fy| ≤ λ |vy| / (w_y dt)
//! ```
//!
//! where `w` is the body's inverse effective mass at the contact point along that direction
//! (`1/m + (r × u)² / I_z`). At cruising speed the bound is above the curve and inactive; it
//! shapes only the low-speed regularisation region. The driven wheel's own spin is integrated
//! implicitly (see [`crate::driven_wheel`]), so its inertia need not enter the bound.
//!
//! Deliberately absent: load transfer and camber (normal loads come from the static axle
//! geometry), tyre relaxation length, and the wheel's spin dynamics.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::error::{check_in_range, check_positive};

/// Tyre parameters (`[sim.vehicle.tyre]`), shared by both axles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TyreModel {
    /// Magic-formula stiffness factor B [-].
    pub stiffness_b: f64,
    /// Magic-formula shape factor C [-], in (0, 2).
    pub shape_c: f64,
    /// Rolling-resistance coefficient c_rr [-] (force per unit normal load), in [0, 1].
    pub rolling_resistance: f64,
    /// Low-speed floor of the slip reference speed v_floor [m/s].
    pub reference_speed_floor_mps: f64,
    /// Largest fraction λ of a slip velocity the force may remove in one step [-], in (0, 1].
    pub max_slip_removal: f64,
}

impl Default for TyreModel {
    fn default() -> Self {
        Self {
            stiffness_b: 10.0,
            shape_c: 1.3,
            rolling_resistance: 0.015,
            reference_speed_floor_mps: 0.3,
            max_slip_removal: 0.5,
        }
    }
}

/// The kinematics and load of one contact patch, in the wheel frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TyreContact {
    /// Contact-point velocity along the wheel's heading [m/s].
    pub velocity_longitudinal_mps: f64,
    /// Contact-point velocity across the wheel, to its left [m/s].
    pub velocity_lateral_mps: f64,
    /// The driven wheel's surface speed ω r [m/s]; `None` for a free-rolling wheel.
    pub wheel_surface_speed_mps: Option<f64>,
    /// Normal load on the patch [N].
    pub normal_load_n: f64,
    /// Friction coefficient under the patch [-].
    pub mu: f64,
}

/// The explicit-step stability bound's inputs (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityBound {
    /// Body inverse effective mass at the contact along the wheel's heading [1/kg].
    pub inv_mass_longitudinal_per_kg: f64,
    /// Body inverse effective mass at the contact across the wheel [1/kg].
    pub inv_mass_lateral_per_kg: f64,
    /// The step over which the force is held [s].
    pub dt_s: f64,
}

/// The force of one contact patch on the robot, in the wheel frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TyreForce {
    /// Friction (slip) force along the wheel's heading [N]; reacts on the wheel's spin.
    pub longitudinal_n: f64,
    /// Friction (slip) force across the wheel, to its left [N].
    pub lateral_n: f64,
    /// Rolling resistance along the wheel's heading [N]; acts on the body only.
    pub rolling_resistance_n: f64,
}

impl TyreForce {
    /// Total force along the wheel's heading [N].
    pub fn total_longitudinal_n(&self) -> f64 {
        self.longitudinal_n + self.rolling_resistance_n
    }
}

/// Normalised slips of one contact (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// κx = (vx − ω r) / v_ref [-].
    pub longitudinal: f64,
    /// κy = vy / v_ref [-].
    pub lateral: f64,
}

impl Slip {
    /// Slip ratio (ω r − vx) / v_ref [-], positive when the wheel drives.
    pub fn slip_ratio(&self) -> f64 {
        // `0 − κx` rather than `−κx`: a free-rolling wheel reports +0, not −0.
        0.0 - self.longitudinal
    }

    /// Slip angle atan(κy) = atan2(vy, |vx|) [rad], with v_ref in place of a tiny |vx|.
    pub fn slip_angle_rad(&self) -> f64 {
        self.lateral.atan()
    }
}

impl TyreModel {
    /// Checks the parameters; `key` is the section, e.g. `sim.vehicle.tyre`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check_positive(&format!("{key}.stiffness_b"), self.stiffness_b)?;
        if !(self.shape_c > 0.0 && self.shape_c < 2.0) {
            return Err(ConfigError::new(
                format!("{key}.shape_c"),
                "must be in (0, 2)",
                self.shape_c,
            ));
        }
        // At most the normal load itself (tyres: 0.001 to 0.03; sand 0.3). At 1e308 the
        // force was NaN.
        check_in_range(
            &format!("{key}.rolling_resistance"),
            self.rolling_resistance,
            0.0,
            1.0,
        )?;
        check_positive(
            &format!("{key}.reference_speed_floor_mps"),
            self.reference_speed_floor_mps,
        )?;
        check_in_range(
            &format!("{key}.max_slip_removal"),
            self.max_slip_removal,
            1e-3,
            1.0,
        )
    }

    /// The normalised magic formula `sin(C atan(B κ))`: force per unit μN at combined slip κ.
    pub fn magic_formula(&self, slip: f64) -> f64 {
        (self.shape_c * (self.stiffness_b * slip).atan()).sin()
    }

    /// The combined slip at which [`Self::magic_formula`] peaks, `tan(π / 2C) / B`.
    pub fn peak_slip(&self) -> f64 {
        (std::f64::consts::FRAC_PI_2 / self.shape_c).tan() / self.stiffness_b
    }

    /// The normalised slips of `contact`.
    pub fn slip(&self, contact: &TyreContact) -> Slip {
        let v_ref = self.reference_speed_mps(contact.velocity_longitudinal_mps);
        let slip_velocity_longitudinal = contact
            .wheel_surface_speed_mps
            .map_or(0.0, |surface| contact.velocity_longitudinal_mps - surface);
        Slip {
            longitudinal: slip_velocity_longitudinal / v_ref,
            lateral: contact.velocity_lateral_mps / v_ref,
        }
    }

    /// The force of `contact` on the body, bounded for an explicit step of `bound.dt_s`.
    pub fn force(&self, contact: &TyreContact, bound: &StabilityBound) -> TyreForce {
        let slip = self.slip(contact);
        let (magnitude_n, combined) = self.magnitude(contact, &slip);
        let (mut longitudinal_n, mut lateral_n) = (0.0, 0.0);
        if combined > 0.0 {
            longitudinal_n = -magnitude_n * slip.longitudinal / combined;
            lateral_n = -magnitude_n * slip.lateral / combined;
        }
        let removal = self.max_slip_removal / bound.dt_s;
        let v_ref = self.reference_speed_mps(contact.velocity_longitudinal_mps);
        let max_longitudinal_n = self.max_longitudinal_n(&slip, v_ref, removal, bound);
        let max_lateral_n = removal * (slip.lateral * v_ref).abs() / bound.inv_mass_lateral_per_kg;
        TyreForce {
            longitudinal_n: longitudinal_n.clamp(-max_longitudinal_n, max_longitudinal_n),
            lateral_n: lateral_n.clamp(-max_lateral_n, max_lateral_n),
            rolling_resistance_n: self.rolling_resistance(contact),
        }
    }

    /// `μ N sin(C atan(B κ))` and the combined slip κ (both 0 without slip).
    fn magnitude(&self, contact: &TyreContact, slip: &Slip) -> (f64, f64) {
        let combined = slip.longitudinal.hypot(slip.lateral);
        if combined > 0.0 {
            let magnitude_n = contact.mu * contact.normal_load_n * self.magic_formula(combined);
            (magnitude_n, combined)
        } else {
            (0.0, 0.0)
        }
    }

    /// The stability bound on the longitudinal force (module doc).
    fn max_longitudinal_n(
        &self,
        slip: &Slip,
        v_ref: f64,
        removal: f64,
        bound: &StabilityBound,
    ) -> f64 {
        removal * (slip.longitudinal * v_ref).abs() / bound.inv_mass_longitudinal_per_kg
    }

    /// Rolling resistance along the wheel's heading [N], smoothed through zero speed.
    pub fn rolling_resistance(&self, contact: &TyreContact) -> f64 {
        let direction =
            (contact.velocity_longitudinal_mps / self.reference_speed_floor_mps).clamp(-1.0, 1.0);
        -self.rolling_resistance * contact.normal_load_n * direction
    }

    /// `v_ref = max(|vx|, v_floor)`.
    fn reference_speed_mps(&self, velocity_longitudinal_mps: f64) -> f64 {
        velocity_longitudinal_mps
            .abs()
            .max(self.reference_speed_floor_mps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const LOOSE: StabilityBound = StabilityBound {
        inv_mass_longitudinal_per_kg: 1e-9,
        inv_mass_lateral_per_kg: 1e-9,
        dt_s: 1.0,
    };

    fn contact(vx: f64, vy: f64, surface: Option<f64>) -> TyreContact {
        TyreContact {
            velocity_longitudinal_mps: vx,
            velocity_lateral_mps: vy,
            wheel_surface_speed_mps: surface,
            normal_load_n: 100.0,
            mu: 0.8,
        }
    }

    #[test]
    fn magic_formula_is_odd_and_peaks_at_one() {
        let tyre = TyreModel::default();
        assert_eq!(tyre.magic_formula(0.0), 0.0);
        assert!((tyre.magic_formula(0.1) + tyre.magic_formula(-0.1)).abs() < 1e-15);
        let peak = tyre.peak_slip();
        // tan(π / 2.6) / 10 = tan(1.20831) / 10 = 0.263678...
        assert!((peak - 0.263_678).abs() < 1e-5, "{peak}");
        assert!((tyre.magic_formula(peak) - 1.0).abs() < 1e-12);
        assert!(tyre.magic_formula(peak * 0.9) < 1.0 && tyre.magic_formula(peak * 1.1) < 1.0);
        // Initial slope B C = 13 per unit slip.
        assert!((tyre.magic_formula(1e-6) / 1e-6 - 13.0).abs() < 1e-6);
    }

    #[test]
    fn force_stays_inside_the_friction_circle_and_opposes_the_slip() {
        let tyre = TyreModel::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let c = contact(
                rng.random_range(-8.0..8.0),
                rng.random_range(-3.0..3.0),
                Some(rng.random_range(-8.0..8.0)),
            );
            let force = tyre.force(&c, &LOOSE);
            let magnitude = force.longitudinal_n.hypot(force.lateral_n);
            assert!(magnitude <= c.mu * c.normal_load_n + 1e-9, "{magnitude}");
            let slip = tyre.slip(&c);
            // Opposes the slip: negative dot product with the slip vector.
            let dot = force.longitudinal_n * slip.longitudinal + force.lateral_n * slip.lateral;
            assert!(dot <= 1e-12, "{dot}");
        }
    }

    #[test]
    fn pure_cornering_force_matches_the_curve() {
        let tyre = TyreModel::default();
        // vx = 5, vy = -0.25: slip angle -2.86 deg, κy = -0.05.
        let c = contact(5.0, -0.25, None);
        let force = tyre.force(&c, &LOOSE);
        let expected = 0.8 * 100.0 * (1.3 * (10.0_f64 * 0.05).atan()).sin();
        assert!(
            (force.lateral_n - expected).abs() < 1e-9,
            "{force:?} vs {expected}"
        );
        assert_eq!(force.longitudinal_n, 0.0);
        assert!((tyre.slip(&c).slip_angle_rad() - (-0.05f64).atan()).abs() < 1e-15);
        // Rolling resistance: 0.015 * 100 against the motion.
        assert!((force.rolling_resistance_n + 1.5).abs() < 1e-12);
    }

    #[test]
    fn driving_slip_pushes_forward_and_reports_a_positive_slip_ratio() {
        let tyre = TyreModel::default();
        let c = contact(4.0, 0.0, Some(4.2));
        let slip = tyre.slip(&c);
        assert!((slip.slip_ratio() - 0.05).abs() < 1e-12);
        let force = tyre.force(&c, &LOOSE);
        assert!(force.longitudinal_n > 0.0);
        assert_eq!(force.lateral_n, 0.0);
    }

    #[test]
    fn stability_bound_caps_the_low_speed_force() {
        let tyre = TyreModel::default();
        // Nearly at rest, sliding sideways at 0.05 m/s: κy = 0.05 / 0.3, curve force 0.8*100*0.98.
        let c = contact(0.0, 0.05, None);
        let bound = StabilityBound {
            inv_mass_longitudinal_per_kg: 0.05,
            inv_mass_lateral_per_kg: 0.133,
            dt_s: 0.005,
        };
        let force = tyre.force(&c, &bound);
        let cap = 0.5 * 0.05 / (0.133 * 0.005);
        assert!((force.lateral_n + cap).abs() < 1e-9, "{force:?}, cap {cap}");
        // At 5 m/s with a small slip angle the bound is inactive.
        let cruising = tyre.force(&contact(5.0, 0.05, None), &bound);
        let curve = -0.8 * 100.0 * tyre.magic_formula(0.01);
        assert!((cruising.lateral_n - curve).abs() < 1e-9);
    }

    #[test]
    fn validate_names_the_key() {
        let bad = TyreModel {
            max_slip_removal: 0.0,
            ..TyreModel::default()
        };
        assert_eq!(
            bad.validate("sim.vehicle.tyre").unwrap_err().key,
            "sim.vehicle.tyre.max_slip_removal"
        );
        assert!(TyreModel::default().validate("t").is_ok());
    }
}
