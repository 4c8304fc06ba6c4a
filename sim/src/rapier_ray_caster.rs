//! The lidar's rays cast through rapier's query pipeline (parry2d's ray casts against the
//! broad-phase BVH): the first collider hit, and the landmark it is, from the collider's
//! `user_data` (a post's landmark id, 0 for walls).

use geometry::Point;
use rapier2d::prelude::{QueryPipeline, Ray, Vector};

use crate::lidar::{RayCaster, RayHit};

/// Rapier's query pipeline as the lidar's [`RayCaster`] (the robot is filtered out).
pub(crate) struct RapierRayCaster<'a> {
    pub(crate) query: QueryPipeline<'a>,
}

impl RayCaster for RapierRayCaster<'_> {
    fn cast_ray(&self, origin: Point, direction_rad: f64, max_range_m: f64) -> Option<RayHit> {
        let (sin, cos) = direction_rad.sin_cos();
        let ray = Ray::new(
            Vector::new(origin.x as f32, origin.y as f32),
            Vector::new(cos as f32, sin as f32),
        );
        let (handle, distance) = self.query.cast_ray(&ray, max_range_m as f32, true)?;
        let user_data = self
            .query
            .colliders
            .get(handle)
            .map_or(0, |collider| collider.user_data);
        Some(RayHit {
            distance_m: f64::from(distance),
            landmark_id: (user_data > 0).then_some(user_data as usize),
        })
    }
}
