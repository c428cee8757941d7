//! `cargo xtask experiment branches`: H2, the six option branches, scored by leave-one-out
//! per branch and feature set (thesis §4.3.3, §4.3.5, §5.1, figure 5.1).
//!
//! Makes the recordings of `cargo xtask demos` (same seed: 21 of task 1, 5 of each other
//! task) in process, reads each back and extracts its branch segments. The path lengths
//! between the way points come from H3 as the full system computes them: the cost map
//! learned on the walking paths of the 21 task-1 recordings, exactly as the full-data model
//! of `cargo xtask experiment nav`, then Dijkstra between the way points
//! (`NavModel::way_point_matrix`). Every branch H21–H26 is then cross-validated in the
//! lab's scene-aware models (`BranchModel::for_scene`: no plate on the small shelf) with
//! each feature set: no features, Euclidean distances, path lengths.

use super::Context;
use crate::demos::{PER_TASK, TASK1_RECORDINGS, extracted, plan};
use crate::plot::{self, FONT_FAMILY, Figure, err};
use anyhow::{Context as _, Result, ensure};
use hirl_branches::{BranchModel, BranchReport, FeatureSet, LearnParams, PathOptions, ZoneDistances};
use hirl_hierarchy::learn_nav;
use hirl_nav::{Terrain, WayPointMatrix};
use hirl_scene::{BranchSegment, MacroAction, Scene, Sequences, Task, Zone};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::time::Instant;

/// The feature sets, in the order of figure 5.1's bars.
const SET_NAMES: [&str; 3] = ["none", "euclidean", "path_length"];
/// Their labels.
const SET_LABELS: [&str; 3] = ["no features", "Euclidean distance", "path length"];
/// The thesis's colours: blue, red, orange.
const SET_COLOURS: [RGBColor; 3] = [RGBColor(68, 114, 196), RGBColor(220, 60, 50), RGBColor(245, 160, 30)];

/// Figure 5.1: per branch (and their mean), one bar per feature set.
struct Bars {
    title: String,
    y_label: String,
    groups: Vec<String>,
    /// `values[group][set]`.
    values: Vec<[f64; 3]>,
}

impl Figure for Bars {
    fn size(&self) -> (u32, u32) {
        (900, 480)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        let n = self.groups.len();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT_FAMILY, 17))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..1.1)
            .map_err(err)?;
        let groups = &self.groups;
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < groups.len() {
                groups[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&label)
            .y_labels(12)
            .y_desc(self.y_label.as_str())
            .label_style((FONT_FAMILY, 13))
            .draw()
            .map_err(err)?;
        let width = 0.26;
        for (k, (name, colour)) in SET_LABELS.iter().zip(SET_COLOURS).enumerate() {
            let offset = (k as f64 - 1.0) * width;
            chart
                .draw_series(self.values.iter().enumerate().map(|(g, v)| {
                    let x = g as f64 + offset;
                    Rectangle::new([(x - width / 2.0, 0.0), (x + width / 2.0, v[k])], colour.filled())
                }))
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT_FAMILY, 13))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// One recording made, read back and extracted.
struct Made {
    file: String,
    task: Task,
    sequences: Sequences,
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let started = Instant::now();
    let scene = Scene::lab();
    let terrain = Terrain::new(&scene);
    let uniform = terrain.uniform_cost_map()?;
    let nav_params = hirl_nav::LearnParams::default();
    let params = LearnParams::default();
    let options = PathOptions::default();
    ctx.write_json(
        "config.json",
        &json!({
            "seed": ctx.seed,
            "dataset": format!("cargo xtask demos --seed {} (task 1: {TASK1_RECORDINGS} recordings; tasks 2-16: {PER_TASK} each)", ctx.seed),
            "scene": "fixtures/scenes/lab.ron (Scene::lab), branch models BranchModel::for_scene",
            "paths": {
                "bridge_gaps": options.bridge_gaps,
                "skip_away_transits": options.skip_away_transits,
            },
            "learn": {
                "horizon": params.horizon,
                "max_iterations": params.max_iterations,
                "gradient_tolerance": params.gradient_tolerance,
                "max_run_steps": params.max_run_steps,
                "optimizer": "MaxEnt IRL (maximum causal entropy), L-BFGS from all weights 0",
            },
            "feature_sets": SET_NAMES,
            "way_point_lengths": {
                "source": "hirl-nav cost map learned on the walking paths of the task-1 recordings (as the full-data model of `experiment nav`), Dijkstra between way points",
                "nav_learn": {
                    "feature_set": "Scene",
                    "horizon": nav_params.horizon,
                    "initial_weight": nav_params.initial_weight,
                    "initial_step": nav_params.initial_step,
                    "max_iterations": nav_params.max_iterations,
                    "gradient_tolerance": nav_params.gradient_tolerance,
                    "ll_tolerance": nav_params.ll_tolerance,
                },
            },
        }),
    )?;

    // the dataset, in the order of `cargo xtask demos`
    let planned = plan(&scene, ctx.seed, TASK1_RECORDINGS, PER_TASK)?;
    let made: Vec<Made> = extracted(&scene, &planned)?
        .into_iter()
        .map(|(p, seq)| Made {
            file: p.file,
            task: p.task,
            sequences: seq,
        })
        .collect();
    let segments: Vec<BranchSegment> = made.iter().flat_map(|m| m.sequences.segments.iter().cloned()).collect();
    let task1: Vec<Sequences> = made
        .iter()
        .filter(|m| m.task == Task::TableForOne)
        .map(|m| m.sequences.clone())
        .collect();
    ensure!(task1.len() == TASK1_RECORDINGS, "{} task-1 recordings", task1.len());
    let mut walks = 0;
    for s in &task1 {
        walks += hirl_nav::paths::walking_paths(&terrain, &uniform, s)?.len();
    }
    eprintln!(
        "{} recordings, {} branch segments; learning H3 on {} walks of the task-1 recordings ...",
        made.len(),
        segments.len(),
        walks
    );

    // H3: the cost map of all task-1 recordings, as `experiment nav` learns it
    let t_nav = Instant::now();
    let nav = learn_nav(&scene, Scene::lab_ron(), &task1, &nav_params)?;
    let learned_nav = nav.training();
    let matrix = nav.way_point_matrix()?;
    let uniform_matrix = WayPointMatrix::new(&scene, &uniform)?;
    let nav_s = t_nav.elapsed().as_secs_f64();

    let euclidean = ZoneDistances::euclidean(&scene)?;
    let sets = [
        FeatureSet::Indicators,
        FeatureSet::Euclidean(euclidean.clone()),
        FeatureSet::path_length(&matrix.length_m)?,
    ];
    let FeatureSet::PathLength(lengths) = &sets[2] else {
        unreachable!("the third set is the path lengths")
    };

    // H2: leave-one-out per branch and feature set, in the lab's models
    let t_loo = Instant::now();
    let mut jobs = Vec::new();
    let mut per_branch_segments = Vec::new();
    for branch in MacroAction::ALL {
        let model = BranchModel::for_scene(branch, &scene)?;
        let paths = model
            .paths(&segments, options)
            .with_context(|| format!("segments of {}", branch.branch_name()))?;
        per_branch_segments.push(json!({
            "branch": branch.branch_name(),
            "segments": paths.len(),
            "released_on": Zone::ALL.map(|z| json!({
                "zone": z.name(),
                "segments": paths.iter().filter(|p| p.states().last().is_some_and(|s| s.zone() == z)).count(),
            })),
            "start_shared_with_a_different_path": paths
                .iter()
                .filter(|p| paths.iter().any(|q| q.start() == p.start() && q != *p))
                .count(),
        }));
        for set in &sets {
            jobs.push((model.clone(), set, paths.clone()));
        }
    }
    eprintln!("leave-one-out of {} branch × feature-set pairs ...", jobs.len());
    let reports: Vec<BranchReport> = jobs
        .par_iter()
        .map(|(model, set, paths)| {
            model
                .leave_one_out(set, paths, &params)
                .with_context(|| format!("{} {}", model.branch().branch_name(), set.name()))
        })
        .collect::<Result<_>>()?;
    let loo_s = t_loo.elapsed().as_secs_f64();

    let of = |name: &str| -> Vec<&BranchReport> { reports.iter().filter(|r| r.feature_set == name).collect() };
    let mean =
        |rs: &[&BranchReport], f: fn(&BranchReport) -> f64| rs.iter().map(|r| f(r)).sum::<f64>() / rs.len() as f64;
    let means: Vec<serde_json::Value> = SET_NAMES
        .iter()
        .map(|&name| {
            let rs = of(name);
            json!({
                "feature_set": name,
                "branches": rs.len(),
                "reproduced": mean(&rs, |r| r.reproduced),
                "decision_accuracy": mean(&rs, |r| r.decision_accuracy),
                "finished_of_can_finish": mean(&rs, |r| r.coverage.finished as f64 / r.coverage.can_finish.max(1) as f64),
            })
        })
        .collect();
    let per_branch: Vec<serde_json::Value> = reports
        .iter()
        .map(|r| {
            json!({
                "branch": r.branch_name,
                "macro_action": r.branch.thesis_name(),
                "feature_set": r.feature_set,
                "segments": r.segments,
                "reproduced": r.reproduced,
                "decision_accuracy": r.decision_accuracy,
                "coverage": r.coverage,
                "folds_converged": r.folds.iter().filter(|f| f.converged).count(),
                "folds": r.folds,
            })
        })
        .collect();
    ctx.write_json(
        "metrics.json",
        &json!({
            "recordings": made.len(),
            "segments": segments.len(),
            "segments_of_no_branch": segments.iter().filter(|s| s.macro_action.is_none()).count(),
            "segments_per_branch": per_branch_segments,
            "mean_over_branches": means,
            "per_branch": per_branch,
            "way_point_length_m": matrix.length_m,
            "way_point_length_uniform_m": uniform_matrix.length_m,
            "path_length_distances_m": lengths.metres(),
            "euclidean_distances_m": euclidean.metres(),
            "nav": {
                "walks": walks,
                "conditioned_paths": learned_nav.paths,
                "iterations": learned_nav.iterations,
                "converged": learned_nav.converged,
                "train_nll_per_step": -learned_nav.log_likelihood_per_step,
            },
            "recordings_list": made.iter().map(|m| json!({"file": m.file, "task": m.task.number(), "segments": m.sequences.segments.len()})).collect::<Vec<_>>(),
        }),
    )?;

    // figure 5.1
    let mut groups: Vec<String> = MacroAction::ALL.iter().map(|b| b.branch_name().to_owned()).collect();
    groups.push("mean".to_owned());
    let value = |b: MacroAction, k: usize| {
        reports
            .iter()
            .find(|r| r.branch == b && r.feature_set == SET_NAMES[k])
            .map_or(0.0, |r| r.reproduced)
    };
    let mut values: Vec<[f64; 3]> = MacroAction::ALL
        .iter()
        .map(|&b| [value(b, 0), value(b, 1), value(b, 2)])
        .collect();
    values.push([0, 1, 2].map(|k| mean(&of(SET_NAMES[k]), |r| r.reproduced)));
    plot::save(
        ctx.dir(),
        "branches_loo",
        &Bars {
            title: format!(
                "H2 leave-one-out, held-out segments reproduced (seed {}; thesis figure 5.1)",
                ctx.seed
            ),
            y_label: "fraction of held-out segments reproduced".to_owned(),
            groups,
            values,
        },
    )?;

    // report
    let mut report = String::new();
    writeln!(
        report,
        "# Experiment `branches`: H2, the six option branches (thesis §4.3.3, §4.3.5, §5.1)\n"
    )?;
    writeln!(
        report,
        "`cargo xtask experiment branches --seed {seed}`: the {n} recordings of `cargo xtask demos --seed {seed}` \
         ({TASK1_RECORDINGS} of task 1, {PER_TASK} of each other task), read back, {segs} branch segments \
         ({none} of no branch). Scene-aware branch models of the lab (no plate on the small shelf). \
         Path lengths from the H3 cost map learned on the {w} walks of the task-1 recordings ({it} updates, \
         converged: {conv}). Wall time {nav_s:.0} s for H3, {loo_s:.0} s for the leave-one-out, {total:.0} s in all \
         (not in metrics.json).\n",
        seed = ctx.seed,
        n = made.len(),
        segs = segments.len(),
        none = segments.iter().filter(|s| s.macro_action.is_none()).count(),
        w = walks,
        it = learned_nav.iterations,
        conv = learned_nav.converged,
        total = started.elapsed().as_secs_f64(),
    )?;
    writeln!(
        report,
        "Per fold the reward is learned on the other segments of the branch and the policy run from the held-out \
         segment's first state: *reproduced* when the run is exactly the segment; *decisions* is the fraction of \
         held-out (state, action) pairs where the policy takes the demonstrated action; *finish / can finish* \
         counts, under the policy learned on all segments, the states (of those the scene can hold) from which it \
         reaches a release, beside those from which some action sequence does.\n"
    )?;
    writeln!(
        report,
        "| branch | segments | reproduced: none | Euclidean | path length | decisions: none | Euclidean | path length | finish / can finish: none | Euclidean | path length |"
    )?;
    writeln!(report, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (branch, seg) in MacroAction::ALL.iter().zip(&per_branch_segments) {
        let n = &seg["segments"];
        let rs: Vec<&BranchReport> = SET_NAMES
            .iter()
            .filter_map(|&name| reports.iter().find(|r| r.branch == *branch && r.feature_set == name))
            .collect();
        write!(report, "| {} | {n} |", branch.branch_name())?;
        for r in &rs {
            write!(report, " {:.3} |", r.reproduced)?;
        }
        for r in &rs {
            write!(report, " {:.3} |", r.decision_accuracy)?;
        }
        for r in &rs {
            write!(report, " {} / {} |", r.coverage.finished, r.coverage.can_finish)?;
        }
        writeln!(report)?;
    }
    write!(report, "| mean over branches | |")?;
    for f in [
        (|r: &BranchReport| r.reproduced) as fn(&BranchReport) -> f64,
        |r: &BranchReport| r.decision_accuracy,
    ] {
        for name in SET_NAMES {
            write!(report, " {:.3} |", mean(&of(name), f))?;
        }
    }
    writeln!(report, " | | |\n")?;
    writeln!(
        report,
        "What the demonstrator did, per branch: where the segments release, and how many start in a state \
         that another segment of the branch also starts from and leaves by a different path (no deterministic \
         policy reproduces both).\n\n| branch | segments | released at table / big_shelf / small_shelf | start shared with a different path |\n|---|---|---|---|"
    )?;
    for (branch, seg) in MacroAction::ALL.iter().zip(&per_branch_segments) {
        let on = |i: usize| &seg["released_on"][i]["segments"];
        writeln!(
            report,
            "| {} | {} | {} / {} / {} | {} |",
            branch.branch_name(),
            seg["segments"],
            on(0),
            on(1),
            on(2),
            seg["start_shared_with_a_different_path"]
        )?;
    }
    writeln!(report)?;
    let m = |name: &str| mean(&of(name), |r| r.reproduced);
    let (none, euc, pl) = (m("none"), m("euclidean"), m("path_length"));
    let md = |name: &str| mean(&of(name), |r| r.decision_accuracy);
    writeln!(report, "## Beside the thesis\n")?;
    writeln!(
        report,
        "| measure | thesis | measured (reproduced) | measured (decisions) |"
    )?;
    writeln!(report, "|---|---|---|---|")?;
    writeln!(
        report,
        "| middle levels, success on average | 84% (features and measure not stated) | none {:.1}%, Euclidean {:.1}%, path length {:.1}% | none {:.1}%, Euclidean {:.1}%, path length {:.1}% |",
        100.0 * none,
        100.0 * euc,
        100.0 * pl,
        100.0 * md("none"),
        100.0 * md("euclidean"),
        100.0 * md("path_length")
    )?;
    let holds = |a: f64, b: f64, strict: bool| if strict { a > b } else { a >= b };
    writeln!(
        report,
        "| figure 5.1 ordering, path length ≥ Euclidean > none | holds | path length ≥ Euclidean: {}; Euclidean > none: {} | path length ≥ Euclidean: {}; Euclidean > none: {} |",
        holds(pl, euc, false),
        holds(euc, none, true),
        holds(md("path_length"), md("euclidean"), false),
        holds(md("euclidean"), md("none"), true)
    )?;
    let per_branch_order =
        |k: &str| {
            MacroAction::ALL
            .iter()
            .filter(|&&b| {
                let g = |name: &str| {
                    reports
                        .iter()
                        .find(|r| r.branch == b && r.feature_set == name)
                        .map(|r| if k == "reproduced" { r.reproduced } else { r.decision_accuracy })
                };
                matches!((g("none"), g("euclidean"), g("path_length")), (Some(n), Some(e), Some(p)) if p >= e && e > n)
            })
            .count()
        };
    writeln!(
        report,
        "| branches where path length ≥ Euclidean > none | \"in most cases\" | {} of 6 | {} of 6 |\n",
        per_branch_order("reproduced"),
        per_branch_order("decisions")
    )?;
    writeln!(
        report,
        "## Way-point path lengths (m), learned cost map (uniform cost in brackets)\n\n| from \\ to | table | big_shelf | small_shelf | away |\n|---|---|---|---|---|"
    )?;
    for (i, z) in Zone::ALL.iter().enumerate() {
        write!(report, "| {} |", z.name())?;
        for j in 0..Zone::ALL.len() {
            write!(
                report,
                " {:.3} ({:.3}) |",
                matrix.length_m[i][j], uniform_matrix.length_m[i][j]
            )?;
        }
        writeln!(report)?;
    }
    writeln!(
        report,
        "\nEuclidean distances (m) from each zone's way point to the centres of table, big shelf, small shelf:"
    )?;
    for z in Zone::ALL {
        let row = euclidean.metres()[z.index()];
        writeln!(report, "- {}: {:.3}, {:.3}, {:.3}", z.name(), row[0], row[1], row[2])?;
    }
    writeln!(
        report,
        "\n## Figures\n\n- `branches_loo.svg` / `.png` — held-out segments reproduced per branch and feature set, and their mean (figure 5.1)"
    )?;
    ctx.write_text("report.md", &report)?;
    print!("{report}");
    Ok(())
}
