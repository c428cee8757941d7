//! How the demonstrator walks: a route around the furniture in continuous space (the
//! shortest path through a visibility graph of the furniture's corners, kept at a personal
//! clearance that varies from corner to corner), corners rounded into smooth curves, a speed
//! profile that accelerates, slows for curves and stops at the goal, and the sway and bob of
//! a walking hip. Nothing here looks at a grid or at any learner's cost map.

use crate::error::DemoError;
use crate::layout::is_free;
use hirl_scene::{Point, Point3, Scene};
use rand::{Rng, RngExt};

/// How one person walks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gait {
    /// Preferred walking speed, m/s.
    pub(crate) speed: f64,
    /// Acceleration and deceleration, m/s².
    pub(crate) accel: f64,
    /// Largest sideways acceleration in curves, m/s².
    pub(crate) lateral_accel: f64,
    /// Longest stretch of a corner that is rounded off, metres.
    pub(crate) corner: f64,
    /// Sideways sway of the hip at full speed, metres.
    pub(crate) sway: f64,
    /// Up-and-down bob of the hip at full speed, metres.
    pub(crate) bob: f64,
    /// Stride frequency at full speed (one left and one right step), Hz.
    pub(crate) stride_hz: f64,
    /// Height of the hip above the floor, metres.
    pub(crate) hip_height: f64,
}

/// Fastest turn of the body while walking, radians per second.
const TURN_RATE: f64 = 3.0;

/// One frame of a walk.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pose {
    pub(crate) hip: Point3,
    pub(crate) heading: f64,
}

/// A polyline route from `from` to `to` around the furniture grown by `clearance`.
pub(crate) fn route(
    scene: &Scene,
    from: Point,
    to: Point,
    clearance: f64,
    rng: &mut impl Rng,
) -> Result<Vec<Point>, DemoError> {
    // a point free by the rounded clearance may lie in a corner of the grown rectangle:
    // segments from it are tested against the rectangle grown only as far as that point
    let blocked = |a: Point, b: Point| {
        scene.furniture().iter().any(|f| {
            let fp = f.footprint();
            // the largest growth of the rectangle that leaves `p` outside
            let outside = |p: Point| {
                let l = fp.to_local(p);
                let (w, d) = fp.half_extents();
                (l.x.abs() - w).max(l.y.abs() - d)
            };
            let grow = clearance.min(outside(a) - 1e-3).min(outside(b) - 1e-3).max(0.0);
            fp.inflate(grow).segment_crosses(a, b)
        }) || !scene.inside_walls(a, clearance - 1e-9)
            || !scene.inside_walls(b, clearance - 1e-9)
    };
    let mut nodes = vec![from, to];
    for f in scene.furniture() {
        for corner in 0..4 {
            let extra = rng.random_range(0.02..0.10);
            let c = f.footprint().inflate(clearance + extra).corners()[corner];
            if is_free(scene, c, clearance) {
                nodes.push(c);
            }
        }
    }
    let n = nodes.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut done = vec![false; n];
    dist[0] = 0.0;
    for _ in 0..n {
        let Some(u) = (0..n)
            .filter(|i| !done[*i] && dist[*i].is_finite())
            .min_by(|a, b| dist[*a].total_cmp(&dist[*b]))
        else {
            break;
        };
        done[u] = true;
        if u == 1 {
            break;
        }
        for v in 0..n {
            if done[v] || blocked(nodes[u], nodes[v]) {
                continue;
            }
            let d = dist[u] + nodes[u].distance(nodes[v]);
            if d < dist[v] {
                dist[v] = d;
                prev[v] = u;
            }
        }
    }
    if !dist[1].is_finite() {
        return Err(DemoError::NoRoute {
            from: (from.x, from.y),
            to: (to.x, to.y),
        });
    }
    let mut path = vec![nodes[1]];
    let mut k = 1;
    while k != 0 {
        k = prev[k];
        path.push(nodes[k]);
    }
    path.reverse();
    Ok(path)
}

/// Dense samples (about 1 cm apart) of the route with its corners rounded by quadratic
/// curves, kept at least `body` metres from furniture and walls (corners are rounded less
/// where they would come closer).
pub(crate) fn rounded(scene: &Scene, route: &[Point], corner: f64, body: f64) -> Vec<Point> {
    let mut scale = 1.0;
    for _ in 0..6 {
        let pts = rounded_once(route, corner * scale);
        if pts.iter().all(|p| is_free(scene, *p, body)) {
            return pts;
        }
        scale *= 0.5;
    }
    rounded_once(route, 0.0)
}

fn rounded_once(route: &[Point], corner: f64) -> Vec<Point> {
    let m = route.len();
    let mut out = vec![route[0]];
    let push_line = |out: &mut Vec<Point>, a: Point, b: Point| {
        let n = (a.distance(b) / 0.01).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(a.lerp(b, k as f64 / n as f64));
        }
    };
    let mut cursor = route[0];
    for i in 1..m {
        let p = route[i];
        if i == m - 1 {
            push_line(&mut out, cursor, p);
            break;
        }
        let (a, b) = (route[i - 1], route[i + 1]);
        let la = p.distance(a);
        let lb = p.distance(b);
        let r = corner.min(0.45 * la).min(0.45 * lb);
        if r <= 1e-6 || la < 1e-9 || lb < 1e-9 {
            push_line(&mut out, cursor, p);
            cursor = p;
            continue;
        }
        let start = p.lerp(a, r / la);
        let end = p.lerp(b, r / lb);
        push_line(&mut out, cursor, start);
        let n = ((2.0 * r) / 0.01).ceil().max(2.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            let u = 1.0 - t;
            out.push(Point::new(
                u * u * start.x + 2.0 * u * t * p.x + t * t * end.x,
                u * u * start.y + 2.0 * u * t * p.y + t * t * end.y,
            ));
        }
        cursor = end;
    }
    out.dedup_by(|a, b| a.distance(*b) < 1e-9);
    out
}

/// The poses of a walk along `path` sampled every `dt` seconds, starting and ending at rest:
/// the first pose is one `dt` after the start. `pause` optionally stops the walk once at
/// the given fraction of its length for the given seconds (a hesitation). `phase` carries
/// the gait's phase from walk to walk.
pub(crate) fn walk(
    path: &[Point],
    gait: &Gait,
    dt: f64,
    pause: Option<(f64, f64)>,
    start_heading: f64,
    phase: &mut f64,
) -> Vec<Pose> {
    let m = path.len();
    if m < 2 {
        return Vec::new();
    }
    let mut s = vec![0.0; m];
    for k in 1..m {
        s[k] = s[k - 1] + path[k].distance(path[k - 1]);
    }
    let total = s[m - 1];
    if total < 1e-6 {
        return Vec::new();
    }
    // speed limit from curvature (turning angle per metre)
    let dir = |k: usize| {
        let (a, b) = (path[k], path[k + 1]);
        (b.y - a.y).atan2(b.x - a.x)
    };
    let mut limit = vec![gait.speed; m];
    for k in 1..m - 1 {
        let mut turn = dir(k) - dir(k - 1);
        while turn > std::f64::consts::PI {
            turn -= std::f64::consts::TAU;
        }
        while turn < -std::f64::consts::PI {
            turn += std::f64::consts::TAU;
        }
        let ds = 0.5 * (s[k + 1] - s[k - 1]);
        let kappa = turn.abs() / ds.max(1e-6);
        limit[k] = gait.speed.min((gait.lateral_accel / kappa.max(1e-9)).sqrt());
    }
    let hold = pause.map(|(frac, secs)| {
        let at = frac * total;
        (s.iter().position(|x| *x >= at).unwrap_or(m / 2).clamp(1, m - 2), secs)
    });
    if let Some((h, _)) = hold {
        limit[h] = 0.0;
    }
    limit[0] = 0.0;
    limit[m - 1] = 0.0;
    let mut v = limit.clone();
    for k in 1..m {
        v[k] = v[k].min((v[k - 1].powi(2) + 2.0 * gait.accel * (s[k] - s[k - 1])).sqrt());
    }
    for k in (0..m - 1).rev() {
        v[k] = v[k].min((v[k + 1].powi(2) + 2.0 * gait.accel * (s[k + 1] - s[k])).sqrt());
    }
    let mut t = vec![0.0; m];
    for k in 1..m {
        let avg = 0.5 * (v[k] + v[k - 1]);
        t[k] = t[k - 1] + (s[k] - s[k - 1]) / avg.max(1e-3);
    }
    // a hesitation: the stop point twice, the second time `secs` later
    let mut pts = path.to_vec();
    if let Some((h, secs)) = hold {
        pts.insert(h + 1, path[h]);
        v.insert(h + 1, 0.0);
        t.insert(h + 1, t[h]);
        for x in t.iter_mut().skip(h + 1) {
            *x += secs;
        }
    }
    let m = pts.len();
    let duration = t[m - 1];
    let frames = (duration / dt).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(frames);
    let mut k = 0usize;
    let mut heading = start_heading;
    for f in 1..=frames {
        let time = (f as f64 * dt).min(duration);
        while k + 2 < m && t[k + 1] < time {
            k += 1;
        }
        let span = t[k + 1] - t[k];
        let u = if span > 1e-12 {
            ((time - t[k]) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let pos = pts[k].lerp(pts[k + 1], u);
        let speed = v[k] + u * (v[k + 1] - v[k]);
        let (a, b) = (pts[k], pts[k + 1]);
        if speed > 0.05 && a.distance(b) > 1e-9 {
            // the body turns towards the way ahead at a bounded rate
            let want = (b.y - a.y).atan2(b.x - a.x);
            let mut d = want - heading;
            while d > std::f64::consts::PI {
                d -= std::f64::consts::TAU;
            }
            while d < -std::f64::consts::PI {
                d += std::f64::consts::TAU;
            }
            let max = TURN_RATE * dt;
            heading += d.clamp(-max, max);
        }
        let frac = (speed / gait.speed).clamp(0.0, 1.0);
        *phase += std::f64::consts::TAU * gait.stride_hz * frac.sqrt() * dt;
        let lateral = gait.sway * frac * phase.sin();
        let (sn, cs) = heading.sin_cos();
        let hip = Point3::new(
            pos.x - sn * lateral,
            pos.y + cs * lateral,
            gait.hip_height + gait.bob * frac * (2.0 * *phase).cos(),
        );
        out.push(Pose { hip, heading });
    }
    // end exactly at the goal, at rest
    if let Some(last) = out.last_mut() {
        let g = pts[m - 1];
        last.hip = Point3::new(g.x, g.y, gait.hip_height);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn gait() -> Gait {
        Gait {
            speed: 1.2,
            accel: 0.9,
            lateral_accel: 0.8,
            corner: 0.35,
            sway: 0.025,
            bob: 0.015,
            stride_hz: 0.95,
            hip_height: 1.0,
        }
    }

    #[test]
    fn routes_go_around_the_table_and_walks_stay_clear_at_walking_speed() {
        let scene = Scene::lab();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // from the left of the table to its right, straight through is blocked
        let a = Point::new(1.5, 2.5);
        let b = Point::new(3.55, 2.5);
        let r = route(&scene, a, b, 0.25, &mut rng).unwrap();
        assert!(r.len() > 2);
        let dense = rounded(&scene, &r, 0.35, 0.2);
        assert!(dense.iter().all(|p| is_free(&scene, *p, 0.2)));
        // a goal inside the walls' clearance has no route
        assert!(route(&scene, a, Point::new(3.8, 2.5), 0.25, &mut rng).is_err());
        let mut phase = 0.0;
        let poses = walk(&dense, &gait(), 1.0 / 120.0, None, 0.0, &mut phase);
        let last = poses.last().unwrap().hip;
        assert!(last.plane().distance(b) < 1e-9);
        let speeds: Vec<f64> = poses
            .windows(2)
            .map(|w| w[0].hip.plane().distance(w[1].hip.plane()) * 120.0)
            .collect();
        let top = speeds.iter().copied().fold(0.0, f64::max);
        assert!(top > 0.9 && top < 1.5, "peak speed {top}");
        let length: f64 = dense.windows(2).map(|w| w[0].distance(w[1])).sum();
        let duration = poses.len() as f64 / 120.0;
        assert!(length / duration > 0.6, "mean speed {}", length / duration);
    }

    #[test]
    fn a_corner_is_cut_by_a_quadratic_curve_of_the_corner_length() {
        // a right angle at (1, 0): the curve runs from 0.3 m before to 0.3 m after it
        let route = [Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(1.0, 1.0)];
        let pts = rounded_once(&route, 0.3);
        assert_eq!(pts[0], route[0]);
        assert!(pts.last().unwrap().distance(route[2]) < 1e-12);
        assert!(
            pts.windows(2)
                .all(|w| w[0].distance(w[1]) <= 0.01 + 1e-9 && w[0].distance(w[1]) > 1e-9)
        );
        // the curve's middle, a quarter of the way from the corner to the chord's ends'
        // sum: 0.3 · √2 / 4 from the corner
        let closest = pts.iter().map(|p| p.distance(route[1])).fold(f64::INFINITY, f64::min);
        assert!((closest - 0.3 * 2f64.sqrt() / 4.0).abs() < 1e-3, "{closest}");
        // straight up to 0.3 m before the corner and from 0.3 m after it
        for p in &pts {
            if p.x < 0.7 - 1e-9 {
                assert!(p.y.abs() < 1e-12, "{p:?}");
            }
            if p.y > 0.3 + 1e-9 {
                assert!((p.x - 1.0).abs() < 1e-12, "{p:?}");
            }
            if p.x > 0.7 + 1e-9 && p.y < 0.3 - 1e-9 {
                assert!(p.x < 1.0 && p.y > 0.0, "inside the corner: {p:?}");
            }
        }
        // a short leg limits the cut to 45 % of it
        let short = [Point::new(0.0, 0.0), Point::new(0.2, 0.0), Point::new(0.2, 1.0)];
        let pts = rounded_once(&short, 0.3);
        assert!(pts.iter().all(|p| p.x >= 0.2 * 0.55 - 1e-9 || p.y.abs() < 1e-12));
        assert!(pts.iter().any(|p| p.y > 0.0 && p.y < 0.09 && p.x < 0.2));
        // no corner length: the polyline itself, densely sampled
        let pts = rounded_once(&route, 0.0);
        assert!(pts.iter().any(|p| p.distance(route[1]) < 1e-12));
        assert!(pts.iter().all(|p| p.y.abs() < 1e-12 || (p.x - 1.0).abs() < 1e-12));
    }

    #[test]
    fn a_corner_is_rounded_less_where_the_curve_would_come_near_furniture() {
        let scene = Scene::lab();
        // around the table's lower left corner (2.0, 2.1), 0.21 m off both sides
        let route = [Point::new(1.79, 3.0), Point::new(1.79, 1.89), Point::new(2.6, 1.89)];
        let body = 0.2;
        let wide = rounded(&scene, &route, 0.8, body);
        assert!(wide.iter().all(|p| is_free(&scene, *p, body)));
        // the full cut would come within 0.2 m of the table; the one taken is smaller but
        // still a curve
        let full = rounded_once(&route, 0.8);
        assert!(!full.iter().all(|p| is_free(&scene, *p, body)));
        let closest = |pts: &[Point]| pts.iter().map(|p| p.distance(route[1])).fold(f64::INFINITY, f64::min);
        assert!(
            closest(&wide) > 1e-3 && closest(&wide) < closest(&full),
            "{} against {}",
            closest(&wide),
            closest(&full)
        );
        // in the open the full cut is kept
        let open = [Point::new(1.0, 1.0), Point::new(1.0, 1.5), Point::new(1.4, 1.5)];
        assert_eq!(rounded(&scene, &open, 0.15, body), rounded_once(&open, 0.15));
    }

    #[test]
    fn a_route_is_straight_in_the_open_and_otherwise_keeps_its_clearance() {
        let scene = Scene::lab();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (a, b) = (Point::new(1.0, 1.0), Point::new(1.2, 3.6));
        assert_eq!(route(&scene, a, b, 0.25, &mut rng).unwrap(), vec![a, b]);
        for (from, to) in [
            (Point::new(1.5, 2.5), Point::new(3.55, 2.5)),
            (Point::new(2.6, 1.6), Point::new(1.5, 3.5)),
            (Point::new(1.0, 1.0), Point::new(3.5, 3.5)),
        ] {
            let r = route(&scene, from, to, 0.25, &mut rng).unwrap();
            assert_eq!((r[0], *r.last().unwrap()), (from, to));
            for w in r.windows(2) {
                for f in scene.furniture() {
                    assert!(
                        !f.footprint().inflate(0.24).segment_crosses(w[0], w[1]),
                        "{w:?} through {}",
                        f.name()
                    );
                }
            }
            // a detour round the furniture, not a wander: the longest, from one side of the
            // table to the other, is 3.30 m against 2.05 m straight
            let length: f64 = r.windows(2).map(|w| w[0].distance(w[1])).sum();
            assert!(length >= from.distance(to));
            assert!(length < from.distance(to) * 1.7, "{length}");
        }
    }

    #[test]
    fn a_walk_starts_and_ends_at_rest_and_keeps_its_limits() {
        let scene = Scene::lab();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (a, b) = (Point::new(1.5, 2.5), Point::new(3.55, 2.5));
        let dense = rounded(&scene, &route(&scene, a, b, 0.25, &mut rng).unwrap(), 0.35, 0.2);
        let g = gait();
        let dt = 1.0 / 120.0;
        let mut phase = 0.3;
        let poses = walk(&dense, &g, dt, None, 1.0, &mut phase);
        assert!(phase > 0.3, "the gait's phase is carried on");
        // the first pose one frame after the start, still near it
        assert!(poses[0].hip.plane().distance(a) < 0.03);
        let last = poses.last().unwrap();
        assert_eq!(last.hip, Point3::new(b.x, b.y, g.hip_height));
        // the hip bobs and sways within its amplitudes
        for p in &poses {
            assert!((p.hip.z - g.hip_height).abs() <= g.bob + 1e-12);
            let off = dense
                .iter()
                .map(|q| q.distance(p.hip.plane()))
                .fold(f64::INFINITY, f64::min);
            assert!(off <= g.sway + 0.006, "{off} m off the path");
        }
        let bob = poses.iter().map(|p| (p.hip.z - g.hip_height).abs()).fold(0.0, f64::max);
        assert!(bob > 0.8 * g.bob, "bob {bob}");
        // the heading turns at most TURN_RATE per second
        for w in poses.windows(2) {
            let mut d = w[1].heading - w[0].heading;
            d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            assert!(d.abs() <= TURN_RATE * dt + 1e-12, "{d} rad in a frame");
        }
        assert!((poses[0].heading - 1.0).abs() <= TURN_RATE * dt + 1e-12);
        // the path's own speed (sway left out): it speeds up and slows down within the
        // gait's acceleration, at rest at both ends, below the preferred speed
        let along: Vec<f64> = poses
            .iter()
            .map(|p| {
                let (k, _) = dense
                    .iter()
                    .enumerate()
                    .map(|(k, q)| (k, q.distance(p.hip.plane())))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .unwrap();
                dense[..=k].windows(2).map(|w| w[0].distance(w[1])).sum::<f64>()
            })
            .collect();
        let speed: Vec<f64> = along.windows(13).map(|w| (w[12] - w[0]) / (12.0 * dt)).collect();
        assert!(speed[0] < 0.15, "{}", speed[0]);
        assert!(*speed.last().unwrap() < 0.15, "{}", speed.last().unwrap());
        let top = speed.iter().copied().fold(0.0, f64::max);
        assert!(top <= g.speed * 1.02 && top > 0.8 * g.speed, "{top}");
        // 1/2 a t² = s: from rest to the top speed takes at least speed / accel
        let reach_top = speed.iter().position(|v| *v > 0.95 * top).unwrap() as f64 * dt;
        assert!(reach_top >= 0.9 * 0.95 * top / g.accel, "top speed after {reach_top} s");
    }

    #[test]
    fn a_hesitation_stops_the_walk_for_its_duration() {
        let path: Vec<Point> = (0..=200).map(|k| Point::new(0.5 + 0.01 * k as f64, 1.0)).collect();
        let mut phase = 0.0;
        let plain = walk(&path, &gait(), 1.0 / 120.0, None, 0.0, &mut phase);
        let paused = walk(&path, &gait(), 1.0 / 120.0, Some((0.5, 1.0)), 0.0, &mut phase);
        let extra = paused.len() as f64 - plain.len() as f64;
        assert!(extra > 120.0, "{extra} more frames");
        let still = paused
            .windows(2)
            .filter(|w| w[0].hip.plane().distance(w[1].hip.plane()) < 1e-12)
            .count();
        assert!(still >= 110, "{still} still frames");
    }
}
