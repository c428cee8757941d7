//! # hirl-subgoals: subgoal discovery from a learned policy
//!
//! Section III of the subgoal paper: a subgoal is a state that, under a learned policy,
//! lies on many more paths than its predecessors — a funnel for trajectories (a
//! doorway, a stairway's entry). This crate computes, for any [`hirl_mdp::Mdp`] and any
//! [`hirl_mdp::Policy`]:
//!
//! - the count metric `C(s)` of equations 3–5 ([`count_metric`]) over the policy chain
//!   ([`PolicyChain`], sparse, self-loops out), exhaustively;
//! - its Monte Carlo estimate over `N` sampled paths (definition 3,
//!   [`SubgoalDiscovery::sampled_counts`]) and the sample size of equation 7 with the
//!   margin of theorem 1 ([`CountBound`], [`theorem_1`]; the derivation is in [`bound`]);
//! - the gradient ratio `Δ(s_t) / max(1, Δ(s_{t+1}))` along paths ([`gradient_ratio`],
//!   equation 6), aggregated per state ([`Aggregate`]), and the subgoals above a
//!   threshold `ρ > 1` as a [`hirl_mdp::StateSet`] with each state's ratio
//!   ([`Subgoals`], from [`SubgoalDiscovery::exhaustive`] or
//!   [`SubgoalDiscovery::monte_carlo`]);
//! - a baseline: betweenness centrality of the transition graph (Brandes) and its local
//!   maxima ([`betweenness`](fn@betweenness), [`local_maxima`]; Şimşek & Barto 2008).
//!
//! ```
//! use hirl_mdp::{FiniteMdp, DeterministicPolicy, ActionId, StateId, rng_stream};
//! use hirl_subgoals::{SubgoalParams, discover_exhaustive, discover_monte_carlo};
//!
//! // six states funnel into 6, which leads through 7 to the goal 8
//! let mut b = FiniteMdp::builder(9, 1);
//! for s in 0..6 { b.transition(s, 0, 6, 1.0, -1.0); }
//! b.transition(6, 0, 7, 1.0, -1.0).transition(7, 0, 8, 1.0, 10.0).terminal(8);
//! let m = b.build()?;
//! let pi = DeterministicPolicy::for_model(&m, (0..9).map(|s| (s < 8).then_some(ActionId(0))).collect())?;
//! let found = discover_exhaustive(&m, &pi, SubgoalParams::new(2.0))?;
//! assert_eq!(found.subgoals.iter().collect::<Vec<_>>(), vec![StateId(6)]);
//! assert!((found.ratio(StateId(6)).unwrap() - 6.0).abs() < 1e-12); // (6 − 0) / max(1, 7 − 6)
//! let sampled = discover_monte_carlo(&m, &pi, 200, SubgoalParams::new(2.0), &mut rng_stream(1, 0))?;
//! assert_eq!(sampled.subgoals, found.subgoals);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Reading the printed equations
//!
//! Section III of the paper survives only as a damaged scan. What this crate takes it to
//! say, and where it had to choose:
//!
//! - **Counts** (eq. 3–5): `C^1(s) = Σ_{s'≠s} P(s|s', π(s'))`,
//!   `C^{n+1}(s) = Σ_{s'≠s} P(s|s', π(s')) C^n(s')`, `C(s) = Σ_{i=1..n} C^i(s)` with `n` the
//!   first index where "`C^n = C^{n+1}`" or `n = |S|`. Every state is a start state
//!   (`C^1` sums over all `s'`). The stopping rule is read as the sums up to `n` and
//!   `n + 1` being equal, that is `C^{n+1} = 0`, tested within a tolerance (default 1e-9):
//!   read as equal terms, it would stop a policy that cycles between two states after
//!   one term (its terms are equal from the start) though its paths go on, and run an
//!   asymmetric cycle to `|S|`; read as equal sums, both run to `|S|`, as the sampled
//!   paths do, and on policies whose paths end the two readings stop within a few terms
//!   of each other.
//! - **Self-loops** ("the condition `s' ≠ s` prevents the counting of self loops"): by
//!   default a stay is skipped, not a step of the path ([`SelfLoops::Skip`]); the literal
//!   product, where a stay ends the path, is [`SelfLoops::Drop`].
//! - **Ratio** (eq. 6 and after): computed at positions with a predecessor and a
//!   successor; where `Δ(s_t) ≤ 0` the position gives 0. The paper does not say how the
//!   ratios of one state on many paths combine; [`Aggregate::Mean`] (default) averages
//!   them, [`Aggregate::Max`] takes the largest.
//! - **Paths**: the paper evaluates the ratio "by choosing random trajectories according
//!   to π". The exhaustive method here needs no sampling: it weights every position by
//!   its likelihood over all start states ([`ratios_exhaustive`]), the limit of the Monte
//!   Carlo method, whose paths start in uniformly drawn non-terminal states.
//! - **Definition 3 and equation 7** are garbled: the estimator and the Hoeffding bound
//!   are derived in [`bound`] and tested empirically in `tests/bound.rs`.
//!
//! The one design choice a reader may question: discovery takes the learned policy as a
//! [`hirl_mdp::Policy`] and the dynamics from the model, rather than counting the
//! trajectories an agent happened to experience. The count metric is a property of the
//! policy (every state is a start), so the exhaustive and the sampled estimates of the
//! same quantity can be compared, which is what theorem 1 is about.

#![warn(missing_docs)]

mod betweenness;
pub mod bound;
mod chain;
mod count;
mod discover;
mod error;
mod ratio;

pub use betweenness::{TransitionGraph, betweenness, local_maxima};
pub use bound::{CountBound, theorem_1};
pub use chain::{ChainEdge, PolicyChain, SelfLoops};
pub use count::{CountMetric, CountParams, count_metric};
pub use discover::{SubgoalDiscovery, SubgoalParams, Subgoals, discover_exhaustive, discover_monte_carlo};
pub use error::{Result, SubgoalError};
pub use ratio::{Aggregate, gradient_ratio, ratios_along_paths, ratios_exhaustive};
