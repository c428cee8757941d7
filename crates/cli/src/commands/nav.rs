//! `hirl nav`: learn a navigation cost map from recordings, and plan paths on it.
//!
//! - `hirl nav learn --recordings DIR --scene FILE --out nav.ron` reads every `.csv` and
//!   `.c3d` file of `DIR` (in name order), extracts the walking paths, learns the weights of
//!   the scene's 25 feature maps and writes the model (versioned RON, through a temporary
//!   file and a rename); prints a JSON summary.
//! - `hirl nav plan --model nav.ron --from X,Y --to X,Y` prints
//!   `{"cells": [[ix, iy], ...], "polyline": [[x, y], ...], "length_m": l}`: the cheapest
//!   path on the model's cost map. `X,Y` are metres in the scene's frame (x to the right, y
//!   up in the top view, origin at the room's bottom-left corner, as in the scene file).

use crate::io::{print_json, read_text};
use anyhow::{Context, Result, bail};
use hirl_nav::paths::recording_paths;
use hirl_nav::{FeatureSet, LearnParams, NavMdp, NavModel, Terrain, learn_paths};
use hirl_scene::{Point, Scene};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `hirl nav`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(subcommand)]
    command: NavCommand,
}

#[derive(Debug, clap::Subcommand)]
enum NavCommand {
    /// Learn the cost map from the walking paths of a folder of recordings.
    Learn(LearnArgs),
    /// Plan the cheapest path between two points on a learned cost map.
    Plan(PlanArgs),
}

/// Arguments of `hirl nav learn`.
#[derive(Debug, clap::Args)]
struct LearnArgs {
    /// Folder of recordings (Motive CSV `.csv`, C3D `.c3d`).
    #[arg(long, value_name = "DIR")]
    recordings: PathBuf,
    /// The scene (RON), e.g. fixtures/scenes/lab.ron.
    #[arg(long, value_name = "FILE")]
    scene: PathBuf,
    /// Where to write the model (RON).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Horizon of the MaxEnt recursion (steps at most per walking path).
    #[arg(long, default_value_t = LearnParams::default().horizon)]
    horizon: usize,
    /// Updates of the optimiser at most.
    #[arg(long, default_value_t = LearnParams::default().max_iterations)]
    max_iterations: usize,
}

/// Arguments of `hirl nav plan`.
#[derive(Debug, clap::Args)]
struct PlanArgs {
    /// The model written by `hirl nav learn`.
    #[arg(long, value_name = "FILE")]
    model: PathBuf,
    /// Start, `X,Y` in metres in the scene's frame.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    from: String,
    /// Goal, `X,Y` in metres in the scene's frame.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    to: String,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    match &args.command {
        NavCommand::Learn(a) => learn(a),
        NavCommand::Plan(a) => plan(a),
    }
}

/// Parses `X,Y` (metres).
fn parse_point(flag: &str, text: &str) -> Result<Point> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y] = parts.as_slice() else {
        bail!("--{flag} {text:?}: expected X,Y in metres, e.g. 0.9,0.9");
    };
    let num = |s: &str| -> Result<f64> {
        let v: f64 = s
            .parse()
            .with_context(|| format!("--{flag} {text:?}: {s:?} is not a number"))?;
        if !v.is_finite() {
            bail!("--{flag} {text:?}: {s:?} is not finite");
        }
        Ok(v)
    };
    Ok(Point::new(num(x)?, num(y)?))
}

fn plan(args: &PlanArgs) -> Result<()> {
    let from = parse_point("from", &args.from)?;
    let to = parse_point("to", &args.to)?;
    let path = &args.model;
    let model = NavModel::from_ron(&read_text(path)?).with_context(|| path.display().to_string())?;
    let p = model
        .plan(from, to)
        .with_context(|| format!("--from {} --to {}", args.from, args.to))?;
    print_json(&json!({
        "cells": p.cells.iter().map(|c| [c.ix, c.iy]).collect::<Vec<_>>(),
        "polyline": p.polyline.iter().map(|q| [q.x, q.y]).collect::<Vec<_>>(),
        "length_m": p.length_m,
    }))
}

/// The recordings of a folder, in name order.
pub(crate) fn recording_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("{}: cannot read the folder", dir.display()))?;
    let mut files = Vec::new();
    for e in entries {
        let p = e
            .with_context(|| format!("{}: cannot read the folder", dir.display()))?
            .path();
        let ext = p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if p.is_file() && matches!(ext.as_deref(), Some("csv" | "c3d")) {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        bail!("{}: no recordings (.csv or .c3d files)", dir.display());
    }
    Ok(files)
}

fn learn(args: &LearnArgs) -> Result<()> {
    let params = LearnParams {
        horizon: args.horizon,
        max_iterations: args.max_iterations,
        ..LearnParams::default()
    };
    params.check().context("learning parameters")?;
    let target = output_target(&args.out)?;
    let scene_text = read_text(&args.scene)?;
    let scene = Scene::from_ron(&scene_text).with_context(|| args.scene.display().to_string())?;
    let files = recording_files(&args.recordings)?;
    let terrain = Terrain::new(&scene);
    let uniform = terrain.uniform_cost_map()?;
    let mut paths = Vec::new();
    for f in &files {
        let bytes = std::fs::read(f).with_context(|| format!("{}: cannot read", f.display()))?;
        paths.extend(recording_paths(&scene, &terrain, &uniform, &bytes).with_context(|| f.display().to_string())?);
    }
    if paths.is_empty() {
        bail!(
            "{}: no walking paths between zones in the recordings",
            args.recordings.display()
        );
    }
    let cond = hirl_nav::learn::conditioned(&scene, &uniform, &paths)?;
    let mdp = NavMdp::new(&terrain, FeatureSet::Scene)?;
    let learned = learn_paths(&mdp, &cond, &params)?;
    let model = NavModel::from_learned(&scene_text, &learned, files.len(), params.horizon)?;
    write_atomic(&target, model.to_ron()?.as_bytes())?;
    print_json(&json!({
        "recordings": files.len(),
        "paths": learned.paths,
        "steps": learned.steps,
        "nll_per_step": -learned.log_likelihood_per_step,
        "iterations": learned.iterations,
        "converged": learned.converged,
        "weights": learned.names.iter().zip(&learned.weights)
            .map(|(n, w)| json!({"feature": n, "weight": w})).collect::<Vec<_>>(),
        "out": args.out.display().to_string(),
    }))
}

/// The file `--out` names: a symbolic link is followed to the file it points to (which
/// is then replaced, the link kept), and an existing path that is not a regular file (a
/// folder, a device, a FIFO, a socket) is refused, since the rename that writes the model
/// would replace it.
pub(crate) fn output_target(path: &Path) -> Result<PathBuf> {
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return Ok(path.to_path_buf());
    };
    let target = if meta.file_type().is_symlink() {
        std::fs::canonicalize(path)
            .with_context(|| format!("{}: a symbolic link to a file that does not exist", path.display()))?
    } else {
        path.to_path_buf()
    };
    let meta = std::fs::metadata(&target).with_context(|| format!("{}: cannot read", target.display()))?;
    if !meta.is_file() {
        bail!(
            "{}: not a regular file (a folder, device, FIFO or socket); give the path of a file to write",
            path.display()
        );
    }
    Ok(target)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so
/// that `path` is never seen half-written.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    // beside the target, so that the rename never crosses file systems
    let tmp = path.with_file_name(format!(".{}.tmp{}", name.to_string_lossy(), std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("{}: cannot write", path.display()));
    }
    Ok(())
}
