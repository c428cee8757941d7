//! `hirl hierarchy`: the whole model — H1 and H2 trained from a folder of recordings, H3 a
//! model written by `hirl nav learn` — run from an initial world state, or evaluated by
//! leave-one-out over the recordings.
//!
//! - `hirl hierarchy train --recordings DIR --nav nav.ron --task N --out model.ron` trains H1
//!   and H2 and writes the whole model (versioned RON, through a temporary file and a
//!   rename); prints a JSON summary.
//! - `hirl hierarchy run --recordings DIR --nav nav.ron --task N --state S`, or `hirl
//!   hierarchy run --model model.ron --state S`, prints the run: `{"task", "initial", "end",
//!   "reached_goal", "macro_actions", "walked_m", "final_state", "episode"}` (the episode
//!   with every branch action, world state and planned walk).
//! - `hirl hierarchy evaluate --recordings DIR --nav nav.ron --task N` prints the
//!   leave-one-out of `hirl_hierarchy::leave_one_out`, each fold named by its file.
//!
//! The recordings of `DIR` (every `.csv` and `.c3d`, in name order) are recordings of task
//! `N`: H1 learns from their H1 sequences, H2 from their branch segments and from those of
//! `--segments DIR2` (recordings of any task) when given, less the files of `DIR2` whose
//! bytes are those of a file of `DIR` (a recording is read once, so that no fold of
//! `evaluate` trains on its held-out recording). They are read with the scene of the H3
//! model.

use super::nav::{output_target, recording_files, write_atomic};
use crate::io::{print_json, read_text};
use anyhow::{Context, Result, bail};
use hirl_hierarchy::{BranchFeatures, Hierarchy, HierarchyParams, TrainingSet, leave_one_out};
use hirl_nav::NavModel;
use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, Sequences, Task, WorldState};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Arguments of `hirl hierarchy`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(subcommand)]
    command: HierarchyCommand,
}

#[derive(Debug, clap::Subcommand)]
enum HierarchyCommand {
    /// Train H1 and H2 on the recordings and write the whole model.
    Train(TrainArgs),
    /// Run the model (trained here from recordings, or read with --model) from an initial
    /// world state.
    Run(RunArgs),
    /// Leave-one-out over the recordings: train without each, run from its initial state,
    /// compare.
    Evaluate(Common),
}

/// What both subcommands read.
#[derive(Debug, clap::Args)]
struct Common {
    /// Folder of recordings of the task (Motive CSV `.csv`, C3D `.c3d`).
    #[arg(long, value_name = "DIR")]
    recordings: PathBuf,
    /// The H3 model written by `hirl nav learn`.
    #[arg(long, value_name = "FILE")]
    nav: PathBuf,
    /// The task of table 4.1, 1..=16 (its goal is what H1 plans to).
    #[arg(long, value_name = "N")]
    task: u8,
    /// H2's features.
    #[arg(long, value_enum, default_value_t = Features::PathLength)]
    features: Features,
    /// A folder of recordings of any task whose branch segments H2 also learns from; a file
    /// with the same bytes as one of --recordings is left out (it is read once).
    #[arg(long, value_name = "DIR")]
    segments: Option<PathBuf>,
}

/// Arguments of `hirl hierarchy train`.
#[derive(Debug, clap::Args)]
struct TrainArgs {
    #[command(flatten)]
    common: Common,
    /// Where to write the model (RON).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

/// Arguments of `hirl hierarchy run`: a saved model, or what to train one from.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// A model written by `hirl hierarchy train` (instead of --recordings, --nav, --task).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["recordings", "nav", "task", "segments", "features"])]
    model: Option<PathBuf>,
    /// Folder of recordings of the task.
    #[arg(long, value_name = "DIR")]
    recordings: Option<PathBuf>,
    /// The H3 model written by `hirl nav learn`.
    #[arg(long, value_name = "FILE")]
    nav: Option<PathBuf>,
    /// The task of table 4.1, 1..=16.
    #[arg(long, value_name = "N")]
    task: Option<u8>,
    /// H2's features (when training).
    #[arg(long, value_enum, default_value_t = Features::PathLength)]
    features: Features,
    /// A folder of recordings of any task whose branch segments H2 also learns from; a file
    /// with the same bytes as one of --recordings is left out (it is read once).
    #[arg(long, value_name = "DIR")]
    segments: Option<PathBuf>,
    /// The initial world state, the thesis's 11 values, e.g. `2,2,2,2,1,1,1,1,1,1,2`.
    #[arg(long, value_name = "S")]
    state: String,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Features {
    /// Path lengths on H3's cost map between the zones' way points.
    PathLength,
    /// Euclidean distances to the rigid objects.
    Euclidean,
    /// None: a reward per state.
    None,
}

impl From<Features> for BranchFeatures {
    fn from(f: Features) -> Self {
        match f {
            Features::PathLength => BranchFeatures::PathLength,
            Features::Euclidean => BranchFeatures::Euclidean,
            Features::None => BranchFeatures::None,
        }
    }
}

pub(crate) fn run(args: &Args) -> Result<()> {
    match &args.command {
        HierarchyCommand::Train(a) => train(a),
        HierarchyCommand::Run(a) => run_model(a),
        HierarchyCommand::Evaluate(a) => evaluate(a),
    }
}

/// The recordings of one folder: file names, sequences and the files' bytes.
struct Folder {
    names: Vec<String>,
    sequences: Vec<Sequences>,
    bytes: Vec<Vec<u8>>,
}

/// The sequences of every recording of `dir`, with their file names, leaving out the files
/// whose bytes are those of a file of `skip` (a recording listed twice would count twice).
fn read_folder(scene: &Scene, dir: &Path, skip: &[Vec<u8>]) -> Result<Folder> {
    let mut folder = Folder {
        names: Vec::new(),
        sequences: Vec::new(),
        bytes: Vec::new(),
    };
    for f in recording_files(dir)? {
        let bytes = std::fs::read(&f).with_context(|| format!("{}: cannot read", f.display()))?;
        if skip.contains(&bytes) {
            continue;
        }
        let rec = Recording::parse(scene, &bytes, &ReadParams::default()).with_context(|| f.display().to_string())?;
        folder
            .sequences
            .push(extract(scene, &rec).with_context(|| f.display().to_string())?);
        folder.names.push(f.display().to_string());
        folder.bytes.push(bytes);
    }
    Ok(folder)
}

fn extract(scene: &Scene, rec: &Recording) -> Result<Sequences> {
    Ok(hirl_scene::extract(scene, rec, &ExtractParams::default())?)
}

/// Everything the subcommands share, read and checked.
struct Inputs {
    task: Task,
    nav: NavModel,
    /// File names of `--recordings`, then of `--segments`: the numbering of training errors.
    names: Vec<String>,
    recordings: Vec<Sequences>,
    extra: Vec<Sequences>,
    params: HierarchyParams,
}

fn inputs(c: &Common) -> Result<Inputs> {
    let task = Task::from_number(c.task).with_context(|| format!("--task {}", c.task))?;
    let nav = NavModel::from_ron(&read_text(&c.nav)?).with_context(|| c.nav.display().to_string())?;
    let own = read_folder(nav.scene(), &c.recordings, &[])?;
    let (mut names, recordings) = (own.names, own.sequences);
    let extra = match &c.segments {
        Some(dir) => {
            // the task's own recordings are read once: in `evaluate` a held-out recording
            // found again in --segments would train its own fold
            let extra = read_folder(nav.scene(), dir, &own.bytes)?;
            // errors number the recordings of --recordings first, then those of --segments
            names.extend(extra.names);
            extra.sequences
        }
        None => Vec::new(),
    };
    let params = HierarchyParams {
        features: c.features.into(),
        ..HierarchyParams::default()
    };
    Ok(Inputs {
        task,
        nav,
        names,
        recordings,
        extra,
        params,
    })
}

/// A training error that names a recording, with its file.
fn name_recording(e: hirl_hierarchy::HierarchyError, names: &[String]) -> anyhow::Error {
    match &e {
        hirl_hierarchy::HierarchyError::Recording { recording, error } => {
            let file = names.get(*recording).map_or("?", String::as_str);
            anyhow::anyhow!("{file}: {error}")
        }
        _ => e.into(),
    }
}

/// The model of `c`, trained.
fn trained(c: &Common) -> Result<Hierarchy> {
    let inp = inputs(c)?;
    let data = TrainingSet::from_recordings(&inp.recordings).with_segments_of(&inp.extra);
    Hierarchy::train(inp.task, &data, inp.nav, &inp.params).map_err(|e| name_recording(e, &inp.names))
}

fn train(args: &TrainArgs) -> Result<()> {
    let target = output_target(&args.out)?;
    let model = trained(&args.common)?;
    write_atomic(&target, model.to_ron()?.as_bytes())?;
    let planner = model.planner();
    let branches: Vec<_> = hirl_scene::MacroAction::ALL
        .iter()
        .map(|m| match model.branch(*m) {
            Some(b) => json!({"branch": m.branch_name(), "trained": true, "iterations": b.iterations(), "converged": b.converged()}),
            None => json!({"branch": m.branch_name(), "trained": false}),
        })
        .collect();
    print_json(&json!({
        "task": model.task().number(),
        "h1": {
            "demonstrations": planner.n_demonstrations,
            "iterations": planner.iterations,
            "converged": planner.converged,
            "log_likelihood_per_decision": planner.log_likelihood_per_decision,
        },
        "h2": branches,
        "out": args.out.display().to_string(),
    }))
}

fn run_model(args: &RunArgs) -> Result<()> {
    let initial: WorldState = args
        .state
        .parse()
        .with_context(|| format!("--state {:?}", args.state))?;
    let model = match (&args.model, &args.recordings, &args.nav, args.task) {
        (Some(path), ..) => Hierarchy::from_ron(&read_text(path)?).with_context(|| path.display().to_string())?,
        (None, Some(recordings), Some(nav), Some(task)) => trained(&Common {
            recordings: recordings.clone(),
            nav: nav.clone(),
            task,
            features: args.features,
            segments: args.segments.clone(),
        })?,
        _ => bail!("give --model FILE, or --recordings DIR, --nav FILE and --task N"),
    };
    let episode = model.run(initial).with_context(|| format!("--state {}", args.state))?;
    print_json(&json!({
        "task": model.task().number(),
        "initial": episode.initial,
        "end": episode.end,
        "reached_goal": episode.reached_goal(),
        "macro_actions": episode.macro_actions().iter().map(|m| m.branch_name()).collect::<Vec<_>>(),
        "walked_m": episode.walked_m,
        "final_state": episode.final_state,
        "episode": episode,
    }))
}

fn evaluate(c: &Common) -> Result<()> {
    let inp = inputs(c)?;
    if inp.recordings.len() < 2 {
        bail!(
            "{}: leave-one-out needs at least 2 recordings, found {}",
            c.recordings.display(),
            inp.recordings.len()
        );
    }
    let loo = leave_one_out(inp.task, &inp.recordings, &inp.extra, &inp.nav, &inp.params)
        .map_err(|e| name_recording(e, &inp.names))?;
    let folds: Vec<_> = inp
        .names
        .iter()
        .zip(&loo.folds)
        .map(|(n, f)| json!({"recording": n, "fold": f}))
        .collect();
    print_json(&json!({
        "task": inp.task.number(),
        "recordings": inp.recordings.len(),
        "reached_goal": loo.reached_goal,
        "same_macro_sequence": loo.same_macro_sequence,
        "macro_similarity": loo.macro_similarity,
        "walk_ratio": loo.walk_ratio,
        "folds": folds,
    }))
}
