//! The Markov chain a policy induces on a model, with self-loops taken out: the sparse
//! matrix every count-metric computation multiplies by, and the sampler of paths.

use crate::error::{Result, SubgoalError};
use hirl_mdp::{Mdp, Policy, StateId};
use rand::{Rng, RngExt};

/// What a self-loop (an outcome that leaves the state unchanged: a move into a wall, a
/// failed stair step, an action that cannot act) does to a path.
///
/// Equations 3–4 of the subgoal paper sum over predecessors `s' ≠ s`, so that "self loops
/// are not counted". Read literally, the probability of staying is simply left out of
/// the product, and a path that stays *ends* there; read as "a stay is not a step of
/// the path", the stays are skipped and the path goes on to the next state it actually
/// moves to (the jump chain, `P(s'|s) / (1 − P(s|s))`). Both are offered; the second is
/// the default because in slippery worlds (half the moves of the three-rooms world fail
/// against a wall or a stair) the first makes the count of a state depend on how often
/// its neighbours bump into walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SelfLoops {
    /// Stays are skipped: the next state of a path is the next state it moves to.
    #[default]
    Skip,
    /// Stays are dropped from the sums (eq. 3–4 literally): a path that stays ends.
    Drop,
}

/// One outcome of the chain: the next state, its probability, and whether the path ends
/// on arrival (a `done` transition or a terminal state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainEdge {
    /// The state moved to (never the source state).
    pub next: StateId,
    /// Its probability.
    pub prob: f64,
    /// Whether the path ends on arrival.
    pub ends: bool,
}

/// The chain `K(s'|s) = Σ_a π(a|s) P(s'|s,a)` for `s' ≠ s`, with self-loops treated as
/// [`SelfLoops`] says, stored by source (for sampling) and by target (for the
/// count-metric products).
///
/// For every non-terminal state the outgoing probabilities and [`PolicyChain::end`] (the
/// probability that a path ends there without moving: a dropped or terminating stay)
/// sum to one; a state whose policy only ever stays (a trap) has no outgoing edges and
/// ends every path.
#[derive(Debug, Clone)]
pub struct PolicyChain {
    n_states: usize,
    out_start: Vec<usize>,
    out: Vec<ChainEdge>,
    end: Vec<f64>,
    /// Incoming edges by target: `(source, probability, path continues)`.
    in_start: Vec<usize>,
    inc: Vec<(u32, f64, bool)>,
    starts: Vec<StateId>,
}

impl PolicyChain {
    /// The chain of `policy` on `model`.
    ///
    /// # Errors
    /// Whatever [`Policy::check`] finds wrong with the policy.
    ///
    /// # Complexity
    /// O(number of transitions the policy can take, times their log).
    pub fn new<M: Mdp + ?Sized, P: Policy>(model: &M, policy: &P, self_loops: SelfLoops) -> Result<Self> {
        policy.check(model)?;
        let n = model.n_states();
        let mut out_start = Vec::with_capacity(n + 1);
        let mut out = Vec::new();
        let mut end = vec![0.0; n];
        let mut starts = Vec::new();
        let mut row: Vec<(StateId, bool, f64)> = Vec::new();
        out_start.push(0);
        for s in StateId::all(n) {
            if model.is_terminal(s) {
                out_start.push(out.len());
                continue;
            }
            starts.push(s);
            row.clear();
            let mut killed = 0.0;
            policy.for_each_action(s, |a, pa| {
                for t in model.transitions(s, a) {
                    let w = pa * t.prob;
                    if w <= 0.0 {
                        continue;
                    }
                    if t.next == s {
                        // a skipped stay is left out and the rest renormalised; a dropped or
                        // terminating one ends the path
                        if self_loops == SelfLoops::Drop || t.done {
                            killed += w;
                        }
                    } else {
                        row.push((t.next, t.done || model.is_terminal(t.next), w));
                    }
                }
            });
            row.sort_by_key(|&(next, ends, _)| (next, ends));
            let moving: f64 = row.iter().map(|r| r.2).sum();
            // renormalise by what is left after the skipped stays, computed as a sum of
            // the parts rather than as 1 − P(stay)
            let total = moving + killed;
            if total <= 0.0 {
                end[s.index()] = 1.0;
            } else {
                end[s.index()] = killed / total;
                let mut i = 0;
                while i < row.len() {
                    let (next, ends, mut w) = row[i];
                    i += 1;
                    while i < row.len() && row[i].0 == next && row[i].1 == ends {
                        w += row[i].2;
                        i += 1;
                    }
                    out.push(ChainEdge {
                        next,
                        prob: w / total,
                        ends,
                    });
                }
            }
            out_start.push(out.len());
        }
        // the transpose, for products gathered by target
        let mut counts = vec![0usize; n + 1];
        for e in &out {
            counts[e.next.index() + 1] += 1;
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let in_start = counts.clone();
        let mut fill = counts;
        let mut inc = vec![(0u32, 0.0, false); out.len()];
        for s in 0..n {
            for e in &out[out_start[s]..out_start[s + 1]] {
                let slot = &mut fill[e.next.index()];
                inc[*slot] = (s as u32, e.prob, !e.ends);
                *slot += 1;
            }
        }
        Ok(Self {
            n_states: n,
            out_start,
            out,
            end,
            in_start,
            inc,
            starts,
        })
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// The outcomes from `s`, in increasing next-state order (empty for terminal states
    /// and traps).
    ///
    /// # Panics
    /// If `s` is out of range.
    #[inline]
    pub fn edges(&self, s: StateId) -> &[ChainEdge] {
        &self.out[self.out_start[s.index()]..self.out_start[s.index() + 1]]
    }

    /// Probability that a path in `s` ends there without moving (0 for terminal states,
    /// whose paths end on arrival).
    ///
    /// # Panics
    /// If `s` is out of range.
    #[inline]
    pub fn end(&self, s: StateId) -> f64 {
        self.end[s.index()]
    }

    /// The non-terminal states, where paths start.
    pub fn starts(&self) -> &[StateId] {
        &self.starts
    }

    /// Number of stored edges.
    pub fn n_edges(&self) -> usize {
        self.out.len()
    }

    /// Incoming edges of `t`: `(source, probability, whether the path continues from t)`.
    #[inline]
    pub(crate) fn incoming(&self, t: usize) -> &[(u32, f64, bool)] {
        &self.inc[self.in_start[t]..self.in_start[t + 1]]
    }

    /// Draws where a path in `s` goes: `Some(edge)` or `None` when it ends there.
    pub fn step(&self, s: StateId, rng: &mut impl Rng) -> Option<ChainEdge> {
        let edges = self.edges(s);
        if edges.is_empty() {
            return None;
        }
        let mut u: f64 = rng.random();
        let end = self.end[s.index()];
        if end > 0.0 {
            if u < end {
                return None;
            }
            u -= end;
        }
        for e in edges {
            if u < e.prob {
                return Some(*e);
            }
            u -= e.prob;
        }
        // rounding can leave u just above the last probability
        edges.last().copied()
    }

    /// A path from `start` of at most `max_steps` moves: `s_0 = start, s_1, …`, no two
    /// neighbours equal. It stops on a terminal state, a `done` transition, a dropped
    /// stay or a trap.
    pub fn sample_path(&self, start: StateId, max_steps: usize, rng: &mut impl Rng) -> Vec<StateId> {
        let mut path = vec![start];
        let mut s = start;
        for _ in 0..max_steps {
            match self.step(s, rng) {
                Some(e) => {
                    path.push(e.next);
                    if e.ends {
                        break;
                    }
                    s = e.next;
                }
                None => break,
            }
        }
        path
    }

    /// A start state drawn uniformly from the non-terminal states.
    ///
    /// # Errors
    /// [`SubgoalError::NoStartState`] when every state is terminal.
    pub fn random_start(&self, rng: &mut impl Rng) -> Result<StateId> {
        if self.starts.is_empty() {
            return Err(SubgoalError::NoStartState);
        }
        Ok(self.starts[rng.random_range(0..self.starts.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::{ActionId, DeterministicPolicy, FiniteMdp, rng_stream};

    /// 0 → 1 with 0.5, stays with 0.3, ends (done) with 0.2 at 2; 1 stays for ever; 2 terminal
    fn model() -> FiniteMdp {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 0.5, 0.0)
            .transition(0, 0, 0, 0.3, 0.0)
            .transition_done(0, 0, 2, 0.2, 0.0, true)
            .transition(1, 0, 1, 1.0, 0.0)
            .terminal(2)
            .initial_state(0);
        b.build().unwrap()
    }

    #[test]
    fn skipped_stays_renormalise_and_dropped_stays_end_paths() {
        let m = model();
        let pi = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), None]);
        let skip = PolicyChain::new(&m, &pi, SelfLoops::Skip).unwrap();
        let e = skip.edges(StateId(0));
        assert_eq!(e.len(), 2);
        assert!((e[0].prob - 0.5 / 0.7).abs() < 1e-15 && !e[0].ends);
        assert!((e[1].prob - 0.2 / 0.7).abs() < 1e-15 && e[1].ends);
        assert_eq!(skip.end(StateId(0)), 0.0);
        // state 1 is a trap: no edges, every path ends
        assert!(skip.edges(StateId(1)).is_empty());
        assert_eq!(skip.end(StateId(1)), 1.0);
        assert_eq!(skip.starts(), &[StateId(0), StateId(1)]);
        assert_eq!(skip.n_edges(), 2);
        let drop = PolicyChain::new(&m, &pi, SelfLoops::Drop).unwrap();
        assert!((drop.edges(StateId(0))[0].prob - 0.5).abs() < 1e-15);
        assert!((drop.end(StateId(0)) - 0.3).abs() < 1e-15);
        assert_eq!(drop.n_edges(), 2);
        // the transpose holds the same edges
        assert_eq!(drop.incoming(1), &[(0, 0.5, true)]);
        assert_eq!(drop.incoming(2), &[(0, 0.2, false)]);
        // paths never repeat a state in place
        let mut rng = rng_stream(1, 0);
        for _ in 0..100 {
            let p = skip.sample_path(StateId(0), 10, &mut rng);
            assert!(p.windows(2).all(|w| w[0] != w[1]));
            assert_eq!(p.len(), 2);
        }
    }
}
