//! A bounding-box tree over items with boxes (a chain's edges, a level's
//! colliders): a nearest-point query visits the items whose boxes can
//! still hold a closer point than the best found, an overlap query the
//! items whose boxes meet a region; O(log n) for n items of a spread-out
//! level or terrain instead of O(n).

use super::shape::Aabb;
use crate::math::Vec2;

/// Items per leaf.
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

/// A bounding-box tree (median splits along the longer side), nodes in
/// depth-first order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl BoxTree {
    /// A tree over items with these boxes (item `i` has `boxes[i]`).
    pub fn build(boxes: &[Aabb]) -> BoxTree {
        let mut tree = BoxTree::default();
        tree.rebuild(boxes);
        tree
    }

    /// The tree rebuilt over `boxes`, its buffers reused.
    pub fn rebuild(&mut self, boxes: &[Aabb]) {
        self.nodes.clear();
        self.order.clear();
        self.order.extend(0..boxes.len() as u32);
        if !boxes.is_empty() {
            self.split(boxes, 0, boxes.len());
        }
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

    /// The box of every item (a point at the origin for no items).
    pub fn bounds(&self) -> Aabb {
        self.nodes
            .first()
            .map_or(Aabb::point(Vec2::zeros()), |n| n.bounds)
    }

    /// Calls `visit(i)` for every item whose box overlaps `region`
    /// (`boxes` those the tree was built over).
    pub fn overlapping(&self, boxes: &[Aabb], region: &Aabb, mut visit: impl FnMut(usize)) {
        self.leaves(region, |items| {
            for &i in items {
                if boxes[i as usize].overlaps(region) {
                    visit(i as usize);
                }
            }
            false
        });
    }

    /// Whether a leaf's box (the union of a few items' boxes) overlaps
    /// `region`: false means no item's box does.
    pub fn may_overlap(&self, region: &Aabb) -> bool {
        self.leaves(region, |_| true)
    }

    /// Calls `leaf(items)` for every leaf whose box overlaps `region`
    /// until it returns true; whether one did.
    fn leaves(&self, region: &Aabb, mut leaf: impl FnMut(&[u32]) -> bool) -> bool {
        let mut stack = [0u32; DEPTH];
        let mut top = usize::from(!self.nodes.is_empty());
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if !node.bounds.overlaps(region) {
                continue;
            }
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                if leaf(&self.order[first..first + count]) {
                    return true;
                }
            } else if top + 2 <= DEPTH {
                stack[top] += 1;
                stack[top + 1] = node.right;
                top += 2;
            }
        }
        false
    }

    /// Calls `visit(i, best)` for the items that may lie closer to `p` than
    /// `best`, the distance `visit` returns (it keeps the best item itself);
    /// nearer boxes first.
    pub fn nearest(&self, p: Vec2, mut best: f64, mut visit: impl FnMut(usize) -> f64) {
        let mut stack = [0u32; DEPTH];
        let mut top = usize::from(!self.nodes.is_empty());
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

#[cfg(test)]
mod tests {
    use super::*;

    /// 500 boxes of many sizes spread over a field: every region's query
    /// lists exactly the boxes a test of each one finds, once each.
    #[test]
    fn an_overlap_query_finds_exactly_the_overlapping_boxes() {
        let mut seed = 12345u64;
        // In [0, 1).
        let mut next = || 0.5 * (crate::math::noise(&mut seed) + 1.0);
        let boxes: Vec<Aabb> = (0..500)
            .map(|_| {
                let c = Vec2::new(100.0 * next(), 20.0 * next());
                let h = Vec2::new(3.0 * next() * next(), 0.5 * next());
                Aabb {
                    min: c - h,
                    max: c + h,
                }
            })
            .collect();
        let tree = BoxTree::build(&boxes);
        let mut found = Vec::new();
        for _ in 0..200 {
            let c = Vec2::new(110.0 * next() - 5.0, 24.0 * next() - 2.0);
            let h = Vec2::new(5.0 * next(), 2.0 * next());
            let region = Aabb {
                min: c - h,
                max: c + h,
            };
            found.clear();
            tree.overlapping(&boxes, &region, |i| found.push(i));
            found.sort_unstable();
            let expected: Vec<usize> = (0..boxes.len()).filter(|&i| boxes[i].overlaps(&region)).collect();
            assert_eq!(found, expected);
        }
        for _ in 0..200 {
            let c = Vec2::new(110.0 * next() - 5.0, 24.0 * next() - 2.0);
            let region = Aabb {
                min: c,
                max: c + Vec2::new(0.3, 0.1),
            };
            let any = boxes.iter().any(|b| b.overlaps(&region));
            // Conservative: never false where a box overlaps.
            assert!(!any || tree.may_overlap(&region));
        }
        let mut none = 0;
        BoxTree::build(&[]).overlapping(&[], &Aabb::everything(), |_| none += 1);
        assert_eq!(none, 0);
    }
}
