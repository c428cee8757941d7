//! The sequences of every level extracted from the committed fixture recording, against
//! the demonstrator's own log kept beside it (`fixtures/recordings/task1_short.log`).

use hirl_scene::{BranchAction, ExtractParams, H1State, ReadParams, Recording, Scene, Sequences, WorldState, extract};

fn fixture(name: &str) -> Vec<u8> {
    let path = format!("{}/../../fixtures/recordings/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn sequences() -> (Scene, Sequences) {
    let scene = Scene::lab();
    let rec = Recording::parse(&scene, &fixture("task1_short.csv"), &ReadParams::default()).unwrap();
    let seq = extract(&scene, &rec, &ExtractParams::default()).unwrap();
    (scene, seq)
}

#[test]
fn the_fixture_recovers_the_demonstrators_log() {
    let (_, seq) = sequences();
    let log = String::from_utf8(fixture("task1_short.log")).unwrap();
    let expected: Vec<(usize, String)> = log
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let (frame, kind) = l.split_once(' ').unwrap();
            (frame.parse().unwrap(), kind.to_owned())
        })
        .collect();
    let read: Vec<(usize, String)> = seq.events.iter().map(|e| (e.frame, format!("{:?}", e.kind))).collect();
    assert_eq!(read.len(), expected.len(), "{read:?}");
    for ((fr, kr), (fe, ke)) in read.iter().zip(&expected) {
        assert_eq!(kr, ke);
        // 30 Hz frames; a quarter of a second, as in the round trip at 120 Hz
        assert!(fr.abs_diff(*fe) <= 8, "{kr}: read at {fr}, done at {fe}");
    }
    let first = log.lines().next().unwrap();
    let initial: WorldState = first
        .split("from ")
        .nth(1)
        .and_then(|t| t.split(')').next())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(seq.initial, initial);
    assert_eq!(seq.rate_hz, 30.0);
    let csv = String::from_utf8(fixture("task1_short.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let total = header.iter().position(|k| *k == "Total Exported Frames").unwrap();
    assert_eq!(seq.frames.to_string(), header[total + 1]);
}

#[test]
fn every_level_is_consistent_with_the_world_states() {
    let (scene, seq) = sequences();
    // world states: contiguous, starting at 0, ending at the last frame
    assert_eq!(seq.world_states[0].start, 0);
    assert_eq!(seq.world_states.last().unwrap().end, seq.frames - 1);
    for w in seq.world_states.windows(2) {
        assert_eq!(w[1].start, w[0].end + 1);
    }
    // H1: the task-1 goal at the end, one macro action per change
    assert_eq!(seq.h1.last().unwrap().value, H1State::TASK1_GOAL);
    for w in seq.h1.windows(2) {
        assert!(
            hirl_scene::MacroAction::ALL
                .iter()
                .any(|m| w[0].value.apply(*m) == Some(w[1].value)),
            "{} -> {}",
            w[0].value,
            w[1].value
        );
    }
    // H2: every step of a segment is one branch action of its macro action
    assert_eq!(seq.segments.len(), 1);
    for seg in &seq.segments {
        let m = seg.macro_action.unwrap();
        for w in seg.states.windows(2) {
            assert!(
                BranchAction::between(m, &w[0].value, &w[1].value).is_some(),
                "{m}: {} -> {}",
                w[0].value,
                w[1].value
            );
        }
        assert!(!seg.states.last().unwrap().value.captured());
    }
    // H3: 8-connected paths from the zone of one way point to another
    assert!(!seq.paths.is_empty());
    for p in &seq.paths {
        assert_ne!(p.from, p.to);
        assert!(p.cells.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
        let first = scene.grid().center(p.cells[0]);
        let last = scene.grid().center(*p.cells.last().unwrap());
        assert_eq!(scene.zone_at(first), p.from);
        assert_eq!(scene.zone_at(last), p.to);
    }
}
