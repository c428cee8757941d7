//! Learning and leave-one-out on a few synthetic recordings, read on a coarse (8 cm) grid
//! of the lab so that the test stays short: learned weights and costs are positive, learning
//! raises the likelihood of its paths, the folds and pooled figures are consistent, and a
//! model saved and loaded plans the same paths.

use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_nav::learn::{conditioned, log_likelihood};
use hirl_nav::paths::recording_paths;
use hirl_nav::{FeatureSet, LearnParams, NavMdp, NavModel, NavPath, Terrain, learn_paths, leave_one_out};
use hirl_scene::{Point, Scene, Task};
use proptest::prelude::*;

fn coarse_lab() -> String {
    let text = Scene::lab_ron().replace("cell_size: 0.04", "cell_size: 0.08");
    assert_ne!(text, Scene::lab_ron());
    text
}

/// The walking paths of three task-1 recordings, read on the coarse grid.
fn recordings(scene: &Scene, terrain: &Terrain) -> Vec<Vec<NavPath>> {
    let lab = Scene::lab();
    let uniform = terrain.uniform_cost_map().unwrap();
    (0..3u64)
        .map(|seed| {
            let initial = random_initial(&lab, Task::TableForOne, &mut rng(seed, 9));
            let demo = demonstrate(&lab, Task::TableForOne, initial, seed).unwrap();
            let csv = demo
                .motive_csv(&lab, &RecordingStyle::plain(&lab, "t"), &NoiseParams::default())
                .unwrap();
            recording_paths(scene, terrain, &uniform, csv.as_bytes()).unwrap()
        })
        .collect()
}

fn params() -> LearnParams {
    LearnParams {
        horizon: 80,
        max_iterations: 3,
        ..LearnParams::default()
    }
}

#[test]
fn learning_and_leave_one_out_on_three_recordings() {
    let text = coarse_lab();
    let scene = Scene::from_ron(&text).unwrap();
    let terrain = Terrain::new(&scene);
    assert_eq!(terrain.grid().nx(), 50);
    let recs = recordings(&scene, &terrain);
    assert!(recs.iter().all(|r| !r.is_empty()), "every recording has walks");
    let uniform = terrain.uniform_cost_map().unwrap();
    let all: Vec<NavPath> = recs.iter().flatten().cloned().collect();
    let cond = conditioned(&scene, &uniform, &all).unwrap();
    for p in &cond {
        assert!(p.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
        assert!(p.iter().all(|&c| !terrain.is_blocked(c)));
    }

    let mdp = NavMdp::new(&terrain, FeatureSet::Scene).unwrap();
    let p = params();
    let learned = learn_paths(&mdp, &cond, &p).unwrap();
    assert!(learned.weights.iter().all(|&w| w > 0.0));
    let (ll0, steps) = log_likelihood(&mdp, &cond, &[p.initial_weight; 25], p.horizon).unwrap();
    let (ll1, _) = log_likelihood(&mdp, &cond, &learned.weights, p.horizon).unwrap();
    assert_eq!(steps, learned.steps);
    assert!(ll1 > ll0, "learning raises the likelihood: {ll0} -> {ll1}");
    assert!((ll1 / steps as f64 - learned.log_likelihood_per_step).abs() < 1e-9);
    let map = terrain.cost_map(&learned.weights).unwrap();
    assert!(
        map.costs().iter().zip(map.blocked()).all(|(&c, &b)| b || c > 0.0),
        "every free cell costs more than 0"
    );

    let loo = leave_one_out(&scene, &terrain, &recs, &p).unwrap();
    assert_eq!(loo.folds.len(), 3);
    let n_paths: usize = recs.iter().map(Vec::len).sum();
    assert_eq!(loo.folds.iter().map(|f| f.nav_mhd_m.len()).sum::<usize>(), n_paths);
    for f in &loo.folds {
        assert!(f.weights.iter().all(|&w| w > 0.0) && f.uniform_weight > 0.0);
        assert!(f.nav_nll > 0.0 && f.nav_nll.is_finite() && f.uniform_nll > 0.0);
        assert!(
            f.nav_mhd_m
                .iter()
                .chain(&f.uniform_mhd_m)
                .chain(&f.straight_mhd_m)
                .all(|d| d.is_finite() && *d >= 0.0)
        );
    }
    let mean = |f: fn(&hirl_nav::eval::Fold) -> &Vec<f64>| {
        loo.folds.iter().flat_map(|x| f(x).iter()).sum::<f64>() / n_paths as f64
    };
    assert!((mean(|f| &f.nav_mhd_m) - loo.nav_mhd_m).abs() < 1e-12);
    assert!((mean(|f| &f.straight_mhd_m) - loo.baseline_straight_mhd_m).abs() < 1e-12);
    assert!((mean(|f| &f.uniform_mhd_m) - loo.baseline_uniform_mhd_m).abs() < 1e-12);
    // each fold is both models learned without its recording and scored on its walks
    let constant = NavMdp::new(&terrain, FeatureSet::Constant).unwrap();
    for (i, f) in loo.folds.iter().enumerate() {
        assert_eq!((f.held_out, f.paths), (i, recs[i].len()));
        let train: Vec<NavPath> = recs
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .flat_map(|(_, r)| r.iter().cloned())
            .collect();
        let train = conditioned(&scene, &uniform, &train).unwrap();
        let held = conditioned(&scene, &uniform, &recs[i]).unwrap();
        let nav = learn_paths(&mdp, &train, &p).unwrap();
        let base = learn_paths(&constant, &train, &p).unwrap();
        assert_eq!(f.weights, nav.weights, "fold {i}");
        assert_eq!(f.uniform_weight, base.weights[0], "fold {i}");
        assert_eq!((f.iterations, f.converged), (nav.iterations, nav.converged));
        let (ll, steps) = log_likelihood(&mdp, &held, &nav.weights, p.horizon).unwrap();
        let (ll_u, _) = log_likelihood(&constant, &held, &base.weights, p.horizon).unwrap();
        assert_eq!(f.steps, steps);
        assert!((f.nav_nll + ll / steps as f64).abs() < 1e-12, "fold {i}");
        assert!((f.uniform_nll + ll_u / steps as f64).abs() < 1e-12, "fold {i}");
    }
    // the pooled likelihoods are per step over all held-out steps, not means of the folds
    let steps: usize = loo.folds.iter().map(|f| f.steps).sum();
    let pooled = |f: fn(&hirl_nav::eval::Fold) -> f64| {
        loo.folds.iter().map(|x| f(x) * x.steps as f64).sum::<f64>() / steps as f64
    };
    assert!((pooled(|f| f.nav_nll) - loo.nav_nll).abs() < 1e-12);
    assert!((pooled(|f| f.uniform_nll) - loo.baseline_uniform_nll).abs() < 1e-12);
    // two recordings are enough; fewer with walks, no folds
    assert_eq!(leave_one_out(&scene, &terrain, &recs[..2], &p).unwrap().folds.len(), 2);
    for few in [&recs[..1], &[recs[0].clone(), Vec::new()][..]] {
        assert!(matches!(
            leave_one_out(&scene, &terrain, few, &p),
            Err(hirl_nav::NavError::TooFewRecordings { found: 1 })
        ));
    }
    // the recorded walks keep clear of the furniture; the straight line does not
    assert!(loo.baseline_straight_mhd_m > 0.0);
    let again = leave_one_out(&scene, &terrain, &recs, &p).unwrap();
    assert_eq!(again, loo, "same inputs, same results");

    // a saved model plans what the learned cost map plans
    let model = NavModel::from_learned(&text, &learned, 3, p.horizon).unwrap();
    let back = NavModel::from_ron(&model.to_ron().unwrap()).unwrap();
    let (a, b) = (Point::new(0.9, 2.5), Point::new(3.2, 0.9));
    assert_eq!(back.plan(a, b).unwrap(), hirl_nav::plan::plan(&map, a, b).unwrap());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn models_round_trip_through_their_file(weights in prop::collection::vec(1e-6f64..50.0, 25)) {
        let names = hirl_scene::FeatureMaps::new(&Scene::lab()).names().to_vec();
        let training = hirl_nav::Training {
            recordings: 1, paths: 2, steps: 3, horizon: 4,
            log_likelihood_per_step: -0.5, iterations: 5, converged: false,
        };
        let m = NavModel::new(Scene::lab_ron(), names.clone(), weights.clone(), training).unwrap();
        let back = NavModel::from_ron(&m.to_ron().unwrap()).unwrap();
        prop_assert_eq!(back.weights(), &weights[..]);
        prop_assert_eq!(back.names(), &names[..]);
        prop_assert_eq!(m.names(), &names[..]);
        prop_assert_eq!(back.cost_map(), m.cost_map());
        prop_assert!(back.cost_map().costs().iter().zip(back.cost_map().blocked()).all(|(&c, &b)| b || c > 0.0));
    }
}

#[test]
fn paths_off_the_grid_or_without_cells_are_errors() {
    let scene = Scene::from_ron(&coarse_lab()).unwrap();
    let terrain = Terrain::new(&scene);
    let (nx, ny) = (terrain.grid().nx(), terrain.grid().ny());
    let mdp = NavMdp::new(&terrain, FeatureSet::Scene).unwrap();
    // (nx + 5, 0) would be read as cell (5, 1) of the next row
    let off = [
        hirl_scene::Cell::new(nx as u16 + 5, 0),
        hirl_scene::Cell::new(nx as u16 + 6, 0),
    ];
    assert_eq!(
        mdp.demonstration(&off).unwrap_err().to_string(),
        format!("cell ({}, 0) is off the {nx}×{ny} grid", nx + 5)
    );
    let uniform = terrain.uniform_cost_map().unwrap();
    let empty = NavPath {
        from: hirl_scene::Zone::Table,
        to: hirl_scene::Zone::BigShelf,
        cells: vec![],
    };
    assert!(conditioned(&scene, &uniform, &[empty]).is_err());
    // a path of horizon + 1 cells fits the horizon; one cell more does not
    let walk: Vec<hirl_scene::Cell> = (20..24).map(|x| hirl_scene::Cell::new(x, 20)).collect();
    assert!(mdp.problem(std::slice::from_ref(&walk), 3).is_ok());
    let e = mdp.problem(&[walk.clone(), walk], 2).err().unwrap();
    assert!(
        matches!(
            e,
            hirl_nav::NavError::PathTooLong {
                path: 0,
                steps: 3,
                horizon: 2
            }
        ),
        "{e}"
    );
}

#[test]
fn learning_parameters_are_checked_and_named() {
    let good = LearnParams::default();
    assert!(good.check().is_ok());
    // tolerances of 0 ask for the whole budget: allowed
    let exact = LearnParams {
        gradient_tolerance: 0.0,
        ll_tolerance: 0.0,
        ..good.clone()
    };
    assert!(exact.check().is_ok());
    // the default with one field changed
    let with = |change: fn(&mut LearnParams)| {
        let mut p = good.clone();
        change(&mut p);
        p
    };
    let cases: [(LearnParams, &str); 10] = [
        (with(|p| p.horizon = 0), "horizon"),
        (with(|p| p.initial_weight = 0.0), "initial_weight"),
        (with(|p| p.initial_weight = f64::INFINITY), "initial_weight"),
        (with(|p| p.initial_step = 0.0), "initial_step"),
        (with(|p| p.initial_step = f64::INFINITY), "initial_step"),
        (with(|p| p.gradient_tolerance = -1e-9), "gradient_tolerance"),
        (with(|p| p.gradient_tolerance = f64::NAN), "gradient_tolerance"),
        (with(|p| p.ll_tolerance = -1e-9), "ll_tolerance"),
        (with(|p| p.ll_tolerance = f64::NAN), "ll_tolerance"),
        (with(|p| p.initial_weight = -1.0), "initial_weight"),
    ];
    let scene = Scene::from_ron(&coarse_lab()).unwrap();
    let terrain = Terrain::new(&scene);
    let mdp = NavMdp::new(&terrain, FeatureSet::Constant).unwrap();
    let path = vec![hirl_scene::Cell::new(20, 20), hirl_scene::Cell::new(21, 20)];
    for (bad, name) in cases {
        let e = bad.check().unwrap_err();
        assert!(
            matches!(e, hirl_nav::NavError::InvalidParameter { name: n, .. } if n == name),
            "{bad:?}: {e}"
        );
        // and learning checks them before any work
        assert_eq!(
            learn_paths(&mdp, std::slice::from_ref(&path), &bad)
                .unwrap_err()
                .to_string(),
            e.to_string()
        );
    }
}
