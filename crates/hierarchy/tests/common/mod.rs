//! What the integration tests of hirl-hierarchy share: synthetic recordings read back as a
//! user's files would be, and an H3 model that was not learned.

// Each test binary compiles this module and uses only part of it.
#![allow(dead_code)]

use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_nav::NavModel;
use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, Sequences, Task, extract};

/// The recordings of `task` with the demonstrator's seeds `seeds`, written as Motive CSV,
/// read back and extracted.
pub fn recordings(task: Task, seeds: std::ops::Range<u64>) -> Vec<Sequences> {
    let scene = Scene::lab();
    seeds
        .map(|seed| {
            let initial = random_initial(&scene, task, &mut rng(seed, 9));
            let demo = demonstrate(&scene, task, initial, seed).unwrap();
            let csv = demo
                .motive_csv(&scene, &RecordingStyle::plain(&scene, "take"), &NoiseParams::default())
                .unwrap();
            let recording = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default()).unwrap();
            extract(&scene, &recording, &ExtractParams::default()).unwrap()
        })
        .collect()
}

/// H3 with every feature weight 0.5.
pub fn nav() -> NavModel {
    NavModel::with_constant_weights(Scene::lab_ron(), 0.5).unwrap()
}
