//! Who the demonstrator is on a given day: its body, its gait, and its noisy preferences —
//! which object it takes next (by distance, by the order it likes to carry kinds of things,
//! by colour), which shelf it puts things on, how often it hesitates or detours. Also the
//! initial states it starts from.

use crate::layout::Body;
use crate::walk::Gait;
use hirl_scene::{Goal, Location, Object, ObjectKind, Point, Scene, Task, WorldState, Zone};
use rand::{Rng, RngExt};

/// One demonstrator's habits, drawn afresh for every demonstration.
#[derive(Debug, Clone)]
pub(crate) struct Personality {
    pub(crate) body: Body,
    pub(crate) gait: Gait,
    /// Liking for carrying each kind first (added to the score).
    pub(crate) kind_bias: [f64; 3],
    /// Rank of each colour in the order it picks colours (0 = favourite).
    pub(crate) color_rank: [usize; 4],
    /// Score lost per colour rank.
    pub(crate) color_weight: f64,
    /// Score lost per metre walked.
    pub(crate) distance_weight: f64,
    /// Scale of the random part of a choice.
    pub(crate) temperature: f64,
    /// Probability of putting a cup / plate / jug or bowl on the small shelf rather than the
    /// big one, when both accept it.
    pub(crate) small_shelf: [f64; 3],
    /// Probability of a hesitation on a walk.
    pub(crate) hesitate: f64,
    /// Probability of a detour on a walk.
    pub(crate) detour: f64,
    /// Where a held object is relative to the hip: forward, left, height (metres).
    pub(crate) carry: (f64, f64, f64),
    /// Duration of a lift or a placement, seconds.
    pub(crate) handling_s: (f64, f64),
    /// Pause before a grasp and after a release, seconds.
    pub(crate) pause_s: (f64, f64),
}

impl Personality {
    pub(crate) fn sample(scene: &Scene, rng: &mut impl Rng) -> Personality {
        let clearance = scene.person().radius + rng.random_range(0.03..0.08);
        let mut color_rank = [0, 1, 2, 3];
        for i in (1..4).rev() {
            color_rank.swap(i, rng.random_range(0..=i));
        }
        Personality {
            body: Body {
                clearance,
                stand_off: clearance + rng.random_range(0.02..0.06),
                reach: rng.random_range(0.70..0.80),
            },
            gait: Gait {
                speed: rng.random_range(1.0..1.35),
                accel: rng.random_range(0.9..1.4),
                lateral_accel: rng.random_range(0.6..1.0),
                corner: rng.random_range(0.25..0.45),
                sway: rng.random_range(0.015..0.03),
                bob: rng.random_range(0.01..0.02),
                stride_hz: rng.random_range(0.85..1.0),
                hip_height: rng.random_range(0.92..1.05),
            },
            kind_bias: [0; 3].map(|_| rng.random_range(-0.6..0.6)),
            color_rank,
            color_weight: rng.random_range(0.0..0.5),
            distance_weight: rng.random_range(0.6..1.4),
            temperature: rng.random_range(0.15..0.5),
            small_shelf: [0; 3].map(|_| rng.random_range(0.15..0.85)),
            hesitate: rng.random_range(0.03..0.15),
            detour: rng.random_range(0.02..0.1),
            carry: (
                rng.random_range(0.25..0.35),
                rng.random_range(-0.15..0.15),
                rng.random_range(0.90..1.00),
            ),
            handling_s: (0.5, rng.random_range(0.7..1.0)),
            pause_s: (0.15, rng.random_range(0.4..0.7)),
        }
    }
}

/// Where an object of `kind` can go when it goes to "the shelves".
pub(crate) fn shelves_for(scene: &Scene, kind: ObjectKind) -> Vec<Location> {
    [Location::BigShelf, Location::SmallShelf]
        .into_iter()
        .filter(|l| scene.surface(*l).accepts().contains(&kind))
        .collect()
}

fn pick_shelf(scene: &Scene, kind: ObjectKind, p: &Personality, rng: &mut impl Rng) -> Option<Location> {
    let shelves = shelves_for(scene, kind);
    match shelves.as_slice() {
        [] => None,
        [one] => Some(*one),
        _ => Some(if rng.random_bool(p.small_shelf[kind.index()]) {
            Location::SmallShelf
        } else {
            Location::BigShelf
        }),
    }
}

fn gumbel(rng: &mut impl Rng) -> f64 {
    let u: f64 = rng.random_range(1e-12..1.0);
    -(-u.ln()).ln()
}

/// The next object to carry and where to, or `None` when the goal holds. `positions`
/// gives where each object is now.
pub(crate) fn next_move(
    scene: &Scene,
    goal: &Goal,
    state: &WorldState,
    hip: Point,
    positions: &[Point; 10],
    p: &Personality,
    rng: &mut impl Rng,
) -> Option<(Object, Location)> {
    if let Some(h) = state.held() {
        return Some((h, destination_of_held(scene, goal, state, h, p, rng)));
    }
    if goal.is_satisfied(state) {
        return None;
    }
    let mut candidates: Vec<(Object, Location)> = Vec::new();
    for (o, l) in goal.misplaced(state) {
        candidates.push((o, l));
    }
    for kind in ObjectKind::ALL {
        let surplus = goal.table_surplus(state, kind);
        for o in kind.objects() {
            let at = state.location(o);
            if surplus > 0 && at == Location::Table {
                if let Some(s) = pick_shelf(scene, kind, p, rng) {
                    candidates.push((o, s));
                }
            } else if surplus < 0 && at.is_shelf() {
                candidates.push((o, Location::Table));
            }
        }
    }
    let score = |o: Object, to: Location, rng: &mut dyn FnMut() -> f64| {
        let at = positions[o.index()];
        let dest = scene.surface(to).footprint().center();
        let walk = hip.distance(at) + at.distance(dest);
        let color = o
            .color()
            .map_or(0.0, |c| p.color_rank[c.index()] as f64 * p.color_weight);
        -p.distance_weight * walk + p.kind_bias[o.kind().index()] - color + p.temperature * rng()
    };
    let mut noise = || gumbel(rng);
    candidates
        .into_iter()
        .map(|(o, l)| (score(o, l, &mut noise), o, l))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, o, l)| (o, l))
}

fn destination_of_held(
    scene: &Scene,
    goal: &Goal,
    state: &WorldState,
    held: Object,
    p: &Personality,
    rng: &mut impl Rng,
) -> Location {
    if let Some(l) = goal.required_location(held) {
        return l;
    }
    let kind = held.kind();
    let shelf = pick_shelf(scene, kind, p, rng).unwrap_or(Location::Table);
    match goal.table_count(kind) {
        Some(c) if state.count(kind, Location::Table) < c => Location::Table,
        Some(_) => shelf,
        None => shelf,
    }
}

/// Moves still needed to reach the goal from a state with nothing held.
pub(crate) fn moves_needed(goal: &Goal, state: &WorldState) -> usize {
    let misplaced = goal.misplaced(state).len();
    let counts: usize = ObjectKind::ALL
        .iter()
        .map(|k| goal.table_surplus(state, *k).unsigned_abs() as usize)
        .sum();
    misplaced + counts
}

/// A surface for `object`, drawn with `p_table` for the table and evenly among the shelves
/// that accept it.
fn random_surface(scene: &Scene, object: Object, p_table: f64, rng: &mut impl Rng) -> Location {
    let shelves = shelves_for(scene, object.kind());
    if shelves.is_empty() || rng.random_bool(p_table) {
        Location::Table
    } else {
        shelves[rng.random_range(0..shelves.len())]
    }
}

/// A random initial state for `task` that does not already fulfil it, with nothing held and
/// every object on a surface that accepts it; the zone is drawn uniformly. Setting tasks
/// start mostly from the shelves, clearing from a laden table.
pub fn random_initial(scene: &Scene, task: Task, rng: &mut impl Rng) -> WorldState {
    let goal = task.goal();
    let p_table = match task.number() {
        1..=4 => 0.12,
        5 => 0.6,
        _ => 0.35,
    };
    loop {
        let mut locations = [Location::Table; 10];
        for o in Object::ALL {
            locations[o.index()] = random_surface(scene, o, p_table, rng);
        }
        let zone = Zone::ALL[rng.random_range(0..4)];
        let Ok(s) = WorldState::new(locations, zone) else {
            continue;
        };
        if !goal.is_satisfied(&s) {
            return s;
        }
    }
}

/// The most carries `task` can need: one per constrained object for a placement goal; for a
/// count goal, per kind the larger of the required number on the table and the rest.
pub fn max_moves(task: Task) -> usize {
    let goal = task.goal();
    let placed = Object::ALL
        .iter()
        .filter(|o| goal.required_location(**o).is_some())
        .count();
    let counted: usize = ObjectKind::ALL
        .iter()
        .filter_map(|k| goal.table_count(*k).map(|c| usize::from(c.max(k.count() - c))))
        .sum();
    placed + counted
}

/// A random initial state from which `task` needs exactly `moves` carries (clamped to
/// `1..=max_moves(task)`), made by undoing carries from a random state that fulfils the
/// goal. Used for short recordings.
pub fn initial_near_goal(scene: &Scene, task: Task, moves: usize, rng: &mut impl Rng) -> WorldState {
    let goal = task.goal();
    let moves = moves.clamp(1, max_moves(task));
    loop {
        // a random state fulfilling the goal
        let mut s = random_initial(scene, task, rng);
        for _ in 0..200 {
            if goal.is_satisfied(&s) {
                break;
            }
            let o = Object::ALL[rng.random_range(0..10)];
            let to = match goal.required_location(o) {
                Some(l) => l,
                None => match goal.table_surplus(&s, o.kind()) {
                    x if x > 0 && s.location(o) == Location::Table => random_surface(scene, o, 0.0, rng),
                    x if x < 0 && s.location(o).is_shelf() => Location::Table,
                    _ => continue,
                },
            };
            if scene.surface(to).accepts().contains(&o.kind())
                && let Ok(next) = s.with_location(o, to)
            {
                s = next;
            }
        }
        if !goal.is_satisfied(&s) {
            continue;
        }
        // undo carries one at a time, each adding one needed move
        for _ in 0..500 {
            if moves_needed(&goal, &s) >= moves {
                break;
            }
            let o = Object::ALL[rng.random_range(0..10)];
            let to = random_surface(scene, o, 0.5, rng);
            if to == s.location(o) {
                continue;
            }
            let Ok(next) = s.with_location(o, to) else { continue };
            if moves_needed(&goal, &next) == moves_needed(&goal, &s) + 1 {
                s = next;
            }
        }
        if moves_needed(&goal, &s) == moves {
            return s.with_zone(Zone::ALL[rng.random_range(0..4)]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_scene::Color;
    use rand::SeedableRng;

    fn chacha(seed: u64) -> rand_chacha::ChaCha8Rng {
        rand_chacha::ChaCha8Rng::seed_from_u64(seed)
    }

    /// A demonstrator that weighs only walking, one metre per point of score.
    fn walker(scene: &Scene) -> Personality {
        Personality {
            kind_bias: [0.0; 3],
            color_weight: 0.0,
            distance_weight: 1.0,
            temperature: 0.0,
            ..Personality::sample(scene, &mut chacha(0))
        }
    }

    /// Everything on the big shelf, away from every zone: table for one wants one of each
    /// kind brought, so every object is a candidate, each to the table.
    fn all_on_the_big_shelf() -> WorldState {
        WorldState::new([Location::BigShelf; 10], Zone::Away).unwrap()
    }

    fn choose(scene: &Scene, p: &Personality, positions: &[Point; 10], rng: &mut impl Rng) -> Object {
        let goal = Task::TableForOne.goal();
        let hip = Point::new(1.0, 1.0);
        let (o, to) = next_move(scene, &goal, &all_on_the_big_shelf(), hip, positions, p, rng).unwrap();
        assert_eq!(to, Location::Table);
        o
    }

    #[test]
    fn the_next_carry_is_the_shortest_walk_from_the_hip_by_the_object_to_its_place() {
        let scene = Scene::lab();
        let far = Point::new(0.3, 3.5);
        let mut positions = [far; 10];
        // at the hip but 2.19 m from the table, against 3.54 m away but 1.35 m from it
        positions[Object::Bowl.index()] = Point::new(1.0, 1.0);
        positions[Object::Cup(Color::Red).index()] = Point::new(3.5, 3.5);
        assert_eq!(
            choose(&scene, &walker(&scene), &positions, &mut chacha(1)),
            Object::Bowl
        );
        // the walk counts as much as the distance weight says: against a liking for cups of
        // 3 points, a cup 2.9 m farther is still taken, one 3.1 m farther is not
        let p = Personality {
            kind_bias: [3.0, 0.0, 0.0],
            ..walker(&scene)
        };
        let hip = Point::new(1.0, 1.0);
        let table = scene.surface(Location::Table).footprint().center();
        for (farther, taken) in [(2.9, Object::Cup(Color::Red)), (3.1, Object::Bowl)] {
            // the bowl at the hip; the red cup on the ellipse with foci at the hip and the
            // table whose walk is `farther` longer, at the end of its minor axis
            let focal = hip.distance(table) / 2.0;
            let b = ((focal + farther / 2.0).powi(2) - focal.powi(2)).sqrt();
            let (mid, normal) = (hip.lerp(table, 0.5), Point::new(hip.y - table.y, table.x - hip.x));
            let cup = Point::new(
                mid.x + normal.x / (2.0 * focal) * b,
                mid.y + normal.y / (2.0 * focal) * b,
            );
            assert!((hip.distance(cup) + cup.distance(table) - 2.0 * focal - farther).abs() < 1e-9);
            let mut at = [Point::new(1.0, 9.0); 10];
            at[Object::Bowl.index()] = hip;
            at[Object::Cup(Color::Red).index()] = cup;
            assert_eq!(choose(&scene, &p, &at, &mut chacha(2)), taken, "{farther} m farther");
        }
    }

    #[test]
    fn with_walks_alike_the_liked_kind_then_the_liked_colour_goes_first() {
        let scene = Scene::lab();
        let positions = [Point::new(0.9, 2.5); 10];
        let plates = Personality {
            kind_bias: [0.0, 0.2, 0.0],
            ..walker(&scene)
        };
        assert_eq!(
            choose(&scene, &plates, &positions, &mut chacha(3)).kind(),
            ObjectKind::Plate
        );
        // red first, then green, pink, blue; the jug and the bowl disliked
        let red = Personality {
            kind_bias: [0.0, 0.0, -1.0],
            color_rank: [3, 2, 0, 1],
            color_weight: 0.2,
            ..walker(&scene)
        };
        assert_eq!(
            choose(&scene, &red, &positions, &mut chacha(4)).color(),
            Some(Color::Red)
        );
        // the favourite colour among cups only
        let cups = Personality {
            kind_bias: [0.5, 0.0, 0.0],
            ..red.clone()
        };
        assert_eq!(
            choose(&scene, &cups, &positions, &mut chacha(5)),
            Object::Cup(Color::Red)
        );
    }

    #[test]
    fn a_noisy_choice_takes_each_candidate_by_its_softmax_share() {
        // Gumbel noise of scale T on each score: a candidate wins with probability
        // e^{s/T} / Σ e^{s'/T}; here one against three alike, Δ behind it
        let scene = Scene::lab();
        let t = 0.3;
        let p = Personality {
            temperature: t,
            ..walker(&scene)
        };
        let hip = Point::new(1.0, 1.0);
        let table = scene.surface(Location::Table).footprint().center();
        let behind = Point::new(1.0, 0.9);
        let mut positions = [Point::new(1.0, 9.0); 10];
        positions[Object::Jug.index()] = hip;
        for o in [Object::Bowl, Object::Cup(Color::Red), Object::Plate(Color::Blue)] {
            positions[o.index()] = behind;
        }
        let walk = |o: Point| hip.distance(o) + o.distance(table);
        let delta = walk(behind) - walk(hip);
        assert!(delta > 0.05 && delta < 0.3, "{delta}");
        let want = 1.0 / (1.0 + 3.0 * (-delta / t).exp());
        let mut rng = chacha(6);
        let draws = 6000;
        let jugs = (0..draws)
            .filter(|_| choose(&scene, &p, &positions, &mut rng) == Object::Jug)
            .count() as f64
            / draws as f64;
        // (noise taken off the scores instead would give the jug 0.04–0.08 more)
        assert!((jugs - want).abs() < 0.025, "{jugs:.3} against {want:.3}");
    }

    #[test]
    fn without_a_shelf_for_a_kind_it_stays_on_the_table() {
        // a big shelf that takes no plates: no shelf is left for them
        let scene = Scene::from_ron(&Scene::lab_ron().replace(
            "levels: [0.35, 0.75, 1.15, 1.55], body",
            "levels: [0.35, 0.75, 1.15, 1.55], accepts: Some([Cup, JugBowl]), body",
        ))
        .unwrap();
        assert!(shelves_for(&scene, ObjectKind::Plate).is_empty());
        let p = walker(&scene);
        let mut rng = chacha(10);
        assert_eq!(pick_shelf(&scene, ObjectKind::Plate, &p, &mut rng), None);
        // a plate in hand when clearing the table goes back to the table
        let mut at = [Location::Table; 10];
        at[Object::Plate(Color::Green).index()] = Location::Person;
        let state = WorldState::new(at, Zone::Table).unwrap();
        let goal = Task::ClearTable.goal();
        let held = Object::Plate(Color::Green);
        assert_eq!(
            destination_of_held(&scene, &goal, &state, held, &p, &mut rng),
            Location::Table
        );
    }

    #[test]
    fn gumbel_noise_has_the_standard_gumbel_moments() {
        let mut rng = chacha(7);
        let n = 40_000;
        let x: Vec<f64> = (0..n).map(|_| gumbel(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Euler's constant and π² / 6
        assert!((mean - 0.577_215_7).abs() < 0.03, "mean {mean}");
        assert!(
            (var - std::f64::consts::PI.powi(2) / 6.0).abs() < 0.08,
            "variance {var}"
        );
        // P(G ≤ 0) = e^{−1}
        let below = x.iter().filter(|v| **v <= 0.0).count() as f64 / n as f64;
        assert!((below - (-1f64).exp()).abs() < 0.01, "{below}");
    }

    #[test]
    fn a_shelf_is_picked_by_the_persons_odds_among_those_that_accept_the_kind() {
        let scene = Scene::lab();
        let p = Personality {
            small_shelf: [0.8, 0.8, 0.3],
            ..walker(&scene)
        };
        let mut rng = chacha(8);
        let draws = 4000;
        for (kind, small) in [
            (ObjectKind::Cup, 0.8),
            (ObjectKind::JugBowl, 0.3),
            (ObjectKind::Plate, 0.0),
        ] {
            let share = (0..draws)
                .filter(|_| pick_shelf(&scene, kind, &p, &mut rng) == Some(Location::SmallShelf))
                .count() as f64
                / draws as f64;
            assert!((share - small).abs() < 0.025, "{kind:?}: {share:.3} on the small shelf");
        }
        assert_eq!(
            pick_shelf(&scene, ObjectKind::Plate, &p, &mut rng),
            Some(Location::BigShelf)
        );
    }

    #[test]
    fn a_person_is_drawn_within_human_ranges_and_every_colour_order_occurs() {
        let scene = Scene::lab();
        let mut rng = chacha(9);
        let radius = scene.person().radius;
        let mut orders = std::collections::BTreeSet::new();
        let mut fav = [0usize; 4];
        for _ in 0..600 {
            let p = Personality::sample(&scene, &mut rng);
            let b = p.body;
            assert!((0.03..0.08).contains(&(b.clearance - radius)), "{b:?}");
            assert!((0.02..0.06).contains(&(b.stand_off - b.clearance)), "{b:?}");
            assert!((0.70..0.80).contains(&b.reach), "{b:?}");
            let g = p.gait;
            assert!((1.0..1.35).contains(&g.speed), "{g:?}");
            assert!((0.92..1.05).contains(&g.hip_height), "{g:?}");
            assert!((0.85..1.0).contains(&g.stride_hz), "{g:?}");
            let mut ranks = p.color_rank;
            ranks.sort_unstable();
            assert_eq!(ranks, [0, 1, 2, 3]);
            orders.insert(p.color_rank);
            fav[p.color_rank.iter().position(|r| *r == 0).unwrap()] += 1;
            assert!(p.handling_s.0 < p.handling_s.1 && p.pause_s.0 < p.pause_s.1);
        }
        assert_eq!(orders.len(), 24, "every order of the four colours");
        for n in fav {
            assert!((110..190).contains(&n), "a colour favourite {n} times of 600");
        }
    }

    #[test]
    fn initial_states_respect_the_shelves_and_the_goal() {
        let scene = Scene::lab();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for task in Task::ALL {
            for _ in 0..20 {
                let s = random_initial(&scene, task, &mut rng);
                assert!(!task.goal().is_satisfied(&s));
                assert!(s.held().is_none());
                assert!(moves_needed(&task.goal(), &s) <= max_moves(task));
                for o in Object::ALL {
                    assert!(scene.surface(s.location(o)).accepts().contains(&o.kind()), "{s}");
                }
            }
            for k in 1..=3 {
                let s = initial_near_goal(&scene, task, k, &mut rng);
                assert_eq!(
                    moves_needed(&task.goal(), &s),
                    k.min(max_moves(task)),
                    "task {task}: {s}"
                );
            }
        }
    }
}
