//! The demonstrator acting out a task, frame by frame: walking, stopping, turning to the
//! surface, reaching, lifting, carrying and placing, with its own log of what it did.

use crate::error::DemoError;
use crate::habits::{Personality, next_move};
use crate::layout::{Slot, free_slot, is_free, spot_for};
use crate::walk::{rounded, route, walk};
use hirl_scene::{Event, EventKind, Location, Object, Point, Point3, Scene, Task, WorldState, Zone, ZoneTracker};
use rand::{Rng, RngExt};

/// The true motion of a demonstration: one sample per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Frames per second.
    pub rate_hz: f64,
    /// The person's hip, scene frame.
    pub person: Vec<Point3>,
    /// The person's heading (radians, counter-clockwise from the scene's x axis).
    pub heading: Vec<f64>,
    /// Every object's base, per object in world-state order, per frame.
    pub objects: Vec<Vec<Point3>>,
    /// Every object's fixed yaw, radians.
    pub object_yaw: [f64; 10],
}

impl Motion {
    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        self.person.len()
    }
}

fn min_jerk(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let mut d = b - a;
    while d > std::f64::consts::PI {
        d -= std::f64::consts::TAU;
    }
    while d < -std::f64::consts::PI {
        d += std::f64::consts::TAU;
    }
    d
}

pub(crate) struct Sim<'a, R: Rng> {
    scene: &'a Scene,
    p: Personality,
    rng: R,
    dt: f64,
    motion: Motion,
    state: WorldState,
    slots: Vec<Option<Slot>>,
    hip: Point3,
    heading: f64,
    phase: f64,
    actions: Vec<Event>,
}

impl<'a, R: Rng> Sim<'a, R> {
    pub(crate) fn new(
        scene: &'a Scene,
        initial: WorldState,
        rate_hz: f64,
        mut rng: R,
    ) -> Result<Sim<'a, R>, DemoError> {
        let p = Personality::sample(scene, &mut rng);
        for o in Object::ALL {
            let l = initial.location(o);
            if l != Location::Person && !scene.surface(l).accepts().contains(&o.kind()) {
                return Err(DemoError::BadInitial { object: o, location: l });
            }
        }
        // objects on their surfaces, jug and bowl first (the largest), then plates, cups
        let mut taken: Vec<(Object, Slot)> = Vec::new();
        let mut order: Vec<Object> = Object::ALL.to_vec();
        order.sort_by(|a, b| scene.object(*b).radius().total_cmp(&scene.object(*a).radius()));
        let mut slots = vec![None; 10];
        for o in order {
            let l = initial.location(o);
            if l == Location::Person {
                continue;
            }
            let s = free_slot(scene, l, o, &taken, &p.body, None, &mut rng)
                .ok_or(DemoError::NoSlot { object: o, location: l })?;
            taken.push((o, s));
            slots[o.index()] = Some(s);
        }
        let start = start_position(scene, initial.zone(), p.body.clearance, &mut rng);
        let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let object_yaw = [0; 10].map(|_| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
        let hip = Point3::new(start.x, start.y, p.gait.hip_height);
        let phase = rng.random_range(0.0..std::f64::consts::TAU);
        Ok(Sim {
            scene,
            p,
            rng,
            dt: 1.0 / rate_hz,
            motion: Motion {
                rate_hz,
                person: Vec::new(),
                heading: Vec::new(),
                objects: vec![Vec::new(); 10],
                object_yaw,
            },
            state: initial,
            slots,
            hip,
            heading,
            phase,
            actions: Vec::new(),
        })
    }

    fn carry_point(&self, hip: Point3, heading: f64) -> Point3 {
        let (f, l, h) = self.p.carry;
        let (s, c) = heading.sin_cos();
        Point3::new(
            hip.x + c * f - s * l,
            hip.y + s * f + c * l,
            h + 0.5 * (hip.z - self.p.gait.hip_height),
        )
    }

    /// Appends one frame; the held object follows the hand unless `held_at` places it.
    fn push(&mut self, held_at: Option<Point3>) {
        self.motion.person.push(self.hip);
        self.motion.heading.push(self.heading);
        let carry = self.carry_point(self.hip, self.heading);
        for o in Object::ALL {
            let p = match (self.state.location(o), self.slots[o.index()]) {
                (Location::Person, _) => held_at.unwrap_or(carry),
                (_, Some(s)) => s.at,
                (_, None) => unreachable!("an object not held has a slot"),
            };
            self.motion.objects[o.index()].push(p);
        }
    }

    fn frame(&self) -> usize {
        self.motion.person.len().saturating_sub(1)
    }

    fn stand(&mut self, secs: f64) {
        let n = (secs / self.dt).round().max(1.0) as usize;
        for _ in 0..n {
            self.push(None);
        }
    }

    /// The headings of a turn on the spot towards `target`.
    fn turn_headings(&self, target: Point) -> Vec<f64> {
        let want = (target.y - self.hip.y).atan2(target.x - self.hip.x);
        let d = angle_diff(self.heading, want);
        let secs = 0.25 + 0.35 * d.abs() / std::f64::consts::PI;
        let n = (secs / self.dt).round().max(1.0) as usize;
        let h0 = self.heading;
        (1..=n).map(|k| h0 + d * min_jerk(k as f64 / n as f64)).collect()
    }

    fn turn_to(&mut self, target: Point) {
        for h in self.turn_headings(target) {
            self.heading = h;
            self.push(None);
        }
    }

    /// Walks to `goal`. A walk that would skim a zone's boundary (come within a centimetre
    /// of entering or leaving a zone without doing so) is walked differently: where the
    /// person is would otherwise depend on millimetres, and its own log would not be
    /// well defined.
    fn walk_to(&mut self, goal: Point) -> Result<(), DemoError> {
        let from = self.hip.plane();
        if from.distance(goal) < 0.02 {
            return Ok(());
        }
        let mut attempt = 0;
        let poses = loop {
            attempt += 1;
            let (turn, poses) = self.plan_walk(from, goal)?;
            let mut hips: Vec<Point3> = turn.iter().map(|_| self.hip).collect();
            hips.extend(poses.iter().map(|p| p.hip));
            if attempt >= 30 || !skims_a_zone(self.scene, &hips, ZONE_MARGIN) {
                break (turn, poses);
            }
        };
        let (turn, poses) = poses;
        for h in turn {
            self.heading = h;
            self.push(None);
        }
        for pose in poses {
            self.hip = pose.hip;
            self.heading = pose.heading;
            self.push(None);
        }
        Ok(())
    }

    /// One way of walking from `from` to `goal`: the headings of the turn towards the way
    /// ahead, then the poses of the walk.
    fn plan_walk(&mut self, from: Point, goal: Point) -> Result<(Vec<f64>, Vec<crate::walk::Pose>), DemoError> {
        let clearance = self.p.body.clearance;
        let mut path = route(self.scene, from, goal, clearance, &mut self.rng)?;
        if self.rng.random_bool(self.p.detour) {
            // a detour through a free point off the way
            for _ in 0..50 {
                let mid = from.lerp(goal, 0.5);
                let via = Point::new(
                    mid.x + self.rng.random_range(-1.0..1.0),
                    mid.y + self.rng.random_range(-1.0..1.0),
                );
                if is_free(self.scene, via, clearance + 0.05) && via.distance(from) > 0.3 && via.distance(goal) > 0.3 {
                    let mut first = route(self.scene, from, via, clearance, &mut self.rng)?;
                    let second = route(self.scene, via, goal, clearance, &mut self.rng)?;
                    first.extend_from_slice(&second[1..]);
                    path = first;
                    break;
                }
            }
        }
        let dense = rounded(self.scene, &path, self.p.gait.corner, self.scene.person().radius);
        let pause = self
            .rng
            .random_bool(self.p.hesitate)
            .then(|| (self.rng.random_range(0.25..0.75), self.rng.random_range(0.4..1.5)));
        let mut gait = self.p.gait;
        gait.speed *= self.rng.random_range(0.9..1.1);
        // face the way ahead before setting off
        let ahead = dense.iter().find(|q| q.distance(from) > 0.3).copied().unwrap_or(goal);
        let turn = self.turn_headings(ahead);
        let start_heading = turn.last().copied().unwrap_or(self.heading);
        let mut phase = self.phase;
        let poses = walk(&dense, &gait, self.dt, pause, start_heading, &mut phase);
        self.phase = phase;
        Ok((turn, poses))
    }

    fn grasp(&mut self, o: Object) {
        let Some(slot) = self.slots[o.index()] else {
            unreachable!("grasp of an object that is held")
        };
        self.turn_to(slot.at.plane());
        let pause = self.rng.random_range(self.p.pause_s.0..self.p.pause_s.1);
        self.stand(pause);
        let secs = self.rng.random_range(self.p.handling_s.0..self.p.handling_s.1);
        let n = (secs / self.dt).round().max(2.0) as usize;
        let from = slot.at;
        self.state = match self.state.with_location(o, Location::Person) {
            Ok(s) => s,
            Err(_) => unreachable!("nothing else is held at a grasp"),
        };
        let to = self.carry_point(self.hip, self.heading);
        for k in 1..=n {
            let s = min_jerk(k as f64 / n as f64);
            let mut p = from.lerp(to, s);
            p.z += 0.06 * (std::f64::consts::PI * s).sin();
            self.push(Some(p));
            if k == 1 {
                self.actions.push(Event {
                    frame: self.frame(),
                    kind: EventKind::Grasp {
                        object: o,
                        from: slot.location,
                    },
                });
            }
        }
        self.slots[o.index()] = None;
    }

    fn release(&mut self, o: Object, slot: Slot) {
        self.turn_to(slot.at.plane());
        let secs = self.rng.random_range(self.p.handling_s.0..self.p.handling_s.1);
        let n = (secs / self.dt).round().max(2.0) as usize;
        let from = self.carry_point(self.hip, self.heading);
        for k in 1..=n {
            let s = min_jerk(k as f64 / n as f64);
            let mut p = from.lerp(slot.at, s);
            p.z += 0.06 * (std::f64::consts::PI * s).sin();
            if k < n {
                self.push(Some(p));
            }
        }
        self.state = match self.state.with_location(o, slot.location) {
            Ok(s) => s,
            Err(_) => unreachable!("a release leaves nothing held"),
        };
        self.slots[o.index()] = Some(slot);
        self.push(None);
        self.actions.push(Event {
            frame: self.frame(),
            kind: EventKind::Release {
                object: o,
                to: slot.location,
            },
        });
        let pause = self.rng.random_range(self.p.pause_s.0..self.p.pause_s.1);
        self.stand(pause);
    }

    fn taken(&self) -> Vec<(Object, Slot)> {
        Object::ALL
            .iter()
            .filter_map(|o| self.slots[o.index()].map(|s| (*o, s)))
            .collect()
    }

    /// Acts out the task; returns the motion and the demonstrator's own log of grasps and
    /// releases (zones are added by [`zone_log`]).
    pub(crate) fn run(mut self, task: Task) -> Result<(Motion, Vec<Event>), DemoError> {
        let goal = task.goal();
        for o in Object::ALL {
            if let Some(l) = goal.required_location(o)
                && !self.scene.surface(l).accepts().contains(&o.kind())
            {
                return Err(DemoError::Infeasible {
                    task,
                    object: o,
                    location: l,
                });
            }
        }
        let start = self.rng.random_range(0.3..1.0);
        self.stand(start);
        let mut moves = 0;
        loop {
            let positions: [Point; 10] = Object::ALL.map(|o| match self.slots[o.index()] {
                Some(s) => s.at.plane(),
                None => self.hip.plane(),
            });
            let Some((o, to)) = next_move(
                self.scene,
                &goal,
                &self.state,
                self.hip.plane(),
                &positions,
                &self.p,
                &mut self.rng,
            ) else {
                break;
            };
            moves += 1;
            if moves > 40 {
                return Err(DemoError::Unfinished { task, moves });
            }
            if self.state.location(o) != Location::Person {
                let Some(slot) = self.slots[o.index()] else {
                    unreachable!("an object on a surface has a slot")
                };
                let spot = spot_for(self.scene, &slot, &self.p.body).ok_or(DemoError::NoSlot {
                    object: o,
                    location: slot.location,
                })?;
                self.walk_to(spot)?;
                self.grasp(o);
            }
            let taken = self.taken();
            let near = Some(self.hip.plane());
            let slot =
                free_slot(self.scene, to, o, &taken, &self.p.body, near, &mut self.rng).ok_or(DemoError::NoSlot {
                    object: o,
                    location: to,
                })?;
            let spot = spot_for(self.scene, &slot, &self.p.body).ok_or(DemoError::NoSlot {
                object: o,
                location: to,
            })?;
            self.walk_to(spot)?;
            self.release(o, slot);
        }
        let end = self.rng.random_range(0.5..1.5);
        self.stand(end);
        Ok((self.motion, self.actions))
    }
}

/// A random free standing position in `zone`, well inside its circle (or well away from
/// every circle for the away zone).
fn start_position(scene: &Scene, zone: Zone, clearance: f64, rng: &mut impl Rng) -> Point {
    let (w, d) = scene.size();
    for _ in 0..10_000 {
        let p = Point::new(rng.random_range(0.0..w), rng.random_range(0.0..d));
        if !is_free(scene, p, clearance + 0.02) {
            continue;
        }
        let ok = match scene.zone_circle(zone) {
            Some(c) => c.center.distance(p) <= c.radius - 0.15,
            None => Zone::ALL[..3].iter().all(|z| {
                scene
                    .zone_circle(*z)
                    .is_some_and(|c| c.center.distance(p) > c.radius + scene.zone_hysteresis() + 0.15)
            }),
        };
        if ok {
            return p;
        }
    }
    scene.way_point(zone)
}

/// How far from a zone's thresholds a walk keeps unless it crosses them, metres: ten times
/// the recording's marker noise.
const ZONE_MARGIN: f64 = 0.01;

/// Whether the hip path comes within `margin` of a zone threshold (a circle's radius, or
/// the radius plus the hysteresis) and leaves that band on the side it came from, or
/// starts or ends inside it.
pub(crate) fn skims_a_zone(scene: &Scene, hips: &[Point3], margin: f64) -> bool {
    let side = |d: f64, thr: f64| {
        if d < thr - margin {
            -1i8
        } else if d > thr + margin {
            1
        } else {
            0
        }
    };
    for z in &Zone::ALL[..3] {
        let Some(c) = scene.zone_circle(*z) else { continue };
        for thr in [c.radius, c.radius + scene.zone_hysteresis()] {
            let mut prev: Option<i8> = None;
            let mut entered_from = 0i8;
            for h in hips {
                let s = side(c.center.distance(h.plane()), thr);
                match prev {
                    None if s == 0 => return true,
                    Some(p) if p != 0 && s == 0 => entered_from = p,
                    Some(0) if s != 0 && s == entered_from => return true,
                    _ => {}
                }
                prev = Some(s);
            }
            if prev == Some(0) {
                return true;
            }
        }
    }
    false
}

/// The zone changes of the true hip path, by the scene's zones and hysteresis.
pub(crate) fn zone_log(scene: &Scene, motion: &Motion) -> Vec<Event> {
    let Some(first) = motion.person.first() else {
        return Vec::new();
    };
    let mut tracker = ZoneTracker::new(scene, first.plane());
    let mut out = Vec::new();
    for (f, p) in motion.person.iter().enumerate() {
        if let Some((from, to)) = tracker.update(p.plane()) {
            out.push(Event {
                frame: f,
                kind: EventKind::Zone { from, to },
            });
        }
    }
    out
}
