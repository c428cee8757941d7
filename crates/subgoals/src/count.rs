//! The exhaustive count metric `C(s)` of equations 3–5 of the subgoal paper.

use crate::chain::PolicyChain;
use crate::error::{Result, check_range};
use rayon::prelude::*;

/// Above this many states the sparse products run in parallel (gathered by target, so
/// the result is bit-identical whatever the number of threads).
const PARALLEL_STATES: usize = 32_768;

/// When the sum of equation 5 stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CountParams {
    /// The largest `n` of equation 5 (`None`: the number of states, as in the paper).
    pub max_steps: Option<usize>,
    /// Stop at the first `n` where the next term adds at most this much to every count,
    /// `max_s C^{n+1}(s) ≤ tolerance`: the paper's "`C^n = C^{n+1}`" read as the sums
    /// up to `n` and `n + 1` being equal (see the crate docs), with a tolerance for
    /// floating point; `None` always sums `max_steps` terms.
    pub tolerance: Option<f64>,
}

impl Default for CountParams {
    fn default() -> Self {
        Self {
            max_steps: None,
            tolerance: Some(1e-9),
        }
    }
}

impl CountParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`SubgoalError::InvalidParameter`](crate::SubgoalError::InvalidParameter) for
    /// `max_steps = 0` or a negative or NaN tolerance.
    pub fn check(&self) -> Result<()> {
        if let Some(h) = self.max_steps {
            check_range("max_steps", h as f64, h >= 1, "must be at least 1")?;
        }
        if let Some(t) = self.tolerance {
            check_range("tolerance", t, t >= 0.0, "must be >= 0")?;
        }
        Ok(())
    }
}

/// The count metric of a policy.
#[derive(Debug, Clone, PartialEq)]
pub struct CountMetric {
    /// `C(s) = Σ_{i=1..n} C^i(s)`, one entry per state.
    pub counts: Vec<f64>,
    /// The `n` of equation 5: terms summed.
    pub steps: usize,
    /// Whether the sum stopped because its next term vanished (within the tolerance)
    /// rather than at `max_steps`.
    pub stationary: bool,
    /// `Σ_{k=0}^{n−2} A^k(s)`: the expected number of times, summed over all start
    /// states, that a path is in `s` with two more steps to go — the weight of `s` as the
    /// predecessor of a gradient-ratio position.
    pub(crate) occupancy: Vec<f64>,
}

/// The exhaustive count metric (equations 3–5 of the subgoal paper).
///
/// With `K` the policy chain (self-loops out, see [`PolicyChain`]), `A^0(s) = 1` for
/// every non-terminal state and `A^n(t) = Σ_s A^{n−1}(s) K(t|s)` over the edges that do
/// not end the path,
///
/// - `C^n(t) = Σ_{s ≠ t} K(t|s) A^{n−1}(s)`: `C^1(t) = Σ_{s ≠ t} P(t | s, π(s))` (eq. 3)
///   and `C^{n+1}(t) = Σ_{s ≠ t} P(t | s, π(s)) C^n(s)` (eq. 4), the likelihood,
///   accumulated over all start states, of arriving at `t` at step `n`;
/// - `C(t) = Σ_{i=1..n} C^i(t)` (eq. 5), with `n` the first index where the sum stops
///   changing, `Σ_{i≤n} C^i = Σ_{i≤n+1} C^i` (within [`CountParams::tolerance`]), or
///   `n = |S|` ([`CountParams::max_steps`]). Where the policy's paths can go on for ever
///   (a cycle), the terms never vanish and the sum runs to `|S|` terms, as the sampled
///   paths run to `|S|` moves.
///
/// `C(t)` is then the expected number of arrivals at `t`, summed over every start state:
/// the number of paths through `t`, weighted by their likelihood. The only departure from
/// the equations as printed is `A` instead of `C` inside the product when some
/// transitions end the episode (a `done` outcome of a Gymnasium model): a path that ends
/// on arriving at `t` counts at `t` but goes no further. On models whose episodes end only
/// in terminal states, `A^n = C^n` off the terminal states and the two agree.
///
/// # Arguments
/// - `chain`: the policy chain ([`PolicyChain::new`]);
/// - `params`: when to stop.
///
/// # Returns
/// The counts, the number of terms and whether the sum became stationary.
///
/// # Errors
/// Invalid parameters.
///
/// # Complexity
/// O(n · edges of the chain) time, O(states + edges) memory: sparse products, parallel
/// above 32 768 states.
///
/// # Example
/// ```
/// use hirl_mdp::{ActionId, DeterministicPolicy, FiniteMdp};
/// use hirl_subgoals::{CountParams, PolicyChain, SelfLoops, count_metric};
///
/// // a funnel: 0 → 2, 1 → 2, 2 → 3 (terminal)
/// let mut b = FiniteMdp::builder(4, 1);
/// b.transition(0, 0, 2, 1.0, 0.0).transition(1, 0, 2, 1.0, 0.0).transition(2, 0, 3, 1.0, 0.0).terminal(3);
/// let m = b.build()?;
/// let pi = DeterministicPolicy::for_model(&m, vec![Some(ActionId(0)); 3].into_iter().chain([None]).collect())?;
/// let chain = PolicyChain::new(&m, &pi, SelfLoops::Skip)?;
/// let c = count_metric(&chain, &CountParams::default())?;
/// // paths: 0→2→3, 1→2→3, 2→3: two pass through 2, three reach 3
/// assert_eq!(c.counts, vec![0.0, 0.0, 2.0, 3.0]);
/// assert!(c.stationary);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn count_metric(chain: &PolicyChain, params: &CountParams) -> Result<CountMetric> {
    params.check()?;
    let n = chain.n_states();
    let horizon = params.max_steps.unwrap_or(n).max(1);
    let mut alive = vec![0.0; n];
    for s in chain.starts() {
        alive[s.index()] = 1.0;
    }
    let mut counts = vec![0.0; n];
    let mut occupancy = vec![0.0; n];
    let mut arrivals = vec![0.0; n];
    let mut next_alive = vec![0.0; n];
    let mut prev_alive: Option<Vec<f64>> = None;
    let mut steps = 0;
    let mut stationary = false;
    for step in 1..=horizon {
        product(chain, &alive, &mut arrivals, &mut next_alive);
        if let Some(tol) = params.tolerance {
            // the sum up to `step` would equal the sum up to `step − 1`
            if arrivals.iter().all(|&a| a <= tol) {
                stationary = true;
                break;
            }
        }
        for (c, r) in counts.iter_mut().zip(&arrivals) {
            *c += r;
        }
        // A^{step−2} is the predecessor occupancy of a position at step − 1 ≥ 1 whose
        // successor arrives at step
        if let Some(pa) = &prev_alive {
            for (o, a) in occupancy.iter_mut().zip(pa) {
                *o += a;
            }
        }
        steps = step;
        let spare_alive = prev_alive.take().unwrap_or_else(|| vec![0.0; n]);
        prev_alive = Some(std::mem::replace(
            &mut alive,
            std::mem::replace(&mut next_alive, spare_alive),
        ));
    }
    Ok(CountMetric {
        counts,
        steps,
        stationary,
        occupancy,
    })
}

/// `arrivals(t) = Σ_s alive(s) K(t|s)` and `next(t)` the same over the edges that let
/// the path go on.
fn product(chain: &PolicyChain, alive: &[f64], arrivals: &mut [f64], next: &mut [f64]) {
    let gather = |t: usize| {
        let (mut all, mut cont) = (0.0, 0.0);
        for &(s, p, goes_on) in chain.incoming(t) {
            let x = alive[s as usize] * p;
            all += x;
            if goes_on {
                cont += x;
            }
        }
        (all, cont)
    };
    if arrivals.len() >= PARALLEL_STATES {
        arrivals
            .par_iter_mut()
            .zip(next.par_iter_mut())
            .enumerate()
            .for_each(|(t, (a, c))| (*a, *c) = gather(t));
    } else {
        for (t, (a, c)) in arrivals.iter_mut().zip(next.iter_mut()).enumerate() {
            (*a, *c) = gather(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SelfLoops;
    use hirl_mdp::{ActionId, DeterministicPolicy, FiniteMdp, StateId};

    #[test]
    fn a_cycle_runs_to_the_horizon_and_an_absorbed_chain_stops() {
        // 0 ↔ 1 for ever: every term is (1, 1), the sum never stops changing, so it runs
        // to n = |S| = 2 terms, as a sampled path runs to |S| moves
        let mut b = FiniteMdp::builder(2, 1);
        b.transition(0, 0, 1, 1.0, 0.0).transition(1, 0, 0, 1.0, 0.0);
        let m = b.build().unwrap();
        let pi = DeterministicPolicy::new(vec![Some(ActionId(0)); 2]);
        let chain = PolicyChain::new(&m, &pi, SelfLoops::Skip).unwrap();
        let c = count_metric(&chain, &CountParams::default()).unwrap();
        assert_eq!((c.counts.clone(), c.steps, c.stationary), (vec![2.0, 2.0], 2, false));
        assert_eq!(c.occupancy, vec![1.0, 1.0]);
        // a longer horizon: one arrival per state and step
        let c = count_metric(
            &chain,
            &CountParams {
                max_steps: Some(5),
                tolerance: Some(1e-9),
            },
        )
        .unwrap();
        assert_eq!((c.counts, c.steps, c.stationary), (vec![5.0, 5.0], 5, false));
        // 0 → 1 → 2 → 3 (terminal) of 6 states: the terms vanish after three steps and
        // the sum stops there, well before |S|
        let mut b = FiniteMdp::builder(6, 1);
        b.transition(0, 0, 1, 1.0, 0.0)
            .transition(1, 0, 2, 1.0, 0.0)
            .transition(2, 0, 3, 1.0, 0.0)
            .transition(4, 0, 3, 1.0, 0.0)
            .transition(5, 0, 3, 1.0, 0.0)
            .terminal(3);
        let m = b.build().unwrap();
        let pi = DeterministicPolicy::new(vec![
            Some(ActionId(0)),
            Some(ActionId(0)),
            Some(ActionId(0)),
            None,
            Some(ActionId(0)),
            Some(ActionId(0)),
        ]);
        let chain = PolicyChain::new(&m, &pi, SelfLoops::Skip).unwrap();
        let c = count_metric(&chain, &CountParams::default()).unwrap();
        assert_eq!(
            (c.counts, c.steps, c.stationary),
            (vec![0.0, 1.0, 2.0, 5.0, 0.0, 0.0], 3, true)
        );
    }

    #[test]
    fn done_arrivals_count_but_do_not_continue() {
        // 0 → 1 ends the episode (done) although 1 is not terminal; 1 → 2
        let mut b = FiniteMdp::builder(3, 1);
        b.transition_done(0, 0, 1, 1.0, 0.0, true)
            .transition(1, 0, 2, 1.0, 0.0)
            .terminal(2);
        let m = b.build().unwrap();
        let pi = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), None]);
        let chain = PolicyChain::new(&m, &pi, SelfLoops::Skip).unwrap();
        let c = count_metric(&chain, &CountParams::default()).unwrap();
        // paths: 0→1 (ends), 1→2
        assert_eq!(c.counts, vec![0.0, 1.0, 1.0]);
        assert!(chain.edges(StateId(0))[0].ends);
        assert_eq!(
            count_metric(
                &chain,
                &CountParams {
                    max_steps: Some(0),
                    tolerance: None
                }
            )
            .unwrap_err()
            .to_string(),
            "parameter max_steps = 0 is invalid: must be at least 1"
        );
    }
}
