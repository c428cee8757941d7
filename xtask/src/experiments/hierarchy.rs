//! `cargo xtask experiment hierarchy`: the whole model — H1, the six H2 branches and H3 —
//! trained on the synthetic recordings, run from each recording's initial state and
//! compared with it (thesis §5.2), and its leave-one-out (§5.1).

use super::Context;
use super::nav::{MapFigure, range};
use crate::demos::{H1_TASKS, PER_TASK, TASK1_RECORDINGS, extracted, plan};
use crate::plot;
use anyhow::Result;
use hirl_hierarchy::{BranchFeatures, Episode, Hierarchy, HierarchyParams, TrainingSet, learn_nav, leave_one_out};
use hirl_nav::LearnParams;
use hirl_scene::{Cell, Point, Scene, Sequences, Task};
use plotters::prelude::RGBColor;
use serde_json::json;
use std::fmt::Write as _;
use std::time::Instant;

fn centres(cells: &[Cell], cell_m: f64) -> Vec<Point> {
    cells
        .iter()
        .map(|c| Point::new((f64::from(c.ix) + 0.5) * cell_m, (f64::from(c.iy) + 0.5) * cell_m))
        .collect()
}

/// The simulated sequence of world states of an episode with what each step did, as the
/// thesis's tables 5.1, 5.3 and 5.5 list them.
fn listing(e: &Episode) -> Vec<(String, String)> {
    let mut out = vec![(e.initial.to_string(), "initial state".to_owned())];
    for m in &e.macros {
        for st in &m.steps {
            let what = match (st.action, &st.object) {
                (hirl_scene::BranchAction::MoveTo(z), _) => format!("{}: move to {}", m.macro_action, z.name()),
                (a, Some(o)) => format!("{}: {a} {o}", m.macro_action),
                (a, None) => format!("{}: {a}", m.macro_action),
            };
            out.push((st.world.to_string(), what));
        }
    }
    out
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let started = Instant::now();
    let scene = Scene::lab();
    let params = HierarchyParams::default();
    let nav_params = LearnParams::default();
    ctx.write_json(
        "config.json",
        &json!({
            "seed": ctx.seed,
            "dataset": format!("cargo xtask demos --seed {} (task 1: {TASK1_RECORDINGS} recordings; the other 15 tasks: {PER_TASK} each)", ctx.seed),
            "h1": {"horizon": params.planner.horizon, "l2": params.planner.l2, "max_iterations": params.planner.max_iterations},
            "h2": {"features": params.features, "horizon": params.branches.horizon, "max_iterations": params.branches.max_iterations,
                   "skip_away_transits": params.paths.skip_away_transits, "bridge_gaps": params.paths.bridge_gaps,
                   "segments": "every recording of the dataset (H2 serves every task)"},
            "h3": {"recordings": "the task-1 recordings", "horizon": nav_params.horizon, "max_iterations": nav_params.max_iterations,
                   "initial_weight": nav_params.initial_weight},
            "max_macro_actions": params.max_macro_actions,
        }),
    )?;
    let planned = plan(&scene, ctx.seed, TASK1_RECORDINGS, PER_TASK)?;
    let sequences: Vec<(Task, String, Sequences)> = extracted(&scene, &planned)?
        .into_iter()
        .map(|(p, seq)| (p.task, p.file, seq))
        .collect();
    let of_task = |t: Task| -> Vec<Sequences> {
        sequences
            .iter()
            .filter(|(task, _, _)| *task == t)
            .map(|(_, _, s)| s.clone())
            .collect()
    };
    let not_of_task = |t: Task| -> Vec<Sequences> {
        sequences
            .iter()
            .filter(|(task, _, _)| *task != t)
            .map(|(_, _, s)| s.clone())
            .collect()
    };
    let files1: Vec<String> = sequences
        .iter()
        .filter(|(t, _, _)| *t == Task::TableForOne)
        .map(|(_, f, _)| f.clone())
        .collect();
    let task1 = of_task(Task::TableForOne);
    let others1 = not_of_task(Task::TableForOne);

    eprintln!("H3 from the walks of {} task-1 recordings ...", task1.len());
    let t_nav = Instant::now();
    let nav = learn_nav(&scene, Scene::lab_ron(), &task1, &nav_params)?;
    let nav_s = t_nav.elapsed().as_secs_f64();

    // the model of all data, run from every task-1 recording's initial state (§5.2)
    let data = TrainingSet::from_recordings(&task1).with_segments_of(&others1);
    let model = Hierarchy::train(Task::TableForOne, &data, nav.clone(), &params)?;
    ctx.write_text("hierarchy.ron", &model.to_ron()?)?;
    let comparisons = task1.iter().map(|r| model.compare(r)).collect::<Result<Vec<_>, _>>()?;
    let n1 = comparisons.len() as f64;
    let all_reached = comparisons.iter().filter(|c| c.reached_goal).count();
    let all_same = comparisons.iter().filter(|c| c.same_macro_sequence).count();
    let all_sim = comparisons.iter().map(|c| c.macro_similarity).sum::<f64>() / n1;
    let walk_demo: f64 = comparisons.iter().map(|c| c.demonstrated_walk_m).sum();
    let walk_sim: f64 = comparisons.iter().map(|c| c.simulated_walk_m).sum();

    // leave-one-out of the whole model, per H2 feature set
    eprintln!("leave-one-out ...");
    let mut loo_rows = Vec::new();
    for features in [
        BranchFeatures::PathLength,
        BranchFeatures::Euclidean,
        BranchFeatures::None,
    ] {
        let p = HierarchyParams {
            features,
            ..params.clone()
        };
        let loo = leave_one_out(Task::TableForOne, &task1, &others1, &nav, &p)?;
        loo_rows.push((features, loo));
    }
    let mut other_tasks = Vec::new();
    for task in &H1_TASKS[1..] {
        let loo = leave_one_out(*task, &of_task(*task), &not_of_task(*task), &nav, &params)?;
        other_tasks.push((*task, loo));
    }

    // report
    let mut report = String::new();
    writeln!(report, "# Experiment `hierarchy`: the whole model (thesis §4.4, §5)\n")?;
    writeln!(
        report,
        "Seed {}; recordings of `cargo xtask demos --seed {}`, read back and extracted. H3 learned on the walks of the {} task-1 recordings in {nav_s:.1} s; H1 on the task's recordings; H2 (path-length features on H3's way-point lengths) on the branch segments of every recording of the dataset.\n",
        ctx.seed,
        ctx.seed,
        task1.len()
    )?;
    writeln!(
        report,
        "## Runs from the task-1 recordings' initial states, model of all data (§5.2)\n"
    )?;
    writeln!(report, "| measure | value | thesis |\n| --- | --- | --- |")?;
    writeln!(
        report,
        "| runs that set the table | {all_reached} / {} | all 21 examples planned |",
        comparisons.len()
    )?;
    writeln!(
        report,
        "| runs with the recording's macro sequence | {all_same} / {} | — (three examples shown, tables 5.1–5.6) |",
        comparisons.len()
    )?;
    writeln!(report, "| mean macro similarity (LCS / longer) | {all_sim:.3} | — |")?;
    writeln!(
        report,
        "| metres walked, runs / recordings | {walk_sim:.1} / {walk_demo:.1} = {:.3} | — |\n",
        walk_sim / walk_demo
    )?;
    writeln!(
        report,
        "| recording | demonstrated | simulated | same | end | walked, run / recording (m) |\n| --- | --- | --- | --- | --- | --- |"
    )?;
    for (f, c) in files1.iter().zip(&comparisons) {
        let names = |v: &[hirl_scene::MacroAction]| v.iter().map(|m| m.branch_name()).collect::<Vec<_>>().join(" ");
        writeln!(
            report,
            "| {f} | {} | {} | {} | {:?} | {:.2} / {:.2} |",
            names(&c.demonstrated),
            names(&c.simulated),
            if c.same_macro_sequence { "yes" } else { "no" },
            c.end,
            c.simulated_walk_m,
            c.demonstrated_walk_m
        )?;
    }
    writeln!(
        report,
        "\n## Leave-one-out of the whole model, task 1 (H1 and H2 retrained per fold, H3 fixed)\n"
    )?;
    writeln!(
        report,
        "| H2 features | runs that set the table | same macro sequence | mean macro similarity | metres walked, runs / recordings |\n| --- | --- | --- | --- | --- |"
    )?;
    for (features, loo) in &loo_rows {
        writeln!(
            report,
            "| {features:?} | {:.3} | {:.3} | {:.3} | {:.3} |",
            loo.reached_goal, loo.same_macro_sequence, loo.macro_similarity, loo.walk_ratio
        )?;
    }
    writeln!(
        report,
        "\n## Leave-one-out of the whole model, tasks 2–5 (5 recordings each; H2 also on every other recording)\n"
    )?;
    writeln!(
        report,
        "| task | runs that reach the goal | same macro sequence | mean macro similarity | metres walked, runs / recordings |\n| --- | --- | --- | --- | --- |"
    )?;
    for (task, loo) in &other_tasks {
        writeln!(
            report,
            "| {} {} | {:.3} | {:.3} | {:.3} | {:.3} |",
            task.number(),
            task.description(),
            loo.reached_goal,
            loo.same_macro_sequence,
            loo.macro_similarity,
            loo.walk_ratio
        )?;
    }
    // the thesis's three examples: the first three task-1 recordings start from its states
    writeln!(
        report,
        "\n## The thesis's three examples (initial states of tables 5.1, 5.3, 5.5)\n"
    )?;
    let mut examples = Vec::new();
    for (i, rec) in task1.iter().take(3).enumerate() {
        let episode = model.run(rec.initial)?;
        writeln!(
            report,
            "### Example {} (`{}`), initial state {}\n",
            i + 1,
            files1[i],
            rec.initial
        )?;
        writeln!(
            report,
            "| step | simulated state | what the model did |\n| --- | --- | --- |"
        )?;
        let list = listing(&episode);
        for (k, (state, what)) in list.iter().enumerate() {
            writeln!(report, "| {} | {state} | {what} |", k + 1)?;
        }
        writeln!(
            report,
            "\nRecorded world states (the person's zone changes included):\n"
        )?;
        let recorded: Vec<String> = rec.world_states.iter().map(|s| s.value.to_string()).collect();
        writeln!(report, "{}\n", recorded.join(" → "))?;
        examples.push(json!({"file": files1[i], "episode": episode, "recorded_world_states": recorded}));
        // figure: the run's walks over the learned reward map, the recording's walks beside
        let terrain = nav.terrain();
        let g = terrain.grid();
        let cell_m = g.cell_size();
        let reward: Vec<f64> = nav.cost_map().costs().iter().map(|c| -c).collect();
        let blocked = terrain.blocked();
        let mut paths = Vec::new();
        for w in &rec.paths {
            paths.push((centres(&w.cells, cell_m), RGBColor(255, 255, 255), 2));
        }
        for m in &episode.macros {
            for st in &m.steps {
                if let Some(w) = &st.walk {
                    paths.push((centres(&w.cells, cell_m), RGBColor(230, 60, 40), 2));
                }
            }
        }
        plot::save(
            ctx.dir(),
            &format!("hierarchy_example{}", i + 1),
            &MapFigure {
                title: format!(
                    "example {}: recorded walks (white), the model's planned walks (red)",
                    i + 1
                ),
                nx: g.nx(),
                ny: g.ny(),
                cell_m,
                values: &reward,
                blocked,
                paths,
                scale: 6,
                range: range(&reward, blocked),
            },
        )?;
    }
    writeln!(report, "Wall time {:.1} s.", started.elapsed().as_secs_f64())?;
    let loo_json: Vec<_> = loo_rows.iter().map(|(f, l)| json!({"features": f, "loo": l})).collect();
    ctx.write_json(
        "metrics.json",
        &json!({
            "task1_runs_reaching_goal": all_reached,
            "task1_runs_same_macro_sequence": all_same,
            "task1_macro_similarity": all_sim,
            "task1_walk_ratio": walk_sim / walk_demo,
            "task1_recordings": files1,
            "task1_comparisons": comparisons,
            "loo_task1": loo_json,
            "loo_other_tasks": other_tasks.iter().map(|(t, l)| json!({"task": t.number(), "loo": l})).collect::<Vec<_>>(),
            "way_point_length_m": model.way_points().length_m,
            "h3_weights": nav.names().iter().zip(nav.weights()).map(|(n, w)| json!({"feature": n, "weight": w})).collect::<Vec<_>>(),
            "examples": examples,
        }),
    )?;
    ctx.write_text("report.md", &report)?;
    print!("{report}");
    Ok(())
}
