//! [`DeterministicMdp`]: a compact stored model where every action has one outcome.

use crate::error::{MdpError, Result};
use crate::model::{Mdp, Transition, check_initial};
use crate::{ActionId, StateId};

/// An MDP in which each available action leads to exactly one next state: a next-state
/// table and a reward table of `S × A` entries each.
///
/// Grid navigation problems (the MaxEnt IRL benchmark grids, Dijkstra cost grids) have
/// this shape; storing them this way takes 12 bytes per `(s, a)` instead of a sparse row,
/// and value iteration over it is a gather per action.
///
/// # Example
/// ```
/// use hirl_mdp::{DeterministicMdp, Mdp, StateId, ActionId};
///
/// // state 0 --a0--> state 1 (terminal), reward -1; a1 stays in 0, reward -2
/// let next = vec![StateId(1), StateId(0), StateId(1), StateId(1)];
/// let reward = vec![-1.0, -2.0, 0.0, 0.0];
/// let mdp = DeterministicMdp::new(2, next, reward, vec![false, true])?;
/// assert_eq!(mdp.next_state(StateId(0), ActionId(0)), Some(StateId(1)));
/// assert!(!mdp.is_available(StateId(1), ActionId(0)));
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DeterministicMdp {
    n_states: usize,
    n_actions: usize,
    next: Vec<StateId>,
    reward: Vec<f64>,
    available: Vec<bool>,
    terminal: Vec<bool>,
    initial: Vec<(StateId, f64)>,
}

impl DeterministicMdp {
    /// A model with `n_actions` actions from its tables, laid out `s * n_actions + a`.
    ///
    /// Every action is available in every non-terminal state; terminal states have none
    /// (their table entries are ignored). Episodes start uniformly in the non-terminal
    /// states until [`DeterministicMdp::with_initial`] says otherwise.
    ///
    /// # Errors
    /// Tables of the wrong length, next states out of range, non-finite rewards of
    /// available actions.
    pub fn new(n_actions: usize, next: Vec<StateId>, reward: Vec<f64>, terminal: Vec<bool>) -> Result<Self> {
        let n_states = terminal.len();
        let available = (0..n_states * n_actions)
            .map(|k| !terminal[k / n_actions.max(1)])
            .collect();
        Self::with_availability(n_actions, next, reward, terminal, available)
    }

    /// As [`DeterministicMdp::new`], with an explicit availability mask of `S × A` entries.
    ///
    /// # Errors
    /// As [`DeterministicMdp::new`], and: an available action in a terminal state, a
    /// non-terminal state without an available action.
    pub fn with_availability(
        n_actions: usize,
        next: Vec<StateId>,
        reward: Vec<f64>,
        terminal: Vec<bool>,
        available: Vec<bool>,
    ) -> Result<Self> {
        let n_states = terminal.len();
        if n_states == 0 {
            return Err(MdpError::NoStates);
        }
        if n_actions == 0 {
            return Err(MdpError::NoActions);
        }
        let cells = n_states * n_actions;
        for (what, len) in [
            ("next-state table", next.len()),
            ("reward table", reward.len()),
            ("availability mask", available.len()),
        ] {
            if len != cells {
                return Err(MdpError::Length {
                    what,
                    expected: cells,
                    found: len,
                });
            }
        }
        for s in 0..n_states {
            let mut any = false;
            for a in 0..n_actions {
                let k = s * n_actions + a;
                if !available[k] {
                    continue;
                }
                let (state, action) = (StateId::new(s), ActionId::new(a));
                if terminal[s] {
                    return Err(MdpError::TerminalWithTransitions { state, action });
                }
                any = true;
                if next[k].index() >= n_states {
                    return Err(MdpError::NextStateOutOfRange {
                        state,
                        action,
                        next: u64::from(next[k].0),
                        n_states,
                    });
                }
                if !reward[k].is_finite() {
                    return Err(MdpError::NonFiniteReward {
                        state,
                        action,
                        next: next[k],
                        reward: reward[k],
                    });
                }
            }
            if !terminal[s] && !any {
                return Err(MdpError::StateWithoutAction { state: StateId::new(s) });
            }
        }
        // unavailable entries point at their own state with reward −∞, so that a backup
        // over all actions needs no availability test
        let (mut next, mut reward) = (next, reward);
        for k in 0..cells {
            if !available[k] {
                next[k] = StateId::new(k / n_actions);
                reward[k] = f64::NEG_INFINITY;
            }
        }
        let live = terminal.iter().filter(|t| !**t).count().max(1);
        let initial = (0..n_states)
            .filter(|&s| !terminal[s])
            .map(|s| (StateId::new(s), 1.0 / live as f64))
            .collect();
        Ok(Self {
            n_states,
            n_actions,
            next,
            reward,
            available,
            terminal,
            initial,
        })
    }

    /// Replaces the initial distribution.
    ///
    /// # Errors
    /// Ids out of range, probabilities outside `[0, 1]`, a sum other than one, mass on a
    /// terminal state.
    pub fn with_initial(mut self, dist: Vec<(StateId, f64)>) -> Result<Self> {
        check_initial(dist.iter().copied(), self.n_states, |s| self.terminal[s.index()])?;
        let mut dist = dist;
        dist.sort_by_key(|&(s, _)| s);
        self.initial = dist;
        Ok(self)
    }

    /// The state that `a` leads to from `s`, or `None` when unavailable.
    #[inline]
    pub fn next_state(&self, s: StateId, a: ActionId) -> Option<StateId> {
        let k = s.index() * self.n_actions + a.index();
        self.available[k].then(|| self.next[k])
    }

    /// The reward of taking `a` in `s` (`-∞` when unavailable).
    #[inline]
    pub fn reward(&self, s: StateId, a: ActionId) -> f64 {
        self.reward[s.index() * self.n_actions + a.index()]
    }

    /// The next-state table, `s * n_actions + a`.
    pub fn next_table(&self) -> &[StateId] {
        &self.next
    }
}

impl Mdp for DeterministicMdp {
    #[inline]
    fn n_states(&self) -> usize {
        self.n_states
    }
    #[inline]
    fn n_actions(&self) -> usize {
        self.n_actions
    }
    #[inline]
    fn is_terminal(&self, s: StateId) -> bool {
        self.terminal[s.index()]
    }
    #[inline]
    fn is_available(&self, s: StateId, a: ActionId) -> bool {
        self.available[s.index() * self.n_actions + a.index()]
    }
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_ {
        let k = s.index() * self.n_actions + a.index();
        self.available[k]
            .then(|| Transition {
                next: self.next[k],
                prob: 1.0,
                reward: self.reward[k],
                done: false,
            })
            .into_iter()
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        self.initial.clone()
    }
    #[inline]
    fn expected_reward(&self, s: StateId, a: ActionId) -> f64 {
        self.reward[s.index() * self.n_actions + a.index()]
    }
    #[inline]
    fn backup(&self, s: StateId, a: ActionId, gamma: f64, values: &[f64]) -> f64 {
        let k = s.index() * self.n_actions + a.index();
        self.reward[k] + gamma * values[self.next[k].index()]
    }
    #[inline]
    fn bellman_max(&self, s: StateId, gamma: f64, values: &[f64]) -> f64 {
        if self.terminal[s.index()] {
            return 0.0;
        }
        let base = s.index() * self.n_actions;
        let next = &self.next[base..base + self.n_actions];
        let reward = &self.reward[base..base + self.n_actions];
        // four independent maxima: a single running maximum would serialise the
        // latency of every comparison
        let mut best = [f64::NEG_INFINITY; 4];
        let (next4, next_rest) = next.split_at(next.len() / 4 * 4);
        let (reward4, reward_rest) = reward.split_at(next4.len());
        for (n, r) in next4.chunks_exact(4).zip(reward4.chunks_exact(4)) {
            for k in 0..4 {
                let q = r[k] + gamma * values[n[k].index()];
                best[k] = if q > best[k] { q } else { best[k] };
            }
        }
        for (n, r) in next_rest.iter().zip(reward_rest) {
            let q = r + gamma * values[n.index()];
            best[0] = if q > best[0] { q } else { best[0] };
        }
        let a = if best[1] > best[0] { best[1] } else { best[0] };
        let b = if best[3] > best[2] { best[3] } else { best[2] };
        if b > a { b } else { a }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FiniteMdp, check_model};

    #[test]
    fn agrees_with_its_stored_form() {
        // every reward distinct: an entry read from the wrong row or column shows
        let next = vec![StateId(1), StateId(0), StateId(2), StateId(0), StateId(0), StateId(0)];
        let reward = vec![-1.0, -2.0, -0.5, -3.0, 0.0, 0.0];
        let m = DeterministicMdp::new(2, next.clone(), reward.clone(), vec![false, false, true]).unwrap();
        check_model(&m).unwrap();
        let f = FiniteMdp::from_model(&m).unwrap();
        let v = [1.0, 2.0, 3.0];
        for s in StateId::all(3) {
            for a in ActionId::all(2) {
                assert_eq!(m.is_available(s, a), f.is_available(s, a));
                if m.is_available(s, a) {
                    let k = s.index() * 2 + a.index();
                    assert_eq!(m.reward(s, a), reward[k], "{s:?} {a:?}");
                    assert_eq!(m.expected_reward(s, a), reward[k], "{s:?} {a:?}");
                    assert_eq!(m.next_state(s, a), Some(next[k]), "{s:?} {a:?}");
                    assert_eq!(m.backup(s, a, 0.9, &v), f.backup(s, a, 0.9, &v));
                    assert_eq!(m.backup(s, a, 0.9, &v), reward[k] + 0.9 * v[next[k].index()]);
                }
            }
        }
    }

    #[test]
    fn rejects_bad_tables() {
        let err = DeterministicMdp::new(2, vec![StateId(0); 3], vec![0.0; 4], vec![false, false]).unwrap_err();
        assert_eq!(
            err,
            MdpError::Length {
                what: "next-state table",
                expected: 4,
                found: 3
            }
        );
        let err = DeterministicMdp::new(1, vec![StateId(5), StateId(0)], vec![0.0; 2], vec![false, false]).unwrap_err();
        assert_eq!(
            err,
            MdpError::NextStateOutOfRange {
                state: StateId(0),
                action: ActionId(0),
                next: 5,
                n_states: 2
            }
        );
    }

    #[test]
    fn an_availability_mask_is_checked_and_hides_what_it_masks() {
        let with = |next: &[u32], reward: &[f64], terminal: &[bool], available: &[bool]| {
            DeterministicMdp::with_availability(
                2,
                next.iter().map(|&s| StateId(s)).collect(),
                reward.to_vec(),
                terminal.to_vec(),
                available.to_vec(),
            )
        };
        assert_eq!(with(&[], &[], &[], &[]), Err(MdpError::NoStates));
        assert_eq!(
            DeterministicMdp::new(0, vec![], vec![], vec![false]),
            Err(MdpError::NoActions)
        );
        assert_eq!(
            with(&[0; 4], &[0.0; 3], &[false; 2], &[true; 4]),
            Err(MdpError::Length {
                what: "reward table",
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            with(&[0; 4], &[0.0; 4], &[false; 2], &[true; 5]),
            Err(MdpError::Length {
                what: "availability mask",
                expected: 4,
                found: 5
            })
        );
        // state 1 terminal with an action, state 0 with none
        assert_eq!(
            with(&[0; 4], &[0.0; 4], &[false, true], &[true, false, false, true]),
            Err(MdpError::TerminalWithTransitions {
                state: StateId(1),
                action: ActionId(1)
            })
        );
        assert_eq!(
            with(&[0; 4], &[0.0; 4], &[false, false], &[true, false, false, false]),
            Err(MdpError::StateWithoutAction { state: StateId(1) })
        );
        assert_eq!(
            with(&[0, 1, 1, 0], &[0.0, f64::INFINITY, 0.0, 0.0], &[false; 2], &[true; 4]),
            Err(MdpError::NonFiniteReward {
                state: StateId(0),
                action: ActionId(1),
                next: StateId(1),
                reward: f64::INFINITY
            })
        );
        // masked entries may hold anything: they become a stay with reward −∞
        let m = with(
            &[1, 9, 0, 1],
            &[-1.0, f64::NAN, 2.0, 0.0],
            &[false, false],
            &[true, false, true, false],
        )
        .unwrap();
        check_model(&m).unwrap();
        assert_eq!(m.next_table(), &[StateId(1), StateId(0), StateId(0), StateId(1)]);
        assert_eq!(m.next_state(StateId(0), ActionId(1)), None);
        assert_eq!(m.next_state(StateId(1), ActionId(0)), Some(StateId(0)));
        assert_eq!(m.reward(StateId(0), ActionId(1)), f64::NEG_INFINITY);
        assert_eq!(m.expected_reward(StateId(1), ActionId(0)), 2.0);
        assert_eq!(m.transitions(StateId(0), ActionId(1)).count(), 0);
        let t: Vec<Transition> = m.transitions(StateId(0), ActionId(0)).collect();
        assert_eq!(
            t,
            vec![Transition {
                next: StateId(1),
                prob: 1.0,
                reward: -1.0,
                done: false
            }]
        );
        // the maximum skips the masked action: V = (2, 1) gives −1 + 0.5 in state 0
        assert_eq!(m.bellman_max(StateId(0), 0.5, &[2.0, 1.0]), -0.5);
        assert_eq!(m.bellman_max(StateId(1), 0.5, &[2.0, 1.0]), 3.0);
    }

    #[test]
    fn episodes_start_uniformly_in_the_live_states_unless_told_otherwise() {
        let next = vec![StateId(1); 6];
        let m = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false, true, false]).unwrap();
        assert_eq!(m.initial_distribution(), vec![(StateId(0), 0.5), (StateId(2), 0.5)]);
        let m = m.with_initial(vec![(StateId(2), 0.25), (StateId(0), 0.75)]).unwrap();
        assert_eq!(m.initial_distribution(), vec![(StateId(0), 0.75), (StateId(2), 0.25)]);
        let again = |d: Vec<(StateId, f64)>| m.clone().with_initial(d);
        assert_eq!(
            again(vec![(StateId(1), 1.0)]),
            Err(MdpError::InitialTerminal {
                state: StateId(1),
                prob: 1.0
            })
        );
        assert_eq!(again(vec![(StateId(0), 0.5)]), Err(MdpError::InitialSum { sum: 0.5 }));
        assert_eq!(
            again(vec![(StateId(3), 1.0)]),
            Err(MdpError::StateOutOfRange { state: 3, n_states: 3 })
        );
    }

    #[test]
    fn the_bellman_maximum_is_the_best_backup_in_every_lane() {
        // 19 actions: four chunks of four and a rest of three; the best action is moved
        // through every position
        let n_actions = 19;
        let values: Vec<f64> = (0..n_actions).map(|k| (k as f64 * 0.37).sin()).collect();
        for best in 0..n_actions {
            let next: Vec<StateId> = (0..n_actions * n_actions)
                .map(|k| StateId::new((k * 7 + 3) % n_actions))
                .collect();
            let mut reward: Vec<f64> = (0..n_actions * n_actions).map(|k| -((k % 5) as f64)).collect();
            let mut terminal = vec![false; n_actions];
            terminal[n_actions - 1] = true;
            reward[best] = 10.0;
            // and in state 1, whose row starts past the first
            reward[n_actions + (best + 5) % n_actions] = 20.0;
            let m = DeterministicMdp::new(n_actions, next, reward, terminal).unwrap();
            for (s, top) in [(StateId(0), 10.0), (StateId(1), 20.0)] {
                let by_action = ActionId::all(n_actions)
                    .map(|a| m.backup(s, a, 0.9, &values))
                    .fold(f64::NEG_INFINITY, f64::max);
                let q = m.bellman_max(s, 0.9, &values);
                assert_eq!(q, by_action, "state {s:?}, best action {best}");
                assert!(q >= top - 0.9, "state {s:?}, best action {best}: {q}");
            }
            assert_eq!(m.bellman_max(StateId::new(n_actions - 1), 0.9, &values), 0.0);
        }
    }
}
