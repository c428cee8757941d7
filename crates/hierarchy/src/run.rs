//! Running the whole model from an initial world state: control handed down from H1 to the
//! H2 branch of its macro action, from each move of the branch to H3, and back up.

use crate::error::{HierarchyError, Result};
use crate::train::Hierarchy;
use hirl_branches::RunEnd;
use hirl_scene::{BranchAction, BranchState, Cell, H1State, Location, MacroAction, Object, WorldState, Zone};
use serde::Serialize;

/// A walk that H3 planned for a move of H2.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Walk {
    /// Zone it starts in (the path starts at its way point).
    pub from: Zone,
    /// Zone it ends in.
    pub to: Zone,
    /// Length in metres.
    pub length_m: f64,
    /// The cells of the path, 8-connected.
    pub cells: Vec<Cell>,
}

/// One action of an H2 branch and what it did to the world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchStep {
    /// The branch state the action was taken in.
    pub state: BranchState,
    /// The action.
    pub action: BranchAction,
    /// The world state after it.
    pub world: WorldState,
    /// The object grasped or released, for those actions.
    pub object: Option<String>,
    /// The path H3 planned, for a move.
    pub walk: Option<Walk>,
}

/// One macro action of H1 and the run of its branch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MacroStep {
    /// The H1 state it was chosen in.
    pub h1: H1State,
    /// The macro action.
    pub macro_action: MacroAction,
    /// What the branch did, in order.
    pub steps: Vec<BranchStep>,
}

/// How a run of the hierarchy ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum EpisodeEnd {
    /// The task's goal holds.
    GoalReached,
    /// H1 is at one of its goal states but the task's goal does not hold (tasks that name
    /// shelves or colours, which H1 does not see).
    H1GoalOnly,
    /// H1 came back to an H1 state it had left: its policy cycles.
    PlannerCycles,
    /// The branch of a macro action came back to a state (its policy loops) or hit its step
    /// cap without releasing.
    BranchBlocked {
        /// The macro action.
        macro_action: MacroAction,
    },
    /// H1 chose a macro action whose branch was never demonstrated.
    NoBranch {
        /// The macro action.
        macro_action: MacroAction,
    },
    /// [`crate::HierarchyParams::max_macro_actions`] macro actions were taken.
    MacroLimit,
}

/// A run of the whole model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Episode {
    /// Where it started.
    pub initial: WorldState,
    /// The macro actions, each with its branch's steps.
    pub macros: Vec<MacroStep>,
    /// How it ended.
    pub end: EpisodeEnd,
    /// The world state at the end.
    pub final_state: WorldState,
    /// Metres walked, over every planned path.
    pub walked_m: f64,
}

impl Episode {
    /// The macro actions taken, in order.
    pub fn macro_actions(&self) -> Vec<MacroAction> {
        self.macros.iter().map(|m| m.macro_action).collect()
    }

    /// Whether the task's goal holds at the end.
    pub fn reached_goal(&self) -> bool {
        self.end == EpisodeEnd::GoalReached
    }
}

impl Hierarchy {
    /// Runs the model from `initial` until the task's goal holds or a level cannot go on
    /// (thesis §4.4): H1 picks a macro action from the H1 state of the world; the branch of
    /// that macro action takes the world's branch state and runs until its release; each
    /// `MoveTo` asks H3 for the cheapest path between the two zones' way points on its cost
    /// map; a grasp takes, of the objects of the branch's kind on the surface of the
    /// person's zone, the first in world-state order (the branch state counts objects, not
    /// colours); a release puts the held object on that surface. Control then returns to H1.
    ///
    /// # Returns
    /// The [`Episode`]; a level that cannot go on is data ([`EpisodeEnd`]), not an error.
    ///
    /// # Errors
    /// [`HierarchyError::StartsHolding`] for an initial state with an object in the hand;
    /// [`HierarchyError::NotInScene`] for one with an object on a surface of H3's scene that
    /// does not take its kind (a plate on the lab's small shelf);
    /// errors of H3's planning (a way point on an obstacle of a changed scene);
    /// [`HierarchyError::Inconsistent`] if the world and a branch disagree (a broken
    /// invariant, reported rather than panicking).
    ///
    /// # Complexity
    /// Per move one Dijkstra on H3's grid (10⁴ cells); per macro action at most
    /// `max_run_steps` branch steps.
    pub fn run(&self, initial: WorldState) -> Result<Episode> {
        let Some(mut h1) = H1State::from_world(&initial) else {
            return Err(HierarchyError::StartsHolding { state: initial });
        };
        let scene = self.nav.scene();
        if let Some(&object) = Object::ALL
            .iter()
            .find(|&&o| !scene.surface(initial.location(o)).accepts().contains(&o.kind()))
        {
            return Err(HierarchyError::NotInScene {
                state: initial,
                object,
                location: initial.location(object),
            });
        }
        let goal = self.task.goal();
        let mut world = initial;
        let mut macros = Vec::new();
        let mut walked_m = 0.0;
        let mut seen = [false; H1State::N_STATES];
        let end = loop {
            if goal.is_satisfied(&world) {
                break EpisodeEnd::GoalReached;
            }
            let Some(m) = self.planner.action(h1) else {
                break EpisodeEnd::H1GoalOnly;
            };
            if std::mem::replace(&mut seen[h1.to_id().index()], true) {
                break EpisodeEnd::PlannerCycles;
            }
            if macros.len() >= self.params.max_macro_actions {
                break EpisodeEnd::MacroLimit;
            }
            let Some(branch) = self.branch(m) else {
                break EpisodeEnd::NoBranch { macro_action: m };
            };
            let start = BranchState::from_world(&world, m.kind());
            let run = branch.run(&start, self.params.branches.max_run_steps)?;
            let mut steps = Vec::with_capacity(run.actions.len());
            for (i, &action) in run.actions.iter().enumerate() {
                let state = &run.states[i];
                let (next, object, walk) = self.act(m, world, action)?;
                walked_m += walk.as_ref().map_or(0.0, |w| w.length_m);
                world = next;
                if BranchState::from_world(&world, m.kind()) != run.states[i + 1] {
                    return Err(HierarchyError::Inconsistent {
                        macro_action: m,
                        what: "branch state of the world after the branch's action",
                        state: world,
                    });
                }
                steps.push(BranchStep {
                    state: *state,
                    action,
                    world,
                    object,
                    walk,
                });
            }
            let finished = run.end == RunEnd::Finished;
            macros.push(MacroStep {
                h1,
                macro_action: m,
                steps,
            });
            if !finished {
                break EpisodeEnd::BranchBlocked { macro_action: m };
            }
            match H1State::from_world(&world) {
                Some(next) if Some(next) == h1.apply(m) => h1 = next,
                _ => {
                    return Err(HierarchyError::Inconsistent {
                        macro_action: m,
                        what: "H1 state of the macro action's result",
                        state: world,
                    });
                }
            }
        };
        Ok(Episode {
            initial,
            macros,
            end,
            final_state: world,
            walked_m,
        })
    }

    /// One branch action on the world: the next world state, the object moved, H3's walk.
    fn act(
        &self,
        m: MacroAction,
        world: WorldState,
        action: BranchAction,
    ) -> Result<(WorldState, Option<String>, Option<crate::run::Walk>)> {
        let inconsistent = |what| HierarchyError::Inconsistent {
            macro_action: m,
            what,
            state: world,
        };
        match action {
            BranchAction::MoveTo(to) => {
                let from = world.zone();
                let scene = self.nav.scene();
                let plan = self.nav.plan(scene.way_point(from), scene.way_point(to))?;
                let walk = Walk {
                    from,
                    to,
                    length_m: plan.length_m,
                    cells: plan.cells,
                };
                Ok((world.with_zone(to), None, Some(walk)))
            }
            BranchAction::Grasp => {
                let surface = world
                    .zone()
                    .surface()
                    .ok_or_else(|| inconsistent("surface to grasp from"))?;
                let object = m
                    .kind()
                    .objects()
                    .find(|o| world.location(*o) == surface)
                    .ok_or_else(|| inconsistent("object of the branch's kind on the surface"))?;
                Ok((
                    world.with_location(object, Location::Person)?,
                    Some(object.name()),
                    None,
                ))
            }
            BranchAction::Release => {
                let surface = world
                    .zone()
                    .surface()
                    .ok_or_else(|| inconsistent("surface to release onto"))?;
                let object = world.held().ok_or_else(|| inconsistent("object in the hand"))?;
                Ok((world.with_location(object, surface)?, Some(object.name()), None))
            }
        }
    }
}
