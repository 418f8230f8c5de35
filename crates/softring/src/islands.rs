//! Which rods may touch one another over an advance (DESIGN §11): each
//! rod's box over its nodes, predicted by velocity and gravity or swept by
//! its accepted steps, and the islands of rods whose boxes, inflated by
//! half the contact range, overlap (sort and sweep on the smallest x, then
//! union–find). Used by [`World`](crate::World) and by a host that steps
//! rods itself (the Bevy plugin).

use crate::advance::Simulation;
use crate::math::Vec2;
use crate::pairs::REACH_PER_RADIUS;
use crate::rod::CollisionLayers;

/// Boxes and islands of a set of rods, reusable from advance to advance.
#[derive(Debug, Clone, Default)]
pub struct Islands {
    /// Union–find parents.
    parent: Vec<usize>,
    /// Per rod, `[min x, max x, min y, max y]`.
    boxes: Vec<[f64; 4]>,
    order: Vec<usize>,
    /// Per rod, its island's root at the last grouping.
    roots: Vec<usize>,
    /// Rod indices grouped by island, and where each island begins.
    members: Vec<usize>,
    starts: Vec<usize>,
}

/// Half the largest centre-line distance at which two of `sims` can touch
/// through the barrier, m: the pad of their boxes.
pub fn contact_pad<'a>(sims: impl IntoIterator<Item = &'a Simulation>) -> f64 {
    let radius = sims
        .into_iter()
        .map(|s| s.rod.material().rod_radius)
        .fold(0.0, f64::max);
    pad_for_radius(radius)
}

/// The pad of boxes of rods whose largest radius is `radius`, m.
pub fn pad_for_radius(radius: f64) -> f64 {
    0.5 * (2.0 + REACH_PER_RADIUS) * radius
}

/// The bounds `[min x, max x, min y, max y]` of `points`.
pub fn bounds(points: &[Vec2]) -> [f64; 4] {
    grow(
        [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
        points,
    )
}

/// `b` grown to hold `points`.
pub fn grow(mut b: [f64; 4], points: &[Vec2]) -> [f64; 4] {
    for p in points {
        b = [b[0].min(p.x), b[1].max(p.x), b[2].min(p.y), b[3].max(p.y)];
    }
    b
}

impl Islands {
    /// No rods yet.
    pub fn new() -> Islands {
        Islands::default()
    }

    /// Every rod of `sims` alone, its box its nodes now and continued by
    /// velocity and gravity over `duration`.
    pub fn predict<'a>(&mut self, sims: impl IntoIterator<Item = &'a Simulation>, duration: f64) {
        self.clear();
        for sim in sims {
            self.push(sim, duration);
        }
    }

    /// No rods.
    pub fn clear(&mut self) {
        self.boxes.clear();
        self.parent.clear();
    }

    /// One more rod, alone, its box predicted over `duration` (see
    /// [`Islands::predict`]).
    pub fn push(&mut self, sim: &Simulation, duration: f64) {
        let g = sim.env.gravity;
        let mut b = bounds(&sim.state.positions);
        for (x, v) in sim.state.positions.iter().zip(&sim.state.velocities) {
            let e = x + duration * v + 0.5 * duration * duration * g;
            b = grow(b, std::slice::from_ref(&e));
        }
        self.parent.push(self.boxes.len());
        self.boxes.push(b);
    }

    /// Rod `i`'s box set to hold `points` only.
    pub fn reset_box(&mut self, i: usize, points: &[Vec2]) {
        self.boxes[i] = bounds(points);
    }

    /// Rod `i`'s box set to `b` (`[min x, max x, min y, max y]`).
    pub fn set_box(&mut self, i: usize, b: [f64; 4]) {
        self.boxes[i] = b;
    }

    /// Rod `i`'s box grown to hold `points`.
    pub fn grow_box(&mut self, i: usize, points: &[Vec2]) {
        self.boxes[i] = grow(self.boxes[i], points);
    }

    /// Joins the islands of rods whose boxes, inflated by `pad`, overlap
    /// and whose `layers` interact. Returns whether two islands were
    /// joined.
    pub fn join(&mut self, layers: &[CollisionLayers], pad: f64) -> bool {
        self.order.clear();
        self.order.extend(0..self.boxes.len());
        let boxes = &self.boxes;
        self.order
            .sort_unstable_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
        let mut joined = false;
        for k in 0..self.order.len() {
            let a = self.order[k];
            for l in k + 1..self.order.len() {
                let b = self.order[l];
                let (ba, bb) = (self.boxes[a], self.boxes[b]);
                if bb[0] - pad > ba[1] + pad {
                    break;
                }
                if bb[2] - pad > ba[3] + pad || ba[2] - pad > bb[3] + pad {
                    continue;
                }
                if !layers[a].interacts_with(&layers[b]) {
                    continue;
                }
                let (ra, rb) = (self.find(a), self.find(b));
                if ra != rb {
                    self.parent[ra.max(rb)] = ra.min(rb);
                    joined = true;
                }
            }
        }
        joined
    }

    /// The island root of rod `i` (the lowest index in it).
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Groups the rods by island (members in index order; islands in the
    /// order of their lowest member).
    pub fn group(&mut self) {
        let count = self.boxes.len();
        self.roots.clear();
        for i in 0..count {
            let root = self.find(i);
            self.roots.push(root);
        }
        self.members.clear();
        self.members.extend(0..count);
        let roots = &self.roots;
        self.members.sort_by_key(|&i| (roots[i], i));
        self.starts.clear();
        for (p, &i) in self.members.iter().enumerate() {
            if p == 0 || roots[self.members[p - 1]] != roots[i] {
                self.starts.push(p);
            }
        }
        self.starts.push(count);
    }

    /// How many islands the last grouping found.
    pub fn count(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// The members of island `k` of the last grouping.
    pub fn island(&self, k: usize) -> &[usize] {
        &self.members[self.starts[k]..self.starts[k + 1]]
    }

    /// Per rod, its island's root at the last grouping.
    pub fn roots(&self) -> &[usize] {
        &self.roots
    }

    /// The members of island `k` and every rod's box, apart.
    pub(crate) fn split(&mut self, k: usize) -> (&[usize], &mut [[f64; 4]]) {
        (&self.members[self.starts[k]..self.starts[k + 1]], &mut self.boxes)
    }
}
