//! The three domains of `fixtures/domains/`: their shapes, dynamics, encodings and tasks.

use hirl_gridworld::{
    Arm, Cell, Dir, GridAction, GridError, GridState, GridWorld, Hand, Landmark, Place, Task, TaskKind, parse_domain,
};
use hirl_mdp::{ActionId, FiniteMdp, Mdp, StateId, ValueIteration, check_model, rng_stream, sample_trajectory};

const TWO_ROOMS: &str = include_str!("../../../fixtures/domains/two_rooms.ron");
const THREE_ROOMS: &str = include_str!("../../../fixtures/domains/three_rooms.ron");
const FOUR_ROOMS: &str = include_str!("../../../fixtures/domains/four_rooms.ron");
const GOLDEN: &str = include_str!("../../../fixtures/expected/betweenness_two_rooms.json");

fn row(world: &GridWorld, cell: Cell, action: GridAction) -> Vec<(GridState, f64, f64)> {
    let s = world.state_of_cell(cell).unwrap();
    row_of(world, s, action)
}

fn row_of(world: &GridWorld, s: StateId, action: GridAction) -> Vec<(GridState, f64, f64)> {
    let a = world.action_id(action).unwrap();
    world
        .transitions(s, a)
        .map(|t| (world.state(t.next).unwrap(), t.prob, t.reward))
        .collect()
}

fn at(floor: u16, r: u16, c: u16) -> GridState {
    GridState::at_cell(Cell::new(floor, r, c))
}

/// Every fixture is a valid model, its ids convert losslessly, and its stored form has
/// the same rows.
#[test]
fn fixtures_are_valid_models_with_lossless_ids() {
    for text in [TWO_ROOMS, THREE_ROOMS, FOUR_ROOMS] {
        assert!(text.trim_start().starts_with("//"), "a fixture begins with a comment");
        let world = parse_domain(text).unwrap();
        check_model(&world).unwrap();
        for s in StateId::all(world.n_states()) {
            let state = world.state(s).unwrap();
            assert_eq!(world.state_id(state), Some(s), "{state:?}");
        }
        assert_eq!(world.state(StateId::new(world.n_states())), None);
        let stored = FiniteMdp::from_model(&world).unwrap();
        for s in StateId::all(world.n_states()) {
            for a in ActionId::all(world.n_actions()) {
                let computed: Vec<_> = world.transitions(s, a).collect();
                let stored = stored.row(s, a);
                assert_eq!(stored.len(), computed.len());
                for (x, y) in stored.iter().zip(&computed) {
                    // the stored model averages merged rewards: equal up to rounding
                    assert!(x.next == y.next && x.prob == y.prob && (x.reward - y.reward).abs() < 1e-12);
                }
            }
        }
        assert_eq!(stored.initial_distribution(), world.initial_distribution());
    }
}

#[test]
fn two_rooms_is_the_reference_layout_with_eight_moves() {
    let world = parse_domain(TWO_ROOMS).unwrap();
    assert_eq!(world.n_states(), 55);
    let names: Vec<&str> = world.action_set().iter().map(|a| a.name()).collect();
    assert_eq!(names, ["N", "E", "S", "W", "NE", "NW", "SE", "SW"]);
    // the free cells are those of bench_graph.py's ROOMS, as recorded in the golden file
    let golden: serde_json::Value = serde_json::from_str(GOLDEN).unwrap();
    let rows: Vec<&str> = golden["layout"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    let map = world.layout().floor_map(0, |_| Some(()));
    assert_eq!(map.len(), rows.len());
    for (r, line) in rows.iter().enumerate() {
        for (c, ch) in line.chars().enumerate() {
            assert_eq!(map[r][c].is_some(), ch == '.', "row {r} col {c}");
        }
    }
    assert_eq!(world.layout().doorways(), vec![Cell::new(0, 2, 4)]);
    assert_eq!(
        *world.task(),
        Task::Navigate {
            start: Cell::new(0, 5, 0),
            goal: Cell::new(0, 0, 9)
        }
    );
    // deterministic, diagonal moves cost 1.2, the goal pays 10 on top
    assert_eq!(
        row(&world, Cell::new(0, 3, 3), GridAction::Move(Dir::NE)),
        vec![(at(0, 2, 4), 1.0, -1.2)]
    );
    assert_eq!(
        row(&world, Cell::new(0, 1, 9), GridAction::Move(Dir::N)),
        vec![(at(0, 0, 9), 1.0, 9.0)]
    );
    // into the wall: stay
    assert_eq!(
        row(&world, Cell::new(0, 3, 3), GridAction::Move(Dir::E)),
        vec![(at(0, 3, 3), 1.0, -1.0)]
    );
    let goal = world.state_of_cell(Cell::new(0, 0, 9)).unwrap();
    assert!(world.is_terminal(goal) && world.actions(goal).next().is_none());
    // undiscounted optimum from the start: 9 moves through the doorway, 5 of them
    // diagonal: −5·1.2 − 4·1 + 10 = 0
    let v = ValueIteration::new(1.0).epsilon(1e-12).solve(&world).unwrap();
    assert!(v.converged);
    assert!(v.values[world.start_state().index()].abs() < 1e-9);
    // one step from the goal: −1 + 10
    let next_to_goal = world.state_of_cell(Cell::new(0, 1, 9)).unwrap();
    assert!((v.values[next_to_goal.index()] - 9.0).abs() < 1e-9);
}

#[test]
fn four_rooms_has_104_cells_four_hallways_and_slips_before_the_move() {
    let world = parse_domain(FOUR_ROOMS).unwrap();
    assert_eq!(world.n_states(), 104);
    assert_eq!(world.n_actions(), 4);
    assert_eq!(
        world.layout().doorways(),
        vec![
            Cell::new(0, 3, 6),
            Cell::new(0, 6, 2),
            Cell::new(0, 7, 9),
            Cell::new(0, 10, 6)
        ]
    );
    let ninth = 1.0 / 9.0;
    let out = row(&world, Cell::new(0, 2, 2), GridAction::Move(Dir::N));
    let expect = [
        (at(0, 1, 2), 2.0 / 3.0),
        (at(0, 2, 1), ninth),
        (at(0, 2, 3), ninth),
        (at(0, 3, 2), ninth),
    ];
    assert_eq!(out.len(), 4);
    for ((s, p, r), (es, ep)) in out.iter().zip(expect) {
        assert_eq!(*s, es);
        assert!((p - ep).abs() < 1e-12, "{s:?}: {p} vs {ep}");
        assert_eq!(*r, 0.0);
    }
    // in the corner, north and west hit walls: stay with 2/3 + 1/9
    let out = row(&world, Cell::new(0, 1, 1), GridAction::Move(Dir::N));
    assert_eq!(out[0].0, at(0, 1, 1));
    assert!((out[0].1 - 7.0 / 9.0).abs() < 1e-12);
    // a hallway joins two rooms
    let out = row(&world, Cell::new(0, 3, 6), GridAction::Move(Dir::E));
    assert_eq!(out.iter().find(|o| o.0 == at(0, 3, 7)).map(|o| o.1), Some(2.0 / 3.0));
    let stay = out.iter().find(|o| o.0 == at(0, 3, 6)).unwrap().1;
    assert!((stay - 2.0 / 9.0).abs() < 1e-12);
    // entering the goal pays 1
    let out = row(&world, Cell::new(0, 8, 10), GridAction::Move(Dir::S));
    assert_eq!(out.iter().find(|o| o.0 == at(0, 9, 10)).map(|o| o.2), Some(1.0));
}

#[test]
fn three_rooms_encodes_place_and_hand_and_keeps_the_state_space_across_tasks() {
    let world = parse_domain(THREE_ROOMS).unwrap();
    let layout = world.layout();
    assert_eq!(layout.n_floors(), 3);
    for f in 0..3 {
        assert_eq!(layout.floor_size(f), Some((10, 10)));
    }
    assert_eq!(layout.stairways().len(), 2);
    assert!(layout.stairways().iter().all(|s| s.length == 3));
    let n_cells = layout.places().iter().filter(|p| p.cell().is_some()).count();
    assert_eq!(layout.n_places(), n_cells + 4);
    assert_eq!(world.n_states(), 4 * layout.n_places() + 1);
    let names: Vec<&str> = world.action_set().iter().map(|a| a.name()).collect();
    assert_eq!(
        names,
        [
            "N", "E", "S", "W", "GoUp", "GoDown", "OpenArm", "CloseArm", "Pickup", "Drop"
        ]
    );
    assert_eq!(layout.doorways().len(), 4);
    assert!(
        layout
            .landmarks()
            .contains(&(Cell::new(0, 1, 8), Landmark::StairFoot(0)))
    );
    // the encoding: 4 p + layer, Delivered last
    let p = layout.place_index(Place::Cell(Cell::new(1, 1, 1))).unwrap();
    let holding = Hand {
        arm: Arm::Closed,
        holding: true,
    };
    let s = world
        .state_id(GridState::At {
            place: Place::Cell(Cell::new(1, 1, 1)),
            hand: holding,
        })
        .unwrap();
    assert_eq!(s.index(), 4 * p + 3);
    assert_eq!(
        world.state_id(GridState::Delivered),
        Some(StateId::new(world.n_states() - 1))
    );
    assert!(world.is_terminal(StateId::new(world.n_states() - 1)));
    let terminals = StateId::all(world.n_states()).filter(|&s| world.is_terminal(s)).count();
    assert_eq!(terminals, 1, "delivering is the only way out of a pick-and-drop world");

    // moves: aimed with 0.5, each side with 0.25; the west wall of the map stays
    let out = row(&world, Cell::new(0, 9, 0), GridAction::Move(Dir::N));
    assert_eq!(
        out,
        vec![
            (at(0, 8, 0), 0.5, -1.0),
            (at(0, 9, 0), 0.25, -1.0),
            (at(0, 9, 1), 0.25, -1.0)
        ]
    );
    // stairs: three steps of probability 0.5 each
    let foot = world.state_of_cell(Cell::new(0, 1, 8)).unwrap();
    let out = row_of(&world, foot, GridAction::Up);
    let step1 = GridState::At {
        place: Place::Stair { stairway: 0, step: 1 },
        hand: Hand::EMPTY,
    };
    assert_eq!(out, vec![(at(0, 1, 8), 0.5, -1.0), (step1, 0.5, -1.0)]);
    let s1 = world.state_id(step1).unwrap();
    assert_eq!(row_of(&world, s1, GridAction::Move(Dir::E)), vec![(step1, 1.0, -1.0)]);
    let step2 = world
        .state_id(GridState::At {
            place: Place::Stair { stairway: 0, step: 2 },
            hand: Hand::EMPTY,
        })
        .unwrap();
    assert_eq!(row_of(&world, step2, GridAction::Up)[0].0, at(1, 1, 8));
    assert_eq!(
        row(&world, Cell::new(1, 1, 8), GridAction::Down)[1].0,
        world.state(step2).unwrap()
    );
    assert_eq!(
        row(&world, Cell::new(1, 1, 8), GridAction::Up),
        vec![(at(1, 1, 8), 1.0, -1.0)]
    );

    // the arm: OpenArm, Pickup at the object, CloseArm, carry, OpenArm, Drop at the drop cell
    let obj = Cell::new(1, 1, 1);
    let layer = |cell: Cell, hand: Hand| {
        world
            .state_id(GridState::At {
                place: Place::Cell(cell),
                hand,
            })
            .unwrap()
    };
    let [empty, open, loose, held] = Hand::ALL;
    let go = |s: StateId, a: GridAction| {
        let out = row_of(&world, s, a);
        assert_eq!(out.len(), 1, "{a:?} is deterministic");
        world.state_id(out[0].0).unwrap()
    };
    assert_eq!(
        go(layer(obj, empty), GridAction::Pickup),
        layer(obj, empty),
        "closed arm"
    );
    assert_eq!(go(layer(obj, empty), GridAction::OpenArm), layer(obj, open));
    assert_eq!(
        go(layer(Cell::new(1, 1, 2), open), GridAction::Pickup),
        layer(Cell::new(1, 1, 2), open)
    );
    assert_eq!(go(layer(obj, open), GridAction::Pickup), layer(obj, loose));
    // a loose load is not carried
    assert_eq!(row_of(&world, layer(obj, loose), GridAction::Move(Dir::E)).len(), 1);
    assert_eq!(go(layer(obj, loose), GridAction::Move(Dir::E)), layer(obj, loose));
    // nor up a stairway, which a held load is
    let foot = Cell::new(0, 1, 8);
    assert_eq!(go(layer(foot, loose), GridAction::Up), layer(foot, loose));
    assert_eq!(row_of(&world, layer(foot, held), GridAction::Up).len(), 2);
    assert_eq!(go(layer(obj, loose), GridAction::CloseArm), layer(obj, held));
    assert_eq!(go(layer(obj, held), GridAction::OpenArm), layer(obj, loose));
    let drop = Cell::new(2, 1, 1);
    assert_eq!(
        go(layer(obj, loose), GridAction::Drop),
        layer(obj, loose),
        "not the drop cell"
    );
    assert_eq!(go(layer(drop, held), GridAction::Drop), layer(drop, held), "arm closed");
    assert_eq!(
        row_of(&world, layer(drop, loose), GridAction::Drop),
        vec![(GridState::Delivered, 1.0, 99.0)]
    );

    // a new task is a new model over the same states and actions
    let other = world
        .with_task(Task::PickAndDrop {
            start: Cell::new(2, 0, 9),
            object: Cell::new(0, 0, 0),
            drop: Cell::new(1, 9, 9),
        })
        .unwrap();
    assert_eq!(other.n_states(), world.n_states());
    assert_eq!(other.action_set(), world.action_set());
    check_model(&other).unwrap();
    assert_eq!(
        row_of(&other, layer(Cell::new(0, 0, 0), open), GridAction::Pickup)[0].0,
        GridState::At {
            place: Place::Cell(Cell::new(0, 0, 0)),
            hand: loose
        }
    );
    assert_eq!(
        world
            .with_task(Task::Navigate {
                start: Cell::new(0, 0, 0),
                goal: Cell::new(0, 0, 1)
            })
            .unwrap_err(),
        GridError::TaskKind {
            expected: "pick-and-drop",
            found: "navigation"
        }
    );
    assert_eq!(
        world
            .with_task(Task::PickAndDrop {
                start: Cell::new(0, 0, 0),
                object: Cell::new(0, 0, 5),
                drop: Cell::new(1, 9, 9),
            })
            .unwrap_err(),
        GridError::NotFree {
            what: "object",
            cell: Cell::new(0, 0, 5)
        }
    );
    assert_eq!(
        world
            .with_task(Task::PickAndDrop {
                start: Cell::new(0, 0, 0),
                object: Cell::new(1, 9, 9),
                drop: Cell::new(1, 9, 9),
            })
            .unwrap_err(),
        GridError::SameCell {
            first: "object",
            second: "drop",
            cell: Cell::new(1, 9, 9)
        }
    );
    assert_eq!(TaskKind::PickAndDrop, other.task().kind());
}

#[test]
fn the_optimal_three_rooms_policy_delivers_the_object() {
    let world = parse_domain(THREE_ROOMS).unwrap();
    let sol = ValueIteration::new(0.99).epsilon(1e-8).solve(&world).unwrap();
    assert!(sol.converged);
    let mut delivered = 0;
    for k in 0..20 {
        let t = sample_trajectory(&world, &sol.policy, world.start_state(), 2000, &mut rng_stream(5, k)).unwrap();
        if world.state(*t.states.last().unwrap()) == Some(GridState::Delivered) {
            delivered += 1;
            // the route climbs both stairways: it passes a stair step of each
            for stairway in 0..2u16 {
                assert!(t.states.iter().any(|&s| matches!(
                    world.place_of(s),
                    Some(Place::Stair { stairway: k, .. }) if k == stairway
                )));
            }
        }
    }
    assert_eq!(delivered, 20);
    // never delivering would be worth −1 / (1 − γ) = −100
    let v0 = sol.values[world.start_state().index()];
    assert!(v0 > -90.0 && v0 < 100.0, "{v0}");
}
