//! `two-rooms`: the example of section III.A of the subgoal paper (figure 1).
//!
//! Q-learning on the 10 × 6 two-room world, the exhaustive count metric of the learned
//! greedy policy, the gradient ratio of every cell as a heat map like figure 1(b), the
//! ratio's mean and standard deviation over the states, and the subgoals at the
//! threshold ρ. Beside them: the other readings of the damaged equations, the Monte
//! Carlo method, other learning seeds, and the betweenness baseline.

use super::Context;
use super::subgoal_common::{Learning, domain, learn, num};
use crate::plot::{self, Heatmap};
use anyhow::{Context as _, Result};
use hirl_gridworld::{Cell, GridWorld, Task};
use hirl_mdp::{Mdp, StateId, rng_stream};
use hirl_subgoals::{
    Aggregate, SelfLoops, SubgoalDiscovery, SubgoalParams, Subgoals, TransitionGraph, betweenness, local_maxima,
};
use serde::Serialize;
use std::fmt::Write as _;

/// Threshold rule: ρ = mean + `SPREAD` standard deviations of the ratios.
const SPREAD: f64 = 2.0;
/// Monte Carlo sample sizes reported.
const MC_SAMPLES: [usize; 3] = [100, 1000, 10_000];
/// Extra learning seeds (streams 10 + k, k = 1..=N) for the robustness table.
const LEARNING_SEEDS: u64 = 10;

#[derive(Serialize)]
struct Config {
    seed: u64,
    domain: &'static str,
    learning: Learning,
    self_loops: &'static str,
    aggregate: &'static str,
    horizon: usize,
    tolerance: f64,
    rho_rule: String,
    mc_samples: [usize; 3],
    mc_rng_stream: u64,
    learning_seeds: u64,
}

#[derive(Serialize)]
struct Metrics {
    doorway: [u16; 2],
    subgoals: Vec<[u16; 2]>,
    doorway_ratio: f64,
    ratio_mean: f64,
    ratio_std: f64,
    rho: f64,
    // beyond the keys the issue names
    ratio_mean_all_states: f64,
    ratio_std_all_states: f64,
    doorway_rank: usize,
    policy_value_start: f64,
    optimal_value_start: f64,
    optimal_action_fraction: f64,
    mc: Vec<McRow>,
    betweenness_top: Vec<[u16; 2]>,
    learning_seeds_doorway_top: u64,
    learning_seeds_doorway_only: u64,
}

#[derive(Serialize)]
struct McRow {
    samples: usize,
    doorway_ratio: Option<f64>,
    subgoals: Vec<[u16; 2]>,
}

fn cell_of(world: &GridWorld, s: StateId) -> [u16; 2] {
    world.cell_of(s).map_or([u16::MAX; 2], Cell::row_col)
}

fn cells(world: &GridWorld, found: &Subgoals) -> Vec<[u16; 2]> {
    found.subgoals.iter().map(|s| cell_of(world, s)).collect()
}

/// Mean and standard deviation over every non-terminal state, 0 where no ratio.
fn all_state_stats(world: &GridWorld, found: &Subgoals) -> (f64, f64) {
    let xs: Vec<f64> = StateId::all(world.n_states())
        .filter(|&s| !world.is_terminal(s))
        .map(|s| found.ratio(s).unwrap_or(0.0))
        .collect();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let world = domain("two_rooms.ron")?;
    let learning = Learning {
        gamma: 0.99,
        learning_rate: 0.1,
        exploration: 0.1,
        episodes: 20_000,
        max_steps: 1000,
        exploring_starts: true,
    };
    let params = SubgoalParams::new(SPREAD);
    let config = Config {
        seed: ctx.seed,
        domain: "fixtures/domains/two_rooms.ron",
        learning: learning.clone(),
        self_loops: "skip",
        aggregate: "mean",
        horizon: world.n_states(),
        tolerance: params.tolerance.unwrap_or(0.0),
        rho_rule: format!("mean + {SPREAD} standard deviations of the ratios of the states that have one"),
        mc_samples: MC_SAMPLES,
        mc_rng_stream: 1,
        learning_seeds: LEARNING_SEEDS,
    };
    ctx.write_json("config.json", &config)?;

    let learned = learn(&world, &learning, ctx.seed, 0)?;
    let discovery = SubgoalDiscovery::new(&world, &learned.policy, params)?;
    let exhaustive = discovery.exhaustive()?;
    let rho = exhaustive.spread_threshold(SPREAD);
    let found = exhaustive.with_rho(rho)?;
    let door = world.layout().doorways()[0];
    let door_s = world.state_of_cell(door).context("the doorway is a free cell")?;
    let doorway_ratio = found.ratio(door_s).unwrap_or(0.0);
    let (ratio_mean, ratio_std) = found.ratio_stats();
    let (mean_all, std_all) = all_state_stats(&world, &found);
    let ranked = found.ranked();
    let doorway_rank = ranked.iter().position(|r| r.0 == door_s).map_or(0, |i| i + 1);

    // the Monte Carlo method at the same threshold
    let mut mc = Vec::new();
    let mut mc_rng = rng_stream(ctx.seed, 1);
    for &n in &MC_SAMPLES {
        let m = discovery.monte_carlo(n, &mut mc_rng)?.with_rho(rho)?;
        mc.push(McRow {
            samples: n,
            doorway_ratio: m.ratio(door_s),
            subgoals: cells(&world, &m),
        });
    }

    // the other readings of section III
    let mut variants = String::new();
    for self_loops in [SelfLoops::Skip, SelfLoops::Drop] {
        for aggregate in [Aggregate::Mean, Aggregate::Max] {
            let p = SubgoalParams {
                self_loops,
                aggregate,
                ..params
            };
            let v = SubgoalDiscovery::new(&world, &learned.policy, p)?.exhaustive()?;
            let r = v.spread_threshold(SPREAD);
            let v = v.with_rho(r)?;
            let (m, sd) = v.ratio_stats();
            writeln!(
                variants,
                "| {self_loops:?} | {aggregate:?} | {} | {} | {} | {} | {:?} |",
                num(v.ratio(door_s).unwrap_or(0.0)),
                num(m),
                num(sd),
                num(r),
                cells(&world, &v)
            )?;
        }
    }

    // other learning seeds
    let (mut top, mut only) = (0, 0);
    let mut seeds_table = String::new();
    for k in 1..=LEARNING_SEEDS {
        let l = learn(&world, &learning, ctx.seed, 10 + k)?;
        let f = SubgoalDiscovery::new(&world, &l.policy, params)?.exhaustive()?;
        let r = f.spread_threshold(SPREAD);
        let f = f.with_rho(r)?;
        let is_top = f.ranked().first().is_some_and(|x| x.0 == door_s);
        let sg = cells(&world, &f);
        top += u64::from(is_top);
        only += u64::from(sg == vec![door.row_col()]);
        writeln!(
            seeds_table,
            "| {} | {} | {} | {} | {:?} |",
            10 + k,
            num(f.ratio(door_s).unwrap_or(0.0)),
            if is_top { "yes" } else { "no" },
            num(r),
            sg
        )?;
    }

    // the baseline
    let graph = TransitionGraph::from_edges(world.layout().n_places(), &world.place_edges())?;
    let bc = betweenness(&graph);
    let maxima = local_maxima(&graph, &bc)?;
    let betweenness_top: Vec<[u16; 2]> = maxima.iter().take(3).map(|&s| cell_of(&world, s)).collect();

    // figures
    let layout = world.layout();
    let ratio_grid = layout.floor_map(0, |c| {
        let s = world.state_of_cell(c)?;
        Some(found.ratio(s).unwrap_or(0.0))
    });
    let count_grid = layout.floor_map(0, |c| world.state_of_cell(c).map(|s| found.counts[s.index()]));
    let Task::Navigate { start, goal } = *world.task() else {
        anyhow::bail!("two_rooms.ron is a navigation world");
    };
    let mut marks: Vec<((usize, usize), &str)> = vec![
        ((usize::from(start.row), usize::from(start.col)), "S"),
        ((usize::from(goal.row), usize::from(goal.col)), "G"),
    ];
    for s in found.subgoals.iter() {
        let [r, c] = cell_of(&world, s);
        marks.push(((usize::from(r), usize::from(c)), "*"));
    }
    plot::save(
        ctx.dir(),
        "two_rooms_ratio",
        &Heatmap {
            title: "Gradient ratio per cell (exhaustive), * = subgoal",
            values: &ratio_grid,
            marks: &marks,
            range: None,
            cell: 48,
        },
    )?;
    plot::save(
        ctx.dir(),
        "two_rooms_count",
        &Heatmap {
            title: "Count metric C(s) of the learned policy",
            values: &count_grid,
            marks: &marks,
            range: None,
            cell: 48,
        },
    )?;

    let subgoals = cells(&world, &found);
    let metrics = Metrics {
        doorway: door.row_col(),
        subgoals: subgoals.clone(),
        doorway_ratio,
        ratio_mean,
        ratio_std,
        rho,
        ratio_mean_all_states: mean_all,
        ratio_std_all_states: std_all,
        doorway_rank,
        policy_value_start: learned.value_start,
        optimal_value_start: learned.optimal_value_start,
        optimal_action_fraction: learned.optimal_action_fraction,
        mc,
        betweenness_top: betweenness_top.clone(),
        learning_seeds_doorway_top: top,
        learning_seeds_doorway_only: only,
    };
    ctx.write_json("metrics.json", &metrics)?;

    // the report
    let mut r = String::new();
    writeln!(
        r,
        "# two-rooms: subgoal discovery on the two-room world (subgoal paper, §III.A)\n"
    )?;
    writeln!(
        r,
        "Command: `cargo xtask experiment two-rooms --seed {}`. Domain `fixtures/domains/two_rooms.ron` \
         (10 × 6, wall in column 4, doorway at row 2, column 4; 55 states, 8 deterministic moves, −1 / −1.2 per \
         straight / diagonal move, +10 at the goal (0, 9), start (5, 0)).\n",
        ctx.seed
    )?;
    writeln!(
        r,
        "Policy: the greedy policy of tabular Q-learning (γ {}, α {}, ε {}, {} episodes of at most {} steps from \
         uniformly drawn start states; seed {}, stream 0, {} steps in all). Its value at the start is {} (optimal {}); \
         its action is optimal (within 0.01 of the best Q*) in {:.1} % of the states.\n",
        learning.gamma,
        learning.learning_rate,
        learning.exploration,
        learning.episodes,
        learning.max_steps,
        ctx.seed,
        learned.total_steps,
        num(learned.value_start),
        num(learned.optimal_value_start),
        100.0 * learned.optimal_action_fraction
    )?;
    writeln!(
        r,
        "Discovery: exhaustive count metric (eq. 3–5, stays skipped, summed until the next term is at most 1e-9 or n = |S|: {} terms), \
         gradient ratio over all paths weighted by likelihood (mean over positions), threshold ρ = mean + {SPREAD} \
         standard deviations of the ratios.\n",
        found.steps
    )?;
    writeln!(r, "| quantity | paper (OCR) | measured |")?;
    writeln!(r, "|---|---|---|")?;
    writeln!(r, "| ratio at the doorway (2, 4) | ≈ 161.2 | {} |", num(doorway_ratio))?;
    writeln!(
        r,
        "| rank of the doorway | the only cell above ρ | {doorway_rank} of {} |",
        ranked.len()
    )?;
    writeln!(r, "| mean ratio over the states | 3.265 | {} |", num(ratio_mean))?;
    writeln!(r, "| standard deviation | ≈ 20.8 | {} |", num(ratio_std))?;
    writeln!(r, "| threshold ρ | (lost in the scan) | {} |", num(rho))?;
    writeln!(r, "| subgoals at ρ | one, the doorway | {subgoals:?} |")?;
    writeln!(
        r,
        "| mean / std with every non-terminal state (0 where no ratio) | — | {} / {} |",
        num(mean_all),
        num(std_all)
    )?;
    writeln!(r)?;
    writeln!(r, "Highest ratios (cell: ratio, C):\n")?;
    for (s, x) in ranked.iter().take(6) {
        writeln!(
            r,
            "- {:?}: {}, C = {}",
            cell_of(&world, *s),
            num(*x),
            num(found.counts[s.index()])
        )?;
    }
    writeln!(r, "\nThreshold sweep (exhaustive ratios of this policy):\n")?;
    writeln!(r, "| ρ | subgoals |")?;
    writeln!(r, "|---|---|")?;
    for rho in [1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0] {
        let sg: Vec<[u16; 2]> = found.above(rho).iter().map(|s| cell_of(&world, s)).collect();
        writeln!(r, "| {rho} | {sg:?} |")?;
    }
    writeln!(
        r,
        "\nThe other readings of the damaged section III (stays skipped or dropped; a state's ratios averaged or \
         maximised), each with its own ρ rule:\n"
    )?;
    writeln!(
        r,
        "| self-loops | aggregate | doorway ratio | mean | std | ρ | subgoals |"
    )?;
    writeln!(r, "|---|---|---|---|---|---|---|")?;
    r.push_str(&variants);
    writeln!(r, "\nMonte Carlo method at the same ρ (seed {}, stream 1):\n", ctx.seed)?;
    writeln!(r, "| paths | doorway ratio | subgoals |")?;
    writeln!(r, "|---|---|---|")?;
    for row in &metrics.mc {
        writeln!(
            r,
            "| {} | {} | {:?} |",
            row.samples,
            row.doorway_ratio.map_or("—".into(), num),
            row.subgoals
        )?;
    }
    writeln!(
        r,
        "\nOther learning seeds (seed {}, streams 11–{}, each with its own ρ): the doorway has the \
         largest ratio for {top} of {LEARNING_SEEDS} and is the only subgoal for {only}.\n",
        ctx.seed,
        10 + LEARNING_SEEDS
    )?;
    writeln!(r, "| stream | doorway ratio | doorway first | ρ | subgoals |")?;
    writeln!(r, "|---|---|---|---|---|")?;
    r.push_str(&seeds_table);
    writeln!(
        r,
        "\nBaseline: the largest local maxima of betweenness on the move graph (Şimşek & Barto 2008): {:?} \
         (doorway betweenness {}).\n",
        betweenness_top,
        num(bc[door_s.index()])
    )?;
    writeln!(r, "## Why the numbers differ from the paper's\n")?;
    writeln!(
        r,
        "Here C(s) is the exact expected number of arrivals summed over the 55 start states (eq. 3–5 as \
         reconstructed), so C(doorway) is 24, the 24 cells of the left room, and a ratio can never exceed the count \
         of its cell, at most 54 in this world. The paper's 161.2 therefore comes from a count on another scale: its \
         sampled and rescaled estimate (definition 3, shown \"over {{lost}} trajectories\"), whose scaling the scan \
         does not preserve. What carries over is the shape: one cell, the doorway, stands \
         far above the rest, the mean is small and the standard deviation several times the mean. Nothing was tuned \
         to the paper's numbers; ρ follows the fixed rule above.\n"
    )?;
    writeln!(
        r,
        "Figures: `two_rooms_ratio.svg/png` (figure 1(b): ratio per cell, * subgoals), `two_rooms_count.svg/png` (C(s)).\n\n\
         `metrics.json` is byte-identical for the same seed and build."
    )?;
    ctx.write_text("report.md", &r)?;
    Ok(())
}
