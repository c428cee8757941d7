//! `cargo xtask experiment maxent-recovery`: MaxEnt IRL recovers known rewards on grids.
//!
//! Each replicate draws a 32 × 32 grid with blob feature maps (class 0 are obstacles), a
//! goal (terminal, goal-conditioned demonstrations as in Kitani et al. 2012) and true
//! weights `θ* ≥ 0`; demonstrations are sampled from the soft-optimal policy of `θ*` (horizon
//! 80, absorbing padding); `θ̂` is learned by L-BFGS from 0. For 1, 5, 20 and 100
//! demonstrations it measures:
//!
//! - the expected value difference: over uniform starts, the true return of the optimal
//!   (hard-max) policy of `θ*` minus the true return of the optimal policy of `θ̂`;
//! - the policy agreement: the fraction of states whose greedy action under `θ̂` is an
//!   optimal action under `θ*` (with the whole horizon to go);
//! - `‖D_demo − D_π‖∞`: the largest gap between the demonstrations' state visitation and
//!   the expected visitation of the learned soft-optimal policy from the same starts.

use super::Context;
use crate::plot::{self, LineChart, Series};
use anyhow::{Context as _, Result};
use hirl_maxent::grid::{Grid8, blob_features};
use hirl_maxent::{Features, Lbfgs, MaxEntParams, MaxEntProblem, SoftPolicy, Stopping};
use hirl_mdp::{ActionId, StateId, rng_stream};
use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;

const SIDE: usize = 32;
const HORIZON: usize = 80;
const CLASSES: usize = 3;
const SIGMA2: [f64; 2] = [3.0, 10.0];
const REPLICATES: usize = 20;
const DEMOS: [usize; 4] = [1, 5, 20, 100];
/// Weight of the constant feature: a step costs more than the `ln 8` nats of entropy a
/// soft agent could earn by wandering, so the demonstrator heads for the goal.
const STEP_COST: f64 = 2.5;

#[derive(Serialize)]
struct Config {
    seed: u64,
    grid: String,
    horizon: usize,
    classes: usize,
    sigma2: Vec<f64>,
    features: usize,
    replicates: usize,
    demonstrations: Vec<usize>,
    true_weights: String,
    optimiser: String,
}

#[derive(Serialize)]
struct Metrics {
    n_demonstrations: Vec<usize>,
    expected_value_difference: Vec<f64>,
    expected_value_difference_std: Vec<f64>,
    policy_agreement: Vec<f64>,
    policy_agreement_std: Vec<f64>,
    visitation_linf: Vec<f64>,
    visitation_linf_std: Vec<f64>,
    converged_fraction: Vec<f64>,
    mean_iterations: Vec<f64>,
    replicates: usize,
}

/// One replicate's world.
struct World {
    grid: Grid8,
    features: Features,
    truth: Vec<f64>,
    goal: StateId,
    /// Free cells that reach the goal, goal excluded.
    starts: Vec<StateId>,
}

fn world(seed: u64, r: usize) -> Result<World> {
    let (features, masks) = blob_features(
        SIDE,
        SIDE,
        CLASSES,
        &SIGMA2,
        seed.wrapping_mul(1000).wrapping_add(r as u64),
    )?;
    let grid = Grid8::new(SIDE, SIDE)?.with_obstacles(masks[0].clone())?;
    let mut rng = rng_stream(seed, 1000 + r as u64);
    let free: Vec<StateId> = StateId::all(SIDE * SIDE).filter(|&s| !grid.is_blocked(s)).collect();
    let k = features.n_features();
    let mut truth: Vec<f64> = (0..k - 1)
        .map(|_| {
            if rng.random_bool(0.5) {
                rng.random::<f64>() * 2.0
            } else {
                0.0
            }
        })
        .collect();
    truth.push(STEP_COST);
    // a goal whose component holds at least half of the free cells
    loop {
        let goal = free[rng.random_range(0..free.len())];
        let starts: Vec<StateId> = free
            .iter()
            .copied()
            .filter(|&s| s != goal && grid.shortest_path(goal, s).is_some())
            .collect();
        if 2 * starts.len() >= free.len() {
            let grid = grid.with_terminal(goal)?;
            return Ok(World {
                grid,
                features,
                truth,
                goal,
                starts,
            });
        }
    }
}

/// Hard-max finite-horizon values `V_k` of state rewards `r` (the goal terminal), and the
/// greedy action (lowest index among the best) of each state with `k` steps to go.
fn hard_dp(w: &World, r: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<u8>>) {
    let n = SIDE * SIDE;
    let mut values = vec![vec![0.0; n]];
    let mut greedy = vec![vec![0u8; n]];
    for k in 1..=HORIZON {
        let prev = &values[k - 1];
        let (mut v, mut g) = (vec![0.0; n], vec![0u8; n]);
        for s in StateId::all(n) {
            if s == w.goal {
                continue;
            }
            let (mut best, mut arg) = (f64::NEG_INFINITY, 0u8);
            for a in ActionId::all(8) {
                let q = r[s.index()] + prev[w.grid.next(s, a).index()];
                if q > best {
                    (best, arg) = (q, a.0 as u8);
                }
            }
            v[s.index()] = best;
            g[s.index()] = arg;
        }
        values.push(v);
        greedy.push(g);
    }
    (values, greedy)
}

/// The true return of following `greedy` from `s` for the whole horizon.
fn true_return(w: &World, r_true: &[f64], greedy: &[Vec<u8>], s: StateId) -> f64 {
    let (mut s, mut total) = (s, 0.0);
    for k in (1..=HORIZON).rev() {
        if s == w.goal {
            break;
        }
        total += r_true[s.index()];
        s = w.grid.next(s, ActionId(u32::from(greedy[k][s.index()])));
    }
    total
}

struct Outcome {
    evd: f64,
    agreement: f64,
    visitation: f64,
    converged: bool,
    iterations: usize,
}

fn replicate(seed: u64, r: usize) -> Result<Vec<Outcome>> {
    let w = world(seed, r)?;
    let params = MaxEntParams::new(HORIZON);
    let expert = SoftPolicy::new(&w.grid, &w.features, &w.truth, &params, Some(w.goal))?;
    let r_true = w.features.rewards(&w.truth)?.into_values();
    let (v_true, _) = hard_dp(&w, &r_true);
    let mut rng = rng_stream(seed, 2000 + r as u64);
    let max_n = DEMOS[DEMOS.len() - 1];
    let all_demos = (0..max_n)
        .map(|_| expert.sample(&w.grid, w.starts[rng.random_range(0..w.starts.len())], &mut rng))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::with_capacity(DEMOS.len());
    for &n in &DEMOS {
        let demos = &all_demos[..n];
        let problem = MaxEntProblem::new(&w.grid, &w.features, demos, &params)?;
        let lbfgs = Lbfgs {
            stopping: Stopping {
                max_iterations: 300,
                ..Stopping::default()
            },
            ..Lbfgs::default()
        };
        let fit = lbfgs.fit(&problem, &vec![0.0; w.features.n_features()])?;
        let r_hat = w.features.rewards(&fit.theta)?.into_values();
        let (_, greedy_hat) = hard_dp(&w, &r_hat);
        let evd = w
            .starts
            .iter()
            .map(|&s| v_true[HORIZON][s.index()] - true_return(&w, &r_true, &greedy_hat, s))
            .sum::<f64>()
            / w.starts.len() as f64;
        // optimal actions under θ*: within 1e-9 of the best Q with the whole horizon to go
        let agreement = w
            .starts
            .iter()
            .filter(|&&s| {
                let q = |a: ActionId| r_true[s.index()] + v_true[HORIZON - 1][w.grid.next(s, a).index()];
                let best = ActionId::all(8).map(q).fold(f64::NEG_INFINITY, f64::max);
                let chosen = ActionId(u32::from(greedy_hat[HORIZON][s.index()]));
                q(chosen) >= best - 1e-9 * (1.0 + best.abs())
            })
            .count() as f64
            / w.starts.len() as f64;
        let empirical = problem.empirical_visitation();
        let visitation = empirical
            .iter()
            .zip(&fit.evaluation.visitation)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        out.push(Outcome {
            evd,
            agreement,
            visitation,
            converged: fit.converged,
            iterations: fit.iterations,
        });
    }
    Ok(out)
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let config = Config {
        seed: ctx.seed,
        grid: format!("{SIDE}x{SIDE}, 8-connected, class-0 blobs are obstacles, goal terminal"),
        horizon: HORIZON,
        classes: CLASSES,
        sigma2: SIGMA2.to_vec(),
        features: CLASSES * SIGMA2.len() + 1,
        replicates: REPLICATES,
        demonstrations: DEMOS.to_vec(),
        true_weights: format!("U(0, 2) with probability 1/2 else 0; constant feature {STEP_COST}"),
        optimiser: "L-BFGS from 0, at most 300 updates, gradient norm 1e-6".into(),
    };
    ctx.write_json("config.json", &config)?;
    let results: Vec<Vec<Outcome>> = (0..REPLICATES)
        .into_par_iter()
        .map(|r| replicate(ctx.seed, r).with_context(|| format!("replicate {r}")))
        .collect::<Result<_>>()?;
    let column = |i: usize, f: &dyn Fn(&Outcome) -> f64| -> Vec<f64> { results.iter().map(|rep| f(&rep[i])).collect() };
    let mut m = Metrics {
        n_demonstrations: DEMOS.to_vec(),
        expected_value_difference: vec![],
        expected_value_difference_std: vec![],
        policy_agreement: vec![],
        policy_agreement_std: vec![],
        visitation_linf: vec![],
        visitation_linf_std: vec![],
        converged_fraction: vec![],
        mean_iterations: vec![],
        replicates: REPLICATES,
    };
    for i in 0..DEMOS.len() {
        let (a, b) = mean_std(&column(i, &|o| o.evd));
        m.expected_value_difference.push(a);
        m.expected_value_difference_std.push(b);
        let (a, b) = mean_std(&column(i, &|o| o.agreement));
        m.policy_agreement.push(a);
        m.policy_agreement_std.push(b);
        let (a, b) = mean_std(&column(i, &|o| o.visitation));
        m.visitation_linf.push(a);
        m.visitation_linf_std.push(b);
        m.converged_fraction
            .push(mean_std(&column(i, &|o| f64::from(u8::from(o.converged)))).0);
        m.mean_iterations.push(mean_std(&column(i, &|o| o.iterations as f64)).0);
    }
    ctx.write_json("metrics.json", &m)?;

    let mut report = String::new();
    report.push_str("# maxent-recovery\n\n");
    report.push_str(&format!(
        "`cargo xtask experiment maxent-recovery --seed {}`: {REPLICATES} replicates of a {SIDE}×{SIDE} grid \
         with {} blob feature maps (class 0 = obstacles), a terminal goal and true weights θ* ≥ 0; \
         demonstrations sampled from the soft-optimal policy of θ* (horizon {HORIZON}); θ̂ learned by \
         L-BFGS from 0. Mean ± standard deviation over the replicates.\n\n",
        ctx.seed, config.features
    ));
    report.push_str("| demonstrations | expected value difference | policy agreement | ‖D_demo − D_π‖∞ | converged | mean updates |\n");
    report.push_str("|---|---|---|---|---|---|\n");
    for i in 0..DEMOS.len() {
        report.push_str(&format!(
            "| {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.4} ± {:.4} | {:.0}% | {:.0} |\n",
            DEMOS[i],
            m.expected_value_difference[i],
            m.expected_value_difference_std[i],
            m.policy_agreement[i],
            m.policy_agreement_std[i],
            m.visitation_linf[i],
            m.visitation_linf_std[i],
            100.0 * m.converged_fraction[i],
            m.mean_iterations[i],
        ));
    }
    report.push_str(
        "\nExpected value difference: over uniform starts among the cells that reach the goal, the true \
         return of the optimal (hard-max) policy of θ* minus the true return of the optimal policy of θ̂, \
         both over the full horizon. Policy agreement: the fraction of those cells whose greedy action \
         under θ̂ is optimal under θ*. ‖D_demo − D_π‖∞: the largest gap, over states, between the \
         demonstrations' visitation and the learned policy's expected visitation from the same starts \
         (mean over demonstrations of Σ_t D_t(s)).\n\n\
         The documents report no such figure: the thesis (section 4.2) says only that the learned weights \
         of H3 were highest for the path feature maps. `converged`: the share of runs that met a stopping \
         rule (gradient norm 1e-6 or a relative log-likelihood change below 1e-12) within 300 updates; \
         with one demonstration the maximum-likelihood weights are poorly determined, and the expected \
         value difference varies most.\n",
    );
    ctx.write_text("report.md", &report)?;

    let x: Vec<f64> = DEMOS.iter().map(|&n| n as f64).collect();
    let series = |name: &str, mean: &[f64], std: &[f64]| Series {
        name: name.into(),
        points: x.iter().copied().zip(mean.iter().copied()).collect(),
        band: Some(
            x.iter()
                .zip(mean.iter().zip(std))
                .map(|(&x, (&m, &s))| (x, m - s, m + s))
                .collect(),
        ),
    };
    let figures = [
        (
            "evd",
            "Expected value difference (nats of true reward)",
            "EVD",
            series(
                "mean ± std",
                &m.expected_value_difference,
                &m.expected_value_difference_std,
            ),
        ),
        (
            "agreement",
            "Policy agreement",
            "fraction of states",
            series("mean ± std", &m.policy_agreement, &m.policy_agreement_std),
        ),
        (
            "visitation",
            "‖D_demo − D_π‖∞",
            "visitation gap",
            series("mean ± std", &m.visitation_linf, &m.visitation_linf_std),
        ),
    ];
    for (stem, title, y_label, s) in figures {
        let chart = LineChart {
            title,
            x_label: "demonstrations",
            y_label,
            series: std::slice::from_ref(&s),
            log_x: true,
        };
        plot::save(ctx.dir(), stem, &chart)?;
    }
    print!("{report}");
    Ok(())
}
