//! Evaluation on held-out recordings: leave-one-out over recordings, the mean negative
//! log-likelihood per step of the held-out walking paths and the modified Hausdorff
//! distance between planned and demonstrated paths, beside two baselines.

use crate::costmap::{CostMap, Terrain};
use crate::dijkstra::cheapest_path;
use crate::error::{NavError, Result};
use crate::learn::{FeatureSet, LearnParams, NavMdp, conditioned, learn_paths, log_likelihood};
use crate::paths::{NavPath, straight_line};
use hirl_scene::{Point, Scene};
use rayon::prelude::*;
use serde::Serialize;

/// The modified Hausdorff distance of Dubuisson & Jain (1994) between two point sets:
/// `max(d(A, B), d(B, A))` with `d(A, B) = mean_{a ∈ A} min_{b ∈ B} |a − b|`; 0 if either is
/// empty.
///
/// # Complexity
/// O(|A| · |B|).
///
/// # Example
/// ```
/// use hirl_nav::eval::modified_hausdorff;
/// use hirl_scene::Point;
///
/// let a = [Point::new(0.0, 0.0), Point::new(1.0, 0.0)];
/// let b = [Point::new(0.0, 1.0), Point::new(1.0, 1.0), Point::new(2.0, 1.0)];
/// // from b: 1, 1, √2; from a: 1, 1
/// let expected = (2.0 + 2f64.sqrt()) / 3.0;
/// assert!((modified_hausdorff(&a, &b) - expected).abs() < 1e-12);
/// ```
pub fn modified_hausdorff(a: &[Point], b: &[Point]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let directed = |x: &[Point], y: &[Point]| {
        x.iter()
            .map(|p| y.iter().map(|q| p.distance(*q)).fold(f64::INFINITY, f64::min))
            .sum::<f64>()
            / x.len() as f64
    };
    directed(a, b).max(directed(b, a))
}

/// The results of one fold: the held-out recording against weights learned on the others.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fold {
    /// Index of the held-out recording.
    pub held_out: usize,
    /// Its walking paths.
    pub paths: usize,
    /// Their steps (conditioned on the way points).
    pub steps: usize,
    /// Mean negative log-likelihood per step of the held-out paths, learned cost map.
    pub nav_nll: f64,
    /// The same under the uniform-cost model.
    pub uniform_nll: f64,
    /// Modified Hausdorff distance (metres) of each held-out path to the learned plan.
    pub nav_mhd_m: Vec<f64>,
    /// The same for the straight line.
    pub straight_mhd_m: Vec<f64>,
    /// The same for the shortest path around the obstacles.
    pub uniform_mhd_m: Vec<f64>,
    /// The weights learned without the recording.
    pub weights: Vec<f64>,
    /// The uniform model's weight.
    pub uniform_weight: f64,
    /// Updates of the optimiser.
    pub iterations: usize,
    /// Whether it met a stopping rule.
    pub converged: bool,
}

/// Leave-one-out over recordings: the folds and the pooled figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LooReport {
    /// One per recording with walking paths, in input order.
    pub folds: Vec<Fold>,
    /// Mean over all held-out paths of the modified Hausdorff distance to the learned plan.
    pub nav_mhd_m: f64,
    /// Negative log-likelihood per step over all held-out steps, learned cost map.
    pub nav_nll: f64,
    /// Mean modified Hausdorff distance of the straight line.
    pub baseline_straight_mhd_m: f64,
    /// Mean modified Hausdorff distance of the shortest path with obstacles only.
    pub baseline_uniform_mhd_m: f64,
    /// Negative log-likelihood per step of the uniform-cost MaxEnt model.
    pub baseline_uniform_nll: f64,
}

/// What the planned and baseline paths of held-out walks are compared by.
#[derive(Debug, Clone, PartialEq)]
pub struct PathScores {
    /// Modified Hausdorff distance to the learned plan, metres.
    pub nav: f64,
    /// To the straight line.
    pub straight: f64,
    /// To the shortest path with obstacles only.
    pub uniform: f64,
}

/// The modified Hausdorff distances of a demonstrated path to the path planned on `learned`
/// between its first and last cells, to the straight line, and to the shortest path on
/// `uniform`.
///
/// # Errors
/// As [`cheapest_path`].
pub fn score_path(learned: &CostMap, uniform: &CostMap, path: &NavPath) -> Result<PathScores> {
    let demo = learned.polyline(&path.cells);
    let (_, planned) = cheapest_path(learned, path.start(), path.end())?;
    let (_, shortest) = cheapest_path(uniform, path.start(), path.end())?;
    let line = straight_line(learned, path.start(), path.end());
    Ok(PathScores {
        nav: modified_hausdorff(&demo, &learned.polyline(&planned)),
        straight: modified_hausdorff(&demo, &learned.polyline(&line)),
        uniform: modified_hausdorff(&demo, &learned.polyline(&shortest)),
    })
}

/// Leave-one-out cross-validation over recordings.
///
/// For each recording with walking paths (at least one of two cells or more once conditioned
/// on its way points): learn the 25 weights ([`learn_paths`]) and the
/// uniform model's single weight from the paths of all other recordings; then, on the
/// held-out paths, the negative log-likelihood per step of both models (paths conditioned on
/// their way points, as in learning) and the modified Hausdorff distance between each
/// demonstrated path and the path planned between its first and last cells on the learned
/// cost map, the straight line, and the shortest path around the obstacles. Folds run in
/// parallel; the result does not depend on the number of threads.
///
/// # Arguments
/// - `scene`, `terrain`: the scene and its rasterisation.
/// - `recordings`: the cleaned walking paths of each recording.
/// - `params`: learning parameters, used for every fold.
///
/// # Errors
/// [`NavError::TooFewRecordings`]; errors of learning and planning.
///
/// # Complexity
/// One learning run per fold (see [`learn_paths`]).
pub fn leave_one_out(
    scene: &Scene,
    terrain: &Terrain,
    recordings: &[Vec<NavPath>],
    params: &LearnParams,
) -> Result<LooReport> {
    params.check()?;
    let uniform = terrain.uniform_cost_map()?;
    let cond: Vec<Vec<Vec<hirl_scene::Cell>>> = recordings
        .iter()
        .map(|r| conditioned(scene, &uniform, r))
        .collect::<Result<_>>()?;
    // a recording is a fold when it has a walk to learn from once conditioned on its way
    // points (a walk that starts on its goal's way point leaves none)
    let with_paths: Vec<usize> = (0..recordings.len()).filter(|&i| !cond[i].is_empty()).collect();
    if with_paths.len() < 2 {
        return Err(NavError::TooFewRecordings {
            found: with_paths.len(),
        });
    }
    let mdp = NavMdp::new(terrain, FeatureSet::Scene)?;
    let constant = NavMdp::new(terrain, FeatureSet::Constant)?;
    let folds: Vec<Fold> = with_paths
        .par_iter()
        .map(|&held| -> Result<Fold> {
            let train: Vec<Vec<hirl_scene::Cell>> = (0..recordings.len())
                .filter(|&i| i != held)
                .flat_map(|i| cond[i].iter().cloned())
                .collect();
            let learned = learn_paths(&mdp, &train, params)?;
            let base = learn_paths(&constant, &train, params)?;
            let test = &cond[held];
            let (ll, steps) = log_likelihood(&mdp, test, &learned.weights, params.horizon)?;
            let (ll_u, _) = log_likelihood(&constant, test, &base.weights, params.horizon)?;
            let map = terrain.cost_map(&learned.weights)?;
            let mut scores = Vec::with_capacity(recordings[held].len());
            for p in &recordings[held] {
                scores.push(score_path(&map, &uniform, p)?);
            }
            Ok(Fold {
                held_out: held,
                paths: recordings[held].len(),
                steps,
                nav_nll: -ll / steps.max(1) as f64,
                uniform_nll: -ll_u / steps.max(1) as f64,
                nav_mhd_m: scores.iter().map(|s| s.nav).collect(),
                straight_mhd_m: scores.iter().map(|s| s.straight).collect(),
                uniform_mhd_m: scores.iter().map(|s| s.uniform).collect(),
                weights: learned.weights,
                uniform_weight: base.weights[0],
                iterations: learned.iterations,
                converged: learned.converged,
            })
        })
        .collect::<Result<_>>()?;
    let mean = |f: fn(&Fold) -> &Vec<f64>| {
        let all: Vec<f64> = folds.iter().flat_map(|x| f(x).iter().copied()).collect();
        all.iter().sum::<f64>() / all.len().max(1) as f64
    };
    let steps: usize = folds.iter().map(|f| f.steps).sum();
    let pooled = |f: fn(&Fold) -> f64| folds.iter().map(|x| f(x) * x.steps as f64).sum::<f64>() / steps.max(1) as f64;
    Ok(LooReport {
        nav_mhd_m: mean(|f| &f.nav_mhd_m),
        nav_nll: pooled(|f| f.nav_nll),
        baseline_straight_mhd_m: mean(|f| &f.straight_mhd_m),
        baseline_uniform_mhd_m: mean(|f| &f.uniform_mhd_m),
        baseline_uniform_nll: pooled(|f| f.uniform_nll),
        folds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distance_to_an_empty_set_is_zero_either_way() {
        let a = [Point::new(0.0, 0.0), Point::new(3.0, 4.0)];
        assert_eq!(modified_hausdorff(&a, &[]), 0.0);
        assert_eq!(modified_hausdorff(&[], &a), 0.0);
        assert_eq!(modified_hausdorff(&[], &[]), 0.0);
        // one point against two: from it 0 (its nearest), from them (0 + 5) / 2
        assert_eq!(modified_hausdorff(&a[..1], &a), 2.5);
        assert_eq!(modified_hausdorff(&a, &a[..1]), 2.5);
    }
}
