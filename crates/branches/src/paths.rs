//! Demonstrated branch segments as checked paths of states and actions: [`BranchPath`].
//!
//! A segment of [`hirl_scene::extract()`] is the sequence of branch states from the end of
//! the previous carry to the release of one object. Consecutive states of a recording
//! differ by one event (a zone change, a grasp or a release), so each pair is normally
//! linked by one [`BranchAction`]. When it is not (a grasp seen a frame before the zone
//! change that allows it, a hand-written sequence with a step left out), the segment is
//! rejected with [`BranchError::NotLinked`] unless [`PathOptions::bridge_gaps`] asks for
//! the documented repair: the gap is bridged by the shortest sequence of actions between
//! the two states (breadth-first, actions tried in id order, so the repair is always the
//! same), never through a release. A state repeated in a row (as a hand-written sequence
//! may have) is the same state held longer and is merged first.

use crate::error::{BranchError, Result};
use crate::model::BranchModel;
use hirl_maxent::Demonstration;
use hirl_scene::{BranchAction, BranchSegment, BranchState, MacroAction, Zone};
use serde::Serialize;
use std::collections::VecDeque;

/// How segments are turned into paths. The default bridges no gaps and drops passes
/// through the away zone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PathOptions {
    /// Bridge two consecutive states that no single action links by the shortest action
    /// sequence between them (see the [module documentation](self)); otherwise such a
    /// segment is an error.
    pub bridge_gaps: bool,
    /// Drop a pass through the away zone: `x → away → y` with nothing grasped or released
    /// on the way becomes `x → y` (or nothing, when `y = x`). The zone circles of the lab
    /// do not touch, so almost every walk between two of them is seen to cross the away
    /// zone for a moment; thesis table 4.4 shows the moves direct ("person moves near
    /// table from small shelf"), and H3 plans every move between two way points, so a
    /// learned detour through away would send the person to the away way point and back.
    /// A pass that ends in the zone it began in (`x → away → x`) is dropped whole; an away
    /// state that starts or ends the segment, and a stay away during which something is
    /// grasped or released, are kept.
    pub skip_away_transits: bool,
}

impl Default for PathOptions {
    /// `bridge_gaps: false`, `skip_away_transits: true`.
    fn default() -> Self {
        PathOptions {
            bridge_gaps: false,
            skip_away_transits: true,
        }
    }
}

/// A demonstrated run of one branch: states `s_0 … s_n` and the actions `a_0 … a_{n−1}`
/// between them, every action available where it is taken, and only the last one a release
/// (the step that ends the branch).
///
/// # Example
/// ```
/// use hirl_branches::{BranchPath, PathOptions};
/// use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Zone};
///
/// // thesis table 4.4
/// let states = ["3,0,1,2,0", "3,0,1,0,0", "2,0,1,0,1", "2,0,1,2,1", "2,0,2,2,0"]
///     .map(|t| {
///         let v: Vec<u8> = t.split(',').map(|x| x.parse().unwrap()).collect();
///         BranchState::new(ObjectKind::Cup, v[0], v[1], v[2], Zone::ALL[v[3] as usize], v[4] == 1)
///     });
/// let states: Vec<BranchState> = states.into_iter().collect::<Result<_, _>>()?;
/// let path = BranchPath::new(MacroAction::CupTableToShelves, &states, PathOptions::default())?;
/// assert_eq!(path.actions()[1], BranchAction::Grasp);
/// assert_eq!(path.actions().last(), Some(&BranchAction::Release));
/// // a step left out is an error unless the gap is bridged
/// let gappy = [states[0], states[2], states[3], states[4]];
/// assert!(BranchPath::new(MacroAction::CupTableToShelves, &gappy, PathOptions::default()).is_err());
/// let bridge = PathOptions { bridge_gaps: true, ..PathOptions::default() };
/// let repaired = BranchPath::new(MacroAction::CupTableToShelves, &gappy, bridge)?;
/// assert_eq!(repaired, path);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BranchPath {
    branch: MacroAction,
    states: Vec<BranchState>,
    actions: Vec<BranchAction>,
}

impl BranchPath {
    /// The path of the states of one segment of `branch` (reported as segment 0 in
    /// errors; [`BranchPath::from_states`] numbers a list).
    ///
    /// # Errors
    /// [`BranchError::ShortSegment`], [`BranchError::SegmentKind`],
    /// [`BranchError::NotLinked`], [`BranchError::EndsEarly`], [`BranchError::Unfinished`].
    pub fn new(branch: MacroAction, states: &[BranchState], options: PathOptions) -> Result<BranchPath> {
        Self::numbered(branch, 0, states, options)
    }

    /// The paths of several segments of `branch`, numbered in errors by their index.
    ///
    /// # Errors
    /// As [`BranchPath::new`], for the first segment at fault.
    pub fn from_states(
        branch: MacroAction,
        segments: &[Vec<BranchState>],
        options: PathOptions,
    ) -> Result<Vec<BranchPath>> {
        segments
            .iter()
            .enumerate()
            .map(|(i, s)| Self::numbered(branch, i, s, options))
            .collect()
    }

    /// The paths of the extracted segments whose macro action is `branch`, in their order
    /// (segments of other branches, and those that are none of the six, are left out);
    /// errors number the segments by their index in `segments`.
    ///
    /// # Errors
    /// As [`BranchPath::new`].
    pub fn from_segments(
        branch: MacroAction,
        segments: &[BranchSegment],
        options: PathOptions,
    ) -> Result<Vec<BranchPath>> {
        segments
            .iter()
            .enumerate()
            .filter(|(_, s)| s.macro_action == Some(branch))
            .map(|(i, s)| Self::of_segment(branch, i, s, options))
            .collect()
    }

    /// The path of one extracted segment, numbered `segment` in errors.
    pub(crate) fn of_segment(
        branch: MacroAction,
        segment: usize,
        s: &BranchSegment,
        options: PathOptions,
    ) -> Result<BranchPath> {
        let states: Vec<BranchState> = s.states.iter().map(|span| span.value).collect();
        Self::numbered(branch, segment, &states, options)
    }

    fn numbered(
        branch: MacroAction,
        segment: usize,
        states: &[BranchState],
        options: PathOptions,
    ) -> Result<BranchPath> {
        if states.len() < 2 {
            return Err(BranchError::ShortSegment {
                branch,
                segment,
                states: states.len(),
            });
        }
        if let Some((position, state)) = states.iter().enumerate().find(|(_, s)| s.kind() != branch.kind()) {
            return Err(BranchError::SegmentKind {
                branch,
                segment,
                position,
                state: *state,
            });
        }
        let mut states: Vec<BranchState> = states.to_vec();
        states.dedup();
        if options.skip_away_transits {
            states = skip_away(&states);
        }
        if states.len() < 2 {
            return Err(BranchError::ShortSegment {
                branch,
                segment,
                states: states.len(),
            });
        }
        let mut out_states = vec![states[0]];
        let mut actions = Vec::with_capacity(states.len());
        for (position, w) in states.windows(2).enumerate() {
            let (from, to) = (w[0], w[1]);
            let link = match BranchAction::between(branch, &from, &to) {
                Some(a) => Some(vec![a]),
                None if options.bridge_gaps => bridge(branch, &from, &to),
                None => None,
            };
            let Some(link) = link else {
                return Err(BranchError::NotLinked {
                    branch,
                    segment,
                    position,
                    from,
                    to,
                });
            };
            let mut s = from;
            for a in link {
                s = match s.apply(branch, a) {
                    Some(next) => next,
                    None => unreachable!("bridge and between return available actions"),
                };
                actions.push(a);
                out_states.push(s);
            }
        }
        let last = actions.len() - 1;
        for (position, (a, s)) in actions.iter().zip(&out_states).enumerate() {
            if *a == BranchAction::Release && position < last {
                return Err(BranchError::EndsEarly {
                    branch,
                    segment,
                    position,
                    state: *s,
                    action: *a,
                });
            }
        }
        if actions[last] != BranchAction::Release {
            return Err(BranchError::Unfinished {
                branch,
                segment,
                state: out_states[last],
                action: actions[last],
            });
        }
        Ok(BranchPath {
            branch,
            states: out_states,
            actions,
        })
    }

    /// The branch.
    pub fn branch(&self) -> MacroAction {
        self.branch
    }

    /// The states `s_0 … s_n`.
    pub fn states(&self) -> &[BranchState] {
        &self.states
    }

    /// The actions `a_0 … a_{n−1}`.
    pub fn actions(&self) -> &[BranchAction] {
        &self.actions
    }

    /// The first state.
    pub fn start(&self) -> BranchState {
        self.states[0]
    }

    /// Number of steps `n`.
    pub fn steps(&self) -> usize {
        self.actions.len()
    }

    /// As a MaxEnt demonstration over `model`'s ids, with its actions.
    ///
    /// # Errors
    /// [`BranchError::WrongKind`] if `model` is of another kind.
    pub fn demonstration(&self, model: &BranchModel) -> Result<Demonstration> {
        let states = self.states.iter().map(|s| model.id(s)).collect::<Result<Vec<_>>>()?;
        let actions = self.actions.iter().map(|a| a.action_id()).collect();
        Ok(Demonstration::with_actions(states, actions)?)
    }

    /// A key that orders paths by their contents (ids of the states, then of the actions),
    /// so that a set of paths can be put in an order that does not depend on how it was
    /// given.
    pub(crate) fn sort_key(&self) -> (Vec<usize>, Vec<usize>) {
        (
            self.states.iter().map(|s| s.to_id().index()).collect(),
            self.actions.iter().map(|a| a.index()).collect(),
        )
    }
}

/// `x → away → y` with nothing else changed becomes `x → y`, or `x` when `y = x`.
/// `states` must hold no repeats (consecutive equal states).
fn skip_away(states: &[BranchState]) -> Vec<BranchState> {
    let mut out: Vec<BranchState> = Vec::with_capacity(states.len());
    for (i, &s) in states.iter().enumerate() {
        // `states` holds no repeats, so a neighbour that differs from `s` in its zone
        // alone is not away itself
        let transit = i > 0
            && i + 1 < states.len()
            && s.zone() == Zone::Away
            && same_but_zone(&states[i - 1], &s)
            && same_but_zone(&s, &states[i + 1]);
        // there and back (`x → away → x`) leaves `x` once: a state equal to the last one
        // kept is not kept again
        if !transit && out.last() != Some(&s) {
            out.push(s);
        }
    }
    out
}

fn same_but_zone(a: &BranchState, b: &BranchState) -> bool {
    a.values()[..3] == b.values()[..3] && a.captured() == b.captured()
}

/// The shortest action sequence from `from` to `to` that releases nothing before its last
/// step (breadth-first over at most 100 states, actions in id order).
fn bridge(branch: MacroAction, from: &BranchState, to: &BranchState) -> Option<Vec<BranchAction>> {
    let n = BranchState::n_states(branch.kind());
    let mut parent: Vec<Option<(usize, BranchAction)>> = vec![None; n];
    let mut seen = vec![false; n];
    let start = from.to_id().index();
    seen[start] = true;
    let mut queue = VecDeque::from([*from]);
    while let Some(s) = queue.pop_front() {
        for a in BranchAction::ALL {
            let Some(next) = s.apply(branch, a) else { continue };
            let j = next.to_id().index();
            if next == *to {
                let mut actions = vec![a];
                let mut at = s.to_id().index();
                while let Some((p, pa)) = parent[at] {
                    actions.push(pa);
                    at = p;
                }
                actions.reverse();
                return Some(actions);
            }
            // a release ends the branch: it may only be the last step of a bridge
            if a == BranchAction::Release || seen[j] {
                continue;
            }
            seen[j] = true;
            parent[j] = Some((s.to_id().index(), a));
            queue.push_back(next);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_scene::ObjectKind;

    fn cup(t: u8, b: u8, s: u8, zone: Zone, held: bool) -> BranchState {
        BranchState::new(ObjectKind::Cup, t, b, s, zone, held).unwrap()
    }

    const H21: MacroAction = MacroAction::CupTableToShelves;

    #[test]
    fn away_transits_are_dropped_when_asked() {
        let seq = [
            cup(3, 0, 1, Zone::SmallShelf, false),
            cup(3, 0, 1, Zone::Away, false),
            cup(3, 0, 1, Zone::Table, false),
            cup(2, 0, 1, Zone::Table, true),
            cup(2, 0, 1, Zone::Away, true),
            cup(2, 0, 1, Zone::BigShelf, true),
            cup(2, 1, 1, Zone::BigShelf, false),
        ];
        let keep_away = PathOptions {
            skip_away_transits: false,
            ..PathOptions::default()
        };
        let keep = BranchPath::new(H21, &seq, keep_away).unwrap();
        assert_eq!(keep.steps(), 6);
        let skip = PathOptions::default();
        let p = BranchPath::new(H21, &seq, skip).unwrap();
        assert_eq!(
            p.actions(),
            &[
                BranchAction::MoveTo(Zone::Table),
                BranchAction::Grasp,
                BranchAction::MoveTo(Zone::BigShelf),
                BranchAction::Release
            ]
        );
        // there and back again through away: both dropped
        let back = [
            cup(3, 0, 1, Zone::Table, false),
            cup(3, 0, 1, Zone::Away, false),
            cup(3, 0, 1, Zone::Table, false),
            cup(2, 0, 1, Zone::Table, true),
            cup(2, 0, 1, Zone::SmallShelf, true),
            cup(2, 0, 2, Zone::SmallShelf, false),
        ];
        assert_eq!(BranchPath::new(H21, &back, skip).unwrap().steps(), 3);
        // a segment that starts away keeps its first state
        let from_away = [cup(3, 0, 1, Zone::Away, false), cup(3, 0, 1, Zone::Table, false)];
        assert_eq!(skip_away(&from_away), from_away.to_vec());
    }

    #[test]
    fn only_a_pass_through_away_that_changes_nothing_else_is_dropped() {
        let x = cup(3, 0, 1, Zone::Table, false);
        let y = cup(3, 0, 1, Zone::BigShelf, false);
        let away = cup(3, 0, 1, Zone::Away, false);
        assert_eq!(skip_away(&[x, away, y]), vec![x, y]);
        // there and back, twice
        assert_eq!(skip_away(&[x, away, x, away, x]), vec![x]);
        assert_eq!(skip_away(&[y, x, away, x, y]), vec![y, x, y]);
        // the cup was grasped on the way away, or put down on the way back: a real step,
        // kept on either side
        let held_away = cup(2, 0, 1, Zone::Away, true);
        let held_at_shelf = cup(2, 0, 1, Zone::BigShelf, true);
        assert_eq!(
            skip_away(&[x, held_away, held_at_shelf]),
            vec![x, held_away, held_at_shelf]
        );
        let shelved = cup(2, 1, 1, Zone::BigShelf, false);
        assert_eq!(skip_away(&[x, away, shelved]), vec![x, away, shelved]);
        let moved = cup(3, 1, 0, Zone::BigShelf, false);
        assert_eq!(skip_away(&[x, away, moved]), vec![x, away, moved]);
        // away first or last is no pass-through
        assert_eq!(skip_away(&[x, away]), vec![x, away]);
        assert_eq!(skip_away(&[away, x]), vec![away, x]);
        assert_eq!(skip_away(&[away]), vec![away]);
        assert!(skip_away(&[]).is_empty());
    }

    #[test]
    fn a_segment_that_ends_away_is_unfinished_whatever_the_options() {
        let x = cup(3, 0, 1, Zone::Table, false);
        let away = cup(3, 0, 1, Zone::Away, false);
        for skip_away_transits in [false, true] {
            let options = PathOptions {
                skip_away_transits,
                ..PathOptions::default()
            };
            let e = BranchPath::new(H21, &[x, away], options).unwrap_err();
            assert!(matches!(e, BranchError::Unfinished { .. }), "{e}");
        }
    }

    #[test]
    fn bad_segments_are_errors_that_name_what_is_wrong() {
        let s0 = cup(3, 0, 1, Zone::Table, false);
        let held = cup(2, 0, 1, Zone::Table, true);
        let at_bs = cup(2, 0, 1, Zone::BigShelf, true);
        let released = cup(2, 1, 1, Zone::BigShelf, false);
        let e = BranchPath::new(H21, &[s0], PathOptions::default()).unwrap_err();
        assert!(matches!(e, BranchError::ShortSegment { states: 1, .. }), "{e}");
        let e = BranchPath::new(H21, &[s0, held, at_bs], PathOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                BranchError::Unfinished {
                    action: BranchAction::MoveTo(Zone::BigShelf),
                    ..
                }
            ),
            "{e}"
        );
        let again = cup(2, 1, 1, Zone::Table, false);
        let e = BranchPath::new(H21, &[s0, held, at_bs, released, again], PathOptions::default()).unwrap_err();
        assert!(matches!(e, BranchError::EndsEarly { position: 2, .. }), "{e}");
        let plate = BranchState::new(ObjectKind::Plate, 4, 0, 0, Zone::Table, false).unwrap();
        let e = BranchPath::new(H21, &[s0, plate], PathOptions::default()).unwrap_err();
        assert!(matches!(e, BranchError::SegmentKind { position: 1, .. }), "{e}");
        // a jump that needs two objects moved: never linked, even bridged
        let far = cup(1, 2, 1, Zone::BigShelf, false);
        let bridge = PathOptions {
            bridge_gaps: true,
            ..PathOptions::default()
        };
        let e = BranchPath::from_states(H21, &[vec![s0, held, at_bs, released], vec![s0, far]], bridge).unwrap_err();
        assert!(
            matches!(
                e,
                BranchError::NotLinked {
                    segment: 1,
                    position: 0,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("segment 1"), "{e}");
        // a release onto the table is no step of H21
        let e = BranchPath::new(H21, &[held, s0], PathOptions::default()).unwrap_err();
        assert!(matches!(e, BranchError::NotLinked { .. }), "{e}");
    }
}
