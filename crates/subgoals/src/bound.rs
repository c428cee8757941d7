//! How many sampled paths make the Monte Carlo count metric close to the exhaustive one:
//! equation 7 and theorem 1 of the subgoal paper, derived again (their printed text is
//! lost to the scan).
//!
//! # The estimator (definition 3)
//! Draw `N` paths `h_1 … h_N` of at most `H` moves, each from a start state drawn
//! uniformly among the `m` non-terminal states, and let `c_i(s)` be the number of times
//! `h_i` arrives at `s` (positions `t ≥ 1`). The sampled count metric is
//!
//! `Ĉ(s) = (m / N) Σ_i c_i(s)`,
//!
//! the average over the paths "rescaled by the number of possible paths" — one per start
//! state. Since `E[c_i(s)] = (1/m) Σ_{s'} E_{s'}[arrivals at s] = C_H(s) / m`, with `C_H`
//! the count metric of equation 5 summed to `n = H`, `Ĉ(s)` is an unbiased estimate of
//! `C_H(s)`.
//!
//! # The sample size (equation 7)
//! A path arrives at `s` at most `b` times (`b ≤ ⌈H / 2⌉`, because a path never stays in
//! place; `b = 1` for policies that never revisit a state), so the `c_i(s)` are
//! independent and lie in `[0, b]`. Hoeffding's inequality gives, for one state,
//! `P(|Ĉ(s) − C_H(s)| ≥ ε) ≤ 2 exp(−2 N ε² / (m b)²)`, and a union bound over the `k`
//! states the statement must hold for at once,
//!
//! `N ≥ (m b)² ln(2k / δ) / (2 ε²)   ⇒   P(max_s |Ĉ(s) − C_H(s)| < ε) ≥ 1 − δ`.   (7)
//!
//! # The ratios (theorem 1)
//! When every count is within `ε`, both slopes `Δ(s_t)` and `Δ(s_{t+1})` are within `2ε`,
//! and so is `D = max(1, Δ(s_{t+1}))` (the maximum is 1-Lipschitz). Hence, for a
//! position whose exhaustive ratio clears the threshold `ρ` by a margin,
//!
//! - `Δ(s_t) > ρ D + 2ε(1 + ρ)` ⇒ the sampled ratio is above `ρ`, and
//! - `Δ(s_t) < ρ D − 2ε(1 + ρ)` ⇒ the sampled ratio is below `ρ`,
//!
//! with probability at least `1 − δ` for every such position at once: with `N` chosen by
//! equation 7 the exhaustive and the sampling method classify those positions alike.
//! Positions closer to the threshold than `2ε(1 + ρ)` may go either way, and the
//! per-state aggregate over sampled positions adds the sampling of the positions
//! themselves, which the law of large numbers (not this bound) controls.
//!
//! The bound is distribution-free and loose: it ignores that most `c_i(s)` are 0 or 1.
//! The tests check that it holds empirically, and the three-rooms experiment reports how
//! far below it the samples actually needed lie.

use crate::error::{Result, SubgoalError, check_range};

/// The quantities of equation 7 that do not depend on `ε`, `δ` or `N`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CountBound {
    /// `m`: number of start states (the rescaling of the estimator).
    pub n_starts: usize,
    /// `b`: most arrivals one path can make at one state.
    pub max_visits: f64,
    /// `k`: number of states the statement covers at once (the union bound).
    pub states: usize,
}

impl CountBound {
    /// The bound for paths of at most `horizon` moves from `n_starts` start states,
    /// over `states` states: `b = ⌈horizon / 2⌉`.
    pub fn new(n_starts: usize, horizon: usize, states: usize) -> Self {
        Self {
            n_starts,
            max_visits: horizon.div_ceil(2) as f64,
            states,
        }
    }

    fn check(&self, epsilon: f64, delta: f64) -> Result<()> {
        check_range(
            "epsilon",
            epsilon,
            epsilon.is_finite() && epsilon > 0.0,
            "must be finite and > 0",
        )?;
        check_range("delta", delta, delta > 0.0 && delta < 1.0, "must be in (0, 1)")?;
        check_range(
            "max_visits",
            self.max_visits,
            self.max_visits.is_finite() && self.max_visits > 0.0,
            "must be finite and > 0",
        )?;
        check_range("states", self.states as f64, self.states >= 1, "must be at least 1")?;
        check_range(
            "n_starts",
            self.n_starts as f64,
            self.n_starts >= 1,
            "must be at least 1",
        )
    }

    /// The smallest `N` of equation 7: `⌈(m b)² ln(2k / δ) / (2 ε²)⌉`.
    ///
    /// # Errors
    /// `ε ≤ 0`, `δ ∉ (0, 1)`, or an empty bound; [`SubgoalError::BoundOutOfRange`] when the
    /// number of paths is 2⁶⁴ or more.
    ///
    /// # Example
    /// ```
    /// use hirl_subgoals::CountBound;
    /// // 50 start states, paths that visit a state at most once, 50 states covered
    /// let b = CountBound { n_starts: 50, max_visits: 1.0, states: 50 };
    /// let n = b.samples(5.0, 0.05)?;
    /// assert_eq!(n, ((50.0f64 * 50.0) * (2.0 * 50.0 / 0.05f64).ln() / (2.0 * 25.0)).ceil() as u64);
    /// assert!((b.epsilon(n, 0.05)? - 5.0).abs() < 0.01);
    /// # Ok::<(), hirl_subgoals::SubgoalError>(())
    /// ```
    pub fn samples(&self, epsilon: f64, delta: f64) -> Result<u64> {
        self.check(epsilon, delta)?;
        let scale = self.n_starts as f64 * self.max_visits;
        let n = scale * scale * (2.0 * self.states as f64 / delta).ln() / (2.0 * epsilon * epsilon);
        // 2^64 as a double; every double below it converts exactly to u64 after ceil
        if n.is_nan() || n.ceil() >= 18_446_744_073_709_551_616.0 {
            return Err(SubgoalError::BoundOutOfRange {
                what: "samples",
                value: n,
                limit: "more paths than 64 bits count",
            });
        }
        Ok(n.ceil().max(1.0) as u64)
    }

    /// The `ε` that `samples` paths guarantee with probability `1 − δ`:
    /// `m b sqrt(ln(2k / δ) / (2 N))`.
    ///
    /// # Errors
    /// `samples = 0`, `δ ∉ (0, 1)`, or an empty bound; [`SubgoalError::BoundOutOfRange`]
    /// when `m b` is too large for `ε` to be a finite double.
    pub fn epsilon(&self, samples: u64, delta: f64) -> Result<f64> {
        self.check(1.0, delta)?;
        check_range("samples", samples as f64, samples >= 1, "must be at least 1")?;
        let scale = self.n_starts as f64 * self.max_visits;
        let e = scale * ((2.0 * self.states as f64 / delta).ln() / (2.0 * samples as f64)).sqrt();
        if !e.is_finite() {
            return Err(SubgoalError::BoundOutOfRange {
                what: "epsilon",
                value: e,
                limit: "not a finite number",
            });
        }
        Ok(e)
    }
}

/// Whether theorem 1 decides the position `(Δ(s_t), Δ(s_{t+1}))` at counts accurate to
/// `ε`: `Some(true)` when its sampled ratio must exceed `ρ`, `Some(false)` when it must
/// not, `None` inside the margin `2ε(1 + ρ)` where the bound says nothing, and `None` for
/// inputs the theorem does not speak of (a negative or non-finite `ε`, `ρ` not a finite
/// number above 1, a slope that is not finite).
///
/// ```
/// use hirl_subgoals::theorem_1;
/// assert_eq!(theorem_1(20.0, 0.5, 3.0, 1.0), Some(true)); // 20 > 3·1 + 2·1·4
/// assert_eq!(theorem_1(10.0, 0.5, 3.0, 1.0), None);
/// assert_eq!(theorem_1(1.0, 4.0, 3.0, 0.5), Some(false)); // 1 < 3·4 − 2·0.5·4
/// assert_eq!(theorem_1(20.0, 0.5, 3.0, -1.0), None); // no such ε
/// ```
pub fn theorem_1(delta_t: f64, delta_next: f64, rho: f64, epsilon: f64) -> Option<bool> {
    let meaningful = epsilon >= 0.0 && epsilon.is_finite() && rho > 1.0 && rho.is_finite();
    if !meaningful || !delta_t.is_finite() || !delta_next.is_finite() {
        return None;
    }
    let d = delta_next.max(1.0);
    let margin = 2.0 * epsilon * (1.0 + rho);
    if delta_t > rho * d + margin {
        Some(true)
    } else if delta_t < rho * d - margin {
        Some(false)
    } else {
        None
    }
}
