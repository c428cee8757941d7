//! The backward and forward passes.
//!
//! Three implementations of the same recursion:
//!
//! - [`log`]: log space, any dynamics, any discount. `V_k` with `k` steps to go is stored
//!   for every `k`, the policy is recomputed from it in the forward pass.
//! - [`plain`]: deterministic dynamics and discount 1, `E_k = exp(V_k)` in plain doubles
//!   with a power-of-two scale per step; a backward step of a state is a weighted sum over
//!   its successors (no `exp`, no `log`), and the forward pass moves the probability mass
//!   with the policy read off the stored values. It gives up (and [`extended`] runs instead)
//!   when a step's values spread beyond what doubles hold.
//! - [`extended`]: the same on [`Ext`](crate::ext::Ext) numbers, whatever the spread, with
//!   the forward pass on the adjoint `α_t = D_t / E_{T−t}`, which obeys
//!   `α_{t+1}(s') = Σ_{(s,a)→s'} e^{r(s,a)} α_t(s)`; `D_t = α_t E_{T−t}`.
//!
//! All keep the time-to-go indexing: the policy at step `t` of a horizon-`h`
//! demonstration is the one with `h − t` steps to go, so one backward pass of the
//! longest horizon serves demonstrations of every length.

pub(crate) mod extended;
pub(crate) mod log;
pub(crate) mod plain;
pub(crate) mod stencil;

use extended::chunk_len;
use rayon::prelude::*;

/// States at and above which a pass runs its states in parallel (results do not depend on
/// it).
pub(crate) const PARALLEL_MIN_STATES: usize = 4096;
/// States per parallel task.
pub(crate) const CHUNK: usize = 1024;

/// Whether a pass over `n` nodes runs in parallel: with enough nodes and more than one
/// thread (with one, handing the work to the pool only costs context switches).
pub(crate) fn parallel(n: usize) -> bool {
    n >= PARALLEL_MIN_STATES && rayon::current_num_threads() > 1
}

/// Runs one forward step's `sweep(base, messages, visitation, row)` over all `n` nodes:
/// in parallel chunks when `parallel` and nothing is recorded, else in one call that also
/// fills the recorded `row` (empty when not recording).
pub(crate) fn sweep_nodes<T: Send>(
    parallel: bool,
    n: usize,
    messages: &mut [T],
    visitation: &mut [f64],
    row: Option<&mut [f64]>,
    sweep: impl Fn(usize, &mut [T], &mut [f64], &mut [f64]) + Sync,
) {
    match row {
        None if parallel => {
            let chunk = chunk_len(n);
            messages[..n]
                .par_chunks_mut(chunk)
                .zip(visitation.par_chunks_mut(chunk))
                .enumerate()
                .for_each(|(i, (m, v))| sweep(i * chunk, m, v, &mut []));
        }
        row => sweep(0, &mut messages[..n], visitation, row.unwrap_or(&mut [])),
    }
}

/// Where a demonstration group starts and how long it runs.
#[derive(Debug, Clone)]
pub(crate) struct Start {
    /// Horizon of the group's demonstrations.
    pub(crate) horizon: usize,
    /// `(state, weight)`: weight = number of demonstrations starting there / all
    /// demonstrations.
    pub(crate) starts: Vec<(usize, f64)>,
    /// Fast kernel: steps from the starts to each node (the node's visitation is zero
    /// before), to skip unreached nodes.
    pub(crate) dist: Option<Vec<u32>>,
}

/// What a forward pass adds up.
#[derive(Debug, Clone)]
pub(crate) struct Accumulator {
    /// `Σ_t γ^t D_t(s)` over the counted steps and live states.
    pub(crate) visitation: Vec<f64>,
    /// `Σ_t γ^t D_t(s) π_t(a|s)` per action slot of the dynamics (state-action features).
    pub(crate) slots: Option<Vec<f64>>,
}

impl Accumulator {
    pub(crate) fn new(n_states: usize, n_slots: Option<usize>) -> Self {
        Self {
            visitation: vec![0.0; n_states],
            slots: n_slots.map(|n| vec![0.0; n]),
        }
    }
}

/// `ln Σ exp(x)` of a slice of finite-or-`-∞` values (`-∞` when empty or all `-∞`).
#[inline]
pub(crate) fn log_sum_exp(xs: &[f64]) -> f64 {
    let m = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m.is_infinite() {
        return m;
    }
    m + xs.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// Whether the value increments `a` (at `s`) and `b` (at a successor) agree within
/// `tol · (1 + |value|)`.
#[inline]
pub(crate) fn increments_agree(a: f64, b: f64, value: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + value.abs())
}

/// What the fast kernels' unit tests compare with.
#[cfg(test)]
pub(crate) mod reference {
    use super::log_sum_exp;
    use crate::dynamics::{Dynamics, Graph};
    use crate::features::FeatureKind;
    use crate::grid::Grid8;

    /// The graph of `grid` for state rewards, its fixed nodes (terminal cells and the sink)
    /// and each node's best reward (`r`, the sink's 0 after it).
    pub(crate) fn lattice(grid: &Grid8, r: &[f64]) -> (Graph, Vec<bool>, Vec<f64>) {
        let d = Dynamics::compile(grid);
        let g = Graph::build(&d, FeatureKind::State);
        let mut fixed = d.terminal.clone();
        fixed.push(true);
        let mut best = r.to_vec();
        best.push(0.0);
        (g, fixed, best)
    }

    /// `V_k` for `k = 0..=k_max` by the log-space recursion
    /// `V_k(s) = r(s) + ln Σ_e w_e exp V_{k−1}(s'_e)`, fixed nodes and the goal at 0.
    pub(crate) fn log_space(g: &Graph, fixed: &[bool], goal: Option<usize>, r: &[f64], k_max: usize) -> Vec<Vec<f64>> {
        let mut v = vec![vec![0.0; g.n_nodes]];
        for k in 1..=k_max {
            let prev = &v[k - 1];
            let cur = (0..g.n_nodes)
                .map(|s| {
                    if fixed[s] || Some(s) == goal {
                        return 0.0;
                    }
                    let terms: Vec<f64> = g
                        .edges(s)
                        .filter(|&e| g.edge_mult[e] > 0.0)
                        .map(|e| g.edge_mult[e].ln() + prev[g.edge_next[e] as usize])
                        .collect();
                    r[s] + log_sum_exp(&terms)
                })
                .collect();
            v.push(cur);
        }
        v
    }

    /// Asserts `value(k, s)` within `10⁻¹² (1 + |V|)` of `want[k][s]` for the first
    /// `nodes` nodes of every row.
    pub(crate) fn check_values(value: impl Fn(usize, usize) -> f64, want: &[Vec<f64>], nodes: usize, tag: &str) {
        for (k, row) in want.iter().enumerate() {
            for (s, &v) in row.iter().enumerate().take(nodes) {
                let got = value(k, s);
                assert!(
                    (got - v).abs() <= 1e-12 * (1.0 + v.abs()),
                    "{tag}k {k}, node {s}: {got} against {v}"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_of_empty_infinite_and_far_apart_values() {
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY, 3.5]), 3.5);
        assert!((log_sum_exp(&[0.0, 0.0]) - std::f64::consts::LN_2).abs() < 1e-15);
        // no overflow at 1000 nats: the largest is taken out first
        assert!((log_sum_exp(&[1000.0, 1000.0 + 2f64.ln()]) - (1000.0 + 3f64.ln())).abs() < 1e-12);
    }

    #[test]
    fn increments_agree_within_a_tolerance_relative_to_one_plus_the_value() {
        let tol = 1e-9;
        // a difference of 1.5e-9: within 1e-9 · (1 + 1), not within 1e-9 · (1 + 0)
        assert!(increments_agree(1.0, 1.0 + 1.5e-9, 1.0, tol));
        assert!(
            increments_agree(1.0, 1.0 + 1.5e-9, -1.0, tol),
            "the size of the value counts"
        );
        assert!(!increments_agree(1.0, 1.0 + 1.5e-9, 0.0, tol));
        assert!(increments_agree(2.0, 2.0 - 0.5e-9, 0.0, tol));
        assert!(
            increments_agree(5.0, 5.0, 0.0, 0.0),
            "equal increments agree at tolerance 0"
        );
    }
}
