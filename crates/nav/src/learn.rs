//! Learning the cost map: goal-conditioned MaxEnt IRL over the 25 feature maps on the
//! computed 8-connected grid, with weights kept `≥ 0` so that every cost is `≥ 0`.
//!
//! # The model
//!
//! States are the cells of the grid ([`hirl_maxent::grid::Grid8`], obstacles from
//! [`Terrain`]), actions the 8 moves. The reward of moving from `s` by `a` into `s'` is
//! `r(s, a) = ℓ(a) · θᵀf(s')` (`ℓ`: 1 or √2 cells, `f ∈ [−1, 0]²⁵`), so that its negative is
//! the step cost `c(s') · ℓ(a)` Dijkstra uses ([`crate::costmap`]): on these deterministic
//! dynamics the most likely path of the MaxEnt model is Dijkstra's. Every demonstration is
//! conditioned on the way point of its destination zone ([`crate::paths::toward`]), terminal
//! for it (Kitani et al. 2012), and padded there up to the horizon. Weights are learned by
//! exponentiated gradient ascent with Kitani's step rule
//! ([`hirl_maxent::ExponentiatedGradient`]) from a positive start, so that they stay `> 0`
//! and every learned cost is `> 0` (the constant map is −1 everywhere).

use crate::costmap::{MOVE_LENGTH, MOVES, Terrain, move_between};
use crate::error::{NavError, Result};
use crate::paths::NavPath;
use hirl_maxent::grid::Grid8;
use hirl_maxent::{Demonstration, ExponentiatedGradient, Features, MaxEntParams, MaxEntProblem, Stopping};
use hirl_mdp::{ActionId, StateId};
use hirl_scene::Cell;

/// Parameters of learning. Checked by [`LearnParams::check`] before any work.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnParams {
    /// Horizon `T` of the MaxEnt recursion: steps at most per path (every path must fit).
    pub horizon: usize,
    /// Every weight at the start (`> 0`).
    pub initial_weight: f64,
    /// First step of the exponentiated gradient.
    pub initial_step: f64,
    /// Updates at most.
    pub max_iterations: usize,
    /// Converged when the projected gradient norm is at most this.
    pub gradient_tolerance: f64,
    /// Converged when an update changes the log-likelihood by at most this, relative.
    pub ll_tolerance: f64,
}

impl Default for LearnParams {
    /// Horizon 200 (twice the longest walk of the lab's recordings), initial weights 0.5,
    /// initial step 0.05, 100 updates, gradient norm 1e-3, relative log-likelihood change
    /// 1e-6.
    fn default() -> Self {
        Self {
            horizon: 200,
            initial_weight: 0.5,
            initial_step: 0.05,
            max_iterations: 100,
            gradient_tolerance: 1e-3,
            ll_tolerance: 1e-6,
        }
    }
}

impl LearnParams {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`NavError::InvalidParameter`] naming the parameter.
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: f64, expected| Err(NavError::InvalidParameter { name, value, expected });
        if self.horizon == 0 {
            return bad("horizon", 0.0, "must be at least 1");
        }
        if !(self.initial_weight.is_finite() && self.initial_weight > 0.0) {
            return bad("initial_weight", self.initial_weight, "must be positive and finite");
        }
        if !(self.initial_step.is_finite() && self.initial_step > 0.0) {
            return bad("initial_step", self.initial_step, "must be positive and finite");
        }
        if self.gradient_tolerance.is_nan() || self.gradient_tolerance < 0.0 {
            return bad("gradient_tolerance", self.gradient_tolerance, "must be >= 0");
        }
        if self.ll_tolerance.is_nan() || self.ll_tolerance < 0.0 {
            return bad("ll_tolerance", self.ll_tolerance, "must be >= 0");
        }
        Ok(())
    }

    fn optimizer(&self) -> ExponentiatedGradient {
        ExponentiatedGradient {
            initial_step: self.initial_step,
            min_step: 1e-10,
            stopping: Stopping {
                max_iterations: self.max_iterations,
                gradient_tolerance: self.gradient_tolerance,
                ll_tolerance: self.ll_tolerance,
            },
        }
    }
}

/// Which features the model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureSet {
    /// The scene's 25 feature maps.
    Scene,
    /// The constant map alone: a uniform cost per cell walked (the obstacles-only baseline).
    Constant,
}

/// The MaxEnt model of a terrain: the computed grid and the step features `ℓ(a) · f(s')`.
#[derive(Debug, Clone)]
pub struct NavMdp {
    grid: Grid8,
    features: Features,
    names: Vec<String>,
}

impl NavMdp {
    /// The grid and step features of `terrain`.
    ///
    /// # Errors
    /// Errors of the MaxEnt crate for a malformed grid (none for a [`Terrain`]).
    ///
    /// # Complexity
    /// O(cells · 8 · K) time and memory (16 MB for the lab's 100 × 100 grid and K = 25).
    pub fn new(terrain: &Terrain, set: FeatureSet) -> Result<NavMdp> {
        let g = terrain.grid();
        let grid = Grid8::new(g.nx(), g.ny())?.with_obstacles(terrain.blocked().to_vec())?;
        let maps = terrain.features();
        let (names, k) = match set {
            FeatureSet::Scene => (maps.names().to_vec(), maps.n_features()),
            FeatureSet::Constant => (vec!["constant".to_owned()], 1),
        };
        let n = g.n_cells();
        let mut data = Vec::with_capacity(n * MOVES.len() * k);
        for s in 0..n {
            for (a, len) in MOVE_LENGTH.iter().enumerate() {
                let next = grid.next(StateId::new(s), ActionId::new(a));
                match set {
                    FeatureSet::Scene => data.extend(maps.row_of(next).iter().map(|f| len * f)),
                    FeatureSet::Constant => data.push(-len),
                }
            }
        }
        let features = Features::state_action(n, MOVES.len(), k, data)?.with_names(names.clone())?;
        Ok(NavMdp { grid, features, names })
    }

    /// The computed grid.
    pub fn grid(&self) -> &Grid8 {
        &self.grid
    }

    /// The step features.
    pub fn features(&self) -> &Features {
        &self.features
    }

    /// The feature names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// A path as a goal-conditioned demonstration (states and moves), its last cell the goal.
    ///
    /// # Errors
    /// [`NavError::Unreachable`] if two consecutive cells are not 8-neighbours;
    /// [`NavError::NoPaths`] for a path of fewer than two cells;
    /// [`NavError::CellOffGrid`] for a cell off the grid.
    pub fn demonstration(&self, cells: &[Cell]) -> Result<Demonstration> {
        if cells.len() < 2 {
            return Err(NavError::NoPaths {
                what: "a path needs at least two cells".to_owned(),
            });
        }
        let w = self.grid.width();
        let h = self.grid.height();
        if let Some(c) = cells.iter().find(|c| usize::from(c.ix) >= w || usize::from(c.iy) >= h) {
            return Err(NavError::CellOffGrid {
                ix: i64::from(c.ix),
                iy: i64::from(c.iy),
                nx: w,
                ny: h,
            });
        }
        let id = |c: Cell| StateId::new(usize::from(c.iy) * w + usize::from(c.ix));
        let mut actions = Vec::with_capacity(cells.len() - 1);
        for p in cells.windows(2) {
            let m = move_between(p[0], p[1]).ok_or(NavError::Unreachable { from: p[0], to: p[1] })?;
            actions.push(ActionId::new(m));
        }
        let states = cells.iter().map(|&c| id(c)).collect();
        let goal = id(cells[cells.len() - 1]);
        Ok(Demonstration::with_actions(states, actions)?.with_goal(goal))
    }

    /// The MaxEnt problem of `paths` (each conditioned on its last cell).
    ///
    /// # Errors
    /// [`NavError::NoPaths`]; [`NavError::PathTooLong`]; errors of the MaxEnt crate.
    pub fn problem<'a>(&'a self, paths: &[Vec<Cell>], horizon: usize) -> Result<MaxEntProblem<'a, Grid8>> {
        if paths.is_empty() {
            return Err(NavError::NoPaths {
                what: "nothing to learn from".to_owned(),
            });
        }
        let mut demos = Vec::with_capacity(paths.len());
        for (i, p) in paths.iter().enumerate() {
            if p.len() > horizon + 1 {
                return Err(NavError::PathTooLong {
                    path: i,
                    steps: p.len() - 1,
                    horizon,
                });
            }
            demos.push(self.demonstration(p)?);
        }
        Ok(MaxEntProblem::new(
            &self.grid,
            &self.features,
            &demos,
            &MaxEntParams::new(horizon),
        )?)
    }
}

/// The outcome of learning.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    /// Feature names.
    pub names: Vec<String>,
    /// The weights, every one `> 0`.
    pub weights: Vec<f64>,
    /// Mean log-likelihood per step of the training paths at the weights.
    pub log_likelihood_per_step: f64,
    /// Paths learned from.
    pub paths: usize,
    /// Steps of those paths.
    pub steps: usize,
    /// Updates tried.
    pub iterations: usize,
    /// Whether a stopping rule was met (not just the iteration limit).
    pub converged: bool,
    /// The projected gradient norm at the weights.
    pub grad_norm: f64,
}

/// The paths conditioned on the way points of their destination zones (see
/// [`crate::paths::toward`]).
///
/// # Errors
/// As [`crate::paths::toward`].
pub fn conditioned(scene: &hirl_scene::Scene, uniform: &crate::CostMap, paths: &[NavPath]) -> Result<Vec<Vec<Cell>>> {
    let mut out = Vec::with_capacity(paths.len());
    for p in paths {
        let goal = crate::paths::way_point_cell(scene, uniform, p.to)?;
        let c = crate::paths::toward(uniform, &p.cells, goal)?;
        if c.len() >= 2 {
            out.push(c);
        }
    }
    Ok(out)
}

/// Learns weights from paths that are already conditioned (each ends at its goal).
///
/// # Arguments
/// - `mdp`: the model ([`NavMdp::new`]) with the features to learn.
/// - `paths`: 8-connected free cells, each at least two, each ending at its goal.
/// - `params`: horizon and optimiser.
///
/// # Returns
/// Weights `> 0` and how the optimisation went.
///
/// # Errors
/// Invalid parameters; [`NavError::NoPaths`]; [`NavError::PathTooLong`]; errors of the
/// MaxEnt crate.
///
/// # Complexity
/// Per update, one evaluation: a backward pass per distinct goal (at most one per way point)
/// and a forward pass per goal, O(T · cells · 8) each.
///
/// Reference: Ziebart et al. 2008 and Kitani et al. 2012 (thesis §4.2.2).
pub fn learn_paths(mdp: &NavMdp, paths: &[Vec<Cell>], params: &LearnParams) -> Result<Learned> {
    params.check()?;
    let problem = mdp.problem(paths, params.horizon)?;
    let theta0 = vec![params.initial_weight; mdp.names().len()];
    let fit = params.optimizer().fit(&problem, &theta0)?;
    let steps: usize = fit.evaluation.demo_steps.iter().sum();
    Ok(Learned {
        names: mdp.names().to_vec(),
        log_likelihood_per_step: fit.evaluation.log_likelihood_per_step(),
        weights: fit.theta,
        paths: paths.len(),
        steps,
        iterations: fit.iterations,
        converged: fit.converged,
        grad_norm: fit.grad_norm,
    })
}

/// Total log-likelihood and steps of conditioned paths under `weights`.
///
/// # Errors
/// As [`NavMdp::problem`]; weights of the wrong length.
pub fn log_likelihood(mdp: &NavMdp, paths: &[Vec<Cell>], weights: &[f64], horizon: usize) -> Result<(f64, usize)> {
    let problem = mdp.problem(paths, horizon)?;
    let e = problem.evaluate(weights)?;
    Ok((e.demo_log_likelihoods.iter().sum(), e.demo_steps.iter().sum()))
}
