//! `cargo xtask experiment planner`: H1, the macro planner, learned from the H1 sequences
//! of the synthetic recordings and scored by leave-one-out (thesis §5.1).

use super::Context;
use crate::demos::{H1_TASKS, PER_TASK, TASK1_RECORDINGS, extracted, plan};
use anyhow::{Context as _, Result};
use hirl_planner::{H1Features, H1Model, LeaveOneOut, Outcome, Planner, PlannerParams, leave_one_out};
use hirl_scene::{H1State, Scene, Task};
use serde_json::json;
use std::fmt::Write as _;
use std::time::Instant;

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let started = Instant::now();
    let scene = Scene::lab();
    let params = PlannerParams::default();
    ctx.write_json(
        "config.json",
        &json!({
            "seed": ctx.seed,
            "dataset": format!("cargo xtask demos --seed {} (task 1: {TASK1_RECORDINGS} recordings; tasks 2-5: {PER_TASK} each)", ctx.seed),
            "tasks": H1_TASKS.map(|t| t.number()),
            "learn": {
                "horizon": params.horizon,
                "max_iterations": params.max_iterations,
                "gradient_tolerance": params.gradient_tolerance,
                "ll_tolerance": params.ll_tolerance,
                "l2": params.l2,
                "optimizer": "L-BFGS from all weights 0",
                "features": "a step cost and one indicator per non-goal H1 state (H1Features::StepAndStates)",
            },
        }),
    )?;
    let planned: Vec<_> = plan(&scene, ctx.seed, TASK1_RECORDINGS, PER_TASK)?
        .into_iter()
        .filter(|p| H1_TASKS.contains(&p.task))
        .collect();
    // every recording made, written as the dataset would be, read back and extracted
    let sequences: Vec<(Task, String, Vec<H1State>)> = extracted(&scene, &planned)?
        .into_iter()
        .map(|(p, seq)| (p.task, p.file, seq.h1.iter().map(|s| s.value).collect()))
        .collect();

    let variants: [(&str, H1Features, f64); 5] = [
        (
            "step cost and state rewards, prior 0.1 (reported)",
            H1Features::StepAndStates,
            params.l2,
        ),
        ("state rewards only, maximum likelihood", H1Features::States, 0.0),
        ("state rewards only, prior 0.1", H1Features::States, 0.1),
        (
            "step cost and state rewards, prior 0.01",
            H1Features::StepAndStates,
            0.01,
        ),
        ("step cost and state rewards, prior 1", H1Features::StepAndStates, 1.0),
    ];
    let mut report = String::new();
    writeln!(
        report,
        "# Experiment `planner`: H1, the macro planner (thesis §4.3.2, §5.1)\n"
    )?;
    writeln!(
        report,
        "Seed {}. Recordings of `cargo xtask demos --seed {}`, read back and extracted.\n",
        ctx.seed, ctx.seed
    )?;
    let mut per_variant = Vec::new();
    for (name, kind, l2) in variants {
        let params = PlannerParams { l2, ..params.clone() };
        writeln!(report, "## {name}\n")?;
        writeln!(
            report,
            "| task | recordings | macro actions | LOO decisions as demonstrated | uniform choice | sequences reproduced | held-out starts brought to the goal | NLL / decision (uniform) | states reaching the goal, all data | thesis |"
        )?;
        writeln!(report, "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")?;
        let mut per_task = Vec::new();
        for task in H1_TASKS {
            let model = H1Model::with_features(&task.goal().h1_states(), kind)?;
            let demos: Vec<(String, Vec<H1State>)> = sequences
                .iter()
                .filter(|(t, _, _)| *t == task)
                .map(|(_, f, s)| (f.clone(), s.clone()))
                .collect();
            let states: Vec<Vec<H1State>> = demos.iter().map(|(_, s)| s.clone()).collect();
            let loo: LeaveOneOut = leave_one_out(&model, &states, &params).with_context(|| format!("task {task}"))?;
            let all = Planner::learn(&model, &states, &params)?;
            let (reaching, cycling) = all.reachability();
            let decisions: usize = loo.folds.iter().map(|f| f.decisions).sum();
            writeln!(
                report,
                "| {} {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} ({:.3}) | {} / {} | {} |",
                task.number(),
                task.description(),
                demos.len(),
                decisions,
                loo.decision_agreement,
                loo.uniform_agreement,
                loo.reproduced,
                loo.reaches_goal,
                loo.nll_per_decision,
                loo.uniform_nll_per_decision,
                reaching.len(),
                reaching.len() + cycling.len(),
                if task == Task::TableForOne {
                    "83% success (measure not defined)"
                } else {
                    "—"
                },
            )?;
            per_task.push(json!({
                "task": task.number(),
                "recordings": demos.iter().map(|(f, _)| f).collect::<Vec<_>>(),
                "goal": model.goal(),
                "decisions": decisions,
                "loo": loo,
                "all_data": {
                    "iterations": all.iterations,
                    "converged": all.converged,
                    "log_likelihood_per_decision": all.log_likelihood_per_decision,
                    "states_reaching_goal": reaching.len(),
                    "states_cycling": cycling,
                    "runs_from_demonstrated_starts": states.iter().map(|d| {
                        let r = all.run(d[0]);
                        json!({"start": d[0], "states": r.states, "reached": r.outcome == Outcome::Reached})
                    }).collect::<Vec<_>>(),
                },
            }));
        }
        writeln!(report)?;
        per_variant.push(json!({"variant": name, "features": kind, "l2": l2, "per_task": per_task}));
    }
    let per_task = &per_variant[0]["per_task"];
    let t1 = &per_task[0]["loo"];
    ctx.write_json(
        "metrics.json",
        &json!({
            "task1_decision_agreement": t1["decision_agreement"],
            "task1_reproduced": t1["reproduced"],
            "task1_reaches_goal": t1["reaches_goal"],
            "task1_states_reaching_goal": per_task[0]["all_data"]["states_reaching_goal"],
            "per_task": per_task,
            "variants": per_variant,
        }),
    )?;
    writeln!(
        report,
        "\nLOO: for each recording, the planner is learned on the other recordings of its task and run from the held-out start; \
         'decisions as demonstrated' pools the held-out macro actions the planner takes in the same state; 'uniform choice' is the \
         expected agreement of a uniform choice among the available macro actions. Wall time {:.1} s.",
        started.elapsed().as_secs_f64()
    )?;
    ctx.write_text("report.md", &report)?;
    print!("{report}");
    Ok(())
}
