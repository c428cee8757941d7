//! The log-space kernel: any dynamics, any discount.
//!
//! ```text
//! Q_k(s,a) = r(s,a) + γ Σ_{s' not done} P(s'|s,a) V_{k−1}(s'),   V_k(s) = log Σ_a exp Q_k(s,a),
//! π_k(a|s) = exp(Q_k(s,a) − V_k(s)),
//! D_{t+1}(s') = Σ_{s,a} D_t(s) π_{h−t}(a|s) P(s'|s,a),
//! ```
//!
//! with `V = 0` in terminal states and the goal, whose mass stays put; mass that leaves
//! through a `done` outcome goes to the sink (the ended episodes).

use super::{Accumulator, Start, log_sum_exp};
use crate::dynamics::Dynamics;

/// Rewards of one weight vector per action slot, and per state for a rewarded final
/// state.
#[derive(Debug, Clone)]
pub(crate) struct LogRewards {
    pub(crate) slot: Vec<f64>,
    pub(crate) final_value: Option<Vec<f64>>,
}

/// The values `V_k` for `k = 0..=k_max`, state-major per `k`.
#[derive(Debug, Clone, Default)]
pub(crate) struct LogBackward {
    pub(crate) n_states: usize,
    pub(crate) values: Vec<f64>,
    pub(crate) stationary_at: Option<usize>,
}

impl LogBackward {
    #[inline]
    pub(crate) fn at(&self, k: usize) -> &[f64] {
        &self.values[k * self.n_states..(k + 1) * self.n_states]
    }

    /// `V_k(s)`.
    pub(crate) fn value(&self, k: usize, s: usize) -> f64 {
        self.at(k)[s]
    }
}

/// `Q_k(s, a)` of action slot `slot` from `V_{k−1}`.
#[inline]
pub(crate) fn q_value(d: &Dynamics, rw: &LogRewards, gamma: f64, prev: &[f64], slot: usize) -> f64 {
    let sink = d.n_states as u32;
    let mut cont = 0.0;
    for j in d.outcomes(slot) {
        let next = d.row_next[j];
        if next != sink {
            cont += d.row_prob[j] * prev[next as usize];
        }
    }
    rw.slot[slot] + gamma * cont
}

/// Whether `s` keeps value 0 and its mass (terminal, or the group's goal).
#[inline]
fn is_fixed(d: &Dynamics, goal: Option<usize>, s: usize) -> bool {
    d.terminal[s] || Some(s) == goal
}

fn is_stationary(d: &Dynamics, prev: &[f64], cur: &[f64], goal: Option<usize>, tol: f64, hint: &mut usize) -> bool {
    let n = d.n_states;
    let sink = n as u32;
    for i in 0..n {
        let s = (*hint + i) % n;
        if is_fixed(d, goal, s) {
            continue;
        }
        let ds = cur[s] - prev[s];
        for k in d.slots(s) {
            for j in d.outcomes(k) {
                let t = d.row_next[j];
                let dt = if t == sink || is_fixed(d, goal, t as usize) {
                    0.0
                } else {
                    cur[t as usize] - prev[t as usize]
                };
                if !super::increments_agree(ds, dt, cur[s], tol) {
                    *hint = s;
                    return false;
                }
            }
        }
    }
    true
}

/// The backward pass of one group.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    d: &Dynamics,
    rw: &LogRewards,
    gamma: f64,
    goal: Option<usize>,
    k_max: usize,
    tol: f64,
    mut buffer: Vec<f64>,
) -> LogBackward {
    let n = d.n_states;
    // rows 1..=k_max are all written below; only row 0 needs its values
    buffer.resize((k_max + 1) * n, 0.0);
    buffer.truncate((k_max + 1) * n);
    for s in 0..n {
        buffer[s] = match &rw.final_value {
            Some(fv) if !is_fixed(d, goal, s) => fv[s],
            _ => 0.0,
        };
    }
    let mut out = LogBackward {
        n_states: n,
        values: buffer,
        stationary_at: None,
    };
    let mut q = Vec::with_capacity(d.n_actions);
    let mut hint = 0;
    let mut increment: Vec<f64> = Vec::new();
    for k in 1..=k_max {
        let (done, rest) = out.values.split_at_mut(k * n);
        let prev = &done[(k - 1) * n..];
        let cur = &mut rest[..n];
        if !increment.is_empty() {
            for ((c, p), inc) in cur.iter_mut().zip(prev).zip(increment.iter_mut()) {
                *inc *= gamma;
                *c = p + *inc;
            }
            continue;
        }
        for s in 0..n {
            if is_fixed(d, goal, s) {
                cur[s] = 0.0;
                continue;
            }
            q.clear();
            q.extend(d.slots(s).map(|slot| q_value(d, rw, gamma, prev, slot)));
            cur[s] = log_sum_exp(&q);
        }
        if tol >= 0.0 && k < k_max && is_stationary(d, prev, cur, goal, tol, &mut hint) {
            out.stationary_at = Some(k);
            increment = cur.iter().zip(prev).map(|(c, p)| c - p).collect();
        }
    }
    out
}

/// What one forward pass needs besides the rewards.
pub(crate) struct ForwardSpec<'a> {
    pub(crate) dynamics: &'a Dynamics,
    pub(crate) gamma: f64,
    pub(crate) goal: Option<usize>,
    pub(crate) counts_final: bool,
    pub(crate) per_slot: bool,
}

/// The forward pass of one start group over `back`; with `record`, every `D_t` (one entry
/// per state and the ended mass last).
pub(crate) fn forward(
    spec: &ForwardSpec<'_>,
    rw: &LogRewards,
    back: &LogBackward,
    start: &Start,
    acc: &mut Accumulator,
    mut record: Option<&mut Vec<Vec<f64>>>,
) {
    let d = spec.dynamics;
    let n = d.n_states;
    let sink = n as u32;
    let h = start.horizon;
    let goal = spec.goal;
    let mut dist = vec![0.0; n];
    let mut next = vec![0.0; n];
    let mut ended = 0.0;
    for &(s, w) in &start.starts {
        dist[s] += w;
    }
    let mut discount = 1.0;
    for t in 0..=h {
        let k = h - t;
        if let Some(rec) = record.as_deref_mut() {
            let mut row = dist.clone();
            row.push(ended);
            rec.push(row);
        }
        if t < h || spec.counts_final {
            for s in 0..n {
                if dist[s] > 0.0 && !is_fixed(d, goal, s) {
                    acc.visitation[s] += discount * dist[s];
                }
            }
        }
        if t == h {
            break;
        }
        let prev = back.at(k - 1);
        let v = back.at(k);
        next.iter_mut().for_each(|x| *x = 0.0);
        for s in 0..n {
            let mass = dist[s];
            if mass == 0.0 {
                continue;
            }
            if is_fixed(d, goal, s) {
                next[s] += mass;
                continue;
            }
            for slot in d.slots(s) {
                let p = (q_value(d, rw, spec.gamma, prev, slot) - v[s]).exp();
                let m = mass * p;
                if let (true, Some(slots)) = (spec.per_slot, acc.slots.as_mut()) {
                    slots[slot] += discount * m;
                }
                for j in d.outcomes(slot) {
                    let x = m * d.row_prob[j];
                    if d.row_next[j] == sink {
                        ended += x;
                    } else {
                        next[d.row_next[j] as usize] += x;
                    }
                }
            }
        }
        std::mem::swap(&mut dist, &mut next);
        discount *= spec.gamma;
    }
}
