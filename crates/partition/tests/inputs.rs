//! Inputs that do not fit together are refused with an error that names them, never
//! answered with another state's numbers or a panic.

use hirl_mdp::{ActionId, BlockId, Choice, FiniteMdp, OptionId, Partition, StateId, StateSet, rng_stream};
use hirl_partition::{
    AbstractSmdp, ChoiceModel, Dynamics, OptionSet, PartitionLearner, PartitionLearning, SubgoalOptions, theorem2,
    theorem3,
};

/// `s → s + 1` with one action, the last state terminal.
fn chain(n: usize) -> FiniteMdp {
    let mut b = FiniteMdp::builder(n, 1);
    for s in 0..n - 1 {
        b.transition(s, 0, s + 1, 1.0, -1.0);
    }
    b.terminal(n - 1).initial_state(0);
    b.build().unwrap()
}

fn options_to(m: &FiniteMdp, n: usize, subgoal: u32) -> OptionSet {
    let goal = StateSet::from_states(n, [StateId(subgoal)]).unwrap();
    OptionSet::to_subgoals(m, &goal, &SubgoalOptions::new(0.9)).unwrap()
}

#[test]
fn an_action_the_model_does_not_have_is_an_error() {
    let mut b = FiniteMdp::builder(3, 2);
    b.transition(0, 0, 1, 1.0, 5.0)
        .transition(0, 1, 0, 1.0, 0.0)
        .transition(1, 0, 2, 1.0, 7.0)
        .terminal(2);
    let m = b.build().unwrap();
    // action 2 would read state 1's action 0 in the table
    let err = ChoiceModel::primitive(&m, ActionId(2), 0.9).unwrap_err();
    assert_eq!(err.to_string(), "action 2 is out of range: the MDP has 2 actions");
    assert!(ChoiceModel::primitive(&m, ActionId(1), 0.9).is_ok());
}

#[test]
fn an_option_model_of_another_size_is_an_error() {
    let (small, big) = (chain(3), chain(6));
    let of_small = options_to(&small, 3, 1);
    let of_big = options_to(&big, 6, 4);
    let target = StateSet::from_states(6, [StateId(4)]).unwrap();
    let err = ChoiceModel::from_option(
        &big,
        OptionId(0),
        &of_big.options()[0],
        &of_small.models()[0],
        target.clone(),
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "option model: expected 6 states, found 3");
    assert!(ChoiceModel::from_option(&big, OptionId(0), &of_big.options()[0], &of_big.models()[0], target).is_ok());
}

#[test]
fn row_starts_must_be_one_more_than_the_states_even_for_no_states() {
    let err = ChoiceModel::from_csr(
        Choice::Primitive(ActionId(0)),
        StateSet::empty(0),
        StateSet::empty(0),
        vec![],
        vec![],
        vec![],
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "choice 0, state 0: row starts are empty: they need one entry more than the states (value 0)"
    );
}

#[test]
fn theorem_2_refuses_an_abstract_smdp_of_other_dynamics() {
    let mut b = FiniteMdp::builder(3, 3);
    for a in 0..3 {
        b.transition(0, a, 1, 1.0, -1.0).transition(1, a, 2, 1.0, -1.0);
    }
    b.terminal(2);
    let three_actions = Dynamics::with_primitives(&b.build().unwrap(), 0.9).unwrap();
    let one_action = Dynamics::with_primitives(&chain(3), 0.9).unwrap();
    let smdp = AbstractSmdp::new(&three_actions, &Partition::discrete(3).unwrap(), &[0, 1, 2]).unwrap();
    assert_eq!(
        theorem2(&one_action, &smdp, &[0.0; 3], 1e-9).unwrap_err().to_string(),
        "choice 1 does not exist: there are 1 choices"
    );
    // over another number of states: the message names the abstract SMDP, not the values
    let four = Dynamics::with_primitives(&chain(4), 0.9).unwrap();
    let smdp4 = AbstractSmdp::new(&four, &Partition::discrete(4).unwrap(), &[0]).unwrap();
    assert_eq!(
        theorem2(&one_action, &smdp4, &[0.0; 3], 1e-9).unwrap_err().to_string(),
        "the abstract SMDP's partition: expected 3 states, found 4"
    );
    assert_eq!(
        theorem2(&one_action, &smdp4, &[0.0; 4], 1e-9).unwrap_err().to_string(),
        "optimal values: expected 3 states, found 4"
    );
}

#[test]
fn theorem_3_refuses_options_of_another_model() {
    let set = options_to(&chain(6), 6, 4);
    let choices = vec![vec![Choice::Option(OptionId(0))], vec![], vec![]];
    let goal = StateSet::from_states(3, [StateId(2)]).unwrap();
    let err = theorem3(&chain(3), set.options(), &choices, &goal, 0.9, 0.1).unwrap_err();
    assert_eq!(err.to_string(), "option: expected 3 states, found 6");
}

#[test]
fn the_learner_refuses_a_start_it_does_not_have() {
    let m = chain(4);
    let set = options_to(&m, 4, 2);
    let mut learner = PartitionLearner::new(
        &m,
        &set,
        &Partition::discrete(4).unwrap(),
        &[OptionId(0)],
        PartitionLearning {
            gamma: 0.9,
            ..PartitionLearning::default()
        },
    )
    .unwrap();
    let err = learner.episode_from(StateId(99), &mut rng_stream(1, 0)).unwrap_err();
    assert_eq!(err.to_string(), "state 99 is out of range: the MDP has 4 states");
    assert_eq!(learner.abstract_q(StateId(99), Choice::Primitive(ActionId(0))), None);
    assert!(learner.episode_from(StateId(0), &mut rng_stream(1, 0)).is_ok());
}

#[test]
fn a_mass_too_small_to_add_is_not_counted_twice() {
    // state 0's mass to state 2 is the smallest subnormal: halved over the block it
    // rounds to 0, which must not make the block's target look untouched
    let avail = StateSet::from_states(3, [StateId(0), StateId(1)]).unwrap();
    let rows = vec![vec![(StateId(2), 5e-324)], vec![(StateId(2), 0.5)], vec![]];
    let c = ChoiceModel::from_rows(
        Choice::Primitive(ActionId(0)),
        avail.clone(),
        avail,
        &rows,
        vec![0.0; 3],
    )
    .unwrap();
    let d = Dynamics::new(0.9, StateSet::from_states(3, [StateId(2)]).unwrap(), vec![c]).unwrap();
    let smdp = AbstractSmdp::new(&d, &Partition::from_labels(&[0, 0, 1]).unwrap(), &[0]).unwrap();
    assert_eq!(smdp.choices(BlockId(0))[0].transitions, vec![(BlockId(1), 0.25)]);
}
