//! The abstract SMDP over blocks: maps both ways, the exact quotient preserves optimal
//! values, and theorem 2 holds where its condition does.

mod common;

use common::lifted_mdp;
use hirl_mdp::random::strategies::arb_mdp;
use hirl_mdp::{ActionId, BlockId, Choice, FiniteMdp, Mdp, Partition, StateId, ValueIteration};
use hirl_partition::{
    AbstractSmdp, Dynamics, PartitionError, PartitionParams, build_partition, epsilon_p, theorem2, theorem2_bound,
};
use proptest::prelude::*;

const GAMMA: f64 = 0.9;

fn actions(m: &FiniteMdp) -> Vec<usize> {
    (0..m.n_actions()).collect()
}

fn check_quotient(m: &FiniteMdp) -> Result<(), TestCaseError> {
    let d = Dynamics::with_primitives(m, GAMMA).unwrap();
    let r = build_partition(&d, &actions(m), &PartitionParams::exact()).unwrap();
    prop_assert!(r.stable);
    let p = r.blocks.partition();
    let smdp = AbstractSmdp::new(&d, p, &actions(m)).unwrap();
    // maps both ways
    for b in (0..smdp.n_blocks()).map(BlockId::new) {
        for &s in smdp.states(b) {
            prop_assert_eq!(smdp.block_of(s), b);
        }
    }
    let sol = smdp.value_iteration(1e-12, 100_000).unwrap();
    prop_assert!(sol.converged);
    let lifted = smdp.lift(&sol.values);
    let flat = ValueIteration::new(GAMMA).epsilon(1e-12).solve(m).unwrap();
    for (s, (a, b)) in lifted.iter().zip(&flat.values).enumerate() {
        prop_assert!((a - b).abs() < 1e-8, "state {}: quotient {} vs {}", s, a, b);
    }
    // and the lifted block policy is optimal
    let policy = smdp.lift_policy(&sol.policy);
    let eval = hirl_partition::evaluate_choices(&d, &policy, 1e-12, 100_000, None).unwrap();
    for (a, b) in eval.values.iter().zip(&flat.values) {
        prop_assert!((a - b).abs() < 1e-7);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn exact_quotient_preserves_optimal_values(m in arb_mdp(25, 3)) {
        check_quotient(&m)?;
    }

    #[test]
    fn exact_quotient_of_lifted_models_preserves_optimal_values(k in 2usize..8, copies in 1usize..4, seed in any::<u64>()) {
        check_quotient(&lifted_mdp(k, copies, 2, seed))?;
    }

    /// Blocks whose states share an optimal action (and any split of those) satisfy the
    /// condition of the proof in docs/partition.md, and the bound then holds.
    #[test]
    fn theorem_2_bound_holds_when_blocks_share_an_optimal_action(m in arb_mdp(25, 3), seed in any::<u64>()) {
        let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
        let sol = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&m).unwrap();
        let n = m.n_states();
        let labels: Vec<(u32, u64, u64)> = StateId::all(n)
            .map(|s| {
                let best = sol.policy.action(s).map_or(u32::MAX, |a| a.0);
                let avail = ActionId::all(m.n_actions()).fold(0u64, |acc, a| (acc << 1) | u64::from(m.is_available(s, a)));
                // a coarse random grouping on top
                let bucket = (seed ^ (s.0 as u64).wrapping_mul(0x9E37_79B9)) % 2;
                (best, avail, bucket)
            })
            .collect();
        let p = Partition::from_labels(&labels).unwrap();
        let smdp = AbstractSmdp::new(&d, &p, &actions(&m)).unwrap();
        let t2 = theorem2(&d, &smdp, &sol.values, 1e-12).unwrap();
        prop_assert_eq!(t2.blocks_without_common_optimum, 0);
        prop_assert!(t2.within_bound, "{:?}", t2);
        prop_assert!((t2.epsilon_p - epsilon_p(&p, &sol.values)).abs() < 1e-15);
    }
}

#[test]
fn epsilon_p_is_half_the_largest_spread_inside_a_block() {
    let p = Partition::from_labels(&[0, 0, 1, 1, 2]).unwrap();
    // spreads 3, 1 and 0
    assert_eq!(epsilon_p(&p, &[1.0, 4.0, -2.0, -1.0, 7.0]), 1.5);
    assert_eq!(epsilon_p(&Partition::discrete(3).unwrap(), &[1.0, 5.0, 9.0]), 0.0);
    // 2 (1 + γ/(1−γ)) ε_P = 2 ε_P / (1 − γ)
    assert!((theorem2_bound(1.5, 0.9) - 30.0).abs() < 1e-12);
    assert!((theorem2_bound(1.5, 0.5) - 6.0).abs() < 1e-12);
}

/// Two actions that end in the terminal state 0 with one reward each, per state.
fn one_step(rewards: &[(f64, f64)]) -> FiniteMdp {
    let mut b = FiniteMdp::builder(rewards.len() + 1, 2);
    for (i, &(a, c)) in rewards.iter().enumerate() {
        b.transition(i + 1, 0, 0, 1.0, a).transition(i + 1, 1, 0, 1.0, c);
    }
    b.terminal(0);
    b.build().unwrap()
}

#[test]
fn theorem_2_tolerances_follow_the_values_and_the_solution() {
    // blocks {1, 2} and {3, 4} of states whose best actions differ: in the first by 1e-5,
    // inside the check's tolerance of 1e-6 · max |V*| = 1e-4; in the second by 1
    let m = one_step(&[
        (100.0, 100.0 - 1e-5),
        (100.0 - 1e-5, 100.0),
        (100.0, 99.0),
        (99.0, 100.0),
    ]);
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let v = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&m).unwrap().values;
    let smdp = AbstractSmdp::new(&d, &Partition::from_labels(&[0, 1, 1, 2, 2]).unwrap(), &[0, 1]).unwrap();
    let t2 = theorem2(&d, &smdp, &v, 1e-12).unwrap();
    assert_eq!(t2.blocks_without_common_optimum, 1, "{t2:?}");
    assert!((t2.loss - 0.5).abs() < 1e-9 && !t2.within_bound, "{t2:?}");
    // values of scale 1 and a loss of 5e-6 over a bound of 0: inside the slack the
    // tolerance of the block solution allows, 1e-6 · γ/(1 − γ) + 1e-6 ≈ 1e-5, when the
    // blocks are solved to 1e-6
    let m = one_step(&[(1.0, 1.0 - 1e-5), (1.0 - 1e-5, 1.0)]);
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let v = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&m).unwrap().values;
    let smdp = AbstractSmdp::new(&d, &Partition::from_labels(&[0, 1, 1]).unwrap(), &[0, 1]).unwrap();
    let loose = theorem2(&d, &smdp, &v, 1e-6).unwrap();
    assert_eq!((loose.epsilon_p, loose.bound), (0.0, 0.0));
    assert!((loose.loss - 5e-6).abs() < 1e-9 && loose.within_bound, "{loose:?}");
    let tight = theorem2(&d, &smdp, &v, 1e-12).unwrap();
    assert!(!tight.within_bound, "{tight:?}");
    // a loss of 1.1e-5 is past that slack of 1e-5, though within 1e-6 / γ / (1 − γ) + 1e-6
    let m = one_step(&[(1.0, 1.0 - 2.2e-5), (1.0 - 2.2e-5, 1.0)]);
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let v = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&m).unwrap().values;
    let smdp = AbstractSmdp::new(&d, &Partition::from_labels(&[0, 1, 1]).unwrap(), &[0, 1]).unwrap();
    let past = theorem2(&d, &smdp, &v, 1e-6).unwrap();
    assert!((past.loss - 1.1e-5).abs() < 1e-9 && !past.within_bound, "{past:?}");
}

#[test]
fn theorem_2_fails_without_a_common_optimal_action() {
    // states 1 and 2 have the same optimal value 0, but need opposite actions:
    // a pays 0 in 1 and −10 in 2, b the reverse; both end in the terminal state 0
    let mut b = FiniteMdp::builder(3, 2);
    b.transition(1, 0, 0, 1.0, 0.0).transition(1, 1, 0, 1.0, -10.0);
    b.transition(2, 0, 0, 1.0, -10.0).transition(2, 1, 0, 1.0, 0.0);
    b.terminal(0);
    let m = b.build().unwrap();
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let v = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&m).unwrap().values;
    let p = Partition::from_labels(&[0, 1, 1]).unwrap();
    let smdp = AbstractSmdp::new(&d, &p, &[0, 1]).unwrap();
    let t2 = theorem2(&d, &smdp, &v, 1e-12).unwrap();
    assert_eq!(t2.epsilon_p, 0.0);
    assert_eq!(t2.bound, 0.0);
    // the block averages both actions to −5
    assert!((t2.loss - 5.0).abs() < 1e-9, "{t2:?}");
    assert!(!t2.within_bound);
    assert_eq!(t2.blocks_without_common_optimum, 1);
}

#[test]
fn abstract_models_average_over_the_block() {
    // 0 and 1 move to the terminal state 2 with probability 1 and 0.5 (else stay)
    let mut b = FiniteMdp::builder(3, 1);
    b.transition(0, 0, 2, 1.0, 1.0);
    b.transition(1, 0, 2, 0.5, 3.0).transition(1, 0, 1, 0.5, 3.0);
    b.terminal(2);
    let m = b.build().unwrap();
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let p = Partition::from_labels(&[0, 0, 1]).unwrap();
    let smdp = AbstractSmdp::new(&d, &p, &[0]).unwrap();
    let c = &smdp.choices(BlockId(0))[0];
    assert!((c.reward - 2.0).abs() < 1e-12);
    assert_eq!(c.transitions.len(), 2);
    assert!((c.transitions[0].1 - 0.25 * GAMMA).abs() < 1e-12);
    assert!((c.transitions[1].1 - 0.75 * GAMMA).abs() < 1e-12);
    assert!(smdp.is_terminal(BlockId(1)) && smdp.choices(BlockId(1)).is_empty());
    assert_eq!(smdp.choice_kind(0), Some(Choice::Primitive(ActionId(0))));
    assert_eq!(smdp.choice_kind(1), None);
    // V(B0) = 2 + 0.25 γ V(B0) + 0.75 γ · 0: a sweep limit is kept to the sweep
    let capped = smdp.value_iteration(1e-12, 1).unwrap();
    assert_eq!((capped.iterations, capped.converged), (1, false));
    assert_eq!(capped.values, vec![2.0, 0.0]);
    let solved = smdp.value_iteration(1e-12, 10_000).unwrap();
    assert!(solved.converged && solved.iterations > 1);
    assert!(
        (solved.values[0] - 2.0 / (1.0 - 0.25 * GAMMA)).abs() < 1e-10,
        "{solved:?}"
    );
    assert_eq!(solved.policy, vec![Some(0), None]);
    // of two choices with equal backups the greedy policy takes the lower index
    let mut b = FiniteMdp::builder(2, 2);
    b.transition(0, 0, 1, 1.0, 1.0)
        .transition(0, 1, 1, 1.0, 1.0)
        .terminal(1);
    let m = b.build().unwrap();
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let smdp = AbstractSmdp::new(&d, &Partition::discrete(2).unwrap(), &[1, 0]).unwrap();
    assert_eq!(smdp.value_iteration(1e-12, 100).unwrap().policy, vec![Some(0), None]);
    // a block whose states cannot all start the choice is an error
    let mut b = FiniteMdp::builder(2, 2);
    b.transition(0, 0, 0, 1.0, 0.0).transition(1, 1, 1, 1.0, 0.0);
    let m = b.build().unwrap();
    let d = Dynamics::with_primitives(&m, GAMMA).unwrap();
    let p = Partition::trivial(2).unwrap();
    assert_eq!(
        AbstractSmdp::new(&d, &p, &[0, 1]).unwrap_err(),
        PartitionError::BlockWithoutChoice {
            block: BlockId(0),
            state: StateId(0)
        }
    );
    assert_eq!(
        AbstractSmdp::with_choices(&d, &p, &[vec![0]]).unwrap_err(),
        PartitionError::UnavailableChoice {
            state: StateId(1),
            choice: 0
        }
    );
}

#[test]
fn theorem_3_follows_an_option_until_it_stops() {
    use hirl_mdp::{DeterministicPolicy, MarkovOption, OptionId, StateSet};
    use hirl_partition::theorem3;
    // a chain 0 → 1 → 2 → 3 (the goal) by action 0; action 1 stays; action 2 moves 1 to 2
    // with probability 1/2, else stays
    let mut b = FiniteMdp::builder(4, 3);
    for s in 0..3 {
        b.transition(s, 0, s + 1, 1.0, 0.0).transition(s, 1, s, 1.0, 0.0);
    }
    b.transition(1, 2, 2, 0.5, 0.0)
        .transition(1, 2, 1, 0.5, 0.0)
        .terminal(3);
    let m = b.build().unwrap();
    // from 0, an option runs action 0 and stops in 1 with probability 1/2, in 2 for sure
    let start = StateSet::from_states(4, [StateId(0)]).unwrap();
    let go = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), Some(ActionId(0)), None]);
    let option = MarkovOption::new(&m, start, go, vec![0.0, 0.5, 1.0, 1.0]).unwrap();
    let choices = vec![
        vec![Choice::Option(OptionId(0))],
        vec![Choice::Primitive(ActionId(2))],
        vec![Choice::Primitive(ActionId(0))],
        vec![],
    ];
    let goal = StateSet::from_states(4, [StateId(3)]).unwrap();
    let g = 0.9;
    let t3 = theorem3(&m, &[option], &choices, &goal, g, 0.7).unwrap();
    // at a decision: h(2) = γ, h(1) = γ (h(2) + h(1)) / 2; the option in 1 goes on to 2,
    // where it stops: γ h(2); from 0 it enters 1 and stops or goes on with 1/2 each
    let h2 = g;
    let h1 = 0.5 * g * h2 / (1.0 - 0.5 * g);
    let h0 = g * (0.5 * h1 + 0.5 * g * h2);
    assert!(t3.converged);
    assert_eq!((t3.goal_states, t3.states_with_path, t3.satisfied), (1, 3, 2));
    assert!((t3.min_reach - h0).abs() < 1e-10, "{} against {h0}", t3.min_reach);
    assert!(!t3.holds && h0 < 0.7 && h1 > 0.7);
}

#[test]
fn theorem_3_ends_paths_where_episodes_end_and_refuses_unavailable_actions() {
    use hirl_mdp::StateSet;
    use hirl_partition::theorem3;
    // from 0, action 0 reaches 1 and ends the episode (done) though 1 is not terminal,
    // action 1 reaches 1 and goes on; 1 → 2, the goal, by action 0
    let mut b = FiniteMdp::builder(3, 2);
    b.transition_done(0, 0, 1, 1.0, 0.0, true).transition(0, 1, 1, 1.0, 0.0);
    b.transition(1, 0, 2, 1.0, 0.0).terminal(2);
    let m = b.build().unwrap();
    let goal = StateSet::from_states(3, [StateId(2)]).unwrap();
    let (go, on) = (Choice::Primitive(ActionId(0)), Choice::Primitive(ActionId(1)));
    // offered only action 0 in 0, the goal is out of reach from there
    let t3 = theorem3(&m, &[], &[vec![go], vec![go], vec![]], &goal, 0.9, 0.5).unwrap();
    assert_eq!((t3.states_with_path, t3.satisfied, t3.min_reach), (2, 1, 0.0));
    let t3 = theorem3(&m, &[], &[vec![go, on], vec![go], vec![]], &goal, 0.9, 0.5).unwrap();
    assert!(t3.holds && (t3.min_reach - 0.81).abs() < 1e-12, "{t3:?}");
    // the condition is strict: a reach probability equal to δ does not satisfy it
    let at = theorem3(&m, &[], &[vec![go, on], vec![go], vec![]], &goal, 0.9, t3.min_reach).unwrap();
    assert_eq!((at.satisfied, at.holds), (1, false));
    // an action past the model's last
    let past = Choice::Primitive(ActionId(2));
    let err = theorem3(&m, &[], &[vec![go, past], vec![go], vec![]], &goal, 0.9, 0.5).unwrap_err();
    assert!(
        matches!(err, PartitionError::UnavailableChoice { state: StateId(0), .. }),
        "{err:?}"
    );
    // action 1 is in range but not offered in 1
    let err = theorem3(&m, &[], &[vec![go], vec![on], vec![]], &goal, 0.9, 0.5).unwrap_err();
    assert!(
        matches!(err, PartitionError::UnavailableChoice { state: StateId(1), .. }),
        "{err:?}"
    );
}

#[test]
fn theorem_3_weighs_the_actions_of_a_stochastic_option_policy() {
    use hirl_mdp::{MarkovOption, OptionId, StateSet, StochasticPolicy};
    use hirl_partition::theorem3;
    // from 0, action 0 reaches the goal 1 with probability 1/2 and else stays, action 1
    // stays; the option takes action 0 with probability 1/4 and never stops before the
    // goal: v = γ (1/8 + 7/8 v)
    let mut b = FiniteMdp::builder(2, 2);
    b.transition(0, 0, 1, 0.5, 0.0).transition(0, 0, 0, 0.5, 0.0);
    b.transition(0, 1, 0, 1.0, 0.0).terminal(1);
    let m = b.build().unwrap();
    let policy = StochasticPolicy::for_model(&m, vec![0.25, 0.75, 0.0, 0.0]).unwrap();
    let start = StateSet::from_states(2, [StateId(0)]).unwrap();
    let option = MarkovOption::new(&m, start, policy, vec![0.0, 1.0]).unwrap();
    let goal = StateSet::from_states(2, [StateId(1)]).unwrap();
    let g = 0.9;
    let choices = [vec![Choice::Option(OptionId(0))], vec![]];
    let t3 = theorem3(&m, &[option], &choices, &goal, g, 0.5).unwrap();
    let v = 0.125 * g / (1.0 - 0.875 * g);
    assert!(t3.converged && t3.holds);
    assert!((t3.min_reach - v).abs() < 1e-10, "{} against {v}", t3.min_reach);
}

#[test]
fn theorem_3_reports_reach_probabilities_that_have_not_settled() {
    use hirl_mdp::StateSet;
    use hirl_partition::theorem3;
    // at γ = 1, state 0 enters the goal with probability p per step and stays otherwise:
    // after k sweeps from zero the reach probability is 1 − (1 − p)^k, and it still moves
    // by about p e^{−1} per sweep after the 10^6 sweeps allowed
    let p = 1e-6;
    let mut b = FiniteMdp::builder(2, 1);
    b.transition(0, 0, 1, p, 0.0)
        .transition(0, 0, 0, 1.0 - p, 0.0)
        .terminal(1);
    let m = b.build().unwrap();
    let goal = StateSet::from_states(2, [StateId(1)]).unwrap();
    let choices = [vec![Choice::Primitive(ActionId(0))], vec![]];
    let t3 = theorem3(&m, &[], &choices, &goal, 1.0, 0.5).unwrap();
    let after = 1.0 - (1e6 * (-p).ln_1p()).exp();
    assert!(!t3.converged && t3.holds, "{t3:?}");
    assert!((t3.min_reach - after).abs() < 1e-8, "{} against {after}", t3.min_reach);
}
