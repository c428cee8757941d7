//! # hirl-mdp: the core of hirl
//!
//! Finite Markov decision processes and semi-Markov decision processes, the vocabulary
//! every other crate of the workspace speaks:
//!
//! - typed ids ([`StateId`], [`ActionId`], [`OptionId`], [`BlockId`]), [`StateSet`] and
//!   [`Partition`];
//! - the [`Mdp`] trait that every solver works against, with two stored models,
//!   [`FiniteMdp`] (sparse rows) and [`DeterministicMdp`] (one outcome per action), and
//!   room for computed ones (grids of 10⁴–10⁶ cells) that never materialise a table;
//! - planning: [`ValueIteration`], [`PolicyEvaluation`], [`evaluate_policy_exact`],
//!   [`SoftValueIteration`] and [`soft_value_iteration_finite`], Q-values, greedy and
//!   Boltzmann policies;
//! - learning: [`QLearner`] (tabular Q-learning, ε-greedy) and [`SmdpQLearner`] (SMDP
//!   Q-learning over options, exploring among all choices or, [`SmdpExploration`], among
//!   the primitive actions only);
//! - options ([`MarkovOption`]) and their exact multi-time models [`OptionModel`]
//!   (equations 1–2 of the subgoal paper), and the [`Smdp`] of primitives and options;
//! - seeded simulation ([`sample_trajectory`], [`Termination`]) through
//!   `rand_chacha::ChaCha8Rng`;
//! - import of tabular models from Gymnasium's JSON layout and from RON ([`spec`]).
//!
//! The one design choice a reader may question: the trait [`Mdp`] has a `backup` method
//! with a default implementation. It is the inner loop of every solver, and stored
//! models override it with precomputed expected rewards, which keeps the generic solvers
//! as fast as hand-specialised ones.
//!
//! This crate knows nothing about grids, scenes, petgraph or files: it parses text it is
//! given and leaves paths to its callers.
//!
//! ```
//! use hirl_mdp::{parse_json, ValueIteration, Mdp};
//!
//! // a two-state chain: action 0 in state 0 ends the episode with reward 1
//! let text = r#"{"n_states": 2, "n_actions": 1,
//!   "transitions": [[0, 0, 1.0, 1, 1.0, true], [1, 0, 1.0, 1, 0.0, false]],
//!   "initial_state_distribution": [1.0, 0.0]}"#;
//! let mdp = parse_json(text)?;
//! let sol = ValueIteration::new(0.9).solve(&mdp)?;
//! assert!(sol.converged);
//! assert!((sol.values[0] - 1.0).abs() < 1e-12);
//! # Ok::<(), hirl_mdp::MdpError>(())
//! ```

#![warn(missing_docs)]

mod deterministic;
mod error;
mod finite;
mod ids;
pub mod learn;
mod model;
pub mod options;
mod policy;
pub mod random;
mod sample;
pub mod solve;
mod space;
pub mod spec;
#[cfg(test)]
mod test_models;

pub use deterministic::DeterministicMdp;
pub use error::{Format, MdpError, PROBABILITY_TOLERANCE, Result};
pub use finite::{FiniteMdp, FiniteMdpBuilder};
pub use ids::{ActionId, BlockId, OptionId, StateId};
pub use learn::{Episode, LearningRate, QLearner, QLearning, QLearningRun, SmdpExploration, SmdpQLearner, q_learning};
pub use model::{Mdp, Transition, check_model};
pub use options::{Choice, MarkovOption, ModelMethod, OptionModel, Outcome, Smdp, SmdpSolution};
pub use policy::{
    AnyPolicy, DeterministicPolicy, Policy, QTable, StochasticPolicy, boltzmann_policy, greedy_policy, q_values,
};
pub use sample::{Step, Termination, Trajectory, rng_stream, sample_from, sample_trajectory, step};
pub use solve::{
    Evaluation, PolicyEvaluation, SoftFiniteSolution, SoftSolution, SoftValueIteration, ValueIteration, ValueSolution,
    evaluate_policy_exact, log_sum_exp, soft_value_iteration_finite,
};
pub use space::{Partition, StateSet};
pub use spec::{parse_json, parse_ron};
