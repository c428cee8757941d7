//! [`CanonicalPartition`]: a partition whose blocks carry an order that does not depend on
//! how the states are numbered.

use crate::error::Result;
use hirl_mdp::{BlockId, Partition, StateId};

/// A partition of the states together with a *canonical* order of its blocks.
///
/// The order comes from how the blocks were made (initial labels, then splits ordered by
/// the values that separated them), never from state ids, so that renumbering the states
/// of a model renumbers the blocks of every partition computed from it in the same way.
/// The δ-stable refinement for δ > 0 is not unique, and it processes blocks in this
/// order; that is what makes its result independent of the order of states.
///
/// [`CanonicalPartition::partition`] gives the plain [`Partition`] (blocks numbered by
/// their smallest state).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CanonicalPartition {
    labels: Vec<u32>,
    n_blocks: usize,
    partition: Partition,
}

impl CanonicalPartition {
    /// The partition into classes of equal keys, ordered by key.
    ///
    /// # Errors
    /// [`hirl_mdp::MdpError::NoStates`] for no keys.
    pub fn from_keys<K: Ord + Copy>(keys: &[K]) -> Result<Self> {
        let mut distinct: Vec<K> = keys.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let labels: Vec<u32> = keys
            .iter()
            .map(|k| match distinct.binary_search(k) {
                Ok(i) => i as u32,
                Err(_) => unreachable!("every key is among the distinct keys"),
            })
            .collect();
        Self::from_dense(labels, distinct.len())
    }

    /// From labels that are already dense ranks `0..n_blocks`, each used.
    pub(crate) fn from_dense(labels: Vec<u32>, n_blocks: usize) -> Result<Self> {
        let partition = Partition::from_labels(&labels)?;
        debug_assert_eq!(partition.n_blocks(), n_blocks);
        Ok(Self {
            labels,
            n_blocks,
            partition,
        })
    }

    /// A partition given without an order: its blocks are ordered as it numbers them (by
    /// smallest state), which depends on the numbering of states.
    pub fn from_partition(p: &Partition) -> Self {
        Self {
            labels: p.labels().iter().map(|b| b.0).collect(),
            n_blocks: p.n_blocks(),
            partition: p.clone(),
        }
    }

    /// The plain partition (blocks numbered by smallest state).
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// Takes the plain partition out.
    pub fn into_partition(self) -> Partition {
        self.partition
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.n_blocks
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.labels.len()
    }

    /// The canonical rank of the block of `s`.
    ///
    /// # Panics
    /// If `s` is out of range.
    pub fn rank(&self, s: StateId) -> u32 {
        self.labels[s.index()]
    }

    /// The canonical rank of every state's block.
    pub fn ranks(&self) -> &[u32] {
        &self.labels
    }

    /// The block of `s` in the plain partition.
    pub fn block_of(&self, s: StateId) -> BlockId {
        self.partition.block_of(s)
    }

    /// Whether every block lies inside a block of `coarser`.
    pub fn refines(&self, coarser: &CanonicalPartition) -> bool {
        self.partition.refines(&coarser.partition)
    }

    /// The coarsest common refinement, ordered lexicographically by the two ranks.
    ///
    /// # Panics
    /// If the partitions are over different numbers of states.
    pub fn intersect(&self, other: &CanonicalPartition) -> CanonicalPartition {
        assert_eq!(
            self.n_states(),
            other.n_states(),
            "partitions of different state spaces"
        );
        let keys: Vec<u64> = self
            .labels
            .iter()
            .zip(&other.labels)
            .map(|(&a, &b)| (u64::from(a) << 32) | u64::from(b))
            .collect();
        match Self::from_keys(&keys) {
            Ok(p) => p,
            Err(_) => unreachable!("a partition has at least one state"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_give_ranks_in_key_order() {
        let p = CanonicalPartition::from_keys(&[9, 3, 9, 5]).unwrap();
        assert_eq!(p.ranks(), &[2, 0, 2, 1]);
        assert_eq!(p.n_blocks(), 3);
        // the plain partition numbers by smallest state
        assert_eq!(p.block_of(StateId(0)), BlockId(0));
        let q = CanonicalPartition::from_keys(&[0, 0, 1, 1]).unwrap();
        let r = p.intersect(&q);
        assert_eq!(r.ranks(), &[2, 0, 3, 1]);
        assert!(r.refines(&p) && r.refines(&q));
        assert!(!p.refines(&q) && !q.refines(&p) && !p.refines(&r));
        assert_eq!((0..4).map(|s| r.rank(StateId(s))).collect::<Vec<_>>(), r.ranks());
    }
}
