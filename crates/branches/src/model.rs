//! [`BranchModel`]: the deterministic MDP of one H2 branch.

use crate::error::{BranchError, Result};
use hirl_mdp::{FiniteMdp, StateId};
use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind};

/// What one action does in one state of a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BranchStep {
    /// The state it leads to.
    pub next: BranchState,
    /// Whether the branch ends with it: a release onto a destination of the macro action.
    pub done: bool,
}

/// The MDP of one H2 branch (thesis §4.3.3): the states [`BranchState::all`] of the macro
/// action's object kind (100 for cups and plates, 36 for the jug and bowl), the six
/// [`BranchAction`]s, an action available where [`BranchState::apply`] allows it, and every
/// release ending the branch.
///
/// # Terminal condition
///
/// The macro action is done when an object of its kind has been released onto one of its
/// destinations. [`BranchState::apply`] allows a release only there, so *every* available
/// release is a `done` transition: the episode ends with it, its value is its reward alone,
/// and the state it names is where control returns to H1. The model has no terminal states.
///
/// Why `done` transitions rather than terminal states: the states a release leads to are
/// also ordinary states of the branch. `[2,0,2,2,0]` (table 4.4's last state: two cups on
/// the table, two on the small shelf, the person at the small shelf, nothing held) ends H21
/// when it is entered by a release, but it is just as well the state from which a *next*
/// run of H21 starts, which must walk to the table and grasp. Making it terminal would end
/// that run before it began. hirl-maxent handles `done` outcomes exactly (the episode's mass
/// leaves the visitation, no bootstrapping), and a demonstration that ends with one needs no
/// padding.
///
/// The terminal *states* are nonetheless many, as the thesis says ("there are multiple
/// possibilities"): every placement of the other objects of the kind, on any of the
/// surfaces, combined with each destination (both shelves for H21–H23), can be the state a
/// release leaves behind. [`BranchModel::terminal_states`] lists them.
///
/// # Example
/// ```
/// use hirl_branches::BranchModel;
/// use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Zone};
///
/// let model = BranchModel::new(MacroAction::CupTableToShelves)?;
/// assert_eq!(model.n_states(), 100);
/// let s = BranchState::new(ObjectKind::Cup, 2, 0, 1, Zone::SmallShelf, true)?;
/// let step = model.step(&s, BranchAction::Release).unwrap();
/// assert!(step.done);
/// assert_eq!(step.next.to_string(), "[2,0,2,2,0]");
/// assert!(model.step(&s, BranchAction::Grasp).is_none(), "one object at a time");
/// // a released cup may end on either shelf, beside any placement of the other three
/// assert_eq!(model.terminal_states().len(), 20);
/// # Ok::<(), hirl_branches::BranchError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BranchModel {
    branch: MacroAction,
    states: Vec<BranchState>,
    mdp: FiniteMdp,
}

impl BranchModel {
    /// The model of `branch`.
    ///
    /// # Errors
    /// None in practice: the model is checked by [`FiniteMdp`]'s builder, whose error is
    /// passed on.
    ///
    /// # Complexity
    /// O(S · A), S ≤ 100, A = 6.
    pub fn new(branch: MacroAction) -> Result<BranchModel> {
        let kind = branch.kind();
        let states: Vec<BranchState> = BranchState::all(kind).collect();
        let mut b = FiniteMdp::builder(states.len(), BranchAction::ALL.len());
        for (i, s) in states.iter().enumerate() {
            for a in BranchAction::ALL {
                if let Some(next) = s.apply(branch, a) {
                    b.transition_done(i, a.index(), next.to_id().index(), 1.0, 0.0, a == BranchAction::Release);
                }
            }
        }
        Ok(BranchModel {
            branch,
            states,
            mdp: b.build()?,
        })
    }

    /// The macro action of the branch.
    pub fn branch(&self) -> MacroAction {
        self.branch
    }

    /// The object kind it moves.
    pub fn kind(&self) -> ObjectKind {
        self.branch.kind()
    }

    /// Number of states (100 or 36).
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// Every state, in id order.
    pub fn states(&self) -> &[BranchState] {
        &self.states
    }

    /// The model as the MDP the learners see (rewards 0; the learned reward is `Φθ`).
    pub fn mdp(&self) -> &FiniteMdp {
        &self.mdp
    }

    /// The id of `state`.
    ///
    /// # Errors
    /// [`BranchError::WrongKind`] for a state of another object kind.
    pub fn id(&self, state: &BranchState) -> Result<StateId> {
        if state.kind() != self.kind() {
            return Err(BranchError::WrongKind {
                branch: self.branch,
                state: *state,
                expected: self.kind(),
            });
        }
        Ok(state.to_id())
    }

    /// The state of `id`.
    ///
    /// # Errors
    /// [`BranchError::Scene`] for an id out of range.
    pub fn state(&self, id: StateId) -> Result<BranchState> {
        Ok(BranchState::from_id(self.kind(), id)?)
    }

    /// What `action` does in `state`, or `None` where it is not available (or the state
    /// is of another kind).
    pub fn step(&self, state: &BranchState, action: BranchAction) -> Option<BranchStep> {
        state.apply(self.branch, action).map(|next| BranchStep {
            next,
            done: action == BranchAction::Release,
        })
    }

    /// The actions available in `state`, in id order (the moves to the three other zones
    /// are always among them).
    pub fn actions(&self, state: &BranchState) -> Vec<BranchAction> {
        BranchAction::ALL
            .into_iter()
            .filter(|&a| state.apply(self.branch, a).is_some())
            .collect()
    }

    /// Every state a release can leave behind, in id order: the branch's terminal states.
    pub fn terminal_states(&self) -> Vec<BranchState> {
        let mut out: Vec<BranchState> = self
            .states
            .iter()
            .filter_map(|s| s.apply(self.branch, BranchAction::Release))
            .collect();
        out.sort_by_key(BranchState::to_id);
        out.dedup();
        out
    }

    /// For every state (by id), whether some sequence of actions ends the branch from it.
    /// It cannot where nothing is held and no object of the kind is at a source (H21 with
    /// no cup on the table, say).
    ///
    /// # Complexity
    /// O(S · A) per sweep, at most S sweeps.
    pub fn can_finish(&self) -> Vec<bool> {
        let n = self.states.len();
        let mut can: Vec<bool> = self
            .states
            .iter()
            .map(|s| s.apply(self.branch, BranchAction::Release).is_some())
            .collect();
        loop {
            let mut changed = false;
            for i in 0..n {
                if can[i] {
                    continue;
                }
                let s = self.states[i];
                if BranchAction::ALL
                    .into_iter()
                    .filter_map(|a| s.apply(self.branch, a))
                    .any(|t| can[t.to_id().index()])
                {
                    can[i] = true;
                    changed = true;
                }
            }
            if !changed {
                return can;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::Mdp;
    use hirl_scene::Zone;

    #[test]
    fn every_release_ends_the_branch_and_nothing_else_does() {
        for m in MacroAction::ALL {
            let model = BranchModel::new(m).unwrap();
            assert_eq!(model.n_states(), BranchState::n_states(m.kind()));
            for (i, s) in model.states().iter().enumerate() {
                let id = StateId::new(i);
                assert_eq!(model.id(s).unwrap(), id);
                assert!(!model.mdp().is_terminal(id));
                for a in BranchAction::ALL {
                    let t: Vec<_> = model.mdp().transitions(id, a.action_id()).collect();
                    match model.step(s, a) {
                        Some(step) => {
                            assert_eq!(t.len(), 1);
                            assert_eq!(t[0].next, step.next.to_id());
                            assert_eq!(t[0].done, a == BranchAction::Release);
                            assert_eq!(step.done, t[0].done);
                        }
                        None => assert!(t.is_empty()),
                    }
                }
            }
        }
    }

    #[test]
    fn terminal_states_are_many() {
        // H21: the released cup on one of the two shelves, the other three anywhere
        // (C(3+2, 2) = 10 placements), the person at that shelf: 2 · 10
        let h21 = BranchModel::new(MacroAction::CupTableToShelves).unwrap();
        let t = h21.terminal_states();
        assert_eq!(t.len(), 20);
        assert!(
            t.iter()
                .all(|s| !s.captured() && s.zone().surface().is_some_and(|l| l.is_shelf()))
        );
        // H26: the jug or bowl released on the table, the other anywhere: 3
        let h26 = BranchModel::new(MacroAction::JugBowlShelvesToTable).unwrap();
        assert_eq!(h26.terminal_states().len(), 3);
        assert!(h26.terminal_states().iter().all(|s| s.zone() == Zone::Table));
    }

    #[test]
    fn states_without_a_source_object_cannot_finish() {
        let h21 = BranchModel::new(MacroAction::CupTableToShelves).unwrap();
        let can = h21.can_finish();
        for (s, c) in h21.states().iter().zip(&can) {
            let expected = s.captured() || s.count(hirl_scene::Location::Table) > 0;
            assert_eq!(*c, expected, "{s}");
        }
        let wrong = BranchState::new(ObjectKind::Plate, 4, 0, 0, Zone::Table, false).unwrap();
        assert!(matches!(h21.id(&wrong), Err(BranchError::WrongKind { .. })));
        assert!(h21.step(&wrong, BranchAction::MoveTo(Zone::Away)).is_none());
    }
}
