//! The broad phase of one rod's step: where every collider is at the
//! step's start and end, and which of them the rod can reach (their swept
//! boxes overlap the rod's). The narrow phase (the point queries and the
//! swept impact test) runs only on those.

use super::{Aabb, Placement, Surface};
use crate::math::Vec2;

/// A node's contact frame with a surface at the start of a step: the
/// outward normal at the closest point, the surface's velocity there (the
/// chord velocity of that material point over the step, so that a node
/// moving with it ends where the point does, also on a turning collider)
/// and the node's signed distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// Outward unit normal.
    pub normal: Vec2,
    /// The surface's velocity at the closest point, m/s.
    pub velocity: Vec2,
    /// Signed distance of the node, m.
    pub distance: f64,
}

impl Default for Touch {
    fn default() -> Self {
        Touch {
            normal: Vec2::y(),
            velocity: Vec2::zeros(),
            distance: 0.0,
        }
    }
}

/// The colliders one rod may touch over one step. Its buffers are reused
/// from step to step, so a steady-state step allocates nothing.
#[derive(Debug, Clone)]
pub struct Nearby {
    /// Each surface's placement at the step's start.
    pub start: Vec<Placement>,
    /// Each surface's placement at the step's end.
    pub end: Vec<Placement>,
    /// How far the rod keeps its centre line from thin surfaces (its
    /// radius), m.
    pub skin: f64,
    /// The step, s.
    pub dt: f64,
    candidates: Vec<usize>,
    bounds: Aabb,
    /// Each half-plane's boundary point and normal in the world at the
    /// step's start and end (`None` for other shapes): the impact test of
    /// the usual flat ground is then two dot products.
    planes: Vec<Option<[(Vec2, Vec2); 2]>>,
}

impl Default for Nearby {
    fn default() -> Self {
        Nearby {
            start: Vec::new(),
            end: Vec::new(),
            skin: 0.0,
            dt: 0.0,
            candidates: Vec::new(),
            bounds: Aabb::point(Vec2::zeros()),
            planes: Vec::new(),
        }
    }
}

impl Nearby {
    /// Places every surface at the step from `time` to `time + dt` and
    /// gathers those whose swept box meets `region` (the rod's, over the
    /// step as predicted).
    pub fn prepare(&mut self, surfaces: &[Surface], time: f64, dt: f64, skin: f64, region: Aabb) {
        (self.skin, self.dt) = (skin, dt);
        self.start.clear();
        self.end.clear();
        self.planes.clear();
        for s in surfaces {
            let start = s.placement(time);
            let end = if s.is_kinematic() {
                s.placement(time + dt)
            } else {
                start
            };
            self.start.push(start);
            self.end.push(end);
            self.planes.push(match s.shape {
                super::Shape::HalfPlane { point, normal } => {
                    let world = |at: &Placement| {
                        (
                            at.position + at.to_world_vector(point),
                            at.to_world_vector(normal),
                        )
                    };
                    Some([world(&start), world(&end)])
                }
                _ => None,
            });
        }
        self.gather(surfaces, region);
    }

    /// Gathers again if the rod's `region` has left the box the candidates
    /// were gathered for.
    pub fn cover(&mut self, surfaces: &[Surface], region: Aabb) {
        if !self.bounds.contains(&region) {
            self.gather(surfaces, region);
        }
    }

    fn gather(&mut self, surfaces: &[Surface], region: Aabb) {
        // Some slack, so that a rod moving on a little does not gather
        // again in every round.
        let size = (region.max - region.min).norm();
        self.bounds = region.inflated(0.25 * size + 2.0 * self.skin);
        self.candidates.clear();
        for (k, s) in surfaces.iter().enumerate() {
            if s.swept_bounds(&self.start[k], &self.end[k], self.skin)
                .overlaps(&self.bounds)
            {
                self.candidates.push(k);
            }
        }
    }

    /// The surfaces gathered.
    pub fn candidates(&self) -> &[usize] {
        &self.candidates
    }

    /// The surface a node moving from `x0` to `x1` over the step touches
    /// first, with the fraction of the step at which it does (see
    /// [`Surface::impact`]).
    #[inline]
    pub fn first_hit(&self, surfaces: &[Surface], x0: Vec2, x1: Vec2) -> Option<(usize, f64)> {
        let mut first: Option<(usize, f64)> = None;
        for &k in &self.candidates {
            let hit = match &self.planes[k] {
                // Surface::impact's half-plane case, in the world frame.
                &Some([(p0, n0), (p1, n1)]) => {
                    let d1 = n1.dot(&(x1 - p1));
                    if d1 > 0.0 {
                        continue;
                    }
                    let d0 = n0.dot(&(x0 - p0));
                    Some(if d0 <= 0.0 { 0.0 } else { d0 / (d0 - d1) })
                }
                None => surfaces[k].impact(&self.start[k], &self.end[k], x0, x1, self.skin),
            };
            if let Some(t) = hit
                && first.is_none_or(|(_, f)| t < f)
            {
                first = Some((k, t));
            }
        }
        first
    }

    /// The contact frame of a node at `x` (step start) with surface `k`.
    #[inline]
    pub fn touch(&self, surfaces: &[Surface], k: usize, x: Vec2) -> Touch {
        let at = &self.start[k];
        let probe = surfaces[k].probe(at, x, self.skin);
        let velocity = if at.angular_velocity == 0.0 {
            at.velocity
        } else {
            let end = &self.end[k];
            let moved = end.position + end.to_world_vector(at.to_local(probe.point));
            (moved - probe.point) / self.dt
        };
        Touch {
            normal: probe.normal,
            velocity,
            distance: probe.distance,
        }
    }

    /// The signed distance of `x` from surface `k` at the step's end.
    #[inline]
    pub fn end_distance(&self, surfaces: &[Surface], k: usize, x: Vec2) -> f64 {
        surfaces[k].probe(&self.end[k], x, self.skin).distance
    }
}
