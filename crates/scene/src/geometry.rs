//! Plane geometry in the scene's frame: metres, `x` to the right and `y` up in the top view
//! (right-handed with the height axis pointing at the viewer), origin at a corner of the
//! room.

use serde::{Deserialize, Serialize};

/// A point on the floor plane, in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// Metres to the right of the room's corner.
    pub x: f64,
    /// Metres up (in the top view) from the room's corner.
    pub y: f64,
}

impl Point {
    /// The point `(x, y)`.
    pub const fn new(x: f64, y: f64) -> Point {
        Point { x, y }
    }

    /// Euclidean distance to `other`.
    pub fn distance(self, other: Point) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// `self + t·(other − self)`.
    pub fn lerp(self, other: Point, t: f64) -> Point {
        Point::new(self.x + t * (other.x - self.x), self.y + t * (other.y - self.y))
    }

    /// Whether both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// A point in space: the floor-plane position and the height above the floor, in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point3 {
    /// Floor-plane `x`.
    pub x: f64,
    /// Floor-plane `y`.
    pub y: f64,
    /// Height above the floor.
    pub z: f64,
}

impl Point3 {
    /// The point `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Point3 {
        Point3 { x, y, z }
    }

    /// The floor-plane projection.
    pub fn plane(self) -> Point {
        Point::new(self.x, self.y)
    }

    /// Euclidean distance to `other`.
    pub fn distance(self, other: Point3) -> f64 {
        ((self.x - other.x).powi(2) + (self.y - other.y).powi(2) + (self.z - other.z).powi(2)).sqrt()
    }

    /// `self + t·(other − self)`.
    pub fn lerp(self, other: Point3, t: f64) -> Point3 {
        Point3::new(
            self.x + t * (other.x - self.x),
            self.y + t * (other.y - self.y),
            self.z + t * (other.z - self.z),
        )
    }
}

/// A rectangle on the floor plane, possibly rotated: the footprint of a piece of furniture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    center: Point,
    half: (f64, f64),
    yaw: f64,
}

impl Footprint {
    /// The rectangle of size `width × depth` (along its own x and y) centred at `center` and
    /// rotated counter-clockwise by `yaw` radians.
    pub fn new(center: Point, width: f64, depth: f64, yaw: f64) -> Footprint {
        Footprint {
            center,
            half: (width / 2.0, depth / 2.0),
            yaw,
        }
    }

    /// The centre.
    pub fn center(&self) -> Point {
        self.center
    }

    /// Half the width and half the depth.
    pub fn half_extents(&self) -> (f64, f64) {
        self.half
    }

    /// The rotation in radians.
    pub fn yaw(&self) -> f64 {
        self.yaw
    }

    /// `p` in the rectangle's own frame (centre at the origin, axes along its sides).
    pub fn to_local(&self, p: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        let dx = p.x - self.center.x;
        let dy = p.y - self.center.y;
        Point::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// A point of the rectangle's own frame in the scene's frame.
    pub fn from_local(&self, p: Point) -> Point {
        let (s, c) = self.yaw.sin_cos();
        Point::new(self.center.x + c * p.x - s * p.y, self.center.y + s * p.x + c * p.y)
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: Point) -> bool {
        let l = self.to_local(p);
        l.x.abs() <= self.half.0 && l.y.abs() <= self.half.1
    }

    /// Signed distance from `p` to the boundary: negative inside.
    pub fn signed_distance(&self, p: Point) -> f64 {
        let l = self.to_local(p);
        let dx = l.x.abs() - self.half.0;
        let dy = l.y.abs() - self.half.1;
        if dx <= 0.0 && dy <= 0.0 {
            dx.max(dy)
        } else {
            dx.max(0.0).hypot(dy.max(0.0))
        }
    }

    /// The rectangle grown by `margin` on every side (shrunk for a negative margin).
    pub fn inflate(&self, margin: f64) -> Footprint {
        Footprint {
            center: self.center,
            half: ((self.half.0 + margin).max(0.0), (self.half.1 + margin).max(0.0)),
            yaw: self.yaw,
        }
    }

    /// The four corners, counter-clockwise from the one at local `(−w/2, −d/2)`.
    pub fn corners(&self) -> [Point; 4] {
        let (w, d) = self.half;
        [(-w, -d), (w, -d), (w, d), (-w, d)].map(|(x, y)| self.from_local(Point::new(x, y)))
    }

    /// Whether the open segment `a`–`b` passes through the interior.
    pub fn segment_crosses(&self, a: Point, b: Point) -> bool {
        // Liang–Barsky clipping in the local frame, against the open rectangle
        let a = self.to_local(a);
        let b = self.to_local(b);
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let mut t0: f64 = 0.0;
        let mut t1: f64 = 1.0;
        let eps = 1e-12;
        for (p, q) in [
            (-dx, a.x + self.half.0),
            (dx, self.half.0 - a.x),
            (-dy, a.y + self.half.1),
            (dy, self.half.1 - a.y),
        ] {
            if p.abs() < eps {
                if q <= eps {
                    return false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        t1 - t0 > 1e-9
    }
}

/// A circle on the floor plane: a zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre.
    pub center: Point,
    /// Radius in metres.
    pub radius: f64,
}

impl Circle {
    /// Whether `p` lies inside or on the circle.
    pub fn contains(&self, p: Point) -> bool {
        self.center.distance(p) <= self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprints_contain_and_measure() {
        let f = Footprint::new(Point::new(1.0, 1.0), 2.0, 1.0, 0.0);
        assert!(f.contains(Point::new(1.9, 1.4)));
        assert!(!f.contains(Point::new(2.1, 1.0)));
        assert!((f.signed_distance(Point::new(3.0, 1.0)) - 1.0).abs() < 1e-12);
        assert!((f.signed_distance(Point::new(1.0, 1.0)) + 0.5).abs() < 1e-12);
        assert!((f.signed_distance(Point::new(3.0, 2.5)) - 2f64.sqrt()).abs() < 1e-12);
        let r = Footprint::new(Point::new(0.0, 0.0), 2.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!(r.contains(Point::new(0.0, 0.9)));
        assert!(!r.contains(Point::new(0.9, 0.0)));
        let back = r.from_local(r.to_local(Point::new(0.3, -0.7)));
        assert!((back.x - 0.3).abs() < 1e-12 && (back.y + 0.7).abs() < 1e-12);
    }

    fn close(a: Point, b: Point) -> bool {
        a.distance(b) < 1e-12
    }

    #[test]
    fn points_measure_interpolate_and_project() {
        let (a, b) = (Point::new(1.0, 2.0), Point::new(4.0, 6.0));
        assert_eq!(a.distance(b), 5.0);
        assert_eq!(b.distance(a), 5.0);
        assert_eq!(a.lerp(b, 0.0), a);
        assert_eq!(a.lerp(b, 1.0), b);
        assert_eq!(a.lerp(b, 0.25), Point::new(1.75, 3.0));
        assert_eq!(a.lerp(b, -1.0), Point::new(-2.0, -2.0), "past the start");
        assert!(a.is_finite());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!Point::new(bad, 0.0).is_finite() && !Point::new(0.0, bad).is_finite());
        }
        let (p, q) = (Point3::new(1.0, 2.0, 3.0), Point3::new(3.0, 5.0, 9.0));
        assert_eq!(p.plane(), Point::new(1.0, 2.0));
        assert_eq!(p.distance(q), 7.0);
        assert_eq!(q.distance(p), 7.0);
        assert_eq!(p.lerp(q, 0.5), Point3::new(2.0, 3.5, 6.0));
        assert_eq!(p.lerp(q, 0.0), p);
        assert_eq!(p.lerp(q, 1.0), q);
        assert_eq!(p.lerp(q, 2.0), Point3::new(5.0, 8.0, 15.0));
    }

    #[test]
    fn a_rotated_footprint_has_its_sides_along_its_own_axes() {
        let yaw = std::f64::consts::FRAC_PI_6;
        let f = Footprint::new(Point::new(2.0, 1.0), 4.0, 2.0, yaw);
        assert_eq!(
            (f.center(), f.half_extents(), f.yaw()),
            (Point::new(2.0, 1.0), (2.0, 1.0), yaw)
        );
        // the local x axis points along (cos 30°, sin 30°), the local y axis along (−sin, cos)
        let (s, c) = yaw.sin_cos();
        assert!(close(f.from_local(Point::new(1.0, 0.0)), Point::new(2.0 + c, 1.0 + s)));
        assert!(close(f.from_local(Point::new(0.0, 1.0)), Point::new(2.0 - s, 1.0 + c)));
        assert!(close(
            f.to_local(Point::new(2.0 + 2.0 * c, 1.0 + 2.0 * s)),
            Point::new(2.0, 0.0)
        ));
        assert!(close(f.to_local(Point::new(2.0 - s, 1.0 + c)), Point::new(0.0, 1.0)));
        for p in [Point::new(0.3, -0.7), Point::new(5.0, 4.0)] {
            assert!(close(f.to_local(f.from_local(p)), p));
        }
        // counter-clockwise from local (−w/2, −d/2)
        let expected = [(-2.0, -1.0), (2.0, -1.0), (2.0, 1.0), (-2.0, 1.0)];
        for (corner, (x, y)) in f.corners().iter().zip(expected) {
            assert!(close(*corner, f.from_local(Point::new(x, y))), "{corner:?}");
        }
        // inside just within a side along its own axes, outside just beyond
        for (x, y) in [(1.999, 0.0), (-1.999, 0.0), (0.0, 0.999), (0.0, -0.999), (1.999, 0.999)] {
            assert!(f.contains(f.from_local(Point::new(x, y))), "({x}, {y})");
        }
        for (x, y) in [(2.001, 0.0), (-2.001, 0.0), (0.0, 1.001), (0.0, -1.001)] {
            assert!(!f.contains(f.from_local(Point::new(x, y))), "({x}, {y})");
        }
        let axis = Footprint::new(Point::new(0.0, 0.0), 4.0, 2.0, 0.0);
        assert!(axis.contains(Point::new(2.0, 1.0)), "the boundary belongs to it");
        assert!(axis.contains(Point::new(-2.0, -1.0)));
    }

    #[test]
    fn signed_distances_inflation_and_circles() {
        let f = Footprint::new(Point::new(0.0, 0.0), 4.0, 2.0, std::f64::consts::FRAC_PI_2);
        let at = |x: f64, y: f64| f.signed_distance(f.from_local(Point::new(x, y)));
        assert!(
            (at(0.0, 0.0) + 1.0).abs() < 1e-12,
            "the nearer sides are 1 from the centre"
        );
        assert!((at(1.5, 0.0) + 0.5).abs() < 1e-12);
        assert!((at(0.0, 0.75) + 0.25).abs() < 1e-12);
        assert!((at(3.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((at(0.0, -3.0) - 2.0).abs() < 1e-12);
        assert!((at(5.0, 5.0) - 5.0).abs() < 1e-12, "from the corner (2, 1): 3-4-5");
        assert!(at(2.0, 0.5).abs() < 1e-12, "on a side");
        let grown = f.inflate(0.5);
        assert_eq!(
            (grown.half_extents(), grown.center(), grown.yaw()),
            ((2.5, 1.5), f.center(), f.yaw())
        );
        assert_eq!(f.inflate(-0.5).half_extents(), (1.5, 0.5));
        assert_eq!(
            f.inflate(-1.5).half_extents(),
            (0.5, 0.0),
            "shrunk no further than a line"
        );
        let circle = Circle {
            center: Point::new(1.0, 1.0),
            radius: 0.5,
        };
        assert!(circle.contains(Point::new(1.5, 1.0)), "on the circle");
        assert!(circle.contains(Point::new(1.3, 1.3)));
        assert!(!circle.contains(Point::new(1.4, 1.4)));
    }

    #[test]
    fn segments_cross_only_the_interior() {
        let f = Footprint::new(Point::new(0.0, 0.0), 2.0, 2.0, 0.0);
        assert!(f.segment_crosses(Point::new(-2.0, 0.0), Point::new(2.0, 0.0)));
        assert!(
            !f.segment_crosses(Point::new(-2.0, 1.0), Point::new(2.0, 1.0)),
            "along an edge"
        );
        assert!(!f.segment_crosses(Point::new(-2.0, 2.0), Point::new(2.0, 2.0)));
        assert!(
            !f.segment_crosses(Point::new(1.0, 1.0), Point::new(2.0, 3.0)),
            "from a corner outwards"
        );
        assert!(
            f.segment_crosses(Point::new(0.5, 0.5), Point::new(3.0, 0.5)),
            "from inside"
        );
        assert!(!f.segment_crosses(Point::new(-1.0, -1.0), Point::new(1.0, -1.0)));
        assert!(
            f.segment_crosses(Point::new(-0.5, 0.0), Point::new(0.5, 0.0)),
            "wholly inside"
        );
        assert!(
            f.segment_crosses(Point::new(0.0, -2.0), Point::new(0.0, 0.0)),
            "ending inside"
        );
        assert!(
            !f.segment_crosses(Point::new(2.0, -2.0), Point::new(2.0, 2.0)),
            "beside it"
        );
        assert!(
            !f.segment_crosses(Point::new(0.0, 1.5), Point::new(0.0, 3.0)),
            "short of it"
        );
        assert!(
            !f.segment_crosses(Point::new(-3.0, 0.0), Point::new(-1.5, 0.0)),
            "short of it"
        );
        assert!(!f.segment_crosses(Point::new(0.0, -3.0), Point::new(0.0, -1.5)));
        assert!(!f.segment_crosses(Point::new(1.5, 0.0), Point::new(3.0, 0.0)));
        assert!(
            f.segment_crosses(Point::new(0.5, 0.5), Point::new(0.5, 0.5)),
            "a point inside"
        );
        assert!(
            !f.segment_crosses(Point::new(1.5, 0.5), Point::new(1.5, 0.5)),
            "a point outside"
        );
        assert!(
            f.segment_crosses(Point::new(-2.0, 0.5), Point::new(0.5, -2.0)),
            "across a corner"
        );
        assert!(
            !f.segment_crosses(Point::new(-2.5, 0.5), Point::new(0.5, -2.5)),
            "past a corner"
        );
        // a diamond: the square turned by 45°, its corners on the axes at √2
        let d = Footprint::new(Point::new(0.0, 0.0), 2.0, 2.0, std::f64::consts::FRAC_PI_4);
        assert!(d.segment_crosses(Point::new(-2.0, 1.3), Point::new(2.0, 1.3)));
        assert!(!d.segment_crosses(Point::new(-2.0, 1.5), Point::new(2.0, 1.5)));
        assert!(!d.segment_crosses(Point::new(1.0, 1.0), Point::new(2.0, 2.0)));
    }
}
