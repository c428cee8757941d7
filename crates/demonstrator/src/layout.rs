//! Where things go: free slots for objects on the surfaces, and where the person stands to
//! reach a slot.

use hirl_scene::{Location, Object, Point, Point3, Scene};
use rand::{Rng, RngExt};

/// A place an object rests at: the centre of its base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slot {
    pub(crate) location: Location,
    pub(crate) at: Point3,
}

/// The body's geometry, per demonstrator.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Body {
    /// Clearance kept from furniture and walls while walking, metres.
    pub(crate) clearance: f64,
    /// Distance from a surface's edge where the person stands to reach, metres.
    pub(crate) stand_off: f64,
    /// Longest horizontal reach from the hip to an object, metres.
    pub(crate) reach: f64,
}

/// Whether a floor point is free for walking with `clearance`.
pub(crate) fn is_free(scene: &Scene, p: Point, clearance: f64) -> bool {
    scene.inside_walls(p, clearance)
        && scene
            .furniture()
            .iter()
            .all(|f| f.footprint().signed_distance(p) >= clearance)
}

/// Candidate standing spots next to a surface, all free and well inside its zone.
fn spots_around(scene: &Scene, location: Location, body: &Body) -> Vec<Point> {
    let f = scene.surface(location);
    let ring = f.footprint().inflate(body.stand_off);
    let (w, d) = ring.half_extents();
    let zone = location.zone().and_then(|z| scene.zone_circle(z));
    let mut out = Vec::new();
    let steps = 96;
    let perimeter = 4.0 * (w + d);
    for k in 0..steps {
        // walk the ring's perimeter evenly
        let mut s = perimeter * k as f64 / steps as f64;
        let local = if s < 2.0 * w {
            Point::new(-w + s, -d)
        } else {
            s -= 2.0 * w;
            if s < 2.0 * d {
                Point::new(w, -d + s)
            } else {
                s -= 2.0 * d;
                if s < 2.0 * w {
                    Point::new(w - s, d)
                } else {
                    s -= 2.0 * w;
                    Point::new(-w, d - s)
                }
            }
        };
        let p = ring.from_local(local);
        let in_zone = zone.is_none_or(|c| c.center.distance(p) <= c.radius - 0.12);
        if in_zone && is_free(scene, p, body.clearance + 0.01) {
            out.push(p);
        }
    }
    out
}

/// The spot from which the person reaches `slot`: the nearest candidate, if one is within
/// reach.
pub(crate) fn spot_for(scene: &Scene, slot: &Slot, body: &Body) -> Option<Point> {
    spots_around(scene, slot.location, body)
        .into_iter()
        .map(|p| (p.distance(slot.at.plane()), p))
        .filter(|(d, _)| *d <= body.reach)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| p)
}

/// A free slot for `object` on the surface of `location`, reachable from some spot and
/// clear of the objects already placed (`taken`): drawn among the free places on a 2 cm
/// lattice over every level that are near an edge of the surface and, given a preferred
/// place `near`, cheap to reach from there (walking plus reaching), with a random
/// tolerance. `None` if the surface is full.
pub(crate) fn free_slot(
    scene: &Scene,
    location: Location,
    object: Object,
    taken: &[(Object, Slot)],
    body: &Body,
    near: Option<Point>,
    rng: &mut impl Rng,
) -> Option<Slot> {
    let f = scene.surface(location);
    let r = scene.object(object).radius();
    let (w, d) = f.footprint().half_extents();
    let (iw, id) = (w - r - 0.02, d - r - 0.02);
    if iw < 0.0 || id < 0.0 {
        return None;
    }
    let spots = spots_around(scene, location, body);
    let step = 0.02;
    let nx = (2.0 * iw / step).floor() as usize + 1;
    let ny = (2.0 * id / step).floor() as usize + 1;
    let mut valid: Vec<(f64, Slot)> = Vec::new();
    for &level in f.levels() {
        for i in 0..nx {
            for j in 0..ny {
                let local = Point::new(-iw + i as f64 * step, -id + j as f64 * step);
                let p = f.footprint().from_local(local);
                let clear = taken.iter().all(|(o, s)| {
                    s.location != location
                        || (s.at.z - level).abs() > 0.05
                        || s.at.plane().distance(p) >= r + scene.object(*o).radius() + 0.02
                });
                if !clear {
                    continue;
                }
                let Some(spot) = spots
                    .iter()
                    .filter(|q| q.distance(p) <= body.reach)
                    .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
                else {
                    continue;
                };
                // people put things down near an edge, keeping the middle free
                let edge = (w - local.x.abs()).min(d - local.y.abs());
                let cost = near.map_or(0.0, |n| spot.distance(n) + 0.5 * p.distance(*spot)) + 0.8 * edge;
                valid.push((
                    cost,
                    Slot {
                        location,
                        at: Point3::new(p.x, p.y, level),
                    },
                ));
            }
        }
    }
    if valid.is_empty() {
        return None;
    }
    let best = valid.iter().map(|v| v.0).fold(f64::INFINITY, f64::min);
    let tolerance = if near.is_none() {
        rng.random_range(0.02..0.12)
    } else {
        rng.random_range(0.05..0.4)
    };
    let good: Vec<Slot> = valid.iter().filter(|v| v.0 <= best + tolerance).map(|v| v.1).collect();
    Some(good[rng.random_range(0..good.len())])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_surface_has_reachable_spots_inside_its_zone() {
        let scene = Scene::lab();
        let body = Body {
            clearance: 0.3,
            stand_off: 0.4,
            reach: 0.75,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for l in Location::SURFACES {
            let spots = spots_around(&scene, l, &body);
            assert!(spots.len() >= 4, "{l}: {}", spots.len());
            for s in &spots {
                assert_eq!(scene.zone_at(*s), l.zone().unwrap());
                // 1 cm more room than walking needs, from every piece of furniture (the
                // table's chairs too) and the walls
                assert!(is_free(&scene, *s, body.clearance + 0.01), "{l}: {s:?}");
                // on the surface's rectangle grown by the stand-off (farther at its corners)
                let ring = scene.surface(l).footprint().signed_distance(*s);
                assert!(
                    ring >= body.stand_off - 1e-9 && ring <= body.stand_off * 2f64.sqrt() + 1e-9,
                    "{l}: {s:?} {ring} m off"
                );
            }
            // standing 1 cm farther off than the clearance is the least a spot needs: a ring
            // closer than that keeps only its corners
            for stand_off in [0.25, 0.3, 0.309] {
                let near = spots_around(&scene, l, &Body { stand_off, ..body });
                assert!(near.len() < spots.len(), "{l}: {stand_off}");
                for s in near {
                    let gap = scene.surface(l).footprint().signed_distance(s);
                    assert!(gap >= body.clearance + 0.01 - 1e-9, "{l}: {s:?} {gap} m off");
                }
            }
            let slot = free_slot(&scene, l, Object::Jug, &[], &body, None, &mut rng).unwrap();
            assert!(scene.surface(l).footprint().contains(slot.at.plane()));
        }
    }

    /// Where `p` lies along the boundary of a rectangle of half extents `(w, d)` (local
    /// coordinates), walked from `(−w, −d)` along +x, then +y, −x and −y; `None` off it.
    fn along(p: Point, w: f64, d: f64) -> Option<f64> {
        let on = |a: f64, b: f64| (a - b).abs() < 1e-9;
        if on(p.y, -d) {
            Some(p.x + w)
        } else if on(p.x, w) {
            Some(2.0 * w + p.y + d)
        } else if on(p.y, d) {
            Some(2.0 * w + 2.0 * d + w - p.x)
        } else if on(p.x, -w) {
            Some(4.0 * w + 2.0 * d + d - p.y)
        } else {
            None
        }
    }

    #[test]
    fn spots_are_samples_of_the_ring_at_even_steps_along_it() {
        let scene = Scene::lab();
        let body = person(0.75);
        for l in Location::SURFACES {
            let ring = scene.surface(l).footprint().inflate(body.stand_off);
            let (w, d) = ring.half_extents();
            let step = 4.0 * (w + d) / 96.0;
            let spots = spots_around(&scene, l, &body);
            let mut at: Vec<f64> = Vec::new();
            for s in &spots {
                let local = ring.to_local(*s);
                let a = along(local, w, d).unwrap_or_else(|| panic!("{l}: {s:?} off the ring"));
                let k = a / step;
                assert!((k - k.round()).abs() < 1e-6, "{l}: {s:?} at {k} steps");
                at.push(a);
            }
            // in order along the ring, each sample once
            assert!(at.windows(2).all(|x| x[1] > x[0] + 0.5 * step), "{l}: {at:?}");
        }
        // the table's ring has spots on three sides: the chairs stand along the fourth
        let ring = scene.surface(Location::Table).footprint().inflate(body.stand_off);
        let (w, d) = ring.half_extents();
        let sides: std::collections::BTreeSet<usize> = spots_around(&scene, Location::Table, &body)
            .iter()
            .map(|s| {
                let a = along(ring.to_local(*s), w, d).unwrap();
                [2.0 * w, 2.0 * w + 2.0 * d, 4.0 * w + 2.0 * d, f64::INFINITY]
                    .iter()
                    .position(|end| a < *end - 1e-9)
                    .unwrap()
            })
            .collect();
        assert_eq!(sides.into_iter().collect::<Vec<_>>(), [0, 1, 3]);
        // the middle of each of those three sides included
        let table_spots = spots_around(&scene, Location::Table, &body);
        let step = 4.0 * (w + d) / 96.0;
        for middle in [Point::new(0.0, -d), Point::new(w, 0.0), Point::new(-w, 0.0)] {
            let p = ring.from_local(middle);
            assert!(table_spots.iter().any(|s| s.distance(p) <= step), "no spot near {p:?}");
        }
    }

    /// A person of 0.25 m clearance who stands 0.3 m off a surface and reaches `reach`.
    fn person(reach: f64) -> Body {
        Body {
            clearance: 0.25,
            stand_off: 0.3,
            reach,
        }
    }

    const CUP: Object = Object::Cup(hirl_scene::Color::Red);

    #[test]
    fn slots_cover_the_surface_inset_by_the_radius_to_its_far_edges() {
        let scene = Scene::lab();
        let body = person(0.8);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let table = scene.surface(Location::Table).footprint();
        let (w, d) = table.half_extents();
        let r = scene.object(CUP).radius();
        let (iw, id) = (w - r - 0.02, d - r - 0.02);
        let slots: Vec<Point> = (0..1200)
            .map(|_| {
                let slot = free_slot(&scene, Location::Table, CUP, &[], &body, None, &mut rng).unwrap();
                table.to_local(slot.at.plane())
            })
            .collect();
        assert!(slots.iter().all(|p| p.x.abs() <= iw + 1e-9 && p.y.abs() <= id + 1e-9));
        // a 2 cm lattice from −iw: its last point within 2 cm of +iw
        let extreme = |f: fn(f64, f64) -> f64, axis: fn(&Point) -> f64| slots.iter().map(axis).reduce(f).unwrap();
        let (lo, hi) = (
            (extreme(f64::min, |p| p.x), extreme(f64::min, |p| p.y)),
            (extreme(f64::max, |p| p.x), extreme(f64::max, |p| p.y)),
        );
        assert!((lo.0 + iw).abs() < 1e-9 && (lo.1 + id).abs() < 1e-9, "{lo:?}");
        assert!(hi.0 > iw - 0.02 && hi.1 > id - 0.02, "{hi:?} against {iw}, {id}");
        // without a preferred place, near one of the four edges (within the tolerance of
        // 0.12 / 0.8 m beyond the outermost lattice ring), the middle of each edge included
        let mut sides = [false; 4];
        for p in &slots {
            let edge = (w - p.x.abs()).min(d - p.y.abs());
            assert!(edge <= r + 0.02 + 0.02 + 0.15 + 1e-9, "{p:?}: {edge} m from an edge");
            if p.y.abs() < 0.5 * id {
                sides[usize::from(p.x > 0.0)] |= p.x.abs() > iw - 0.05;
            }
            if p.x.abs() < 0.5 * iw {
                sides[2 + usize::from(p.y > 0.0)] |= p.y.abs() > id - 0.05;
            }
        }
        assert_eq!(sides, [true; 4]);
        // a surface smaller than the object and its margin has no slot
        let resized = |size: &str| Scene::from_ron(&Scene::lab_ron().replace("size: (1.2, 0.8)", size)).unwrap();
        let plate = Object::Plate(hirl_scene::Color::Red);
        let small = resized("size: (0.3, 0.8)");
        assert!(free_slot(&small, Location::Table, plate, &[], &body, None, &mut rng).is_none());
        assert!(free_slot(&small, Location::Table, CUP, &[], &body, None, &mut rng).is_some());
        let narrow = resized("size: (1.2, 0.29)");
        assert!(free_slot(&narrow, Location::Table, plate, &[], &body, None, &mut rng).is_none());
    }

    #[test]
    fn with_a_preferred_place_a_slot_is_cheap_to_walk_to_and_to_reach() {
        // the person by the table's right end: the slots it picks (cost: walk to the spot,
        // half the reach from it, 0.8 per metre in from the edge) are on that end, near
        // the edge and close to where it stands. Measured over 400 draws: 0.158 m walked,
        // 0.432 m reached, 0.132 m in from the edge; with the reach counted against the
        // walk (−) 0.519 m reached, with walk and reach multiplied 0.481 m walked
        let scene = Scene::lab();
        let body = person(0.8);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let table = scene.surface(Location::Table).footprint();
        let (w, d) = table.half_extents();
        let near = Point::new(3.6, 2.3);
        let (mut edge, mut walk, mut reach) = (0.0, 0.0, 0.0);
        let n = 400;
        for _ in 0..n {
            let slot = free_slot(&scene, Location::Table, CUP, &[], &body, Some(near), &mut rng).unwrap();
            let p = table.to_local(slot.at.plane());
            assert!(p.x > 0.0, "{p:?} on the far end");
            edge += (w - p.x.abs()).min(d - p.y.abs());
            let spot = spot_for(&scene, &slot, &body).unwrap();
            walk += spot.distance(near);
            reach += spot.distance(slot.at.plane());
        }
        let mean = |x: f64| x / n as f64;
        assert!(mean(walk) < 0.25, "{} m walked", mean(walk));
        assert!(mean(reach) < 0.47, "{} m reached", mean(reach));
        assert!(mean(edge) < 0.16, "{} m in from the edge", mean(edge));
    }
}
