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
        let parent = &mut self.parent;
        let mut joined = false;
        overlapping(&self.boxes, &mut self.order, layers, pad, |a, b| {
            let (ra, rb) = (root(parent, a), root(parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
                joined = true;
            }
        });
        joined
    }

    /// Joins the islands of rods `a` and `b`; whether they were apart.
    pub fn unite(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (root(&mut self.parent, a), root(&mut self.parent, b));
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb);
        }
        ra != rb
    }

    /// The island root of rod `i` (the lowest index in it).
    pub fn find(&mut self, i: usize) -> usize {
        root(&mut self.parent, i)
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

/// The union–find root of `i` in `parent` (halving the path).
fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Calls `f(a, b)` for every pair of `boxes` that overlap when inflated
/// by `pad` and whose `layers` interact, by sort and sweep on the
/// smallest x (`order` a buffer): O(n log n) plus the overlaps.
fn overlapping(
    boxes: &[[f64; 4]],
    order: &mut Vec<usize>,
    layers: &[CollisionLayers],
    pad: f64,
    mut f: impl FnMut(usize, usize),
) {
    order.clear();
    order.extend(0..boxes.len());
    order.sort_unstable_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
    for k in 0..order.len() {
        let a = order[k];
        for &b in &order[k + 1..] {
            let (ba, bb) = (boxes[a], boxes[b]);
            if bb[0] - pad > ba[1] + pad {
                break;
            }
            if bb[2] - pad > ba[3] + pad || ba[2] - pad > bb[3] + pad {
                continue;
            }
            if layers[a].interacts_with(&layers[b]) {
                f(a, b);
            }
        }
    }
}

/// Which pairs of rods are within the contact barrier's reach of each
/// other now (a node of one within the two rod radii plus the barrier's
/// reach of an edge of the other), found by a sweep over the rods' boxes
/// and, for the pairs whose boxes meet, over the nodes near the other
/// rod only. Buffers reused from call to call.
#[derive(Debug, Clone, Default)]
pub struct Touching {
    boxes: Vec<[f64; 4]>,
    layers: Vec<CollisionLayers>,
    order: Vec<usize>,
}

impl Touching {
    /// No rods yet.
    pub fn new() -> Touching {
        Touching::default()
    }

    /// The pairs `(a, b)`, `a < b`, sorted, of the `count` rods
    /// `sim(0..count)` that are within reach of each other and whose
    /// layers interact, into `out` (cleared first).
    pub fn pairs<'a>(
        &mut self,
        count: usize,
        sim: impl Fn(usize) -> &'a Simulation,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        self.boxes.clear();
        self.layers.clear();
        let mut radius: f64 = 0.0;
        for i in 0..count {
            let s = sim(i);
            self.boxes.push(bounds(&s.state.positions));
            self.layers.push(s.rod.layers());
            radius = radius.max(s.rod.material().rod_radius);
        }
        overlapping(
            &self.boxes,
            &mut self.order,
            &self.layers,
            pad_for_radius(radius),
            |a, b| {
                if within_reach(sim(a), sim(b)) {
                    out.push((a.min(b), a.max(b)));
                }
            },
        );
        out.sort_unstable();
    }
}

/// Whether rods `a` and `b` are within the contact barrier's reach of
/// each other: a node of one closer than the two rod radii plus the
/// barrier's reach to an edge of the other. Only the nodes within that
/// range of the other rod's box are tested, each against the edges whose
/// boxes come within range.
pub fn within_reach(a: &Simulation, b: &Simulation) -> bool {
    let (ra, rb) = (a.rod.material().rod_radius, b.rod.material().rod_radius);
    let range = ra + rb + REACH_PER_RADIUS * ra.min(rb);
    let near = |x: &[Vec2], y: &[Vec2], closed: bool| {
        let [x0, x1, y0, y1] = bounds(y);
        let edges = if closed {
            y.len()
        } else {
            y.len().saturating_sub(1)
        };
        x.iter()
            .filter(|p| p.x > x0 - range && p.x < x1 + range && p.y > y0 - range && p.y < y1 + range)
            .any(|&p| {
                (0..edges).any(|e| {
                    let (u, v) = (y[e], y[(e + 1) % y.len()]);
                    p.x > u.x.min(v.x) - range
                        && p.x < u.x.max(v.x) + range
                        && p.y > u.y.min(v.y) - range
                        && p.y < u.y.max(v.y) + range
                        && crate::terms::barrier::distance(p, u, v) < range
                })
            })
    };
    let (xa, xb) = (&a.state.positions, &b.state.positions);
    near(xa, xb, b.rod.is_closed()) || near(xb, xa, a.rod.is_closed())
}
