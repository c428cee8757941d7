//! The abstract SMDP over the blocks of a partition.
//!
//! Block `B` offers the choices of its action set `A(B)`; the model of a choice is the
//! average over the states of the block (uniform weights):
//!
//! ```text
//! F̄(B'|B,c) = (1/|B|) Σ_{s∈B} Σ_{x∈B'} F(x|s,c)        R̄(B,c) = (1/|B|) Σ_{s∈B} R(s,c)
//! ```
//!
//! For a partition δ-stable and ε-homogeneous for the choices of `A(B)`, every state of
//! `B` is within δ (per target block) and ε of these averages, and for δ = ε = 0 they are
//! the exact quotient. Maps go both ways: [`AbstractSmdp::block_of`] (state → block) and
//! [`AbstractSmdp::states`] (block → states), and values and policies are lifted from
//! blocks to states by [`AbstractSmdp::lift`] and [`AbstractSmdp::lift_policy`].

use crate::dynamics::Dynamics;
use crate::error::{PartitionError, Result, check_positive};
use hirl_mdp::{BlockId, Choice, Partition, StateId};

/// The model of one choice in one block.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockChoice {
    /// Index of the choice in the dynamics.
    pub choice: usize,
    /// `R̄(B, c)`.
    pub reward: f64,
    /// `F̄(·|B, c)` as `(block, mass)` in increasing block order.
    pub transitions: Vec<(BlockId, f64)>,
}

/// The SMDP over the blocks of a partition.
#[derive(Debug, Clone, PartialEq)]
pub struct AbstractSmdp {
    partition: Partition,
    terminal: Vec<bool>,
    choices: Vec<Vec<BlockChoice>>,
    chosen: Vec<Choice>,
}

/// The result of [`AbstractSmdp::value_iteration`].
#[derive(Debug, Clone, PartialEq)]
pub struct AbstractSolution {
    /// `V*_P(B)` per block.
    pub values: Vec<f64>,
    /// The greedy choice (dynamics index) per block, the lowest index of equal backups; `None`
    /// for terminal blocks.
    pub policy: Vec<Option<usize>>,
    /// Sweeps done.
    pub iterations: usize,
    /// Sup-norm change of the last sweep.
    pub residual: f64,
    /// Whether the residual met the tolerance.
    pub converged: bool,
}

impl AbstractSmdp {
    /// The abstract SMDP whose blocks offer the choices of `in_use` that every one of
    /// their states can start.
    ///
    /// # Errors
    /// The errors of the choice list; [`PartitionError::StateCount`];
    /// [`PartitionError::BlockWithoutChoice`] for a block of non-terminal states where no
    /// choice of `in_use` is available everywhere.
    pub fn new(dynamics: &Dynamics, partition: &Partition, in_use: &[usize]) -> Result<Self> {
        let in_use = dynamics.checked_choices(in_use)?;
        dynamics.check_partition_size(partition.n_states())?;
        let sets: Vec<Vec<usize>> = partition
            .blocks()
            .iter()
            .map(|block| {
                in_use
                    .iter()
                    .copied()
                    .filter(|&c| block.iter().all(|&s| dynamics.choice(c).available().contains(s)))
                    .collect()
            })
            .collect();
        Self::with_choices(dynamics, partition, &sets)
    }

    /// The abstract SMDP with the given action set per block (dynamics indices).
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for a partition or a list of sets of the wrong size;
    /// [`PartitionError::UnknownChoice`]; [`PartitionError::UnavailableChoice`] for a
    /// choice some state of its block cannot start;
    /// [`PartitionError::BlockWithoutChoice`] for a non-terminal block without choices.
    pub fn with_choices(dynamics: &Dynamics, partition: &Partition, sets: &[Vec<usize>]) -> Result<Self> {
        dynamics.check_partition_size(partition.n_states())?;
        if sets.len() != partition.n_blocks() {
            return Err(PartitionError::StateCount {
                what: "action sets (one per block)",
                expected: partition.n_blocks(),
                found: sets.len(),
            });
        }
        let nb = partition.n_blocks();
        let mut terminal = Vec::with_capacity(nb);
        let mut choices = Vec::with_capacity(nb);
        let mut acc = vec![0.0f64; nb];
        let mut touched: Vec<usize> = Vec::new();
        let mut seen = vec![false; nb];
        for (b, block) in partition.blocks().iter().enumerate() {
            let term = block.iter().all(|&s| dynamics.terminal().contains(s));
            terminal.push(term);
            let mut list = Vec::with_capacity(sets[b].len());
            if term {
                choices.push(list);
                continue;
            }
            if sets[b].is_empty() {
                return Err(PartitionError::BlockWithoutChoice {
                    block: BlockId::new(b),
                    state: block[0],
                });
            }
            let w = 1.0 / block.len() as f64;
            for &c in &sets[b] {
                if c >= dynamics.n_choices() {
                    return Err(PartitionError::UnknownChoice {
                        choice: c,
                        n_choices: dynamics.n_choices(),
                    });
                }
                let m = dynamics.choice(c);
                let mut reward = 0.0;
                for &s in block {
                    if !m.available().contains(s) {
                        return Err(PartitionError::UnavailableChoice { state: s, choice: c });
                    }
                    reward += w * m.reward(s);
                    for &(x, f) in m.row(s) {
                        let t = partition.block_of(x).index();
                        if !seen[t] {
                            seen[t] = true;
                            touched.push(t);
                        }
                        acc[t] += w * f;
                    }
                }
                touched.sort_unstable();
                let transitions = touched.iter().map(|&t| (BlockId::new(t), acc[t])).collect();
                for &t in &touched {
                    acc[t] = 0.0;
                    seen[t] = false;
                }
                touched.clear();
                list.push(BlockChoice {
                    choice: c,
                    reward,
                    transitions,
                });
            }
            choices.push(list);
        }
        let chosen = dynamics.choices().iter().map(|m| m.choice()).collect();
        Ok(Self {
            partition: partition.clone(),
            terminal,
            choices,
            chosen,
        })
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.partition.n_blocks()
    }

    /// The partition.
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// The block of state `s`.
    pub fn block_of(&self, s: StateId) -> BlockId {
        self.partition.block_of(s)
    }

    /// The states of block `b`, in increasing order.
    pub fn states(&self, b: BlockId) -> &[StateId] {
        self.partition.block(b)
    }

    /// Whether block `b` holds terminal states.
    pub fn is_terminal(&self, b: BlockId) -> bool {
        self.terminal[b.index()]
    }

    /// The choices of block `b` with their averaged models.
    pub fn choices(&self, b: BlockId) -> &[BlockChoice] {
        &self.choices[b.index()]
    }

    /// What dynamics choice `c` is (option or primitive).
    pub fn choice_kind(&self, c: usize) -> Option<Choice> {
        self.chosen.get(c).copied()
    }

    /// Value iteration on the blocks: `V(B) = max_c [R̄(B,c) + Σ_B' F̄(B'|B,c) V(B')]`.
    ///
    /// # Errors
    /// [`PartitionError::InvalidParameter`] for a tolerance that is not positive.
    ///
    /// # Complexity
    /// O(abstract transitions) per sweep; the masses sum to at most γ, so the sweeps
    /// contract by γ.
    pub fn value_iteration(&self, epsilon: f64, max_iterations: usize) -> Result<AbstractSolution> {
        check_positive("epsilon", epsilon)?;
        let nb = self.n_blocks();
        let mut v = vec![0.0; nb];
        let (mut residual, mut iterations) = (f64::INFINITY, 0);
        while iterations < max_iterations {
            residual = 0.0f64;
            // Gauss–Seidel in block order
            for b in 0..nb {
                if self.terminal[b] {
                    continue;
                }
                let best = self.choices[b]
                    .iter()
                    .map(|c| backup(c, &v))
                    .fold(f64::NEG_INFINITY, f64::max);
                residual = residual.max((best - v[b]).abs());
                v[b] = best;
            }
            iterations += 1;
            if residual <= epsilon {
                break;
            }
        }
        let policy = (0..nb)
            .map(|b| {
                let mut best: Option<(usize, f64)> = None;
                for c in &self.choices[b] {
                    let q = backup(c, &v);
                    if best.is_none_or(|(_, x)| q > x) {
                        best = Some((c.choice, q));
                    }
                }
                best.map(|(c, _)| c)
            })
            .collect();
        Ok(AbstractSolution {
            values: v,
            policy,
            iterations,
            residual,
            converged: residual <= epsilon,
        })
    }

    /// Block values as state values: `V(s) = V(block_of(s))`.
    ///
    /// # Panics
    /// If `block_values` has fewer entries than blocks.
    pub fn lift(&self, block_values: &[f64]) -> Vec<f64> {
        self.partition
            .labels()
            .iter()
            .map(|b| block_values[b.index()])
            .collect()
    }

    /// A block policy as a state policy.
    ///
    /// # Panics
    /// If `block_policy` has fewer entries than blocks.
    pub fn lift_policy(&self, block_policy: &[Option<usize>]) -> Vec<Option<usize>> {
        self.partition
            .labels()
            .iter()
            .map(|b| block_policy[b.index()])
            .collect()
    }
}

#[inline]
fn backup(c: &BlockChoice, v: &[f64]) -> f64 {
    c.reward + c.transitions.iter().map(|&(t, f)| f * v[t.index()]).sum::<f64>()
}
