//! The two phases: per-option partitions, their intersection and final refinement, the
//! reuse of per-option partitions when an option is added, and the reward refinement.

mod common;

use common::grid::{THREE_ROOMS_LONG, grid};
use hirl_mdp::random::strategies::arb_mdp;
use hirl_mdp::{Choice, FiniteMdp, Mdp, OptionId, StateId, StateSet};
use hirl_partition::{
    ChoiceModel, Dynamics, OptionSet, PartitionParams, Phase1, SubgoalOptions, build_partition, initial_blocks,
    initial_blocks_of, refine, reward_refinement, reward_violation, transition_violation,
};
use proptest::prelude::*;

fn all(m: &FiniteMdp) -> Vec<usize> {
    (0..m.n_actions()).collect()
}

/// States `0..n` that each end in the terminal state `n` with one reward, by one action.
fn ending(rewards: &[f64], gamma: f64) -> Dynamics {
    let n = rewards.len();
    let mut b = FiniteMdp::builder(n + 1, 1);
    for (s, &r) in rewards.iter().enumerate() {
        b.transition(s, 0, n, 1.0, r);
    }
    Dynamics::with_primitives(&b.terminal(n).build().unwrap(), gamma).unwrap()
}

/// An option's initial blocks tell apart where it can start, where it ends in its
/// subgoal, and where it can reach the subgoal from.
#[test]
fn initial_blocks_separate_the_states_that_reach_the_subgoal() {
    let set = |v: &[u32]| StateSet::from_states(5, v.iter().map(|&s| StateId(s))).unwrap();
    // available at 0, 1, 2 with the subgoal 3: from 0 it ends there, from 1 it ends in 4
    // (not a subgoal), from 2 it never ends; 3 and 4 cannot start it
    let rows = vec![vec![(StateId(3), 0.9)], vec![(StateId(4), 0.9)], vec![], vec![], vec![]];
    let option = ChoiceModel::from_rows(
        Choice::Option(OptionId(0)),
        set(&[0, 1, 2]),
        set(&[3]),
        &rows,
        vec![0.0; 5],
    )
    .unwrap();
    let d = Dynamics::new(0.9, StateSet::empty(5), vec![option]).unwrap();
    let blocks = initial_blocks(&d, 0).unwrap();
    let expected = vec![
        vec![StateId(0)],
        vec![StateId(1), StateId(2)],
        vec![StateId(3)],
        vec![StateId(4)],
    ];
    assert_eq!(blocks.partition().blocks(), expected.as_slice());
    // a terminal state is a block of its own kind, ranked first, apart from the states
    // where the option can do nothing (4)
    let mut terminal = StateSet::empty(5);
    terminal.insert(StateId(3));
    let d = Dynamics::new(0.9, terminal, d.choices().to_vec()).unwrap();
    let ranks = initial_blocks(&d, 0).unwrap();
    assert_eq!(ranks.partition().blocks(), expected.as_slice());
    assert_eq!(ranks.rank(StateId(3)), 0);
    assert_eq!(ranks.rank(StateId(4)), 1);
}

#[test]
fn rewards_exactly_epsilon_apart_share_a_block() {
    // 0 and 1 end in 2 with rewards 0 and 1/2
    let d = ending(&[0.0, 0.5], 0.9);
    let at = |epsilon: f64| {
        let params = PartitionParams {
            delta: 0.0,
            epsilon: Some(epsilon),
        };
        build_partition(&d, &[0], &params).unwrap().blocks.n_blocks()
    };
    assert_eq!(at(0.5), 2);
    assert_eq!(at(0.49), 3);
    assert_eq!(at(0.0), 3);
}

#[test]
fn parameters_and_cached_partitions_are_checked() {
    for (params, name) in [
        (
            PartitionParams {
                delta: -0.1,
                epsilon: None,
            },
            "delta",
        ),
        (
            PartitionParams {
                delta: f64::NAN,
                epsilon: None,
            },
            "delta",
        ),
        (
            PartitionParams {
                delta: 0.0,
                epsilon: Some(-0.1),
            },
            "epsilon",
        ),
        (
            PartitionParams {
                delta: 0.0,
                epsilon: Some(f64::NAN),
            },
            "epsilon",
        ),
    ] {
        let err = params.check().unwrap_err();
        assert!(
            matches!(err, hirl_partition::PartitionError::InvalidParameter { name: n, .. } if n == name),
            "{err:?}"
        );
    }
    assert!(PartitionParams::exact().check().is_ok());
    assert_eq!(Phase1::new(0.3).unwrap().delta(), 0.3);
    // a phase used on a model of another size computes the choice's partition again
    let small = |n: usize| {
        let mut b = FiniteMdp::builder(n, 1);
        for s in 0..n - 1 {
            b.transition(s, 0, s + 1, 1.0, 0.0);
        }
        b.terminal(n - 1);
        Dynamics::with_primitives(&b.build().unwrap(), 0.9).unwrap()
    };
    let mut phase1 = Phase1::new(0.0).unwrap();
    assert_eq!(phase1.compute(&small(5), 0).unwrap().n_states(), 5);
    assert_eq!(phase1.compute(&small(3), 0).unwrap().n_states(), 3);
    assert_eq!(phase1.get(0).unwrap().n_blocks(), 3);
}

#[test]
fn the_checks_report_the_largest_violation() {
    use hirl_mdp::BlockId;
    use hirl_partition::{RewardViolation, TransitionViolation};
    // 0 and 1 reach the terminal 3 with probabilities 1/2 and 3/4, else move to 2, which
    // stays; rewards 1, 2 and 0; with γ = 1/2, 0, 1 and 2 put 1/4, 3/8 and 0 into {3},
    // and 1/4, 1/8 and 1/2 into {0, 1, 2}: spreads of 3/8 both
    let mut b = FiniteMdp::builder(4, 1);
    b.transition(0, 0, 3, 0.5, 1.0).transition(0, 0, 2, 0.5, 1.0);
    b.transition(1, 0, 3, 0.75, 2.0).transition(1, 0, 2, 0.25, 2.0);
    b.transition(2, 0, 2, 1.0, 0.0).terminal(3);
    let d = Dynamics::with_primitives(&b.build().unwrap(), 0.5).unwrap();
    let p = hirl_mdp::Partition::from_labels(&[0, 0, 0, 1]).unwrap();
    // of equal spreads, the first target
    assert_eq!(
        transition_violation(&d, &[0], &p, 0.3).unwrap(),
        Some(TransitionViolation {
            choice: 0,
            block: BlockId(0),
            target: BlockId(0),
            spread: 0.375
        })
    );
    assert_eq!(transition_violation(&d, &[0], &p, 0.375).unwrap(), None);
    // {0, 1} alone: 1/4 against 1/8 into {2}, 1/4 against 3/8 into {3}
    let q = hirl_mdp::Partition::from_labels(&[0, 0, 1, 2]).unwrap();
    let v = transition_violation(&d, &[0], &q, 0.1).unwrap().unwrap();
    assert_eq!((v.block, v.target, v.spread), (BlockId(0), BlockId(1), 0.125));
    assert_eq!(transition_violation(&d, &[0], &q, 0.125).unwrap(), None);
    // rewards 1, 2 and 0 in one block, 1 and 2 in the other
    assert_eq!(
        reward_violation(&d, &[0], &p, 1.5).unwrap(),
        Some(RewardViolation {
            choice: 0,
            block: BlockId(0),
            spread: 2.0
        })
    );
    assert_eq!(reward_violation(&d, &[0], &p, 2.0).unwrap(), None);
    assert_eq!(reward_violation(&d, &[0], &q, 1.0).unwrap(), None);
    assert_eq!(reward_violation(&d, &[0], &q, 0.5).unwrap().unwrap().spread, 1.0);
    // the largest of several violations, the first of equal ones
    let pairs = hirl_mdp::Partition::from_labels(&[0, 0, 1, 1, 2]).unwrap();
    let worst = reward_violation(&ending(&[0.0, 1.0, 0.0, 3.0], 0.5), &[0], &pairs, 0.5)
        .unwrap()
        .unwrap();
    assert_eq!((worst.block, worst.spread), (BlockId(1), 3.0));
    let worst = reward_violation(&ending(&[0.0, 1.0, 0.0, 1.0], 0.5), &[0], &pairs, 0.5)
        .unwrap()
        .unwrap();
    assert_eq!((worst.block, worst.spread), (BlockId(0), 1.0));
    // a state that does not enter a block puts weight 0 there: 0 enters 3 and 1 enters 4
    let mut b = FiniteMdp::builder(5, 1);
    b.transition(0, 0, 2, 0.5, 0.0).transition(0, 0, 3, 0.5, 0.0);
    b.transition(1, 0, 2, 0.5, 0.0).transition(1, 0, 4, 0.5, 0.0);
    let apart = Dynamics::with_primitives(&b.terminal(2).terminal(3).terminal(4).build().unwrap(), 0.5).unwrap();
    let singles = hirl_mdp::Partition::from_labels(&[0, 0, 1, 2, 3]).unwrap();
    let v = transition_violation(&apart, &[0], &singles, 0.2).unwrap().unwrap();
    assert_eq!((v.block, v.target, v.spread), (BlockId(0), BlockId(2), 0.25));
    assert_eq!(transition_violation(&apart, &[0], &singles, 0.25).unwrap(), None);
    // the rounding allowance grows with the rewards: 5e-4 apart at 10⁶ is equal, at 1 not
    let pair = hirl_mdp::Partition::from_labels(&[0, 0, 1]).unwrap();
    assert_eq!(
        reward_violation(&ending(&[1e6, 1e6 + 5e-4], 0.5), &[0], &pair, 0.0).unwrap(),
        None
    );
    assert!(
        reward_violation(&ending(&[1.0, 1.0 + 5e-4], 0.5), &[0], &pair, 0.0)
            .unwrap()
            .is_some()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// With δ = 0 the coarsest stable refinement is unique, so intersecting the
    /// per-option partitions and refining gives what refining all at once gives.
    #[test]
    fn exact_combination_equals_refining_all_at_once(m in arb_mdp(25, 3)) {
        let d = Dynamics::with_primitives(&m, 0.9).unwrap();
        let mut phase1 = Phase1::new(0.0).unwrap();
        let combined = phase1.combine(&d, &all(&m)).unwrap();
        let direct = refine(&d, &all(&m), &initial_blocks_of(&d, &all(&m)).unwrap(), 0.0).unwrap().blocks;
        prop_assert_eq!(combined.partition(), direct.partition());
        // each per-option partition refines that option's initial blocks and is stable for it
        for c in all(&m) {
            let p = phase1.get(c).unwrap();
            prop_assert!(p.refines(&initial_blocks(&d, c).unwrap()));
            prop_assert_eq!(transition_violation(&d, &[c], p.partition(), 0.0).unwrap(), None);
            // the combination refines every per-option partition
            prop_assert!(combined.refines(p));
        }
    }

    /// Adding a choice reuses the partitions already computed and gives the same result
    /// as a fresh phase 1.
    #[test]
    fn adding_a_choice_gives_what_partitioning_from_scratch_gives(m in arb_mdp(25, 3), k in 0usize..3) {
        let delta = [0.0, 0.05, 0.3][k];
        let d = Dynamics::with_primitives(&m, 0.9).unwrap();
        let choices = all(&m);
        let (head, _) = choices.split_at(choices.len() - 1);
        let mut phase1 = Phase1::new(delta).unwrap();
        if !head.is_empty() {
            phase1.combine(&d, head).unwrap();
        }
        let grown = phase1.combine(&d, &choices).unwrap();
        let fresh = Phase1::new(delta).unwrap().combine(&d, &choices).unwrap();
        prop_assert_eq!(&grown, &fresh);
        prop_assert_eq!(transition_violation(&d, &choices, grown.partition(), delta).unwrap(), None);
    }

    /// Phase 2 makes the blocks ε-homogeneous in reward and keeps them δ-stable, and only
    /// ever splits.
    #[test]
    fn reward_refinement_is_homogeneous_stable_and_refines(m in arb_mdp(25, 3), k in 0usize..3, e in 0usize..3) {
        let delta = [0.0, 0.05, 0.3][k];
        let epsilon = [0.0, 0.2, 1.0][e];
        let d = Dynamics::with_primitives(&m, 0.9).unwrap();
        let choices = all(&m);
        let p1 = Phase1::new(delta).unwrap().combine(&d, &choices).unwrap();
        let p2 = reward_refinement(&d, &choices, &p1, epsilon, delta).unwrap();
        prop_assert!(p2.refines(&p1));
        prop_assert_eq!(reward_violation(&d, &choices, p2.partition(), epsilon).unwrap(), None);
        prop_assert_eq!(transition_violation(&d, &choices, p2.partition(), delta).unwrap(), None);
        let r = build_partition(&d, &choices, &PartitionParams { delta, epsilon: Some(epsilon) }).unwrap();
        prop_assert!(r.stable);
        prop_assert_eq!(r.blocks, p2);
    }
}

#[test]
fn subgoal_options_on_a_grid_give_coarse_reward_independent_blocks() {
    let g = grid(THREE_ROOMS_LONG, 0.1, 10.0);
    let n = g.mdp.n_states();
    let doors = StateSet::from_states(n, g.doors.iter().copied()).unwrap();
    let options = OptionSet::to_subgoals(&g.mdp, &doors, &SubgoalOptions::new(0.95)).unwrap();
    assert_eq!(options.len(), 2);
    let d = options.dynamics(&g.mdp, false).unwrap();
    let mut phase1 = Phase1::new(0.2).unwrap();
    let one = phase1.combine(&d, &[0]).unwrap();
    let both = phase1.combine(&d, &[0, 1]).unwrap();
    assert!(both.refines(&one));
    // far fewer blocks than states, and the goal (terminal) apart
    assert!(both.n_blocks() < n / 3, "{} blocks for {n} states", both.n_blocks());
    let goal_block = both.partition().block(both.block_of(g.goal));
    assert_eq!(goal_block, &[g.goal]);
    // each doorway is a subgoal: it is its option's target, kept apart from its neighbours
    for &door in &g.doors {
        let b = both.partition().block(both.block_of(door));
        assert!(b.iter().all(|&s| g.doors.contains(&s)), "door {door:?} shares {b:?}");
    }
    // the blocks are stable for both options, and the reward split for the task adds blocks
    assert_eq!(transition_violation(&d, &[0, 1], both.partition(), 0.2).unwrap(), None);
    let task = reward_refinement(&d, &[0, 1], &both, 1.0, 0.2).unwrap();
    assert!(task.n_blocks() >= both.n_blocks());
    assert!(task.refines(&both));
    // states of one block start the same options
    for b in task.partition().blocks() {
        for o in options.options() {
            assert!(b.iter().all(|&s| o.can_start(s) == o.can_start(b[0])));
        }
    }
}
