//! Splitter-based refinement until every block is δ-stable (equation 8) with respect to
//! every block, for every choice in use.
//!
//! One engine serves both cases. Blocks are contiguous ranges of one array of states (the
//! refinable-partition structure of Valmari & Lehtinen); the predecessors of every state
//! are stored per choice, so that processing a splitter `B` for choice `c` touches exactly
//! the transitions into `B` and accumulates `w(s) = Σ_{x ∈ B} F(x|s,c)` for the states
//! `s` that have any. Each block holding touched states is then cut by the sort-and-cut
//! rule (see [`refine`]); untouched states have `w = 0` and stay in the first piece.
//!
//! - δ = 0: exact refinement in the style of Paige & Tarjan (1987) and Valmari &
//!   Franceschinis (2010). When a block that was already used as a splitter is split,
//!   every piece but one of the largest becomes a splitter: stability with respect to
//!   the old block and to the other pieces implies stability with respect to the
//!   remaining one, because the weights add. Every state is then in a processed splitter
//!   at most `log₂ n + 1` times, so the work is O(m log n) for m transitions (plus the
//!   sorting of the weights of blocks that actually split, and the sorting of the states
//!   of every splitter of 64 or more states into state order, O(n log² n) in all, which
//!   saves more cache misses on large models than it costs). A final check compares the
//!   weights of every block of two or more states directly; should rounding have defeated
//!   the subtraction argument anywhere, the plain rule below finishes the job, so the
//!   result is stable by construction.
//! - δ > 0: approximate equality is not transitive, so the weights with respect to a
//!   union do not determine those with respect to its parts. Every piece of a split block
//!   becomes a splitter again, and a splitter that is split while it is processed is
//!   dropped (its pieces are queued). When the queue is empty, every block has been
//!   processed after its last change, so every block is δ-stable with respect to it.
//!
//! Splitters are processed first in, first out; the blocks touched by one splitter are
//! cut in the order of their canonical rank, and the pieces of a cut are numbered in the
//! order of the weights that separate them. Nothing depends on state ids, so the result
//! does not depend on how the states are numbered.

use crate::blocks::CanonicalPartition;
use crate::dynamics::{Dynamics, merge_row};
use crate::error::{PartitionError, Result, check_non_negative};
use hirl_mdp::StateId;
use std::collections::VecDeque;

/// Rounding allowance on transition weights: two weights are equal for δ-stability when
/// they differ by at most `δ + TRANSITION_TOLERANCE` (sums of the same probabilities taken
/// in another order differ by a few units in the last place).
pub const TRANSITION_TOLERANCE: f64 = 1e-9;

/// Predecessor lists per choice: for choice `j` (position in the list of choices in use)
/// and state `x`, the states `s` with `F(x|s,c_j) > 0` and that weight.
pub(crate) struct Preds {
    n: usize,
    k: usize,
    start: Vec<usize>,
    src: Vec<u32>,
    w: Vec<f64>,
}

impl Preds {
    /// Counting sort of all entries of `F` by (choice, target); within a target the
    /// sources are in increasing order.
    pub(crate) fn new(d: &Dynamics, choices: &[usize]) -> Self {
        let n = d.n_states();
        let k = choices.len();
        let mut start = vec![0usize; k * n + 1];
        for (j, &c) in choices.iter().enumerate() {
            let m = d.choice(c);
            for s in StateId::all(n) {
                for &(x, _) in m.row(s) {
                    start[j * n + x.index()] += 1;
                }
            }
        }
        let mut run = 0;
        for v in start.iter_mut() {
            run += *v;
            *v = run;
        }
        let total = run;
        let mut src = vec![0u32; total];
        let mut w = vec![0.0f64; total];
        for (j, &c) in choices.iter().enumerate() {
            let m = d.choice(c);
            for s in StateId::all(n).rev() {
                for &(x, f) in m.row(s).iter().rev() {
                    let slot = &mut start[j * n + x.index()];
                    *slot -= 1;
                    src[*slot] = s.0;
                    w[*slot] = f;
                }
            }
        }
        Self { n, k, start, src, w }
    }

    #[inline]
    fn range(&self, j: usize, x: u32) -> std::ops::Range<usize> {
        let i = j * self.n + x as usize;
        self.start[i]..self.start[i + 1]
    }
}

/// What a refinement did, beside its result.
#[derive(Debug, Clone, PartialEq)]
pub struct Refinement {
    /// The refined partition.
    pub blocks: CanonicalPartition,
    /// Splitters processed.
    pub splitters: usize,
    /// Blocks split.
    pub splits: usize,
    /// Entries of `F` read while processing splitters (the work the O(m log n) bound
    /// counts).
    pub scanned: u64,
}

/// Refines `initial` until every block is δ-stable with respect to every block for every
/// choice in `choices` (equation 8 of the subgoal paper):
/// `|Σ_{x∈B_j} F(x|s,c) − Σ_{x∈B_j} F(x|s',c)| ≤ δ` for all `s, s'` in one block `B_i`.
///
/// An unstable block is cut by the *sort-and-cut* rule: its states are sorted by their
/// weight into the splitter, and a new piece starts wherever a weight exceeds the first
/// weight of the current piece by more than `δ` (plus [`TRANSITION_TOLERANCE`]). Each
/// piece is δ-stable with respect to the splitter, the pieces are the fewest any cut of
/// the sorted weights into pieces of width δ can give, and they depend only on the
/// weights, not on the order of states. `docs/partition.md` has the proofs.
///
/// Arguments: the dynamics, the indices of the choices in use, the partition to refine
/// (its canonical order decides the processing order) and `δ ≥ 0`.
///
/// Returns the refinement, which refines `initial`; with `δ = 0` it is the coarsest
/// stable refinement of `initial` (the coarsest stochastic bisimulation when `initial`
/// separates what must be separated).
///
/// # Errors
/// [`PartitionError::InvalidParameter`] for a negative or non-finite `delta`; the errors
/// of the choice list (empty, duplicate, out of range); [`PartitionError::StateCount`]
/// when `initial` is over another number of states.
///
/// # Complexity
/// δ = 0: O(m log n + k n log n) for m entries of `F` over k choices, plus the sorting of
/// the weights of the blocks that split and O(n log² n) for putting the states of large
/// splitters in state order (see the module docs). δ > 0: O(m) per round of splitters, and every
/// split puts its pieces back in the queue.
///
/// # Example
/// ```
/// use hirl_mdp::FiniteMdp;
/// use hirl_partition::{CanonicalPartition, Dynamics, refine};
///
/// // 0 and 1 both move to the terminal state 3 with probability 1; 2 stays put
/// let mut b = FiniteMdp::builder(4, 1);
/// b.transition(0, 0, 3, 1.0, 0.0).transition(1, 0, 3, 1.0, 0.0).transition(2, 0, 2, 1.0, 0.0);
/// b.terminal(3);
/// let mdp = b.build()?;
/// let d = Dynamics::with_primitives(&mdp, 0.9)?;
/// let start = CanonicalPartition::from_keys(&[0, 0, 0, 1])?; // terminal vs not
/// let r = refine(&d, &[0], &start, 0.0)?;
/// assert_eq!(r.blocks.n_blocks(), 3); // {0, 1}, {2}, {3}
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
pub fn refine(dynamics: &Dynamics, choices: &[usize], initial: &CanonicalPartition, delta: f64) -> Result<Refinement> {
    check_non_negative("delta", delta)?;
    let choices = dynamics.checked_choices(choices)?;
    if initial.n_states() != dynamics.n_states() {
        return Err(PartitionError::StateCount {
            what: "initial partition",
            expected: dynamics.n_states(),
            found: initial.n_states(),
        });
    }
    let preds = Preds::new(dynamics, &choices);
    Ok(refine_with(dynamics, &choices, &preds, initial, delta))
}

/// [`refine`] with checked choices and predecessor lists already built.
pub(crate) fn refine_with(
    dynamics: &Dynamics,
    choices: &[usize],
    preds: &Preds,
    initial: &CanonicalPartition,
    delta: f64,
) -> Refinement {
    let mut r = Refiner::new(preds, initial.ranks(), initial.n_blocks());
    if delta == 0.0 {
        r.run(true, TRANSITION_TOLERANCE);
        if !r.stable(dynamics, choices, TRANSITION_TOLERANCE) {
            // rounding defeated the subtraction argument somewhere: finish with the plain rule
            r.run(false, TRANSITION_TOLERANCE);
        }
    } else {
        r.run(false, delta + TRANSITION_TOLERANCE);
    }
    let n_blocks = r.n_blocks();
    let blocks = match CanonicalPartition::from_dense(r.labels(), n_blocks) {
        Ok(b) => b,
        Err(_) => unreachable!("the refined partition has the states of the initial one"),
    };
    Refinement {
        blocks,
        splitters: r.splitters,
        splits: r.splits,
        scanned: r.scanned,
    }
}

/// Per-state data read together for every touched state: one cache line access.
#[derive(Clone, Copy, Default)]
struct StateSlot {
    acc: f64,
    mark: u32,
    block: u32,
}

/// Per-block data read together for every touched block.
#[derive(Clone, Copy)]
struct BlockSlot {
    first: u32,
    end: u32,
    mark: u32,
    need: u32,
    count: u32,
    off: u32,
    min: f64,
    max: f64,
    queued: bool,
}

impl BlockSlot {
    fn new(first: u32, end: u32) -> Self {
        Self {
            first,
            end,
            mark: 0,
            need: 0,
            count: 0,
            off: 0,
            min: 0.0,
            max: 0.0,
            queued: false,
        }
    }

    #[inline]
    fn size(&self) -> u32 {
        self.end - self.first
    }
}

/// The refinable partition and its scratch space.
struct Refiner<'p> {
    preds: &'p Preds,
    elems: Vec<u32>,
    loc: Vec<u32>,
    st: Vec<StateSlot>,
    bl: Vec<BlockSlot>,
    queue: VecDeque<u32>,
    touched: Vec<u32>,
    tblocks: Vec<u32>,
    need: Vec<u32>,
    bucket: Vec<u32>,
    sorted: Vec<(f64, u32)>,
    bounds: Vec<usize>,
    snapshot: Vec<u32>,
    stamp: u32,
    splitters: usize,
    splits: usize,
    scanned: u64,
}

impl<'p> Refiner<'p> {
    fn new(preds: &'p Preds, labels: &[u32], n_blocks: usize) -> Self {
        let n = preds.n;
        let mut count = vec![0u32; n_blocks];
        for &l in labels {
            count[l as usize] += 1;
        }
        let mut bl = Vec::with_capacity(n.max(n_blocks));
        let mut run = 0u32;
        for &c in &count {
            bl.push(BlockSlot::new(run, run + c));
            run += c;
        }
        let mut fill: Vec<u32> = bl.iter().map(|b| b.first).collect();
        let mut elems = vec![0u32; n];
        let mut loc = vec![0u32; n];
        for (s, &l) in labels.iter().enumerate() {
            let p = &mut fill[l as usize];
            elems[*p as usize] = s as u32;
            loc[s] = *p;
            *p += 1;
        }
        let st = labels
            .iter()
            .map(|&l| StateSlot {
                acc: 0.0,
                mark: 0,
                block: l,
            })
            .collect();
        Self {
            preds,
            elems,
            loc,
            st,
            bl,
            queue: VecDeque::new(),
            touched: Vec::new(),
            tblocks: Vec::new(),
            need: Vec::new(),
            bucket: Vec::new(),
            sorted: Vec::new(),
            bounds: Vec::new(),
            snapshot: Vec::new(),
            stamp: 0,
            splitters: 0,
            splits: 0,
            scanned: 0,
        }
    }

    fn n_blocks(&self) -> usize {
        self.bl.len()
    }

    /// Whether every block of two or more states is stable with respect to every block
    /// (weights compared directly, from the forward rows).
    fn stable(&self, dynamics: &Dynamics, choices: &[usize], thr: f64) -> bool {
        let mut weights: Vec<(u32, u32, f64)> = Vec::new();
        let mut row: Vec<(u32, f64)> = Vec::new();
        for b in &self.bl {
            let size = b.size();
            if size < 2 {
                continue;
            }
            let members = &self.elems[b.first as usize..b.end as usize];
            for &c in choices {
                let m = dynamics.choice(c);
                weights.clear();
                for &s in members {
                    row.clear();
                    row.extend(m.row(StateId(s)).iter().map(|&(x, f)| (self.st[x.index()].block, f)));
                    merge_row(&mut row);
                    weights.extend(row.iter().map(|&(t, w)| (t, s, w)));
                }
                weights.sort_unstable_by(|x, y| x.0.cmp(&y.0).then(x.2.total_cmp(&y.2)));
                let mut i = 0;
                while i < weights.len() {
                    let t = weights[i].0;
                    let mut j = i;
                    while j < weights.len() && weights[j].0 == t {
                        j += 1;
                    }
                    let lo = if ((j - i) as u32) < size { 0.0 } else { weights[i].2 };
                    if weights[j - 1].2 - lo > thr {
                        return false;
                    }
                    i = j;
                }
            }
        }
        true
    }

    fn labels(&self) -> Vec<u32> {
        self.st.iter().map(|s| s.block).collect()
    }

    fn next_stamp(&mut self) {
        if self.stamp == u32::MAX {
            for s in &mut self.st {
                s.mark = 0;
            }
            for b in &mut self.bl {
                b.mark = 0;
                b.need = 0;
            }
            self.stamp = 0;
        }
        self.stamp += 1;
    }

    fn push(&mut self, b: u32) {
        let slot = &mut self.bl[b as usize];
        if !slot.queued {
            slot.queued = true;
            self.queue.push_back(b);
        }
    }

    /// Processes every block as a splitter, then every block queued by splits, until the
    /// queue is empty.
    fn run(&mut self, exact: bool, thr: f64) {
        for b in 0..self.bl.len() as u32 {
            self.push(b);
        }
        while let Some(b) = self.queue.pop_front() {
            self.bl[b as usize].queued = false;
            self.process(b, exact, thr);
        }
    }

    fn process(&mut self, b: u32, exact: bool, thr: f64) {
        self.splitters += 1;
        let (lo, hi) = (self.bl[b as usize].first as usize, self.bl[b as usize].end as usize);
        let mut snapshot = std::mem::take(&mut self.snapshot);
        snapshot.clear();
        snapshot.extend_from_slice(&self.elems[lo..hi]);
        // in state order the predecessor lists are read front to back: on large splitters
        // this saves more cache misses than the sort costs
        if snapshot.len() >= 64 {
            snapshot.sort_unstable();
        }
        let size = hi - lo;
        for j in 0..self.preds.k {
            self.next_stamp();
            let stamp = self.stamp;
            self.touched.clear();
            for &x in &snapshot {
                let range = self.preds.range(j, x);
                self.scanned += range.len() as u64;
                for e in range {
                    let s = self.preds.src[e];
                    let slot = &mut self.st[s as usize];
                    if slot.mark != stamp {
                        slot.mark = stamp;
                        slot.acc = 0.0;
                        self.touched.push(s);
                    }
                    slot.acc += self.preds.w[e];
                }
            }
            if !self.touched.is_empty() {
                self.split(exact, thr);
            }
            if !exact && self.bl[b as usize].size() as usize != size {
                // the splitter itself was split: its pieces are queued
                break;
            }
        }
        self.snapshot = snapshot;
    }

    /// Cuts every block holding touched states whose weights spread more than `thr`.
    fn split(&mut self, exact: bool, thr: f64) {
        let stamp = self.stamp;
        self.tblocks.clear();
        for &s in &self.touched {
            let StateSlot { acc: v, block: b, .. } = self.st[s as usize];
            let slot = &mut self.bl[b as usize];
            if slot.mark != stamp {
                slot.mark = stamp;
                slot.count = 0;
                slot.min = f64::INFINITY;
                slot.max = f64::NEG_INFINITY;
                self.tblocks.push(b);
            }
            slot.count += 1;
            if v < slot.min {
                slot.min = v;
            }
            if v > slot.max {
                slot.max = v;
            }
        }
        self.need.clear();
        for &b in &self.tblocks {
            let slot = &mut self.bl[b as usize];
            let lo = if slot.count < slot.size() { 0.0 } else { slot.min };
            if slot.max - lo > thr {
                slot.need = stamp;
                self.need.push(b);
            }
        }
        if self.need.is_empty() {
            return;
        }
        self.need.sort_unstable();
        let mut run = 0u32;
        for &b in &self.need {
            let slot = &mut self.bl[b as usize];
            slot.off = run;
            run += slot.count;
        }
        self.bucket.resize(run as usize, 0);
        for &s in &self.touched {
            let b = self.st[s as usize].block as usize;
            let slot = &mut self.bl[b];
            if slot.need == stamp {
                self.bucket[slot.off as usize] = s;
                slot.off += 1;
            }
        }
        let need = std::mem::take(&mut self.need);
        for &b in &need {
            let b = b as usize;
            let stop = self.bl[b].off as usize;
            let start = stop - self.bl[b].count as usize;
            self.sorted.clear();
            for &s in &self.bucket[start..stop] {
                self.sorted.push((self.st[s as usize].acc, s));
            }
            self.sorted
                .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            self.cut(b, exact, thr);
        }
        self.need = need;
    }

    /// Sort-and-cut of block `b` by the weights in `sorted`; the untouched states (weight
    /// 0) stay in the first piece, which keeps the id `b`.
    fn cut(&mut self, b: usize, exact: bool, thr: f64) {
        let len = self.sorted.len();
        let size = self.bl[b].size() as usize;
        let has_zero = len < size;
        self.bounds.clear();
        self.bounds.push(0);
        let mut start_val = if has_zero { 0.0 } else { self.sorted[0].0 };
        for i in 0..len {
            if self.sorted[i].0 - start_val > thr {
                self.bounds.push(i);
                start_val = self.sorted[i].0;
            }
        }
        self.bounds.push(len);
        let groups = self.bounds.len() - 1;
        if groups < 2 {
            return;
        }
        let moved = len - self.bounds[1];
        let new_end = self.bl[b].end - moved as u32;
        let mut pos = new_end;
        let first_new = self.bl.len();
        for g in 1..groups {
            let id = self.bl.len() as u32;
            let begin = pos;
            for i in self.bounds[g]..self.bounds[g + 1] {
                let s = self.sorted[i].1;
                let p = self.loc[s as usize];
                let y = self.elems[pos as usize];
                self.elems[pos as usize] = s;
                self.loc[s as usize] = pos;
                self.elems[p as usize] = y;
                self.loc[y as usize] = p;
                self.st[s as usize].block = id;
                pos += 1;
            }
            self.bl.push(BlockSlot::new(begin, pos));
        }
        self.bl[b].end = new_end;
        self.splits += 1;
        let last = self.bl.len();
        if exact && !self.bl[b].queued {
            // every piece but one of the largest becomes a splitter
            let mut best = b;
            let mut best_size = self.bl[b].size();
            for id in first_new..last {
                let sz = self.bl[id].size();
                if sz > best_size {
                    best = id;
                    best_size = sz;
                }
            }
            if best != b {
                self.push(b as u32);
            }
            for id in first_new..last {
                if id != best {
                    self.push(id as u32);
                }
            }
        } else {
            self.push(b as u32);
            for id in first_new..last {
                self.push(id as u32);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phases::initial_blocks_of;
    use hirl_mdp::random::strategies::arb_mdp;
    use hirl_mdp::{FiniteMdp, Mdp};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The subtraction rule of δ = 0 needs no help from the plain rule that
        /// [`refine`] keeps for rounding: alone it reaches the partition the plain rule
        /// reaches, stable by the direct check.
        #[test]
        fn the_exact_rule_alone_reaches_the_coarsest_stable_partition(m in arb_mdp(20, 3)) {
            let d = Dynamics::with_primitives(&m, 0.9).unwrap();
            let choices: Vec<usize> = (0..m.n_actions()).collect();
            let init = initial_blocks_of(&d, &choices).unwrap();
            let preds = Preds::new(&d, &choices);
            let mut exact = Refiner::new(&preds, init.ranks(), init.n_blocks());
            exact.run(true, TRANSITION_TOLERANCE);
            prop_assert!(exact.stable(&d, &choices, TRANSITION_TOLERANCE));
            let mut plain = Refiner::new(&preds, init.ranks(), init.n_blocks());
            plain.run(false, TRANSITION_TOLERANCE);
            let canonical = |r: &Refiner| CanonicalPartition::from_dense(r.labels(), r.n_blocks()).unwrap();
            let (a, b) = (canonical(&exact), canonical(&plain));
            prop_assert_eq!(a.partition(), b.partition());
        }
    }

    /// 0 and 1 reach the terminal state 3 with probabilities 1/2 and 3/4 (else they move
    /// to 2), 2 stays; with γ = 1/2 their discounted weights into {3} differ by 1/8.
    fn dynamics() -> Dynamics {
        let mut b = FiniteMdp::builder(4, 1);
        b.transition(0, 0, 3, 0.5, 0.0).transition(0, 0, 2, 0.5, 0.0);
        b.transition(1, 0, 3, 0.75, 0.0).transition(1, 0, 2, 0.25, 0.0);
        b.transition(2, 0, 2, 1.0, 0.0).terminal(3);
        Dynamics::with_primitives(&b.build().unwrap(), 0.5).unwrap()
    }

    #[test]
    fn the_direct_check_tells_unstable_blocks_from_stable_ones() {
        let d = dynamics();
        let preds = Preds::new(&d, &[0]);
        // {0, 1, 2} against {3}: 0, 1 and 2 put 1/4, 3/8 and 0 into {3}
        let initial = CanonicalPartition::from_keys(&[0, 0, 0, 1]).unwrap();
        let mut r = Refiner::new(&preds, initial.ranks(), initial.n_blocks());
        assert!(!r.stable(&d, &[0], TRANSITION_TOLERANCE));
        // the weights into {3} spread over 3/8, those into {0, 1, 2} (1/4, 1/8, 1/2) over
        // 3/8 as well: stable for a threshold above that, not below
        assert!(!r.stable(&d, &[0], 0.37));
        assert!(r.stable(&d, &[0], 0.38));
        r.run(true, TRANSITION_TOLERANCE);
        assert!(r.stable(&d, &[0], TRANSITION_TOLERANCE));
        assert_eq!(r.n_blocks(), 4);
    }

    #[test]
    fn the_direct_check_counts_a_missing_entry_as_weight_zero() {
        // 0 moves to 2 or 3, 1 to 2 or 4, with 1/2 each; 2, 3 and 4 are terminal; γ = 1/2
        let mut b = FiniteMdp::builder(5, 1);
        b.transition(0, 0, 2, 0.5, 0.0).transition(0, 0, 3, 0.5, 0.0);
        b.transition(1, 0, 2, 0.5, 0.0).transition(1, 0, 4, 0.5, 0.0);
        let d = Dynamics::with_primitives(&b.terminal(2).terminal(3).terminal(4).build().unwrap(), 0.5).unwrap();
        let preds = Preds::new(&d, &[0]);
        // {0, 1} agree on {2} (1/4 each) but only 0 enters {3} and only 1 enters {4}
        let initial = CanonicalPartition::from_keys(&[0, 0, 1, 2, 3]).unwrap();
        let r = Refiner::new(&preds, initial.ranks(), initial.n_blocks());
        assert!(!r.stable(&d, &[0], TRANSITION_TOLERANCE));
        assert!(!r.stable(&d, &[0], 0.24));
        assert!(r.stable(&d, &[0], 0.26));
    }

    #[test]
    fn weights_exactly_delta_apart_stay_together() {
        let d = dynamics();
        // {0, 1} against {2} and {3}: weights into {3} 1/4 and 3/8, into {2} 1/4 and 1/8
        let initial = CanonicalPartition::from_keys(&[0, 0, 1, 2]).unwrap();
        let at = refine(&d, &[0], &initial, 0.125).unwrap();
        assert_eq!(at.blocks.n_blocks(), 3);
        assert_eq!(at.blocks.rank(StateId(0)), at.blocks.rank(StateId(1)));
        // no split at δ = 1/8: each initial block serves once as a splitter, and {2} and
        // {3} read the five entries of F into them; below it, {0, 1} splits once
        assert_eq!((at.splits, at.splitters), (0, 3));
        assert_eq!(at.scanned, 5);
        let below = refine(&d, &[0], &initial, 0.12).unwrap();
        assert_eq!(below.blocks.n_blocks(), 4);
        assert_eq!(below.splits, 1);
        assert!(below.splitters >= 4 && below.scanned >= 5, "{below:?}");
    }
}
