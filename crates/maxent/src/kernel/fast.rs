//! The fast kernel: deterministic dynamics, discount 1, values as `E = exp(V)` in
//! [`Ext`] form.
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

use super::{Accumulator, CHUNK, PARALLEL_MIN_STATES, Start, log_sum_exp};
use crate::dynamics::{Graph, NO_ACTION};
use crate::ext::{Ext, ZERO_BAND, band_factor};
use rayon::prelude::*;

/// A fast sum is accepted when it lies in `[2^-256, 2^760)`: then every term it dropped
/// (more than 768 binary orders below its reference) is below `2^-500` of it, and the
/// product with a mantissa below `2^256` stays finite.
const Z_MIN: f64 = f64::from_bits(((1023 - 256) as u64) << 52);
const Z_MAX: f64 = f64::from_bits(((1023 + 760) as u64) << 52);

/// Rewards of one weight vector laid out for the kernel.
#[derive(Debug, Clone)]
pub(crate) struct FastRewards {
    /// `e^{r̄(s)}` per node (1 for terminal states and the sink).
    pub(crate) mu: Vec<Ext>,
    /// Edge weights.
    pub(crate) w: Vec<f64>,
    /// Edge weights in predecessor order.
    pub(crate) pw: Vec<f64>,
}

impl FastRewards {
    /// From the best reward `r̄(s)` of each state and the weight `w_e` of each edge.
    pub(crate) fn new(graph: &Graph, fixed: &[bool], best: &[f64], w: Vec<f64>) -> Self {
        let n = graph.n_nodes;
        let mu = (0..n)
            .map(|s| Ext::from_ln(if fixed[s] { 0.0 } else { best[s] }))
            .collect();
        let pw = graph.pred_edge.iter().map(|&e| w[e as usize]).collect();
        Self { mu, w, pw }
    }
}

/// The values `E_k` for `k = 0..=k_max`, node-major per `k`.
#[derive(Debug, Clone, Default)]
pub(crate) struct FastBackward {
    pub(crate) n_nodes: usize,
    pub(crate) values: Vec<Ext>,
    /// The first `k` from which the policy is stationary.
    pub(crate) stationary_at: Option<usize>,
    /// Node steps that took the slow path.
    pub(crate) slow: usize,
}

impl FastBackward {
    #[inline]
    pub(crate) fn at(&self, k: usize) -> &[Ext] {
        &self.values[k * self.n_nodes..(k + 1) * self.n_nodes]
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

/// One node of a backward step.
#[inline(always)]
fn back_node(g: &Graph, rw: &FastRewards, prev: &[Ext], s: usize) -> (Ext, bool) {
    let e0 = prev[s].e;
    let (mut a0, mut a1, mut b) = (0.0, 0.0, 0.0);
    let edges = g.edges(s);
    let next = &g.edge_next[edges.clone()];
    let w = &rw.w[edges];
    let mut pairs = next.chunks_exact(2).zip(w.chunks_exact(2));
    for (n2, w2) in &mut pairs {
        let (q0, q1) = (prev[n2[0] as usize], prev[n2[1] as usize]);
        let (t0, t1) = (w2[0] * q0.m, w2[1] * q1.m);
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
    if next.len() % 2 == 1 {
        let q = prev[next[next.len() - 1] as usize];
        let t = w[w.len() - 1] * q.m;
        if q.e == e0 {
            a0 += t;
        } else {
            b += t * band_factor(q.e - e0);
        }
    }
    let z = (a0 + a1) + b;
    let mu = rw.mu[s];
    if (Z_MIN..Z_MAX).contains(&z) {
        (Ext::normalize(z * mu.m, e0 + mu.e), false)
    } else {
        (back_node_slow(g, rw, prev, s), true)
    }
}

/// One node of a backward step, aligned to the largest band among its terms (a term more
/// than 768 binary orders below it is dropped); in log space relative to that band when
/// even the largest terms are tiny (state-action weights below `2^-400`).
#[cold]
fn back_node_slow(g: &Graph, rw: &FastRewards, prev: &[Ext], s: usize) -> Ext {
    let terms = g.edges(s).map(|e| (rw.w[e], prev[g.edge_next[e] as usize]));
    aligned_sum(terms).mul(rw.mu[s])
}

/// `Σ w_j x_j` of non-negative weights and [`Ext`] values whose mantissas are at least 1
/// (they may exceed `2^256`), exact to rounding.
fn aligned_sum(terms: impl Iterator<Item = (f64, Ext)> + Clone) -> Ext {
    let top = terms
        .clone()
        .filter(|(w, x)| *w > 0.0 && !x.is_zero())
        .map(|(_, x)| x.e)
        .max();
    let Some(top) = top else {
        return Ext::ZERO;
    };
    let z: f64 = terms.clone().map(|(w, x)| w * x.m * band_factor(x.e - top)).sum();
    if z >= Z_MIN {
        return Ext::normalize(z, top);
    }
    // every term of the top band has a tiny weight: sum the logarithms relative to it
    let rel: Vec<f64> = terms
        .filter(|(w, x)| *w > 0.0 && !x.is_zero())
        .map(|(w, x)| w.ln() + x.m.ln() + f64::from(x.e - top) * crate::ext::BAND_NATS)
        .collect();
    let l = log_sum_exp(&rel);
    let r = Ext::from_ln(l);
    Ext { m: r.m, e: r.e + top }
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
    rw: &FastRewards,
    fixed: &[bool],
    goal: Option<usize>,
    k_max: usize,
    rewarded_final: bool,
    tol: f64,
    needed: Option<&[i64]>,
    mut buffer: Vec<Ext>,
) -> FastBackward {
    let n = g.n_nodes;
    // with `needed`, node s is computed at step k only if k ≤ needed[s]: no demonstration
    // can reach it with k steps to go, and no node that one can reach reads it
    let is_needed = |s: usize, k: usize| needed.is_none_or(|x| x[s] >= k as i64);
    // rows 1..=k_max are all written below; only row 0 needs its values
    buffer.resize((k_max + 1) * n, Ext::ONE);
    buffer.truncate((k_max + 1) * n);
    for s in 0..n {
        buffer[s] = if rewarded_final && !fixed[s] && Some(s) != goal {
            rw.mu[s]
        } else {
            Ext::ONE
        };
    }
    let parallel = n >= PARALLEL_MIN_STATES;
    let mut out = FastBackward {
        n_nodes: n,
        values: buffer,
        stationary_at: None,
        slow: 0,
    };
    let mut hint = 0;
    let mut ratio: Vec<Ext> = Vec::new();
    for k in 1..=k_max {
        let (done, rest) = out.values.split_at_mut(k * n);
        let prev = &done[(k - 1) * n..];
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
            for (i, c) in part.iter_mut().enumerate() {
                let s = base + i;
                if Some(s) == goal {
                    *c = prev[s];
                    continue;
                }
                if !is_needed(s, k) {
                    continue;
                }
                let (v, was_slow) = back_node(g, rw, prev, s);
                *c = v;
                slow += usize::from(was_slow);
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

/// One node of a forward step: `Σ_{e into s} w_e g(source_e)` aligned to band `e0`.
#[inline(always)]
fn fwd_node(g: &Graph, pw: &[f64], gs: &[Ext], s: usize, e0: i32) -> Ext {
    let preds = g.preds(s);
    let src = &g.pred_src[preds.clone()];
    let w = &pw[preds];
    let (mut a0, mut a1, mut b) = (0.0, 0.0, 0.0);
    let mut pairs = src.chunks_exact(2).zip(w.chunks_exact(2));
    for (s2, w2) in &mut pairs {
        let (q0, q1) = (gs[s2[0] as usize], gs[s2[1] as usize]);
        let (t0, t1) = (w2[0] * q0.m, w2[1] * q1.m);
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
    if src.len() % 2 == 1 {
        let q = gs[src[src.len() - 1] as usize];
        let t = w[w.len() - 1] * q.m;
        if q.e == e0 {
            a0 += t;
        } else {
            b += t * band_factor(q.e - e0);
        }
    }
    let z = (a0 + a1) + b;
    if (Z_MIN..Z_MAX).contains(&z) {
        Ext::normalize(z, e0)
    } else if z == 0.0 && e0 == ZERO_BAND {
        Ext::ZERO
    } else {
        fwd_node_slow(g, pw, gs, s)
    }
}

#[cold]
fn fwd_node_slow(g: &Graph, pw: &[f64], gs: &[Ext], s: usize) -> Ext {
    aligned_sum(g.preds(s).map(|j| (pw[j], gs[g.pred_src[j] as usize])))
}

/// `D = α E` as a double, from unnormalised `α` (mantissa below `2^512`); below `2^-512`
/// it counts as zero.
#[inline(always)]
fn density(alpha: Ext, e: Ext) -> f64 {
    alpha.m * e.m * band_factor(alpha.e + e.e)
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
    rw: &FastRewards,
    back: &FastBackward,
    start: &Start,
    dist: Option<&[u32]>,
    acc: &mut Accumulator,
    mut record: Option<&mut Vec<Vec<f64>>>,
) {
    let g = spec.graph;
    let n = g.n_nodes;
    let h = start.horizon;
    let goal = spec.goal;
    let parallel = n >= PARALLEL_MIN_STATES;
    let chunk = chunk_len(n);
    let mut alpha = vec![Ext::ZERO; n];
    let mut next_alpha = vec![Ext::ZERO; n];
    let mut gs = vec![Ext::ZERO; n];
    let mut next_gs = vec![Ext::ZERO; n];
    let mut vis = vec![0.0; n];
    let counts = |t: usize| t < h || spec.counts_final;
    // g = μ α, unnormalised; zero at the goal, whose mass only stays
    let g_of = |s: usize, a: Ext| -> Ext {
        if Some(s) == goal {
            Ext::ZERO
        } else {
            Ext {
                m: rw.mu[s].m * a.m,
                e: rw.mu[s].e + a.e,
            }
        }
    };
    let e_h = back.at(h);
    for &(s, weight) in &start.starts {
        alpha[s] = alpha[s].add(Ext::from_f64(weight).div(e_h[s]));
    }
    for (s, a) in alpha.iter().enumerate() {
        if !a.is_zero() {
            if counts(0) && spec.live[s] && Some(s) != goal {
                vis[s] += density(*a, e_h[s]);
            }
            gs[s] = g_of(s, *a);
        }
    }
    if let Some(rec) = record.as_deref_mut() {
        rec.push(alpha.iter().zip(e_h).map(|(a, e)| density(*a, *e)).collect());
    }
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
                        slots[slot as usize] += density(gs[s], e_next[g.edge_next[e] as usize]) * rw.w[e];
                    }
                }
            }
        }
        let counted = counts(t + 1);
        let (alpha_ref, gs_ref) = (&alpha, &gs);
        let sweep = |base: usize, out: &mut [Ext], gout: &mut [Ext], vout: &mut [f64]| {
            for (i, ((o, go), v)) in out.iter_mut().zip(gout.iter_mut()).zip(vout.iter_mut()).enumerate() {
                let s = base + i;
                if dist.is_some_and(|d| d[s] > (t + 1) as u32) {
                    // not reachable by step t + 1: α and g stay zero in both buffers
                    continue;
                }
                let mut a = fwd_node(g, &rw.pw, gs_ref, s, alpha_ref[s].e);
                if Some(s) == goal {
                    a = a.add(alpha_ref[s]);
                }
                *o = a;
                if a.is_zero() {
                    *go = Ext::ZERO;
                    continue;
                }
                if counted && spec.live[s] && Some(s) != goal {
                    *v += density(a, e_next[s]);
                }
                *go = g_of(s, a);
            }
        };
        if parallel {
            next_alpha
                .par_chunks_mut(chunk)
                .zip(next_gs.par_chunks_mut(chunk))
                .zip(vis.par_chunks_mut(chunk))
                .enumerate()
                .for_each(|(c, ((o, go), v))| sweep(c * chunk, o, go, v));
        } else {
            sweep(0, &mut next_alpha, &mut next_gs, &mut vis);
        }
        std::mem::swap(&mut alpha, &mut next_alpha);
        std::mem::swap(&mut gs, &mut next_gs);
        if let Some(rec) = record.as_deref_mut() {
            rec.push(alpha.iter().zip(e_next).map(|(a, e)| density(*a, *e)).collect());
        }
    }
    for (a, v) in acc.visitation.iter_mut().zip(&vis) {
        *a += v;
    }
}
