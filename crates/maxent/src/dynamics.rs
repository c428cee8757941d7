//! The model compiled once into flat tables: available actions and their outcomes, and,
//! for deterministic dynamics, the successor graph the fast kernel runs on.

use crate::features::FeatureKind;
use crate::kernel::stencil::Shape;
use hirl_mdp::{ActionId, Mdp, StateId};

/// Outcomes of probability at most this are dropped; a single outcome within this of 1
/// counts as certain.
const PROB_EPS: f64 = 1e-12;

/// Marks an edge that is not an action (the self-loop of a terminal state or the sink, or
/// padding).
pub(crate) const NO_ACTION: u32 = u32::MAX;
/// Marks a predecessor entry that is padding.
pub(crate) const NO_EDGE: u32 = u32::MAX;

/// The dynamics of a model as flat arrays. States are `0..n_states`; index `n_states` is
/// the *sink* that a `done` transition leads to (the episode has ended).
#[derive(Debug, Clone)]
pub(crate) struct Dynamics {
    pub(crate) n_states: usize,
    pub(crate) n_actions: usize,
    pub(crate) terminal: Vec<bool>,
    /// Available actions of state `s`: `act_start[s]..act_start[s + 1]` into `act_id`.
    pub(crate) act_start: Vec<u32>,
    pub(crate) act_id: Vec<u32>,
    /// Outcomes of available action `k`: `row_start[k]..row_start[k + 1]`.
    pub(crate) row_start: Vec<u32>,
    /// Successor, or `n_states` (the sink) for a `done` outcome.
    pub(crate) row_next: Vec<u32>,
    /// The state a `done` outcome names (its successor is the sink), else the successor.
    pub(crate) row_named: Vec<u32>,
    pub(crate) row_prob: Vec<f64>,
    /// Every available action has one certain outcome.
    pub(crate) deterministic: bool,
    /// Some outcome ends the episode.
    pub(crate) has_done: bool,
}

impl Dynamics {
    /// Compiles `model`. Outcomes to the same successor are merged, outcomes of
    /// probability ≤ 1e-12 dropped.
    pub(crate) fn compile<M: Mdp + ?Sized>(model: &M) -> Self {
        let (n, n_actions) = (model.n_states(), model.n_actions());
        let sink = n as u32;
        let mut d = Dynamics {
            n_states: n,
            n_actions,
            terminal: Vec::with_capacity(n),
            act_start: Vec::with_capacity(n + 1),
            act_id: Vec::new(),
            row_start: vec![0],
            row_next: Vec::new(),
            row_named: Vec::new(),
            row_prob: Vec::new(),
            deterministic: true,
            has_done: false,
        };
        let mut outcomes: Vec<(u32, u32, f64)> = Vec::new();
        d.act_start.push(0);
        for s in StateId::all(n) {
            let terminal = model.is_terminal(s);
            d.terminal.push(terminal);
            if !terminal {
                for a in model.actions(s) {
                    outcomes.clear();
                    for t in model.transitions(s, a) {
                        if t.prob <= PROB_EPS {
                            continue;
                        }
                        let next = if t.done { sink } else { t.next.0 };
                        match outcomes.iter_mut().find(|o| o.0 == next && o.1 == t.next.0) {
                            Some(o) => o.2 += t.prob,
                            None => outcomes.push((next, t.next.0, t.prob)),
                        }
                        d.has_done |= t.done;
                    }
                    outcomes.sort_by_key(|o| (o.0, o.1));
                    if outcomes.len() != 1 || (outcomes[0].2 - 1.0).abs() > PROB_EPS {
                        d.deterministic = false;
                    }
                    d.act_id.push(a.0);
                    for &(next, named, p) in &outcomes {
                        d.row_next.push(next);
                        d.row_named.push(named);
                        d.row_prob.push(p);
                    }
                    d.row_start.push(d.row_next.len() as u32);
                }
            }
            d.act_start.push(d.act_id.len() as u32);
        }
        d
    }

    /// The available-action slots of `s`.
    #[inline]
    pub(crate) fn slots(&self, s: usize) -> std::ops::Range<usize> {
        self.act_start[s] as usize..self.act_start[s + 1] as usize
    }

    /// The outcomes of action slot `k`.
    #[inline]
    pub(crate) fn outcomes(&self, k: usize) -> std::ops::Range<usize> {
        self.row_start[k] as usize..self.row_start[k + 1] as usize
    }

    /// The slot of action `a` in state `s`, if available.
    pub(crate) fn slot_of(&self, s: usize, a: ActionId) -> Option<usize> {
        self.slots(s).find(|&k| self.act_id[k] == a.0)
    }

    /// Whether every available action of non-terminal `s` stays in `s` for sure (and does
    /// not end the episode).
    pub(crate) fn is_self_absorbing(&self, s: usize) -> bool {
        !self.terminal[s]
            && self
                .slots(s)
                .all(|k| self.outcomes(k).all(|j| self.row_next[j] == s as u32))
    }
}

/// The successor graph of deterministic dynamics, for the fast kernel: one entry per
/// state `0..=n_states` (the sink last). Terminal states and the sink have a single
/// self-loop of weight 1 (value fixed at 0); with state features, actions of a state that
/// lead to the same successor are merged into one edge of weight = their number. Every
/// edge and predecessor list has an even length (padded with a self-loop of weight 0), so
/// that the kernels sum in pairs without a remainder.
#[derive(Debug, Clone)]
pub(crate) struct Graph {
    pub(crate) n_nodes: usize,
    pub(crate) edge_start: Vec<u32>,
    pub(crate) edge_next: Vec<u32>,
    /// Multiplicity (state features) or 1.
    pub(crate) edge_mult: Vec<f64>,
    /// The action slot of the edge ([`NO_ACTION`] for self-loops of fixed states); with
    /// merged edges, the first of them.
    pub(crate) edge_slot: Vec<u32>,
    /// Incoming edges of each node, in increasing (source, edge) order.
    pub(crate) pred_start: Vec<u32>,
    pub(crate) pred_src: Vec<u32>,
    pub(crate) pred_edge: Vec<u32>,
    /// The out-links and in-links in stencil form, when the graph is a lattice.
    pub(crate) out_shape: Option<Shape>,
    pub(crate) inc_shape: Option<Shape>,
}

impl Graph {
    /// The graph of deterministic `dynamics`.
    pub(crate) fn build(dynamics: &Dynamics, kind: FeatureKind) -> Self {
        let n = dynamics.n_states;
        let n_nodes = n + 1;
        let mut g = Graph {
            n_nodes,
            edge_start: Vec::with_capacity(n_nodes + 1),
            edge_next: Vec::new(),
            edge_mult: Vec::new(),
            edge_slot: Vec::new(),
            pred_start: Vec::new(),
            pred_src: Vec::new(),
            pred_edge: Vec::new(),
            out_shape: None,
            inc_shape: None,
        };
        g.edge_start.push(0);
        let mut row: Vec<(u32, u32)> = Vec::new();
        for s in 0..n_nodes {
            if s == n || dynamics.terminal[s] {
                g.edge_next.push(s as u32);
                g.edge_mult.push(1.0);
                g.edge_slot.push(NO_ACTION);
            } else {
                row.clear();
                for k in dynamics.slots(s) {
                    let next = dynamics.row_next[dynamics.row_start[k] as usize];
                    row.push((next, k as u32));
                }
                if kind == FeatureKind::State {
                    row.sort_by_key(|&(next, k)| (next, k));
                    let mut i = 0;
                    while i < row.len() {
                        let mut j = i;
                        while j < row.len() && row[j].0 == row[i].0 {
                            j += 1;
                        }
                        g.edge_next.push(row[i].0);
                        g.edge_mult.push((j - i) as f64);
                        g.edge_slot.push(row[i].1);
                        i = j;
                    }
                } else {
                    for &(next, k) in &row {
                        g.edge_next.push(next);
                        g.edge_mult.push(1.0);
                        g.edge_slot.push(k);
                    }
                }
            }
            if (g.edge_next.len() - *g.edge_start.last().unwrap_or(&0) as usize) % 2 == 1 {
                // pad to an even count with a self-loop of weight 0 (the kernels sum pairs)
                g.edge_next.push(s as u32);
                g.edge_mult.push(0.0);
                g.edge_slot.push(NO_ACTION);
            }
            g.edge_start.push(g.edge_next.len() as u32);
        }
        // incoming edges, by a counting sort on the target that keeps source order
        // (padding edges, of weight 0, are no one's predecessors)
        let mut count = vec![0u32; n_nodes + 1];
        for (&t, &m) in g.edge_next.iter().zip(&g.edge_mult) {
            if m != 0.0 {
                count[t as usize + 1] += 1;
            }
        }
        for i in 0..n_nodes {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        g.pred_src = vec![0; count[n_nodes] as usize];
        g.pred_edge = vec![0; count[n_nodes] as usize];
        for s in 0..n_nodes {
            for e in g.edge_start[s] as usize..g.edge_start[s + 1] as usize {
                if g.edge_mult[e] == 0.0 {
                    continue;
                }
                let t = g.edge_next[e] as usize;
                let at = fill[t] as usize;
                g.pred_src[at] = s as u32;
                g.pred_edge[at] = e as u32;
                fill[t] += 1;
            }
        }
        // pad every list to an even length with the node itself through an edge of weight 0
        let (mut start, mut src, mut edge) = (vec![0u32], Vec::new(), Vec::new());
        for t in 0..n_nodes {
            let range = count[t] as usize..count[t + 1] as usize;
            src.extend_from_slice(&g.pred_src[range.clone()]);
            edge.extend_from_slice(&g.pred_edge[range.clone()]);
            if range.len() % 2 == 1 {
                src.push(t as u32);
                edge.push(NO_EDGE);
            }
            start.push(src.len() as u32);
        }
        g.pred_start = start;
        g.pred_src = src;
        g.pred_edge = edge;
        g.out_shape = Shape::new(&g.edge_start, &g.edge_next);
        g.inc_shape = Shape::new(&g.pred_start, &g.pred_src);
        g
    }

    /// The weight of predecessor entry `j` given the edge weights `w` (0 for padding).
    #[inline]
    pub(crate) fn pred_weight(&self, w: &[f64], j: usize) -> f64 {
        match self.pred_edge[j] {
            NO_EDGE => 0.0,
            e => w[e as usize],
        }
    }

    #[inline]
    pub(crate) fn edges(&self, s: usize) -> std::ops::Range<usize> {
        self.edge_start[s] as usize..self.edge_start[s + 1] as usize
    }

    #[inline]
    pub(crate) fn preds(&self, s: usize) -> std::ops::Range<usize> {
        self.pred_start[s] as usize..self.pred_start[s + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::{DeterministicMdp, FiniteMdp, Transition};

    /// One action per state with its outcomes listed as given, duplicates and all (the
    /// stored models merge them before compilation can see them).
    struct Listed(Vec<Vec<Transition>>);

    impl Mdp for Listed {
        fn n_states(&self) -> usize {
            self.0.len()
        }
        fn n_actions(&self) -> usize {
            1
        }
        fn is_terminal(&self, _s: StateId) -> bool {
            false
        }
        fn is_available(&self, _s: StateId, _a: ActionId) -> bool {
            true
        }
        fn transitions(&self, s: StateId, _a: ActionId) -> impl Iterator<Item = Transition> + '_ {
            self.0[s.index()].iter().copied()
        }
        fn initial_distribution(&self) -> Vec<(StateId, f64)> {
            vec![(StateId(0), 1.0)]
        }
    }

    fn to(next: u32, prob: f64, done: bool) -> Transition {
        Transition {
            next: StateId(next),
            prob,
            reward: 0.0,
            done,
        }
    }

    fn stay(s: u32) -> Vec<Transition> {
        vec![to(s, 1.0, false)]
    }

    /// The outcomes of state `s`'s one action as `(successor, named state, probability)`.
    fn rows(d: &Dynamics, s: usize) -> Vec<(u32, u32, f64)> {
        let k = d.slots(s).start;
        d.outcomes(k)
            .map(|j| (d.row_next[j], d.row_named[j], d.row_prob[j]))
            .collect()
    }

    #[test]
    fn compiles_outcomes_and_merges_state_edges() {
        // 0 --a0--> 1, 0 --a1--> 0, 0 --a2--> 0; 1 terminal
        let next = vec![StateId(1), StateId(0), StateId(0), StateId(0), StateId(0), StateId(0)];
        let m = DeterministicMdp::new(3, next, vec![0.0; 6], vec![false, true]).unwrap();
        let d = Dynamics::compile(&m);
        assert!(d.deterministic && !d.has_done);
        assert_eq!(d.slots(0).len(), 3);
        assert_eq!(d.slots(1).len(), 0);
        let g = Graph::build(&d, FeatureKind::State);
        assert_eq!(g.n_nodes, 3);
        assert_eq!(&g.edge_next[g.edges(0)], &[0, 1]);
        assert_eq!(&g.edge_mult[g.edges(0)], &[2.0, 1.0]);
        assert_eq!(&g.edge_next[g.edges(1)], &[1, 1], "terminal self-loop, padded");
        assert_eq!(&g.edge_mult[g.edges(1)], &[1.0, 0.0]);
        assert_eq!(&g.edge_next[g.edges(2)], &[2, 2], "sink self-loop, padded");
        let into_1: Vec<u32> = g.preds(1).map(|j| g.pred_src[j]).collect();
        assert_eq!(into_1, vec![0, 1], "the padding of 1's own list is no predecessor");
        let into_2: Vec<u32> = g.preds(2).map(|j| g.pred_src[j]).collect();
        assert_eq!(into_2, vec![2, 2], "the sink's own loop and its padding");
        assert_eq!(g.pred_weight(&g.edge_mult, g.preds(2).end - 1), 0.0);
        let ga = Graph::build(&d, FeatureKind::StateAction);
        assert_eq!(ga.edges(0).len(), 4, "three actions, padded");
    }

    #[test]
    fn grid_links_take_the_stencil_form() {
        let grid = crate::grid::Grid8::new(12, 9).unwrap();
        let d = Dynamics::compile(&grid);
        for kind in [FeatureKind::State, FeatureKind::StateAction] {
            let g = Graph::build(&d, kind);
            assert!(g.out_shape.is_some() && g.inc_shape.is_some(), "{kind:?}");
        }
    }

    #[test]
    fn outcomes_to_one_successor_merge_and_those_that_end_differently_do_not() {
        let m = Listed(vec![
            // 0.3 + 0.7 to state 1: one certain outcome
            vec![to(1, 0.3, false), to(1, 0.7, false)],
            // ending in 0, ending in 1 and going on to 1: three outcomes, the two to the
            // sink told apart by the state they name
            vec![
                to(1, 0.25, false),
                to(0, 0.5, true),
                to(1, 0.125, true),
                to(0, 0.125, true),
            ],
        ]);
        let d = Dynamics::compile(&m);
        assert_eq!(rows(&d, 0), vec![(1, 1, 1.0)]);
        assert_eq!(rows(&d, 1), vec![(1, 1, 0.25), (2, 0, 0.625), (2, 1, 0.125)]);
        assert!(!d.deterministic && d.has_done);
        let merged_only = Listed(vec![vec![to(1, 0.5, false), to(1, 0.5, false)], stay(1)]);
        let d = Dynamics::compile(&merged_only);
        assert!(
            d.deterministic && !d.has_done,
            "two halves to one successor are certain"
        );
        assert!(d.is_self_absorbing(1) && !d.is_self_absorbing(0));
    }

    #[test]
    fn an_outcome_is_certain_only_within_1e_12_of_one() {
        // 1e-13 is dropped, and what is left is within 1e-12 of certain
        let d = Dynamics::compile(&Listed(vec![
            vec![to(0, 1.0 - 1e-13, false), to(1, 1e-13, false)],
            stay(1),
        ]));
        assert_eq!(rows(&d, 0), vec![(0, 0, 1.0 - 1e-13)]);
        assert!(d.deterministic);
        // a second outcome just above the threshold keeps the action stochastic, however
        // near certain the first one is
        let d = Dynamics::compile(&Listed(vec![
            vec![to(0, 1.0 - 0.9e-12, false), to(1, 2e-12, false)],
            stay(1),
        ]));
        assert_eq!(rows(&d, 0).len(), 2);
        assert!(!d.deterministic);
        // ten dropped outcomes leave one that is 5e-12 short of certain: not certain
        let mut many = vec![to(0, 1.0 - 5e-12, false)];
        many.extend((0..10).map(|_| to(1, 5e-13, false)));
        let d = Dynamics::compile(&Listed(vec![many, stay(1)]));
        assert_eq!(rows(&d, 0), vec![(0, 0, 1.0 - 5e-12)]);
        assert!(!d.deterministic);
    }

    #[test]
    fn stochastic_and_done_outcomes_are_flagged() {
        let mut b = FiniteMdp::builder(2, 1);
        b.transition(0, 0, 0, 0.5, 0.0).transition(0, 0, 1, 0.5, 0.0);
        b.transition_done(1, 0, 0, 1.0, 1.0, true);
        let m = b.build().unwrap();
        let d = Dynamics::compile(&m);
        assert!(!d.deterministic && d.has_done);
        let k = d.slots(1).start;
        assert_eq!(d.row_next[d.outcomes(k).start], 2, "done leads to the sink");
        assert_eq!(d.row_named[d.outcomes(k).start], 0);
        assert!(!d.is_self_absorbing(0));
    }
}
