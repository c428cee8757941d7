//! The baseline: betweenness centrality of the transition graph and its local maxima as
//! subgoals (Şimşek & Barto, *Skill characterization based on betweenness*, NIPS 2008).

use crate::error::{Result, SubgoalError};
use hirl_mdp::{Mdp, StateId};
use std::collections::VecDeque;

/// A directed graph over states `0..n` in compressed sparse rows, without self-loops or
/// repeated edges.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TransitionGraph {
    start: Vec<usize>,
    targets: Vec<u32>,
}

impl TransitionGraph {
    /// The graph of the given directed edges (self-loops and repeats dropped).
    ///
    /// # Errors
    /// [`SubgoalError::EdgeOutOfRange`] for an edge naming a node not below `n_nodes`.
    pub fn from_edges(n_nodes: usize, edges: &[(usize, usize)]) -> Result<Self> {
        let mut sorted: Vec<(usize, usize)> = Vec::with_capacity(edges.len());
        for &(from, to) in edges {
            if from >= n_nodes || to >= n_nodes || u32::try_from(to).is_err() {
                return Err(SubgoalError::EdgeOutOfRange { from, to, n_nodes });
            }
            if from != to {
                sorted.push((from, to));
            }
        }
        sorted.sort_unstable();
        sorted.dedup();
        let mut start = vec![0usize; n_nodes + 1];
        for &(from, _) in &sorted {
            start[from + 1] += 1;
        }
        for i in 0..n_nodes {
            start[i + 1] += start[i];
        }
        Ok(Self {
            start,
            targets: sorted.into_iter().map(|(_, to)| to as u32).collect(),
        })
    }

    /// The transition graph of a model: an edge `s → s'` for `s' ≠ s` whenever some
    /// available action leads from `s` to `s'` with positive probability.
    pub fn from_mdp<M: Mdp + ?Sized>(model: &M) -> Self {
        let mut edges = Vec::new();
        for s in StateId::all(model.n_states()) {
            for a in model.actions(s) {
                for t in model.transitions(s, a) {
                    if t.prob > 0.0 {
                        edges.push((s.index(), t.next.index()));
                    }
                }
            }
        }
        match Self::from_edges(model.n_states(), &edges) {
            Ok(g) => g,
            Err(_) => unreachable!("a model's transitions stay inside its states"),
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.start.len() - 1
    }

    /// Number of edges.
    pub fn n_edges(&self) -> usize {
        self.targets.len()
    }

    /// The successors of `v`, increasing.
    ///
    /// # Panics
    /// If `v` is out of range.
    pub fn successors(&self, v: usize) -> impl Iterator<Item = usize> + '_ {
        self.targets[self.start[v]..self.start[v + 1]]
            .iter()
            .map(|&t| t as usize)
    }
}

/// Betweenness centrality of every node, exact, unweighted (every edge has length 1),
/// normalised by `(n − 1)(n − 2)`: the fraction of shortest paths between ordered pairs
/// of other nodes that pass through the node, as networkx's
/// `betweenness_centrality(G, normalized=True)` computes it on a directed graph (and on
/// an undirected one, whose edges are read in both directions).
///
/// # Algorithm
/// Brandes (2001): a breadth-first search from every source counts shortest paths `σ`,
/// then the dependencies `δ(v) = Σ_{w : v ∈ pred(w)} σ(v)/σ(w) (1 + δ(w))` accumulate in
/// reverse order of distance.
///
/// # Complexity
/// O(V E) time, O(V + E) memory.
///
/// # Example
/// ```
/// use hirl_subgoals::{TransitionGraph, betweenness};
/// // a path 0 – 1 – 2, both directions: every path between 0 and 2 passes 1
/// let g = TransitionGraph::from_edges(3, &[(0, 1), (1, 0), (1, 2), (2, 1)])?;
/// assert_eq!(betweenness(&g), vec![0.0, 1.0, 0.0]);
/// # Ok::<(), hirl_subgoals::SubgoalError>(())
/// ```
pub fn betweenness(graph: &TransitionGraph) -> Vec<f64> {
    let n = graph.n_nodes();
    let mut centrality = vec![0.0; n];
    let mut sigma = vec![0.0f64; n];
    let mut dist = vec![usize::MAX; n];
    let mut delta = vec![0.0f64; n];
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut order: Vec<usize> = Vec::with_capacity(n);
    let mut queue = VecDeque::with_capacity(n);
    for source in 0..n {
        for v in &order {
            sigma[*v] = 0.0;
            dist[*v] = usize::MAX;
            delta[*v] = 0.0;
            preds[*v].clear();
        }
        order.clear();
        sigma[source] = 1.0;
        dist[source] = 0;
        queue.push_back(source);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            for w in graph.successors(v) {
                if dist[w] == usize::MAX {
                    dist[w] = dist[v] + 1;
                    queue.push_back(w);
                }
                if dist[w] == dist[v] + 1 {
                    sigma[w] += sigma[v];
                    preds[w].push(v as u32);
                }
            }
        }
        for &w in order.iter().rev() {
            for &v in &preds[w] {
                let v = v as usize;
                delta[v] += sigma[v] / sigma[w] * (1.0 + delta[w]);
            }
            if w != source {
                centrality[w] += delta[w];
            }
        }
    }
    if n > 2 {
        let scale = 1.0 / ((n - 1) as f64 * (n - 2) as f64);
        for c in &mut centrality {
            *c *= scale;
        }
    }
    centrality
}

/// The local maxima of `values` on `graph`: nodes with a positive value at least as
/// large as that of every neighbour (successor or predecessor), by decreasing value (ties
/// by id). With betweenness as `values`, these are the subgoals of Şimşek & Barto (2008).
///
/// # Errors
/// [`SubgoalError::Length`] unless `values` has one entry per node.
pub fn local_maxima(graph: &TransitionGraph, values: &[f64]) -> Result<Vec<StateId>> {
    let n = graph.n_nodes();
    if values.len() != n {
        return Err(SubgoalError::Length {
            what: "values",
            expected: n,
            found: values.len(),
        });
    }
    let mut is_max: Vec<bool> = values.iter().map(|&v| v > 0.0).collect();
    for v in 0..n {
        for w in graph.successors(v) {
            if values[w] > values[v] {
                is_max[v] = false;
            }
            if values[v] > values[w] {
                is_max[w] = false;
            }
        }
    }
    let mut maxima: Vec<StateId> = (0..n).filter(|&v| is_max[v]).map(StateId::new).collect();
    maxima.sort_by(|a, b| values[b.index()].total_cmp(&values[a.index()]).then(a.cmp(b)));
    Ok(maxima)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_star_centre_carries_every_path_and_is_the_only_maximum() {
        // centre 0 joined both ways to 1..=4
        let edges: Vec<(usize, usize)> = (1..5).flat_map(|i| [(0, i), (i, 0)]).collect();
        let g = TransitionGraph::from_edges(5, &edges).unwrap();
        let b = betweenness(&g);
        assert_eq!(b, vec![1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(local_maxima(&g, &b).unwrap(), vec![StateId(0)]);
        assert_eq!(
            TransitionGraph::from_edges(2, &[(0, 2)]),
            Err(SubgoalError::EdgeOutOfRange {
                from: 0,
                to: 2,
                n_nodes: 2
            })
        );
    }

    #[test]
    fn graphs_of_two_nodes_have_no_paths_to_carry() {
        // no pair of other nodes: (n − 1)(n − 2) = 0 does not scale anything
        let g = TransitionGraph::from_edges(2, &[(0, 1), (1, 0)]).unwrap();
        assert_eq!(betweenness(&g), vec![0.0, 0.0]);
        assert_eq!(local_maxima(&g, &[0.0, 0.0]).unwrap(), Vec::<StateId>::new());
    }

    #[test]
    fn maxima_are_positive_and_no_smaller_than_any_neighbour() {
        // a path 0 – 1 – 2 – 3 – 4 – 5 (both directions), and 6 → 5 one way
        let mut edges: Vec<(usize, usize)> = (0..5).flat_map(|i| [(i, i + 1), (i + 1, i)]).collect();
        edges.push((6, 5));
        let g = TransitionGraph::from_edges(7, &edges).unwrap();
        // 1 and 2 tie at the top of their hill; 4 sits above both neighbours; 6 is above
        // its only neighbour 5, a predecessor; 0 is below 1
        let values = [1.0, 2.0, 2.0, 1.0, 3.0, 0.5, 0.75];
        assert_eq!(
            local_maxima(&g, &values).unwrap(),
            vec![StateId(4), StateId(1), StateId(2), StateId(6)]
        );
        // a node that reaches a larger one only as its predecessor is not a maximum either
        let values = [1.0, 2.0, 2.0, 1.0, 3.0, 0.5, 0.25];
        assert_eq!(
            local_maxima(&g, &values).unwrap(),
            vec![StateId(4), StateId(1), StateId(2)]
        );
        assert_eq!(
            local_maxima(&g, &[1.0; 3]),
            Err(SubgoalError::Length {
                what: "values",
                expected: 7,
                found: 3
            })
        );
    }

    /// Three states; action 0 of state 0 lists a zero-probability outcome to state 2
    /// beside its real ones, a self-loop and a move to 1; action 1 of state 1 leads to 2;
    /// action 1 of state 0 is not available (it would lead to 2).
    struct ZeroOutcome;

    impl Mdp for ZeroOutcome {
        fn n_states(&self) -> usize {
            3
        }
        fn n_actions(&self) -> usize {
            2
        }
        fn is_terminal(&self, s: StateId) -> bool {
            s.index() == 2
        }
        fn is_available(&self, s: StateId, a: hirl_mdp::ActionId) -> bool {
            matches!((s.index(), a.index()), (0, 0) | (1, 1))
        }
        fn transitions(&self, s: StateId, a: hirl_mdp::ActionId) -> impl Iterator<Item = hirl_mdp::Transition> + '_ {
            let outcome = |next: usize, prob: f64| hirl_mdp::Transition {
                next: StateId::new(next),
                prob,
                reward: 0.0,
                done: false,
            };
            let row = match (s.index(), a.index()) {
                (0, 0) => vec![outcome(0, 0.5), outcome(1, 0.5), outcome(2, 0.0)],
                (0, 1) | (1, 1) => vec![outcome(2, 1.0)],
                _ => Vec::new(),
            };
            row.into_iter()
        }
        fn initial_distribution(&self) -> Vec<(StateId, f64)> {
            vec![(StateId::new(0), 1.0)]
        }
    }

    #[test]
    fn a_models_graph_has_its_possible_moves_between_distinct_states() {
        let g = TransitionGraph::from_mdp(&ZeroOutcome);
        assert_eq!(g.n_nodes(), 3);
        assert_eq!(g.successors(0).collect::<Vec<_>>(), vec![1]);
        assert_eq!(g.successors(1).collect::<Vec<_>>(), vec![2]);
        assert_eq!(g.successors(2).count(), 0);
        assert_eq!(g.n_edges(), 2);
    }

    #[test]
    fn directed_paths_count_once_per_ordered_pair() {
        // 0 → 1 → 2 only: one ordered pair (0, 2) of the (n − 1)(n − 2) = 2 passes 1
        let g = TransitionGraph::from_edges(3, &[(0, 1), (1, 2), (1, 1), (0, 1)]).unwrap();
        assert_eq!(g.n_edges(), 2);
        assert_eq!(betweenness(&g), vec![0.0, 0.5, 0.0]);
    }
}
