//! The branches learned from synthetic demonstrations read back through hirl-scene: twelve
//! recordings (task 1 from the thesis's three example initial states and five random
//! ones, then two each of "clear table" and "place all cups on big shelf", so that the
//! branches that take objects off the table have segments too). With distance features
//! most held-out segments are reproduced and every state that can finish does; the
//! indicator baseline, which knows nothing of states it was not shown, reproduces fewer and
//! gets blocked in many states; the default horizon gives the stationary policy; and the
//! whole evaluation gives the same report twice. The demonstrator puts no plate on the
//! small shelf, so every segment is a path of the lab's scene-aware models.

use hirl_branches::{
    BranchModel, BranchPath, BranchReport, FeatureSet, LearnParams, LearnedBranch, PathOptions, cross_validate,
    cross_validate_scene, learn,
};
use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_scene::{
    BranchSegment, ExtractParams, MacroAction, ObjectKind, ReadParams, Recording, Scene, Task, WorldState, Zone,
    extract,
};

fn segments(scene: &Scene) -> Vec<BranchSegment> {
    let thesis = [
        "2,2,2,2,1,1,1,1,1,1,2",
        "2,1,1,2,1,1,1,1,0,1,1",
        "0,0,0,0,1,1,1,1,1,0,1",
    ];
    let mut plan: Vec<(Task, WorldState, u64)> = Vec::new();
    for (seed, text) in thesis.iter().enumerate() {
        plan.push((Task::TableForOne, text.parse().unwrap(), seed as u64));
    }
    for seed in 3..8 {
        plan.push((
            Task::TableForOne,
            random_initial(scene, Task::TableForOne, &mut rng(seed, 9)),
            seed,
        ));
    }
    for (task, seeds) in [(Task::ClearTable, 8..10), (Task::CupsToBigShelf, 10..12)] {
        for seed in seeds {
            plan.push((task, random_initial(scene, task, &mut rng(seed, 9)), seed));
        }
    }
    let mut out = Vec::new();
    for (task, initial, seed) in plan {
        let demo = demonstrate(scene, task, initial, seed).unwrap();
        let csv = demo
            .motive_csv(scene, &RecordingStyle::plain(scene, "t"), &NoiseParams::default())
            .unwrap();
        let recording = Recording::parse(scene, csv.as_bytes(), &ReadParams::default()).unwrap();
        out.extend(extract(scene, &recording, &ExtractParams::default()).unwrap().segments);
    }
    out
}

fn pooled(reports: &[BranchReport], set: &str) -> (f64, f64) {
    let of: Vec<&BranchReport> = reports.iter().filter(|r| r.feature_set == set).collect();
    let folds: usize = of.iter().map(|r| r.folds.len()).sum();
    let reproduced: usize = of.iter().map(|r| r.folds.iter().filter(|f| f.reproduced).count()).sum();
    let steps: usize = of.iter().map(|r| r.folds.iter().map(|f| f.steps).sum::<usize>()).sum();
    let matching: usize = of
        .iter()
        .map(|r| r.folds.iter().map(|f| f.matching_decisions).sum::<usize>())
        .sum();
    (reproduced as f64 / folds as f64, matching as f64 / steps as f64)
}

#[test]
fn learned_branches_reproduce_most_held_out_segments() {
    let scene = Scene::lab();
    let segments = segments(&scene);
    let options = PathOptions::default();
    let mut branches = 0;
    for m in MacroAction::ALL {
        let paths = BranchPath::from_segments(m, &segments, options).unwrap();
        branches += usize::from(paths.len() >= 2);
    }
    assert!(branches >= 4, "only {branches} branches with two segments or more");

    let sets = [FeatureSet::Indicators, FeatureSet::euclidean(&scene).unwrap()];
    let params = LearnParams::default();
    let reports = cross_validate(&segments, &sets, options, &params).unwrap();
    assert_eq!(reports.len(), 2 * branches);

    let (reproduced, decisions) = pooled(&reports, "euclidean");
    assert!(
        reproduced >= 0.6,
        "euclidean: {reproduced} of held-out segments reproduced"
    );
    assert!(
        decisions >= 0.85,
        "euclidean: {decisions} of held-out decisions matched"
    );
    for r in reports.iter().filter(|r| r.feature_set == "euclidean") {
        assert_eq!(r.coverage.finished, r.coverage.can_finish, "{}", r.branch_name);
        assert_eq!(r.coverage.step_cap, 0);
    }
    // on this data (0.74 against 0.44 when written) the distances beat the baseline, as
    // in the thesis's figure 5.1
    let (baseline, _) = pooled(&reports, "none");
    assert!(reproduced > baseline, "euclidean {reproduced}, none {baseline}");
    // the baseline is blocked in states it was never shown
    let blocked_baseline: usize = reports
        .iter()
        .filter(|r| r.feature_set == "none")
        .map(|r| r.coverage.can_finish - r.coverage.finished)
        .sum();
    assert!(blocked_baseline > 0);

    // the policy with the default horizon to go is already the stationary one
    let euclidean = &sets[1];
    for m in MacroAction::ALL {
        let paths = BranchPath::from_segments(m, &segments, options).unwrap();
        if paths.is_empty() {
            continue;
        }
        let learned = learn(m, euclidean, &paths, &params).unwrap();
        let longer = LearnParams {
            horizon: 4 * params.horizon,
            ..params.clone()
        };
        let far = LearnedBranch::from_weights(m, euclidean, learned.theta(), &longer).unwrap();
        assert_eq!(learned.policy(), far.policy(), "{m}");
    }

    // the same input gives the same report
    let again = cross_validate(&segments, &sets, options, &params).unwrap();
    assert_eq!(
        serde_json::to_string(&reports).unwrap(),
        serde_json::to_string(&again).unwrap()
    );
}

#[test]
fn the_demonstrator_keeps_to_the_surfaces_the_scene_allows() {
    let scene = Scene::lab();
    let segments = segments(&scene);
    let options = PathOptions::default();
    let sets = [FeatureSet::euclidean(&scene).unwrap()];
    let params = LearnParams::default();
    // every segment is a path of its branch in the lab's models (no plate on the small
    // shelf), and their reports differ from the scene-free ones only for the plates
    let free = cross_validate(&segments, &sets, options, &params).unwrap();
    let lab = cross_validate_scene(&scene, &segments, &sets, options, &params).unwrap();
    assert_eq!(free.len(), lab.len());
    let mut plate_branches = 0;
    for (f, l) in free.iter().zip(&lab) {
        assert_eq!((f.branch, f.segments), (l.branch, l.segments));
        let model = BranchModel::for_scene(l.branch, &scene).unwrap();
        for p in model.paths(&segments, options).unwrap() {
            assert!(p.states().iter().all(|s| model.admits(s)), "{}", l.branch_name);
        }
        if l.branch.kind() == ObjectKind::Plate {
            plate_branches += 1;
            // no plate on the small shelf: 5 placements of four plates on the table and the
            // big shelf, 4 of three with one held, in each of the 4 zones
            assert_eq!(l.coverage.states, 4 * (5 + 4), "{}", l.branch_name);
        } else {
            assert_eq!(
                serde_json::to_string(f).unwrap(),
                serde_json::to_string(l).unwrap(),
                "{}",
                l.branch_name
            );
        }
        assert_eq!(l.coverage.finished, l.coverage.can_finish, "{}", l.branch_name);
    }
    assert!(plate_branches > 0);
    // H22 learned in the lab never releases a plate on the small shelf
    let h22 = MacroAction::PlateTableToShelves;
    let model = BranchModel::for_scene(h22, &scene).unwrap();
    let paths = model.paths(&segments, options).unwrap();
    let learned = model.learn(&sets[0], &paths, &params).unwrap();
    for s in model.states().iter().filter(|s| model.admits(s)) {
        let run = learned.run(s, params.max_run_steps).unwrap();
        if run.finished() {
            assert_eq!(run.states.last().unwrap().zone(), Zone::BigShelf, "{s}");
        }
    }
}
