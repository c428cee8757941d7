//! # hirl-maxent: Maximum-Entropy inverse reinforcement learning
//!
//! Learns the weights `θ` of a linear reward `r(s) = θᵀφ(s)` or `r(s, a) = θᵀφ(s, a)` from
//! demonstrations, over any [`hirl_mdp::Mdp`] — stored ([`hirl_mdp::FiniteMdp`],
//! [`hirl_mdp::DeterministicMdp`]) or computed (grids that never materialise a table). H1,
//! H2 and H3 of the thesis all learn with it: H3 the 25 feature weights of its cost map
//! (thesis ch. 4, "MaxEnt IRL over feature maps"), H1 and H2 their macro and branch rewards.
//!
//! ## The recursion
//!
//! Maximum causal entropy (Ziebart 2010), finite horizon `T`, log space, with `k` steps to
//! go:
//!
//! ```text
//! Q_k(s,a) = r(s,a) + γ Σ_{s'} P(s'|s,a) V_{k−1}(s'),   V_k(s) = log Σ_a exp Q_k(s,a),
//! π_k(a|s) = exp(Q_k(s,a) − V_k(s)),                    V_0 = 0,
//! D_0 = the demonstrations' start distribution,  D_{t+1}(s') = Σ_{s,a} D_t(s) π_{T−t}(a|s) P(s'|s,a),
//! ∇ℓ(θ) = f̃ − Σ_t γ^t Σ_s D_t(s) φ(s)      (f̃: the demonstrations' mean feature counts).
//! ```
//!
//! This is the "softened MDP" of the thesis (eq. 2.16–2.17: `Q = R + V(T(s,a))`,
//! `V = softmax_a Q`, `π = e^{Q − V}`) with the time index made explicit, and its gradient
//! the difference of empirical and expected feature counts that the thesis describes (section
//! 2.4). The gradient is that of the mean causal log-likelihood of the demonstrations
//! ([`MaxEntProblem::evaluate`]), which is concave in `θ`. **On deterministic dynamics this
//! is Ziebart et al. (2008)'s Maximum Entropy IRL**: the soft-optimal path distribution
//! `P(ζ) ∝ exp(θᵀf_ζ)` and the causal one coincide.
//!
//! What public implementations often get wrong, and what this crate does instead:
//!
//! - a soft maximum (`log Σ exp`), never a hard one, and no `exp` of an unshifted value: the
//!   log-space kernel subtracts the maximum, the fast kernel carries `exp(V)` scaled by a
//!   power of two per step, or in an extended-exponent form, and can neither overflow nor
//!   underflow (values of one problem span thousands of nats; where rewards times steps
//!   could exceed [`FAST_SPAN_LIMIT`] = 10⁸ nats, the log-space kernel is used instead);
//! - terminal states (absorbing, value 0, no reward) and `done` transitions (the episode
//!   ends; its mass leaves the visitation);
//! - demonstrations of unequal length handled exactly, by absorbing padding (Snoswell et
//!   al. 2020; the last state must be absorbing) or by per-demonstration horizons
//!   ([`Lengths`]);
//! - one discount `γ` applied alike to values, empirical counts and expected visitation;
//! - the final step's convention stated ([`FinalState`]); the reference convention of
//!   `imitation`'s `mce_irl` is [`MaxEntParams::reference`].
//!
//! Goal-conditioned demonstrations (Kitani et al. 2012) carry their own goal, which is
//! terminal for them; demonstrations of the same goal share one backward pass.
//!
//! Optimisers: [`GradientAscent`] (fixed steps), [`ExponentiatedGradient`] (Kitani's step
//! rule; weights keep their sign, so `θ ≥ 0` over features `≤ 0` keeps rewards `≤ 0`),
//! [`Lbfgs`]. Every [`Fit`] says whether it `converged`.
//!
//! ## The design choice a reader may question
//!
//! Three implementations compute the same numbers. On deterministic dynamics with `γ = 1`
//! the fast kernel works with `E = exp(V)` instead of `V`: a backward step is then a
//! weighted sum over successors, with no `exp` or `log`. While the values of one step span
//! less than about 1 000 nats (the reference grids span 500) they are plain doubles with a
//! power-of-two scale per step, and the forward pass moves the probability mass itself,
//! `D_{t+1}(s') = Σ D_t(s) π(a|s)` with `π` read off the stored values. When they spread
//! further (huge weights), the pass runs again on extended-range numbers `m · 2^(256 e)`
//! with an integer band `e`, where no value can overflow or underflow, and its forward pass
//! runs on the adjoint `α_t = D_t / E_{T−t}`. Rescaling always multiplies by exact powers of
//! two, so both forms are as accurate as double arithmetic on `E`. The log-space kernel
//! handles every other model and discount and checks the fast one ([`Kernel`]). States
//! that no demonstration can reach by a step are skipped (their visitation is exactly 0),
//! and the backward pass stops once the policy is stationary
//! ([`MaxEntParams::stationarity_tolerance`]).
//!
//! ## Example
//!
//! Learn a step cost from two paths through a corridor `0 – 1 – 2` (2 absorbing):
//!
//! ```
//! use hirl_maxent::{Demonstration, Features, Lbfgs, MaxEntParams, MaxEntProblem};
//! use hirl_mdp::{DeterministicMdp, StateId};
//!
//! let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec(); // actions: left, right
//! let mdp = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3])?;
//! let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0])?; // -1 per step off the goal
//! let demos = vec![
//!     Demonstration::new(vec![StateId(0), StateId(1), StateId(2)])?,
//!     Demonstration::new(vec![StateId(0), StateId(1), StateId(0), StateId(1), StateId(2)])?,
//! ];
//! let problem = MaxEntProblem::new(&mdp, &phi, &demos, &MaxEntParams::new(6))?;
//! let fit = Lbfgs::default().fit(&problem, &[0.0])?;
//! assert!(fit.converged);
//! // the learned policy takes 3 steps off the goal on average, as the demonstrations do
//! assert!((fit.evaluation.expected_features[0] + 3.0).abs() < 1e-6);
//! // the weight that solves E[f] = -3 over the 2^6 action sequences from state 0, each of
//! // probability ∝ exp(θ f) (Ziebart 2008), found by bisection outside this crate
//! assert!((fit.theta[0] - 0.50317).abs() < 1e-4);
//! # Ok::<(), hirl_maxent::MaxEntError>(())
//! ```
//!
//! ## References
//!
//! - B. D. Ziebart, A. Maas, J. A. Bagnell, A. K. Dey, *Maximum Entropy Inverse
//!   Reinforcement Learning*, AAAI 2008.
//! - B. D. Ziebart, *Modeling Purposeful Adaptive Behavior with the Principle of Maximum
//!   Causal Entropy*, PhD thesis, Carnegie Mellon University, 2010.
//! - K. M. Kitani, B. D. Ziebart, J. A. Bagnell, M. Hebert, *Activity Forecasting*, ECCV
//!   2012.
//! - A. J. Snoswell, S. P. N. Singh, N. Ye, *Revisiting Maximum Entropy Inverse
//!   Reinforcement Learning: New Perspectives and Algorithms*, IEEE SSCI 2020.

#![warn(missing_docs)]

mod demo;
mod dynamics;
mod error;
mod ext;
mod features;
pub mod grid;
mod kernel;
mod optim;
mod params;
mod policy;
mod problem;
pub mod spec;

pub use demo::Demonstration;
pub use error::{MaxEntError, Result};
pub use features::{FeatureKind, Features, Reward};
pub use optim::{ExponentiatedGradient, Fit, FitStep, GradientAscent, Lbfgs, Optimizer, Stopping};
pub use params::{FinalState, Kernel, Lengths, MaxEntParams};
pub use policy::SoftPolicy;
pub use problem::{Distributions, Evaluation, FAST_SPAN_LIMIT, MaxEntProblem};
pub use spec::{TableProblem, parse_table_problem};
