//! Grid domain documents that cannot be a world are refused with what is wrong, at the
//! limits of the map sizes too; and what a world says of itself.

use hirl_gridworld::{Cell, Dir, GridAction, GridError, GridState, Moves, Place, Slip, parse_domain};
use hirl_mdp::{ActionId, Mdp, StateId};

/// A navigation document with `floors` (each a list of rows) and the rest as given.
fn doc(rewards: &str, floors: &[Vec<String>], stairways: &str) -> String {
    let maps: Vec<String> = floors
        .iter()
        .map(|rows| {
            let quoted: Vec<String> = rows.iter().map(|r| format!("{r:?}")).collect();
            format!("[{}]", quoted.join(","))
        })
        .collect();
    format!(
        "Grid(name: \"t\", task: Navigate, moves: Eight, slip: Sideways(success: 0.8), rewards: ({rewards}), floors: [{}], stairways: [{stairways}])",
        maps.join(",")
    )
}

fn one_floor(rows: &[&str]) -> Vec<Vec<String>> {
    vec![rows.iter().map(|r| (*r).to_owned()).collect()]
}

const REWARDS: &str = "step: -1.0, goal: 1.0";

#[test]
fn rewards_must_be_finite() {
    for (rewards, name, value) in [
        ("step: inf, goal: 1.0", "rewards.step", "inf"),
        ("step: -1.0, diagonal: NaN, goal: 1.0", "rewards.diagonal", "NaN"),
        ("step: -1.0, goal: -inf", "rewards.goal", "-inf"),
    ] {
        let e = parse_domain(&doc(rewards, &one_floor(&["SG"]), "")).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("parameter {name} = {value} is invalid: must be finite")
        );
    }
}

#[test]
fn a_floor_may_have_65_535_rows_or_columns_and_no_more() {
    let column = |n: usize| -> Vec<Vec<String>> {
        let mut rows = vec![".".to_owned(); n];
        rows[0] = "S".to_owned();
        rows[n - 1] = "G".to_owned();
        vec![rows]
    };
    let line = |n: usize| -> Vec<Vec<String>> { vec![vec![format!("S{}G", ".".repeat(n - 2))]] };
    let top = usize::from(u16::MAX);
    assert_eq!(parse_domain(&doc(REWARDS, &column(top), "")).unwrap().n_states(), top);
    assert_eq!(parse_domain(&doc(REWARDS, &line(top), "")).unwrap().n_states(), top);
    assert_eq!(
        parse_domain(&doc(REWARDS, &column(top + 1), "")).unwrap_err(),
        GridError::TooLarge {
            floor: 0,
            rows: top + 1,
            cols: 1
        }
    );
    assert_eq!(
        parse_domain(&doc(REWARDS, &line(top + 1), "")).unwrap_err(),
        GridError::TooLarge {
            floor: 0,
            rows: 1,
            cols: top + 1
        }
    );
    // floors 0 to 65 535
    let floors = |n: usize| -> Vec<Vec<String>> {
        let mut f = vec![vec!["#".to_owned()]; n];
        f[0] = vec!["SG".to_owned()];
        f
    };
    assert_eq!(parse_domain(&doc(REWARDS, &floors(top + 1), "")).unwrap().n_states(), 2);
    assert_eq!(
        parse_domain(&doc(REWARDS, &floors(top + 2), "")).unwrap_err(),
        GridError::TooLarge {
            floor: top + 1,
            rows: 1,
            cols: 1
        }
    );
}

/// Two floors joined by `n` one-cell stairways of width 32 768: the feet are the `^` of
/// the first two rows of floor 0, the heads the `v` right above them on floor 1.
fn many_stairways(n: usize) -> String {
    const WIDTH: usize = 32_768;
    let marked = |mark: char| -> Vec<String> {
        (0..2)
            .map(|r| (0..WIDTH).map(|c| if r * WIDTH + c < n { mark } else { '.' }).collect())
            .collect()
    };
    let mut ground = marked('^');
    ground.push(format!("SG{}", ".".repeat(WIDTH - 2)));
    let stairways: Vec<String> = (0..n)
        .map(|k| {
            let (r, c) = (k / WIDTH, k % WIDTH);
            format!("(foot: (0, {r}, {c}), head: (1, {r}, {c}), length: 1)")
        })
        .collect();
    format!(
        "Grid(name: \"t\", task: Navigate, moves: Four, slip: Deterministic, rewards: ({REWARDS}), floors: [{:?}, {:?}], stairways: [{}])",
        ground,
        marked('v'),
        stairways.join(",")
    )
}

#[test]
fn a_domain_may_have_65_535_stairways_and_no_more() {
    let top = usize::from(u16::MAX);
    let world = parse_domain(&many_stairways(top)).unwrap();
    assert_eq!(world.layout().stairways().len(), top);
    // three rows of floor 0 and two of floor 1; the stairways have no inner steps
    assert_eq!(world.n_states(), 5 * 32_768);
    let e = parse_domain(&many_stairways(top + 1)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter stairways = 65536 is invalid: at most 65 535 stairways"
    );
}

#[test]
fn a_stair_mark_must_end_a_stairway() {
    let floors = vec![
        vec!["S^.".to_owned(), "..^".to_owned()],
        vec!["v.G".to_owned(), "...".to_owned()],
    ];
    let one = "(foot: (0, 0, 1), head: (1, 0, 0), length: 2)";
    let e = parse_domain(&doc(REWARDS, &floors, one)).unwrap_err();
    assert_eq!(
        e,
        GridError::UnusedStairMark {
            mark: '^',
            cell: Cell::new(0, 1, 2)
        }
    );
    assert_eq!(
        e.to_string(),
        "floor 0 row 1 col 2: mark '^' is not an end of any stairway"
    );
    let two = format!("{one}, (foot: (0, 1, 2), head: (1, 1, 2), length: 1)");
    let floors = vec![
        vec!["S^.".to_owned(), "..^".to_owned()],
        vec!["v.G".to_owned(), "..v".to_owned()],
    ];
    let world = parse_domain(&doc(REWARDS, &floors, &two)).unwrap();
    // twelve cells and the one step inside the first stairway
    assert_eq!(world.n_states(), 13);
    assert_eq!(world.layout().places()[12], Place::Stair { stairway: 0, step: 1 });
}

#[test]
fn a_world_says_what_it_was_built_from() {
    let world = parse_domain(&doc(REWARDS, &one_floor(&["S.#", "..G"]), "")).unwrap();
    assert_eq!(world.name(), "t");
    assert_eq!(world.moves(), Moves::Eight);
    assert_eq!(world.slip(), Slip::Sideways { success: 0.8 });
    let layout = world.layout();
    assert!(layout.is_free(Cell::new(0, 0, 1)) && layout.is_free(Cell::new(0, 1, 2)));
    assert!(!layout.is_free(Cell::new(0, 0, 2)));
    assert!(!layout.is_free(Cell::new(0, 2, 0)) && !layout.is_free(Cell::new(1, 0, 0)));
    // states and actions past the last are not available
    let (n, k) = (world.n_states(), world.n_actions());
    assert!(world.is_available(StateId::new(n - 2), ActionId::new(k - 1)));
    assert!(!world.is_available(StateId::new(n), ActionId(0)));
    assert!(!world.is_available(StateId(0), ActionId::new(k)));
    let cell = Cell::new(0, 1, 2);
    assert_eq!(cell.row_col(), [1, 2]);
    assert_eq!(format!("{cell}"), "floor 0 row 1 col 2");
    assert_eq!(format!("{cell:?}"), "Cell(0, 1, 2)");
    assert_eq!(format!("{}", Place::Cell(cell)), "floor 0 row 1 col 2");
    assert_eq!(
        format!("{}", Place::Stair { stairway: 3, step: 2 }),
        "stairway 3 step 2"
    );
}

#[test]
fn each_of_the_eight_moves_goes_its_own_way() {
    // a deterministic open floor: from the centre every move reaches its own neighbour
    let text =
        "Grid(task: Navigate, moves: Eight, rewards: (step: -1.0, goal: 1.0), floors: [[\"S..\", \"...\", \"..G\"]])";
    let world = parse_domain(text).unwrap();
    let centre = world.state_of_cell(Cell::new(0, 1, 1)).unwrap();
    let expected = [
        (Dir::N, (0, 1)),
        (Dir::E, (1, 2)),
        (Dir::S, (2, 1)),
        (Dir::W, (1, 0)),
        (Dir::NE, (0, 2)),
        (Dir::NW, (0, 0)),
        (Dir::SE, (2, 2)),
        (Dir::SW, (2, 0)),
    ];
    for (d, (r, c)) in expected {
        let (dr, dc) = d.offset();
        assert_eq!((1 + dr, 1 + dc), (r, c), "{d:?}");
        let a = world.action_id(GridAction::Move(d)).unwrap();
        let next: Vec<GridState> = world
            .transitions(centre, a)
            .map(|t| world.state(t.next).unwrap())
            .collect();
        assert_eq!(next, [GridState::at_cell(Cell::new(0, r as u16, c as u16))], "{d:?}");
    }
}
