//! `hirl inspect`: the state sequences extracted from a motion-capture recording.

use crate::io::{print_json, read_text};
use anyhow::{Context, Result};
use hirl_scene::{EventKind, ExtractParams, ReadParams, Recording, Scene, extract};
use serde::Serialize;
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `hirl inspect`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The recording: an OptiTrack Motive CSV export or a C3D file.
    #[arg(value_name = "RECORDING")]
    recording: PathBuf,
    /// The scene (RON); the built-in lab (fixtures/scenes/lab.ron) when absent.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
}

#[derive(Serialize)]
struct Output {
    frames: usize,
    rate_hz: f64,
    world_states: Vec<Value>,
    h1: Vec<Value>,
    events: Vec<Value>,
    warnings: Vec<String>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let scene = match &args.scene {
        Some(path) => Scene::from_ron(&read_text(path)?).with_context(|| path.display().to_string())?,
        None => Scene::lab(),
    };
    let path = &args.recording;
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let recording =
        Recording::parse(&scene, &bytes, &ReadParams::default()).with_context(|| path.display().to_string())?;
    let seq = extract(&scene, &recording, &ExtractParams::default()).with_context(|| path.display().to_string())?;
    let time = |frame: usize| recording.times().get(frame).copied().unwrap_or(f64::NAN);
    let events = seq
        .events
        .iter()
        .map(|e| match e.kind {
            EventKind::Zone { from, to } => json!({
                "frame": e.frame, "time_s": time(e.frame), "type": "zone", "from": from.name(), "to": to.name(),
            }),
            EventKind::Grasp { object, from } => json!({
                "frame": e.frame, "time_s": time(e.frame), "type": "grasp", "object": object.name(), "from": from.name(),
            }),
            EventKind::Release { object, to } => json!({
                "frame": e.frame, "time_s": time(e.frame), "type": "release", "object": object.name(), "to": to.name(),
            }),
        })
        .collect();
    print_json(&Output {
        frames: seq.frames,
        rate_hz: seq.rate_hz,
        world_states: seq
            .world_states
            .iter()
            .map(|s| json!({"state": s.value.values(), "start": s.start, "end": s.end}))
            .collect(),
        h1: seq
            .h1
            .iter()
            .map(|s| json!({"state": s.value.values(), "start": s.start, "end": s.end}))
            .collect(),
        events,
        warnings: seq.warnings.iter().map(ToString::to_string).collect(),
    })
}
