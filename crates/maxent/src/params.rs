//! [`MaxEntParams`]: horizon, discount and the conventions of the recursion.

use crate::error::{MaxEntError, Result, check_count};

/// How demonstrations shorter than the horizon are modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lengths {
    /// Absorbing padding (Snoswell et al. 2020): every demonstration is extended to the
    /// horizon by repeating its last state, which must then be absorbing — terminal, its
    /// goal, or a state every available action of which returns to it with probability 1
    /// (as the goal cell of the reference grid). Padding in a terminal state or goal
    /// changes nothing (no action, no reward); padding in a self-absorbing state counts
    /// its features like any other step, exactly as the expected visitation does. All
    /// demonstrations share the horizon `T`.
    #[default]
    Pad,
    /// Per-demonstration horizons: a demonstration of `n ≤ T` transitions is a
    /// horizon-`n` problem (its policy at step `t` is the one with `n − t` steps to go).
    /// One backward pass of the longest horizon serves every length; demonstrations of
    /// the same goal and length share a forward pass. Nothing is required of the last
    /// state.
    PerDemonstration,
}

/// What happens at step `t = T`, after the last decision.
///
/// A demonstration of horizon `T` visits `s_0, …, s_T` and takes `T` actions. The
/// causal log-likelihood and its gradient count features where actions are taken
/// ([`FinalState::Excluded`]); the other two conventions also count `φ(s_T)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FinalState {
    /// Features of `s_0, …, s_{T−1}` only, `V_T = 0`. The gradient is exactly that of
    /// the log-likelihood.
    #[default]
    Excluded,
    /// `s_T` earns its state reward: `V_T(s) = r(s)`, features of `s_0, …, s_T`. The
    /// gradient is exactly that of the log-likelihood. State features only.
    Rewarded,
    /// Features of `s_0, …, s_T` in both counts, `V_T = 0`: the convention of
    /// `imitation.algorithms.mce_irl` and of the reference benchmark
    /// (`../shared/peers/bench_maxent.py`, visitation summed over `t = 0..T`). Its
    /// gradient differs from that of the log-likelihood by `φ(s_T) − E[φ(s_T)]`. State
    /// features only.
    CountedUnrewarded,
}

impl FinalState {
    /// Whether `φ(s_T)` is counted.
    pub(crate) fn counts_final(self) -> bool {
        !matches!(self, FinalState::Excluded)
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            FinalState::Excluded => "Excluded",
            FinalState::Rewarded => "Rewarded",
            FinalState::CountedUnrewarded => "CountedUnrewarded",
        }
    }
}

/// Which implementation of the passes runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// The fast kernel when it applies (deterministic dynamics, discount 1), the log-space
    /// kernel otherwise. The fast kernel runs in plain doubles with a power-of-two scale per
    /// step while the values of a step span less than about 1 000 nats, and in
    /// extended-range numbers otherwise; both give the same numbers to rounding.
    #[default]
    Auto,
    /// Always the log-space kernel (any dynamics, any discount); for checking the fast
    /// one.
    LogSpace,
    /// The fast kernel's extended-range form alone, without its plain-double path; for
    /// checking that path.
    Extended,
}

/// Parameters of the MaxEnt recursion. Checked by [`MaxEntParams::check`] before any
/// work.
///
/// # Example
/// ```
/// use hirl_maxent::{FinalState, Lengths, MaxEntParams};
///
/// let p = MaxEntParams::new(200).discount(0.99).lengths(Lengths::PerDemonstration);
/// assert!(p.check().is_ok());
/// assert_eq!(MaxEntParams::reference(200).final_state, FinalState::CountedUnrewarded);
/// assert!(MaxEntParams::new(0).check().is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MaxEntParams {
    /// Horizon `T`: decisions per demonstration (at least 1). Under
    /// [`Lengths::PerDemonstration`] the longest allowed demonstration.
    pub horizon: usize,
    /// Discount `γ ∈ (0, 1]`, applied alike to the values (`Q = r + γ E[V']`), to the
    /// empirical feature counts and to the expected visitation (`Σ_t γ^t D_t`).
    pub discount: f64,
    /// Demonstrations shorter than the horizon.
    pub lengths: Lengths,
    /// The last step.
    pub final_state: FinalState,
    /// The implementation.
    pub kernel: Kernel,
    /// Reuse the policy once the backward pass is stationary: when, along every edge
    /// `s → s'` of the dynamics, the value increments `V_k − V_{k−1}` of `s` and `s'`
    /// agree within `stationarity_tolerance · (1 + |V_k(s)|)`, every policy with more
    /// steps to go equals the current one and only the increments are carried on. `0`
    /// asks for exact equality; a negative value turns the test off.
    pub stationarity_tolerance: f64,
    /// Weight `λ ≥ 0` of a Gaussian prior on the weights: the objective the optimisers
    /// maximise is `ℓ(θ) − (λ/2)‖θ‖²` (maximum a posteriori) and its gradient
    /// `f̃ − E[f] − λθ`. `0` (the default) is plain maximum likelihood. A prior keeps the
    /// weights finite where the likelihood has no maximum, as with one indicator feature
    /// per state, whose weights at states the demonstrations avoid fall without bound.
    pub l2: f64,
}

impl MaxEntParams {
    /// Horizon `horizon`, no discount, absorbing padding, features of decision steps only,
    /// stationarity tolerance 1e-15, no prior (`l2` 0).
    pub fn new(horizon: usize) -> Self {
        Self {
            horizon,
            discount: 1.0,
            lengths: Lengths::Pad,
            final_state: FinalState::Excluded,
            kernel: Kernel::Auto,
            stationarity_tolerance: 1e-15,
            l2: 0.0,
        }
    }

    /// The conventions of the reference benchmark and of `imitation`'s `mce_irl`:
    /// discount 1, absorbing padding, visitation summed over `t = 0..T` with `V_T = 0`
    /// ([`FinalState::CountedUnrewarded`]).
    pub fn reference(horizon: usize) -> Self {
        Self {
            final_state: FinalState::CountedUnrewarded,
            ..Self::new(horizon)
        }
    }

    /// Sets the discount.
    pub fn discount(mut self, gamma: f64) -> Self {
        self.discount = gamma;
        self
    }

    /// Sets the handling of unequal lengths.
    pub fn lengths(mut self, lengths: Lengths) -> Self {
        self.lengths = lengths;
        self
    }

    /// Sets the final-state convention.
    pub fn final_state(mut self, final_state: FinalState) -> Self {
        self.final_state = final_state;
        self
    }

    /// Sets the kernel.
    pub fn kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel;
        self
    }

    /// Sets the weight of the Gaussian prior, [`MaxEntParams::l2`].
    pub fn l2(mut self, lambda: f64) -> Self {
        self.l2 = lambda;
        self
    }

    /// Sets the stationarity tolerance (negative: off).
    pub fn stationarity_tolerance(mut self, tolerance: f64) -> Self {
        self.stationarity_tolerance = tolerance;
        self
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`MaxEntError::InvalidParameter`] naming the parameter.
    pub fn check(&self) -> Result<()> {
        check_count("horizon", self.horizon, 1, "must be at least 1")?;
        if !(self.discount > 0.0 && self.discount <= 1.0) {
            return Err(MaxEntError::InvalidParameter {
                name: "discount",
                value: self.discount,
                expected: "must be in (0, 1]",
            });
        }
        if self.stationarity_tolerance.is_nan() {
            return Err(MaxEntError::InvalidParameter {
                name: "stationarity_tolerance",
                value: self.stationarity_tolerance,
                expected: "must be a number (negative turns the test off)",
            });
        }
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(MaxEntError::InvalidParameter {
                name: "l2",
                value: self.l2,
                expected: "must be finite and >= 0",
            });
        }
        if self.horizon > u32::MAX as usize {
            return Err(MaxEntError::InvalidParameter {
                name: "horizon",
                value: self.horizon as f64,
                expected: "must fit in 32 bits",
            });
        }
        Ok(())
    }
}
