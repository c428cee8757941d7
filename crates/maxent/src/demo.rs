//! [`Demonstration`]: a demonstrated path of states, with or without its actions.

use crate::error::{MaxEntError, Result};
use hirl_mdp::{ActionId, StateId, Trajectory};

/// A demonstrated path `s_0, …, s_n`, optionally with its actions `a_0, …, a_{n−1}` and a
/// goal.
///
/// Ids are checked against the model when a [`crate::MaxEntProblem`] is built. A
/// demonstration with a goal is *goal-conditioned* (Kitani et al. 2012): its backward and
/// forward passes treat the goal as a terminal state (absorbing, value 0, no reward), and
/// demonstrations with the same goal share one backward pass. One without a goal uses the
/// model as it is.
///
/// # Example
/// ```
/// use hirl_maxent::Demonstration;
/// use hirl_mdp::StateId;
///
/// let d = Demonstration::new(vec![StateId(3), StateId(4), StateId(9)])?.toward_last();
/// assert_eq!(d.goal(), Some(StateId(9)));
/// assert_eq!(d.transitions(), 2);
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Demonstration {
    states: Vec<StateId>,
    actions: Option<Vec<ActionId>>,
    goal: Option<StateId>,
}

impl Demonstration {
    /// A path of states only.
    ///
    /// # Errors
    /// [`MaxEntError::EmptyDemonstration`] for an empty path.
    pub fn new(states: Vec<StateId>) -> Result<Self> {
        if states.is_empty() {
            return Err(MaxEntError::EmptyDemonstration { demo: 0 });
        }
        Ok(Self {
            states,
            actions: None,
            goal: None,
        })
    }

    /// A path with its actions: one action fewer than states.
    ///
    /// # Errors
    /// [`MaxEntError::EmptyDemonstration`], [`MaxEntError::ActionsLength`].
    pub fn with_actions(states: Vec<StateId>, actions: Vec<ActionId>) -> Result<Self> {
        if states.is_empty() {
            return Err(MaxEntError::EmptyDemonstration { demo: 0 });
        }
        if actions.len() + 1 != states.len() {
            return Err(MaxEntError::ActionsLength {
                demo: 0,
                states: states.len(),
                actions: actions.len(),
            });
        }
        Ok(Self {
            states,
            actions: Some(actions),
            goal: None,
        })
    }

    /// The states and actions of a simulated trajectory.
    pub fn from_trajectory(trajectory: &Trajectory) -> Self {
        Self {
            states: trajectory.states.clone(),
            actions: Some(trajectory.actions.clone()),
            goal: None,
        }
    }

    /// The same path conditioned on `goal`.
    pub fn with_goal(mut self, goal: StateId) -> Self {
        self.goal = Some(goal);
        self
    }

    /// The same path conditioned on its last state as goal.
    pub fn toward_last(self) -> Self {
        let last = *self.states.last().unwrap_or(&StateId(0));
        self.with_goal(last)
    }

    /// The same path with its actions dropped.
    pub fn without_actions(mut self) -> Self {
        self.actions = None;
        self
    }

    /// The states `s_0, …, s_n`.
    pub fn states(&self) -> &[StateId] {
        &self.states
    }

    /// The actions `a_0, …, a_{n−1}`, when known.
    pub fn actions(&self) -> Option<&[ActionId]> {
        self.actions.as_deref()
    }

    /// The goal, for a goal-conditioned demonstration.
    pub fn goal(&self) -> Option<StateId> {
        self.goal
    }

    /// The first state.
    pub fn start(&self) -> StateId {
        self.states[0]
    }

    /// Number of transitions `n` (one fewer than states).
    pub fn transitions(&self) -> usize {
        self.states.len() - 1
    }
}
