//! The interface every solver works against: [`Mdp`].
//!
//! A model answers, for a state and an action, which transitions are possible. Stored
//! models ([`FiniteMdp`](crate::FiniteMdp), [`DeterministicMdp`](crate::DeterministicMdp))
//! hand out slices of their tables; computed models (grids of 10⁴ to 10⁶ cells in
//! `hirl-gridworld` and `hirl-nav`) produce their transitions on the fly, so that no solver
//! ever needs a materialised table.

use crate::error::{MdpError, PROBABILITY_TOLERANCE, Result};
use crate::{ActionId, StateId};

/// One outcome of taking an action in a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The state the outcome leads to.
    pub next: StateId,
    /// Its probability, in `[0, 1]`.
    pub prob: f64,
    /// The reward received on this transition.
    pub reward: f64,
    /// Whether the episode ends with this transition (Gymnasium's `terminated`): its value
    /// is its reward alone, with no bootstrapping from `next`.
    pub done: bool,
}

/// A finite Markov decision process, stored or computed.
///
/// States and actions are dense ids `0..n_states()` and `0..n_actions()`. A *terminal*
/// state is absorbing with value zero and has no available action. Every non-terminal
/// state has at least one available action, and the transitions of an available action
/// form a probability distribution over states.
///
/// Implementors need only the first five methods; [`Mdp::backup`] and
/// [`Mdp::expected_reward`] have default implementations that stored models override
/// with precomputed tables, because they are the inner loop of every solver.
pub trait Mdp: Sync {
    /// Number of states.
    fn n_states(&self) -> usize;

    /// Number of actions (the same action set for every state; see
    /// [`Mdp::is_available`]).
    fn n_actions(&self) -> usize;

    /// Whether `s` is terminal: absorbing, value zero, no actions.
    fn is_terminal(&self, s: StateId) -> bool;

    /// Whether action `a` can be taken in state `s`.
    fn is_available(&self, s: StateId, a: ActionId) -> bool;

    /// The outcomes of taking `a` in `s`. Empty when `a` is not available in `s`.
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_;

    /// The distribution of the first state of an episode, as `(state, probability)`
    /// pairs in increasing state order.
    fn initial_distribution(&self) -> Vec<(StateId, f64)>;

    /// Expected immediate reward `R(s, a) = Σ P(s'|s,a) r(s,a,s')`.
    fn expected_reward(&self, s: StateId, a: ActionId) -> f64 {
        self.transitions(s, a).map(|t| t.prob * t.reward).sum()
    }

    /// One Bellman backup: `R(s, a) + γ Σ_{s' not done} P(s'|s,a) V(s')`.
    ///
    /// `values` has one entry per state. The value of an outcome that ends the episode is
    /// its reward alone.
    fn backup(&self, s: StateId, a: ActionId, gamma: f64, values: &[f64]) -> f64 {
        let mut acc = 0.0;
        let mut cont = 0.0;
        for t in self.transitions(s, a) {
            acc += t.prob * t.reward;
            if !t.done {
                cont += t.prob * values[t.next.index()];
            }
        }
        acc + gamma * cont
    }

    /// The Bellman optimality backup of one state: `max_a backup(s, a, γ, V)` over the
    /// available actions, and 0 in terminal states.
    ///
    /// Stored models override it with a loop over their contiguous rows.
    fn bellman_max(&self, s: StateId, gamma: f64, values: &[f64]) -> f64 {
        if self.is_terminal(s) {
            return 0.0;
        }
        let mut best = f64::NEG_INFINITY;
        for a in ActionId::all(self.n_actions()) {
            if self.is_available(s, a) {
                let q = self.backup(s, a, gamma, values);
                if q > best {
                    best = q;
                }
            }
        }
        best
    }

    /// The actions available in `s`, in increasing order.
    fn actions(&self, s: StateId) -> impl Iterator<Item = ActionId> + '_ {
        ActionId::all(self.n_actions()).filter(move |&a| self.is_available(s, a))
    }
}

/// Checks that `model` obeys every rule of [`Mdp`]: every non-terminal state has an
/// available action, every available action's outcomes form a distribution inside the
/// state space with finite rewards, terminal states have no actions, and the initial
/// distribution is a distribution.
///
/// Stored models are checked when they are built; this function is for computed models
/// (and for tests of them).
///
/// # Errors
/// The first rule broken, naming the state, action and value.
///
/// # Complexity
/// O(S·A + number of transitions).
pub fn check_model<M: Mdp + ?Sized>(model: &M) -> Result<()> {
    let (n_states, n_actions) = (model.n_states(), model.n_actions());
    if n_states == 0 {
        return Err(MdpError::NoStates);
    }
    if n_actions == 0 {
        return Err(MdpError::NoActions);
    }
    for s in StateId::all(n_states) {
        let terminal = model.is_terminal(s);
        let mut any = false;
        for a in ActionId::all(n_actions) {
            if !model.is_available(s, a) {
                continue;
            }
            if terminal {
                return Err(MdpError::TerminalWithTransitions { state: s, action: a });
            }
            any = true;
            let mut sum = 0.0;
            for t in model.transitions(s, a) {
                if t.next.index() >= n_states {
                    return Err(MdpError::NextStateOutOfRange {
                        state: s,
                        action: a,
                        next: u64::from(t.next.0),
                        n_states,
                    });
                }
                if !(0.0..=1.0).contains(&t.prob) {
                    return Err(MdpError::InvalidProbability {
                        state: s,
                        action: a,
                        next: t.next,
                        prob: t.prob,
                    });
                }
                if !t.reward.is_finite() {
                    return Err(MdpError::NonFiniteReward {
                        state: s,
                        action: a,
                        next: t.next,
                        reward: t.reward,
                    });
                }
                sum += t.prob;
            }
            if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                return Err(MdpError::RowSum {
                    state: s,
                    action: a,
                    sum,
                });
            }
        }
        if !terminal && !any {
            return Err(MdpError::StateWithoutAction { state: s });
        }
    }
    check_initial(model.initial_distribution().iter().copied(), n_states, |s| {
        model.is_terminal(s)
    })
}

/// Checks a sparse initial distribution: ids in range, probabilities in `[0, 1]`, sum one,
/// no mass on terminal states.
pub(crate) fn check_initial(
    dist: impl Iterator<Item = (StateId, f64)>,
    n_states: usize,
    is_terminal: impl Fn(StateId) -> bool,
) -> Result<()> {
    let mut sum = 0.0;
    for (s, p) in dist {
        if s.index() >= n_states {
            return Err(MdpError::StateOutOfRange {
                state: u64::from(s.0),
                n_states,
            });
        }
        if !(0.0..=1.0).contains(&p) {
            return Err(MdpError::InitialProbability { state: s, prob: p });
        }
        if p > 0.0 && is_terminal(s) {
            return Err(MdpError::InitialTerminal { state: s, prob: p });
        }
        sum += p;
    }
    if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
        return Err(MdpError::InitialSum { sum });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{Raw, t};

    /// 3 states, 2 actions. State 0: action 0 to 1 (0.25, reward 4) or done in 2 (0.75,
    /// reward −2), action 1 unavailable. State 1: action 0 stays (reward −1), action 1 to
    /// 2 (reward 3). State 2 is terminal.
    fn raw() -> Raw {
        Raw {
            n_actions: 2,
            terminal: vec![false, false, true],
            rows: vec![
                vec![Some(vec![t(1, 0.25, 4.0, false), t(2, 0.75, -2.0, true)]), None],
                vec![Some(vec![t(1, 1.0, -1.0, false)]), Some(vec![t(2, 1.0, 3.0, false)])],
                vec![None, None],
            ],
            initial: vec![(StateId(0), 1.0)],
        }
    }

    #[test]
    fn the_default_backups_weigh_rewards_and_skip_what_is_done() {
        let m = raw();
        check_model(&m).unwrap();
        let v = [10.0, 20.0, 1000.0];
        assert_eq!(m.expected_reward(StateId(0), ActionId(0)), 1.0 - 1.5);
        // the done outcome adds its reward and no value
        assert_eq!(m.backup(StateId(0), ActionId(0), 0.5, &v), -0.5 + 0.5 * 0.25 * 20.0);
        assert_eq!(m.backup(StateId(1), ActionId(1), 0.5, &v), 3.0 + 500.0);
        assert_eq!(m.bellman_max(StateId(1), 0.5, &v), 503.0);
        assert_eq!(m.bellman_max(StateId(1), 0.0, &v), 3.0);
        assert_eq!(m.bellman_max(StateId(0), 0.5, &v), 2.0);
        assert_eq!(m.bellman_max(StateId(2), 0.5, &v), 0.0);
        assert_eq!(m.actions(StateId(0)).collect::<Vec<_>>(), vec![ActionId(0)]);
        assert_eq!(
            m.actions(StateId(1)).collect::<Vec<_>>(),
            vec![ActionId(0), ActionId(1)]
        );
        assert_eq!(m.actions(StateId(2)).count(), 0);
        // every action below −∞: the maximum is the largest of them
        let mut low = raw();
        low.rows[1] = vec![Some(vec![t(1, 1.0, -7.0, true)]), Some(vec![t(2, 1.0, -9.0, false)])];
        assert_eq!(low.bellman_max(StateId(1), 0.9, &[0.0; 3]), -7.0);
        // an unavailable action does not count, though its empty backup, 0, would win
        low.rows[1][0] = None;
        assert_eq!(low.bellman_max(StateId(1), 0.9, &[0.0; 3]), -9.0);
    }

    #[test]
    fn a_model_check_names_the_state_action_and_value_at_fault() {
        let with = |f: &dyn Fn(&mut Raw)| {
            let mut m = raw();
            f(&mut m);
            check_model(&m)
        };
        assert_eq!(
            with(&|m| {
                m.rows.clear();
                m.terminal.clear();
            }),
            Err(MdpError::NoStates)
        );
        assert_eq!(with(&|m| m.n_actions = 0), Err(MdpError::NoActions));
        assert_eq!(
            with(&|m| m.rows[2][1] = Some(vec![t(2, 1.0, 0.0, false)])),
            Err(MdpError::TerminalWithTransitions {
                state: StateId(2),
                action: ActionId(1)
            })
        );
        assert_eq!(
            with(&|m| m.rows[1][1] = Some(vec![t(3, 1.0, 0.0, false)])),
            Err(MdpError::NextStateOutOfRange {
                state: StateId(1),
                action: ActionId(1),
                next: 3,
                n_states: 3
            })
        );
        for prob in [-0.25, 1.25, f64::NAN] {
            let e = with(&|m| m.rows[1][1] = Some(vec![t(2, prob, 0.0, false)])).unwrap_err();
            assert!(
                matches!(e, MdpError::InvalidProbability { state: StateId(1), action: ActionId(1), next: StateId(2), prob: p }
                    if p.to_bits() == prob.to_bits()),
                "{prob}: {e:?}"
            );
        }
        for reward in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            let e = with(&|m| m.rows[1][0] = Some(vec![t(1, 1.0, reward, false)])).unwrap_err();
            assert!(
                matches!(
                    e,
                    MdpError::NonFiniteReward {
                        state: StateId(1),
                        action: ActionId(0),
                        ..
                    }
                ),
                "{reward}: {e:?}"
            );
        }
        // rows sum to one within the tolerance
        let split = |p: f64| Some(vec![t(1, 0.5, 0.0, false), t(2, p, 0.0, false)]);
        assert_eq!(with(&|m| m.rows[1][1] = split(0.5 + 0.5e-9)), Ok(()));
        assert_eq!(with(&|m| m.rows[1][1] = split(0.5 - 0.5e-9)), Ok(()));
        for p in [0.25, 0.5 + 2e-9, 0.5 - 2e-9] {
            assert_eq!(
                with(&|m| m.rows[1][1] = split(p)),
                Err(MdpError::RowSum {
                    state: StateId(1),
                    action: ActionId(1),
                    sum: 0.5 + p
                }),
                "{p}"
            );
        }
        assert_eq!(
            with(&|m| m.rows[1][1] = Some(vec![])),
            Err(MdpError::RowSum {
                state: StateId(1),
                action: ActionId(1),
                sum: 0.0
            })
        );
        assert_eq!(
            with(&|m| m.rows[1] = vec![None, None]),
            Err(MdpError::StateWithoutAction { state: StateId(1) })
        );
        // a terminal state without actions is fine; the initial distribution is checked
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(5), 1.0)]),
            Err(MdpError::StateOutOfRange { state: 5, n_states: 3 })
        );
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(0), 1.5)]),
            Err(MdpError::InitialProbability {
                state: StateId(0),
                prob: 1.5
            })
        );
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(0), 0.5), (StateId(2), 0.5)]),
            Err(MdpError::InitialTerminal {
                state: StateId(2),
                prob: 0.5
            })
        );
        // a terminal state of probability 0 may be listed
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(0), 1.0), (StateId(2), 0.0)]),
            Ok(())
        );
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(0), 0.5), (StateId(1), 0.25)]),
            Err(MdpError::InitialSum { sum: 0.75 })
        );
        assert_eq!(
            with(&|m| m.initial = vec![(StateId(0), 0.5), (StateId(1), 0.5 + 0.5e-9)]),
            Ok(())
        );
        assert_eq!(with(&|m| m.initial = vec![]), Err(MdpError::InitialSum { sum: 0.0 }));
    }
}
