//! `three-rooms`: the stairway pick-and-drop world of section VI of the subgoal paper
//! (figures 3 and 4).
//!
//! Q-learning of the first task, then subgoal discovery on its policy by the exhaustive
//! and by the Monte Carlo method; the number of sampled paths the Monte Carlo method needs
//! to find every subgoal the exhaustive method finds (figure 4(b)), over 20 seeds; and the
//! wall time of both methods on the same policy in the same run (figure 4(a)).

use super::Context;
use super::subgoal_common::{Learning, StateLabel, domain, label, learn, num, quantile};
use crate::plot::{self, Heatmap, LineChart, Series};
use crate::util::median_time;
use anyhow::Result;
use hirl_gridworld::{GridState, GridWorld, Place};
use hirl_mdp::{Mdp, StateId, StateSet, rng_stream};
use hirl_subgoals::{CountBound, SubgoalDiscovery, SubgoalParams, Subgoals};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Threshold rule: ρ = mean + `SPREAD` standard deviations of the exhaustive ratios.
const SPREAD: f64 = 2.0;
/// Seeds (streams 100 + k) of the samples-needed experiment.
const SEEDS: u64 = 20;
/// Most paths tried per seed.
const MAX_SAMPLES: usize = 5000;
/// Paths of the reported Monte Carlo subgoal set.
const MC_SAMPLES: usize = 1000;
/// Repeats of each timing (the median is reported).
const TIMING_REPEATS: usize = 7;
/// A useful subgoal clears ρ by this fraction: closer to the threshold, any finite sample
/// decides it by chance (the margin of theorem 1).
const MARGIN: f64 = 0.1;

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
    mc_samples: usize,
    mc_rng_stream: u64,
    useful_subgoals: String,
    samples_needed_seeds: u64,
    samples_needed_streams: String,
    samples_needed_max: usize,
    samples_grid: String,
    timing_repeats: usize,
}

#[derive(Serialize)]
struct Metrics {
    subgoals_exhaustive: Vec<StateLabel>,
    subgoals_mc: Vec<StateLabel>,
    samples_to_all_subgoals_median: Option<f64>,
    time_exhaustive_s: f64,
    time_mc_s: f64,
    mc_speedup: f64,
    // beyond the keys the issue names
    rho: f64,
    n_states: usize,
    useful_subgoals: usize,
    samples_to_all_subgoals: Vec<Option<usize>>,
    samples_to_all_subgoals_quartiles: [Option<f64>; 2],
    samples_to_every_exhaustive_subgoal: Vec<Option<usize>>,
    samples_to_every_exhaustive_subgoal_median: Option<f64>,
    time_mc_samples: usize,
    bound_samples_epsilon_1: u64,
    bound_samples_epsilon_10: u64,
    policy_value_start: f64,
    optimal_value_start: f64,
    optimal_action_fraction: f64,
    exhaustive_terms: usize,
}

/// The sample sizes at which the Monte Carlo subgoals are checked: every N to 100, every
/// 5th to 500, every 25th to `MAX_SAMPLES`.
fn samples_grid() -> Vec<usize> {
    (1..=100)
        .chain((105..=500).step_by(5))
        .chain((525..=MAX_SAMPLES).step_by(25))
        .collect()
}

fn labels(world: &GridWorld, found: &Subgoals) -> Vec<StateLabel> {
    found
        .subgoals
        .iter()
        .map(|s| label(world, s, found.ratio(s).unwrap_or(0.0)))
        .collect()
}

/// The `q`-quantile of per-seed sample counts, a seed that never got there counting as
/// more than any; `None` when the quantile falls on such a seed.
fn quantile_of(needed: &[Option<usize>], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = needed.iter().map(|n| n.map_or(f64::INFINITY, |n| n as f64)).collect();
    v.sort_by(f64::total_cmp);
    let x = quantile(&v, q);
    x.is_finite().then_some(x)
}

/// `33, 390, —, …`
fn list(needed: &[Option<usize>]) -> String {
    let items: Vec<String> = needed
        .iter()
        .map(|n| n.map_or("—".to_owned(), |n| n.to_string()))
        .collect();
    items.join(", ")
}

fn found_count(useful: &StateSet, found: &StateSet) -> usize {
    useful.iter().filter(|&s| found.contains(s)).count()
}

/// Q-learning of the first task (also the first task of `three-rooms-transfer`).
pub(crate) fn first_task_learning() -> Learning {
    Learning {
        gamma: 0.99,
        learning_rate: 0.05,
        exploration: 0.1,
        episodes: 100_000,
        max_steps: 2000,
        exploring_starts: true,
    }
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let world = domain("three_rooms.ron")?;
    let learning = first_task_learning();
    let params = SubgoalParams::new(SPREAD);
    let config = Config {
        seed: ctx.seed,
        domain: "fixtures/domains/three_rooms.ron",
        learning: learning.clone(),
        self_loops: "skip",
        aggregate: "mean",
        horizon: world.n_states(),
        tolerance: params.tolerance.unwrap_or(0.0),
        rho_rule: format!(
            "mean + {SPREAD} standard deviations of the exhaustive ratios; the Monte Carlo method uses the same ρ"
        ),
        mc_samples: MC_SAMPLES,
        mc_rng_stream: 1,
        useful_subgoals: format!("exhaustive subgoals whose ratio is at least (1 + {MARGIN}) ρ"),
        samples_needed_seeds: SEEDS,
        samples_needed_streams: format!("100..{}", 100 + SEEDS),
        samples_needed_max: MAX_SAMPLES,
        samples_grid: "every N up to 100, every 5th up to 500, every 25th up to 5000".into(),
        timing_repeats: TIMING_REPEATS,
    };
    ctx.write_json("config.json", &config)?;

    let learned = learn(&world, &learning, ctx.seed, 0)?;
    let policy = &learned.policy;
    let discovery = SubgoalDiscovery::new(&world, policy, params)?;
    let exhaustive = discovery.exhaustive()?;
    let rho = exhaustive.spread_threshold(SPREAD);
    let exhaustive = exhaustive.with_rho(rho)?;
    let useful = exhaustive.above((1.0 + MARGIN) * rho);
    let every = exhaustive.subgoals.clone();
    let mc = discovery
        .monte_carlo(MC_SAMPLES, &mut rng_stream(ctx.seed, 1))?
        .with_rho(rho)?;

    // figure 4(b): paths needed until every useful subgoal is found, per seed
    let grid = samples_grid();
    let mut needed: Vec<Option<usize>> = Vec::new();
    let mut needed_every: Vec<Option<usize>> = Vec::new();
    let mut curves: Vec<Vec<usize>> = Vec::new();
    for k in 0..SEEDS {
        let mut rng = rng_stream(ctx.seed, 100 + k);
        let paths = discovery.sample_paths(MAX_SAMPLES, &mut rng)?;
        let (mut first, mut first_every) = (None, None);
        let mut curve = Vec::with_capacity(grid.len());
        for &n in &grid {
            let f = discovery.from_paths(&paths[..n])?.with_rho(rho)?;
            let c = found_count(&useful, &f.subgoals);
            curve.push(c);
            if first.is_none() && c == useful.len() {
                first = Some(n);
            }
            if first_every.is_none() && found_count(&every, &f.subgoals) == every.len() {
                first_every = Some(n);
            }
        }
        needed.push(first);
        needed_every.push(first_every);
        curves.push(curve);
    }
    let median = quantile_of(&needed, 0.5);
    let quartiles = [quantile_of(&needed, 0.25), quantile_of(&needed, 0.75)];
    let median_every = quantile_of(&needed_every, 0.5);

    // figure 4(a): wall time on the same policy, in the same run
    let (time_exhaustive, _) = median_time(TIMING_REPEATS, || {
        SubgoalDiscovery::new(&world, policy, params).and_then(|d| d.exhaustive())
    });
    let time_n = median.map_or(MAX_SAMPLES, |m| m.ceil() as usize);
    let mut timing_rng = rng_stream(ctx.seed, 2);
    let (time_mc, _) = median_time(TIMING_REPEATS, || {
        SubgoalDiscovery::new(&world, policy, params).and_then(|d| d.monte_carlo(time_n, &mut timing_rng))
    });
    let mut mc_times = Vec::new();
    for n in [16usize, 32, 64, 128, 256, 512, 1024, 2048, 4096] {
        let (t, _) = median_time(TIMING_REPEATS, || {
            SubgoalDiscovery::new(&world, policy, params).and_then(|d| d.monte_carlo(n, &mut timing_rng))
        });
        mc_times.push((n as f64, t));
    }

    let bound = discovery.bound();
    let bound_1 = bound.samples(1.0, 0.05)?;
    let bound_10 = bound.samples(10.0, 0.05)?;

    // figures
    let series_time = [
        Series {
            name: "Monte Carlo".into(),
            points: mc_times.clone(),
            band: None,
        },
        Series {
            name: "exhaustive".into(),
            points: vec![(16.0, time_exhaustive), (4096.0, time_exhaustive)],
            band: None,
        },
    ];
    plot::save(
        ctx.dir(),
        "three_rooms_time",
        &LineChart {
            title: "Subgoal discovery time on one policy (figure 4a)",
            x_label: "sampled paths N",
            y_label: "seconds",
            series: &series_time,
            log_x: true,
        },
    )?;
    let mut med = Vec::new();
    let mut band = Vec::new();
    for (i, &n) in grid.iter().enumerate() {
        let mut v: Vec<f64> = curves.iter().map(|c| c[i] as f64).collect();
        v.sort_by(f64::total_cmp);
        med.push((n as f64, quantile(&v, 0.5)));
        band.push((n as f64, quantile(&v, 0.25), quantile(&v, 0.75)));
    }
    let series_found = [Series {
        name: format!(
            "useful subgoals found (of {}), median and quartiles of {SEEDS} seeds",
            useful.len()
        ),
        points: med,
        band: Some(band),
    }];
    plot::save(
        ctx.dir(),
        "three_rooms_samples",
        &LineChart {
            title: "Exhaustive subgoals found by Monte Carlo (figure 4b)",
            x_label: "sampled paths N",
            y_label: "subgoals found",
            series: &series_found,
            log_x: true,
        },
    )?;
    for floor in 0..world.layout().n_floors() {
        // the largest ratio of the four hand states of each cell
        let best = |cell| {
            let ratios = (0..world.layers()).filter_map(|layer| {
                let s = world.state_of_cell(cell)?.index() + layer;
                exhaustive.ratio(StateId::new(s))
            });
            Some(ratios.fold(0.0f64, f64::max))
        };
        let values = world.layout().floor_map(floor, best);
        let mut marks: Vec<((usize, usize), &str)> = Vec::new();
        for s in exhaustive.subgoals.iter() {
            if let Some(c) = world.cell_of(s)
                && usize::from(c.floor) == floor
            {
                marks.push(((usize::from(c.row), usize::from(c.col)), "*"));
            }
        }
        plot::save(
            ctx.dir(),
            &format!("three_rooms_floor{floor}"),
            &Heatmap {
                title: &format!("Floor {floor}: largest ratio of a cell's four hand states, * = subgoal"),
                values: &values,
                marks: &marks,
                range: Some((0.0, exhaustive.ranked().first().map_or(1.0, |r| r.1))),
                cell: 40,
            },
        )?;
    }

    let metrics = Metrics {
        subgoals_exhaustive: labels(&world, &exhaustive),
        subgoals_mc: labels(&world, &mc),
        samples_to_all_subgoals_median: median,
        time_exhaustive_s: time_exhaustive,
        time_mc_s: time_mc,
        mc_speedup: time_exhaustive / time_mc,
        rho,
        n_states: world.n_states(),
        useful_subgoals: useful.len(),
        samples_to_all_subgoals: needed.clone(),
        samples_to_all_subgoals_quartiles: quartiles,
        samples_to_every_exhaustive_subgoal: needed_every.clone(),
        samples_to_every_exhaustive_subgoal_median: median_every,
        time_mc_samples: time_n,
        bound_samples_epsilon_1: bound_1,
        bound_samples_epsilon_10: bound_10,
        policy_value_start: learned.value_start,
        optimal_value_start: learned.optimal_value_start,
        optimal_action_fraction: learned.optimal_action_fraction,
        exhaustive_terms: exhaustive.steps,
    };
    ctx.write_json("metrics.json", &metrics)?;

    // the report
    let mut r = String::new();
    writeln!(
        r,
        "# three-rooms: subgoals of the stairway pick-and-drop world (subgoal paper, §VI)\n"
    )?;
    writeln!(
        r,
        "Command: `cargo xtask experiment three-rooms --seed {}`. Domain `fixtures/domains/three_rooms.ron` (three \
         10 × 10 floors, two stairways of three steps; {} states: 4 hand states per place plus `Delivered`; 10 actions; \
         moves succeed with 0.5 and slip sideways with 0.25 each; −1 per action, +100 for delivering). First task: \
         start (0, 9, 0), object (1, 1, 1), drop cell (2, 1, 1).\n",
        ctx.seed,
        world.n_states()
    )?;
    writeln!(
        r,
        "Policy: greedy policy of Q-learning (γ {}, α {}, ε {}, {} episodes of at most {} steps from uniformly drawn \
         start states; seed {}, stream 0; {} steps). V^π(start) = {}, V*(start) = {}; the greedy action is optimal \
         (within 0.01) in {:.1} % of the states.\n",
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
    writeln!(r, "| quantity | paper (OCR) | measured |")?;
    writeln!(r, "|---|---|---|")?;
    let show = |x: Option<f64>| x.map_or(format!("more than {MAX_SAMPLES}"), num);
    writeln!(
        r,
        "| samples to find all useful subgoals (median of {SEEDS} seeds) | ≈ 127 | {} (quartiles {} – {}) |",
        show(median),
        show(quartiles[0]),
        show(quartiles[1])
    )?;
    writeln!(
        r,
        "| samples to find every exhaustive subgoal, however close to ρ (median) | — | {} |",
        show(median_every)
    )?;
    writeln!(
        r,
        "| Monte Carlo speed-up over the exhaustive method | ≈ 5× | {:.1}× ({} paths: {} s vs {} s) |",
        time_exhaustive / time_mc,
        time_n,
        num(time_mc),
        num(time_exhaustive)
    )?;
    writeln!(
        r,
        "| subgoals found | doorways, stairway entry points, and others | {} exhaustive, {} by Monte Carlo ({} paths) |",
        exhaustive.subgoals.len(),
        mc.subgoals.len(),
        MC_SAMPLES
    )?;
    writeln!(
        r,
        "| threshold ρ | (lost) | {} (mean + {SPREAD} std of {} ratios) |",
        num(rho),
        exhaustive.ratios.iter().flatten().count()
    )?;
    writeln!(
        r,
        "\nThe useful subgoals are the exhaustive subgoals whose ratio clears ρ by {}% ({} of the {}): closer to the threshold a subgoal is decided by chance at any finite sample size, which is the \
         margin of theorem 1, and the paper speaks of \"almost all of the subgoals\". A seed has found them at the \
         first N of the grid ({}) where each is a Monte Carlo subgoal at the same ρ. Per seed (streams 100–{}): \
         {}; for every exhaustive subgoal: {} (— : not within {MAX_SAMPLES} paths).\n",
        100.0 * MARGIN,
        useful.len(),
        every.len(),
        config.samples_grid,
        100 + SEEDS - 1,
        list(&needed),
        list(&needed_every)
    )?;
    writeln!(
        r,
        "Equation 7 asks, for every count within ε of the exhaustive one with probability 0.95 (m = {} start \
         states, b = ⌈H/2⌉ = {} arrivals per path at most, k = {} states), N ≥ {bound_1} for ε = 1 and \
         N ≥ {bound_10} for ε = 10; even with b = 1 (no path ever revisiting a state) it would ask {} and {}. The \
         bound is distribution-free and orders of magnitude above what the subgoals need.\n",
        bound.n_starts,
        bound.max_visits,
        bound.states,
        CountBound {
            max_visits: 1.0,
            ..bound
        }
        .samples(1.0, 0.05)?,
        CountBound {
            max_visits: 1.0,
            ..bound
        }
        .samples(10.0, 0.05)?
    )?;
    writeln!(r, "## Subgoals\n")?;
    for (title, found) in [("Exhaustive", &exhaustive), ("Monte Carlo", &mc)] {
        writeln!(r, "{title} ({} states):\n", found.subgoals.len())?;
        writeln!(r, "| state | place | hand | what it is | ratio | C |")?;
        writeln!(r, "|---|---|---|---|---|---|")?;
        let mut rows: Vec<(StateId, f64)> = found
            .subgoals
            .iter()
            .map(|s| (s, found.ratio(s).unwrap_or(0.0)))
            .collect();
        rows.sort_by(|a, b| b.1.total_cmp(&a.1));
        for (s, x) in rows {
            let l = label(&world, s, x);
            let hand = match (l.arm, l.holding) {
                (Some(a), Some(h)) => format!("{a}, {}", if h { "holding" } else { "empty" }),
                _ => String::new(),
            };
            writeln!(
                r,
                "| {} | {} | {hand} | {} | {} | {} |",
                s,
                l.place,
                l.kind,
                num(x),
                num(found.counts[s.index()])
            )?;
        }
        writeln!(r)?;
    }
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for l in labels(&world, &exhaustive) {
        *kinds.entry(l.kind).or_default() += 1;
    }
    writeln!(r, "Exhaustive subgoals by kind: {kinds:?}.\n")?;
    let on_stairs = (0..world.n_states())
        .map(StateId::new)
        .filter(|&s| {
            matches!(
                world.state(s),
                Some(GridState::At {
                    place: Place::Stair { .. },
                    ..
                })
            )
        })
        .filter_map(|s| exhaustive.ratio(s))
        .fold(0.0f64, f64::max);
    writeln!(r, "Largest ratio on a stairway step: {}.\n", num(on_stairs))?;
    writeln!(
        r,
        "Each landmark of the layout, with the largest exhaustive ratio of any state (any hand) on it or next to \
         it:\n"
    )?;
    writeln!(
        r,
        "| landmark | cell | best state near it | its ratio | rank | subgoal |"
    )?;
    writeln!(r, "|---|---|---|---|---|---|")?;
    let ranked = exhaustive.ranked();
    for &(cell, mark) in world.layout().landmarks() {
        let near = |s: StateId| {
            world
                .cell_of(s)
                .is_some_and(|c| c.floor == cell.floor && c.row.abs_diff(cell.row) + c.col.abs_diff(cell.col) <= 1)
        };
        if let Some((rank, (s, x))) = ranked.iter().enumerate().find(|(_, (s, _))| near(*s)) {
            let l = label(&world, *s, *x);
            writeln!(
                r,
                "| {mark:?} | floor {} row {} col {} | {} ({}{}) | {} | {} | {} |",
                cell.floor,
                cell.row,
                cell.col,
                l.place,
                l.arm.unwrap_or(""),
                if l.holding == Some(true) { ", holding" } else { "" },
                num(*x),
                rank + 1,
                if exhaustive.subgoals.contains(*s) { "yes" } else { "no" }
            )?;
        }
    }
    writeln!(r)?;
    writeln!(
        r,
        "## Wall time (figure 4(a); medians of {TIMING_REPEATS} runs, this machine, this run)\n"
    )?;
    writeln!(r, "| method | paths | seconds |")?;
    writeln!(r, "|---|---|---|")?;
    writeln!(r, "| exhaustive | — | {} |", num(time_exhaustive))?;
    for (n, t) in &mc_times {
        writeln!(r, "| Monte Carlo | {n} | {} |", num(*t))?;
    }
    writeln!(
        r,
        "\nThe wall times (`time_exhaustive_s`, `time_mc_s`, `mc_speedup`) are the only keys of `metrics.json` that \
         change from run to run; every other key is byte-identical for the same seed and build.\n"
    )?;
    writeln!(r, "## Reading the differences\n")?;
    let approach = kinds.get("doorway approach").copied().unwrap_or(0);
    let doorway = kinds.get("doorway").copied().unwrap_or(0);
    writeln!(
        r,
        "The layout is ours (figure 3 is lost), so counts and ratios are on another scale than the paper's; the \
         comparison is in kind. {approach} exhaustive subgoals lie in front of a doorway and {doorway} on one. In this \
         slippery world paths that slip around the cell in front of a doorway come back to it, so it collects more \
         arrivals (C counts arrivals, eq. 5) than the doorway, and the count's jump — the subgoal — lands on the \
         approach. Subgoals at the task's own steps (the object cell with the arm open, the drop cell with the object \
         held) appear because every path of the first task passes them. Both methods are cheap on {} states: the \
         exhaustive method is a sparse product ({} terms); Monte Carlo pays per path, so its advantage depends on \
         how many paths it needs (the table above) and grows with the state space (docs/performance.md: 10³–10⁵ \
         states).\n",
        world.n_states(),
        exhaustive.steps
    )?;
    writeln!(
        r,
        "Figures: `three_rooms_samples.svg/png` (figure 4(b)), `three_rooms_time.svg/png` (figure 4(a)), \
         `three_rooms_floor{{0,1,2}}.svg/png` (ratios per floor, * subgoals)."
    )?;
    ctx.write_text("report.md", &r)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_that_never_find_all_count_as_more_than_any() {
        assert_eq!(quantile_of(&[Some(10), Some(30), None], 0.5), Some(30.0));
        assert_eq!(quantile_of(&[Some(10), None, None], 0.5), None);
        assert_eq!(list(&[Some(3), None]), "3, —");
        let grid = samples_grid();
        assert!(grid.windows(2).all(|w| w[0] < w[1]));
        assert_eq!((grid[0], *grid.last().unwrap()), (1, MAX_SAMPLES));
    }
}
