//! The plain kernel: deterministic dynamics, discount 1, `exp(V)` in plain doubles with a
//! power-of-two scale per step.
//!
//! With `q = ⌈max r̄ / ln 2⌉` and `μ̂(s) = e^{r̄(s) − q ln 2} ≤ 1` (`2^{−q}` for fixed
//! nodes), the scaled values `F_k = E_k · 2^{−kq}` obey `F_k(s) = μ̂(s) Σ_e w_e F_{k−1}(s'_e)`.
//! Row `k` stores `x_k = F_k · 2^{−S_k}`, the scale `S_k` chosen after each step so that
//! the largest value sits near `2^600`. Every stored value must lie in `[2^-900, 2^1000]`:
//! then no term of any sum is subnormal and no sum overflows, so the arithmetic is that of
//! the extended kernel to rounding. A value outside that window (the values of one step
//! spread over more than about 1 000 nats) makes the pass give up, and the caller runs the
//! extended kernel instead.
//!
//! The forward pass moves the probability mass itself:
//! `D_{t+1}(s') = x_{k−1}(s') Σ_{e = (s → s')} w_e h_t(s)` with
//! `h_t(s) = D_t(s) μ̂(s) c_k / x_k(s)` (`c_k = 2^{−(S_k − S_{k−1})}`), which is
//! `Σ D_t(s) π_k(a|s)`. Masses are absolute (`≤ 1`): a contribution that underflows is
//! below `1e-300` and changes no result. While the policy is not stationary the row of the
//! next step's policy is `x_{k−1}` itself and `h_{t+1} = μ̂ c_{k−1} Σ w h_t` needs no division.
//!
//! The sums over links run in [`Stencil`] form on lattices (grids), else over fixed-width
//! rows ([`Dense`]) when the degrees are nearly uniform, else over the CSR links.

use super::{Accumulator, Start};
use crate::dynamics::{Graph, NO_ACTION};
use crate::kernel::extended::{Link, chunk_len, pitch, stride};
use crate::kernel::stencil::Stencil;
use rayon::prelude::*;

/// Values must stay in `[LO, HI]`: binary exponents in `[WINDOW_BOTTOM, WINDOW_TOP]`.
const LO: f64 = f64::from_bits(((1023 - 900) as u64) << 52);
const HI: f64 = f64::from_bits(((1023 + 1000) as u64) << 52);
const WINDOW_BOTTOM: i64 = -900;
const WINDOW_TOP: i64 = 999;
/// Binary exponent the largest value of a step is brought to.
const TOP: i64 = 600;
/// Masses and messages below this are dropped, before they turn subnormal (whose
/// arithmetic is about a hundred times slower): a mass below `1e-301` changes no result,
/// and a message `h` below it carries at most `h w x ≤ 2^-1000 · 2^(TOP + growth)`, below
/// `2^-390`, to any successor.
const TINY: f64 = f64::from_bits(((1023 - 1000) as u64) << 52);

/// `2^e` for `e ∈ [-1022, 1023]`, else `None`.
fn pow2(e: i64) -> Option<f64> {
    (-1022..=1023)
        .contains(&e)
        .then(|| f64::from_bits(((1023 + e) as u64) << 52))
}

/// The binary exponent of a positive normal double.
#[inline(always)]
fn exponent(x: f64) -> i64 {
    (((x.to_bits() >> 52) & 0x7ff) as i64) - 1023
}

/// The links of every node padded to one fixed count `width` (a self-link of weight 0
/// fills), node `s` at `links[s · width..]`: no per-node ranges, and sums whose length the
/// compiler knows. Used when the degrees are nearly uniform (grids).
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    pub(crate) width: usize,
    pub(crate) links: Vec<Link>,
}

/// Nodes per run of stencil sums (their sums stay in the first-level cache).
const BLOCK: usize = 256;

/// The widest row with a compiled kernel.
const DENSE_MAX: usize = 16;

impl Dense {
    /// The dense form of CSR links `links` with node ranges `starts` (links of weight 0,
    /// the CSR padding among them, left out), or `None` when the largest degree exceeds
    /// [`DENSE_MAX`] or the rows would pad the mean degree by more than 4.
    fn new(starts: &[u32], links: &[Link]) -> Option<Self> {
        let n = starts.len() - 1;
        let row = |s: usize| {
            links[starts[s] as usize..starts[s + 1] as usize]
                .iter()
                .filter(|l| l.w != 0.0)
        };
        // an even width: the sums run in pairs
        let width = (0..n).map(|s| row(s).count()).max()?.max(1).next_multiple_of(2);
        let real: usize = (0..n).map(|s| row(s).count()).sum();
        // a padded link costs less than the range, slicing and loop set-up of a sparse row
        // (about four links' worth)
        if width > DENSE_MAX || width * n > real + 4 * n {
            return None;
        }
        let mut dense = Vec::with_capacity(width * n);
        for s in 0..n {
            dense.extend(row(s));
            dense.resize((s + 1) * width, Link { w: 0.0, node: s as u32 });
        }
        Some(Self { width, links: dense })
    }
}

/// `Σ w x` over one fixed, even-width row (its length known to the compiler, the loop
/// unrolled).
#[inline(always)]
fn dense_sum<const W: usize>(row: &[Link; W], xs: &[f64]) -> f64 {
    let mask = xs.len().wrapping_sub(1);
    let (mut a0, mut a1) = (0.0, 0.0);
    for j in 0..W / 2 {
        a0 += row[2 * j].w * xs[row[2 * j].node as usize & mask];
        a1 += row[2 * j + 1].w * xs[row[2 * j + 1].node as usize & mask];
    }
    a0 + a1
}

/// Calls `$body!(rows)` with the rows of `$dense` as `&[[Link; W]]` for its (even) width.
macro_rules! with_width {
    ($dense:expr, $body:ident) => {{
        let d: &Dense = $dense;
        match d.width {
            2 => $body!(d.links.as_chunks::<2>().0),
            4 => $body!(d.links.as_chunks::<4>().0),
            6 => $body!(d.links.as_chunks::<6>().0),
            8 => $body!(d.links.as_chunks::<8>().0),
            10 => $body!(d.links.as_chunks::<10>().0),
            12 => $body!(d.links.as_chunks::<12>().0),
            14 => $body!(d.links.as_chunks::<14>().0),
            _ => $body!(d.links.as_chunks::<16>().0),
        }
    }};
}

/// Rewards of one weight vector laid out for the plain kernel.
#[derive(Debug, Clone)]
pub(crate) struct PlainRewards {
    /// `μ̂` per node.
    pub(crate) mu: Vec<f64>,
    pub(crate) out: Vec<Link>,
    pub(crate) inc: Vec<Link>,
    /// `q`: the per-step factor `2^q` taken out of every value.
    pub(crate) q: i64,
    /// `⌈log2 max_s μ̂(s) Σ_e w_e⌉`: how much a step can raise the largest value.
    pub(crate) growth: i64,
    /// `e^{r(s)}` for a rewarded final state (`None` otherwise).
    pub(crate) final_value: Option<Vec<f64>>,
    /// `out` and `inc` in stencil form, when the graph is a lattice.
    pub(crate) stencil_out: Option<Stencil>,
    pub(crate) stencil_inc: Option<Stencil>,
    /// `out` and `inc` in fixed-width rows, when there is no stencil and the degrees allow.
    pub(crate) dense_out: Option<Dense>,
    pub(crate) dense_inc: Option<Dense>,
}

impl PlainRewards {
    /// From the best reward of each state, the fixed nodes, the links and, for a rewarded
    /// final state, the state rewards. `None` when a scaled reward is out of range.
    pub(crate) fn new(
        graph: &Graph,
        fixed: &[bool],
        best: &[f64],
        out: Vec<Link>,
        inc: Vec<Link>,
        rewarded: Option<&[f64]>,
    ) -> Option<Self> {
        let n = graph.n_nodes;
        let top = (0..n)
            .filter(|&s| !fixed[s])
            .map(|s| best[s])
            .fold(f64::NEG_INFINITY, f64::max);
        let q = if top.is_finite() {
            (top / std::f64::consts::LN_2).ceil() as i64
        } else {
            0
        };
        let fixed_mu = pow2(-q)?;
        let mut mu = Vec::with_capacity(n);
        for s in 0..n {
            let m = if fixed[s] {
                fixed_mu
            } else {
                (best[s] - q as f64 * std::f64::consts::LN_2).exp()
            };
            // a node far below its successors would leave the window anyway
            if !(LO..=HI).contains(&m) {
                return None;
            }
            mu.push(m);
        }
        // a weight too small for the window (state-action rewards of one state more than
        // 620 nats apart) would underflow: leave this to the extended kernel
        if (0..graph.edge_next.len()).any(|e| graph.edge_mult[e] != 0.0 && out[e].w < LO) {
            return None;
        }
        let growth = (0..n)
            .map(|s| mu[s] * graph.edges(s).map(|e| out[e].w).sum::<f64>())
            .fold(1.0f64, f64::max)
            .log2()
            .ceil() as i64;
        let final_value = match rewarded {
            Some(r) => {
                let v: Vec<f64> = (0..n)
                    .map(|s| if fixed[s] || s >= r.len() { 1.0 } else { r[s].exp() })
                    .collect();
                if v.iter().any(|x| !(*x >= LO && *x <= HI)) {
                    return None;
                }
                Some(v)
            }
            None => None,
        };
        let stencil_out = graph
            .out_shape
            .as_ref()
            .map(|sh| Stencil::new(sh, &graph.edge_start, &out));
        let stencil_inc = graph
            .inc_shape
            .as_ref()
            .map(|sh| Stencil::new(sh, &graph.pred_start, &inc));
        let dense_out = stencil_out
            .is_none()
            .then(|| Dense::new(&graph.edge_start, &out))
            .flatten();
        let dense_inc = stencil_inc
            .is_none()
            .then(|| Dense::new(&graph.pred_start, &inc))
            .flatten();
        Some(Self {
            mu,
            out,
            inc,
            q,
            growth,
            final_value,
            stencil_out,
            stencil_inc,
            dense_out,
            dense_inc,
        })
    }
}

/// The scaled values `x_k` for `k = 0..=last`, rows of [`stride`] entries, [`pitch`] apart.
#[derive(Debug, Clone, Default)]
pub(crate) struct PlainBackward {
    pub(crate) n_nodes: usize,
    pub(crate) values: Vec<f64>,
    /// `S_k`.
    pub(crate) scale: Vec<i64>,
    /// `c_k = 2^{−(S_k − S_{k−1})}` (`c_0` unused).
    pub(crate) step: Vec<f64>,
    pub(crate) q: i64,
    /// The last row computed: `k_max`, or the step from which the policy is stationary.
    pub(crate) last: usize,
    pub(crate) stationary_at: Option<usize>,
}

impl PlainBackward {
    #[inline]
    pub(crate) fn at(&self, k: usize) -> &[f64] {
        let (w, p) = (stride(self.n_nodes), pitch(self.n_nodes));
        &self.values[k * p..k * p + w]
    }

    /// `V_k(s)` (beyond the last row, carried on with the stationary increment).
    pub(crate) fn value(&self, k: usize, s: usize) -> f64 {
        let ln2 = std::f64::consts::LN_2;
        let v = |k: usize| self.at(k)[s].ln() + (self.scale[k] + k as i64 * self.q) as f64 * ln2;
        if k <= self.last {
            v(k)
        } else {
            let l = self.last;
            v(l) + (k - l) as f64 * (v(l) - v(l - 1))
        }
    }

    /// The row pair and factor of the policy with `k ≥ 1` steps to go: `(k', c_{k'})` with
    /// `k' = min(k, last)`.
    #[inline]
    fn policy_row(&self, k: usize) -> usize {
        k.min(self.last)
    }
}

/// `Σ w x` over `links` (even in number), with a power-of-two `xs` (masked gathers, see
/// [`crate::kernel::extended`]).
#[inline(always)]
fn plain_sum(links: &[Link], xs: &[f64]) -> f64 {
    let mask = xs.len().wrapping_sub(1);
    debug_assert!(xs.len().is_power_of_two());
    let (mut a0, mut a1) = (0.0, 0.0);
    for pair in links.chunks_exact(2) {
        a0 += pair[0].w * xs[pair[0].node as usize & mask];
        a1 += pair[1].w * xs[pair[1].node as usize & mask];
    }
    a0 + a1
}

/// The links of node range `ends = [start, end]`.
#[inline(always)]
fn links_of<'a>(links: &'a [Link], ends: &[u32]) -> &'a [Link] {
    &links[ends[0] as usize..ends[1] as usize]
}

/// Whether the increments agree along every edge out of the `checked` nodes (see
/// [`crate::MaxEntParams::stationarity_tolerance`]).
#[allow(clippy::too_many_arguments)]
fn is_stationary(
    g: &Graph,
    prev: &[f64],
    cur: &[f64],
    value_scale: i64,
    goal: Option<usize>,
    tol: f64,
    checked: &dyn Fn(usize) -> bool,
    hint: &mut usize,
) -> bool {
    let n = g.n_nodes;
    let ln2 = std::f64::consts::LN_2;
    for i in 0..n {
        let s = (*hint + i) % n;
        if Some(s) == goal || !checked(s) {
            continue;
        }
        let rs = cur[s] / prev[s];
        let v = ((exponent(cur[s]) + value_scale) as f64 * ln2).abs() + ln2;
        let bound = tol * (1.0 + v);
        for e in g.edges(s) {
            let t = g.edge_next[e] as usize;
            if t == s {
                continue;
            }
            let rt = cur[t] / prev[t];
            let agrees = (rs / rt - 1.0).abs() <= bound;
            if !agrees {
                *hint = s;
                return false;
            }
        }
    }
    true
}

/// One backward step over a run of nodes: `x = sum(i) μ c` for each node needed at step
/// `k`; returns the largest and smallest binary exponents written (the window check: NaN
/// has exponent 1024, zero and subnormals -1023, so both fail it).
#[inline(always)]
fn back_nodes<N: Copy + Into<i64>>(
    part: &mut [f64],
    need: &[N],
    mu: &[f64],
    k: usize,
    c: f64,
    sum: impl Fn(usize) -> f64,
) -> (i64, i64) {
    let (mut top, mut bottom) = (i64::MIN, i64::MAX);
    let kk = k as i64;
    for i in 0..part.len() {
        if need[i].into() < kk {
            continue;
        }
        let v = sum(i) * mu[i] * c;
        let e = exponent(v);
        top = top.max(e);
        bottom = bottom.min(e);
        part[i] = v;
    }
    (top, bottom)
}

/// [`back_nodes`] for precomputed sums. A run whose nodes are all needed (the common case)
/// goes through loops that vectorise: the values, then their extremes in lanes.
#[inline(always)]
fn back_run(part: &mut [f64], need: &[i32], mu: &[f64], k: i32, c: f64, sums: &[f64]) -> (i64, i64) {
    let len = part.len();
    let (need, mu, sums) = (&need[..len], &mu[..len], &sums[..len]);
    if !need.iter().fold(true, |all, &x| all & (x >= k)) {
        return back_nodes(part, need, mu, k as usize, c, |i| sums[i]);
    }
    for i in 0..len {
        part[i] = sums[i] * mu[i] * c;
    }
    if len == 0 {
        return (i64::MIN, i64::MAX);
    }
    // positive values (finite inputs: never NaN; an overflow is infinite and fails the
    // window by its exponent)
    let (mut hi, mut lo) = ([0.0f64; 2], [f64::INFINITY; 2]);
    let pairs = part.chunks_exact(2);
    for &x in pairs.remainder() {
        hi[0] = if x > hi[0] { x } else { hi[0] };
        lo[0] = if x < lo[0] { x } else { lo[0] };
    }
    for p in pairs {
        for j in 0..2 {
            hi[j] = if p[j] > hi[j] { p[j] } else { hi[j] };
            lo[j] = if p[j] < lo[j] { p[j] } else { lo[j] };
        }
    }
    (exponent(hi[0].max(hi[1])), exponent(lo[0].min(lo[1])))
}

/// The backward pass of one group, or `None` when a value leaves the window.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    g: &Graph,
    rw: &PlainRewards,
    fixed: &[bool],
    goal: Option<usize>,
    k_max: usize,
    tol: f64,
    needed: Option<&[i64]>,
    mut buffer: Vec<f64>,
) -> Result<PlainBackward, Vec<f64>> {
    let n = g.n_nodes;
    let (w, p) = (stride(n), pitch(n));
    let is_needed = |s: usize, k: usize| needed.is_none_or(|x| x[s] >= k as i64);
    // the step k at which each node stops being needed; the goal is done apart
    let mut need_at: Vec<i64> = needed.map_or_else(|| vec![i64::MAX; n], <[i64]>::to_vec);
    let goal_need = goal.map_or(-1, |gl| std::mem::replace(&mut need_at[gl], -1));
    // the same in 32 bits for the stencil sums (every k fits)
    let need32: Vec<i32> = match rw.stencil_out {
        Some(_) => need_at.iter().map(|&x| x.clamp(-1, i32::MAX as i64) as i32).collect(),
        None => Vec::new(),
    };
    buffer.resize((k_max + 1) * p, 1.0);
    buffer.truncate((k_max + 1) * p);
    let mut top = i64::MIN;
    for s in 0..n {
        let v = match &rw.final_value {
            Some(fv) if !fixed[s] && Some(s) != goal => fv[s],
            _ => 1.0,
        };
        buffer[s] = v;
        if is_needed(s, 0) {
            top = top.max(exponent(v));
        }
    }
    let parallel = super::parallel(n);
    let mut out = PlainBackward {
        n_nodes: n,
        values: buffer,
        scale: vec![0],
        step: vec![1.0],
        q: rw.q,
        last: k_max,
        stationary_at: None,
    };
    let goal_mu = pow2(-rw.q).unwrap_or(0.0);
    let mut hint = 0;
    for k in 1..=k_max {
        // scale so that the largest value lands near 2^TOP
        let d = top + rw.growth - TOP;
        let Some(c) = pow2(-d) else {
            return Err(out.values);
        };
        let (done, rest) = out.values.split_at_mut(k * p);
        let prev = &done[(k - 1) * p..(k - 1) * p + w];
        let cur = &mut rest[..n];
        // every node in the sums: the window check on the extreme exponents (NaN has
        // exponent 1024, zero and subnormals -1023, so both fail it)
        let body = |base: usize, part: &mut [f64]| -> (i64, i64) {
            let len = part.len();
            let need = &need_at[base..base + len];
            let mu = &rw.mu[base..base + len];
            macro_rules! dense_rows {
                ($rows:expr) => {{
                    let rows = &$rows[base..base + len];
                    back_nodes(part, need, mu, k, c, |i| dense_sum(&rows[i], prev))
                }};
            }
            match (&rw.stencil_out, &rw.dense_out) {
                (Some(st), _) => {
                    let mut sums = [0.0; BLOCK];
                    let (mut t, mut b) = (i64::MIN, i64::MAX);
                    for (j, run) in part.chunks_mut(BLOCK).enumerate() {
                        let (at, l) = (j * BLOCK, run.len());
                        let need = &need32[base + at..base + at + l];
                        let sums = &mut sums[..l];
                        st.sum(base + at, sums, prev);
                        let (tj, bj) = back_run(run, need, &mu[at..at + l], k as i32, c, sums);
                        t = t.max(tj);
                        b = b.min(bj);
                    }
                    (t, b)
                }
                (None, Some(dense)) => with_width!(dense, dense_rows),
                (None, None) => {
                    let ends = &g.edge_start[base..=base + len];
                    back_nodes(part, need, mu, k, c, |i| {
                        plain_sum(&rw.out[ends[i] as usize..ends[i + 1] as usize], prev)
                    })
                }
            }
        };
        let (mut t, mut b) = if parallel {
            let chunk = chunk_len(n);
            cur.par_chunks_mut(chunk)
                .enumerate()
                .map(|(i, part)| body(i * chunk, part))
                .reduce(|| (i64::MIN, i64::MAX), |a, b| (a.0.max(b.0), a.1.min(b.1)))
        } else {
            body(0, cur)
        };
        if let Some(gl) = goal {
            // the goal's value stays 1: only the scaling applies
            if goal_need >= k as i64 {
                let v = prev[gl] * goal_mu * c;
                cur[gl] = v;
                t = t.max(exponent(v));
                b = b.min(exponent(v));
            }
        }
        if t > WINDOW_TOP || b < WINDOW_BOTTOM {
            return Err(out.values);
        }
        top = t;
        let s_k = out.scale[k - 1] + d;
        out.scale.push(s_k);
        out.step.push(c);
        if tol >= 0.0
            && k < k_max
            && is_stationary(
                g,
                prev,
                cur,
                s_k + k as i64 * rw.q,
                goal,
                tol,
                &|s| is_needed(s, k + 1),
                &mut hint,
            )
        {
            out.stationary_at = Some(k);
            out.last = k;
            break;
        }
    }
    Ok(out)
}

/// The per-node inputs of one forward step over a run of nodes.
struct ForwardNodes<'a> {
    /// Successor values of the step's policy.
    x: &'a [f64],
    mu: &'a [f64],
    counted_node: &'a [bool],
    first: &'a [u32],
    /// Values of the next step's policy, to turn the new mass into messages.
    next_row: &'a [f64],
    reach: u32,
    counted: bool,
    next_c: f64,
    /// Whether the next step's policy row is the row `x` (the policy is not stationary
    /// yet): then `h = D μ c / x' = sum · μ c`, without the division.
    same_row: bool,
}

impl ForwardNodes<'_> {
    /// `D = x · sum(i)` for each node reachable by now, its visitation, and its message
    /// `h = D μ c / x'` for the next step; `rout`, when not empty, gets every `D`.
    #[inline(always)]
    fn run(&self, hout: &mut [f64], vout: &mut [f64], rout: &mut [f64], sum: impl Fn(usize) -> f64) {
        let len = hout.len();
        let vout = &mut vout[..len];
        for i in 0..len {
            if self.first[i] > self.reach {
                continue;
            }
            let sum = sum(i);
            let mut d = self.x[i] * sum;
            if d < TINY {
                d = 0.0;
            }
            if self.counted && self.counted_node[i] {
                vout[i] += d;
            }
            if let Some(r) = rout.get_mut(i) {
                *r = d;
            }
            let h = if self.same_row {
                sum * self.mu[i] * self.next_c
            } else {
                d * self.mu[i] * self.next_c / self.next_row[i]
            };
            hout[i] = if h < TINY || d == 0.0 { 0.0 } else { h };
        }
    }
}

impl ForwardNodes<'_> {
    /// [`Self::run`] for precomputed sums and nothing recorded, without branches (the loop
    /// vectorises). Nodes not reached yet get the same zeros as there: their sums are zero.
    /// `counted_w` is 1 for a counted node, else 0.
    #[inline(always)]
    fn run_sums(&self, hout: &mut [f64], vout: &mut [f64], counted_w: &[f64], sums: &[f64]) {
        let len = hout.len();
        let (vout, counted_w, sums) = (&mut vout[..len], &counted_w[..len], &sums[..len]);
        let (x, mu, next_row) = (&self.x[..len], &self.mu[..len], &self.next_row[..len]);
        let counted = if self.counted { 1.0 } else { 0.0 };
        if self.same_row {
            for i in 0..len {
                let d = x[i] * sums[i];
                let d = if d < TINY { 0.0 } else { d };
                vout[i] += d * (counted * counted_w[i]);
                let h = sums[i] * mu[i] * self.next_c;
                hout[i] = if h < TINY || d == 0.0 { 0.0 } else { h };
            }
        } else {
            for i in 0..len {
                let d = x[i] * sums[i];
                let d = if d < TINY { 0.0 } else { d };
                vout[i] += d * (counted * counted_w[i]);
                let h = d * mu[i] * self.next_c / next_row[i];
                hout[i] = if h < TINY { 0.0 } else { h };
            }
        }
    }
}

/// What one forward pass needs besides the rewards.
pub(crate) struct ForwardSpec<'a> {
    pub(crate) graph: &'a Graph,
    pub(crate) live: &'a [bool],
    pub(crate) goal: Option<usize>,
    pub(crate) counts_final: bool,
    pub(crate) per_slot: bool,
}

/// The forward pass of one start group: adds its visitation to `acc` and, with `record`,
/// every `D_t` (one entry per node, the sink last).
pub(crate) fn forward(
    spec: &ForwardSpec<'_>,
    rw: &PlainRewards,
    back: &PlainBackward,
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
    let counts = |t: usize| t < h || spec.counts_final;
    let counted_node: Vec<bool> = (0..n).map(|s| spec.live[s] && Some(s) != goal).collect();
    let counted_w: Vec<f64> = counted_node.iter().map(|&c| f64::from(u8::from(c))).collect();
    let reach_at: Vec<u32> = match dist {
        Some(d) => d.to_vec(),
        None => vec![0; n],
    };
    // `u_k(s) = μ̂(s) c_k / x_k(s)` turns mass into the `h` that the policy with k steps to
    // go spreads: `h = D u`
    let factor = |s: usize, k: usize| -> f64 {
        let kk = back.policy_row(k);
        rw.mu[s] * back.step[kk] / back.at(kk)[s]
    };
    let mut mass = vec![0.0; n];
    for &(s, weight) in &start.starts {
        mass[s] += weight;
    }
    let mut vis = vec![0.0; n];
    let mut hs = vec![0.0; stride(n)];
    let mut next_hs = vec![0.0; stride(n)];
    for s in 0..n {
        if counts(0) && counted_node[s] {
            vis[s] += mass[s];
        }
        if mass[s] != 0.0 && h > 0 && Some(s) != goal {
            hs[s] = mass[s] * factor(s, h);
        }
    }
    let mut goal_mass = goal.map_or(0.0, |gl| mass[gl]);
    if let Some(rec) = record.as_deref_mut() {
        rec.push(mass.clone());
    }
    let mut row: Vec<f64> = Vec::new();
    for t in 0..h {
        let k = h - t;
        let kk = back.policy_row(k);
        // successors' values of the policy with k steps to go
        let x_next = back.at(kk - 1);
        if let (true, Some(slots)) = (spec.per_slot, acc.slots.as_mut()) {
            for s in 0..n {
                if hs[s] == 0.0 || !spec.live[s] {
                    continue;
                }
                for e in g.edges(s) {
                    let slot = g.edge_slot[e];
                    if slot != NO_ACTION {
                        // h (w x') with w x' ≤ z: no intermediate leaves the range
                        slots[slot as usize] += hs[s] * (rw.out[e].w * x_next[g.edge_next[e] as usize]);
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
        // the factor for the policy of the next step (k − 1 steps to go); after the last
        // step none is needed (any row with a zero factor then)
        let next_k = k - 1;
        let (next_row, next_c, same_row) = if next_k >= 1 {
            let r = back.policy_row(next_k);
            (back.at(r), back.step[r], r == kk - 1)
        } else {
            (x_next, 0.0, true)
        };
        let hs_ref = &hs;
        let sweep = |base: usize, hout: &mut [f64], vout: &mut [f64], rout: &mut [f64]| {
            let len = hout.len();
            let nodes = ForwardNodes {
                x: &x_next[base..base + len],
                mu: &rw.mu[base..base + len],
                counted_node: &counted_node[base..base + len],
                first: &reach_at[base..base + len],
                next_row: &next_row[base..base + len],
                reach,
                counted,
                next_c,
                same_row,
            };
            macro_rules! dense_rows {
                ($rows:expr) => {{
                    let rows = &$rows[base..base + len];
                    nodes.run(hout, vout, rout, |i| dense_sum(&rows[i], hs_ref))
                }};
            }
            match (&rw.stencil_inc, &rw.dense_inc) {
                (Some(st), _) => {
                    let mut sums = [0.0; BLOCK];
                    for (j, run) in hout.chunks_mut(BLOCK).enumerate() {
                        let (at, l) = (j * BLOCK, run.len());
                        let sums = &mut sums[..l];
                        st.sum(base + at, sums, hs_ref);
                        let part = ForwardNodes {
                            x: &nodes.x[at..at + l],
                            mu: &nodes.mu[at..at + l],
                            counted_node: &nodes.counted_node[at..at + l],
                            first: &nodes.first[at..at + l],
                            next_row: &nodes.next_row[at..at + l],
                            ..nodes
                        };
                        if rout.is_empty() {
                            part.run_sums(run, &mut vout[at..at + l], &counted_w[base + at..base + at + l], sums);
                        } else {
                            part.run(run, &mut vout[at..at + l], &mut rout[at..at + l], |i| sums[i]);
                        }
                    }
                }
                (None, Some(dense)) => with_width!(dense, dense_rows),
                (None, None) => {
                    let ends = &g.pred_start[base..=base + len];
                    nodes.run(hout, vout, rout, |i| {
                        plain_sum(&rw.inc[ends[i] as usize..ends[i + 1] as usize], hs_ref)
                    })
                }
            }
        };
        super::sweep_nodes(
            parallel,
            n,
            &mut next_hs,
            &mut vis,
            recording.then_some(row.as_mut_slice()),
            sweep,
        );
        if let Some(gl) = goal {
            // the goal keeps its mass and passes none on
            let arriving = x_next[gl] * plain_sum(links_of(&rw.inc, &g.pred_start[gl..=gl + 1]), &hs);
            goal_mass += arriving;
            next_hs[gl] = 0.0;
            if recording {
                row[gl] = goal_mass;
            }
        }
        std::mem::swap(&mut hs, &mut next_hs);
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
    use crate::kernel::extended::links;
    use crate::kernel::reference::{check_values, lattice, log_space};
    use hirl_mdp::StateId;

    /// The graph of `grid`, its fixed nodes and the plain kernel's rewards for state
    /// rewards `r` (`None` when they do not fit the window).
    fn setup(grid: &Grid8, r: &[f64]) -> (Graph, Vec<bool>, Option<PlainRewards>) {
        let (g, fixed, best) = lattice(grid, r);
        let (out, inc) = links(&g, &g.edge_mult);
        let rw = PlainRewards::new(&g, &fixed, &best, out, inc, None);
        (g, fixed, rw)
    }

    #[test]
    fn a_reward_too_far_below_the_best_is_left_to_the_extended_kernel() {
        // μ̂ = e^{r − q ln 2} must be at least 2^-900 (623.8 nats below the top)
        let grid = Grid8::new(3, 3).unwrap();
        for (low, fits) in [(-600.0, true), (-620.0, true), (-630.0, false), (-700.0, false)] {
            let mut r = vec![0.0; 9];
            r[4] = low;
            assert_eq!(setup(&grid, &r).2.is_some(), fits, "{low} nats");
        }
        // the fixed nodes (the sink at least) have μ̂ = 2^-q: a best reward of 620 nats
        // fits, one of 630 does not
        let (_, _, rw) = setup(&grid, &[620.0; 9]);
        assert_eq!(rw.unwrap().q, (620.0 / std::f64::consts::LN_2).ceil() as i64);
        assert!(setup(&grid, &[630.0; 9]).2.is_none());
    }

    #[test]
    fn values_of_a_lattice_and_of_a_goal_are_those_of_the_log_space_recursion() {
        // 20 × 20 cells: two runs of stencil sums per row of values
        let grid = Grid8::new(20, 20).unwrap().with_terminal(StateId(399)).unwrap();
        let r: Vec<f64> = (0..400).map(|s| -0.3 - 0.05 * (s % 11) as f64).collect();
        let (g, fixed, rw) = setup(&grid, &r);
        let rw = rw.unwrap();
        assert!(rw.stencil_out.is_some());
        for goal in [None, Some(210)] {
            let k_max = 30;
            let back = backward(&g, &rw, &fixed, goal, k_max, -1.0, None, Vec::new()).unwrap();
            assert_eq!((back.last, back.stationary_at), (k_max, None));
            let want = log_space(&g, &fixed, goal, &r, k_max);
            check_values(|k, s| back.value(k, s), &want, 400, &format!("{goal:?}, "));
        }
    }

    #[test]
    fn values_spread_over_hundreds_of_nats_stay_in_the_window() {
        // the largest value of each step is brought near 2^600, so a step's values may
        // span about 1 500 binary orders (1 040 nats): a cell 500 nats below its
        // neighbours, and cells falling about 98 nats a step below the sink (the largest,
        // the odd node out of its run) for eight steps, 1 130 binary orders, still fit
        type Case = (usize, usize, fn(usize) -> f64, usize);
        let cases: [Case; 2] = [(3, 3, |s| if s == 4 { -500.0 } else { 0.0 }, 6), (3, 2, |_| -100.0, 8)];
        for (w, h, reward, k_max) in cases {
            let grid = Grid8::new(w, h).unwrap();
            let r: Vec<f64> = (0..w * h).map(reward).collect();
            let (g, fixed, rw) = setup(&grid, &r);
            let rw = rw.unwrap();
            assert!(rw.stencil_out.is_some());
            let back = backward(&g, &rw, &fixed, None, k_max, -1.0, None, Vec::new())
                .unwrap_or_else(|_| panic!("{w} × {h}: left the window"));
            let want = log_space(&g, &fixed, None, &r, k_max);
            check_values(|k, s| back.value(k, s), &want, w * h, &format!("{w} × {h}, "));
        }
    }

    #[test]
    fn a_value_that_falls_below_the_window_gives_the_pass_up() {
        // cells 620 nats below the one rewarded corner: after one step those far from it
        // are about 2^-294 while the corner is near 2^600; after two, a cell whose
        // neighbours are all far falls to about 2^-1188, below the window
        let grid = Grid8::new(3, 3).unwrap();
        let r: Vec<f64> = (0..9).map(|s| if s == 8 { 0.0 } else { -620.0 }).collect();
        let (g, fixed, rw) = setup(&grid, &r);
        let rw = rw.unwrap();
        let one = backward(&g, &rw, &fixed, None, 1, -1.0, None, Vec::new()).unwrap();
        assert!((one.value(1, 0) - (-620.0 + 8f64.ln())).abs() < 1e-9);
        assert!(backward(&g, &rw, &fixed, None, 2, -1.0, None, Vec::new()).is_err());
        // the largest value overflowing is refused too: every reward far below zero makes
        // the fixed nodes' μ̂ = 2^-q large, and μ̂ times a sum near 2^600 overflows
        let (g, fixed, rw) = setup(&grid, &[-450.0; 9]);
        assert!(backward(&g, &rw.unwrap(), &fixed, None, 2, -1.0, None, Vec::new()).is_err());
    }

    #[test]
    fn stationarity_asks_every_edge_for_the_same_increment_within_its_tolerance() {
        // a 3 × 3 grid without terminal cells; the sink (node 9) links only to itself
        let (g, _, _) = setup(&Grid8::new(3, 3).unwrap(), &[0.0; 9]);
        let all = |_: usize| true;
        let mut hint = 0;
        let prev: Vec<f64> = (0..10).map(|s: i32| 2f64.powi(-s)).collect();
        let cur: Vec<f64> = prev.iter().map(|p| p * 0.25).collect();
        assert!(
            is_stationary(&g, &prev, &cur, 0, None, 1e-15, &all, &mut hint),
            "one shift for all"
        );
        // the tolerance is tol · (1 + |V|), |V| taken from the binary exponent of the stored
        // value and the scale, within ln 2 above: at V ≈ 0 a relative offset of
        // 1.5 tol agrees and 1.8 tol does not; at V ≈ 1000 nats 900 tol agrees, 1100 do not
        let tol = 1e-6;
        let ones = vec![1.0; 10];
        let halves = vec![0.5; 10];
        for (scale, offset, agrees) in [
            (1, 1.5, true),
            (1, 1.8, false),
            (1443, 900.0, true),
            (1443, 1100.0, false),
            (-1441, 900.0, true),
            (-1441, 1100.0, false),
        ] {
            let mut c = halves.clone();
            c[4] *= 1.0 + offset * tol;
            let mut hint = 0;
            assert_eq!(
                is_stationary(&g, &ones, &c, scale, None, tol, &all, &mut hint),
                agrees,
                "scale {scale}, offset {offset} tol"
            );
        }
        // the goal's own increment is not asked, nor are cells not checked
        let mut off = halves.clone();
        off[8] *= 1.1;
        let only_goal = |s: usize| s == 8;
        assert!(is_stationary(&g, &ones, &off, 1, Some(8), tol, &only_goal, &mut hint));
        assert!(!is_stationary(&g, &ones, &off, 1, None, tol, &only_goal, &mut hint));
        assert!(is_stationary(&g, &ones, &off, 1, None, tol, &|s| s == 9, &mut hint));
        // the search starts at the hint and leaves it at the first cell that disagrees
        let mut hint = 0;
        assert!(!is_stationary(&g, &ones, &off, 1, None, tol, &all, &mut hint));
        assert_eq!(hint, 4, "cells 0 to 3 do not link to cell 8");
        let mut hint = 6;
        assert!(!is_stationary(&g, &ones, &off, 1, None, tol, &all, &mut hint));
        assert_eq!(hint, 7);
    }
}
