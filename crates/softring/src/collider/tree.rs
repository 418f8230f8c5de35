//! A bounding-box tree over a chain's edges: a query visits the edges whose
//! boxes can still hold a closer point than the best found, O(log n) for
//! terrain of n segments instead of O(n).

use super::shape::Aabb;
use crate::math::Vec2;

/// Edges per leaf.
const LEAF: usize = 4;

/// Deepest stack a query needs: a median split halves the edges at every
/// level, so 2⁶⁰ edges would still fit.
const DEPTH: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    bounds: Aabb,
    /// A leaf's edges are `order[first..first + count]`; an inner node
    /// (count 0) has its left child next to it and its right at `right`.
    first: u32,
    count: u32,
    right: u32,
}

/// The tree, nodes in depth-first order.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EdgeTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl EdgeTree {
    /// A tree over edges with these boxes.
    pub(crate) fn build(boxes: &[Aabb]) -> EdgeTree {
        let mut tree = EdgeTree {
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF + 1),
            order: (0..boxes.len() as u32).collect(),
        };
        tree.split(boxes, 0, boxes.len());
        tree
    }

    fn split(&mut self, boxes: &[Aabb], lo: usize, hi: usize) {
        let bounds = self.order[lo + 1..hi]
            .iter()
            .fold(boxes[self.order[lo] as usize], |b, &e| b.union(boxes[e as usize]));
        let at = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            first: lo as u32,
            count: (hi - lo) as u32,
            right: 0,
        });
        if hi - lo <= LEAF {
            return;
        }
        let axis = if bounds.max.x - bounds.min.x >= bounds.max.y - bounds.min.y {
            0
        } else {
            1
        };
        let centre = |e: &u32| {
            let b = &boxes[*e as usize];
            b.min[axis] + b.max[axis]
        };
        let mid = (lo + hi) / 2;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |a, b| centre(a).total_cmp(&centre(b)));
        self.nodes[at].count = 0;
        self.split(boxes, lo, mid);
        self.nodes[at].right = self.nodes.len() as u32;
        self.split(boxes, mid, hi);
    }

    /// The box of every edge.
    pub(crate) fn bounds(&self) -> Aabb {
        self.nodes[0].bounds
    }

    /// Calls `visit(e, best)` for the edges that may lie closer to `p` than
    /// `best`, the distance `visit` returns (it keeps the best edge itself);
    /// nearer boxes first.
    pub(crate) fn nearest(&self, p: Vec2, mut best: f64, mut visit: impl FnMut(usize) -> f64) {
        let mut stack = [0u32; DEPTH];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if node.bounds.distance(p) >= best {
                continue;
            }
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                for &e in &self.order[first..first + count] {
                    best = best.min(visit(e as usize));
                }
                continue;
            }
            let (left, right) = (stack[top] + 1, node.right);
            let (dl, dr) = (
                self.nodes[left as usize].bounds.distance(p),
                self.nodes[right as usize].bounds.distance(p),
            );
            // The nearer child on top, so it is searched first.
            let (far, near) = if dl <= dr { (right, left) } else { (left, right) };
            if top + 2 <= DEPTH {
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
    }
}
