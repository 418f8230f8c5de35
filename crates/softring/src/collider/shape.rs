//! The geometry of rigid colliders in their own local frame (DESIGN §11):
//! for a point, the signed distance to the shape, the outward normal and
//! the closest point; the shape's bounding box. Everything is closed form:
//! circles, boxes and chains of segments (segments, polylines, capsules,
//! polygons). A chain's edges sit in a bounding-box tree, so a query
//! visits O(log n) of them.

use super::tree::BoxTree;
use crate::error::{BuildError, finite, positive};
use crate::math::{Vec2, cross, perp, polygon_area};
use std::sync::Arc;

/// A length below which a distance counts as zero, relative to the shape's
/// size: a node lying on a surface (as every landed node does, to
/// rounding) takes the face's normal, not the direction of rounding noise.
const ON_SURFACE: f64 = 1e-9;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec2,
    /// Upper corner.
    pub max: Vec2,
}

impl Aabb {
    /// The box of one point.
    pub fn point(p: Vec2) -> Aabb {
        Aabb { min: p, max: p }
    }

    /// Unbounded.
    pub fn everything() -> Aabb {
        Aabb {
            min: Vec2::repeat(f64::NEG_INFINITY),
            max: Vec2::repeat(f64::INFINITY),
        }
    }

    /// Grown to hold `p`.
    pub fn with(self, p: Vec2) -> Aabb {
        Aabb {
            min: self.min.inf(&p),
            max: self.max.sup(&p),
        }
    }

    /// Grown by `r` on every side.
    pub fn inflated(self, r: f64) -> Aabb {
        Aabb {
            min: self.min - Vec2::repeat(r),
            max: self.max + Vec2::repeat(r),
        }
    }

    /// The smallest box holding both.
    pub fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.inf(&other.min),
            max: self.max.sup(&other.max),
        }
    }

    /// Whether the boxes overlap (touching counts).
    pub fn overlaps(&self, other: &Aabb) -> bool {
        self.min.x <= other.max.x
            && other.min.x <= self.max.x
            && self.min.y <= other.max.y
            && other.min.y <= self.max.y
    }

    /// Whether `other` lies inside this box.
    pub fn contains(&self, other: &Aabb) -> bool {
        self.min.x <= other.min.x
            && self.min.y <= other.min.y
            && other.max.x <= self.max.x
            && other.max.y <= self.max.y
    }

    /// The distance from `p` to the box (0 inside).
    pub fn distance(&self, p: Vec2) -> f64 {
        let d = (self.min - p).sup(&(p - self.max)).sup(&Vec2::zeros());
        d.norm()
    }
}

/// A chain of segments through `points`, open or closed (closed chains are
/// stored counter-clockwise), with a bounding-box tree over its edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    points: Arc<[Vec2]>,
    closed: bool,
    tree: Arc<BoxTree>,
    /// The length below which a distance counts as zero.
    tiny: f64,
}

impl Chain {
    /// A chain through `points` (at least 2, closed at least 3), with no
    /// zero-length edge; a closed one must not cross itself, and is turned
    /// counter-clockwise.
    pub fn new(points: &[Vec2], closed: bool) -> Result<Chain, BuildError> {
        let need = if closed { 3 } else { 2 };
        if points.len() < need {
            return Err(BuildError::TooFewPoints {
                got: points.len(),
                need,
            });
        }
        for (i, p) in points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(BuildError::NonFinitePosition { node: i });
            }
        }
        let edges = if closed { points.len() } else { points.len() - 1 };
        let scale = points.iter().fold(0.0_f64, |m, p| m.max(p.norm())).max(1.0);
        for e in 0..edges {
            let length = (points[(e + 1) % points.len()] - points[e]).norm();
            if !(length > 1e-12 * scale) {
                return Err(BuildError::DegenerateEdge { edge: e, length });
            }
        }
        let mut owned: Vec<Vec2> = points.to_vec();
        if closed {
            let mut order = Vec::new();
            if let Some((first, second)) = crate::math::first_crossing(&owned, &mut order) {
                return Err(BuildError::SelfCrossing { first, second });
            }
            if polygon_area(&owned) < 0.0 {
                owned.reverse();
            }
        }
        let boxes: Vec<Aabb> = (0..edges)
            .map(|e| Aabb::point(owned[e]).with(owned[(e + 1) % owned.len()]))
            .collect();
        let tree = BoxTree::build(&boxes);
        let b = tree.bounds();
        let tiny = ON_SURFACE * (b.max - b.min).norm().max(1e-3);
        Ok(Chain {
            points: owned.into(),
            closed,
            tree: Arc::new(tree),
            tiny,
        })
    }

    /// The points (counter-clockwise if closed).
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Whether the last point joins the first.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    fn edges(&self) -> usize {
        if self.closed {
            self.points.len()
        } else {
            self.points.len() - 1
        }
    }

    fn edge(&self, e: usize) -> (Vec2, Vec2) {
        (self.points[e], self.points[(e + 1) % self.points.len()])
    }

    /// The bounding box of the points.
    pub fn bounds(&self) -> Aabb {
        self.tree.bounds()
    }

    /// The closest point of the chain to `p`: its distance, the point, and
    /// the feature it lies on.
    fn closest(&self, p: Vec2) -> (f64, Vec2, Feature) {
        let mut best = (f64::INFINITY, p, Feature::Edge(0), usize::MAX);
        let n = self.points.len();
        self.tree.nearest(p, f64::INFINITY, |e| {
            let (a, b) = self.edge(e);
            let ab = b - a;
            let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            let c = a + t * ab;
            let d = (p - c).norm();
            // Ties go to the lower edge, so the answer does not depend on
            // the order the tree visits them in.
            if d < best.0 || (d == best.0 && e < best.3) {
                let feature = if t <= 0.0 {
                    Feature::Vertex(e)
                } else if t >= 1.0 {
                    Feature::Vertex((e + 1) % n)
                } else {
                    Feature::Edge(e)
                };
                best = (d, c, feature, e);
            }
            best.0
        });
        (best.0, best.1, best.2)
    }

    /// The outward normal of edge e of a counter-clockwise closed chain (the
    /// left normal of an open chain's edge).
    fn edge_normal(&self, e: usize, outward: bool) -> Vec2 {
        let (a, b) = self.edge(e);
        let n = perp(b - a).normalize();
        if outward { -n } else { n }
    }

    /// The pseudo-normal at vertex v of a closed chain: the sum of its two
    /// edges' outward normals (its sign test is exact, Bærentzen–Aanæs).
    fn vertex_normal(&self, v: usize) -> Vec2 {
        let n = self.points.len();
        (self.edge_normal((v + n - 1) % n, true) + self.edge_normal(v, true)).normalize()
    }

    /// A solid polygon's signed distance, normal and closest point.
    fn probe_solid(&self, p: Vec2) -> Probe {
        let (d, c, feature) = self.closest(p);
        let (sign, face) = match feature {
            Feature::Edge(e) => {
                let n = self.edge_normal(e, true);
                (if n.dot(&(p - c)) < 0.0 { -1.0 } else { 1.0 }, n)
            }
            Feature::Vertex(v) => {
                let n = self.vertex_normal(v);
                (if n.dot(&(p - c)) < 0.0 { -1.0 } else { 1.0 }, n)
            }
        };
        let normal = match feature {
            Feature::Vertex(_) if d > self.tiny => sign * (p - c) / d,
            _ => face,
        };
        Probe {
            distance: sign * d,
            normal,
            point: c,
        }
    }

    /// An open chain thickened by `radius`: distance minus the radius.
    fn probe_thick(&self, p: Vec2, radius: f64) -> Probe {
        let (d, c, feature) = self.closest(p);
        let normal = if d > self.tiny {
            (p - c) / d
        } else {
            let e = match feature {
                Feature::Edge(e) | Feature::Vertex(e) => e.min(self.edges() - 1),
            };
            self.edge_normal(e, false)
        };
        Probe {
            distance: d - radius,
            normal,
            point: c,
        }
    }

    /// Whether the closed chain is convex (every turn left, by more than
    /// rounding).
    fn convex(&self) -> Result<(), BuildError> {
        let n = self.points.len();
        for v in 0..n {
            let (a, b, c) = (
                self.points[(v + n - 1) % n],
                self.points[v],
                self.points[(v + 1) % n],
            );
            if cross(b - a, c - b) <= 1e-12 * (b - a).norm() * (c - b).norm() {
                return Err(BuildError::NotConvex { vertex: v });
            }
        }
        Ok(())
    }
}

/// Which feature of a chain a closest point lies on.
#[derive(Debug, Clone, Copy)]
enum Feature {
    Edge(usize),
    Vertex(usize),
}

/// The answer of a point query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// Signed distance from the surface, m: negative inside a solid shape;
    /// for a thin one (segment, open polyline), the distance minus the skin.
    pub distance: f64,
    /// Outward unit normal (the signed distance's gradient).
    pub normal: Vec2,
    /// The closest point of the shape.
    pub point: Vec2,
}

/// The geometry of a collider, in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// The half-plane `n·(x − point) ≤ 0` is solid; `normal` is unit length
    /// and points out of it.
    HalfPlane {
        /// A point on the boundary, m.
        point: Vec2,
        /// Outward unit normal.
        normal: Vec2,
    },
    /// A disc about the origin.
    Circle {
        /// Radius, m.
        radius: f64,
    },
    /// The points within `radius` of the segment a–b.
    Capsule {
        /// One end of the core segment, m.
        a: Vec2,
        /// The other end.
        b: Vec2,
        /// Radius, m.
        radius: f64,
    },
    /// A rectangle centred on the origin.
    Box {
        /// Half the width and half the height, m.
        half_extents: Vec2,
    },
    /// A thin chain (a segment when it has two points; open terrain), or a
    /// solid polygon when closed (convex or not).
    Polyline(Chain),
    /// A solid convex polygon (a closed [`Chain`] checked convex).
    ConvexPolygon(Chain),
}

impl Shape {
    /// A thin segment a–b.
    pub fn segment(a: Vec2, b: Vec2) -> Result<Shape, BuildError> {
        Ok(Shape::Polyline(Chain::new(&[a, b], false)?))
    }

    /// A polyline, open (thin) or closed (a solid polygon).
    pub fn polyline(points: &[Vec2], closed: bool) -> Result<Shape, BuildError> {
        Ok(Shape::Polyline(Chain::new(points, closed)?))
    }

    /// A convex polygon (either orientation).
    pub fn convex_polygon(points: &[Vec2]) -> Result<Shape, BuildError> {
        let chain = Chain::new(points, true)?;
        chain.convex()?;
        Ok(Shape::ConvexPolygon(chain))
    }

    /// A disc.
    pub fn circle(radius: f64) -> Result<Shape, BuildError> {
        positive("radius", radius)?;
        Ok(Shape::Circle { radius })
    }

    /// A capsule (a segment a–b thickened by `radius`; a = b is a disc).
    pub fn capsule(a: Vec2, b: Vec2, radius: f64) -> Result<Shape, BuildError> {
        for (field, v) in [("a.x", a.x), ("a.y", a.y), ("b.x", b.x), ("b.y", b.y)] {
            finite(field, v)?;
        }
        positive("radius", radius)?;
        Ok(Shape::Capsule { a, b, radius })
    }

    /// A box of the given half extents.
    pub fn cuboid(half_extents: Vec2) -> Result<Shape, BuildError> {
        positive("half_extents.x", half_extents.x)?;
        positive("half_extents.y", half_extents.y)?;
        Ok(Shape::Box { half_extents })
    }

    /// Whether the shape has no inside (a segment or an open polyline):
    /// a rod then keeps its centre line `skin` (its own radius) away.
    pub fn is_thin(&self) -> bool {
        matches!(self, Shape::Polyline(c) if !c.is_closed())
    }

    /// Whether a path from `p0` to `p1` (local frame) may come within
    /// `skin` of a thin shape (false: it cannot; always true for shapes
    /// with an inside).
    pub fn may_reach(&self, p0: Vec2, p1: Vec2, skin: f64) -> bool {
        match self {
            Shape::Polyline(c) if !c.is_closed() => {
                c.tree.may_overlap(&Aabb::point(p0).with(p1).inflated(skin))
            }
            _ => true,
        }
    }

    /// The point query at `p` (local frame); `skin` thickens thin shapes.
    #[inline]
    pub fn probe(&self, p: Vec2, skin: f64) -> Probe {
        match self {
            Shape::HalfPlane { point, normal } => {
                let distance = normal.dot(&(p - point));
                Probe {
                    distance,
                    normal: *normal,
                    point: p - distance * normal,
                }
            }
            Shape::Circle { radius } => {
                let r = p.norm();
                let normal = if r > ON_SURFACE * radius { p / r } else { Vec2::y() };
                Probe {
                    distance: r - radius,
                    normal,
                    point: *radius * normal,
                }
            }
            Shape::Capsule { a, b, radius } => {
                let ab = b - a;
                let len2 = ab.norm_squared();
                let t = if len2 > 0.0 {
                    ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let c = a + t * ab;
                let r = (p - c).norm();
                let normal = if r > ON_SURFACE * radius {
                    (p - c) / r
                } else if len2 > 0.0 {
                    perp(ab).normalize()
                } else {
                    Vec2::y()
                };
                Probe {
                    distance: r - radius,
                    normal,
                    point: c + *radius * normal,
                }
            }
            Shape::Box { half_extents: h } => probe_box(*h, p),
            Shape::Polyline(chain) if chain.is_closed() => chain.probe_solid(p),
            Shape::Polyline(chain) => chain.probe_thick(p, skin),
            Shape::ConvexPolygon(chain) => chain.probe_solid(p),
        }
    }

    /// The world box of the shape placed at `at` (its local box's corners
    /// placed; unbounded for a half-plane).
    pub fn bounds_at(&self, at: &crate::collider::Placement) -> Aabb {
        let local = self.bounds();
        if local.min.x == f64::NEG_INFINITY {
            return Aabb::everything();
        }
        let corners = [
            local.min,
            local.max,
            Vec2::new(local.min.x, local.max.y),
            Vec2::new(local.max.x, local.min.y),
        ];
        corners[1..].iter().fold(
            Aabb::point(at.position + at.to_world_vector(corners[0])),
            |b, c| b.with(at.position + at.to_world_vector(*c)),
        )
    }

    /// The local bounding box (unbounded for a half-plane).
    pub fn bounds(&self) -> Aabb {
        match self {
            Shape::HalfPlane { .. } => Aabb::everything(),
            Shape::Circle { radius } => Aabb::point(Vec2::zeros()).inflated(*radius),
            Shape::Capsule { a, b, radius } => Aabb::point(*a).with(*b).inflated(*radius),
            Shape::Box { half_extents: h } => Aabb { min: -h, max: *h },
            Shape::Polyline(c) | Shape::ConvexPolygon(c) => c.bounds(),
        }
    }
}

/// The box's signed distance, normal and closest point.
fn probe_box(h: Vec2, p: Vec2) -> Probe {
    let sign = Vec2::new(
        if p.x < 0.0 { -1.0 } else { 1.0 },
        if p.y < 0.0 { -1.0 } else { 1.0 },
    );
    let q = p.abs() - h;
    if q.x > 0.0 || q.y > 0.0 {
        let out = q.sup(&Vec2::zeros());
        let d = out.norm();
        let normal = if q.x > 0.0 && q.y > 0.0 {
            out.component_mul(&sign) / d
        } else if q.x > 0.0 {
            Vec2::new(sign.x, 0.0)
        } else {
            Vec2::new(0.0, sign.y)
        };
        let point = p - d * normal;
        Probe {
            distance: d,
            normal,
            point,
        }
    } else if q.x > q.y {
        Probe {
            distance: q.x,
            normal: Vec2::new(sign.x, 0.0),
            point: Vec2::new(sign.x * h.x, p.y),
        }
    } else {
        Probe {
            distance: q.y,
            normal: Vec2::new(0.0, sign.y),
            point: Vec2::new(p.x, sign.y * h.y),
        }
    }
}
