//! Leave-one-out of the six branches (thesis §5.1, figure 5.1) on a synthetic dataset
//! planned like `cargo xtask demos`: `TASK1` recordings of task 1 (the first three from the
//! initial states of the thesis's examples) and `PER_TASK` of every other task, read back
//! through hirl-scene, every branch segment learned with each feature set.
//!
//! ```text
//! cargo run -p hirl-branches --example loo_synthetic -- [SEED] [TASK1] [PER_TASK]
//! ```
//!
//! Path lengths between way points come from H3 in the full system; this crate does not
//! depend on hirl-nav, so here the straight lines between the way points stand in for them
//! (the lab's paths bend round the table, so the figures of that column are indicative
//! only).

use hirl_branches::{FeatureSet, LearnParams, PathOptions, cross_validate};
use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, Task, WorldState, Zone, extract};

/// The seed of recording `index` of a dataset (SplitMix64 of seed and index, as xtask).
fn recording_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const THESIS_INITIAL_STATES: [&str; 3] = [
    "2,2,2,2,1,1,1,1,1,1,2",
    "2,1,1,2,1,1,1,1,0,1,1",
    "0,0,0,0,1,1,1,1,1,0,1",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<u64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let seed = args.first().copied().unwrap_or(0);
    let task1 = args.get(1).copied().unwrap_or(21);
    let per_task = args.get(2).copied().unwrap_or(5);
    let scene = Scene::lab();
    let mut segments = Vec::new();
    let mut index = 0u64;
    for task in Task::ALL {
        let n = if task == Task::TableForOne { task1 } else { per_task };
        for r in 0..n {
            let s = recording_seed(seed, index);
            index += 1;
            let initial: WorldState = match (task, THESIS_INITIAL_STATES.get(r as usize)) {
                (Task::TableForOne, Some(text)) => text.parse()?,
                _ => random_initial(&scene, task, &mut rng(s, 9)),
            };
            let demo = demonstrate(&scene, task, initial, s)?;
            let style = RecordingStyle::random(&scene, &format!("r{index}"), &mut rng(s, 2));
            let csv = demo.motive_csv(&scene, &style, &NoiseParams::default())?;
            let recording = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default())?;
            segments.extend(extract(&scene, &recording, &ExtractParams::default())?.segments);
        }
    }
    let straight: Vec<Vec<f64>> = Zone::ALL
        .iter()
        .map(|&a| {
            Zone::ALL
                .iter()
                .map(|&b| scene.way_point(a).distance(scene.way_point(b)))
                .collect()
        })
        .collect();
    let sets = [
        FeatureSet::Indicators,
        FeatureSet::euclidean(&scene)?,
        FeatureSet::path_length(&straight)?,
    ];
    println!("seed {seed}: {index} recordings, {} segments", segments.len());
    for skip in [false, true] {
        let options = PathOptions {
            bridge_gaps: false,
            skip_away_transits: skip,
        };
        println!("\nskip_away_transits = {skip}");
        println!("branch  features      segments  reproduced  decisions  finish/can-finish  converged");
        let reports = cross_validate(&segments, &sets, options, &LearnParams::default())?;
        for r in &reports {
            println!(
                "{:6}  {:12}  {:8}  {:10.3}  {:9.3}  {:8}/{:<8}  {:4}/{}",
                r.branch_name,
                r.feature_set,
                r.segments,
                r.reproduced,
                r.decision_accuracy,
                r.coverage.finished,
                r.coverage.can_finish,
                r.folds.iter().filter(|f| f.converged).count(),
                r.folds.len()
            );
        }
        for name in ["none", "euclidean", "path_length"] {
            let of: Vec<f64> = reports
                .iter()
                .filter(|r| r.feature_set == name)
                .map(|r| r.reproduced)
                .collect();
            println!(
                "mean reproduced over {} branches, {name}: {:.3}",
                of.len(),
                of.iter().sum::<f64>() / of.len().max(1) as f64
            );
        }
    }
    Ok(())
}
