//! The extended-range form of the fast kernel: deterministic dynamics, discount 1,
//! values as `E = exp(V)` in [`Ext`] form, whatever their spread (the plain-double form,
//! [`crate::kernel::plain`], gives up when a step's values spread too far for doubles).
//!
//! Backward, for a node `s` with successors `s'_e` along edges `e` of weight `w_e`
//! (`e^{r(s,a) − r̄(s)}` for state-action rewards, the number of merged actions for state
//! rewards) and `μ(s) = e^{r̄(s)}`:
//!
//! ```text
//! E_k(s) = μ(s) Σ_e w_e E_{k−1}(s'_e),      V_k = ln E_k,
//! π_k(a|s) = w_a μ(s) E_{k−1}(s'_a) / E_k(s) = exp(Q_k(s,a) − V_k(s)).
//! ```
//!
//! Forward, on the adjoint `α_t(s) = D_t(s) / E_{h−t}(s)`:
//!
//! ```text
//! α_{t+1}(s') = Σ_{e = (s → s')} w_e μ(s) α_t(s),     D_t(s) = α_t(s) E_{h−t}(s).
//! ```
//!
//! Each sum aligns its terms to the band of the node's previous value; a term in another
//! band is scaled by an exact power of two, and a sum that lands outside its expected
//! range is recomputed exactly in log space (the *slow path*, rare: a node whose value
//! moves by more than 256 binary orders in one step). Terminal states, the sink and the
//! goal of a goal-conditioned group keep `E = 1` (`V = 0`).

use super::{Accumulator, CHUNK, Start};
use crate::dynamics::{Graph, NO_ACTION};
use crate::ext::{Ext, ZERO_BAND, band_factor};
use rayon::prelude::*;

/// A fast sum is accepted when it lies in `[2^-256, 2^760)`: then every term it dropped
/// (more than 768 binary orders below its reference) is below `2^-500` of it, and the
/// product with a mantissa below `2^256` stays finite.
const Z_MIN: f64 = f64::from_bits(((1023 - 256) as u64) << 52);
const Z_MAX: f64 = f64::from_bits(((1023 + 760) as u64) << 52);
/// Weights below this are taken from their logarithm in the slow paths.
const MIN_WEIGHT: f64 = f64::from_bits(((1023 - 1000) as u64) << 52);

/// One edge as the kernels read it: where it leads (or comes from) and its weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Link {
    pub(crate) w: f64,
    pub(crate) node: u32,
}

/// Rewards of one weight vector laid out for the kernel.
#[derive(Debug, Clone)]
pub(crate) struct ExtRewards {
    /// `e^{r̄(s)}` per node (1 for terminal states and the sink).
    pub(crate) mu: Vec<Ext>,
    /// Out-edges in edge order: successor and weight.
    pub(crate) out: Vec<Link>,
    /// In-edges in predecessor order: source and weight.
    pub(crate) inc: Vec<Link>,
    /// `ln w` of `out` and `inc`, for weights too small for a double (slow paths).
    pub(crate) ln_out: Vec<f64>,
    pub(crate) ln_inc: Vec<f64>,
}

impl ExtRewards {
    /// From the best reward `r̄(s)` of each state and the weight `w_e` of each edge, with
    /// its logarithm `ln_w` (`-∞` for padding).
    pub(crate) fn new(graph: &Graph, fixed: &[bool], best: &[f64], w: &[f64], ln_w: Vec<f64>) -> Self {
        let n = graph.n_nodes;
        let mu = (0..n)
            .map(|s| Ext::from_ln(if fixed[s] { 0.0 } else { best[s] }))
            .collect();
        let (out, inc) = links(graph, w);
        let ln_inc = (0..graph.pred_src.len())
            .map(|j| match graph.pred_edge[j] {
                crate::dynamics::NO_EDGE => f64::NEG_INFINITY,
                e => ln_w[e as usize],
            })
            .collect();
        Self {
            mu,
            out,
            inc,
            ln_out: ln_w,
            ln_inc,
        }
    }
}

/// The out-links (edge order) and in-links (predecessor order) of `graph` with edge
/// weights `w`.
pub(crate) fn links(graph: &Graph, w: &[f64]) -> (Vec<Link>, Vec<Link>) {
    let out = graph
        .edge_next
        .iter()
        .zip(w)
        .map(|(&node, &w)| Link { w, node })
        .collect();
    let inc = (0..graph.pred_src.len())
        .map(|j| Link {
            w: graph.pred_weight(w, j),
            node: graph.pred_src[j],
        })
        .collect();
    (out, inc)
}

/// `Σ w x` over `links` (even in number) of the values `xs`, aligned to band `e0`: the
/// sum's mantissa relative to `2^(256 e0)`. A term in another band is scaled by an exact
/// power of two; one more than 768 binary orders below `e0` is dropped; one 3 or more
/// bands above makes the sum NaN (the caller then takes its slow path).
///
/// `xs` has a power-of-two length (see [`stride`]): masking the index with `len − 1`
/// changes no valid node and lets the compiler drop the bounds check of every gather.
#[inline(always)]
fn banded_sum(links: &[Link], xs: &[Ext], e0: i32) -> f64 {
    let mask = xs.len().wrapping_sub(1);
    debug_assert!(xs.len().is_power_of_two());
    let (mut a0, mut a1, mut b) = (0.0, 0.0, 0.0);
    for pair in links.chunks_exact(2) {
        let (l0, l1) = (pair[0], pair[1]);
        let (q0, q1) = (xs[l0.node as usize & mask], xs[l1.node as usize & mask]);
        let (t0, t1) = (l0.w * q0.m, l1.w * q1.m);
        if q0.e == e0 {
            a0 += t0;
        } else {
            b += t0 * band_factor(q0.e - e0);
        }
        if q1.e == e0 {
            a1 += t1;
        } else {
            b += t1 * band_factor(q1.e - e0);
        }
    }
    (a0 + a1) + b
}

/// The row length of node arrays that the sums gather from: the number of nodes rounded
/// up to a power of two (the rows beyond the nodes are never read).
pub(crate) fn stride(n_nodes: usize) -> usize {
    n_nodes.next_power_of_two()
}

/// The distance between consecutive rows of a history: the stride and 64 entries more, so
/// that the rows of two consecutive steps, read together, do not fall on the same cache
/// sets (a power-of-two distance would make every pair of entries collide).
pub(crate) fn pitch(n_nodes: usize) -> usize {
    stride(n_nodes) + 64
}

/// The values `E_k` for `k = 0..=k_max`, node-major per `k` (rows of [`stride`] entries, [`pitch`] apart).
#[derive(Debug, Clone, Default)]
pub(crate) struct ExtBackward {
    pub(crate) n_nodes: usize,
    pub(crate) values: Vec<Ext>,
    /// The first `k` from which the policy is stationary.
    pub(crate) stationary_at: Option<usize>,
    /// Node steps that took the slow path.
    pub(crate) slow: usize,
}

impl ExtBackward {
    /// `E_k`, one entry per node and padding up to the stride.
    #[inline]
    pub(crate) fn at(&self, k: usize) -> &[Ext] {
        let (w, p) = (stride(self.n_nodes), pitch(self.n_nodes));
        &self.values[k * p..k * p + w]
    }

    /// `V_k(s)`.
    pub(crate) fn value(&self, k: usize, s: usize) -> f64 {
        self.at(k)[s].ln()
    }
}

/// Breadth-first distances (in steps) from `starts` along the edges of `g`, not leaving
/// `goal`; `u32::MAX` where unreachable. A node at distance `d` has zero visitation before
/// step `d`.
pub(crate) fn distances(g: &Graph, starts: &[usize], goal: Option<usize>) -> Vec<u32> {
    let mut dist = vec![u32::MAX; g.n_nodes];
    let mut queue = std::collections::VecDeque::new();
    for &s in starts {
        if dist[s] == u32::MAX {
            dist[s] = 0;
            queue.push_back(s);
        }
    }
    while let Some(s) = queue.pop_front() {
        if Some(s) == goal {
            continue;
        }
        for e in g.edges(s) {
            let t = g.edge_next[e] as usize;
            if dist[t] == u32::MAX {
                dist[t] = dist[s] + 1;
                queue.push_back(t);
            }
        }
    }
    dist
}

/// The largest number of steps to go at which each node's value is needed by a start
/// group of horizon `h` and distances `dist`: `h − dist` (negative: never).
pub(crate) fn slack(groups: &[(usize, &[u32])], n: usize) -> Vec<i64> {
    let mut out = vec![-1i64; n];
    for &(h, dist) in groups {
        for (o, &d) in out.iter_mut().zip(dist) {
            if d != u32::MAX {
                *o = (*o).max(h as i64 - i64::from(d));
            }
        }
    }
    out
}

/// One node of a backward step, from its out-links and `E_{k−1}`; `None` when the fast
/// sum is out of range (the caller takes the slow path).
#[inline(always)]
fn back_node(links: &[Link], mu: Ext, prev: &[Ext], e0: i32) -> Option<Ext> {
    let z = banded_sum(links, prev, e0);
    (Z_MIN..Z_MAX).contains(&z).then(|| Ext::normalize(z * mu.m, e0 + mu.e))
}

/// One node of a backward step, aligned to the largest band among its terms (a term more
/// than 768 binary orders below it is dropped); in log space relative to that band when
/// even the largest terms are tiny (state-action weights below `2^-400`).
#[cold]
fn back_node_slow(links: &[Link], ln_w: &[f64], mu: Ext, prev: &[Ext]) -> Ext {
    aligned_sum(links.iter().zip(ln_w).map(|(l, &lw)| (l.w, lw, prev[l.node as usize]))).mul(mu)
}

/// `Σ w_j x_j` of non-negative weights, given as `(w, ln w)`, and [`Ext`] values, exact to
/// rounding: every term is formed in extended range (a weight too small for a double
/// comes from its logarithm) and the terms are added aligned to the larger.
fn aligned_sum(terms: impl Iterator<Item = (f64, f64, Ext)>) -> Ext {
    terms.fold(Ext::ZERO, |acc, (w, ln_w, x)| {
        let weight = if w >= MIN_WEIGHT {
            Ext::from_f64(w)
        } else {
            Ext::from_ln(ln_w)
        };
        acc.add(weight.mul(x))
    })
}

/// `|ln x|` to within `ln 2` (from the binary exponents), for the scale of a tolerance.
#[inline]
fn abs_ln_approx(x: Ext) -> f64 {
    let biased = ((x.m.to_bits() >> 52) & 0x7ff) as i32;
    (f64::from(biased - 1023 + 256 * x.e) * std::f64::consts::LN_2).abs()
}

/// Whether the increments `cur / prev` agree along every edge out of the `checked` nodes
/// (see [`crate::MaxEntParams::stationarity_tolerance`]); `hint` is where the last check
/// failed, to start there. The checked nodes are those needed at the next step; their
/// successors are needed now, so the continuation of their values is exact.
fn is_stationary(
    g: &Graph,
    prev: &[Ext],
    cur: &[Ext],
    goal: Option<usize>,
    tol: f64,
    checked: &dyn Fn(usize) -> bool,
    hint: &mut usize,
) -> bool {
    let n = g.n_nodes;
    for i in 0..n {
        let s = (*hint + i) % n;
        if Some(s) == goal || !checked(s) {
            continue;
        }
        let (cs, ps) = (cur[s], prev[s]);
        let bound = tol * (1.0 + abs_ln_approx(cs) + std::f64::consts::LN_2);
        for e in g.edges(s) {
            let t = g.edge_next[e] as usize;
            let (ct, pt) = if Some(t) == goal {
                (Ext::ONE, Ext::ONE)
            } else {
                (cur[t], prev[t])
            };
            // (cs / ps) / (ct / pt), as one mantissa ratio and one band difference
            let q = (cs.m * pt.m) / (ps.m * ct.m) * band_factor(cs.e + pt.e - ps.e - ct.e);
            // NaN (a band difference out of range) counts as disagreement
            let agrees = (q - 1.0).abs() <= bound;
            if !agrees {
                *hint = s;
                return false;
            }
        }
    }
    true
}

/// The backward pass of one group: `E_k` for `k = 0..=k_max`.
///
/// `fixed` marks terminal states and the sink; `goal` is fixed too. With
/// `rewarded_final`, `E_0 = μ` on the other nodes (the final state earns its reward).
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    g: &Graph,
    rw: &ExtRewards,
    fixed: &[bool],
    goal: Option<usize>,
    k_max: usize,
    rewarded_final: bool,
    tol: f64,
    needed: Option<&[i64]>,
    mut buffer: Vec<Ext>,
) -> ExtBackward {
    let n = g.n_nodes;
    // with `needed`, node s is computed at step k only if k ≤ needed[s]: no demonstration
    // can reach it with k steps to go, and no node that one can reach reads it
    let is_needed = |s: usize, k: usize| needed.is_none_or(|x| x[s] >= k as i64);
    // rows 1..=k_max are all written below; only row 0 needs its values
    let (w, p) = (stride(n), pitch(n));
    buffer.resize((k_max + 1) * p, Ext::ONE);
    buffer.truncate((k_max + 1) * p);
    for s in 0..n {
        buffer[s] = if rewarded_final && !fixed[s] && Some(s) != goal {
            rw.mu[s]
        } else {
            Ext::ONE
        };
    }
    let parallel = super::parallel(n);
    let mut out = ExtBackward {
        n_nodes: n,
        values: buffer,
        stationary_at: None,
        slow: 0,
    };
    let mut hint = 0;
    let mut ratio: Vec<Ext> = Vec::new();
    for k in 1..=k_max {
        let (done, rest) = out.values.split_at_mut(k * p);
        let prev = &done[(k - 1) * p..(k - 1) * p + w];
        let cur = &mut rest[..n];
        if !ratio.is_empty() {
            // stationary: every later policy equals the current one; carry the increments
            for (s, ((c, p), r)) in cur.iter_mut().zip(prev).zip(&ratio).enumerate() {
                if is_needed(s, k) {
                    *c = p.mul(*r);
                }
            }
            continue;
        }
        let body = |base: usize, part: &mut [Ext]| -> usize {
            let mut slow = 0;
            let range = base..base + part.len();
            let starts = g.edge_start[range.start..=range.end].windows(2);
            let nodes = prev[range.clone()].iter().zip(&rw.mu[range.clone()]).zip(starts);
            for (i, (c, ((own, mu), ends))) in part.iter_mut().zip(nodes).enumerate() {
                let s = base + i;
                if Some(s) == goal {
                    *c = *own;
                    continue;
                }
                if !is_needed(s, k) {
                    continue;
                }
                let range = ends[0] as usize..ends[1] as usize;
                let links = &rw.out[range.clone()];
                *c = match back_node(links, *mu, prev, own.e) {
                    Some(v) => v,
                    None => {
                        slow += 1;
                        back_node_slow(links, &rw.ln_out[range], *mu, prev)
                    }
                };
            }
            slow
        };
        out.slow += if parallel {
            let chunk = chunk_len(n);
            cur.par_chunks_mut(chunk)
                .enumerate()
                .map(|(c, part)| body(c * chunk, part))
                .sum::<usize>()
        } else {
            body(0, cur)
        };
        if tol >= 0.0 && k < k_max && is_stationary(g, prev, cur, goal, tol, &|s| is_needed(s, k + 1), &mut hint) {
            out.stationary_at = Some(k);
            ratio = cur.iter().zip(prev).map(|(c, p)| c.div(*p)).collect();
        }
    }
    out
}

/// One node of a forward step: `α = Σ_{e into s} w_e g(source_e)` from its in-links, as an
/// unnormalised `(mantissa, band)` (mantissa below `2^760`), the sum aligned to band `e0`.
#[inline(always)]
fn fwd_node(links: &[Link], ln_w: &[f64], gs: &[Ext], e0: i32) -> (f64, i32) {
    let z = banded_sum(links, gs, e0);
    if (Z_MIN..Z_MAX).contains(&z) || (z == 0.0 && e0 == ZERO_BAND) {
        (z, e0)
    } else {
        let a = fwd_node_slow(links, ln_w, gs);
        (a.m, a.e)
    }
}

#[cold]
fn fwd_node_slow(links: &[Link], ln_w: &[f64], gs: &[Ext]) -> Ext {
    aligned_sum(links.iter().zip(ln_w).map(|(l, &lw)| (l.w, lw, gs[l.node as usize])))
}

/// `D = α E` as a double, from `α = m · 2^(256 e)` (`m` below `2^760`) and `E`; below
/// `2^-768` it counts as zero. (The product is brought to normal form first: unnormalised,
/// flushing by bands would drop densities up to `2^-8`.)
#[inline(always)]
fn density(m: f64, e: i32, value: Ext) -> f64 {
    let p = Ext::normalize(m * value.m, e + value.e);
    p.m * band_factor(p.e)
}

/// What one forward pass needs besides the rewards.
pub(crate) struct ForwardSpec<'a> {
    pub(crate) graph: &'a Graph,
    /// Nodes whose features count (not terminal, not the sink).
    pub(crate) live: &'a [bool],
    pub(crate) goal: Option<usize>,
    pub(crate) counts_final: bool,
    /// Accumulate per action slot (state-action features).
    pub(crate) per_slot: bool,
}

/// Number of parallel tasks per pass: a few per thread, so that an idle thread can take
/// over, but few enough that the per-task overhead stays small next to the work.
pub(crate) fn chunk_len(n: usize) -> usize {
    let tasks = 4 * rayon::current_num_threads().max(1);
    n.div_ceil(tasks).max(CHUNK)
}

/// The forward pass of one start group over `back`, adding its visitation to `acc`, and,
/// with `record`, every `D_t` (one entry per node, the sink last = ended mass).
///
/// One sweep per step: node `s` gathers `α_{t+1}(s)` from `g_t = μ α_t` of its
/// predecessors, then adds `D_{t+1}(s)` to its visitation and writes `g_{t+1}(s)`.
pub(crate) fn forward(
    spec: &ForwardSpec<'_>,
    rw: &ExtRewards,
    back: &ExtBackward,
    start: &Start,
    dist: Option<&[u32]>,
    acc: &mut Accumulator,
    mut record: Option<&mut Vec<Vec<f64>>>,
) {
    let g = spec.graph;
    let n = g.n_nodes;
    let h = start.horizon;
    let goal = spec.goal;
    let parallel = super::parallel(n);
    // g = μ α (normalised) per node; α itself is only needed at the goal, which keeps its
    // mass (α accumulates there) and passes none on (g = 0)
    let mut gs = vec![Ext::ZERO; stride(n)];
    let mut next_gs = vec![Ext::ZERO; stride(n)];
    let mut vis = vec![0.0; n];
    let mut alpha_goal = Ext::ZERO;
    let counts = |t: usize| t < h || spec.counts_final;
    // whose visitation counts: live nodes other than the goal
    let counted_node: Vec<bool> = (0..n).map(|s| spec.live[s] && Some(s) != goal).collect();
    // the first step at which each node can hold mass
    let reach_at: Vec<u32> = match dist {
        Some(d) => d.to_vec(),
        None => vec![0; n],
    };
    let e_h = back.at(h);
    let mut alpha0 = vec![Ext::ZERO; n];
    for &(s, weight) in &start.starts {
        alpha0[s] = alpha0[s].add(Ext::from_f64(weight).div(e_h[s]));
    }
    for s in 0..n {
        if counts(0) && counted_node[s] {
            vis[s] += density(alpha0[s].m, alpha0[s].e, e_h[s]);
        }
        gs[s] = rw.mu[s].mul(alpha0[s]);
    }
    if let Some(gl) = goal {
        alpha_goal = alpha0[gl];
        gs[gl] = Ext::ZERO;
    }
    if let Some(rec) = record.as_deref_mut() {
        rec.push(alpha0.iter().zip(e_h).map(|(a, e)| density(a.m, a.e, *e)).collect());
    }
    drop(alpha0);
    let mut row: Vec<f64> = Vec::new();
    for t in 0..h {
        let k = h - t;
        let e_next = back.at(k - 1);
        if let (true, Some(slots)) = (spec.per_slot, acc.slots.as_mut()) {
            for s in 0..n {
                if gs[s].is_zero() || !spec.live[s] {
                    continue;
                }
                for e in g.edges(s) {
                    let slot = g.edge_slot[e];
                    if slot != NO_ACTION {
                        // D π = g w E' ≤ 1: w goes in before the bands are resolved (g E'
                        // alone may be huge when w is tiny)
                        let w = rw.out[e].w;
                        let weight = if w >= MIN_WEIGHT {
                            Ext::from_f64(w)
                        } else {
                            Ext::from_ln(rw.ln_out[e])
                        };
                        let p = weight.mul(gs[s]).mul(e_next[g.edge_next[e] as usize]);
                        slots[slot as usize] += p.m * band_factor(p.e);
                    }
                }
            }
        }
        let counted = counts(t + 1);
        let reach = (t + 1) as u32;
        let recording = record.is_some();
        if recording {
            row.clear();
            row.resize(n, 0.0);
        }
        let gs_ref = &gs;
        let sweep = |base: usize, gout: &mut [Ext], vout: &mut [f64], rout: &mut [f64]| {
            let range = base..base + gout.len();
            let starts = g.pred_start[range.start..=range.end].windows(2);
            let nodes = gs_ref[range.clone()]
                .iter()
                .zip(&e_next[range.clone()])
                .zip(&rw.mu[range.clone()])
                .zip(&counted_node[range.clone()])
                .zip(&reach_at[range.clone()])
                .zip(starts);
            for (i, (((((own, e), mu), &c), &first), ends)) in nodes.enumerate() {
                if first > reach {
                    // not reachable by step t + 1: g stays zero in both buffers
                    continue;
                }
                let range = ends[0] as usize..ends[1] as usize;
                let (m, band) = fwd_node(&rw.inc[range.clone()], &rw.ln_inc[range], gs_ref, own.e);
                let d = density(m, band, *e);
                if counted && c {
                    vout[i] += d;
                }
                if let Some(r) = rout.get_mut(i) {
                    *r = d;
                }
                gout[i] = Ext::normalize(mu.m * m, mu.e + band);
            }
        };
        super::sweep_nodes(
            parallel,
            n,
            &mut next_gs,
            &mut vis,
            recording.then_some(row.as_mut_slice()),
            sweep,
        );
        if let Some(gl) = goal {
            // the goal keeps its mass and passes none on
            let (m, band) = fwd_node(&rw.inc[g.preds(gl)], &rw.ln_inc[g.preds(gl)], &gs, alpha_goal.e);
            alpha_goal = Ext::normalize(m, band).add(alpha_goal);
            next_gs[gl] = Ext::ZERO;
            if recording {
                row[gl] = density(alpha_goal.m, alpha_goal.e, e_next[gl]);
            }
        }
        std::mem::swap(&mut gs, &mut next_gs);
        if let Some(rec) = record.as_deref_mut() {
            rec.push(row.clone());
        }
    }
    for (a, v) in acc.visitation.iter_mut().zip(&vis) {
        *a += v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid8;
    use crate::kernel::reference;
    use hirl_mdp::StateId;

    /// The graph of `grid`, its fixed nodes and the kernel's rewards for state rewards `r`
    /// (edge weights: the number of actions merged into the edge).
    fn setup(grid: &Grid8, r: &[f64]) -> (Graph, Vec<bool>, ExtRewards) {
        let (g, fixed, best) = reference::lattice(grid, r);
        let ln_w = g.edge_mult.iter().map(|m| m.ln()).collect();
        let rw = ExtRewards::new(&g, &fixed, &best, &g.edge_mult, ln_w);
        (g, fixed, rw)
    }

    fn log_space(g: &Graph, fixed: &[bool], r: &[f64], k_max: usize) -> Vec<Vec<f64>> {
        reference::log_space(g, fixed, None, r, k_max)
    }

    fn check_values(back: &ExtBackward, want: &[Vec<f64>]) {
        reference::check_values(|k, s| back.value(k, s), want, usize::MAX, "");
    }

    #[test]
    fn distances_stop_at_the_goal_and_slack_is_the_horizon_left() {
        // a row of 5 cells (east and west moves), the sink (node 5) never reached
        let (g, _, _) = setup(&Grid8::new(5, 1).unwrap(), &[0.0; 5]);
        let m = u32::MAX;
        assert_eq!(distances(&g, &[0], None), vec![0, 1, 2, 3, 4, m]);
        assert_eq!(distances(&g, &[0, 4], None), vec![0, 1, 2, 1, 0, m]);
        assert_eq!(
            distances(&g, &[0], Some(2)),
            vec![0, 1, 2, m, m, m],
            "nothing past the goal"
        );
        let (a, b) = (distances(&g, &[0], Some(2)), distances(&g, &[4], None));
        assert_eq!(slack(&[(3, &a)], 6), vec![3, 2, 1, -1, -1, -1]);
        assert_eq!(
            slack(&[(3, &a), (6, &b)], 6),
            vec![3, 3, 4, 5, 6, -1],
            "the larger of the two"
        );
    }

    #[test]
    fn the_approximate_log_is_within_ln_2() {
        for v in [-5000.0, -400.0, -1.0, 0.0, 0.7, 180.0, 3000.0] {
            let got = abs_ln_approx(Ext::from_ln(v));
            assert!((got - f64::abs(v)).abs() <= std::f64::consts::LN_2, "{v}: {got}");
        }
    }

    #[test]
    fn stationarity_asks_every_edge_for_the_same_increment() {
        // a 3 × 3 grid without terminal cells; the sink (node 9) links only to itself
        let (g, _, _) = setup(&Grid8::new(3, 3).unwrap(), &[0.0; 9]);
        let prev: Vec<Ext> = (0..10).map(|s| Ext::from_ln(-3.0 * s as f64)).collect();
        let shift = Ext::from_ln(-400.0);
        let cur: Vec<Ext> = prev.iter().map(|p| p.mul(shift)).collect();
        let all = |_: usize| true;
        let mut hint = 0;
        assert!(
            is_stationary(&g, &prev, &cur, None, 1e-15, &all, &mut hint),
            "one shift for all"
        );
        // one cell off by 1e-9 nats: every edge into or out of it disagrees; the search
        // starts at the hint and leaves it at the first cell that links to the odd one
        let mut off = cur.clone();
        off[8] = off[8].mul(Ext::from_ln(1e-9));
        assert!(!is_stationary(&g, &prev, &off, None, 1e-15, &all, &mut hint));
        assert_eq!(hint, 4, "cells 0 to 3 do not link to cell 8");
        let mut hint = 6;
        assert!(!is_stationary(&g, &prev, &off, None, 1e-15, &all, &mut hint));
        assert_eq!(hint, 7);
        // ... unless it is the goal, whose value is 1 and whose own increment is not asked
        let mut hint = 0;
        let mut at_goal = cur.clone();
        at_goal[4] = Ext::from_ln(123.0);
        assert!(
            !is_stationary(&g, &prev, &at_goal, Some(4), 1e-15, &all, &mut hint),
            "edges into the goal see 1"
        );
        let same: Vec<Ext> = prev
            .iter()
            .enumerate()
            .map(|(s, &p)| if s == 4 { Ext::from_ln(9.0) } else { p })
            .collect();
        assert!(is_stationary(&g, &prev, &same, Some(4), 1e-15, &all, &mut hint));
        // or a cell not checked, with no checked neighbour
        let mut corner = cur.clone();
        corner[8] = corner[8].mul(Ext::from_ln(1e-9));
        assert!(is_stationary(
            &g,
            &prev,
            &corner,
            None,
            1e-15,
            &|s| ![4, 5, 7, 8].contains(&s),
            &mut hint
        ));
        assert!(!is_stationary(&g, &prev, &corner, None, 1e-15, &|s| s != 8, &mut hint));
        // the tolerance grows with |V|: 1e-13 relative passes at 3000 nats, not at 10
        for (v, agrees) in [(-3000.0, true), (-10.0, false)] {
            let p: Vec<Ext> = (0..10).map(|_| Ext::from_ln(v)).collect();
            let mut c = p.clone();
            c[4] = c[4].mul(Ext::from_ln(1e-13));
            assert_eq!(
                is_stationary(&g, &p, &c, None, 1e-15, &all, &mut hint),
                agrees,
                "V = {v}"
            );
        }
    }

    #[test]
    fn moderate_values_take_the_fast_sums_only() {
        let grid = Grid8::new(6, 5).unwrap().with_terminal(StateId(29)).unwrap();
        let r: Vec<f64> = (0..30).map(|s| -0.5 - 0.1 * (s % 7) as f64).collect();
        let (g, fixed, rw) = setup(&grid, &r);
        let back = backward(&g, &rw, &fixed, None, 40, false, -1.0, None, Vec::new());
        assert_eq!(back.slow, 0);
        check_values(&back, &log_space(&g, &fixed, &r, 40));
    }

    #[test]
    fn a_sum_far_below_its_own_band_keeps_its_smallest_terms() {
        // the centre of a 3 × 3 grid moves to its 8 neighbours only. After one step its
        // value is ln 8 (band 0); one neighbour's is −531 nats (band −3) and the others'
        // −533 (band −4, more than 768 binary orders below band 0). The fast sum would drop
        // those seven, a loss of ln(1 + 7 e⁻²) = 0.67 nats; its sum, below 2^-256, is
        // refused and summed exactly instead.
        let grid = Grid8::new(3, 3).unwrap();
        let ln8 = 8f64.ln();
        // every cell has 8 moves (those off the grid stay), so a neighbour's value after one
        // step is its reward + ln 8
        let r: Vec<f64> = (0..9)
            .map(|s| match s {
                4 => 0.0,
                1 => -531.0 - ln8,
                _ => -533.0 - ln8,
            })
            .collect();
        let (g, fixed, rw) = setup(&grid, &r);
        let back = backward(&g, &rw, &fixed, None, 2, false, -1.0, None, Vec::new());
        assert!((back.value(1, 1) - -531.0).abs() < 1e-9 && (back.value(1, 0) - -533.0).abs() < 1e-9);
        assert!(back.slow > 0);
        let want = -531.0 + (1.0 + 7.0 * (-2.0f64).exp()).ln();
        assert!((back.value(2, 4) - want).abs() < 1e-12 * 531.0, "{}", back.value(2, 4));
        check_values(&back, &log_space(&g, &fixed, &r, 2));
    }

    #[test]
    fn a_value_that_jumps_by_thousands_of_nats_takes_the_slow_sum_and_stays_exact() {
        // one cell earns 2000 nats a step: its neighbours' values jump by about 2000 nats
        // (eleven bands) from one step to the next, past what the fast sum aligns
        let grid = Grid8::new(6, 5).unwrap().with_terminal(StateId(29)).unwrap();
        let mut r = vec![-1.0; 30];
        r[14] = 2000.0;
        let (g, fixed, rw) = setup(&grid, &r);
        let back = backward(&g, &rw, &fixed, None, 12, false, -1.0, None, Vec::new());
        assert!(back.slow > 0);
        check_values(&back, &log_space(&g, &fixed, &r, 12));
    }
}
