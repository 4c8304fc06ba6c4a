//! [`Lidar`]: a planar scanning lidar that returns raw beam ranges and one range/bearing
//! reading per visible landmark post ([`LidarScan`], [`LandmarkReading`]).
//!
//! # Model
//!
//! The lidar sits `offset_m` ahead of the robot's reference point on its centre line:
//! `world_from_lidar = world_from_robot · (offset, 0, 0)`.
//!
//! * **Beams.** Beam `k` is a ray from the lidar at `heading + α_k` (angles in
//!   [`crate::config::LidarConfig`]); its range is the distance to the first obstacle
//!   (post or wall; never the robot itself), plus `N(0, beam_range_var)` noise floored at 0,
//!   or `+∞` when nothing is within `max_range_m`.
//! * **Landmarks** (known correspondence). Post `i` (id `i + 1`) with centre `c` is observed
//!   when `|c − lidar| ≤ max_range_m`, its bearing lies in the field of view, and a ray from
//!   the lidar to `c` hits that post first (line of sight to the centre; a post half hidden
//!   behind another counts as hidden). The reading is measured from the post centre:
//!
//!   ```text
//!   range   = |c − p| + n_r,                   n_r ~ N(0, range_var_i)
//!   bearing = wrap(atan2(c − p in lidar frame) + n_b),   n_b ~ N(0, bearing_var_i)
//!   ```
//!
//!   The check is analytic, so a far post that falls between two beams is still observed.
//!   Each post's noise comes from its own stream and is drawn on every scan whether or not it
//!   is seen, so one post's visibility never shifts another's (or its own later) noise.
//!
//! The ray casting itself is behind [`RayCaster`]; [`crate::SimWorld`] implements it with
//! rapier's query pipeline, so occlusion is whatever the physics world contains.
//!
//! # Culling (exact)
//!
//! Every obstacle lies inside a circle the lidar knows (a post's own, a wall's bounding
//! circle). A ray whose direction is farther from such a circle's centre than the circle's
//! angular half-width `asin(r / d)` cannot hit it, so per scan the lidar marks the beams
//! that fall inside some circle's interval (with a margin for rapier's f32 rays, and one
//! beam either side) and casts only those: the others return nothing, exactly as the cast
//! would. Every beam still draws its noise, so the noise streams are unchanged. Likewise a
//! post's line-of-sight ray is skipped when no other circle that could be nearer lies in
//! its direction: it would hit the post itself.
//!
//! Deliberately absent: beam divergence, intensity, motion distortion within a scan (a scan
//! is instantaneous), and false or missed detections (faults add those later).

use geometry::{Point, Pose, wrap_angle};
use rand_chacha::ChaCha8Rng;

use crate::config::{LandmarkConfig, LidarConfig, WallConfig};
use crate::noise::{NoiseSource, gaussian};

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the ray's origin to the hit [m].
    pub distance_m: f64,
    /// The landmark id (1-based) when the hit is a landmark post, `None` for other obstacles.
    pub landmark_id: Option<usize>,
}

/// Something rays can be cast against (the physics world, or a test double).
pub trait RayCaster {
    /// The first hit of the ray from `origin` in direction `direction_rad` (world frame)
    /// within `max_range_m`, ignoring the robot itself.
    fn cast_ray(&self, origin: Point, direction_rad: f64, max_range_m: f64) -> Option<RayHit>;
}

/// One landmark observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkReading {
    /// Landmark id, 1-based like the seed's (position in `sim.landmarks` + 1).
    pub landmark_id: usize,
    /// Noisy range from the lidar to the post centre [m].
    pub range_m: f64,
    /// Noisy bearing of the post centre relative to the robot's heading [rad], in (−π, π].
    pub bearing_rad: f64,
}

/// One scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LidarScan {
    /// Physics tick at which the scan was taken.
    pub tick: u64,
    /// Simulated time of the scan [s].
    pub time_s: f64,
    /// True lidar pose at the scan (ground truth, for logging; not a measurement).
    pub world_from_lidar: Pose,
    /// Angle of beam 0 relative to the heading [rad].
    pub angle_min_rad: f64,
    /// Angle between consecutive beams [rad].
    pub angle_increment_rad: f64,
    /// The configured maximum range [m].
    pub max_range_m: f64,
    /// Range per beam [m]; `f64::INFINITY` where nothing is within `max_range_m`.
    pub beams_m: Vec<f64>,
    /// One reading per visible landmark, in id order.
    pub observations: Vec<LandmarkReading>,
}

/// The shortest range a reading reports [m]: noise is floored here, so a reading is
/// always positive (a dataset's range 0 means "not seen").
pub const MIN_RANGE_M: f64 = 0.01;

/// The lidar: its configuration, the posts it can identify, the circles that hold every
/// obstacle (for culling), and its noise streams.
#[derive(Debug, Clone)]
pub struct Lidar {
    config: LidarConfig,
    landmarks: Vec<LandmarkConfig>,
    occluders: Vec<Occluder>,
    beam_rng: ChaCha8Rng,
    landmark_rngs: Vec<ChaCha8Rng>,
    /// Per beam of the current scan: may it hit something (scratch, reused).
    may_hit: Vec<bool>,
}

/// A circle that holds one obstacle (a post, or a wall's bounding circle).
#[derive(Debug, Clone, Copy)]
struct Occluder {
    centre: Point,
    radius_m: f64,
    /// The post's id, `None` for a wall.
    landmark_id: Option<usize>,
}

/// Added to every culling circle's radius [m] and angular half-width [rad]: rapier casts in
/// f32 (relative error ~1e-7), so a beam this close to a circle is cast anyway.
const CULL_MARGIN_M: f64 = 1e-3;
const CULL_MARGIN_RAD: f64 = 1e-6;

/// Field-of-view tolerance for "a full circle" [deg].
const FULL_CIRCLE_TOLERANCE_DEG: f64 = 1e-9;

impl Lidar {
    /// A lidar with a validated `config`, identifying `landmarks`, seeded from `seed`.
    pub fn new(config: LidarConfig, landmarks: &[LandmarkConfig], seed: u64) -> Self {
        Self {
            config,
            landmarks: landmarks.to_vec(),
            occluders: landmarks
                .iter()
                .enumerate()
                .map(|(i, l)| Occluder {
                    centre: l.centre(),
                    radius_m: l.radius_m,
                    landmark_id: Some(i + 1),
                })
                .collect(),
            beam_rng: NoiseSource::LidarBeams.rng(seed),
            landmark_rngs: (1..=landmarks.len())
                .map(|id| NoiseSource::Landmark(id).rng(seed))
                .collect(),
            may_hit: Vec::new(),
        }
    }

    /// The same lidar in a world that also has `walls` (their bounding circles join the
    /// culling; without them a beam towards a wall would not be cast).
    pub fn with_walls(mut self, walls: &[WallConfig]) -> Self {
        self.occluders.extend(walls.iter().map(|w| Occluder {
            centre: Point::new(w.centre_m[0], w.centre_m[1]),
            radius_m: w.half_extents_m[0].hypot(w.half_extents_m[1]),
            landmark_id: None,
        }));
        self
    }

    /// The configuration.
    pub fn config(&self) -> &LidarConfig {
        &self.config
    }

    /// The lidar pose for a robot pose (`world_from_robot · robot_from_lidar`).
    pub fn world_from_lidar(&self, world_from_robot: Pose) -> Pose {
        let position = world_from_robot.transform_point(Point::new(self.config.offset_m, 0.0));
        Pose::new(position.x, position.y, world_from_robot.heading)
    }

    /// Angle between consecutive beams [rad].
    pub fn angle_increment_rad(&self) -> f64 {
        let fov_rad = self.config.fov_deg.to_radians();
        if self.is_full_circle() {
            fov_rad / self.config.beams as f64
        } else if self.config.beams > 1 {
            fov_rad / (self.config.beams - 1) as f64
        } else {
            0.0
        }
    }

    /// Angle of beam 0 relative to the heading [rad].
    pub fn angle_min_rad(&self) -> f64 {
        if self.config.beams > 1 || self.is_full_circle() {
            -0.5 * self.config.fov_deg.to_radians()
        } else {
            0.0
        }
    }

    /// Angle of beam `beam` relative to the heading [rad].
    pub fn beam_angle_rad(&self, beam: usize) -> f64 {
        self.angle_min_rad() + beam as f64 * self.angle_increment_rad()
    }

    /// True when `bearing_rad` (relative to the heading) lies inside the field of view.
    pub fn in_field_of_view(&self, bearing_rad: f64) -> bool {
        field_of_view_contains(&self.config, bearing_rad)
    }

    /// One scan from the robot pose `world_from_robot` against `caster` (see the module doc).
    pub fn scan(
        &mut self,
        world_from_robot: Pose,
        caster: &impl RayCaster,
        tick: u64,
        time_s: f64,
    ) -> LidarScan {
        let mut scan = LidarScan {
            beams_m: Vec::with_capacity(self.config.beams),
            ..LidarScan::default()
        };
        self.scan_into(world_from_robot, caster, tick, time_s, &mut scan);
        scan
    }

    /// [`Self::scan`] into `scan`, reusing its vectors (no allocation once they have grown).
    pub fn scan_into(
        &mut self,
        world_from_robot: Pose,
        caster: &impl RayCaster,
        tick: u64,
        time_s: f64,
        scan: &mut LidarScan,
    ) {
        let world_from_lidar = self.world_from_lidar(world_from_robot);
        self.cast_beams(world_from_lidar, caster, &mut scan.beams_m);
        self.observe_landmarks(world_from_lidar, caster, &mut scan.observations);
        scan.tick = tick;
        scan.time_s = time_s;
        scan.world_from_lidar = world_from_lidar;
        scan.angle_min_rad = self.angle_min_rad();
        scan.angle_increment_rad = self.angle_increment_rad();
        scan.max_range_m = self.config.max_range_m;
    }

    /// The raw beams: first-hit distance per beam, noisy, `+∞` for no return. Only the
    /// beams that can hit something are cast (module doc); every beam draws its noise.
    fn cast_beams(
        &mut self,
        world_from_lidar: Pose,
        caster: &impl RayCaster,
        beams_m: &mut Vec<f64>,
    ) {
        let origin = world_from_lidar.position();
        self.mark_beams(world_from_lidar);
        beams_m.clear();
        for beam in 0..self.config.beams {
            let noise_m = gaussian(&mut self.beam_rng, self.config.beam_range_var);
            let hit = if self.may_hit[beam] {
                let direction_rad = world_from_lidar.heading + self.beam_angle_rad(beam);
                caster.cast_ray(origin, direction_rad, self.config.max_range_m)
            } else {
                None
            };
            beams_m.push(match hit {
                Some(hit) => (hit.distance_m + noise_m).max(0.0),
                None => f64::INFINITY,
            });
        }
    }

    /// Sets `may_hit[k]` for every beam k whose direction lies within an occluder's
    /// angular interval (widened by the margins and one beam either side).
    fn mark_beams(&mut self, world_from_lidar: Pose) {
        let n = self.config.beams;
        self.may_hit.clear();
        self.may_hit.resize(n, false);
        let (angle_min, increment) = (self.angle_min_rad(), self.angle_increment_rad());
        let origin = world_from_lidar.position();
        for occluder in &self.occluders {
            let Some((centre_rad, half_width_rad)) =
                angular_interval(origin, occluder, self.config.max_range_m)
            else {
                continue;
            };
            if half_width_rad >= std::f64::consts::PI || increment <= 0.0 {
                self.may_hit.fill(true);
                return;
            }
            // Relative to beam 0, in beams; the interval may lie a turn either way.
            let centre_beams =
                wrap_angle(centre_rad - world_from_lidar.heading - angle_min) / increment;
            let half_beams = half_width_rad / increment;
            let turn_beams = std::f64::consts::TAU / increment;
            for shift in [-turn_beams, 0.0, turn_beams] {
                let low = (centre_beams + shift - half_beams).floor() - 1.0;
                let high = (centre_beams + shift + half_beams).ceil() + 1.0;
                if high < 0.0 || low >= n as f64 {
                    continue;
                }
                let (low, high) = (low.max(0.0) as usize, (high as usize).min(n - 1));
                self.may_hit[low..=high].fill(true);
            }
        }
    }

    /// The landmark readings: range and bearing to each post centre in line of sight.
    fn observe_landmarks(
        &mut self,
        world_from_lidar: Pose,
        caster: &impl RayCaster,
        observations: &mut Vec<LandmarkReading>,
    ) {
        let origin = world_from_lidar.position();
        observations.clear();
        for (index, (landmark, rng)) in self
            .landmarks
            .iter()
            .zip(&mut self.landmark_rngs)
            .enumerate()
        {
            let landmark_id = index + 1;
            let range_noise_m = gaussian(rng, landmark.range_var);
            let bearing_noise_rad = gaussian(rng, landmark.bearing_var);
            let centre_in_lidar = world_from_lidar.inverse_transform_point(landmark.centre());
            let range_m = centre_in_lidar.x.hypot(centre_in_lidar.y);
            let bearing_rad = centre_in_lidar.y.atan2(centre_in_lidar.x);
            let in_range = range_m <= self.config.max_range_m;
            let in_view = field_of_view_contains(&self.config, bearing_rad);
            if !(in_range && in_view) {
                continue;
            }
            let direction_rad = origin.bearing_to(landmark.centre());
            // Nothing else can be in the way: the ray would hit this post (module doc).
            let nothing_in_the_way = self.occluders.iter().all(|other| {
                other.landmark_id == Some(landmark_id)
                    || angular_interval(origin, other, range_m).is_none_or(|(centre, half)| {
                        wrap_angle(direction_rad - centre).abs() > half
                    })
            });
            let line_of_sight = nothing_in_the_way
                || caster
                    .cast_ray(origin, direction_rad, range_m)
                    .is_some_and(|hit| hit.landmark_id == Some(landmark_id));
            if line_of_sight {
                observations.push(LandmarkReading {
                    landmark_id,
                    // A lidar never reports a distance below its minimum range (noise on a
                    // post right beside it could make it negative).
                    range_m: (range_m + range_noise_m).max(MIN_RANGE_M),
                    bearing_rad: wrap_angle(bearing_rad + bearing_noise_rad),
                });
            }
        }
    }

    fn is_full_circle(&self) -> bool {
        is_full_circle(&self.config)
    }
}

/// The directions from `origin` in which a ray of length `reach_m` may hit `occluder`: its
/// centre's bearing and the half-width (world frame, margins included); `None` when it is
/// out of reach; a half-width of π when `origin` is inside it.
fn angular_interval(origin: Point, occluder: &Occluder, reach_m: f64) -> Option<(f64, f64)> {
    let distance_m = origin.distance_to(occluder.centre);
    let radius_m = occluder.radius_m + CULL_MARGIN_M;
    if distance_m - radius_m > reach_m {
        return None;
    }
    let bearing_rad = origin.bearing_to(occluder.centre);
    if distance_m <= radius_m {
        return Some((bearing_rad, std::f64::consts::PI));
    }
    Some((
        bearing_rad,
        (radius_m / distance_m).asin() + CULL_MARGIN_RAD,
    ))
}

/// True when `bearing_rad` (relative to the heading) lies inside `config`'s field of view.
fn field_of_view_contains(config: &LidarConfig, bearing_rad: f64) -> bool {
    is_full_circle(config) || wrap_angle(bearing_rad).abs() <= 0.5 * config.fov_deg.to_radians()
}

fn is_full_circle(config: &LidarConfig) -> bool {
    (config.fov_deg - 360.0).abs() <= FULL_CIRCLE_TOLERANCE_DEG
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    /// A [`RayCaster`] over circles and nothing else, for tests of the lidar's own logic.
    #[derive(Debug, Clone, Default)]
    struct CircleCaster {
        /// (centre, radius [m], landmark id) per circle.
        circles: Vec<(Point, f64, Option<usize>)>,
    }

    impl RayCaster for CircleCaster {
        fn cast_ray(&self, origin: Point, direction_rad: f64, max_range_m: f64) -> Option<RayHit> {
            let (dy, dx) = direction_rad.sin_cos();
            let mut best: Option<RayHit> = None;
            for &(centre, radius_m, landmark_id) in &self.circles {
                // |o + t d − c|² = r²  →  t² + 2 b t + k = 0 with b = d·(o − c), k = |o − c|² − r².
                let (ox, oy) = (origin.x - centre.x, origin.y - centre.y);
                let b = dx * ox + dy * oy;
                let k = ox * ox + oy * oy - radius_m * radius_m;
                let discriminant = b * b - k;
                if discriminant < 0.0 {
                    continue;
                }
                let t = if k <= 0.0 {
                    0.0
                } else {
                    -b - discriminant.sqrt()
                };
                if t >= 0.0 && t <= max_range_m && best.is_none_or(|hit| t < hit.distance_m) {
                    best = Some(RayHit {
                        distance_m: t,
                        landmark_id,
                    });
                }
            }
            best
        }
    }

    /// Half the angle a circle of `radius_m` subtends at `distance_m` [rad] (for test layouts).
    fn angular_half_width_rad(radius_m: f64, distance_m: f64) -> f64 {
        if distance_m <= radius_m {
            PI
        } else {
            (radius_m / distance_m).asin()
        }
    }

    fn noiseless(config: LidarConfig) -> LidarConfig {
        LidarConfig {
            beam_range_var: 0.0,
            ..config
        }
    }

    fn post(x: f64, y: f64, radius_m: f64) -> LandmarkConfig {
        LandmarkConfig {
            x,
            y,
            radius_m,
            range_var: 0.0,
            bearing_var: 0.0,
        }
    }

    fn caster_for(landmarks: &[LandmarkConfig]) -> CircleCaster {
        CircleCaster {
            circles: landmarks
                .iter()
                .enumerate()
                .map(|(i, l)| (l.centre(), l.radius_m, Some(i + 1)))
                .collect(),
        }
    }

    #[test]
    fn full_circle_beams_do_not_repeat_the_back_beam() {
        let lidar = Lidar::new(LidarConfig::default(), &[], 0);
        assert!((lidar.angle_increment_rad() - 1f64.to_radians()).abs() < 1e-15);
        assert!((lidar.beam_angle_rad(0) + PI).abs() < 1e-15);
        assert!((lidar.beam_angle_rad(180)).abs() < 1e-12);
        assert!((lidar.beam_angle_rad(359) - 179f64.to_radians()).abs() < 1e-12);
        let partial = Lidar::new(
            LidarConfig {
                fov_deg: 90.0,
                beams: 3,
                ..LidarConfig::default()
            },
            &[],
            0,
        );
        assert!((partial.beam_angle_rad(0) + PI / 4.0).abs() < 1e-15);
        assert!((partial.beam_angle_rad(2) - PI / 4.0).abs() < 1e-15);
        let single = Lidar::new(
            LidarConfig {
                fov_deg: 90.0,
                beams: 1,
                ..LidarConfig::default()
            },
            &[],
            0,
        );
        assert_eq!(single.beam_angle_rad(0), 0.0);
    }

    #[test]
    fn a_reading_of_a_post_right_beside_the_lidar_is_never_negative() {
        // Regression: the seed's 0.3 m range noise on a post 0.35 m away gave a negative
        // range (a spun-out robot against a post), which the run log then refused.
        let landmarks = [LandmarkConfig {
            range_var: 1.0,
            ..post(0.35, 0.0, 0.3)
        }];
        let mut lidar = Lidar::new(LidarConfig::default(), &landmarks, 3);
        let caster = caster_for(&landmarks);
        let mut floored = 0;
        for tick in 0..2000 {
            let scan = lidar.scan(Pose::new(0.0, 0.0, 0.0), &caster, tick, 0.0);
            for reading in &scan.observations {
                assert!(reading.range_m >= MIN_RANGE_M, "{reading:?}");
                floored += usize::from(reading.range_m == MIN_RANGE_M);
            }
        }
        assert!(floored > 100, "the noise did reach below zero: {floored}");
    }

    #[test]
    fn readings_are_measured_from_the_post_centre_with_the_offset() {
        // Robot at the origin facing +y, lidar 0.5 m ahead at (0, 0.5). Post at (3, 4.5):
        // 3 m to the right of the lidar and 4 m ahead → range 5, bearing atan2(-3, 4).
        let landmarks = [post(3.0, 4.5, 0.3)];
        let config = noiseless(LidarConfig {
            offset_m: 0.5,
            ..LidarConfig::default()
        });
        let mut lidar = Lidar::new(config, &landmarks, 0);
        let scan = lidar.scan(
            Pose::new(0.0, 0.0, PI / 2.0),
            &caster_for(&landmarks),
            7,
            0.035,
        );
        assert_eq!(scan.tick, 7);
        assert_eq!(scan.observations.len(), 1);
        let reading = scan.observations[0];
        assert_eq!(reading.landmark_id, 1);
        assert!((reading.range_m - 5.0).abs() < 1e-12);
        assert!((reading.bearing_rad - (-3.0f64).atan2(4.0)).abs() < 1e-12);
        // The beam nearest that bearing hits the surface, about 5 − 0.3 m away.
        let nearest =
            ((reading.bearing_rad - scan.angle_min_rad) / scan.angle_increment_rad).round();
        let range = scan.beams_m[nearest as usize];
        assert!(range > 4.69 && range < 4.75, "{range}");
    }

    #[test]
    fn occluded_far_and_out_of_view_posts_are_not_observed() {
        let landmarks = [
            post(10.0, 0.0, 0.5),  // 1: visible ahead
            post(20.0, 0.0, 0.5),  // 2: hidden behind 1
            post(0.0, 49.0, 0.2),  // 3: in range, to the left
            post(0.0, -51.0, 0.2), // 4: beyond 50 m
            post(-5.0, 0.0, 0.2),  // 5: behind
        ];
        let caster = caster_for(&landmarks);
        let mut lidar = Lidar::new(noiseless(LidarConfig::default()), &landmarks, 0);
        let ids: Vec<usize> = lidar
            .scan(Pose::default(), &caster, 0, 0.0)
            .observations
            .iter()
            .map(|r| r.landmark_id)
            .collect();
        assert_eq!(ids, vec![1, 3, 5]);
        let config = noiseless(LidarConfig {
            fov_deg: 180.0,
            beams: 181,
            ..LidarConfig::default()
        });
        let mut front_only = Lidar::new(config, &landmarks, 0);
        let ids: Vec<usize> = front_only
            .scan(Pose::default(), &caster, 0, 0.0)
            .observations
            .iter()
            .map(|r| r.landmark_id)
            .collect();
        assert_eq!(
            ids,
            vec![1, 3],
            "the post behind is outside a 180 degree view"
        );
    }

    #[test]
    fn a_post_between_two_beams_is_still_observed() {
        // 1 degree beams; a 5 cm post at bearing 0.5 degrees, 20 m out, subtends ±0.14 degrees.
        let bearing = 0.5f64.to_radians();
        let landmarks = [post(20.0 * bearing.cos(), 20.0 * bearing.sin(), 0.05)];
        assert!(angular_half_width_rad(0.05, 20.0) < 0.5f64.to_radians());
        let mut lidar = Lidar::new(noiseless(LidarConfig::default()), &landmarks, 0);
        let scan = lidar.scan(Pose::default(), &caster_for(&landmarks), 0, 0.0);
        assert!(
            scan.beams_m.iter().all(|r| r.is_infinite()),
            "no beam touches it"
        );
        assert_eq!(scan.observations.len(), 1);
        assert!((scan.observations[0].bearing_rad - bearing).abs() < 1e-12);
    }

    #[test]
    fn landmark_noise_does_not_depend_on_other_posts_visibility() {
        let visible = [post(10.0, 0.0, 0.2), post(0.0, 10.0, 0.2)];
        let far = [post(100.0, 0.0, 0.2), post(0.0, 10.0, 0.2)];
        let noisy = |l: &[LandmarkConfig]| -> Vec<LandmarkConfig> {
            l.iter()
                .map(|p| LandmarkConfig {
                    range_var: 0.01,
                    bearing_var: 0.25,
                    ..*p
                })
                .collect()
        };
        let (a, b) = (noisy(&visible), noisy(&far));
        let mut lidar_a = Lidar::new(LidarConfig::default(), &a, 9);
        let mut lidar_b = Lidar::new(LidarConfig::default(), &b, 9);
        for _ in 0..5 {
            let scan_a = lidar_a.scan(Pose::default(), &caster_for(&a), 0, 0.0);
            let scan_b = lidar_b.scan(Pose::default(), &caster_for(&b), 0, 0.0);
            assert_eq!(scan_a.observations.len(), 2);
            assert_eq!(scan_b.observations.len(), 1);
            assert_eq!(scan_a.observations[1], scan_b.observations[0]);
        }
    }
}
