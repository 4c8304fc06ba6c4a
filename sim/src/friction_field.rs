//! [`FrictionField`]: the floor's friction coefficient μ(x, y, t), which the world queries
//! at every tyre contact point on every physics step.
//!
//! # Model
//!
//! ```text
//! μ(p, t) = μ_base(p) · s_global · Π_{windows w with t ∈ [w.start, w.end)} w.scale
//! μ_base(p) = μ of the last patch containing p, else the default μ
//! ```
//!
//! Patches are boxes (centre, half extents, rotation) or simple polygons (even-odd rule, so
//! concave outlines work). `s_global` is the hook [`crate::SimWorld::set_friction_scale`]
//! drives; [`ScaleWindow`]s are the hook for scheduled faults ("floor μ × 0.2 from 30 s to
//! 40 s"): both multiply the whole field.
//!
//! Deliberately absent: any per-axle or per-wheel μ (a wheel sees the μ under its contact
//! point, nothing else), and the fault schedule itself, which belongs to the faults issue.

use geometry::Point;

use crate::config::{FrictionConfig, PatchConfig, box_corners};

/// A region of the floor with its own friction coefficient.
#[derive(Debug, Clone, PartialEq)]
pub enum FrictionPatch {
    /// A rotated rectangle.
    Rectangle {
        /// Centre in the world frame [m].
        centre: Point,
        /// Half length along the box's own x axis, half width [m].
        half_extents_m: [f64; 2],
        /// Rotation, counter-clockwise [rad].
        angle_rad: f64,
        /// Friction coefficient on the patch [-].
        mu: f64,
    },
    /// A simple polygon (any winding; may be concave).
    Polygon {
        /// Vertices in the world frame [m].
        vertices: Vec<Point>,
        /// Friction coefficient on the patch [-].
        mu: f64,
    },
}

impl FrictionPatch {
    /// The patch described by a validated [`PatchConfig`].
    pub fn from_config(config: &PatchConfig) -> Self {
        match (config.centre_m, config.half_extents_m) {
            (Some(centre), Some(half_extents_m)) => FrictionPatch::Rectangle {
                centre: Point::new(centre[0], centre[1]),
                half_extents_m,
                angle_rad: config.angle_deg.to_radians(),
                mu: config.mu,
            },
            _ => FrictionPatch::Polygon {
                vertices: config
                    .vertices_m
                    .iter()
                    .map(|v| Point::new(v[0], v[1]))
                    .collect(),
                mu: config.mu,
            },
        }
    }

    /// The patch's friction coefficient.
    pub fn mu(&self) -> f64 {
        match self {
            FrictionPatch::Rectangle { mu, .. } | FrictionPatch::Polygon { mu, .. } => *mu,
        }
    }

    /// The patch's outline in the world frame (a rectangle's four corners, anticlockwise).
    pub fn outline(&self) -> Vec<Point> {
        match self {
            FrictionPatch::Rectangle {
                centre,
                half_extents_m,
                angle_rad,
                ..
            } => box_corners(*centre, *half_extents_m, *angle_rad).to_vec(),
            FrictionPatch::Polygon { vertices, .. } => vertices.clone(),
        }
    }

    /// True when `point` lies on the patch (boundary included for rectangles).
    pub fn contains(&self, point: Point) -> bool {
        match self {
            FrictionPatch::Rectangle {
                centre,
                half_extents_m,
                angle_rad,
                ..
            } => {
                let (sin, cos) = angle_rad.sin_cos();
                let (dx, dy) = (point.x - centre.x, point.y - centre.y);
                let x_in_patch = cos * dx + sin * dy;
                let y_in_patch = -sin * dx + cos * dy;
                x_in_patch.abs() <= half_extents_m[0] && y_in_patch.abs() <= half_extents_m[1]
            }
            FrictionPatch::Polygon { vertices, .. } => polygon_contains(vertices, point),
        }
    }
}

/// A time window [start_s, end_s) during which the whole field is multiplied by `scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleWindow {
    /// Window start, simulated time [s] (inclusive).
    pub start_s: f64,
    /// Window end, simulated time [s] (exclusive).
    pub end_s: f64,
    /// Multiplier on μ while the window is active [-], >= 0.
    pub scale: f64,
}

/// A timed change of the friction (a slip fault): active on [start_s, end_s).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionOverride {
    /// Window start, simulated time [s] (inclusive).
    pub start_s: f64,
    /// Window end, simulated time [s] (exclusive).
    pub end_s: f64,
    /// What changes while it is active.
    pub effect: OverrideEffect,
}

/// What a [`FrictionOverride`] does.
#[derive(Debug, Clone, PartialEq)]
pub enum OverrideEffect {
    /// A patch that exists only in the window (it wins over the configured patches).
    Patch(FrictionPatch),
    /// μ becomes this everywhere (over every patch).
    Everywhere {
        /// The friction coefficient [-].
        mu: f64,
    },
    /// One axle's μ is multiplied by `scale` (grip loss on that axle).
    AxleScale {
        /// [`crate::FRONT_AXLE`] or [`crate::REAR_AXLE`].
        axle: usize,
        /// Multiplier [-], >= 0.
        scale: f64,
    },
}

impl FrictionOverride {
    fn is_active(&self, time_s: f64) -> bool {
        time_s >= self.start_s && time_s < self.end_s
    }
}

/// The floor's friction coefficient as a function of position and time (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionField {
    default_mu: f64,
    patches: Vec<FrictionPatch>,
    global_scale: f64,
    scale_windows: Vec<ScaleWindow>,
    overrides: Vec<FrictionOverride>,
}

impl FrictionField {
    /// A field with the same `mu` everywhere and no patches.
    pub fn uniform(mu: f64) -> Self {
        Self {
            default_mu: mu,
            patches: Vec::new(),
            global_scale: 1.0,
            scale_windows: Vec::new(),
            overrides: Vec::new(),
        }
    }

    /// The field described by a validated [`FrictionConfig`].
    pub fn from_config(config: &FrictionConfig) -> Self {
        let mut field = Self::uniform(config.default_mu);
        field.patches = config
            .patches
            .iter()
            .map(FrictionPatch::from_config)
            .collect();
        field
    }

    /// μ at `point` [m] at simulated time `time_s` [s]: the base μ (or an active override's)
    /// times every active scale.
    pub fn mu_at(&self, point: Point, time_s: f64) -> f64 {
        let mut mu = self.base_mu_at(point);
        for o in self.overrides.iter().filter(|o| o.is_active(time_s)) {
            match &o.effect {
                OverrideEffect::Patch(patch) if patch.contains(point) => mu = patch.mu(),
                OverrideEffect::Everywhere { mu: everywhere } => mu = *everywhere,
                _ => {}
            }
        }
        mu * self.scale_at(time_s)
    }

    /// μ under `axle` at `point` at `time_s`: [`Self::mu_at`] times that axle's active
    /// grip-loss scales.
    pub fn mu_under_axle(&self, axle: usize, point: Point, time_s: f64) -> f64 {
        self.overrides.iter().filter(|o| o.is_active(time_s)).fold(
            self.mu_at(point, time_s),
            |mu, o| match o.effect {
                OverrideEffect::AxleScale { axle: a, scale } if a == axle => mu * scale,
                _ => mu,
            },
        )
    }

    /// Adds a timed override (callers validate it).
    pub fn add_override(&mut self, o: FrictionOverride) {
        self.overrides.push(o);
    }

    /// The timed overrides, in the order added.
    pub fn overrides(&self) -> &[FrictionOverride] {
        &self.overrides
    }

    /// μ at `point` without any scale: the last patch containing it, else the default.
    pub fn base_mu_at(&self, point: Point) -> f64 {
        self.patches
            .iter()
            .rev()
            .find(|patch| patch.contains(point))
            .map_or(self.default_mu, FrictionPatch::mu)
    }

    /// The product of the global scale and every window active at `time_s`.
    pub fn scale_at(&self, time_s: f64) -> f64 {
        self.scale_windows
            .iter()
            .filter(|w| time_s >= w.start_s && time_s < w.end_s)
            .fold(self.global_scale, |scale, w| scale * w.scale)
    }

    /// Sets the global multiplier (1 = as configured). Callers validate it (finite, >= 0).
    pub fn set_global_scale(&mut self, scale: f64) {
        self.global_scale = scale;
    }

    /// The global multiplier.
    pub fn global_scale(&self) -> f64 {
        self.global_scale
    }

    /// Adds a scheduled scale window (callers validate it).
    pub fn add_scale_window(&mut self, window: ScaleWindow) {
        self.scale_windows.push(window);
    }

    /// The patches, in priority order (later wins).
    pub fn patches(&self) -> &[FrictionPatch] {
        &self.patches
    }
}

#[cfg(test)]
mod override_tests {
    use super::*;

    fn square(mu: f64) -> FrictionPatch {
        FrictionPatch::Rectangle {
            centre: Point::new(0.0, 0.0),
            half_extents_m: [1.0, 1.0],
            angle_rad: 0.0,
            mu,
        }
    }

    #[test]
    fn a_timed_patch_acts_only_inside_its_window_and_region() {
        let mut field = FrictionField::uniform(0.9);
        field.add_override(FrictionOverride {
            start_s: 10.0,
            end_s: 20.0,
            effect: OverrideEffect::Patch(square(0.3)),
        });
        let inside = Point::new(0.5, 0.0);
        let outside = Point::new(5.0, 0.0);
        assert_eq!(field.mu_at(inside, 9.99), 0.9);
        assert_eq!(field.mu_at(inside, 10.0), 0.3);
        assert_eq!(field.mu_at(outside, 15.0), 0.9);
        assert_eq!(field.mu_at(inside, 20.0), 0.9);
    }

    #[test]
    fn ice_sets_mu_everywhere_over_patches_and_axle_scales_touch_one_axle() {
        let mut field = FrictionField::uniform(0.9);
        field.patches.push(square(1.2));
        field.add_override(FrictionOverride {
            start_s: 0.0,
            end_s: 5.0,
            effect: OverrideEffect::Everywhere { mu: 0.2 },
        });
        field.add_override(FrictionOverride {
            start_s: 3.0,
            end_s: 8.0,
            effect: OverrideEffect::AxleScale {
                axle: 1,
                scale: 0.5,
            },
        });
        let p = Point::new(0.0, 0.0);
        assert_eq!(field.mu_at(p, 1.0), 0.2);
        assert_eq!(field.mu_under_axle(0, p, 4.0), 0.2);
        assert_eq!(field.mu_under_axle(1, p, 4.0), 0.1);
        assert_eq!(field.mu_under_axle(1, p, 6.0), 0.6);
        assert_eq!(field.mu_under_axle(0, p, 6.0), 1.2);
    }
}

/// Even-odd point-in-polygon test: count crossings of a ray from `point` towards +x.
fn polygon_contains(vertices: &[Point], point: Point) -> bool {
    let mut inside = false;
    let n_vertices = vertices.len();
    for i in 0..n_vertices {
        let a = vertices[i];
        let b = vertices[(i + 1) % n_vertices];
        let straddles = (a.y > point.y) != (b.y > point.y);
        if straddles {
            let x_crossing = a.x + (point.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if point.x < x_crossing {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l_shape() -> Vec<Point> {
        // An L: the unit square [0,2]x[0,2] minus its top-right quarter [1,2]x[1,2].
        vec![
            Point::new(0.0, 0.0),
            Point::new(2.0, 0.0),
            Point::new(2.0, 1.0),
            Point::new(1.0, 1.0),
            Point::new(1.0, 2.0),
            Point::new(0.0, 2.0),
        ]
    }

    #[test]
    fn an_outline_holds_exactly_the_points_the_patch_contains() {
        let turned = FrictionPatch::from_config(&PatchConfig::rectangle(
            0.3,
            Point::new(5.0, 5.0),
            [3.0, 1.0],
            30.0,
        ));
        let corners = turned.outline();
        assert_eq!(corners.len(), 4);
        for corner in &corners {
            // Each corner is on the boundary: a hair towards the centre is inside, beyond it not.
            let towards =
                |f: f64| Point::new(5.0 + f * (corner.x - 5.0), 5.0 + f * (corner.y - 5.0));
            assert!(turned.contains(towards(0.999)) && !turned.contains(towards(1.001)));
        }
        let polygon = FrictionPatch::from_config(&PatchConfig::polygon(0.5, &l_shape()));
        assert_eq!(polygon.outline(), l_shape());
    }

    #[test]
    fn default_mu_outside_every_patch() {
        let config = FrictionConfig {
            default_mu: 0.9,
            patches: vec![PatchConfig::rectangle(
                0.3,
                Point::new(10.0, 0.0),
                [2.0, 1.0],
                0.0,
            )],
        };
        let field = FrictionField::from_config(&config);
        assert_eq!(field.mu_at(Point::new(0.0, 0.0), 0.0), 0.9);
        assert_eq!(field.mu_at(Point::new(11.9, 0.9), 0.0), 0.3);
        assert_eq!(field.mu_at(Point::new(12.1, 0.0), 0.0), 0.9);
        assert_eq!(field.mu_at(Point::new(10.0, 1.1), 0.0), 0.9);
    }

    #[test]
    fn rotated_rectangle_contains_its_rotated_corner_region() {
        // A 4 x 0.5 (half extents 2, 0.25) box rotated by 90 degrees: long along world y.
        let patch = FrictionPatch::from_config(&PatchConfig::rectangle(
            0.1,
            Point::new(0.0, 0.0),
            [2.0, 0.25],
            90.0,
        ));
        assert!(patch.contains(Point::new(0.0, 1.9)));
        assert!(patch.contains(Point::new(0.2, -1.9)));
        assert!(!patch.contains(Point::new(1.9, 0.0)));
        assert!(!patch.contains(Point::new(0.3, 0.0)));
    }

    #[test]
    fn concave_polygon_excludes_its_notch() {
        for vertices in [l_shape(), l_shape().into_iter().rev().collect()] {
            let patch = FrictionPatch::Polygon { vertices, mu: 0.2 };
            assert!(patch.contains(Point::new(0.5, 0.5)));
            assert!(patch.contains(Point::new(1.5, 0.5)));
            assert!(patch.contains(Point::new(0.5, 1.5)));
            assert!(!patch.contains(Point::new(1.5, 1.5)), "the notch");
            assert!(!patch.contains(Point::new(-0.5, 0.5)));
            assert!(!patch.contains(Point::new(2.5, 0.5)));
        }
    }

    #[test]
    fn later_patch_wins_where_patches_overlap() {
        let config = FrictionConfig {
            default_mu: 0.9,
            patches: vec![
                PatchConfig::rectangle(0.5, Point::new(0.0, 0.0), [10.0, 10.0], 0.0),
                PatchConfig::polygon(0.1, &l_shape()),
            ],
        };
        let field = FrictionField::from_config(&config);
        assert_eq!(field.base_mu_at(Point::new(0.5, 0.5)), 0.1);
        assert_eq!(field.base_mu_at(Point::new(1.5, 1.5)), 0.5);
        assert_eq!(field.base_mu_at(Point::new(20.0, 0.0)), 0.9);
    }

    #[test]
    fn scale_windows_are_half_open_and_multiply_with_the_global_scale() {
        let mut field = FrictionField::uniform(0.8);
        field.add_scale_window(ScaleWindow {
            start_s: 1.0,
            end_s: 2.0,
            scale: 0.5,
        });
        field.add_scale_window(ScaleWindow {
            start_s: 1.5,
            end_s: 3.0,
            scale: 0.5,
        });
        let p = Point::new(3.0, 4.0);
        assert_eq!(field.mu_at(p, 0.999), 0.8);
        assert_eq!(field.mu_at(p, 1.0), 0.4);
        assert_eq!(field.mu_at(p, 1.5), 0.2);
        assert_eq!(field.mu_at(p, 2.0), 0.4);
        assert_eq!(field.mu_at(p, 3.0), 0.8);
        field.set_global_scale(0.25);
        assert_eq!(field.mu_at(p, 0.0), 0.2);
        assert_eq!(field.mu_at(p, 1.6), 0.05);
        assert_eq!(field.global_scale(), 0.25);
    }
}
