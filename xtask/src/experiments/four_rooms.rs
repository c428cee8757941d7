//! `four-rooms`: subgoal discovery in the four-rooms world of Sutton, Precup & Singh
//! (1999) over several start/goal pairs, beside the betweenness baseline.

use super::Context;
use super::subgoal_common::{Learning, domain, learn, num};
use crate::plot::{self, Heatmap};
use anyhow::{Context as _, Result, bail};
use hirl_gridworld::{Cell, Task};
use hirl_mdp::{Mdp, StateId};
use hirl_subgoals::{Aggregate, SubgoalDiscovery, SubgoalParams, TransitionGraph, betweenness, local_maxima};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Threshold rule: ρ = mean + `SPREAD` standard deviations of the ratios, per pair.
const SPREAD: f64 = 2.0;

/// `(start, goal)` as (row, col): opposite room corners, then opposite room centres.
const PAIRS: [((u16, u16), (u16, u16)); 8] = [
    ((1, 1), (11, 11)),
    ((11, 11), (1, 1)),
    ((1, 11), (11, 1)),
    ((11, 1), (1, 11)),
    ((9, 9), (3, 3)),
    ((9, 3), (3, 9)),
    ((3, 9), (9, 3)),
    ((3, 3), (9, 9)),
];

#[derive(Serialize)]
struct Config {
    seed: u64,
    domain: &'static str,
    learning: Learning,
    learning_rng_streams: &'static str,
    pairs: Vec<[[u16; 2]; 2]>,
    self_loops: &'static str,
    aggregate: &'static str,
    horizon: usize,
    tolerance: f64,
    rho_rule: String,
    corridor: &'static str,
}

#[derive(Serialize)]
struct PairResult {
    start: [u16; 2],
    goal: [u16; 2],
    rho: f64,
    subgoals: Vec<[u16; 2]>,
    /// Hallways that are subgoals themselves.
    hallways_exact: Vec<[u16; 2]>,
    /// Hallways with a subgoal in their corridor (the hallway or a cell next to it).
    hallways_corridor: Vec<[u16; 2]>,
    /// Each subgoal's place: `corridor` (a hallway or next to one), `near hallway`
    /// (two cells from one), `goal approach` (within two cells of the goal), `other`.
    kinds: Vec<&'static str>,
    policy_value_start: f64,
    optimal_value_start: f64,
    optimal_action_fraction: f64,
    terms: usize,
    stationary: bool,
    /// Per hallway (in `hallways` order): its count `C(s)` and the largest count of the
    /// other cells of its corridor.
    hallway_counts: Vec<[f64; 2]>,
}

#[derive(Serialize)]
struct Metrics {
    hallways: Vec<[u16; 2]>,
    subgoals: Vec<[u16; 2]>,
    betweenness_top: Vec<[u16; 2]>,
    // beyond the keys the issue names
    subgoal_frequency: BTreeMap<String, usize>,
    hallways_found_exact: Vec<[u16; 2]>,
    hallways_found_corridor: Vec<[u16; 2]>,
    subgoals_outside_corridors: Vec<[u16; 2]>,
    betweenness_hallways: Vec<f64>,
    /// (pair, hallway) cases where a neighbouring corridor cell has a larger count than
    /// the hallway, of `hallway_cases`.
    hallways_below_a_neighbour: usize,
    hallway_cases: usize,
    pairs: Vec<PairResult>,
}

fn rc(c: Cell) -> [u16; 2] {
    c.row_col()
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let base = domain("four_rooms.ron")?;
    let learning = Learning {
        gamma: 0.9,
        learning_rate: 0.1,
        exploration: 0.1,
        episodes: 20_000,
        max_steps: 1000,
        exploring_starts: true,
    };
    let mut params = SubgoalParams::new(SPREAD);
    // `FOUR_ROOMS_TRIAL=aggregate=max` takes each state's largest ratio over its positions
    // instead of their mean (the reported figures use the mean)
    let aggregate = match std::env::var("FOUR_ROOMS_TRIAL").ok().as_deref() {
        None | Some("") | Some("aggregate=mean") => "mean",
        Some("aggregate=max") => {
            params.aggregate = Aggregate::Max;
            "max"
        }
        Some(other) => bail!("FOUR_ROOMS_TRIAL must be aggregate=mean or aggregate=max, not {other:?}"),
    };
    let config = Config {
        seed: ctx.seed,
        domain: "fixtures/domains/four_rooms.ron",
        learning: learning.clone(),
        learning_rng_streams: "pair k (0-based) learns from stream k",
        pairs: PAIRS.iter().map(|&(s, g)| [[s.0, s.1], [g.0, g.1]]).collect(),
        self_loops: "skip",
        aggregate,
        horizon: base.n_states(),
        tolerance: params.tolerance.unwrap_or(0.0),
        rho_rule: format!("mean + {SPREAD} standard deviations of the ratios, per pair"),
        corridor: "a hallway and the free cells next to it",
    };
    ctx.write_json("config.json", &config)?;

    let hallways = base.layout().doorways();
    // the corridor of a hallway: itself and its free neighbours
    let graph = TransitionGraph::from_edges(base.layout().n_places(), &base.place_edges())?;
    let corridor = |h: Cell| -> Result<Vec<Cell>> {
        let p = base.state_of_cell(h).context("hallways are free cells")?;
        let mut cells = vec![h];
        cells.extend(
            graph
                .successors(p.index())
                .filter_map(|q| base.cell_of(StateId::new(q))),
        );
        Ok(cells)
    };
    let corridors: Vec<Vec<Cell>> = hallways.iter().map(|&h| corridor(h)).collect::<Result<_>>()?;

    let mut pairs = Vec::new();
    let mut frequency: BTreeMap<[u16; 2], usize> = BTreeMap::new();
    let mut first_ratios = None;
    for (k, &((sr, sc), (gr, gc))) in PAIRS.iter().enumerate() {
        let (start, goal) = (Cell::new(0, sr, sc), Cell::new(0, gr, gc));
        let world = base.with_task(Task::Navigate { start, goal })?;
        let learned = learn(&world, &learning, ctx.seed, k as u64)?;
        let found = SubgoalDiscovery::new(&world, &learned.policy, params)?.exhaustive()?;
        let rho = found.spread_threshold(SPREAD);
        let found = found.with_rho(rho)?;
        let cells: Vec<Cell> = found.subgoals.iter().filter_map(|s| world.cell_of(s)).collect();
        let dist = |a: Cell, b: Cell| a.row.abs_diff(b.row) + a.col.abs_diff(b.col);
        let kinds = cells
            .iter()
            .map(|&c| {
                let to_hall = hallways.iter().map(|&h| dist(c, h)).min().unwrap_or(u16::MAX);
                if to_hall <= 1 {
                    "corridor"
                } else if to_hall == 2 {
                    "near hallway"
                } else if dist(c, goal) <= 2 {
                    "goal approach"
                } else {
                    "other"
                }
            })
            .collect();
        for c in &cells {
            *frequency.entry(rc(*c)).or_default() += 1;
        }
        let count = |c: Cell| world.state_of_cell(c).map_or(0.0, |s| found.counts[s.index()]);
        let hallway_counts = hallways
            .iter()
            .zip(&corridors)
            .map(|(&h, cor)| {
                let next = cor.iter().filter(|&&c| c != h).map(|&c| count(c)).fold(0.0, f64::max);
                [count(h), next]
            })
            .collect();
        if first_ratios.is_none() {
            first_ratios = Some((world.clone(), found.clone()));
        }
        pairs.push(PairResult {
            start: rc(start),
            goal: rc(goal),
            rho,
            subgoals: cells.iter().map(|&c| rc(c)).collect(),
            hallways_exact: hallways.iter().filter(|h| cells.contains(h)).map(|&h| rc(h)).collect(),
            hallways_corridor: hallways
                .iter()
                .zip(&corridors)
                .filter(|(_, cor)| cells.iter().any(|c| cor.contains(c)))
                .map(|(&h, _)| rc(h))
                .collect(),
            kinds,
            policy_value_start: learned.value_start,
            optimal_value_start: learned.optimal_value_start,
            optimal_action_fraction: learned.optimal_action_fraction,
            terms: found.steps,
            stationary: found.stationary,
            hallway_counts,
        });
    }
    let subgoals: Vec<[u16; 2]> = frequency.keys().copied().collect();
    let in_any_corridor = |x: &[u16; 2]| corridors.iter().flatten().any(|c| rc(*c) == *x);
    let found_exact: Vec<[u16; 2]> = hallways
        .iter()
        .map(|&h| rc(h))
        .filter(|h| frequency.contains_key(h))
        .collect();
    let found_corridor: Vec<[u16; 2]> = hallways
        .iter()
        .zip(&corridors)
        .filter(|(_, cor)| cor.iter().any(|c| frequency.contains_key(&rc(*c))))
        .map(|(&h, _)| rc(h))
        .collect();
    let outside: Vec<[u16; 2]> = subgoals.iter().filter(|x| !in_any_corridor(x)).copied().collect();

    // the baseline, on the task-free move graph
    let bc = betweenness(&graph);
    let maxima = local_maxima(&graph, &bc)?;
    let betweenness_top: Vec<[u16; 2]> = maxima.iter().filter_map(|&s| base.cell_of(s)).map(rc).collect();
    let betweenness_hallways: Vec<f64> = hallways
        .iter()
        .map(|&h| base.state_of_cell(h).map_or(0.0, |s| bc[s.index()]))
        .collect();

    // figures
    let n_pairs = PAIRS.len() as f64;
    let freq_grid = base.layout().floor_map(0, |c| {
        Some(frequency.get(&rc(c)).copied().unwrap_or(0) as f64 / n_pairs)
    });
    let hall_marks: Vec<((usize, usize), &str)> = hallways
        .iter()
        .map(|h| ((usize::from(h.row), usize::from(h.col)), "H"))
        .collect();
    plot::save(
        ctx.dir(),
        "four_rooms_subgoal_frequency",
        &Heatmap {
            title: "Fraction of the 8 start/goal pairs with a subgoal at the cell (H = hallway)",
            values: &freq_grid,
            marks: &hall_marks,
            range: Some((0.0, 1.0)),
            cell: 36,
        },
    )?;
    let bc_grid = base
        .layout()
        .floor_map(0, |c| base.state_of_cell(c).map(|s| bc[s.index()]));
    plot::save(
        ctx.dir(),
        "four_rooms_betweenness",
        &Heatmap {
            title: "Betweenness centrality of the move graph (H = hallway)",
            values: &bc_grid,
            marks: &hall_marks,
            range: None,
            cell: 36,
        },
    )?;
    if let Some((world, found)) = &first_ratios {
        let grid = world.layout().floor_map(0, |c| {
            let s = world.state_of_cell(c)?;
            Some(found.ratio(s).unwrap_or(0.0))
        });
        let mut marks = hall_marks.clone();
        for s in found.subgoals.iter() {
            if let Some(c) = world.cell_of(s) {
                marks.push(((usize::from(c.row), usize::from(c.col)), "*"));
            }
        }
        plot::save(
            ctx.dir(),
            "four_rooms_ratio_pair0",
            &Heatmap {
                title: "Gradient ratio, pair 1 (start (1, 1), goal (11, 11)); * = subgoal",
                values: &grid,
                marks: &marks,
                range: None,
                cell: 36,
            },
        )?;
    }

    let hallway_cases = pairs.iter().map(|p| p.hallway_counts.len()).sum();
    let hallways_below_a_neighbour = pairs
        .iter()
        .flat_map(|p| &p.hallway_counts)
        .filter(|c| c[1] > c[0])
        .count();
    let metrics = Metrics {
        hallways: hallways.iter().map(|&h| rc(h)).collect(),
        subgoals: subgoals.clone(),
        betweenness_top: betweenness_top.clone(),
        subgoal_frequency: frequency.iter().map(|(k, v)| (format!("{k:?}"), *v)).collect(),
        hallways_found_exact: found_exact.clone(),
        hallways_found_corridor: found_corridor.clone(),
        subgoals_outside_corridors: outside.clone(),
        betweenness_hallways: betweenness_hallways.clone(),
        hallways_below_a_neighbour,
        hallway_cases,
        pairs,
    };
    ctx.write_json("metrics.json", &metrics)?;

    let mut r = String::new();
    writeln!(
        r,
        "# four-rooms: subgoals in the four-rooms world (Sutton, Precup & Singh 1999)\n"
    )?;
    writeln!(
        r,
        "Command: `cargo xtask experiment four-rooms --seed {}`. Domain `fixtures/domains/four_rooms.ron` (104 cells, \
         hallways {:?}; 4 moves, the chosen one with probability 2/3 and each other with 1/9; reward 0 per step and +1 \
         at the goal). For each of {} start/goal pairs: Q-learning (γ {}, α {}, ε {}, {} episodes of at most {} steps \
         from uniformly drawn start states; seed {}, stream = pair index), the exhaustive count metric of the greedy \
         policy (n ≤ |S| = 104), the gradient ratio, and ρ = mean + {SPREAD} std of its ratios.\n",
        ctx.seed,
        metrics.hallways,
        PAIRS.len(),
        learning.gamma,
        learning.learning_rate,
        learning.exploration,
        learning.episodes,
        learning.max_steps,
        ctx.seed
    )?;
    writeln!(r, "| quantity | expected | measured |")?;
    writeln!(r, "|---|---|---|")?;
    writeln!(
        r,
        "| hallways that are a subgoal of some pair | all four | {} of 4: {:?} |",
        found_exact.len(),
        found_exact
    )?;
    writeln!(
        r,
        "| hallways with a subgoal in their corridor (hallway or next cell) | all four | {} of 4: {:?} |",
        found_corridor.len(),
        found_corridor
    )?;
    writeln!(r, "| subgoal cells outside the corridors | none | {outside:?} |")?;
    writeln!(
        r,
        "| betweenness: local maxima (Şimşek & Barto 2008) | the hallways | {betweenness_top:?} |"
    )?;
    writeln!(
        r,
        "| betweenness of the hallways | — | {} |",
        betweenness_hallways
            .iter()
            .map(|&b| num(b))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    writeln!(
        r,
        "| hallways whose count C(s) is below that of a cell next to them in the corridor, over pairs × hallways | — | {} of {} |",
        hallways_below_a_neighbour, hallway_cases
    )?;
    writeln!(r, "\nPer pair:\n")?;
    writeln!(
        r,
        "| start | goal | V^π(start) / V* | optimal actions | ρ | subgoals | hallways (exact) | hallways (corridor) |"
    )?;
    writeln!(r, "|---|---|---|---|---|---|---|---|")?;
    for p in &metrics.pairs {
        writeln!(
            r,
            "| {:?} | {:?} | {} / {} | {:.0} % | {} | {:?} | {:?} | {:?} |",
            p.start,
            p.goal,
            num(p.policy_value_start),
            num(p.optimal_value_start),
            100.0 * p.optimal_action_fraction,
            num(p.rho),
            p.subgoals,
            p.hallways_exact,
            p.hallways_corridor
        )?;
    }
    writeln!(
        r,
        "\nSubgoal frequency over the pairs (cell: pairs): {:?}\n",
        metrics.subgoal_frequency
    )?;
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for p in &metrics.pairs {
        for k in &p.kinds {
            *kinds.entry(k).or_default() += 1;
        }
    }
    writeln!(
        r,
        "Where the {} subgoals of the {} pairs lie (corridor: a hallway or a cell next to it; near hallway: two cells \
         from one; goal approach: within two cells of the pair's goal): {kinds:?}.\n",
        kinds.values().sum::<usize>(),
        PAIRS.len()
    )?;
    writeln!(r, "## Reading the result\n")?;
    writeln!(
        r,
        "With four moves a hallway and its two neighbours form a three-cell corridor that every path between two \
         rooms crosses. Under slips the cell where the paths *enter* the corridor collects the paths that slip back \
         and return (C(s) counts arrivals, eq. 5; in {} of {} (pair, hallway) cases a cell next to the hallway has \
         the larger count), so the jump of the count falls on the corridor's entry on the side \
         the paths come from rather than on the hallway cell: {} of the four hallways are subgoals themselves, {} \
         have a subgoal in their corridor. Betweenness, which counts shortest paths on the move graph and ignores \
         the policy, has the same geometry: the corridor's ends also carry paths inside their rooms and are its local \
         maxima, the hallways a little below them. A hallway that no path of a pair needs is not that pair's \
         subgoal, and cells where a policy's paths converge before the goal are (as in the two-room world). The \
         count sums of every pair stopped at n = {} terms (|S|, eq. 5; stationary: {}), the slow tail of slippery \
         paths being still above the tolerance there.\n",
        hallways_below_a_neighbour,
        hallway_cases,
        found_exact.len(),
        found_corridor.len(),
        metrics.pairs.iter().map(|p| p.terms).max().unwrap_or(0),
        metrics.pairs.iter().any(|p| p.stationary)
    )?;
    writeln!(
        r,
        "Figures: `four_rooms_subgoal_frequency.svg/png`, `four_rooms_betweenness.svg/png`, \
         `four_rooms_ratio_pair0.svg/png`.\n\n`metrics.json` is byte-identical for the same seed and build."
    )?;
    ctx.write_text("report.md", &r)?;
    Ok(())
}
