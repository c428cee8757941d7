//! Seeded random MDPs, for tests, property tests and benchmarks.

use crate::finite::FiniteMdp;
use crate::sample::rng_stream;
use rand::RngExt;

/// Shape of a random MDP drawn by [`random_mdp`].
#[derive(Debug, Clone, PartialEq)]
pub struct RandomMdp {
    /// Number of states (≥ 1).
    pub n_states: usize,
    /// Number of actions (≥ 1).
    pub n_actions: usize,
    /// Outcomes per `(state, action)`: between 1 and this many distinct next states.
    pub max_branching: usize,
    /// Probability that a state is terminal (at least one state never is).
    pub terminal_prob: f64,
    /// Probability that an action other than the first is unavailable in a state.
    pub unavailable_prob: f64,
    /// Probability that an outcome ends the episode (`done`).
    pub done_prob: f64,
    /// Rewards are uniform in `[-reward_scale, reward_scale]`.
    pub reward_scale: f64,
}

impl RandomMdp {
    /// `n_states × n_actions` with up to 3 outcomes, 10% terminal states, 20% unavailable
    /// actions, 5% `done` outcomes, rewards in [-1, 1].
    pub fn new(n_states: usize, n_actions: usize) -> Self {
        Self {
            n_states,
            n_actions,
            max_branching: 3,
            terminal_prob: 0.1,
            unavailable_prob: 0.2,
            done_prob: 0.05,
            reward_scale: 1.0,
        }
    }
}

/// Draws a valid MDP of the given shape from `seed`.
///
/// # Panics
/// If `n_states`, `n_actions` or `max_branching` is zero (shapes are chosen by the
/// programmer, not read from input).
pub fn random_mdp(shape: &RandomMdp, seed: u64) -> FiniteMdp {
    assert!(
        shape.n_states > 0 && shape.n_actions > 0 && shape.max_branching > 0,
        "empty random MDP shape"
    );
    let mut rng = rng_stream(seed, 0);
    let n = shape.n_states;
    let keep_live = rng.random_range(0..n);
    let terminal: Vec<bool> = (0..n)
        .map(|s| s != keep_live && rng.random::<f64>() < shape.terminal_prob)
        .collect();
    let mut b = FiniteMdp::builder(n, shape.n_actions);
    let mut weights = Vec::new();
    for s in 0..n {
        if terminal[s] {
            b.terminal(s);
            continue;
        }
        for a in 0..shape.n_actions {
            if a > 0 && rng.random::<f64>() < shape.unavailable_prob {
                continue;
            }
            let k = rng.random_range(1..=shape.max_branching.min(n));
            let mut nexts: Vec<usize> = Vec::with_capacity(k);
            while nexts.len() < k {
                let x = rng.random_range(0..n);
                if !nexts.contains(&x) {
                    nexts.push(x);
                }
            }
            weights.clear();
            weights.extend((0..k).map(|_| rng.random::<f64>() + 0.05));
            let total: f64 = weights.iter().sum();
            for (&x, &w) in nexts.iter().zip(&weights) {
                let r = (rng.random::<f64>() * 2.0 - 1.0) * shape.reward_scale;
                let done = rng.random::<f64>() < shape.done_prob;
                b.transition_done(s, a, x, w / total, r, done);
            }
        }
    }
    match b.build() {
        Ok(m) => m,
        Err(e) => unreachable!("random_mdp builds only valid models: {e}"),
    }
}

/// proptest strategies for random valid MDPs (feature `proptest`).
#[cfg(feature = "proptest")]
pub mod strategies {
    use super::{RandomMdp, random_mdp};
    use crate::finite::FiniteMdp;
    use proptest::prelude::*;

    /// Random valid MDPs with up to `max_states` states and `max_actions` actions.
    pub fn arb_mdp(max_states: usize, max_actions: usize) -> impl Strategy<Value = FiniteMdp> {
        (1..=max_states, 1..=max_actions, any::<u64>()).prop_map(|(n, m, seed)| random_mdp(&RandomMdp::new(n, m), seed))
    }

    /// As [`arb_mdp`] with no `done` outcomes and no terminal states, so that every state
    /// lives forever (for tests of discounted quantities).
    pub fn arb_ergodic_mdp(max_states: usize, max_actions: usize) -> impl Strategy<Value = FiniteMdp> {
        (1..=max_states, 1..=max_actions, any::<u64>()).prop_map(|(n, m, seed)| {
            let shape = RandomMdp {
                terminal_prob: 0.0,
                done_prob: 0.0,
                ..RandomMdp::new(n, m)
            };
            random_mdp(&shape, seed)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ActionId, Mdp, StateId};

    /// Over all available `(s, a)` of `m`: the rows.
    fn rows(m: &FiniteMdp) -> Vec<&[crate::Transition]> {
        StateId::all(m.n_states())
            .flat_map(|s| m.actions(s).map(move |a| m.row(s, a)))
            .collect()
    }

    #[test]
    fn the_shape_s_extremes_are_met_exactly() {
        let base = RandomMdp::new(40, 3);
        let all_terminal = random_mdp(
            &RandomMdp {
                terminal_prob: 1.0,
                ..base.clone()
            },
            1,
        );
        assert_eq!(all_terminal.terminal_states().count(), 39, "one state is kept live");
        let only_first = random_mdp(
            &RandomMdp {
                unavailable_prob: 1.0,
                terminal_prob: 0.0,
                ..base.clone()
            },
            2,
        );
        for s in StateId::all(40) {
            assert_eq!(only_first.actions(s).collect::<Vec<_>>(), vec![ActionId(0)]);
        }
        let every = random_mdp(
            &RandomMdp {
                unavailable_prob: 0.0,
                terminal_prob: 0.0,
                done_prob: 1.0,
                reward_scale: 0.0,
                max_branching: 1,
                ..base.clone()
            },
            3,
        );
        assert_eq!(every.n_transitions(), 40 * 3);
        for row in rows(&every) {
            assert_eq!(row.len(), 1);
            assert_eq!((row[0].prob, row[0].reward, row[0].done), (1.0, 0.0, true));
        }
        // more outcomes asked for than there are states: at most every state, once
        let wide = random_mdp(
            &RandomMdp {
                max_branching: 9,
                done_prob: 0.0,
                ..RandomMdp::new(3, 2)
            },
            4,
        );
        for row in rows(&wide) {
            assert!(row.len() <= 3 && !row.iter().any(|t| t.done));
            let mut next: Vec<StateId> = row.iter().map(|t| t.next).collect();
            next.dedup();
            assert_eq!(next.len(), row.len());
        }
        assert!(rows(&wide).iter().any(|r| r.len() == 3));
    }

    #[test]
    fn the_shape_s_probabilities_are_its_frequencies() {
        let shape = RandomMdp {
            reward_scale: 2.0,
            max_branching: 4,
            ..RandomMdp::new(3000, 4)
        };
        let m = random_mdp(&shape, 5);
        let terminal = m.terminal_states().count() as f64 / 3000.0;
        assert!((terminal - 0.1).abs() < 0.02, "{terminal}");
        let live: Vec<StateId> = StateId::all(3000).filter(|&s| !m.is_terminal(s)).collect();
        let m = &m;
        let later = live
            .iter()
            .flat_map(|&s| (1..4).map(move |a| m.is_available(s, ActionId(a))))
            .collect::<Vec<_>>();
        let unavailable = later.iter().filter(|a| !**a).count() as f64 / later.len() as f64;
        assert!((unavailable - 0.2).abs() < 0.02, "{unavailable}");
        assert!(live.iter().all(|&s| m.is_available(s, ActionId(0))));
        let all: Vec<&crate::Transition> = rows(m).into_iter().flatten().collect();
        let done = all.iter().filter(|t| t.done).count() as f64 / all.len() as f64;
        assert!((done - 0.05).abs() < 0.01, "{done}");
        // rewards fill [−2, 2]; outcomes 1 to 4, each count about equally often
        assert!(all.iter().all(|t| t.reward.abs() <= 2.0));
        assert!(all.iter().any(|t| t.reward > 1.9) && all.iter().any(|t| t.reward < -1.9));
        let mean = all.iter().map(|t| t.reward).sum::<f64>() / all.len() as f64;
        assert!(mean.abs() < 0.05, "{mean}");
        let mut sizes = [0usize; 5];
        for row in rows(m) {
            sizes[row.len()] += 1;
        }
        let n_rows = rows(m).len() as f64;
        for (k, &c) in sizes.iter().enumerate().skip(1) {
            assert!((c as f64 / n_rows - 0.25).abs() < 0.02, "{k} outcomes: {c} of {n_rows}");
        }
        // weights of at least 0.05 against at most 1.05: no outcome is negligible
        for row in rows(m) {
            let least = row.iter().map(|t| t.prob).fold(1.0, f64::min);
            assert!(
                least >= 0.05 / (0.05 + 1.05 * (row.len() - 1) as f64) - 1e-12,
                "{row:?}"
            );
        }
    }

    #[test]
    fn a_seed_fixes_the_model() {
        let shape = RandomMdp::new(30, 3);
        assert_eq!(random_mdp(&shape, 8), random_mdp(&shape, 8));
        assert_ne!(random_mdp(&shape, 8), random_mdp(&shape, 9));
    }

    #[test]
    #[should_panic(expected = "empty random MDP shape")]
    fn an_empty_shape_is_a_programming_error() {
        random_mdp(&RandomMdp::new(0, 2), 0);
    }
}
