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
