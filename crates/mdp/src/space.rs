//! Sets of states and partitions of the state space.

use crate::error::{MdpError, Result};
use crate::{BlockId, StateId};
use serde::{Serialize, Serializer};

/// A set of states of a model with a known number of states (subgoals, initiation sets,
/// terminal sets).
///
/// Stored as a membership mask, so that `contains` is O(1); iteration is in increasing
/// state order, so anything reported from a set is ordered. Serialises as the sorted list
/// of its ids.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct StateSet {
    mask: Vec<bool>,
    len: usize,
}

impl StateSet {
    /// The empty set over `n_states` states.
    pub fn empty(n_states: usize) -> Self {
        Self {
            mask: vec![false; n_states],
            len: 0,
        }
    }

    /// The set of all `n_states` states.
    pub fn full(n_states: usize) -> Self {
        Self {
            mask: vec![true; n_states],
            len: n_states,
        }
    }

    /// The set of the given states.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] for a state not below `n_states`.
    pub fn from_states(n_states: usize, states: impl IntoIterator<Item = StateId>) -> Result<Self> {
        let mut set = Self::empty(n_states);
        for s in states {
            if s.index() >= n_states {
                return Err(MdpError::StateOutOfRange {
                    state: u64::from(s.0),
                    n_states,
                });
            }
            set.insert(s);
        }
        Ok(set)
    }

    /// The set of states whose mask entry is true.
    pub fn from_mask(mask: Vec<bool>) -> Self {
        let len = mask.iter().filter(|m| **m).count();
        Self { mask, len }
    }

    /// Adds `s`; returns whether it was new.
    ///
    /// # Panics
    /// If `s` is out of range.
    pub fn insert(&mut self, s: StateId) -> bool {
        let new = !std::mem::replace(&mut self.mask[s.index()], true);
        self.len += usize::from(new);
        new
    }

    /// Removes `s`; returns whether it was present.
    ///
    /// # Panics
    /// If `s` is out of range.
    pub fn remove(&mut self, s: StateId) -> bool {
        let was = std::mem::replace(&mut self.mask[s.index()], false);
        self.len -= usize::from(was);
        was
    }

    /// Whether `s` is in the set (false for states out of range).
    #[inline]
    pub fn contains(&self, s: StateId) -> bool {
        self.mask.get(s.index()).copied().unwrap_or(false)
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the set has no members.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of states of the space the set lives in.
    pub fn n_states(&self) -> usize {
        self.mask.len()
    }

    /// The members in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = StateId> + '_ {
        self.mask
            .iter()
            .enumerate()
            .filter(|(_, m)| **m)
            .map(|(i, _)| StateId::new(i))
    }

    /// The membership mask.
    pub fn mask(&self) -> &[bool] {
        &self.mask
    }
}

impl std::fmt::Debug for StateSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_set().entries(self.iter()).finish()
    }
}

impl Serialize for StateSet {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.collect_seq(self.iter())
    }
}

/// A partition of the states `0..n` into non-empty, disjoint blocks that cover them all.
///
/// The constructors prove the three properties, so a `Partition` in hand is always one.
/// Blocks are numbered in the order of their smallest state, which makes the numbering a
/// function of the partition alone, not of how it was built. Each block lists its states
/// in increasing order.
///
/// # Example
/// ```
/// use hirl_mdp::{BlockId, Partition, StateId};
///
/// let p = Partition::from_labels(&[7, 3, 7, 3, 9])?;
/// assert_eq!(p.n_blocks(), 3);
/// assert_eq!(p.block_of(StateId(2)), BlockId(0));
/// assert_eq!(p.block(BlockId(1)), &[StateId(1), StateId(3)]);
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    block_of: Vec<BlockId>,
    blocks: Vec<Vec<StateId>>,
}

impl Partition {
    /// One block holding every state.
    ///
    /// # Errors
    /// [`MdpError::NoStates`] when `n_states` is zero.
    pub fn trivial(n_states: usize) -> Result<Self> {
        Self::from_labels(&vec![0u64; n_states])
    }

    /// One block per state.
    ///
    /// # Errors
    /// [`MdpError::NoStates`] when `n_states` is zero.
    pub fn discrete(n_states: usize) -> Result<Self> {
        Self::from_labels(&(0..n_states as u64).collect::<Vec<_>>())
    }

    /// The partition whose blocks are the classes of equal labels.
    ///
    /// # Errors
    /// [`MdpError::NoStates`] when `labels` is empty.
    ///
    /// # Complexity
    /// O(n log n).
    pub fn from_labels<L: Ord + Copy>(labels: &[L]) -> Result<Self> {
        if labels.is_empty() {
            return Err(MdpError::NoStates);
        }
        // block ids in order of first occurrence = order of smallest member
        let mut order: Vec<usize> = (0..labels.len()).collect();
        order.sort_by_key(|&i| (labels[i], i));
        let mut first_of_class: Vec<(usize, usize)> = Vec::new(); // (smallest state, position in order)
        let mut class_of = vec![0usize; labels.len()];
        let mut c = 0;
        for (pos, &i) in order.iter().enumerate() {
            if pos > 0 && labels[order[pos - 1]] != labels[i] {
                c += 1;
            }
            if first_of_class.len() == c {
                first_of_class.push((i, c));
            }
            class_of[i] = c;
        }
        first_of_class.sort();
        let mut rename = vec![0usize; first_of_class.len()];
        for (new, &(_, old)) in first_of_class.iter().enumerate() {
            rename[old] = new;
        }
        let mut blocks = vec![Vec::new(); first_of_class.len()];
        let mut block_of = Vec::with_capacity(labels.len());
        for (i, &c) in class_of.iter().enumerate() {
            let b = rename[c];
            blocks[b].push(StateId::new(i));
            block_of.push(BlockId::new(b));
        }
        Ok(Self { block_of, blocks })
    }

    /// The partition with the given blocks.
    ///
    /// # Errors
    /// [`MdpError::EmptyBlock`] for an empty block, [`MdpError::StateOutOfRange`] for a
    /// state not below `n_states`, [`MdpError::StateInTwoBlocks`] when blocks overlap,
    /// [`MdpError::StateNotCovered`] when a state is in no block.
    pub fn from_blocks(n_states: usize, blocks: &[Vec<StateId>]) -> Result<Self> {
        if n_states == 0 {
            return Err(MdpError::NoStates);
        }
        let mut label: Vec<Option<usize>> = vec![None; n_states];
        for (b, block) in blocks.iter().enumerate() {
            if block.is_empty() {
                return Err(MdpError::EmptyBlock { block: BlockId::new(b) });
            }
            for &s in block {
                let slot = label.get_mut(s.index()).ok_or(MdpError::StateOutOfRange {
                    state: u64::from(s.0),
                    n_states,
                })?;
                if let Some(first) = *slot {
                    return Err(MdpError::StateInTwoBlocks {
                        state: s,
                        first: BlockId::new(first),
                        second: BlockId::new(b),
                    });
                }
                *slot = Some(b);
            }
        }
        let labels = label
            .iter()
            .enumerate()
            .map(|(s, l)| l.ok_or(MdpError::StateNotCovered { state: StateId::new(s) }))
            .collect::<Result<Vec<_>>>()?;
        Self::from_labels(&labels)
    }

    /// Number of states partitioned.
    pub fn n_states(&self) -> usize {
        self.block_of.len()
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The block holding `s`.
    ///
    /// # Panics
    /// If `s` is out of range.
    #[inline]
    pub fn block_of(&self, s: StateId) -> BlockId {
        self.block_of[s.index()]
    }

    /// The states of block `b`, in increasing order.
    ///
    /// # Panics
    /// If `b` is out of range.
    pub fn block(&self, b: BlockId) -> &[StateId] {
        &self.blocks[b.index()]
    }

    /// All blocks, in block order.
    pub fn blocks(&self) -> &[Vec<StateId>] {
        &self.blocks
    }

    /// The block of every state.
    pub fn labels(&self) -> &[BlockId] {
        &self.block_of
    }

    /// Whether every block of `self` lies inside a block of `coarser`.
    pub fn refines(&self, coarser: &Partition) -> bool {
        self.n_states() == coarser.n_states()
            && self
                .blocks
                .iter()
                .all(|b| b.iter().all(|&s| coarser.block_of(s) == coarser.block_of(b[0])))
    }

    /// The coarsest common refinement: states share a block iff they share one in both.
    ///
    /// # Panics
    /// If the partitions are over different numbers of states.
    pub fn intersect(&self, other: &Partition) -> Partition {
        assert_eq!(
            self.n_states(),
            other.n_states(),
            "partitions of different state spaces"
        );
        let labels: Vec<(BlockId, BlockId)> = self
            .block_of
            .iter()
            .zip(&other.block_of)
            .map(|(&a, &b)| (a, b))
            .collect();
        match Self::from_labels(&labels) {
            Ok(p) => p,
            Err(_) => unreachable!("a partition has at least one state"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_set_basics() {
        let mut set = StateSet::from_states(5, [StateId(3), StateId(1), StateId(3)]).unwrap();
        assert_eq!(set.len(), 2);
        assert!(set.contains(StateId(1)) && !set.contains(StateId(0)) && !set.contains(StateId(99)));
        assert!(set.insert(StateId(0)));
        assert!(!set.insert(StateId(0)));
        assert!(set.remove(StateId(3)));
        assert_eq!(serde_json::to_string(&set).unwrap(), "[0,1]");
        assert_eq!(
            StateSet::from_states(2, [StateId(2)]),
            Err(MdpError::StateOutOfRange { state: 2, n_states: 2 })
        );
    }

    #[test]
    fn partition_checks_cover_and_disjointness() {
        let b = |v: &[u32]| v.iter().map(|&i| StateId(i)).collect::<Vec<_>>();
        assert_eq!(
            Partition::from_blocks(3, &[b(&[0, 1]), b(&[1, 2])]),
            Err(MdpError::StateInTwoBlocks {
                state: StateId(1),
                first: BlockId(0),
                second: BlockId(1)
            })
        );
        assert_eq!(
            Partition::from_blocks(3, &[b(&[0, 1])]),
            Err(MdpError::StateNotCovered { state: StateId(2) })
        );
        assert_eq!(
            Partition::from_blocks(3, &[b(&[0, 1, 2]), b(&[])]),
            Err(MdpError::EmptyBlock { block: BlockId(1) })
        );
        let p = Partition::from_blocks(3, &[b(&[2]), b(&[1, 0])]).unwrap();
        // numbering follows the smallest state, not the order given
        assert_eq!(p.blocks(), &[b(&[0, 1]), b(&[2])]);
    }

    #[test]
    fn intersection_refines_both() {
        let p = Partition::from_labels(&[0, 0, 1, 1, 1]).unwrap();
        let q = Partition::from_labels(&[5, 6, 6, 6, 5]).unwrap();
        let r = p.intersect(&q);
        assert_eq!(r.n_blocks(), 4);
        assert!(r.refines(&p) && r.refines(&q));
        assert!(!p.refines(&q));
        assert!(Partition::discrete(5).unwrap().refines(&Partition::trivial(5).unwrap()));
    }

    #[test]
    fn a_state_set_counts_what_it_holds() {
        let mut set = StateSet::empty(4);
        assert_eq!((set.is_empty(), set.len(), set.n_states()), (true, 0, 4));
        assert!(!set.remove(StateId(2)), "absent");
        assert_eq!(set.len(), 0);
        set.insert(StateId(2));
        set.insert(StateId(0));
        assert!(!set.is_empty());
        assert_eq!(set.iter().collect::<Vec<_>>(), vec![StateId(0), StateId(2)]);
        assert_eq!(set.mask(), &[true, false, true, false]);
        assert_eq!(format!("{set:?}"), "{s0, s2}");
        assert!(set.remove(StateId(0)) && set.len() == 1);
        let full = StateSet::full(3);
        assert_eq!((full.len(), full.is_empty()), (3, false));
        assert_eq!(full.iter().count(), 3);
        let masked = StateSet::from_mask(vec![false, true, true, false, true]);
        assert_eq!((masked.len(), masked.n_states()), (3, 5));
        assert_eq!(
            masked,
            StateSet::from_states(5, [StateId(4), StateId(1), StateId(2)]).unwrap()
        );
        assert!(StateSet::empty(0).is_empty());
    }

    #[test]
    fn a_partition_numbers_its_blocks_by_their_smallest_state() {
        // the labels sort 1 < 3 < 9, the smallest states 0 < 1 < 3
        let p = Partition::from_labels(&[9, 3, 9, 1, 3]).unwrap();
        let b = |v: &[u32]| v.iter().map(|&i| StateId(i)).collect::<Vec<_>>();
        assert_eq!(p.blocks(), &[b(&[0, 2]), b(&[1, 4]), b(&[3])]);
        assert_eq!(
            p.labels(),
            &[BlockId(0), BlockId(1), BlockId(0), BlockId(2), BlockId(1)]
        );
        assert_eq!((p.n_states(), p.n_blocks()), (5, 3));
        assert_eq!(p.block_of(StateId(4)), BlockId(1));
        assert_eq!(p.block(BlockId(2)), &[StateId(3)]);
        assert_eq!(Partition::from_labels::<u8>(&[]), Err(MdpError::NoStates));
        assert_eq!(Partition::trivial(0), Err(MdpError::NoStates));
        assert_eq!(Partition::discrete(0), Err(MdpError::NoStates));
        assert_eq!(Partition::trivial(3).unwrap().n_blocks(), 1);
        assert_eq!(Partition::discrete(3).unwrap().n_blocks(), 3);
        assert_eq!(Partition::from_blocks(0, &[]), Err(MdpError::NoStates));
        assert_eq!(
            Partition::from_blocks(2, &[b(&[0]), b(&[1, 2])]),
            Err(MdpError::StateOutOfRange { state: 2, n_states: 2 })
        );
        // the same partition from blocks in any order and from labels
        assert_eq!(
            Partition::from_blocks(5, &[b(&[3]), b(&[4, 1]), b(&[2, 0])]).unwrap(),
            p
        );
    }

    #[test]
    fn refinement_needs_the_same_states_and_every_block_inside_one() {
        let fine = Partition::from_labels(&[0, 0, 1, 2]).unwrap();
        let coarse = Partition::from_labels(&[0, 0, 1, 1]).unwrap();
        let across = Partition::from_labels(&[0, 1, 1, 1]).unwrap();
        assert!(fine.refines(&coarse) && fine.refines(&fine));
        assert!(!coarse.refines(&fine));
        // the block {0, 1} of `fine` is split by `across`, and {1, 2} below by `coarse`
        assert!(!fine.refines(&across));
        assert!(!Partition::from_labels(&[0, 1, 1, 2]).unwrap().refines(&coarse));
        assert!(!fine.refines(&Partition::discrete(5).unwrap()));
        assert!(!Partition::discrete(3).unwrap().refines(&Partition::trivial(4).unwrap()));
        let both = coarse.intersect(&across);
        assert_eq!(both.labels(), &[BlockId(0), BlockId(1), BlockId(2), BlockId(2)]);
    }

    #[test]
    #[should_panic(expected = "partitions of different state spaces")]
    fn partitions_of_different_spaces_do_not_intersect() {
        let _ = Partition::trivial(2)
            .unwrap()
            .intersect(&Partition::trivial(3).unwrap());
    }
}
