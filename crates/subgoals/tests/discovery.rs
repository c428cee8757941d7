//! The discovery API: thresholds, determinism, errors, and agreement of the two methods
//! on the three-rooms world.

mod common;

use common::*;
use hirl_gridworld::{GridState, Place};
use hirl_mdp::{ActionId, DeterministicPolicy, FiniteMdp, Mdp, MdpError, StateId, rng_stream};
use hirl_subgoals::{
    Aggregate, SubgoalDiscovery, SubgoalError, SubgoalParams, Subgoals, discover_exhaustive, discover_monte_carlo,
};

#[test]
fn the_same_seed_gives_the_same_subgoals_and_another_seed_other_samples() {
    let w = world(TWO_ROOMS);
    let pi = optimal(&w, 1.0);
    let params = SubgoalParams::new(5.0);
    let run = |seed| discover_monte_carlo(&w, &pi, 300, params, &mut rng_stream(seed, 0)).unwrap();
    let a = run(9);
    assert_eq!(a, run(9));
    assert_eq!(a.samples, 300);
    let b = run(10);
    assert_ne!(a.counts, b.counts);
    // exhaustive needs no seed and reports no samples
    let e = discover_exhaustive(&w, &pi, params).unwrap();
    assert_eq!(e.samples, 0);
    assert_eq!(e, discover_exhaustive(&w, &pi, params).unwrap());
}

#[test]
fn thresholds_rankings_and_statistics_agree() {
    let w = world(TWO_ROOMS);
    let pi = optimal(&w, 1.0);
    let found = discover_exhaustive(&w, &pi, SubgoalParams::new(1.5)).unwrap();
    let ranked = found.ranked();
    assert!(ranked.windows(2).all(|p| p[0].1 >= p[1].1));
    let above: Vec<StateId> = ranked.iter().filter(|r| r.1 > 1.5).map(|r| r.0).collect();
    let mut sorted = above.clone();
    sorted.sort();
    assert_eq!(found.subgoals.iter().collect::<Vec<_>>(), sorted);
    assert_eq!(found.above(1.5), found.subgoals);
    assert!(found.above(1e9).is_empty());
    let (mean, std) = found.ratio_stats();
    let xs: Vec<f64> = ranked.iter().map(|r| r.1).collect();
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    assert!((mean - m).abs() < 1e-12);
    assert!(std > 0.0 && std < xs[0]);
    let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64;
    assert!((std - var.sqrt()).abs() < 1e-12, "{std} against {}", var.sqrt());
    let rho = found.spread_threshold(2.0);
    assert!((rho - (mean + 2.0 * std)).abs() < 1e-12);
    // a state whose ratio is the threshold is not above it
    let (top, top_ratio) = ranked[0];
    assert!(found.above(top_ratio - 1e-9).contains(top) && !found.above(top_ratio).contains(top));
    // ratios of 1 and below (no jump anywhere) still give a threshold above 1, as `ρ` must be
    let flat = Subgoals {
        ratios: found.ratios.iter().map(|r| r.map(|_| 1.0)).collect(),
        ..found.clone()
    };
    assert_eq!(flat.ratio_stats(), (1.0, 0.0));
    let floor = flat.spread_threshold(2.0);
    assert!(floor > 1.0 && floor < 1.0 + 1e-12, "{floor}");
    assert!(flat.clone().with_rho(floor).unwrap().subgoals.is_empty());
    let again = found.clone().with_rho(rho).unwrap();
    assert_eq!(again.subgoals, found.above(rho));
    assert_eq!(again.rho, rho);
    assert!(found.clone().with_rho(1.0).is_err());
    // under a deterministic policy a state has a ratio exactly when some path arrives
    // there (C > 0) and goes on (it is not terminal)
    for s in StateId::all(w.n_states()) {
        let interior = found.counts[s.index()] > 0.0 && !w.is_terminal(s);
        assert_eq!(found.ratio(s).is_some(), interior, "{:?}", w.cell_of(s));
    }
}

#[test]
fn bad_parameters_and_policies_are_errors_naming_them() {
    let w = world(TWO_ROOMS);
    let pi = optimal(&w, 1.0);
    for rho in [1.0, 0.5, f64::NAN] {
        let err = discover_exhaustive(&w, &pi, SubgoalParams::new(rho)).unwrap_err();
        assert!(
            matches!(err, SubgoalError::InvalidParameter { name: "rho", .. }),
            "{err:?}"
        );
    }
    let err = discover_exhaustive(
        &w,
        &pi,
        SubgoalParams {
            max_steps: Some(0),
            ..SubgoalParams::new(2.0)
        },
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "parameter max_steps = 0 is invalid: must be at least 1"
    );
    let short = DeterministicPolicy::new(vec![Some(ActionId(0)); 3]);
    assert_eq!(
        discover_exhaustive(&w, &short, SubgoalParams::new(2.0)).unwrap_err(),
        SubgoalError::Mdp(MdpError::Length {
            what: "policy",
            expected: 55,
            found: 3
        })
    );
    // a model with one terminal state: nowhere to start a path
    let mut b = FiniteMdp::builder(2, 1);
    b.transition(0, 0, 1, 1.0, 0.0).terminal(1).initial_state(0);
    let m = b.build().unwrap();
    let pi = DeterministicPolicy::new(vec![Some(ActionId(0)), None]);
    let d = SubgoalDiscovery::new(&m, &pi, SubgoalParams::new(2.0)).unwrap();
    assert_eq!(d.monte_carlo(5, &mut rng_stream(0, 0)).unwrap().samples, 5);
    let d = SubgoalDiscovery::new(
        &AllTerminal,
        &DeterministicPolicy::new(vec![None]),
        SubgoalParams::new(2.0),
    )
    .unwrap();
    assert_eq!(
        d.monte_carlo(5, &mut rng_stream(0, 0)).unwrap_err(),
        SubgoalError::NoStartState
    );
    assert!(d.exhaustive().unwrap().subgoals.is_empty());
}

#[test]
fn a_path_that_ends_on_arrival_gives_no_position_there() {
    // 4 -> 3 -> 1 -> 2 (terminal); 0 -> 1 ends the episode on arrival (done)
    let mut b = FiniteMdp::builder(5, 1);
    b.transition_done(0, 0, 1, 1.0, 0.0, true)
        .transition(1, 0, 2, 1.0, 0.0)
        .transition(3, 0, 1, 1.0, 0.0)
        .transition(4, 0, 3, 1.0, 0.0)
        .terminal(2)
        .initial_state(4);
    let m = b.build().unwrap();
    let act = Some(ActionId(0));
    let pi = DeterministicPolicy::new(vec![act, act, None, act, act]);
    let d = SubgoalDiscovery::new(&m, &pi, SubgoalParams::new(1.5)).unwrap();
    let exact = d.exhaustive().unwrap();
    // arrivals: at 1 from the paths of 0, 3 and 4; at 2 from those of 1, 3 and 4
    assert_eq!(exact.counts, vec![0.0, 3.0, 3.0, 1.0, 0.0]);
    // state 1 sits inside the paths from 3 and 4 only, as (3, 1, 2): (3 − 1) / max(1, 0);
    // the path from 0 stops at 1, so (0, 1, 2), whose ratio would be 3, is no position
    assert_eq!(exact.ratio(StateId(1)), Some(2.0));
    let p = |v: &[u32]| v.iter().map(|&s| StateId(s)).collect::<Vec<_>>();
    let paths = vec![p(&[0, 1]), p(&[1, 2]), p(&[3, 1, 2]), p(&[4, 3, 1, 2])];
    let sampled = d.from_paths(&paths).unwrap();
    assert_eq!(sampled.counts, exact.counts);
    assert_eq!(sampled.ratio(StateId(1)), Some(2.0));
}

#[test]
fn given_paths_must_be_paths_of_the_policy_chain() {
    // 0 -> 1 -> 2 (terminal), and 3 -> 1; the policy takes action 0 everywhere
    let mut b = FiniteMdp::builder(4, 1);
    b.transition(0, 0, 1, 1.0, 0.0)
        .transition(1, 0, 2, 1.0, 0.0)
        .transition(3, 0, 1, 1.0, 0.0)
        .terminal(2)
        .initial_state(0);
    let m = b.build().unwrap();
    let pi = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), None, Some(ActionId(0))]);
    let d = SubgoalDiscovery::new(&m, &pi, SubgoalParams::new(2.0)).unwrap();
    let p = |v: &[u32]| v.iter().map(|&s| StateId(s)).collect::<Vec<_>>();
    let good = vec![p(&[0, 1, 2]), p(&[3, 1, 2]), p(&[1])];
    let found = d.from_paths(&good).unwrap();
    // three start states, three paths: every arrival counts once
    assert_eq!(found.counts, vec![0.0, 2.0, 2.0, 0.0]);
    assert_eq!(d.sampled_counts(&good).unwrap(), found.counts);
    assert_eq!(found.samples, 3);
    // the longest path has 2 moves, under the horizon of |S| = 4; a path of exactly the
    // horizon counts as cut off
    assert_eq!((found.steps, found.stationary), (2, true));
    let short = SubgoalParams {
        max_steps: Some(2),
        ..SubgoalParams::new(2.0)
    };
    let cut = SubgoalDiscovery::new(&m, &pi, short)
        .unwrap()
        .from_paths(&good)
        .unwrap();
    assert_eq!((cut.steps, cut.stationary), (2, false));
    let message = |paths: Vec<Vec<StateId>>| d.from_paths(&paths).unwrap_err().to_string();
    assert_eq!(
        message(vec![p(&[0, 1]), vec![]]),
        "path 1, position 0: the path is empty: it needs at least its start state"
    );
    assert_eq!(
        message(vec![p(&[0, 7])]),
        "path 0, position 1: state 7 is out of range: the model has 4 states"
    );
    assert_eq!(
        message(vec![p(&[9])]),
        "path 0, position 0: state 9 is out of range: the model has 4 states"
    );
    assert_eq!(
        message(vec![p(&[0, 2])]),
        "path 0, position 1: state 0 -> 2 is not a move the policy can make (probability 0, or a stay)"
    );
    assert_eq!(
        message(vec![p(&[0, 0, 1])]),
        "path 0, position 1: state 0 -> 0 is not a move the policy can make (probability 0, or a stay)"
    );
    assert_eq!(
        message(vec![p(&[3, 1, 2, 1])]),
        "path 0, position 3: the path goes on after it ended in state 2"
    );
    assert!(d.sampled_counts(&[p(&[1, 0])]).is_err());
    // sampled paths always pass the check
    let sampled = d.sample_paths(50, &mut rng_stream(3, 0)).unwrap();
    assert!(d.check_paths(&sampled).is_ok());
}

#[test]
fn on_a_policy_that_cycles_the_exhaustive_method_is_the_limit_of_the_sampled_one() {
    // 0 ↔ 1 for ever, 2 → 0, 3 → 1, nothing terminal: every path runs to H = |S| = 4 moves
    let mut b = FiniteMdp::builder(4, 1);
    b.transition(0, 0, 1, 1.0, 0.0)
        .transition(1, 0, 0, 1.0, 0.0)
        .transition(2, 0, 0, 1.0, 0.0)
        .transition(3, 0, 1, 1.0, 0.0)
        .initial_state(2);
    let m = b.build().unwrap();
    let pi = DeterministicPolicy::new(vec![Some(ActionId(0)); 4]);
    for aggregate in [Aggregate::Mean, Aggregate::Max] {
        let params = SubgoalParams {
            aggregate,
            ..SubgoalParams::new(2.0)
        };
        let d = SubgoalDiscovery::new(&m, &pi, params).unwrap();
        let ex = d.exhaustive().unwrap();
        assert_eq!(
            (ex.counts.clone(), ex.steps, ex.stationary),
            (vec![8.0, 8.0, 0.0, 0.0], 4, false)
        );
        let mc = d.monte_carlo(20_000, &mut rng_stream(1, 0)).unwrap();
        for s in 0..4 {
            assert!(
                (ex.counts[s] - mc.counts[s]).abs() < 0.2,
                "{s}: {:?} {:?}",
                ex.counts,
                mc.counts
            );
            match (ex.ratios[s], mc.ratios[s]) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 0.2 * a.max(1.0), "{s}: {a} {b}"),
                (None, None) => {}
                other => panic!("state {s}: exhaustive and sampled ratios differ: {other:?}"),
            }
        }
        assert!(ex.ratios[0].is_some() && ex.ratios[1].is_some());
        assert_eq!(ex.subgoals, mc.subgoals);
    }
}

/// A computed model whose only state is terminal (stored models refuse to be built so).
struct AllTerminal;

impl Mdp for AllTerminal {
    fn n_states(&self) -> usize {
        1
    }
    fn n_actions(&self) -> usize {
        1
    }
    fn is_terminal(&self, _: StateId) -> bool {
        true
    }
    fn is_available(&self, _: StateId, _: ActionId) -> bool {
        false
    }
    fn transitions(&self, _: StateId, _: ActionId) -> impl Iterator<Item = hirl_mdp::Transition> + '_ {
        std::iter::empty()
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        vec![(StateId(0), 1.0)]
    }
}

/// On the three-rooms world, with the optimal policy, the Monte Carlo method with
/// enough paths finds the exhaustive method's strongest subgoals, and those lie at the
/// layout's bottlenecks and task steps.
#[test]
fn three_rooms_monte_carlo_finds_the_exhaustive_subgoals() {
    let w = world(THREE_ROOMS);
    let pi = optimal(&w, 0.99);
    let d = SubgoalDiscovery::new(&w, &pi, SubgoalParams::new(2.0)).unwrap();
    let exact = d.exhaustive().unwrap();
    let (mean, std) = exact.ratio_stats();
    let strong = exact.above(mean + 2.0 * std);
    assert!(strong.len() >= 4, "{strong:?}");
    let sampled = d.monte_carlo(3000, &mut rng_stream(2, 0)).unwrap();
    let (m2, s2) = sampled.ratio_stats();
    let found = sampled.above(m2 + 2.0 * s2);
    let missed: Vec<_> = strong
        .iter()
        .filter(|s| !found.contains(*s))
        .map(|s| w.state(s))
        .collect();
    assert!(missed.is_empty(), "missed {missed:?}");
    // the strongest subgoals are carried-object states next to doorways and the drop
    // and pickup cells
    let top: Vec<GridState> = exact.ranked()[..4].iter().map(|r| w.state(r.0).unwrap()).collect();
    for s in &top {
        let GridState::At {
            place: Place::Cell(_), ..
        } = s
        else {
            panic!("{s:?}")
        };
    }
    assert!(w.state(StateId::new(w.n_states() - 1)) == Some(GridState::Delivered));
    assert_eq!(exact.ratio(StateId::new(w.n_states() - 1)), None);
}
