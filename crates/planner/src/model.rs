//! [`H1Model`]: the 75-state macro MDP of level H1 with a task's goal as its terminal set.

use crate::error::{PlannerError, Result};
use hirl_maxent::Features;
use hirl_mdp::DeterministicMdp;
use hirl_scene::{H1State, MacroAction, Task};

/// The features of an [`H1Model`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum H1Features {
    /// A cost of −1 per macro action, then one indicator per non-goal state (the default).
    #[default]
    StepAndStates,
    /// One indicator per non-goal state only: the reward table and nothing shared.
    States,
}

/// Level H1 for one goal: the 75 [`H1State`]s, the six [`MacroAction`]s (a macro action is
/// available where an object of its kind is at its source), deterministic moves
/// ([`H1State::apply`]), and the goal's states terminal (absorbing, no action).
///
/// The reward is learned, so the model carries features instead: feature 0, `step`, is −1
/// in every non-goal state (a cost per macro action, the constant map that H3's 25
/// features also hold), and feature `1 + j` is the indicator of the `j`-th non-goal state
/// in id order. Thesis §5.1 says its top level "was not integrated with any features"; a
/// weight per state is the reward table itself, and the step cost is what it shares
/// between states (see the crate documentation for why it is there).
///
/// [`H1Model::with_features`] leaves the step cost out ([`H1Features::States`]), for
/// comparison.
///
/// # Example
/// ```
/// use hirl_planner::H1Model;
/// use hirl_scene::{H1State, MacroAction, Task};
///
/// let model = H1Model::for_task(Task::TableForOne)?;
/// assert_eq!(model.goal(), &[H1State::TASK1_GOAL]);
/// let empty_table: H1State = "0,4,0,4,0,2".parse()?;
/// assert_eq!(model.available(empty_table).len(), 3); // only the moves to the table
/// assert!(model.is_goal(H1State::TASK1_GOAL));
/// assert_eq!(model.features().n_features(), 75); // step cost + 74 indicators
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct H1Model {
    kind: H1Features,
    goal: Vec<H1State>,
    is_goal: Vec<bool>,
    mdp: DeterministicMdp,
    features: Features,
}

impl H1Model {
    /// The model whose terminal states are `goal` (sorted, duplicates removed).
    ///
    /// # Errors
    /// [`PlannerError::EmptyGoal`] for no state, [`PlannerError::EverythingIsGoal`] when
    /// the goal holds all 75.
    pub fn new(goal: &[H1State]) -> Result<H1Model> {
        H1Model::with_features(goal, H1Features::StepAndStates)
    }

    /// As [`H1Model::new`], with the features of `kind`.
    ///
    /// # Errors
    /// As [`H1Model::new`].
    pub fn with_features(goal: &[H1State], kind: H1Features) -> Result<H1Model> {
        let mut goal = goal.to_vec();
        goal.sort();
        goal.dedup();
        if goal.is_empty() {
            return Err(PlannerError::EmptyGoal);
        }
        if goal.len() == H1State::N_STATES {
            return Err(PlannerError::EverythingIsGoal);
        }
        let n = H1State::N_STATES;
        let n_actions = MacroAction::ALL.len();
        let mut is_goal = vec![false; n];
        for g in &goal {
            is_goal[g.to_id().index()] = true;
        }
        let mut next = Vec::with_capacity(n * n_actions);
        let mut available = Vec::with_capacity(n * n_actions);
        for s in H1State::all() {
            let terminal = is_goal[s.to_id().index()];
            for m in MacroAction::ALL {
                match s.apply(m) {
                    Some(t) if !terminal => {
                        next.push(t.to_id());
                        available.push(true);
                    }
                    _ => {
                        next.push(s.to_id());
                        available.push(false);
                    }
                }
            }
        }
        let mdp =
            DeterministicMdp::with_availability(n_actions, next, vec![0.0; n * n_actions], is_goal.clone(), available)?;
        let free: Vec<H1State> = H1State::all().filter(|s| !is_goal[s.to_id().index()]).collect();
        let step = usize::from(kind == H1Features::StepAndStates);
        let k = step + free.len();
        let mut table = vec![0.0; n * k];
        for (j, s) in free.iter().enumerate() {
            if step == 1 {
                table[s.to_id().index() * k] = -1.0;
            }
            table[s.to_id().index() * k + step + j] = 1.0;
        }
        let names = std::iter::repeat_n("step".to_owned(), step)
            .chain(free.iter().map(|s| format!("r{s}")))
            .collect();
        let features = Features::state(n, k, table)?.with_names(names)?;
        Ok(H1Model {
            kind,
            goal,
            is_goal,
            mdp,
            features,
        })
    }

    /// The model of a task of table 4.1: its goal's H1 states ([`hirl_scene::Goal::h1_states`]).
    /// Tasks 1–5 are exact at H1; for the others H1 sees only a necessary condition.
    ///
    /// # Errors
    /// As [`H1Model::new`] (no task has an empty goal).
    pub fn for_task(task: Task) -> Result<H1Model> {
        H1Model::new(&task.goal().h1_states())
    }

    /// The features it carries.
    pub fn feature_kind(&self) -> H1Features {
        self.kind
    }

    /// The goal states, sorted.
    pub fn goal(&self) -> &[H1State] {
        &self.goal
    }

    /// Whether `s` is a goal state.
    pub fn is_goal(&self, s: H1State) -> bool {
        self.is_goal[s.to_id().index()]
    }

    /// The macro actions available in `s` (none at a goal state), in the order of table 4.2.
    pub fn available(&self, s: H1State) -> Vec<MacroAction> {
        if self.is_goal(s) {
            return Vec::new();
        }
        MacroAction::ALL.into_iter().filter(|m| s.is_available(*m)).collect()
    }

    /// The dynamics, for hirl-maxent and hirl-mdp.
    pub fn mdp(&self) -> &DeterministicMdp {
        &self.mdp
    }

    /// The features: the step cost, then one indicator per non-goal state.
    pub fn features(&self) -> &Features {
        &self.features
    }

    /// The non-goal states in feature order (feature `1 + j` is the indicator of the
    /// `j`-th; `j` without the step cost).
    pub fn feature_states(&self) -> Vec<H1State> {
        H1State::all().filter(|s| !self.is_goal(*s)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::{ActionId, Mdp};

    #[test]
    fn every_available_macro_action_moves_one_object_and_goal_states_have_none() {
        for task in Task::ALL {
            let model = H1Model::for_task(task).unwrap();
            for s in H1State::all() {
                let id = s.to_id();
                let avail = model.available(s);
                if model.is_goal(s) {
                    assert!(avail.is_empty());
                    assert!(model.mdp().is_terminal(id));
                    continue;
                }
                assert!(!avail.is_empty(), "{s} has no macro action");
                for m in MacroAction::ALL {
                    let a = ActionId::new(m.index());
                    assert_eq!(model.mdp().is_available(id, a), avail.contains(&m));
                    if avail.contains(&m) {
                        let t: Vec<_> = model.mdp().transitions(id, a).collect();
                        assert_eq!(t.len(), 1);
                        assert_eq!(t[0].next, s.apply(m).unwrap().to_id());
                        let moved: u32 = s
                            .values()
                            .iter()
                            .zip(H1State::from_id(t[0].next).unwrap().values())
                            .map(|(x, y)| u32::from(x.abs_diff(y)))
                            .sum();
                        assert_eq!(moved, 2, "{s} --{m}--> moves one object");
                    }
                }
            }
        }
    }

    #[test]
    fn features_are_a_step_cost_and_one_indicator_per_non_goal_state() {
        let model = H1Model::for_task(Task::TableForOne).unwrap();
        let states = model.feature_states();
        assert_eq!(states.len(), 74);
        for (j, s) in states.iter().enumerate() {
            let row = model.features().state_row(s.to_id());
            assert_eq!(row[0], -1.0);
            assert_eq!(row[1..].iter().sum::<f64>(), 1.0);
            assert_eq!(row[1 + j], 1.0);
        }
        assert!(
            model
                .features()
                .state_row(H1State::TASK1_GOAL.to_id())
                .iter()
                .all(|&x| x == 0.0)
        );
    }

    #[test]
    fn empty_and_total_goals_are_refused() {
        assert!(matches!(H1Model::new(&[]), Err(PlannerError::EmptyGoal)));
        let all: Vec<_> = H1State::all().collect();
        assert!(matches!(H1Model::new(&all), Err(PlannerError::EverythingIsGoal)));
    }
}
