//! `cargo xtask demos --seed S --out DIR`: a synthetic dataset of the 16 tasks.
//!
//! 21 recordings of task 1 (as many as the thesis had; the first three start from the
//! initial states of its examples, tables 5.1–5.6) and `--per-task` (at least 5) of every
//! other task, each a Motive CSV export at 120 Hz in a randomly drawn export style, and
//! `manifest.json` listing file, task, initial state and seed. Each recording is read back
//! through hirl-scene and its log compared with the demonstrator's (reported, not
//! enforced). Same seed, same bytes.
//!
//! `cargo xtask demos --fixtures` instead rewrites the small recordings kept under
//! `fixtures/recordings/`.

use crate::util::{workspace_root, write_atomic, write_json};
use anyhow::{Context, Result, bail};
use hirl_demonstrator::{
    Demonstration, NoiseParams, RecordingStyle, demonstrate, initial_near_goal, random_initial, rng,
};
use hirl_scene::{EventKind, ExtractParams, ReadParams, Recording, Scene, Task, WorldState, extract};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Recordings of task 1 in the default dataset (the thesis's 21 demonstrations of "setting
/// table for one person").
pub(crate) const TASK1_RECORDINGS: usize = 21;
/// Recordings of each other task in the default dataset.
pub(crate) const PER_TASK: usize = 5;
/// The tasks whose goal H1 expresses exactly (table counts), in table 4.1 order.
pub(crate) const H1_TASKS: [Task; 5] = [
    Task::TableForOne,
    Task::TableForTwo,
    Task::TableForThree,
    Task::TableForFour,
    Task::ClearTable,
];

/// Arguments of `demos`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Seed of the whole dataset.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (default target/demos).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Recordings of task 1.
    #[arg(long, default_value_t = TASK1_RECORDINGS)]
    task1: usize,
    /// Recordings of each of tasks 2–16 (at least 5).
    #[arg(long, default_value_t = PER_TASK)]
    per_task: usize,
    /// Rewrite the small recordings of fixtures/recordings/ instead of a dataset.
    #[arg(long)]
    fixtures: bool,
}

/// The initial states of the thesis's three examples of task 1 (tables 5.1, 5.3, 5.5).
pub(crate) const THESIS_INITIAL_STATES: [&str; 3] = [
    "2,2,2,2,1,1,1,1,1,1,2",
    "2,1,1,2,1,1,1,1,0,1,1",
    "0,0,0,0,1,1,1,1,1,0,1",
];

/// One recording to make.
#[derive(Debug, Clone)]
pub(crate) struct Planned {
    pub(crate) file: String,
    pub(crate) task: Task,
    pub(crate) initial: WorldState,
    pub(crate) seed: u64,
}

/// A seed per recording, from the dataset's seed (SplitMix64 of seed and index).
pub(crate) fn recording_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The recordings of a dataset: task 1 first, then tasks 2–16.
pub(crate) fn plan(scene: &Scene, seed: u64, task1: usize, per_task: usize) -> Result<Vec<Planned>> {
    let mut out = Vec::new();
    let mut index = 0u64;
    for task in Task::ALL {
        let n = if task == Task::TableForOne { task1 } else { per_task };
        for r in 0..n {
            let s = recording_seed(seed, index);
            index += 1;
            let initial = match (task, THESIS_INITIAL_STATES.get(r)) {
                (Task::TableForOne, Some(text)) => text.parse()?,
                _ => random_initial(scene, task, &mut rng(s, 9)),
            };
            out.push(Planned {
                file: format!("t{:02}_r{r:02}.csv", task.number()),
                task,
                initial,
                seed: s,
            });
        }
    }
    Ok(out)
}

/// What the read-back of a recording found.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Check {
    /// The reader's events equal the demonstrator's, in order and kind.
    pub(crate) events_equal: bool,
    /// The reader's world-state sequence equals the demonstrator's.
    pub(crate) states_equal: bool,
    /// Largest difference of an event's frame, when the events are equal.
    pub(crate) max_frame_difference: Option<usize>,
    /// The event of that difference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) worst_event: Option<String>,
    /// Warnings of the reader.
    pub(crate) warnings: usize,
    /// The reader's error, if it refused the recording.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) error: Option<String>,
}

/// Makes one recording and reads it back.
pub(crate) fn record(scene: &Scene, p: &Planned) -> Result<(Demonstration, RecordingStyle, String, Check)> {
    let demo = demonstrate(scene, p.task, p.initial, p.seed)
        .with_context(|| format!("{}: task {} from {}", p.file, p.task, p.initial))?;
    let take = p.file.trim_end_matches(".csv").to_owned();
    let style = RecordingStyle::random(scene, &take, &mut rng(p.seed, 2));
    let csv = demo.motive_csv(scene, &style, &NoiseParams::default())?;
    let check = read_back(scene, &demo, csv.as_bytes()).unwrap_or_else(|e| Check {
        events_equal: false,
        states_equal: false,
        max_frame_difference: None,
        worst_event: None,
        warnings: 0,
        error: Some(format!("{e:#}")),
    });
    Ok((demo, style, csv, check))
}

/// Makes every planned recording, writes it as a Motive CSV export (in memory), reads it
/// back and extracts its sequences, as a user's files would be; in parallel, results in
/// plan order.
pub(crate) fn extracted(scene: &Scene, planned: &[Planned]) -> Result<Vec<(Planned, hirl_scene::Sequences)>> {
    planned
        .par_iter()
        .map(|p| -> Result<_> {
            let (_, _, csv, _) = record(scene, p)?;
            let rec =
                Recording::parse(scene, csv.as_bytes(), &ReadParams::default()).with_context(|| p.file.clone())?;
            let seq = extract(scene, &rec, &ExtractParams::default()).with_context(|| p.file.clone())?;
            Ok((p.clone(), seq))
        })
        .collect()
}

/// Reads a recording of `demo` and compares what the reader finds with the demonstrator's
/// own log.
pub(crate) fn read_back(scene: &Scene, demo: &Demonstration, bytes: &[u8]) -> Result<Check> {
    let rec = Recording::parse(scene, bytes, &ReadParams::default())?;
    let seq = extract(scene, &rec, &ExtractParams::default())?;
    let kinds = |e: &[hirl_scene::Event]| e.iter().map(|e| e.kind).collect::<Vec<EventKind>>();
    let events_equal = kinds(&seq.events) == kinds(&demo.events);
    let values = |s: &[hirl_scene::Span<WorldState>]| s.iter().map(|x| x.value).collect::<Vec<_>>();
    let states_equal = values(&seq.world_states) == values(&demo.world_states);
    let worst = demo
        .events
        .iter()
        .zip(&seq.events)
        .max_by_key(|(a, b)| a.frame.abs_diff(b.frame))
        .filter(|_| events_equal);
    let max_frame_difference = events_equal.then(|| worst.map_or(0, |(a, b)| a.frame.abs_diff(b.frame)));
    let worst_event = worst.map(|(a, b)| format!("{:?} done at {}, read at {}", a.kind, a.frame, b.frame));
    Ok(Check {
        events_equal,
        states_equal,
        max_frame_difference,
        worst_event,
        warnings: seq.warnings.len(),
        error: None,
    })
}

#[derive(Serialize)]
struct Entry {
    file: String,
    task: u8,
    description: &'static str,
    initial_state: String,
    seed: u64,
    frames: usize,
    seconds: f64,
    format_version: &'static str,
    person: String,
    read_back: Check,
}

#[derive(Serialize)]
struct Manifest {
    seed: u64,
    scene: String,
    rate_hz: f64,
    reproduce: &'static str,
    recordings: Vec<Entry>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let scene = Scene::lab();
    if args.fixtures {
        return fixtures(&scene);
    }
    if args.per_task < 5 {
        bail!("--per-task must be at least 5 (it is {})", args.per_task);
    }
    if args.task1 == 0 {
        bail!("--task1 must be at least 1");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| workspace_root().join("target").join("demos"));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    let planned = plan(&scene, args.seed, args.task1, args.per_task)?;
    let results: Vec<Result<Entry>> = planned
        .par_iter()
        .map(|p| {
            let (demo, style, csv, check) = record(&scene, p)?;
            write_atomic(&out.join(&p.file), csv.as_bytes())?;
            Ok(Entry {
                file: p.file.clone(),
                task: p.task.number(),
                description: p.task.description(),
                initial_state: p.initial.to_string(),
                seed: p.seed,
                frames: demo.n_frames(),
                seconds: demo.n_frames() as f64 / hirl_demonstrator::RATE_HZ,
                format_version: style.format_version,
                person: match &style.person {
                    hirl_demonstrator::PersonTrack::RigidBody(b) => format!("rigid body {b}"),
                    hirl_demonstrator::PersonTrack::Bone { skeleton, separator } => {
                        format!("bone {skeleton}{separator}Hip")
                    }
                },
                read_back: check,
            })
        })
        .collect();
    let recordings: Vec<Entry> = results.into_iter().collect::<Result<_>>()?;
    let exact = recordings
        .iter()
        .filter(|e| e.read_back.events_equal && e.read_back.states_equal)
        .count();
    let frames: usize = recordings.iter().map(|e| e.frames).sum();
    let n = recordings.len();
    for e in recordings
        .iter()
        .filter(|e| !(e.read_back.events_equal && e.read_back.states_equal))
    {
        eprintln!("{}: read back differs: {:?}", e.file, e.read_back);
    }
    write_json(
        &out.join("manifest.json"),
        &Manifest {
            seed: args.seed,
            scene: scene.name().to_owned(),
            rate_hz: hirl_demonstrator::RATE_HZ,
            reproduce: "hirl_demonstrator::demonstrate(&Scene::lab(), task, initial_state, seed), written with \
                        RecordingStyle::random(&scene, take, &mut rng(seed, 2)) and NoiseParams::default()",
            recordings,
        },
    )?;
    println!(
        "wrote {n} recordings ({:.1} minutes) and manifest.json to {}; read back exactly: {exact} of {n}",
        frames as f64 / hirl_demonstrator::RATE_HZ / 60.0,
        out.display()
    );
    Ok(())
}

/// The recordings kept in fixtures/recordings/.
fn fixtures(scene: &Scene) -> Result<()> {
    let dir = workspace_root().join("fixtures").join("recordings");
    std::fs::create_dir_all(&dir)?;
    // task 1, one carry away from the goal, exported at 30 Hz to keep the file small
    let task = Task::TableForOne;
    let seed = 4;
    let initial = initial_near_goal(scene, task, 1, &mut rng(seed, 9));
    let demo = demonstrate(scene, task, initial, seed)?;
    let mut style = RecordingStyle::plain(scene, "task1_short");
    style.export_every = 4;
    let csv = demo.motive_csv(scene, &style, &NoiseParams::default())?;
    write(&dir, "task1_short.csv", &csv)?;
    let log: Vec<String> = demo
        .events
        .iter()
        .map(|e| format!("{} {:?}", e.frame / style.export_every, e.kind))
        .collect();
    write(
        &dir,
        "task1_short.log",
        &format!(
            "# the demonstrator's own log of task1_short.csv (task 1, seed {seed}, from {initial}); frames at 30 Hz\n{}\n",
            log.join("\n")
        ),
    )?;
    println!("wrote {}", dir.display());
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    write_atomic(&dir.join(name), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn the_default_dataset_has_21_recordings_of_task_1_and_5_of_each_other_task() {
        let scene = Scene::lab();
        let planned = plan(&scene, 7, 21, 5).unwrap();
        assert_eq!(planned.len(), 21 + 15 * 5);
        for task in Task::ALL {
            let n = planned.iter().filter(|p| p.task == task).count();
            assert_eq!(n, if task == Task::TableForOne { 21 } else { 5 }, "task {task}");
        }
        let files: BTreeSet<&str> = planned.iter().map(|p| p.file.as_str()).collect();
        let seeds: BTreeSet<u64> = planned.iter().map(|p| p.seed).collect();
        assert_eq!((files.len(), seeds.len()), (planned.len(), planned.len()));
        for (p, text) in planned.iter().zip(THESIS_INITIAL_STATES) {
            assert_eq!((p.task, p.initial.to_string()), (Task::TableForOne, text.to_owned()));
        }
        for p in &planned {
            assert!(
                !p.task.goal().is_satisfied(&p.initial),
                "{}: starts at its goal",
                p.file
            );
        }
        let again = plan(&scene, 7, 21, 5).unwrap();
        let key = |v: &[Planned]| {
            v.iter()
                .map(|p| (p.file.clone(), p.seed, p.initial))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&planned), key(&again));
        assert_ne!(key(&planned), key(&plan(&scene, 8, 21, 5).unwrap()));
    }

    #[test]
    fn a_planned_recording_is_read_back_exactly() {
        let scene = Scene::lab();
        let planned = plan(&scene, 3, 1, 5).unwrap();
        // the shortest task of the plan keeps the test quick
        let p = planned.iter().find(|p| p.task.number() == 6).unwrap();
        let (demo, _, csv, check) = record(&scene, p).unwrap();
        assert!(csv.starts_with("Format Version,"));
        assert!(
            check.error.is_none() && check.events_equal && check.states_equal,
            "{check:?}"
        );
        assert!(demo.n_frames() > 0);
    }
}
