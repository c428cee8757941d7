//! [`BranchModel`]: the deterministic MDP of one H2 branch.

use crate::error::{BranchError, Result};
use crate::paths::{BranchPath, PathOptions};
use hirl_mdp::{FiniteMdp, StateId};
use hirl_scene::{BranchAction, BranchSegment, BranchState, Location, MacroAction, ObjectKind, Scene};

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
/// [`BranchAction`]s, an action available where [`BranchState::apply`] allows it (and, for
/// the model of a scene, where the scene allows it too), and every release ending the
/// branch.
///
/// # The model of a scene
///
/// [`BranchState::apply`] knows the rules of the macro action only: it lets a plate be
/// released on the small shelf, which the lab's small shelf cannot take ("the small shelf
/// cannot accommodate a plate", thesis §5.1). [`BranchModel::for_scene`] also asks the
/// scene: a release onto a surface, or a grasp from it, is available only where
/// [`hirl_scene::Furniture::accepts`] lists the branch's kind. The state space keeps every
/// state, so that ids stay [`BranchState::to_id`]; the states the scene cannot hold (a
/// plate on the small shelf) are still states of the MDP, but no allowed action leads into
/// them from a state the scene can hold ([`BranchModel::admits`]), and the
/// [`coverage`](crate::coverage) of a policy counts only the states the scene can hold.
/// [`BranchModel::new`] is the model of a scene whose every surface takes every kind.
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
    /// Whether the surface of each location (by [`Location::index`], the person's slot
    /// unused) takes the branch's kind.
    takes: [bool; 3],
    states: Vec<BranchState>,
    mdp: FiniteMdp,
}

impl BranchModel {
    /// The model of `branch`, every surface taking every kind (the rules of
    /// [`BranchState::apply`] alone).
    ///
    /// # Errors
    /// None in practice: the model is checked by [`FiniteMdp`]'s builder, whose error is
    /// passed on.
    ///
    /// # Complexity
    /// O(S · A), S ≤ 100, A = 6.
    pub fn new(branch: MacroAction) -> Result<BranchModel> {
        Self::build(branch, [true; 3])
    }

    /// The model of `branch` in `scene`: a grasp or a release is available only where the
    /// surface of the person's zone takes the branch's kind ([`hirl_scene::Furniture::accepts`]);
    /// see [the model of a scene](BranchModel#the-model-of-a-scene).
    ///
    /// # Errors
    /// As [`BranchModel::new`].
    ///
    /// # Complexity
    /// O(S · A), S ≤ 100, A = 6.
    ///
    /// # Example
    /// ```
    /// use hirl_branches::BranchModel;
    /// use hirl_scene::{BranchAction, BranchState, Location, MacroAction, ObjectKind, Scene, Zone};
    ///
    /// let h22 = MacroAction::PlateTableToShelves;
    /// let free = BranchModel::new(h22)?;
    /// let lab = BranchModel::for_scene(h22, &Scene::lab())?;
    /// let held = BranchState::new(ObjectKind::Plate, 3, 0, 0, Zone::SmallShelf, true)?;
    /// assert!(free.step(&held, BranchAction::Release).is_some());
    /// assert!(lab.step(&held, BranchAction::Release).is_none(), "the small shelf takes no plate");
    /// assert!(!lab.takes(Location::SmallShelf) && lab.takes(Location::BigShelf));
    /// // only the big shelf is left as a destination
    /// assert_eq!(free.terminal_states().len(), 20);
    /// assert_eq!(lab.terminal_states().len(), 4);
    /// # Ok::<(), hirl_branches::BranchError>(())
    /// ```
    pub fn for_scene(branch: MacroAction, scene: &Scene) -> Result<BranchModel> {
        let takes = Location::SURFACES.map(|l| scene.surface(l).accepts().contains(&branch.kind()));
        Self::build(branch, takes)
    }

    fn build(branch: MacroAction, takes: [bool; 3]) -> Result<BranchModel> {
        let states: Vec<BranchState> = BranchState::all(branch.kind()).collect();
        let mut b = FiniteMdp::builder(states.len(), BranchAction::ALL.len());
        for (i, s) in states.iter().enumerate() {
            for a in BranchAction::ALL {
                if let Some(next) = rule(branch, &takes, s, a) {
                    b.transition_done(i, a.index(), next.to_id().index(), 1.0, 0.0, a == BranchAction::Release);
                }
            }
        }
        Ok(BranchModel {
            branch,
            takes,
            states,
            mdp: b.build()?,
        })
    }

    fn next(&self, state: &BranchState, action: BranchAction) -> Option<BranchState> {
        rule(self.branch, &self.takes, state, action)
    }

    /// Whether the surface of `location` takes the branch's kind (always, for a model made
    /// by [`BranchModel::new`]; false for [`Location::Person`], which is no surface).
    pub fn takes(&self, location: Location) -> bool {
        location != Location::Person && self.takes[location.index()]
    }

    /// Whether the scene can hold `state`: it is of the branch's kind and no object of it
    /// rests on a surface that does not take the kind (every state of the kind, for a model
    /// made by [`BranchModel::new`]).
    pub fn admits(&self, state: &BranchState) -> bool {
        state.kind() == self.kind()
            && Location::SURFACES
                .into_iter()
                .all(|l| self.takes(l) || state.count(l) == 0)
    }

    /// Checks that `path`, numbered `segment` in errors, is a path of this model: of its
    /// branch, every state one the scene can hold and every action one the scene allows.
    ///
    /// # Errors
    /// [`BranchError::WrongBranch`]; [`BranchError::OutsideScene`] for a state the scene
    /// cannot hold; [`BranchError::NotInScene`] for a grasp from or a release onto a
    /// surface that does not take the kind, naming the position, state and action.
    pub fn check_path(&self, path: &BranchPath, segment: usize) -> Result<()> {
        if path.branch() != self.branch {
            return Err(BranchError::WrongBranch {
                branch: self.branch,
                segment,
                found: path.branch(),
            });
        }
        for (position, (state, &action)) in path.states().iter().zip(path.actions()).enumerate() {
            if !self.admits(state) {
                return Err(BranchError::OutsideScene {
                    branch: self.branch,
                    segment,
                    position,
                    state: *state,
                });
            }
            if self.next(state, action).is_none() {
                return Err(BranchError::NotInScene {
                    branch: self.branch,
                    segment,
                    position,
                    state: *state,
                    action,
                    surface: state.zone().surface().unwrap_or(Location::Person),
                });
            }
        }
        Ok(())
    }

    /// The paths of the extracted segments whose macro action is this model's branch, as
    /// [`BranchPath::from_segments`], each checked by [`BranchModel::check_path`]; errors
    /// number the segments by their index in `segments`.
    ///
    /// # Errors
    /// As [`BranchPath::from_segments`] and [`BranchModel::check_path`].
    pub fn paths(&self, segments: &[BranchSegment], options: PathOptions) -> Result<Vec<BranchPath>> {
        segments
            .iter()
            .enumerate()
            .filter(|(_, s)| s.macro_action == Some(self.branch))
            .map(|(i, s)| {
                let path = BranchPath::of_segment(self.branch, i, s, options)?;
                self.check_path(&path, i)?;
                Ok(path)
            })
            .collect()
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
        self.next(state, action).map(|next| BranchStep {
            next,
            done: action == BranchAction::Release,
        })
    }

    /// The actions available in `state`, in id order (the moves to the three other zones
    /// are always among them).
    pub fn actions(&self, state: &BranchState) -> Vec<BranchAction> {
        BranchAction::ALL
            .into_iter()
            .filter(|&a| self.next(state, a).is_some())
            .collect()
    }

    /// Every state a release from a state the scene can hold can leave behind, in id
    /// order: the branch's terminal states.
    pub fn terminal_states(&self) -> Vec<BranchState> {
        let mut out: Vec<BranchState> = self
            .states
            .iter()
            .filter(|s| self.admits(s))
            .filter_map(|s| self.next(s, BranchAction::Release))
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
            .map(|s| self.next(s, BranchAction::Release).is_some())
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
                    .filter_map(|a| self.next(&s, a))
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

/// [`BranchState::apply`], and a grasp or a release only where the surface of the zone
/// takes the kind (`takes` by [`Location::index`]).
fn rule(branch: MacroAction, takes: &[bool; 3], state: &BranchState, action: BranchAction) -> Option<BranchState> {
    if matches!(action, BranchAction::Grasp | BranchAction::Release)
        && !state.zone().surface().is_some_and(|l| takes[l.index()])
    {
        return None;
    }
    state.apply(branch, action)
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

    fn plate(t: u8, b: u8, s: u8, zone: Zone, held: bool) -> BranchState {
        BranchState::new(ObjectKind::Plate, t, b, s, zone, held).unwrap()
    }

    /// The path of `actions` from `start` under the rules of `BranchState::apply` alone.
    fn path(branch: MacroAction, start: BranchState, actions: &[BranchAction]) -> BranchPath {
        let mut s = start;
        let mut states = vec![s];
        for &a in actions {
            s = s.apply(branch, a).unwrap();
            states.push(s);
        }
        BranchPath::new(branch, &states, PathOptions::default()).unwrap()
    }

    #[test]
    fn the_lab_refuses_plates_on_the_small_shelf_and_nothing_else() {
        let lab = Scene::lab();
        for m in MacroAction::ALL {
            let free = BranchModel::new(m).unwrap();
            let scene = BranchModel::for_scene(m, &lab).unwrap();
            let plates = m.kind() == ObjectKind::Plate;
            assert_eq!(scene.takes(Location::SmallShelf), !plates, "{m}");
            assert!(scene.takes(Location::Table) && scene.takes(Location::BigShelf));
            assert!(!scene.takes(Location::Person) && !free.takes(Location::Person));
            for s in scene.states() {
                assert!(free.admits(s));
                assert_eq!(scene.admits(s), !plates || s.count(Location::SmallShelf) == 0, "{s}");
                for a in BranchAction::ALL {
                    let on_small =
                        s.zone() == Zone::SmallShelf && matches!(a, BranchAction::Grasp | BranchAction::Release);
                    let expected = if plates && on_small { None } else { free.step(s, a) };
                    assert_eq!(scene.step(s, a), expected, "{m} {s} {a}");
                    // the states the scene holds are closed under the actions it allows
                    if let Some(step) = scene.step(s, a) {
                        assert!(!scene.admits(s) || scene.admits(&step.next), "{m} {s} {a}");
                    }
                }
            }
            if !plates {
                assert_eq!(scene.terminal_states(), free.terminal_states());
                assert_eq!(scene.can_finish(), free.can_finish());
            }
        }
    }

    #[test]
    fn a_path_the_scene_forbids_is_an_error_naming_it() {
        let lab = Scene::lab();
        let h22 = MacroAction::PlateTableToShelves;
        let model = BranchModel::for_scene(h22, &lab).unwrap();
        let to_small = path(
            h22,
            plate(1, 3, 0, Zone::BigShelf, false),
            &[
                BranchAction::MoveTo(Zone::Table),
                BranchAction::Grasp,
                BranchAction::MoveTo(Zone::SmallShelf),
                BranchAction::Release,
            ],
        );
        BranchModel::new(h22).unwrap().check_path(&to_small, 4).unwrap();
        let e = model.check_path(&to_small, 4).unwrap_err();
        assert!(
            matches!(
                e,
                BranchError::NotInScene {
                    branch: MacroAction::PlateTableToShelves,
                    segment: 4,
                    position: 3,
                    action: BranchAction::Release,
                    surface: Location::SmallShelf,
                    state,
                } if state == plate(0, 3, 0, Zone::SmallShelf, true)
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "H22: segment 4, position 3: release in [0,3,0,2,1] is not allowed in the scene: the small_shelf does not take plates"
        );
        let to_big = path(
            h22,
            plate(1, 3, 0, Zone::BigShelf, false),
            &[
                BranchAction::MoveTo(Zone::Table),
                BranchAction::Grasp,
                BranchAction::MoveTo(Zone::BigShelf),
                BranchAction::Release,
            ],
        );
        model.check_path(&to_big, 0).unwrap();
        // H25 grasping a plate from the small shelf: the start is a state the lab cannot hold
        let h25 = MacroAction::PlateShelvesToTable;
        let from_small = path(
            h25,
            plate(3, 0, 1, Zone::Table, false),
            &[
                BranchAction::MoveTo(Zone::SmallShelf),
                BranchAction::Grasp,
                BranchAction::MoveTo(Zone::Table),
                BranchAction::Release,
            ],
        );
        let m25 = BranchModel::for_scene(h25, &lab).unwrap();
        let e = m25.check_path(&from_small, 2).unwrap_err();
        assert!(
            matches!(e, BranchError::OutsideScene { segment: 2, position: 0, state, .. } if state == from_small.start()),
            "{e}"
        );
        assert!(e.to_string().contains("H25: segment 2, position 0"), "{e}");
        let e = m25.check_path(&to_big, 1).unwrap_err();
        assert!(matches!(e, BranchError::WrongBranch { segment: 1, .. }), "{e}");
    }

    #[test]
    fn plates_in_the_lab_end_on_the_big_shelf_only() {
        let h22 = BranchModel::for_scene(MacroAction::PlateTableToShelves, &Scene::lab()).unwrap();
        let t = h22.terminal_states();
        // the released plate on the big shelf, the other three on the table or the big shelf
        assert_eq!(t.len(), 4);
        assert!(
            t.iter()
                .all(|s| s.zone() == Zone::BigShelf && s.count(Location::SmallShelf) == 0)
        );
        let can = h22.can_finish();
        for (s, c) in h22.states().iter().zip(&can).filter(|(s, _)| h22.admits(s)) {
            assert_eq!(*c, s.captured() || s.count(Location::Table) > 0, "{s}");
        }
    }
}
