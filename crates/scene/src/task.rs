//! The 16 tasks of thesis table 4.1 and their goals, at every level where a goal can be
//! expressed.
//!
//! A task's [`Goal`] is a condition on the [`WorldState`] with nothing held. It comes in two
//! forms:
//!
//! - *table counts* (tasks 1–5): so many cups, plates and jug/bowl on the table, the rest on
//!   either shelf. "Setting the table for n persons" means n cups, n plates and one of the
//!   jug and bowl on the table (thesis §4.1 for three persons, §4.3.2 for one); "clear
//!   table" means nothing on it.
//! - *placements* (tasks 6–16): named objects on a named shelf, every other object anywhere.
//!
//! Level by level (the numbers are what [`Goal::h1_states`] and [`Goal::branch_states`]
//! return, checked by the tests):
//!
//! | task | world state (exact) | H1 terminal states | exact at H1 | H2 |
//! | --- | --- | --- | --- | --- |
//! | 1 table for one | 1 cup, 1 plate, 1 of jug/bowl on the table | 1: `[1,3,1,3,1,1]` | yes | exact per kind: `onTable` = 1, 1, 1 |
//! | 2 table for two | 2, 2, 1 on the table | 1: `[2,2,2,2,1,1]` | yes | exact |
//! | 3 table for three | 3, 3, 1 | 1: `[3,1,3,1,1,1]` | yes | exact |
//! | 4 table for four | 4, 4, 1 | 1: `[4,0,4,0,1,1]` | yes | exact |
//! | 5 clear table | nothing on the table | 1: `[0,4,0,4,0,2]` | yes | exact |
//! | 6 jug and bowl on small shelf | jug, bowl = 2 | 25 (`jugbowlTable` = 0) | no | jug/bowl exact (`onSmallShelf` = 2) |
//! | 7 all cups on small shelf | cups = 2 | 15 (`cupTable` = 0) | no | cups exact (`onSmallShelf` = 4) |
//! | 8–13 two colours on big shelf | cup and plate of each colour = 1 | 27 (`cupTable` ≤ 2, `plateTable` ≤ 2) | no | necessary only (`onBigShelf` ≥ 2) |
//! | 14 all cups on big shelf | cups = 1 | 15 (`cupTable` = 0) | no | cups exact (`onBigShelf` = 4) |
//! | 15 bowl and jug on big shelf | jug, bowl = 1 | 25 (`jugbowlTable` = 0) | no | jug/bowl exact (`onBigShelf` = 2) |
//! | 16 all plates on big shelf | plates = 1 | 15 (`plateTable` = 0) | no | plates exact (`onBigShelf` = 4) |
//!
//! H1 merges the two shelves, so it expresses tasks 1–5 exactly and only a necessary
//! condition of the others (the thesis notes that its top level serves task 1 only and can
//! be re-learned with another terminal set, §6). The H2 branch state counts objects without
//! their colours, so it expresses the per-kind part of tasks 6, 7 and 14–16 exactly and
//! tasks 8–13 only as a necessary count. The world state expresses all 16 exactly.

use crate::error::SceneError;
use crate::vocab::{BranchState, Color, H1State, Location, Object, ObjectKind, WorldState};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One of the 16 tasks of thesis table 4.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Task {
    /// 1: setting table for one person.
    TableForOne = 1,
    /// 2: setting table for two persons.
    TableForTwo,
    /// 3: setting table for three persons.
    TableForThree,
    /// 4: setting table for four persons.
    TableForFour,
    /// 5: clear table.
    ClearTable,
    /// 6: place jug and bowl on small shelf.
    JugBowlToSmallShelf,
    /// 7: place all cups on small shelf.
    CupsToSmallShelf,
    /// 8: place blue and pink objects on big shelf.
    BluePinkToBigShelf,
    /// 9: place blue and red objects on big shelf.
    BlueRedToBigShelf,
    /// 10: place blue and green objects on big shelf.
    BlueGreenToBigShelf,
    /// 11: place pink and red objects on big shelf.
    PinkRedToBigShelf,
    /// 12: place pink and green objects on big shelf.
    PinkGreenToBigShelf,
    /// 13: place red and green objects on big shelf.
    RedGreenToBigShelf,
    /// 14: place all cups on big shelf.
    CupsToBigShelf,
    /// 15: place bowl and jug on big shelf.
    JugBowlToBigShelf,
    /// 16: place all plates on big shelf.
    PlatesToBigShelf,
}

impl Task {
    /// The 16 tasks in the order of table 4.1.
    pub const ALL: [Task; 16] = [
        Task::TableForOne,
        Task::TableForTwo,
        Task::TableForThree,
        Task::TableForFour,
        Task::ClearTable,
        Task::JugBowlToSmallShelf,
        Task::CupsToSmallShelf,
        Task::BluePinkToBigShelf,
        Task::BlueRedToBigShelf,
        Task::BlueGreenToBigShelf,
        Task::PinkRedToBigShelf,
        Task::PinkGreenToBigShelf,
        Task::RedGreenToBigShelf,
        Task::CupsToBigShelf,
        Task::JugBowlToBigShelf,
        Task::PlatesToBigShelf,
    ];

    /// The task's number in table 4.1, `1..=16`.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// The task of number `n`.
    ///
    /// # Errors
    /// [`SceneError::UnknownTask`] unless `1 ≤ n ≤ 16`.
    pub fn from_number(n: u8) -> Result<Task, SceneError> {
        Task::ALL
            .get(usize::from(n).wrapping_sub(1))
            .copied()
            .ok_or(SceneError::UnknownTask { number: i64::from(n) })
    }

    /// The description of table 4.1.
    pub fn description(self) -> &'static str {
        [
            "setting table for one person",
            "setting table for two persons",
            "setting table for three persons",
            "setting table for four persons",
            "clear table",
            "place jug and bowl on small shelf",
            "place all cups on small shelf",
            "place blue and pink objects on big shelf",
            "place blue and red objects on big shelf",
            "place blue and green objects on big shelf",
            "place pink and red objects on big shelf",
            "place pink and green objects on big shelf",
            "place red and green objects on big shelf",
            "place all cups on big shelf",
            "place bowl and jug on big shelf",
            "place all plates on big shelf",
        ][usize::from(self.number() - 1)]
    }

    /// The task's goal.
    pub fn goal(self) -> Goal {
        let counts = |n: u8, jb: u8| Goal {
            table_counts: Some([n, n, jb]),
            placements: [None; 10],
        };
        let place = |objects: &[Object], at: Location| {
            let mut placements = [None; 10];
            for o in objects {
                placements[o.index()] = Some(at);
            }
            Goal {
                table_counts: None,
                placements,
            }
        };
        let colors = |a: Color, b: Color| {
            place(
                &[Object::Cup(a), Object::Cup(b), Object::Plate(a), Object::Plate(b)],
                Location::BigShelf,
            )
        };
        let cups: Vec<Object> = ObjectKind::Cup.objects().collect();
        let plates: Vec<Object> = ObjectKind::Plate.objects().collect();
        use Color::*;
        match self {
            Task::TableForOne => counts(1, 1),
            Task::TableForTwo => counts(2, 1),
            Task::TableForThree => counts(3, 1),
            Task::TableForFour => counts(4, 1),
            Task::ClearTable => counts(0, 0),
            Task::JugBowlToSmallShelf => place(&[Object::Jug, Object::Bowl], Location::SmallShelf),
            Task::CupsToSmallShelf => place(&cups, Location::SmallShelf),
            Task::BluePinkToBigShelf => colors(Blue, Pink),
            Task::BlueRedToBigShelf => colors(Blue, Red),
            Task::BlueGreenToBigShelf => colors(Blue, Green),
            Task::PinkRedToBigShelf => colors(Pink, Red),
            Task::PinkGreenToBigShelf => colors(Pink, Green),
            Task::RedGreenToBigShelf => colors(Red, Green),
            Task::CupsToBigShelf => place(&cups, Location::BigShelf),
            Task::JugBowlToBigShelf => place(&[Object::Jug, Object::Bowl], Location::BigShelf),
            Task::PlatesToBigShelf => place(&plates, Location::BigShelf),
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.number())
    }
}

impl FromStr for Task {
    type Err = SceneError;
    /// Parses the task number, `1`..`16`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let n: i64 = s.trim().parse().map_err(|_| SceneError::UnknownTask { number: -1 })?;
        u8::try_from(n)
            .map_err(|_| SceneError::UnknownTask { number: n })
            .and_then(Task::from_number)
    }
}

/// The goal of a task: a condition on the world state with nothing held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Goal {
    /// Required number on the table per kind `[cups, plates, jug/bowl]` (the rest on the
    /// shelves), or no count condition.
    table_counts: Option<[u8; 3]>,
    /// Required location per object (in world-state order), or anywhere.
    placements: [Option<Location>; 10],
}

impl Goal {
    /// The required number of objects of `kind` on the table, if the goal counts them.
    pub fn table_count(&self, kind: ObjectKind) -> Option<u8> {
        self.table_counts.map(|c| c[kind.index()])
    }

    /// Where `object` must be, if the goal says.
    pub fn required_location(&self, object: Object) -> Option<Location> {
        self.placements[object.index()]
    }

    /// Whether the world state fulfils the goal: nothing held, every count and placement
    /// as required (the zone does not matter).
    pub fn is_satisfied(&self, state: &WorldState) -> bool {
        if state.held().is_some() {
            return false;
        }
        if let Some(counts) = self.table_counts
            && ObjectKind::ALL
                .iter()
                .any(|k| state.count(*k, Location::Table) != counts[k.index()])
        {
            return false;
        }
        Object::ALL
            .iter()
            .all(|o| self.placements[o.index()].is_none_or(|l| state.location(*o) == l))
    }

    /// The objects `state` has at a place the goal does not allow, as `(object, allowed
    /// locations)`: for placements, the misplaced objects; for counts, nothing (a count goal
    /// does not single out objects; see [`Goal::table_surplus`]).
    pub fn misplaced(&self, state: &WorldState) -> Vec<(Object, Location)> {
        Object::ALL
            .iter()
            .filter_map(|o| {
                self.placements[o.index()]
                    .filter(|l| state.location(*o) != *l)
                    .map(|l| (*o, l))
            })
            .collect()
    }

    /// For a count goal, how many objects of `kind` are on the table beyond the goal
    /// (positive: take some away; negative: bring some); 0 without a count for the kind.
    pub fn table_surplus(&self, state: &WorldState, kind: ObjectKind) -> i32 {
        self.table_count(kind)
            .map_or(0, |c| i32::from(state.count(kind, Location::Table)) - i32::from(c))
    }

    fn required_counts(&self, kind: ObjectKind) -> [u8; 3] {
        let mut req = [0u8; 3];
        for o in kind.objects() {
            if let Some(l) = self.placements[o.index()]
                && l != Location::Person
            {
                req[l.index()] += 1;
            }
        }
        req
    }

    fn constrained(&self, kind: ObjectKind) -> usize {
        kind.objects().filter(|o| self.placements[o.index()].is_some()).count()
    }

    /// The H1 states some satisfying world state projects to: the terminal set of H1 for
    /// this goal. Exactly the goal when [`Goal::is_exact_at_h1`], a necessary condition
    /// otherwise.
    pub fn h1_states(&self) -> Vec<H1State> {
        H1State::all()
            .filter(|h| {
                ObjectKind::ALL.iter().all(|&k| {
                    if let Some(c) = self.table_count(k)
                        && h.on_table(k) != c
                    {
                        return false;
                    }
                    let req = self.required_counts(k);
                    let shelves = req[Location::BigShelf.index()] + req[Location::SmallShelf.index()];
                    h.on_table(k) >= req[Location::Table.index()] && h.on_shelves(k) >= shelves
                })
            })
            .collect()
    }

    /// Whether the H1 state alone decides the goal (true for tasks 1–5: H1 merges the
    /// shelves and has no colours).
    pub fn is_exact_at_h1(&self) -> bool {
        self.placements.iter().all(Option::is_none)
    }

    /// The branch states of `kind` with nothing captured that some satisfying world state
    /// projects to (every zone). Exactly the goal's condition on the kind when
    /// [`Goal::is_exact_at_branch`], a necessary condition otherwise.
    pub fn branch_states(&self, kind: ObjectKind) -> Vec<BranchState> {
        let req = self.required_counts(kind);
        BranchState::all(kind)
            .filter(|b| {
                !b.captured()
                    && self.table_count(kind).is_none_or(|c| b.count(Location::Table) == c)
                    && Location::SURFACES.iter().all(|l| b.count(*l) >= req[l.index()])
            })
            .collect()
    }

    /// Whether the branch state of `kind` decides the goal's condition on that kind: every
    /// object of the kind is constrained alike, or none is (counts carry no colours).
    pub fn is_exact_at_branch(&self, kind: ObjectKind) -> bool {
        let c = self.constrained(kind);
        c == 0 || c == usize::from(kind.count())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tasks_are_numbered_as_in_table_4_1() {
        for (i, t) in Task::ALL.iter().enumerate() {
            assert_eq!(usize::from(t.number()), i + 1);
            assert_eq!(Task::from_number(t.number()).unwrap(), *t);
            assert_eq!(t.to_string().parse::<Task>().unwrap(), *t);
        }
        assert!(Task::from_number(0).is_err());
        assert!(Task::from_number(17).is_err());
        assert!("x".parse::<Task>().is_err());
        for (text, number) in [
            ("x", -1),
            ("", -1),
            ("2.5", -1),
            ("0", 0),
            ("17", 17),
            ("300", 300),
            ("-3", -3),
        ] {
            assert!(
                matches!(text.parse::<Task>(), Err(SceneError::UnknownTask { number: n }) if n == number),
                "{text:?}"
            );
        }
        assert_eq!(" 7 ".parse::<Task>().unwrap(), Task::CupsToSmallShelf);
        assert_eq!(Task::TableForOne.description(), "setting table for one person");
        assert_eq!(Task::PlatesToBigShelf.description(), "place all plates on big shelf");
    }

    #[test]
    fn the_goal_of_task_1_is_the_thesis_terminal_state() {
        let g = Task::TableForOne.goal();
        assert_eq!(g.h1_states(), vec![H1State::TASK1_GOAL]);
        assert!(g.is_exact_at_h1());
        // the final states of the ground truths of thesis tables 5.2, 5.4 and 5.6 reach the
        // goal; the initial state of table 5.1 and a state with the jug in hand do not
        for (text, done) in [
            ("0,2,2,2,1,1,0,1,1,0,0", true),
            ("2,1,0,2,0,1,1,1,0,1,0", true),
            ("0,2,2,2,1,1,1,0,1,0,0", true),
            ("2,2,2,2,1,1,1,1,1,1,2", false),
            ("0,2,2,2,1,1,0,1,3,0,0", false),
        ] {
            let s: WorldState = text.parse().unwrap();
            assert_eq!(g.is_satisfied(&s), done, "{text}");
        }
    }

    #[test]
    fn terminal_set_sizes_per_level() {
        let sizes: Vec<usize> = Task::ALL.iter().map(|t| t.goal().h1_states().len()).collect();
        assert_eq!(sizes, vec![1, 1, 1, 1, 1, 25, 15, 27, 27, 27, 27, 27, 27, 15, 25, 15]);
        let exact: Vec<bool> = Task::ALL.iter().map(|t| t.goal().is_exact_at_h1()).collect();
        assert_eq!(exact, (1..=16).map(|n| n <= 5).collect::<Vec<_>>());
        let g = Task::CupsToSmallShelf.goal();
        let b = g.branch_states(ObjectKind::Cup);
        assert_eq!(b.len(), 4, "only [0,0,4,z,0] for the four zones");
        assert!(b.iter().all(|s| s.count(Location::SmallShelf) == 4));
        assert!(g.is_exact_at_branch(ObjectKind::Cup));
        assert_eq!(g.branch_states(ObjectKind::Plate).len(), 15 * 4);
        let g = Task::BlueRedToBigShelf.goal();
        assert!(!g.is_exact_at_branch(ObjectKind::Cup));
        assert!(g.is_exact_at_branch(ObjectKind::JugBowl));
        assert!(
            g.branch_states(ObjectKind::Cup)
                .iter()
                .all(|s| s.count(Location::BigShelf) >= 2)
        );
        // a count goal fixes the table and leaves the rest to either shelf, in any zone
        let one = Task::TableForOne.goal().branch_states(ObjectKind::Cup);
        assert_eq!(
            one.len(),
            4 * 4,
            "1 cup on the table, 0 to 3 of the other 3 on the big shelf"
        );
        assert!(one.iter().all(|s| s.count(Location::Table) == 1));
        let clear = Task::ClearTable.goal().branch_states(ObjectKind::JugBowl);
        assert_eq!(clear.len(), 3 * 4);
        assert!(clear.iter().all(|s| s.count(Location::Table) == 0));
        assert_eq!(Task::ClearTable.goal().h1_states()[0].values(), [0, 4, 0, 4, 0, 2]);
        assert_eq!(Task::TableForFour.goal().h1_states()[0].values(), [4, 0, 4, 0, 1, 1]);
    }

    #[test]
    fn every_h1_terminal_state_has_a_satisfying_world_state_and_back() {
        // brute force over the placements with nothing held, zone 0
        for task in Task::ALL {
            let g = task.goal();
            let mut projected = std::collections::BTreeSet::new();
            for id in (0..59_049).map(|c| hirl_mdp::StateId::new(4 * c)) {
                let s = WorldState::from_id(id).unwrap();
                if g.is_satisfied(&s) {
                    projected.insert(H1State::from_world(&s).unwrap());
                }
            }
            let listed: std::collections::BTreeSet<H1State> = g.h1_states().into_iter().collect();
            assert_eq!(projected, listed, "task {task}");
        }
    }

    #[test]
    fn placements_say_where_each_named_object_must_be() {
        use Color::*;
        for task in &Task::ALL[..5] {
            assert!(Object::ALL.iter().all(|o| task.goal().required_location(*o).is_none()));
        }
        let g = Task::BlueGreenToBigShelf.goal();
        for o in Object::ALL {
            let named = [
                Object::Cup(Blue),
                Object::Cup(Green),
                Object::Plate(Blue),
                Object::Plate(Green),
            ]
            .contains(&o);
            assert_eq!(g.required_location(o), named.then_some(Location::BigShelf), "{o}");
        }
        let g = Task::JugBowlToSmallShelf.goal();
        assert_eq!(g.required_location(Object::Jug), Some(Location::SmallShelf));
        assert_eq!(g.required_location(Object::Bowl), Some(Location::SmallShelf));
        assert_eq!(g.required_location(Object::Cup(Red)), None);
    }

    #[test]
    fn placements_name_the_misplaced_objects() {
        let g = Task::BluePinkToBigShelf.goal();
        let s: WorldState = "2,1,1,2,1,0,1,1,0,1,1".parse().unwrap();
        assert_eq!(
            g.misplaced(&s),
            vec![
                (Object::Cup(Color::Blue), Location::BigShelf),
                (Object::Plate(Color::Pink), Location::BigShelf)
            ]
        );
        assert_eq!(Task::TableForTwo.goal().table_surplus(&s, ObjectKind::Cup), -2);
        assert_eq!(Task::TableForTwo.goal().table_surplus(&s, ObjectKind::JugBowl), 0);
    }
}
