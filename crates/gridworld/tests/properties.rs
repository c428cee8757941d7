//! Property tests over random maps: every compiled world is a valid model, its ids
//! convert losslessly, and its stored form agrees with it.

use hirl_gridworld::{GridSpec, GridState, GridWorld, Moves, RewardSpec, Slip, StairwaySpec, TaskKind};
use hirl_mdp::{ActionId, FiniteMdp, Mdp, StateId, Transition, check_model};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A random spec: one or two floors of free and blocked cells, the task's marks on
/// distinct free cells, a stairway between the floors when there are two.
fn arb_spec() -> impl Strategy<Value = GridSpec> {
    (
        1usize..=2,
        2usize..=6,
        2usize..=6,
        proptest::collection::vec(any::<bool>(), 72),
        any::<bool>(),
        0usize..3,
        // a slip's success, its ends included: at 0 no move or stair step goes as aimed
        prop_oneof![1 => Just(0.0), 1 => Just(1.0), 4 => 0.0f64..=1.0],
        any::<bool>(),
        1u16..=3,
        any::<u64>(),
    )
        .prop_filter_map(
            "too few free cells",
            |(n_floors, rows, cols, walls, eight, slip, p, pick, length, pick_seed)| {
                let mut maps: Vec<Vec<Vec<char>>> = (0..n_floors)
                    .map(|f| {
                        (0..rows)
                            .map(|r| {
                                (0..cols)
                                    .map(|c| if walls[(f * 36 + r * 6 + c) % 72] { '#' } else { '.' })
                                    .collect()
                            })
                            .collect()
                    })
                    .collect();
                let mut free: Vec<(usize, usize, usize)> = Vec::new();
                for (f, m) in maps.iter().enumerate() {
                    for (r, line) in m.iter().enumerate() {
                        for (c, &ch) in line.iter().enumerate() {
                            if ch == '.' {
                                free.push((f, r, c));
                            }
                        }
                    }
                }
                let task = if pick {
                    TaskKind::PickAndDrop
                } else {
                    TaskKind::Navigate
                };
                let marks: &[char] = if pick { &['S', 'O', 'X'] } else { &['S', 'G'] };
                let mut stairways = Vec::new();
                let mut needed = marks.to_vec();
                if n_floors == 2 {
                    needed.extend(['^', 'v']);
                }
                if free.len() < needed.len() + 1 {
                    return None;
                }
                // deterministic choice of distinct cells from the seed
                let mut chosen = Vec::new();
                let mut x = pick_seed;
                for &mark in &needed {
                    let candidates: Vec<_> = free
                        .iter()
                        .filter(|cell| !chosen.contains(*cell))
                        .filter(|cell| match mark {
                            '^' => cell.0 == 0,
                            'v' => cell.0 == 1,
                            _ => true,
                        })
                        .copied()
                        .collect();
                    if candidates.is_empty() {
                        return None;
                    }
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    let cell = candidates[(x >> 33) as usize % candidates.len()];
                    chosen.push(cell);
                    maps[cell.0][cell.1][cell.2] = mark;
                }
                if n_floors == 2 {
                    let (foot, head) = (chosen[chosen.len() - 2], chosen[chosen.len() - 1]);
                    let t = |c: (usize, usize, usize)| (c.0 as u16, c.1 as u16, c.2 as u16);
                    stairways.push(StairwaySpec {
                        foot: t(foot),
                        head: t(head),
                        length,
                    });
                }
                let slip = match slip {
                    0 => Slip::Deterministic,
                    1 => Slip::Sideways { success: p },
                    _ => Slip::Uniform { success: p },
                };
                Some(GridSpec {
                    name: "random".into(),
                    task,
                    moves: if eight { Moves::Eight } else { Moves::Four },
                    slip,
                    rewards: RewardSpec {
                        step: -1.0,
                        diagonal: Some(-1.5),
                        goal: 3.0,
                    },
                    floors: maps
                        .into_iter()
                        .map(|m| m.into_iter().map(|line| line.into_iter().collect()).collect())
                        .collect(),
                    stairways,
                })
            },
        )
}

/// Equal rows up to the rounding of the stored model's reward averaging.
fn same_rows(a: &[Transition], b: &[Transition]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.next == y.next
                && x.done == y.done
                && (x.prob - y.prob).abs() < 1e-15
                && (x.reward - y.reward).abs() < 1e-12
        })
}

fn config() -> Config {
    Config {
        cases: 64,
        rng_seed: RngSeed::Fixed(4),
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_worlds_are_valid_and_round_trip(spec in arb_spec()) {
        let world = GridWorld::try_from(spec).unwrap();
        check_model(&world).unwrap();
        for s in StateId::all(world.n_states()) {
            let state = world.state(s).unwrap();
            prop_assert_eq!(world.state_id(state), Some(s));
            if let GridState::At { place, .. } = state {
                prop_assert_eq!(world.place_of(s), Some(place));
                prop_assert_eq!(world.cell_of(s), place.cell());
            }
        }
        // the start is the task's start cell with the empty closed hand
        prop_assert_eq!(world.start_state(), world.state_of_cell(world.task().start()).unwrap());
        let stored = FiniteMdp::from_model(&world).unwrap();
        for s in StateId::all(world.n_states()) {
            for a in ActionId::all(world.n_actions()) {
                let computed: Vec<_> = world.transitions(s, a).collect();
                prop_assert!(same_rows(stored.row(s, a), &computed), "{:?} {:?}", s, a);
            }
        }
        // every edge of the layout graph is a move some action can make
        for (p, q) in world.place_edges() {
            prop_assert!(p != q);
            let s = StateId::new(p * world.layers());
            let reachable = world.actions(s).any(|a| {
                world.transitions(s, a).any(|t| t.next.index() / world.layers() == q)
            });
            prop_assert!(reachable || world.is_terminal(s), "edge {} -> {}", p, q);
        }
        // and every move between two places is an edge
        let edges = world.place_edges();
        for s in StateId::all(world.n_states()) {
            for a in world.actions(s) {
                for t in world.transitions(s, a) {
                    let (p, q) = (world.place_of(s), world.place_of(t.next));
                    if let (Some(p), Some(q)) = (p, q) && p != q {
                        let (i, j) = (world.layout().place_index(p).unwrap(), world.layout().place_index(q).unwrap());
                        prop_assert!(edges.binary_search(&(i, j)).is_ok(), "{} -> {} missing", p, q);
                    }
                }
            }
        }
    }
}
