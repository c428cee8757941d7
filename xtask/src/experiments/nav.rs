//! `cargo xtask experiment nav`: H3 navigation (thesis §4.2, §4.3.4, figures 4.3, 4.5, 5.2).
//!
//! Generates the 21 task-1 recordings of the synthetic dataset (`cargo xtask demos`, same
//! seed, in process), extracts their walking paths, and runs leave-one-out over the
//! recordings (`hirl_nav::leave_one_out`): weights of the 25 feature maps learned on 20
//! recordings, scored on the held-out one by the negative log-likelihood per step and the
//! modified Hausdorff distance between planned and demonstrated paths, beside the straight
//! line and the shortest path around the obstacles with uniform cost. Then learns on all 21
//! and draws the reward map (figure 4.5), the cost map with planned and demonstrated paths
//! (figure 5.2) and a planned path across the room (figure 4.3).

use super::Context;
use crate::demos::{TASK1_RECORDINGS as RECORDINGS, plan, record};
use crate::plot::{self, FONT_FAMILY, Figure, err};
use anyhow::{Context as _, Result};
use hirl_nav::paths::recording_paths;
use hirl_nav::{LearnParams, NavModel, NavPath, Terrain, WayPointMatrix, learn_paths, leave_one_out};
use hirl_scene::{Point, Scene, Task, Zone};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::json;
use std::time::Instant;

/// A heat map of one value per cell (obstacles dark) with polylines over it.
pub(super) struct MapFigure<'a> {
    pub(super) title: String,
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) cell_m: f64,
    pub(super) values: &'a [f64],
    pub(super) blocked: &'a [bool],
    pub(super) paths: Vec<(Vec<Point>, RGBColor, u32)>,
    pub(super) scale: u32,
    pub(super) range: (f64, f64),
}

impl Figure for MapFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (self.nx as u32 * self.scale + 110, self.ny as u32 * self.scale + 50)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        root.draw(&Text::new(self.title.clone(), (8, 8), (FONT_FAMILY, 14).into_font()))
            .map_err(err)?;
        let s = self.scale as i32;
        let (left, top) = (8, 34);
        let (lo, hi) = self.range;
        let color = |v: f64| ViridisRGB::get_color_normalized(v.clamp(lo, hi), lo, hi);
        for iy in 0..self.ny {
            let y = top + (self.ny - 1 - iy) as i32 * s;
            for ix in 0..self.nx {
                let i = iy * self.nx + ix;
                let c = if self.blocked[i] {
                    RGBColor(45, 45, 45)
                } else {
                    color(self.values[i])
                };
                root.draw(&Rectangle::new(
                    [(left + ix as i32 * s, y), (left + (ix as i32 + 1) * s, y + s)],
                    c.filled(),
                ))
                .map_err(err)?;
            }
        }
        let px = |p: &Point| {
            let x = left as f64 + p.x / self.cell_m * s as f64;
            let y = top as f64 + (self.ny as f64 - p.y / self.cell_m) * s as f64;
            (x.round() as i32, y.round() as i32)
        };
        for (line, colour, width) in &self.paths {
            root.draw(&PathElement::new(
                line.iter().map(px).collect::<Vec<_>>(),
                colour.stroke_width(*width),
            ))
            .map_err(err)?;
        }
        // colour bar
        let bx = left + self.nx as i32 * s + 16;
        let h = self.ny as i32 * s;
        for i in 0..100 {
            let v = hi - (hi - lo) * i as f64 / 99.0;
            root.draw(&Rectangle::new(
                [(bx, top + i * h / 100), (bx + 16, top + (i + 1) * h / 100)],
                color(v).filled(),
            ))
            .map_err(err)?;
        }
        for (label, at) in [(format!("{hi:.2}"), top), (format!("{lo:.2}"), top + h - 12)] {
            root.draw(&Text::new(label, (bx + 20, at), (FONT_FAMILY, 12).into_font()))
                .map_err(err)?;
        }
        Ok(())
    }
}

pub(super) fn range(values: &[f64], blocked: &[bool]) -> (f64, f64) {
    values
        .iter()
        .zip(blocked)
        .filter(|(_, b)| !**b)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (v, _)| {
            (a.min(*v), b.max(*v))
        })
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(230, 0, 230),
    RGBColor(255, 80, 80),
    RGBColor(255, 255, 255),
    RGBColor(80, 200, 255),
    RGBColor(255, 170, 0),
    RGBColor(120, 255, 120),
];

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let started = Instant::now();
    let scene = Scene::lab();
    let terrain = Terrain::new(&scene);
    let uniform = terrain.uniform_cost_map()?;
    let params = LearnParams::default();
    ctx.write_json(
        "config.json",
        &json!({
            "seed": ctx.seed,
            "recordings": RECORDINGS,
            "task": 1,
            "dataset": format!("cargo xtask demos --seed {} (the first {RECORDINGS} recordings, task 1)", ctx.seed),
            "learn": {
                "horizon": params.horizon,
                "initial_weight": params.initial_weight,
                "initial_step": params.initial_step,
                "max_iterations": params.max_iterations,
                "gradient_tolerance": params.gradient_tolerance,
                "ll_tolerance": params.ll_tolerance,
                "optimizer": "exponentiated gradient, Kitani's step rule",
            },
        }),
    )?;
    let planned: Vec<_> = plan(&scene, ctx.seed, RECORDINGS, 5)?
        .into_iter()
        .filter(|p| p.task == Task::TableForOne)
        .collect();
    let recordings: Vec<Vec<NavPath>> = planned
        .par_iter()
        .map(|p| -> Result<Vec<NavPath>> {
            let (_, _, csv, _) = record(&scene, p)?;
            recording_paths(&scene, &terrain, &uniform, csv.as_bytes()).with_context(|| p.file.clone())
        })
        .collect::<Result<_>>()?;
    let n_paths: usize = recordings.iter().map(Vec::len).sum();
    eprintln!("{RECORDINGS} recordings, {n_paths} walking paths; leave-one-out ...");
    let t_loo = Instant::now();
    let loo = leave_one_out(&scene, &terrain, &recordings, &params)?;
    let loo_s = t_loo.elapsed().as_secs_f64();

    // the model of all recordings
    let all: Vec<NavPath> = recordings.iter().flatten().cloned().collect();
    let cond = hirl_nav::learn::conditioned(&scene, &uniform, &all)?;
    let mdp = hirl_nav::NavMdp::new(&terrain, hirl_nav::FeatureSet::Scene)?;
    let learned = learn_paths(&mdp, &cond, &params)?;
    let model = NavModel::from_learned(Scene::lab_ron(), &learned, RECORDINGS, params.horizon)?;
    ctx.write_text("nav.ron", &model.to_ron()?)?;
    let matrix = model.way_point_matrix()?;
    let uniform_matrix = WayPointMatrix::new(&scene, &uniform)?;

    let metrics = json!({
        "nav_mhd_m": loo.nav_mhd_m,
        "nav_nll": loo.nav_nll,
        "baseline_straight_mhd_m": loo.baseline_straight_mhd_m,
        "baseline_uniform_mhd_m": loo.baseline_uniform_mhd_m,
        "baseline_uniform_nll": loo.baseline_uniform_nll,
        "recordings": RECORDINGS,
        "paths": n_paths,
        "folds": loo.folds.len(),
        "folds_converged": loo.folds.iter().filter(|f| f.converged).count(),
        "weights_all": learned.names.iter().zip(&learned.weights).map(|(n, w)| json!({"feature": n, "weight": w})).collect::<Vec<_>>(),
        "train_nll_all": -learned.log_likelihood_per_step,
        "way_point_length_m": matrix.length_m,
        "way_point_length_uniform_m": uniform_matrix.length_m,
        "per_fold": loo.folds.iter().map(|f| json!({
            "held_out": planned[f.held_out].file,
            "paths": f.paths, "steps": f.steps,
            "nav_nll": f.nav_nll, "uniform_nll": f.uniform_nll,
            "nav_mhd_m": f.nav_mhd_m, "straight_mhd_m": f.straight_mhd_m, "uniform_mhd_m": f.uniform_mhd_m,
            "iterations": f.iterations, "converged": f.converged,
        })).collect::<Vec<_>>(),
    });
    ctx.write_json("metrics.json", &metrics)?;

    // figures
    let g = terrain.grid();
    let (nx, ny, cell_m) = (g.nx(), g.ny(), g.cell_size());
    let cost = model.cost_map().costs().to_vec();
    let reward: Vec<f64> = cost.iter().map(|c| -c).collect();
    let blocked = terrain.blocked();
    plot::save(
        ctx.dir(),
        "reward_map",
        &MapFigure {
            title: "learned reward r = θᵀf per cell (thesis figure 4.5); obstacles dark".into(),
            nx,
            ny,
            cell_m,
            values: &reward,
            blocked,
            paths: vec![],
            scale: 6,
            range: range(&reward, blocked),
        },
    )?;
    // figure 5.2: the walks of the first recording, and the plans between the same way points
    let first = &recordings[0];
    let mut demo_lines = Vec::new();
    let mut plan_lines = Vec::new();
    for (k, p) in first.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        demo_lines.push((model.cost_map().polyline(&p.cells), colour, 2));
        let route = model.plan(scene.way_point(p.from), scene.way_point(p.to))?;
        plan_lines.push((route.polyline, colour, 3));
    }
    let crange = range(&cost, blocked);
    plot::save(
        ctx.dir(),
        "cost_demonstrated",
        &MapFigure {
            title: format!(
                "cost map with the walks of {} (ground truth, figure 5.2)",
                planned[0].file
            ),
            nx,
            ny,
            cell_m,
            values: &cost,
            blocked,
            paths: demo_lines,
            scale: 6,
            range: crange,
        },
    )?;
    plot::save(
        ctx.dir(),
        "cost_planned",
        &MapFigure {
            title: "cost map with Dijkstra's paths between the same way points (simulation, figure 5.2)".into(),
            nx,
            ny,
            cell_m,
            values: &cost,
            blocked,
            paths: plan_lines,
            scale: 6,
            range: crange,
        },
    )?;
    // figure 4.3: from the lower left to the upper right, around the table
    let (a, b) = (Point::new(0.6, 0.5), Point::new(3.5, 3.6));
    let learned_plan = model.plan(a, b)?;
    let uniform_plan = hirl_nav::plan::plan(&uniform, a, b)?;
    plot::save(
        ctx.dir(),
        "prediction",
        &MapFigure {
            title: "planned path (0.6, 0.5) → (3.5, 3.6) m: learned cost (magenta), uniform cost (white) (figure 4.3)"
                .into(),
            nx,
            ny,
            cell_m,
            values: &cost,
            blocked,
            paths: vec![
                (uniform_plan.polyline.clone(), PALETTE[2], 2),
                (learned_plan.polyline.clone(), PALETTE[0], 3),
            ],
            scale: 6,
            range: crange,
        },
    )?;

    let mut report = String::new();
    report.push_str(&format!(
        "# H3 navigation: MaxEnt IRL over the feature maps, Dijkstra over the cost map\n\n\
         `cargo xtask experiment nav --seed {seed}`: {RECORDINGS} synthetic recordings of task 1 \
         (`cargo xtask demos --seed {seed}`), {n_paths} walking paths, leave-one-out over the recordings \
         ({folds} folds, {conv} met a stopping rule). Wall time {loo_s:.0} s for the folds, {total:.0} s in all \
         (not in metrics.json).\n\n\
         The thesis reports no number for H3: it shows the learned reward map (figure 4.5), a \
         predicted path (figure 4.3) and the planned beside the demonstrated paths (figure 5.2), and \
         says the weights of the free floor (\"path\") and its three blurs dominate. The figures \
         below are this project's own measures.\n\n\
         | measure (held-out recordings) | learned cost map | uniform cost, obstacles only | straight line |\n\
         |---|---|---|---|\n\
         | modified Hausdorff distance, m (mean over paths) | {:.4} | {:.4} | {:.4} |\n\
         | negative log-likelihood per step | {:.4} | {:.4} | — |\n\n",
        loo.nav_mhd_m,
        loo.baseline_uniform_mhd_m,
        loo.baseline_straight_mhd_m,
        loo.nav_nll,
        loo.baseline_uniform_nll,
        seed = ctx.seed,
        folds = loo.folds.len(),
        conv = loo.folds.iter().filter(|f| f.converged).count(),
        total = started.elapsed().as_secs_f64(),
    ));
    report.push_str(
        "The negative log-likelihood is that of the MaxEnt model of the path conditioned on the way \
         point of its destination zone (as in learning); the uniform model is the same MaxEnt model \
         with the constant map alone, its one weight learned on the same folds. The Hausdorff \
         distances compare each demonstrated path with the path planned between its own first and \
         last cells.\n\n## Weights learned on all 21 recordings\n\n| feature | weight |\n|---|---|\n",
    );
    for (n, w) in learned.names.iter().zip(&learned.weights) {
        report.push_str(&format!("| {n} | {w:.4} |\n"));
    }
    report.push_str(&format!(
        "\nTraining negative log-likelihood per step {:.4}, {} updates, converged: {}.\n\n\
         ## Way-point path lengths (m), learned cost map (uniform cost in brackets)\n\n| from \\ to |",
        -learned.log_likelihood_per_step, learned.iterations, learned.converged
    ));
    for z in Zone::ALL {
        report.push_str(&format!(" {} |", z.name()));
    }
    report.push_str("\n|---|---|---|---|---|\n");
    for (i, z) in Zone::ALL.iter().enumerate() {
        report.push_str(&format!("| {} |", z.name()));
        for j in 0..Zone::ALL.len() {
            report.push_str(&format!(
                " {:.2} ({:.2}) |",
                matrix.length_m[i][j], uniform_matrix.length_m[i][j]
            ));
        }
        report.push('\n');
    }
    report.push_str(
        "\n## Figures\n\n- `reward_map.svg` — the learned reward per cell (figure 4.5)\n\
         - `cost_demonstrated.svg`, `cost_planned.svg` — the cost map with the first recording's walks \
         and with Dijkstra's paths between the same way points (figure 5.2)\n\
         - `prediction.svg` — a path across the room on the learned and on the uniform cost map \
         (figure 4.3)\n- `nav.ron` — the model learned on all recordings (`hirl nav plan --model nav.ron`)\n",
    );
    ctx.write_text("report.md", &report)?;
    Ok(())
}
