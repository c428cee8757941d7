//! MaxEnt IRL: equivalences that pin the recursion down (path enumeration, the two
//! kernels, goal conditioning, horizons, padding), determinism, and every input error.

mod common;

use hirl_maxent::grid::{Grid8, blob_features};
use hirl_maxent::{
    Demonstration, ExponentiatedGradient, Features, FinalState, Kernel, Lengths, MaxEntError, MaxEntParams,
    MaxEntProblem, SoftPolicy,
};
use hirl_mdp::random::{RandomMdp, random_mdp};
use hirl_mdp::{ActionId, FiniteMdp, Mdp, StateId, rng_stream};
use rand::RngExt;

/// A random deterministic model (one outcome per action), with terminal states and,
/// optionally, `done` outcomes.
fn deterministic(n: usize, a: usize, done_prob: f64, seed: u64) -> FiniteMdp {
    let shape = RandomMdp {
        max_branching: 1,
        terminal_prob: 0.15,
        done_prob,
        ..RandomMdp::new(n, a)
    };
    random_mdp(&shape, seed)
}

fn random_features(rows: usize, k: usize, seed: u64) -> Vec<f64> {
    let mut rng = rng_stream(seed, 9);
    (0..rows * k).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect()
}

fn random_theta(k: usize, seed: u64) -> Vec<f64> {
    let mut rng = rng_stream(seed, 10);
    (0..k).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect()
}

/// Demonstrations sampled from the soft-optimal policy of `theta`, from random live starts.
fn sampled_demos<M: Mdp>(
    model: &M,
    features: &Features,
    theta: &[f64],
    params: &MaxEntParams,
    goal: Option<StateId>,
    count: usize,
    seed: u64,
) -> Vec<Demonstration> {
    let pi = SoftPolicy::new(model, features, theta, params, goal).unwrap();
    let live: Vec<StateId> = StateId::all(model.n_states())
        .filter(|&s| !model.is_terminal(s) && Some(s) != goal)
        .collect();
    let mut rng = rng_stream(seed, 11);
    (0..count)
        .map(|_| {
            let start = live[rng.random_range(0..live.len())];
            pi.sample(model, start, &mut rng).unwrap()
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn assert_close_all(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(close(*x, *y, tol), "{what}[{i}]: {x} vs {y}");
    }
}

/// `log Σ exp(θᵀf)` and `E[f]` over every action sequence of `h` steps from `s`
/// (stopping early in terminal states and after `done` outcomes): Ziebart et al. (2008)'s
/// path distribution, by brute force.
fn enumerate(model: &FiniteMdp, features: &Features, theta: &[f64], s: StateId, h: usize) -> (f64, Vec<f64>) {
    let k = features.n_features();
    let mut paths: Vec<Vec<f64>> = Vec::new();
    fn walk(model: &FiniteMdp, features: &Features, s: StateId, left: usize, f: Vec<f64>, out: &mut Vec<Vec<f64>>) {
        if left == 0 || model.is_terminal(s) {
            out.push(f);
            return;
        }
        for a in model.actions(s) {
            let t = model.row(s, a)[0];
            let mut g = f.clone();
            for (x, y) in g.iter_mut().zip(features.row(s, a)) {
                *x += y;
            }
            if t.done {
                out.push(g);
            } else {
                walk(model, features, t.next, left - 1, g, out);
            }
        }
    }
    walk(model, features, s, h, vec![0.0; k], &mut paths);
    let scores: Vec<f64> = paths
        .iter()
        .map(|f| f.iter().zip(theta).map(|(a, b)| a * b).sum())
        .collect();
    let m = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let z: f64 = scores.iter().map(|x| (x - m).exp()).sum();
    let mut ef = vec![0.0; k];
    for (f, sc) in paths.iter().zip(&scores) {
        let p = (sc - m).exp() / z;
        for (e, x) in ef.iter_mut().zip(f) {
            *e += p * x;
        }
    }
    (m + z.ln(), ef)
}

#[test]
fn on_deterministic_dynamics_it_is_the_maximum_entropy_path_distribution() {
    for seed in 0..12 {
        let (n, a, h, k) = (5, 3, 4, 2);
        let model = deterministic(n, a, if seed % 2 == 0 { 0.0 } else { 0.2 }, seed);
        let state_action = seed % 3 == 0;
        let features = if state_action {
            Features::state_action(n, a, k, random_features(n * a, k, seed)).unwrap()
        } else {
            Features::state(n, k, random_features(n, k, seed)).unwrap()
        };
        // unit weights, and weights so large that state-action rewards of one state lie
        // hundreds of nats apart (the extended-range path, with weights below a double)
        let scale = if seed % 4 == 3 { 300.0 } else { 1.0 };
        let theta: Vec<f64> = random_theta(k, seed).iter().map(|w| w * scale).collect();
        let params = MaxEntParams::new(h).lengths(Lengths::PerDemonstration);
        let demos = sampled_demos(&model, &features, &random_theta(k, seed), &params, None, 4, seed);
        for kernel in [Kernel::Auto, Kernel::Extended, Kernel::LogSpace] {
            let problem = MaxEntProblem::new(&model, &features, &demos, &params.clone().kernel(kernel)).unwrap();
            let eval = problem.evaluate(&theta).unwrap();
            let mut expected = vec![0.0; k];
            for (i, d) in demos.iter().enumerate() {
                let (log_z, ef) = enumerate(&model, &features, &theta, d.start(), d.transitions());
                let mut f = vec![0.0; k];
                for (t, &s) in d.states()[..d.transitions()].iter().enumerate() {
                    let act = d.actions().unwrap()[t];
                    for (x, y) in f.iter_mut().zip(features.row(s, act)) {
                        *x += y;
                    }
                }
                let ll = f.iter().zip(&theta).map(|(a, b)| a * b).sum::<f64>() - log_z;
                assert!(
                    close(eval.demo_log_likelihoods[i], ll, 1e-12),
                    "seed {seed} {kernel:?} demo {i}: {} vs {ll}",
                    eval.demo_log_likelihoods[i]
                );
                for (e, x) in expected.iter_mut().zip(&ef) {
                    *e += x / demos.len() as f64;
                }
            }
            assert_close_all(
                &format!("seed {seed} {kernel:?} E[f]"),
                &eval.expected_features,
                &expected,
                1e-12,
            );
        }
    }
}

/// Every quantity of an evaluation: the fast kernel (plain doubles when the values fit,
/// else extended range), its extended-range form alone, and the log-space kernel. Returns
/// whether the fast kernel needed extended range.
fn assert_kernels_agree<M: Mdp>(
    model: &M,
    features: &Features,
    demos: &[Demonstration],
    params: &MaxEntParams,
    theta: &[f64],
    tag: &str,
) -> bool {
    let slow = MaxEntProblem::new(model, features, demos, &params.clone().kernel(Kernel::LogSpace)).unwrap();
    assert!(!slow.uses_fast_kernel(), "{tag}");
    let b = slow.evaluate(theta).unwrap();
    let mut extended = Vec::new();
    for kernel in [Kernel::Auto, Kernel::Extended] {
        let fast = MaxEntProblem::new(model, features, demos, &params.clone().kernel(kernel)).unwrap();
        assert!(fast.uses_fast_kernel(), "{tag}");
        let a = fast.evaluate(theta).unwrap();
        assert_evaluations_agree(&a, &b, &format!("{tag} {kernel:?}"));
        extended.push(a.extended_range.iter().any(|&x| x));
    }
    assert!(extended[1], "{tag}: Kernel::Extended runs in extended range");
    assert!(b.extended_range.iter().all(|&x| !x));
    extended[0]
}

fn assert_evaluations_agree(a: &hirl_maxent::Evaluation, b: &hirl_maxent::Evaluation, tag: &str) {
    assert!(
        close(a.log_likelihood, b.log_likelihood, 1e-11),
        "{tag}: {} vs {}",
        a.log_likelihood,
        b.log_likelihood
    );
    assert_close_all(&format!("{tag} gradient"), &a.gradient, &b.gradient, 1e-10);
    assert_close_all(&format!("{tag} visitation"), &a.visitation, &b.visitation, 1e-10);
    assert_close_all(
        &format!("{tag} demo ll"),
        &a.demo_log_likelihoods,
        &b.demo_log_likelihoods,
        1e-11,
    );
    if let (Some(x), Some(y)) = (&a.state_action_visitation, &b.state_action_visitation) {
        assert_close_all(&format!("{tag} state-action visitation"), x, y, 1e-10);
    }
}

#[test]
fn the_fast_kernel_agrees_with_the_log_space_kernel() {
    // runs on plain doubles, on extended range
    let mut paths = [0usize; 2];
    for seed in 0..16u64 {
        let (n, a, k) = (9, 3, 3);
        let model = deterministic(n, a, if seed % 4 == 1 { 0.15 } else { 0.0 }, seed);
        let state_action = seed % 3 == 2;
        let features = if state_action {
            Features::state_action(n, a, k, random_features(n * a, k, seed)).unwrap()
        } else {
            Features::state(n, k, random_features(n, k, seed)).unwrap()
        };
        // small weights (the plain-double path) and large ones (values spread over
        // thousands of nats: the extended-range path)
        // (chosen so that each of done outcomes, state-action features, goals and each
        // final-state convention meets both paths)
        let scale = if [2, 3, 5, 9, 11, 14].contains(&seed) {
            400.0
        } else {
            1.0
        };
        let theta: Vec<f64> = random_theta(k, seed).iter().map(|w| w * scale).collect();
        let final_state = match (state_action, seed % 3) {
            (true, _) => FinalState::Excluded,
            (false, 0) => FinalState::Rewarded,
            (false, 1) => FinalState::CountedUnrewarded,
            _ => FinalState::Excluded,
        };
        let lengths = if seed % 2 == 0 {
            Lengths::Pad
        } else {
            Lengths::PerDemonstration
        };
        let params = MaxEntParams::new(12).final_state(final_state).lengths(lengths);
        let goal = (seed % 5 == 0).then(|| StateId::all(n).find(|&s| !model.is_terminal(s)).unwrap_or(StateId(0)));
        let theta_demo = random_theta(k, seed + 100);
        let mut demos = sampled_demos(&model, &features, &theta_demo, &params, goal, 6, seed);
        if goal.is_some() {
            // goal-conditioned and plain demonstrations in one problem
            demos.extend(sampled_demos(
                &model,
                &features,
                &theta_demo,
                &params,
                None,
                3,
                seed + 1,
            ));
        }
        let extended = assert_kernels_agree(&model, &features, &demos, &params, &theta, &format!("seed {seed}"));
        assert!(
            !extended || scale > 1.0,
            "seed {seed}: unit weights fit in plain doubles"
        );
        paths[usize::from(extended)] += 1;
    }
    assert!(
        paths[0] >= 10 && paths[1] >= 2,
        "both paths of the fast kernel ran: {paths:?}"
    );
}

#[test]
fn the_fast_kernel_stays_exact_when_values_span_thousands_of_nats() {
    // a corridor with a huge step cost: values differ by 1e4 nats between its ends
    let g = Grid8::new(30, 1).unwrap().with_absorbing(StateId(29)).unwrap();
    let mut phi = vec![-1.0; 30];
    phi[29] = 0.0;
    let features = Features::state(30, 1, phi).unwrap();
    let demo = Demonstration::new((0..30).map(StateId).collect()).unwrap();
    let params = MaxEntParams::new(60);
    for w in [0.0, 3.0] {
        let demos = std::slice::from_ref(&demo);
        let extended = assert_kernels_agree(&g, &features, demos, &params, &[w], &format!("w {w}"));
        assert!(!extended, "w {w}: values span {} nats at most", w * 30.0);
    }
    // at 400 nats per step every other move has probability e^-400: the walk is the demo
    let demos = std::slice::from_ref(&demo);
    let fast = MaxEntProblem::new(&g, &features, demos, &params)
        .unwrap()
        .evaluate(&[400.0])
        .unwrap();
    let slow_params = params.clone().kernel(Kernel::LogSpace);
    let slow = MaxEntProblem::new(&g, &features, demos, &slow_params)
        .unwrap()
        .evaluate(&[400.0])
        .unwrap();
    assert_eq!(fast.extended_range, vec![true], "1e4 nats do not fit in doubles");
    assert!(
        (fast.expected_features[0] + 29.0).abs() < 1e-12,
        "{}",
        fast.expected_features[0]
    );
    // the log-space kernel carries V ≈ -1.2e4 in doubles, to about 1e-12, and so the policy
    assert!(
        (slow.expected_features[0] + 29.0).abs() < 1e-8,
        "{}",
        slow.expected_features[0]
    );
    // the path itself has probability 1; its 31 padded steps each choose among 8 moves
    // that all stay at the goal, which the log-likelihood of a state path counts as ln 8
    let ll = -31.0 * 8f64.ln();
    assert!((fast.log_likelihood - ll).abs() < 1e-9, "{}", fast.log_likelihood);
    assert!((slow.log_likelihood - ll).abs() < 1e-7, "{}", slow.log_likelihood);
}

#[test]
fn a_goal_conditioned_demonstration_sees_its_goal_as_terminal() {
    let (n, a, k) = (8, 3, 2);
    let base = deterministic(n, a, 0.0, 3);
    let goal = StateId::all(n).rev().find(|&s| !base.is_terminal(s)).unwrap();
    // the same model with the goal made terminal
    let mut b = FiniteMdp::builder(n, a);
    for s in StateId::all(n) {
        if base.is_terminal(s) || s == goal {
            b.terminal(s.index());
            continue;
        }
        for act in base.actions(s) {
            let t = base.row(s, act)[0];
            b.transition_done(s.index(), act.index(), t.next.index(), 1.0, 0.0, t.done);
        }
    }
    let terminal_goal = b.build().unwrap();
    let features = Features::state(n, k, random_features(n, k, 4)).unwrap();
    let params = MaxEntParams::new(6);
    let demos = sampled_demos(&base, &features, &random_theta(k, 5), &params, Some(goal), 5, 6);
    let plain: Vec<Demonstration> = demos
        .iter()
        .map(|d| Demonstration::with_actions(d.states().to_vec(), d.actions().unwrap().to_vec()).unwrap())
        .collect();
    let theta = random_theta(k, 7);
    for kernel in [Kernel::Auto, Kernel::LogSpace] {
        let p = params.clone().kernel(kernel);
        let conditioned = MaxEntProblem::new(&base, &features, &demos, &p).unwrap();
        let reference = MaxEntProblem::new(&terminal_goal, &features, &plain, &p).unwrap();
        assert_eq!(conditioned.goals(), vec![Some(goal)]);
        let (x, y) = (
            conditioned.evaluate(&theta).unwrap(),
            reference.evaluate(&theta).unwrap(),
        );
        assert!(close(x.log_likelihood, y.log_likelihood, 1e-12), "{kernel:?}");
        assert_close_all(&format!("{kernel:?} gradient"), &x.gradient, &y.gradient, 1e-12);
        assert_close_all(&format!("{kernel:?} visitation"), &x.visitation, &y.visitation, 1e-12);
    }
}

#[test]
fn demonstrations_share_one_backward_pass_per_goal() {
    let g = Grid8::new(6, 6).unwrap();
    let (features, _) = blob_features(6, 6, 2, &[3.0], 1).unwrap();
    let paths = [(0, 35), (6, 35), (30, 5), (1, 35)];
    let demos: Vec<Demonstration> = paths
        .iter()
        .map(|&(a, b)| {
            Demonstration::new(g.shortest_path(StateId(a), StateId(b)).unwrap())
                .unwrap()
                .toward_last()
        })
        .collect();
    let problem = MaxEntProblem::new(&g, &features, &demos, &MaxEntParams::new(12)).unwrap();
    assert_eq!(problem.goals(), vec![Some(StateId(35)), Some(StateId(5))]);
    let eval = problem.evaluate(&vec![0.5; features.n_features()]).unwrap();
    assert_eq!(eval.stationary_at.len(), 2);
}

#[test]
fn a_per_demonstration_horizon_is_that_demonstration_alone() {
    let (n, a, k) = (7, 2, 2);
    let model = deterministic(n, a, 0.0, 21);
    let features = Features::state(n, k, random_features(n, k, 22)).unwrap();
    let params = MaxEntParams::new(8).lengths(Lengths::PerDemonstration);
    let demos = sampled_demos(&model, &features, &random_theta(k, 23), &params, None, 6, 24);
    let theta = random_theta(k, 25);
    let all = MaxEntProblem::new(&model, &features, &demos, &params)
        .unwrap()
        .evaluate(&theta)
        .unwrap();
    for (i, d) in demos.iter().enumerate() {
        if d.transitions() == 0 {
            continue;
        }
        let own = MaxEntParams::new(d.transitions());
        let alone = MaxEntProblem::new(&model, &features, std::slice::from_ref(d), &own).unwrap();
        let e = alone.evaluate(&theta).unwrap();
        assert!(close(all.demo_log_likelihoods[i], e.log_likelihood, 1e-12), "demo {i}");
    }
}

#[test]
fn implicit_padding_equals_explicit_padding_in_a_self_absorbing_state() {
    let g = Grid8::new(5, 4).unwrap().with_absorbing(StateId(19)).unwrap();
    let (features, _) = blob_features(5, 4, 2, &[2.0], 3).unwrap();
    let path = g.shortest_path(StateId(0), StateId(19)).unwrap();
    let horizon = 9;
    let mut padded = path.clone();
    padded.resize(horizon + 1, StateId(19));
    let short = Demonstration::new(path).unwrap();
    let long = Demonstration::new(padded).unwrap();
    let theta = vec![0.7; features.n_features()];
    for fs in [
        FinalState::Excluded,
        FinalState::Rewarded,
        FinalState::CountedUnrewarded,
    ] {
        let params = MaxEntParams::new(horizon).final_state(fs);
        let a = MaxEntProblem::new(&g, &features, std::slice::from_ref(&short), &params)
            .unwrap()
            .evaluate(&theta)
            .unwrap();
        let b = MaxEntProblem::new(&g, &features, std::slice::from_ref(&long), &params)
            .unwrap()
            .evaluate(&theta)
            .unwrap();
        assert_eq!(a.log_likelihood, b.log_likelihood, "{fs:?}");
        assert_eq!(a.gradient, b.gradient, "{fs:?}");
        assert_eq!(a.demo_steps, vec![horizon]);
    }
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    // 70 × 70 = 4 900 states: the passes run their states in parallel
    let side = 70;
    let (features, masks) = blob_features(side, side, 3, &[4.0, 12.0], 2).unwrap();
    let grid = Grid8::new(side, side)
        .unwrap()
        .with_obstacles(masks[0].clone())
        .unwrap();
    let free: Vec<StateId> = StateId::all(side * side).filter(|&s| !grid.is_blocked(s)).collect();
    let goals = [free[free.len() - 1], free[free.len() / 2]];
    let demos: Vec<Demonstration> = [free[0], free[7], free[100], free[2000]]
        .iter()
        .enumerate()
        .filter_map(|(i, &s)| {
            let goal = goals[i % 2];
            let path = grid.shortest_path(s, goal)?;
            (path.len() > 1).then(|| Demonstration::new(path).unwrap().toward_last())
        })
        .collect();
    assert!(demos.len() >= 2);
    let theta = vec![0.8; features.n_features()];
    // the plain-double path, and the extended-range one
    for (kernel, extended) in [(Kernel::Auto, false), (Kernel::Extended, true)] {
        let params = MaxEntParams::new(150).kernel(kernel);
        let problem = MaxEntProblem::new(&grid, &features, &demos, &params).unwrap();
        assert!(problem.uses_fast_kernel());
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| problem.evaluate(&theta).unwrap())
        };
        let one = run(1);
        assert!(one.extended_range.iter().all(|&x| x == extended), "{kernel:?}");
        let two = run(2);
        let three = run(3);
        assert_eq!(one, two, "{kernel:?}");
        assert_eq!(one, three, "{kernel:?}");
    }
}

/// A 20 × 20 grid with obstacles, and shortest paths from its first 5 free cells to its
/// last, each toward its last state.
fn walled_grid_to_one_goal() -> (Grid8, Features, Vec<Demonstration>) {
    let side = 20;
    let (features, masks) = blob_features(side, side, 2, &[3.0], 5).unwrap();
    let grid = Grid8::new(side, side)
        .unwrap()
        .with_obstacles(masks[0].clone())
        .unwrap();
    let free: Vec<StateId> = StateId::all(side * side).filter(|&s| !grid.is_blocked(s)).collect();
    let goal = free[free.len() - 1];
    let demos: Vec<Demonstration> = free[..5]
        .iter()
        .filter_map(|&s| grid.shortest_path(s, goal))
        .map(|p| Demonstration::new(p).unwrap().toward_last())
        .collect();
    (grid, features, demos)
}

#[test]
fn a_terminal_goal_with_step_costs_becomes_stationary_and_reuse_is_exact() {
    let (grid, features, demos) = walled_grid_to_one_goal();
    // every step costs more than the log 8 nats of entropy it could earn: the values
    // converge (with cheaper steps the soft agent prefers to wander forever)
    let theta = vec![3.0; features.n_features()];
    let on = MaxEntParams::new(200);
    let off = MaxEntParams::new(200).stationarity_tolerance(-1.0);
    for kernel in [Kernel::Auto, Kernel::Extended, Kernel::LogSpace] {
        let a = MaxEntProblem::new(&grid, &features, &demos, &on.clone().kernel(kernel))
            .unwrap()
            .evaluate(&theta)
            .unwrap();
        let b = MaxEntProblem::new(&grid, &features, &demos, &off.clone().kernel(kernel))
            .unwrap()
            .evaluate(&theta)
            .unwrap();
        let k = a.stationary_at[0].unwrap_or(usize::MAX);
        assert!(k < 120, "{kernel:?}: stationary at {k}");
        assert!(close(a.log_likelihood, b.log_likelihood, 1e-12));
        assert_close_all(&format!("{kernel:?}"), &a.gradient, &b.gradient, 1e-11);
    }
}

#[test]
fn stationarity_is_looked_for_only_while_steps_remain() {
    // the setting of the test above, in log space, whose backward pass computes every
    // state at every step whatever the horizon: found stationary at k steps to go with a
    // horizon of 200, it is found so at k with a horizon of k + 1, and not at all with a
    // horizon of k (no step is left to take over)
    let (grid, features, demos) = walled_grid_to_one_goal();
    let theta = vec![3.0; features.n_features()];
    let stationary_at = |horizon: usize| {
        let params = MaxEntParams::new(horizon).kernel(Kernel::LogSpace);
        let problem = MaxEntProblem::new(&grid, &features, &demos, &params).unwrap();
        problem.evaluate(&theta).unwrap().stationary_at[0]
    };
    let k = stationary_at(200).expect("stationary within 200 steps");
    assert!(k > demos.iter().map(|d| d.states().len()).max().unwrap(), "k = {k}");
    assert_eq!(stationary_at(k + 1), Some(k));
    assert_eq!(stationary_at(k), None);
    // the fast kernels compute only what the demonstrations can reach, so the step may
    // differ, but never one with no step left
    for kernel in [Kernel::Auto, Kernel::Extended] {
        let at = |horizon: usize| {
            let params = MaxEntParams::new(horizon).kernel(kernel);
            let problem = MaxEntProblem::new(&grid, &features, &demos, &params).unwrap();
            problem.evaluate(&theta).unwrap().stationary_at[0]
        };
        let k = at(200).expect("stationary within 200 steps");
        assert_eq!(at(k + 1), Some(k), "{kernel:?}");
        assert_eq!(at(k), None, "{kernel:?}");
    }
}

#[test]
fn expected_features_from_a_start_match_the_evaluation() {
    let g = Grid8::new(6, 5).unwrap().with_absorbing(StateId(29)).unwrap();
    let (features, _) = blob_features(6, 5, 2, &[3.0], 9).unwrap();
    let demo = Demonstration::new(g.shortest_path(StateId(0), StateId(29)).unwrap()).unwrap();
    let params = MaxEntParams::new(10);
    let problem = MaxEntProblem::new(&g, &features, &[demo], &params).unwrap();
    let theta = vec![0.3; features.n_features()];
    let eval = problem.evaluate(&theta).unwrap();
    let ef = problem
        .expected_features_from(&theta, None, 10, &[(StateId(0), 1.0)])
        .unwrap();
    assert_eq!(ef, eval.expected_features);
    let emp = problem.empirical_visitation();
    assert!((emp.iter().sum::<f64>() - 10.0).abs() < 1e-12, "10 counted steps");
    assert!((eval.visitation.iter().sum::<f64>() - 10.0).abs() < 1e-9);
}

#[test]
fn the_queries_of_a_problem_scale_with_their_starts_and_refuse_what_is_out_of_range() {
    // 6×5 grid, absorbing corner 29, terminal cell 5
    let g = Grid8::new(6, 5)
        .unwrap()
        .with_absorbing(StateId(29))
        .unwrap()
        .with_terminal(StateId(5))
        .unwrap();
    let (features, _) = blob_features(6, 5, 2, &[3.0], 9).unwrap();
    let goal = StateId(17);
    let demo = Demonstration::new(g.shortest_path(StateId(0), goal).unwrap())
        .unwrap()
        .toward_last();
    let params = MaxEntParams::new(8);
    let problem = MaxEntProblem::new(&g, &features, &[demo], &params).unwrap();
    let theta = vec![0.3; features.n_features()];
    let from = |goal, horizon, starts: &[(StateId, f64)]| problem.expected_features_from(&theta, goal, horizon, starts);
    // the expectation is linear in the start weights, and a goal changes it
    let one = from(Some(goal), 8, &[(StateId(0), 1.0)]).unwrap();
    let other = from(Some(goal), 8, &[(StateId(12), 1.0)]).unwrap();
    let both = from(Some(goal), 8, &[(StateId(0), 2.0), (StateId(12), 0.5)]).unwrap();
    for ((a, b), c) in one.iter().zip(&other).zip(&both) {
        assert!((2.0 * a + 0.5 * b - c).abs() <= 1e-12 * (1.0 + c.abs()), "{a} {b} {c}");
    }
    assert_eq!(from(Some(goal), 8, &[]).unwrap(), vec![0.0; features.n_features()]);
    let free = from(None, 8, &[(StateId(0), 1.0)]).unwrap();
    assert_ne!(free, one);
    // a shorter horizon counts fewer steps: with features of 1 in every state, exactly 3
    let ones = Features::state(30, 1, vec![1.0; 30]).unwrap();
    let to_corner = Demonstration::new(g.shortest_path(StateId(0), StateId(29)).unwrap()).unwrap();
    let counting = MaxEntProblem::new(&g, &ones, &[to_corner], &params).unwrap();
    let steps = counting
        .expected_features_from(&[0.0], None, 3, &[(StateId(0), 1.0)])
        .unwrap();
    assert!((steps[0] - 3.0).abs() < 1e-12, "{steps:?}");
    // what is out of range, at its first value
    for h in [0, 9] {
        let e = from(None, h, &[(StateId(0), 1.0)]).unwrap_err();
        assert!(
            matches!(e, MaxEntError::InvalidParameter { name: "horizon", .. }),
            "{h}: {e}"
        );
    }
    let e = from(Some(StateId(30)), 8, &[(StateId(0), 1.0)]).unwrap_err();
    assert!(matches!(e, MaxEntError::GoalOutOfRange { goal: 30, .. }), "{e}");
    let e = from(None, 8, &[(StateId(0), 1.0), (StateId(30), 1.0)]).unwrap_err();
    assert!(
        matches!(
            e,
            MaxEntError::DemoStateOutOfRange {
                position: 1,
                state: 30,
                ..
            }
        ),
        "{e}"
    );
    for (at, goal) in [(StateId(5), None), (StateId(17), Some(goal))] {
        let e = from(goal, 8, &[(at, 1.0)]).unwrap_err();
        assert!(
            matches!(e, MaxEntError::DemoStartsAtEnd { state, .. } if state == at),
            "{at:?}: {e}"
        );
    }
    // the absorbing corner is no end: its walk stays there
    assert!(from(None, 8, &[(StateId(29), 1.0)]).is_ok());
    let e = from(None, 8, &[(StateId(0), -1.0)]).unwrap_err();
    assert!(matches!(e, MaxEntError::InvalidParameter { .. }), "{e}");
    // values: a goal out of range, and a k_max that does not fit in 32 bits
    let e = problem.values(&theta, Some(StateId(30)), 4).unwrap_err();
    assert!(matches!(e, MaxEntError::GoalOutOfRange { goal: 30, .. }), "{e}");
    assert!(problem.values(&theta, Some(StateId(29)), 4).is_ok());
    let e = problem.values(&theta, None, u32::MAX as usize + 1).unwrap_err();
    assert!(matches!(e, MaxEntError::InvalidParameter { name: "k_max", .. }), "{e}");
}

#[test]
fn exponentiated_gradient_keeps_rewards_non_positive() {
    let side = 8;
    let (features, _) = blob_features(side, side, 2, &[3.0], 4).unwrap();
    assert!(features.is_non_positive());
    let goal = StateId((side * side - 1) as u32);
    let grid = Grid8::new(side, side).unwrap();
    let demos: Vec<Demonstration> = [0, 3, 17, 40]
        .iter()
        .map(|&s| {
            Demonstration::new(grid.shortest_path(StateId(s), goal).unwrap())
                .unwrap()
                .toward_last()
        })
        .collect();
    let problem = MaxEntProblem::new(&grid, &features, &demos, &MaxEntParams::new(30)).unwrap();
    let theta0 = vec![0.5; features.n_features()];
    let fit = ExponentiatedGradient::default().fit(&problem, &theta0).unwrap();
    assert!(fit.theta.iter().all(|&w| w > 0.0));
    assert!(features.rewards(&fit.theta).unwrap().values().iter().all(|&r| r <= 0.0));
    assert!(fit.evaluation.log_likelihood > problem.evaluate(&theta0).unwrap().log_likelihood);
    // every accepted step raised the log-likelihood, every rejected one halved the step
    common::assert_monotone(&fit, problem.evaluate(&theta0).unwrap().objective);
    common::assert_doubles_and_halves(&fit);
    // the learned outputs: rewards per state and the policy of the learned weights
    let r = problem.rewards(&fit.theta).unwrap();
    assert!(
        (r.state(StateId(0))
            - features
                .state_row(StateId(0))
                .iter()
                .zip(&fit.theta)
                .map(|(f, w)| f * w)
                .sum::<f64>())
        .abs()
            < 1e-12
    );
    let pi = problem.soft_policy(&fit.theta, Some(goal)).unwrap();
    assert_eq!(pi.horizon(), 30);
    let e = ExponentiatedGradient::default().fit(&problem, &vec![0.0; features.n_features()]);
    assert!(matches!(e, Err(MaxEntError::NonPositiveWeight { feature: 0, .. })));
}

/// Builds a problem expecting an error whose message contains every fragment.
fn check_error<M: Mdp>(
    model: &M,
    features: &Features,
    demos: &[Demonstration],
    params: &MaxEntParams,
    fragments: &[&str],
) {
    let e = MaxEntProblem::new(model, features, demos, params).unwrap_err();
    let msg = e.to_string();
    for f in fragments {
        assert!(msg.contains(f), "{msg:?} lacks {f:?}");
    }
}

#[test]
fn every_bad_input_is_rejected_with_the_ids_at_fault() {
    // 0 -> 1 -> 2 (terminal), action 1 stays; 3 self-loops on both actions
    let mut b = FiniteMdp::builder(4, 2);
    b.transition(0, 0, 1, 1.0, 0.0).transition(0, 1, 0, 1.0, 0.0);
    b.transition(1, 0, 2, 1.0, 0.0).transition(1, 1, 1, 1.0, 0.0);
    b.transition(3, 0, 3, 1.0, 0.0).transition(3, 1, 3, 1.0, 0.0);
    b.terminal(2);
    let m = b.build().unwrap();
    let phi = Features::state(4, 1, vec![-1.0, -1.0, 0.0, 0.0]).unwrap();
    let p = MaxEntParams::new(3);
    let path = |v: &[u32]| Demonstration::new(v.iter().map(|&s| StateId(s)).collect()).unwrap();
    check_error(
        &m,
        &phi,
        &[path(&[0, 9])],
        &p,
        &["demonstration 0", "position 1", "state 9"],
    );
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2]), path(&[1, 0])],
        &p,
        &["demonstration 1", "from state 1 to state 0"],
    );
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2, 2])],
        &p,
        &["position 2", "state 2 ends the episode"],
    );
    check_error(&m, &phi, &[path(&[0, 0, 0, 0, 1])], &p, &["4 transitions", "horizon 3"]);
    // a done transition ends the episode in a state that is not terminal: 0 -> 1 is done
    let mut b = FiniteMdp::builder(3, 1);
    b.transition_done(0, 0, 1, 1.0, 0.0, true).transition(1, 0, 0, 1.0, 0.0);
    b.transition(2, 0, 2, 1.0, 0.0);
    let with_done = b.build().unwrap();
    let phi2 = Features::state(3, 1, vec![-1.0, 0.0, 0.0]).unwrap();
    check_error(
        &with_done,
        &phi2,
        &[path(&[0, 1, 0])],
        &p,
        &["position 1", "state 1 ends the episode"],
    );
    // and it ends there only: not in another state
    check_error(&with_done, &phi2, &[path(&[0, 2])], &p, &["from state 0 to state 2"]);
    check_error(
        &m,
        &phi,
        &[path(&[0, 1])],
        &p,
        &["ends after 1 of 3 steps in state 1", "not absorbing"],
    );
    check_error(&m, &phi, &[path(&[2])], &p, &["starts in state 2"]);
    check_error(
        &m,
        &phi,
        &[path(&[0, 1]).with_goal(StateId(1)), path(&[0]).with_goal(StateId(0))],
        &p,
        &["demonstration 1 starts in state 0"],
    );
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2]).with_goal(StateId(1))],
        &p,
        &["position 1", "state 1 ends the episode"],
    );
    check_error(
        &m,
        &phi,
        &[path(&[0, 1]).with_goal(StateId(7))],
        &p,
        &["goal 7 is out of range"],
    );
    check_error(&m, &phi, &[], &p, &["no demonstrations"]);
    let acts = |s: &[u32], a: &[u32]| {
        Demonstration::with_actions(
            s.iter().map(|&x| StateId(x)).collect(),
            a.iter().map(|&x| ActionId(x)).collect(),
        )
        .unwrap()
    };
    check_error(&m, &phi, &[acts(&[0, 1], &[5])], &p, &["action 5 is out of range"]);
    check_error(
        &m,
        &phi,
        &[acts(&[0, 0], &[0])],
        &p,
        &["from state 0 to state 0 with action 0"],
    );
    check_error(
        &m,
        &phi,
        &[acts(&[3, 3], &[0])],
        &p,
        &["has actions and ends early in non-terminal state 3"],
    );
    let sa = Features::state_action(4, 2, 1, vec![0.0; 8]).unwrap();
    check_error(&m, &sa, &[path(&[0, 1, 2])], &p, &["demonstration 0 has no actions"]);
    check_error(
        &m,
        &sa,
        &[acts(&[0, 1, 2], &[0, 0])],
        &MaxEntParams::reference(3),
        &["CountedUnrewarded needs state features"],
    );
    let wrong = Features::state(5, 1, vec![0.0; 5]).unwrap();
    check_error(
        &m,
        &wrong,
        &[path(&[0, 1, 2])],
        &p,
        &["5 states", "the model has 4 states"],
    );
    check_error(&m, &phi, &[path(&[0, 1, 2])], &MaxEntParams::new(0), &["horizon"]);
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2])],
        &p.clone().discount(1.5),
        &["discount = 1.5"],
    );
    // (0, 1]: no discount of 0, and 1 itself is the default
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2])],
        &p.clone().discount(0.0),
        &["discount = 0"],
    );
    check_error(
        &m,
        &phi,
        &[path(&[0, 1, 2])],
        &p.clone().stationarity_tolerance(f64::NAN),
        &["stationarity_tolerance"],
    );
    // an action that is not available (a terminal state has none)
    let mut b = FiniteMdp::builder(2, 2);
    b.transition(0, 0, 1, 1.0, 0.0).terminal(1);
    let m2 = b.build().unwrap();
    let phi2 = Features::state(2, 1, vec![-1.0, 0.0]).unwrap();
    check_error(
        &m2,
        &phi2,
        &[acts(&[0, 1], &[1])],
        &p,
        &["action 1 is not available in state 0"],
    );
    // the valid ones build, and a padded terminal ending is fine
    let ok = MaxEntProblem::new(&m, &phi, &[path(&[0, 1, 2]), path(&[3])], &p).unwrap();
    assert!(matches!(
        ok.evaluate(&[1.0, 2.0]),
        Err(MaxEntError::WeightsLength { expected: 1, found: 2 })
    ));
    assert!(matches!(
        ok.evaluate(&[f64::NAN]),
        Err(MaxEntError::NonFiniteWeight { .. })
    ));
    assert!(matches!(
        ok.distributions(&[1.0], 5),
        Err(MaxEntError::NoSuchDemonstration { demo: 5, .. })
    ));
}

#[test]
fn log_likelihood_per_step_divides_by_the_decisions() {
    let g = Grid8::new(4, 1).unwrap().with_terminal(StateId(3)).unwrap();
    let phi = Features::state(4, 1, vec![-1.0, -1.0, -1.0, 0.0]).unwrap();
    let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2), StateId(3)]).unwrap();
    let problem = MaxEntProblem::new(&g, &phi, &[demo], &MaxEntParams::new(8)).unwrap();
    let e = problem.evaluate(&[0.0]).unwrap();
    // three decisions (padding in the terminal state takes none), each among 8 moves
    assert_eq!(e.demo_steps, vec![3]);
    assert!(e.log_likelihood < 0.0);
    assert!((e.log_likelihood_per_step() - e.log_likelihood / 3.0).abs() < 1e-15);
}

#[test]
fn the_plain_path_handles_irregular_degrees() {
    // a hub: state 0 has 20 actions to states 1..=20, each of which has two actions, back
    // to the hub or on to the next state; rows this uneven take the sparse layout
    let (n, a) = (21, 20);
    let mut b = FiniteMdp::builder(n, a);
    for k in 0..a {
        b.transition(0, k, k + 1, 1.0, 0.0);
    }
    for s in 1..n {
        b.transition(s, 0, 0, 1.0, 0.0);
        b.transition(s, 1, s % (n - 1) + 1, 1.0, 0.0);
    }
    let model = b.build().unwrap();
    let features = Features::state(n, 2, random_features(n, 2, 31)).unwrap();
    let params = MaxEntParams::new(9);
    let demos = sampled_demos(&model, &features, &random_theta(2, 32), &params, None, 5, 33);
    let extended = assert_kernels_agree(&model, &features, &demos, &params, &random_theta(2, 34), "hub");
    assert!(!extended);
}

#[test]
fn weights_too_large_for_the_fast_kernels_are_computed_in_log_space() {
    // the corridor 0 – 1 – 2 (2 absorbing), -1 per step off the goal
    let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
    let mdp = hirl_mdp::DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3]).unwrap();
    let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0]).unwrap();
    let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2)]).unwrap();
    let demos = std::slice::from_ref(&demo);
    let run = |kernel: Kernel, w: f64| {
        MaxEntProblem::new(&mdp, &phi, demos, &MaxEntParams::new(4).kernel(kernel))
            .unwrap()
            .evaluate(&[w])
            .unwrap()
    };
    // values of 1e9 and more nats: the integer exponents of the fast kernels would overflow
    for w in [1e9, 1e12] {
        let log = run(Kernel::LogSpace, w);
        assert!(log.log_likelihood.is_finite());
        for kernel in [Kernel::Auto, Kernel::Extended] {
            let e = run(kernel, w);
            assert_eq!(
                e.log_likelihood.to_bits(),
                log.log_likelihood.to_bits(),
                "{kernel:?} w {w}"
            );
            assert_eq!(e.gradient, log.gradient, "{kernel:?} w {w}");
        }
        // the demonstration is the only shortest walk: E[f] = -2
        assert!(
            (log.expected_features[0] + 2.0).abs() < 1e-6,
            "{:?}",
            log.expected_features
        );
    }
    let problem = MaxEntProblem::new(&mdp, &phi, demos, &MaxEntParams::new(4)).unwrap();
    assert_eq!(
        problem.values(&[0.5], None, usize::MAX).unwrap_err().to_string(),
        format!(
            "parameter k_max = {} is invalid: must fit in 32 bits",
            usize::MAX as f64
        )
    );
    assert_eq!(problem.values(&[0.5], None, 3).unwrap().len(), 4);
}

#[test]
fn the_gradient_norm_of_huge_features_is_finite() {
    let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
    let mdp = hirl_mdp::DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3]).unwrap();
    let phi = Features::state(3, 1, vec![-1e160, -1e160, 0.0]).unwrap();
    let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2)]).unwrap();
    let problem = MaxEntProblem::new(&mdp, &phi, std::slice::from_ref(&demo), &MaxEntParams::new(4)).unwrap();
    let e = problem.evaluate(&[0.0]).unwrap();
    // squaring the gradient's one entry would overflow; its norm is its size
    assert!(e.gradient[0].abs() > 1e159 && e.gradient[0].is_finite());
    assert_eq!(e.grad_norm, e.gradient[0].abs());
}

#[test]
fn a_gaussian_prior_keeps_indicator_weights_finite_where_the_likelihood_has_no_maximum() {
    use hirl_maxent::{Lbfgs, Stopping};
    use hirl_mdp::DeterministicMdp;
    // corridor 0 - 1 - 2 (2 absorbing), actions left/right; every demonstration goes right,
    // so with one indicator per live state the likelihood rises for ever as the weight of
    // state 0 (where "left" leads back) falls
    let next = [0, 1, 0, 2, 1, 2, 2, 2].map(StateId).to_vec();
    let mdp = DeterministicMdp::new(2, next[..6].to_vec(), vec![0.0; 6], vec![false, false, true]).unwrap();
    let phi = Features::state(3, 2, vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0]).unwrap();
    let demos = vec![Demonstration::new(vec![StateId(0), StateId(1), StateId(2)]).unwrap()];
    let lbfgs = Lbfgs {
        stopping: Stopping {
            max_iterations: 300,
            gradient_tolerance: 1e-9,
            ll_tolerance: 0.0,
        },
        ..Lbfgs::default()
    };
    let ml = MaxEntProblem::new(&mdp, &phi, &demos, &MaxEntParams::new(4)).unwrap();
    let ml_fit = lbfgs.fit(&ml, &[0.0, 0.0]).unwrap();
    let map = MaxEntProblem::new(&mdp, &phi, &demos, &MaxEntParams::new(4).l2(0.5)).unwrap();
    let map_fit = lbfgs.fit(&map, &[0.0, 0.0]).unwrap();
    assert!(map_fit.converged, "{map_fit:?}");
    assert!(map_fit.grad_norm <= 1e-9);
    // at the maximum a posteriori, the data gradient balances the prior: f̃ − E[f] = λθ
    let e = &map_fit.evaluation;
    for j in 0..2 {
        let data = e.empirical_features[j] - e.expected_features[j];
        assert!(
            (data - 0.5 * map_fit.theta[j]).abs() < 1e-8,
            "{j}: {data} vs {}",
            map_fit.theta[j]
        );
    }
    // without the prior the log-likelihood ends higher and the weights further apart
    assert!(ml_fit.evaluation.log_likelihood > e.log_likelihood);
    assert!(
        (ml_fit.theta[1] - ml_fit.theta[0]).abs() > (map_fit.theta[1] - map_fit.theta[0]).abs(),
        "{:?} vs {:?}",
        ml_fit.theta,
        map_fit.theta
    );
    assert!(MaxEntParams::new(4).l2(-1.0).check().is_err());
    assert!(MaxEntParams::new(4).l2(f64::NAN).check().is_err());
}

#[test]
fn a_horizon_whose_tables_cannot_be_allocated_is_an_error_not_an_abort() {
    // a chain of 2^17 states; 2^32 − 1 steps of one value row each come to about 2^53 bytes,
    // beyond the address space of any machine
    let n = 1 << 17;
    let next: Vec<StateId> = (0..n as u32).map(|s| StateId((s + 1).min(n as u32 - 1))).collect();
    let mut terminal = vec![false; n];
    terminal[n - 1] = true;
    let mdp = hirl_mdp::DeterministicMdp::new(1, next, vec![0.0; n], terminal).unwrap();
    let phi = Features::state(n, 1, vec![-1.0; n]).unwrap();
    let demo = Demonstration::new(vec![StateId(n as u32 - 2), StateId(n as u32 - 1)]).unwrap();
    let horizon = u32::MAX as usize;
    let params = MaxEntParams::new(horizon);
    for e in [
        MaxEntProblem::new(&mdp, &phi, std::slice::from_ref(&demo), &params).unwrap_err(),
        SoftPolicy::new(&mdp, &phi, &[1.0], &params, None).unwrap_err(),
    ] {
        assert!(
            matches!(e, MaxEntError::TooLarge { horizon: h, n_states, .. } if h == horizon && n_states == n),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("a horizon of {horizon} steps over {n} states needs ")),
            "{e}"
        );
    }
    // the same model with a horizon that fits works
    let problem = MaxEntProblem::new(&mdp, &phi, std::slice::from_ref(&demo), &MaxEntParams::new(4)).unwrap();
    assert_eq!(
        problem.values(&[1.0], None, horizon).unwrap_err().to_string(),
        MaxEntProblem::new(&mdp, &phi, &[demo], &params)
            .unwrap_err()
            .to_string()
    );
}

#[test]
fn a_goals_absorbed_mass_and_the_step_found_stationary_agree_across_kernels() {
    let (grid, features, demos) = walled_grid_to_one_goal();
    let goal = demos[0].goal().unwrap().index();
    let theta = vec![3.0; features.n_features()];
    let run =
        |kernel: Kernel| MaxEntProblem::new(&grid, &features, &demos, &MaxEntParams::new(200).kernel(kernel)).unwrap();
    let log = run(Kernel::LogSpace);
    let want = log.distributions(&theta, 0).unwrap();
    let at = log.evaluate(&theta).unwrap().stationary_at;
    for kernel in [Kernel::Auto, Kernel::Extended] {
        let p = run(kernel);
        // the same test of stationarity, `tol · (1 + |V|)`, in every kernel
        assert_eq!(p.evaluate(&theta).unwrap().stationary_at, at, "{kernel:?}");
        let got = p.distributions(&theta, 0).unwrap();
        assert_eq!(got.states.len(), want.states.len());
        let mut absorbed = 0.0;
        for (t, (a, b)) in got.states.iter().zip(&want.states).enumerate() {
            // (each kernel takes over its own stationary policy, equal within the tolerance)
            assert_close_all(&format!("{kernel:?} D_{t}"), a, b, 1e-9);
            // the goal keeps what reaches it: every row holds all the mass
            let total: f64 = a.iter().sum();
            assert!((total - 1.0).abs() < 1e-10, "{kernel:?} t {t}: {total}");
            assert!(a[goal] >= absorbed - 1e-15, "{kernel:?} t {t}");
            absorbed = a[goal];
        }
        // walks of a few dozen steps: nearly all of it by the horizon
        assert!(absorbed > 0.99, "{kernel:?}: {absorbed}");
    }
}
