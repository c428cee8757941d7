//! Seeded simulation: one step, a start state, a whole trajectory.

use crate::error::{MdpError, Result};
use crate::model::Mdp;
use crate::policy::Policy;
use crate::{ActionId, StateId};
use rand::SeedableRng;
use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;

/// Stream `stream` of the run seeded with `seed`: `ChaCha8Rng::seed_from_u64(seed)`
/// followed by `set_stream(stream)`. Independent parts of one run (seeds of an
/// experiment, workers, demonstrations) each take their own stream, so that adding one
/// never changes the numbers of another.
pub fn rng_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// It reached a terminal state or took a transition that ends the episode.
    Terminated,
    /// It was cut off at the step limit.
    Truncated,
}

/// The outcome of one simulated step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The state reached.
    pub next: StateId,
    /// The reward received.
    pub reward: f64,
    /// Whether the episode ended: a `done` transition or a terminal `next`.
    pub done: bool,
}

/// Draws the outcome of taking `a` in `s`.
///
/// # Errors
/// [`MdpError::UnavailableAction`] when `a` is not available in `s`.
pub fn step<M: Mdp + ?Sized>(model: &M, s: StateId, a: ActionId, rng: &mut impl Rng) -> Result<Step> {
    let mut u: f64 = rng.random();
    let mut last = None;
    for t in model.transitions(s, a) {
        if t.prob <= 0.0 {
            continue;
        }
        last = Some(t);
        if u < t.prob {
            break;
        }
        u -= t.prob;
    }
    // rounding can leave u just above the last probability: the last outcome is taken
    let t = last.ok_or(MdpError::UnavailableAction { state: s, action: a })?;
    Ok(Step {
        next: t.next,
        reward: t.reward,
        done: t.done || model.is_terminal(t.next),
    })
}

/// Draws a state from a sparse distribution (as returned by
/// [`Mdp::initial_distribution`]).
///
/// # Panics
/// If `dist` is empty.
pub fn sample_from(dist: &[(StateId, f64)], rng: &mut impl Rng) -> StateId {
    let mut u: f64 = rng.random();
    for &(s, p) in dist {
        if u < p {
            return s;
        }
        u -= p;
    }
    match dist.last() {
        Some(&(s, _)) => s,
        None => panic!("sample_from: empty distribution"),
    }
}

/// A simulated episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// `s_0, …, s_n`: one more than the actions.
    pub states: Vec<StateId>,
    /// `a_0, …, a_{n−1}`.
    pub actions: Vec<ActionId>,
    /// `r_1, …, r_n`.
    pub rewards: Vec<f64>,
    /// Whether it ended or was cut off.
    pub termination: Termination,
}

impl Trajectory {
    /// Number of steps taken.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether no step was taken.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// `Σ_k γ^k r_{k+1}`.
    pub fn discounted_return(&self, gamma: f64) -> f64 {
        self.rewards.iter().rev().fold(0.0, |acc, r| r + gamma * acc)
    }
}

/// Follows `policy` from `start` for at most `max_steps` steps.
///
/// The episode ends ([`Termination::Terminated`]) in a terminal state or after a `done`
/// transition, and is cut off ([`Termination::Truncated`]) after `max_steps`.
///
/// # Errors
/// [`MdpError::MissingAction`] when the policy has no action in a non-terminal state it
/// reaches; [`MdpError::UnavailableAction`] when it picks one that is unavailable.
pub fn sample_trajectory<M: Mdp + ?Sized, P: Policy>(
    model: &M,
    policy: &P,
    start: StateId,
    max_steps: usize,
    rng: &mut impl Rng,
) -> Result<Trajectory> {
    let mut traj = Trajectory {
        states: vec![start],
        actions: Vec::new(),
        rewards: Vec::new(),
        termination: Termination::Truncated,
    };
    let mut s = start;
    if model.is_terminal(s) {
        traj.termination = Termination::Terminated;
        return Ok(traj);
    }
    for _ in 0..max_steps {
        let a = policy.sample(s, rng).ok_or(MdpError::MissingAction { state: s })?;
        let st = step(model, s, a, rng)?;
        traj.actions.push(a);
        traj.rewards.push(st.reward);
        traj.states.push(st.next);
        s = st.next;
        if st.done {
            traj.termination = Termination::Terminated;
            break;
        }
    }
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{
        BELOW_ONE, BELOW_QUARTER, EIGHTH, Fixed, HALF, QUARTER, Raw, THREE_EIGHTHS, ZERO, chain, t,
    };
    use crate::{DeterministicMdp, DeterministicPolicy, FiniteMdp};

    #[test]
    fn same_seed_same_trajectory_other_seed_differs() {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 0, 0.5, -1.0).transition(0, 0, 1, 0.5, -1.0);
        b.transition(1, 0, 0, 0.5, -1.0)
            .transition(1, 0, 2, 0.5, 5.0)
            .terminal(2);
        let m = b.build().unwrap();
        let pi = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), None]);
        let run = |seed| sample_trajectory(&m, &pi, StateId(0), 1000, &mut rng_stream(seed, 0)).unwrap();
        assert_eq!(run(7), run(7));
        assert!(
            (1..20).any(|seed| run(seed) != run(7)),
            "other seeds give other trajectories"
        );
        let t = run(7);
        assert_eq!(t.termination, Termination::Terminated);
        assert_eq!(*t.states.last().unwrap(), StateId(2));
        assert_eq!(t.states.len(), t.actions.len() + 1);
        let cut = sample_trajectory(&m, &pi, StateId(0), 0, &mut rng_stream(1, 0)).unwrap();
        assert_eq!(cut.termination, Termination::Truncated);
    }

    #[test]
    fn step_frequencies_follow_probabilities() {
        let mut b = FiniteMdp::builder(2, 1);
        b.transition(0, 0, 0, 0.3, 0.0)
            .transition(0, 0, 1, 0.7, 0.0)
            .transition(1, 0, 1, 1.0, 0.0);
        let m = b.build().unwrap();
        let mut rng = rng_stream(11, 0);
        let n = 20_000;
        let ones = (0..n)
            .filter(|_| step(&m, StateId(0), ActionId(0), &mut rng).unwrap().next == StateId(1))
            .count();
        assert!((ones as f64 / n as f64 - 0.7).abs() < 0.02);
    }

    #[test]
    fn a_step_takes_the_outcome_whose_interval_holds_the_draw() {
        // state 0, action 0: to 1 with 0.25 (reward 1), to 2 with 0.75 (reward 2, done);
        // action 1: to 3, a terminal state; state 1 stays
        let mut b = FiniteMdp::builder(4, 2);
        b.transition(0, 0, 1, 0.25, 1.0)
            .transition_done(0, 0, 2, 0.75, 2.0, true)
            .transition(0, 1, 3, 1.0, -1.0)
            .transition(1, 0, 1, 1.0, 0.0)
            .transition(2, 0, 2, 1.0, 0.0)
            .terminal(3);
        let m = b.build().unwrap();
        let go = |a: u32, word: u64| step(&m, StateId(0), ActionId(a), &mut Fixed(word)).unwrap();
        assert_eq!(
            go(0, ZERO),
            Step {
                next: StateId(1),
                reward: 1.0,
                done: false
            }
        );
        assert_eq!(go(0, BELOW_QUARTER).next, StateId(1));
        assert_eq!(
            go(0, QUARTER),
            Step {
                next: StateId(2),
                reward: 2.0,
                done: true
            }
        );
        assert_eq!(go(0, BELOW_ONE).next, StateId(2));
        // reaching a terminal state ends the episode too
        assert_eq!(
            go(1, ZERO),
            Step {
                next: StateId(3),
                reward: -1.0,
                done: true
            }
        );
        assert_eq!(
            step(&m, StateId(1), ActionId(1), &mut Fixed(ZERO)),
            Err(MdpError::UnavailableAction {
                state: StateId(1),
                action: ActionId(1)
            })
        );
    }

    #[test]
    fn what_is_left_of_the_draw_after_each_interval_decides_the_next() {
        // three outcomes of 0.25, 0.25 and 0.5, drawn at 1/8, 3/8, 1/2 and just below 1
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 0, 0.25, 0.0)
            .transition(0, 0, 1, 0.25, 0.0)
            .transition(0, 0, 2, 0.5, 0.0)
            .terminal(1)
            .terminal(2);
        let m = b.build().unwrap();
        let dist = [(StateId(0), 0.25), (StateId(1), 0.25), (StateId(2), 0.5)];
        for (word, next) in [(EIGHTH, 0), (THREE_EIGHTHS, 1), (HALF, 2), (BELOW_ONE, 2)] {
            let st = step(&m, StateId(0), ActionId(0), &mut Fixed(word)).unwrap();
            assert_eq!(st.next, StateId(next), "{word}");
            assert_eq!(sample_from(&dist, &mut Fixed(word)), StateId(next), "{word}");
        }
    }

    #[test]
    fn outcomes_of_probability_zero_are_never_taken() {
        // a computed model may list outcomes of probability 0, first and last; a sum just
        // below one ends at the last positive outcome
        let m = Raw {
            n_actions: 1,
            terminal: vec![false; 3],
            rows: vec![
                vec![Some(vec![
                    t(0, 0.0, 9.0, false),
                    t(1, 0.25, 1.0, false),
                    t(2, 0.75 - 1e-12, 2.0, false),
                    t(0, 0.0, 9.0, false),
                ])],
                vec![Some(vec![t(0, 0.0, 9.0, false)])],
                vec![Some(vec![t(2, 1.0, 0.0, false)])],
            ],
            initial: vec![(StateId(2), 1.0)],
        };
        let go = |s: u32, word: u64| step(&m, StateId(s), ActionId(0), &mut Fixed(word)).map(|st| st.next);
        assert_eq!(go(0, ZERO), Ok(StateId(1)));
        assert_eq!(go(0, QUARTER), Ok(StateId(2)));
        assert_eq!(go(0, BELOW_ONE), Ok(StateId(2)));
        // nothing positive to take: as unavailable
        assert_eq!(
            go(1, ZERO),
            Err(MdpError::UnavailableAction {
                state: StateId(1),
                action: ActionId(0)
            })
        );
        let d = DeterministicMdp::new(1, vec![StateId(1), StateId(1)], vec![3.0, 0.0], vec![false, true]).unwrap();
        assert_eq!(
            step(&d, StateId(0), ActionId(0), &mut Fixed(BELOW_ONE)).unwrap().next,
            StateId(1)
        );
        let dist = [(StateId(4), 0.0), (StateId(2), 0.25), (StateId(5), 0.75 - 1e-12)];
        assert_eq!(sample_from(&dist, &mut Fixed(ZERO)), StateId(2));
        assert_eq!(sample_from(&dist, &mut Fixed(BELOW_QUARTER)), StateId(2));
        assert_eq!(sample_from(&dist, &mut Fixed(QUARTER)), StateId(5));
        assert_eq!(sample_from(&dist, &mut Fixed(BELOW_ONE)), StateId(5));
        assert_eq!(sample_from(&[(StateId(7), 1.0)], &mut Fixed(BELOW_ONE)), StateId(7));
    }

    #[test]
    #[should_panic(expected = "empty distribution")]
    fn an_empty_distribution_has_nothing_to_draw() {
        sample_from(&[], &mut Fixed(ZERO));
    }

    #[test]
    fn a_trajectory_records_every_step_and_how_it_ended() {
        let (m, right) = chain(4, -2.0);
        let t = sample_trajectory(&m, &right, StateId(0), 10, &mut Fixed(ZERO)).unwrap();
        assert_eq!(t.states, (0..4).map(StateId).collect::<Vec<_>>());
        assert_eq!(t.actions, vec![ActionId(0); 3]);
        assert_eq!(t.rewards, vec![-2.0; 3]);
        assert_eq!(
            (t.len(), t.is_empty(), t.termination),
            (3, false, Termination::Terminated)
        );
        assert_eq!(t.discounted_return(0.5), -2.0 - 1.0 - 0.5);
        assert_eq!(t.discounted_return(1.0), -6.0);
        // cut after exactly max_steps steps
        let cut = sample_trajectory(&m, &right, StateId(0), 2, &mut Fixed(ZERO)).unwrap();
        assert_eq!((cut.len(), cut.termination), (2, Termination::Truncated));
        assert_eq!(cut.states.last(), Some(&StateId(2)));
        let exact = sample_trajectory(&m, &right, StateId(1), 2, &mut Fixed(ZERO)).unwrap();
        assert_eq!((exact.len(), exact.termination), (2, Termination::Terminated));
        // a start in a terminal state: no step, terminated
        let end = sample_trajectory(&m, &right, StateId(3), 10, &mut Fixed(ZERO)).unwrap();
        assert_eq!((end.is_empty(), &end.states), (true, &vec![StateId(3)]));
        assert_eq!(end.termination, Termination::Terminated);
        assert_eq!(end.discounted_return(0.9), 0.0);
        // a policy without an action where the episode goes on
        let stuck = DeterministicPolicy::new(vec![Some(ActionId(0)), None, None, None]);
        assert_eq!(
            sample_trajectory(&m, &stuck, StateId(0), 10, &mut Fixed(ZERO)),
            Err(MdpError::MissingAction { state: StateId(1) })
        );
        assert_eq!(serde_json::to_string(&Termination::Truncated).unwrap(), "\"truncated\"");
    }

    #[test]
    fn streams_of_one_seed_differ() {
        let draw = |seed, stream| rng_stream(seed, stream).random::<u64>();
        assert_eq!(draw(3, 1), draw(3, 1));
        assert_ne!(draw(3, 1), draw(3, 2));
        assert_ne!(draw(3, 1), draw(4, 1));
    }
}
