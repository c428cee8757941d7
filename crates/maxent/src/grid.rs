//! [`Grid8`]: a computed 8-connected grid, and seeded synthetic feature maps
//! ([`blob_features`]) — the problems of this crate's tests, benchmarks and of
//! `cargo xtask experiment maxent-recovery`.
//!
//! The layout is that of the reference benchmark (`../shared/peers/bench_maxent.py`):
//! state `s = row · width + col`; the 8 moves N, NE, E, SE, S, SW, W, NW; a move off the
//! grid, into an obstacle, or from an obstacle stays in place. An *absorbing* cell stays
//! put under every move (the reference goal); a *terminal* cell ends the episode.

use crate::error::{MaxEntError, Result};
use crate::features::Features;
use hirl_mdp::{ActionId, Mdp, MdpError, StateId, Transition, rng_stream};
use rand::RngExt;
use std::collections::VecDeque;

/// `(Δrow, Δcol)` of the 8 actions: N, NE, E, SE, S, SW, W, NW.
pub const MOVES: [(i64, i64); 8] = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)];

/// A `width × height` 8-connected grid computed on the fly (it stores masks, not a
/// transition table).
///
/// # Example
/// ```
/// use hirl_maxent::grid::Grid8;
/// use hirl_mdp::{ActionId, Mdp, StateId, check_model};
///
/// let g = Grid8::new(3, 2)?.with_absorbing(StateId(5))?;
/// assert_eq!(g.next(StateId(0), ActionId(2)), StateId(1)); // east
/// assert_eq!(g.next(StateId(0), ActionId(0)), StateId(0)); // north: off the grid, stays
/// assert_eq!(g.next(StateId(5), ActionId(6)), StateId(5)); // absorbing
/// check_model(&g)?;
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Grid8 {
    width: usize,
    height: usize,
    blocked: Vec<bool>,
    absorbing: Vec<bool>,
    terminal: Vec<bool>,
}

impl Grid8 {
    /// An open grid.
    ///
    /// # Errors
    /// [`MaxEntError::InvalidParameter`] for an empty grid or one of more than `u32::MAX`
    /// cells.
    pub fn new(width: usize, height: usize) -> Result<Self> {
        let n = width.saturating_mul(height);
        if width == 0 || height == 0 || n > u32::MAX as usize {
            return Err(MaxEntError::InvalidParameter {
                name: "grid size",
                value: n as f64,
                expected: "must have between 1 and 2^32 - 1 cells",
            });
        }
        Ok(Self {
            width,
            height,
            blocked: vec![false; n],
            absorbing: vec![false; n],
            terminal: vec![false; n],
        })
    }

    /// Marks obstacles (one flag per cell).
    ///
    /// # Errors
    /// [`MaxEntError::Length`].
    pub fn with_obstacles(mut self, blocked: Vec<bool>) -> Result<Self> {
        if blocked.len() != self.blocked.len() {
            return Err(MaxEntError::Length {
                what: "obstacle mask",
                expected: self.blocked.len(),
                found: blocked.len(),
            });
        }
        self.blocked = blocked;
        Ok(self)
    }

    fn check_cell(&self, field: &'static str, s: StateId) -> Result<()> {
        if s.index() >= self.blocked.len() {
            return Err(MdpError::StateOutOfRangeIn {
                field,
                state: u64::from(s.0),
                n_states: self.blocked.len(),
            }
            .into());
        }
        Ok(())
    }

    /// Makes `s` absorbing: every move stays there.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRangeIn`] (field `absorbing`) for a cell out of range.
    pub fn with_absorbing(mut self, s: StateId) -> Result<Self> {
        self.check_cell("absorbing", s)?;
        self.absorbing[s.index()] = true;
        Ok(self)
    }

    /// Makes `s` terminal: the episode ends there.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRangeIn`] (field `terminal`) for a cell out of range.
    pub fn with_terminal(mut self, s: StateId) -> Result<Self> {
        self.check_cell("terminal", s)?;
        self.terminal[s.index()] = true;
        Ok(self)
    }

    /// Width (columns).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (rows).
    pub fn height(&self) -> usize {
        self.height
    }

    /// `(row, col)` of `s`.
    pub fn cell(&self, s: StateId) -> (usize, usize) {
        (s.index() / self.width, s.index() % self.width)
    }

    /// Whether `s` is an obstacle.
    pub fn is_blocked(&self, s: StateId) -> bool {
        self.blocked[s.index()]
    }

    /// The state that move `a` leads to from `s`.
    ///
    /// # Panics
    /// If `s` or `a` is out of range.
    #[inline]
    pub fn next(&self, s: StateId, a: ActionId) -> StateId {
        let i = s.index();
        if self.blocked[i] || self.absorbing[i] {
            return s;
        }
        let (dr, dc) = MOVES[a.index()];
        let (r, c) = ((i / self.width) as i64 + dr, (i % self.width) as i64 + dc);
        if r < 0 || c < 0 || r >= self.height as i64 || c >= self.width as i64 {
            return s;
        }
        let t = r as usize * self.width + c as usize;
        if self.blocked[t] { s } else { StateId::new(t) }
    }

    /// A shortest path (fewest moves) from `from` to `to` over free cells, by breadth-first
    /// search, or `None` when `to` is unreachable. Ties go to the lowest-numbered move.
    pub fn shortest_path(&self, from: StateId, to: StateId) -> Option<Vec<StateId>> {
        let n = self.blocked.len();
        if from.index() >= n || to.index() >= n {
            return None;
        }
        let mut parent = vec![u32::MAX; n];
        parent[from.index()] = from.0;
        let mut queue = VecDeque::from([from]);
        while let Some(s) = queue.pop_front() {
            if s == to {
                let mut path = vec![to];
                let mut x = to;
                while x != from {
                    x = StateId(parent[x.index()]);
                    path.push(x);
                }
                path.reverse();
                return Some(path);
            }
            if self.terminal[s.index()] {
                continue;
            }
            for a in ActionId::all(8) {
                let t = self.next(s, a);
                if parent[t.index()] == u32::MAX {
                    parent[t.index()] = s.0;
                    queue.push_back(t);
                }
            }
        }
        None
    }
}

impl Mdp for Grid8 {
    fn n_states(&self) -> usize {
        self.blocked.len()
    }
    fn n_actions(&self) -> usize {
        MOVES.len()
    }
    fn is_terminal(&self, s: StateId) -> bool {
        self.terminal[s.index()]
    }
    fn is_available(&self, s: StateId, _a: ActionId) -> bool {
        !self.terminal[s.index()]
    }
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_ {
        (!self.terminal[s.index()])
            .then(|| Transition {
                next: self.next(s, a),
                prob: 1.0,
                reward: 0.0,
                done: false,
            })
            .into_iter()
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        let live: Vec<usize> = (0..self.blocked.len())
            .filter(|&s| !self.terminal[s] && !self.blocked[s])
            .collect();
        let live = if live.is_empty() {
            (0..self.blocked.len()).filter(|&s| !self.terminal[s]).collect()
        } else {
            live
        };
        let p = 1.0 / live.len().max(1) as f64;
        live.into_iter().map(|s| (StateId::new(s), p)).collect()
    }
}

/// Seeded synthetic feature maps in the manner of the reference benchmark: `classes`
/// blob maps from smoothed noise; for each class and each `σ² ∈ sigma2` the feature
/// `−exp(−d²/σ²)` (`d`: Euclidean distance to the nearest cell of the class, so values lie
/// in `[−1, 0]`); then a constant `−1`. `K = classes · |sigma2| + 1`; every value is `≤ 0`.
///
/// Returns the features and the blob masks (`masks[c][s]`), so that a caller can use
/// class 0 as obstacles. Same seed, same maps.
///
/// # Errors
/// [`MaxEntError::InvalidParameter`] for zero classes or a non-positive `σ²`.
///
/// # Complexity
/// O(classes · S · blob cells) for the exact distances.
pub fn blob_features(
    width: usize,
    height: usize,
    classes: usize,
    sigma2: &[f64],
    seed: u64,
) -> Result<(Features, Vec<Vec<bool>>)> {
    if classes == 0 {
        return Err(MaxEntError::InvalidParameter {
            name: "classes",
            value: 0.0,
            expected: "must be at least 1",
        });
    }
    for &s2 in sigma2 {
        crate::error::check_positive("sigma2", s2)?;
    }
    let n = width * height;
    let radius = (width.max(height) / 16).max(1);
    let mut masks = Vec::with_capacity(classes);
    for c in 0..classes {
        let mut rng = rng_stream(seed, c as u64);
        let mut field: Vec<f64> = (0..n).map(|_| rng.random::<f64>() - 0.5).collect();
        for _ in 0..3 {
            field = box_blur(&field, width, height, radius);
        }
        let mut sorted = field.clone();
        sorted.sort_by(f64::total_cmp);
        let quantile = if c == 0 { 0.88 } else { 0.92 };
        let threshold = sorted[((n as f64 * quantile) as usize).min(n - 1)];
        masks.push(field.iter().map(|&v| v > threshold).collect::<Vec<bool>>());
    }
    let k = classes * sigma2.len() + 1;
    let mut data = vec![0.0; n * k];
    for (c, mask) in masks.iter().enumerate() {
        let cells: Vec<(f64, f64)> = (0..n)
            .filter(|&s| mask[s])
            .map(|s| ((s / width) as f64, (s % width) as f64))
            .collect();
        for s in 0..n {
            let (r, col) = ((s / width) as f64, (s % width) as f64);
            let d2 = cells
                .iter()
                .map(|&(a, b)| (a - r) * (a - r) + (b - col) * (b - col))
                .fold(f64::INFINITY, f64::min);
            for (j, &s2) in sigma2.iter().enumerate() {
                data[s * k + c * sigma2.len() + j] = if d2.is_finite() { -(-d2 / s2).exp() } else { 0.0 };
            }
        }
    }
    for s in 0..n {
        data[s * k + k - 1] = -1.0;
    }
    let mut names: Vec<String> = (0..classes)
        .flat_map(|c| sigma2.iter().map(move |s2| format!("class{c}_sigma2_{s2}")))
        .collect();
    names.push("constant".into());
    Ok((Features::state(n, k, data)?.with_names(names)?, masks))
}

/// One pass of a `(2r + 1)²` box filter (edges clamped).
fn box_blur(field: &[f64], width: usize, height: usize, r: usize) -> Vec<f64> {
    let horizontal: Vec<f64> = (0..height * width)
        .map(|s| {
            let (row, col) = (s / width, s % width);
            let (lo, hi) = (col.saturating_sub(r), (col + r).min(width - 1));
            (lo..=hi).map(|c| field[row * width + c]).sum::<f64>() / (hi - lo + 1) as f64
        })
        .collect();
    (0..height * width)
        .map(|s| {
            let (row, col) = (s / width, s % width);
            let (lo, hi) = (row.saturating_sub(r), (row + r).min(height - 1));
            (lo..=hi).map(|q| horizontal[q * width + col]).sum::<f64>() / (hi - lo + 1) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::check_model;

    #[test]
    fn moves_obstacles_and_special_cells() {
        let mut blocked = vec![false; 9];
        blocked[4] = true;
        let g = Grid8::new(3, 3)
            .unwrap()
            .with_obstacles(blocked)
            .unwrap()
            .with_terminal(StateId(8))
            .unwrap();
        check_model(&g).unwrap();
        assert_eq!(g.next(StateId(0), ActionId(3)), StateId(0), "into the obstacle: stays");
        assert_eq!(g.next(StateId(4), ActionId(2)), StateId(4), "from the obstacle: stays");
        assert_eq!(g.next(StateId(1), ActionId(5)), StateId(3), "south-west");
        assert!(g.is_terminal(StateId(8)) && !g.is_available(StateId(8), ActionId(0)));
        let path = g.shortest_path(StateId(0), StateId(8)).unwrap();
        assert_eq!(path.len(), 4, "around the obstacle: {path:?}");
        assert!(Grid8::new(0, 3).is_err());
        assert!(Grid8::new(2, 2).unwrap().with_obstacles(vec![false; 3]).is_err());
    }

    #[test]
    fn cells_sizes_and_out_of_range_cells() {
        let g = Grid8::new(4, 3).unwrap();
        assert_eq!((g.width(), g.height(), g.n_states()), (4, 3, 12));
        assert_eq!(g.cell(StateId(6)), (1, 2));
        assert_eq!(g.cell(StateId(11)), (2, 3));
        for (r, c) in (0..3).flat_map(|r| (0..4).map(move |c| (r, c))) {
            assert_eq!(g.cell(StateId::new(r * 4 + c)), (r, c));
        }
        let err = g.clone().with_absorbing(StateId(12)).unwrap_err();
        assert_eq!(
            err.to_string(),
            "absorbing: state 12 is out of range: the MDP has 12 states"
        );
        let err = g.clone().with_terminal(StateId(40)).unwrap_err();
        assert_eq!(
            err.to_string(),
            "terminal: state 40 is out of range: the MDP has 12 states"
        );
        assert!(
            g.clone()
                .with_absorbing(StateId(11))
                .unwrap()
                .with_terminal(StateId(11))
                .is_ok()
        );
        assert_eq!(g.shortest_path(StateId(12), StateId(0)), None, "from out of range");
        assert_eq!(g.shortest_path(StateId(0), StateId(12)), None, "to out of range");
        assert_eq!(g.shortest_path(StateId(5), StateId(5)), Some(vec![StateId(5)]));
    }

    #[test]
    fn episodes_start_uniformly_on_free_cells_else_on_the_obstacles() {
        // 3 × 2: cell 1 an obstacle, cell 5 terminal
        let g = Grid8::new(3, 2)
            .unwrap()
            .with_obstacles(vec![false, true, false, false, false, false])
            .unwrap()
            .with_terminal(StateId(5))
            .unwrap();
        let expect: Vec<(StateId, f64)> = [0, 2, 3, 4].iter().map(|&s| (StateId(s), 0.25)).collect();
        assert_eq!(g.initial_distribution(), expect);
        // no free cell but the terminal one: the obstacles (never the terminal cell)
        let walled = Grid8::new(3, 1)
            .unwrap()
            .with_obstacles(vec![true, true, false])
            .unwrap()
            .with_terminal(StateId(2))
            .unwrap();
        assert_eq!(
            walled.initial_distribution(),
            vec![(StateId(0), 0.5), (StateId(1), 0.5)]
        );
        check_model(&walled).unwrap();
    }

    #[test]
    fn blob_masks_take_their_quantile_and_features_their_distances() {
        // 12 × 10 = 120 cells: class 0 keeps the cells above its 0.88 quantile (sorted
        // index 105: 14 cells), the others above 0.92 (index 110: 9 cells)
        let (width, height, sigma2) = (12, 10, [3.0, 10.0]);
        let (f, masks) = blob_features(width, height, 3, &sigma2, 5).unwrap();
        let counts: Vec<usize> = masks.iter().map(|m| m.iter().filter(|&&b| b).count()).collect();
        assert_eq!(counts, vec![14, 9, 9]);
        // each feature from the distance to the class's nearest cell, in row and column
        for (r, c) in (0..height).flat_map(|r| (0..width).map(move |c| (r, c))) {
            let row = f.state_row(StateId::new(r * width + c));
            for (class, mask) in masks.iter().enumerate() {
                let d2 = (0..height)
                    .flat_map(|a| (0..width).map(move |b| (a, b)))
                    .filter(|&(a, b)| mask[a * width + b])
                    .map(|(a, b)| (a.abs_diff(r).pow(2) + b.abs_diff(c).pow(2)) as f64)
                    .fold(f64::INFINITY, f64::min);
                for (j, s2) in sigma2.iter().enumerate() {
                    let want = -(-d2 / s2).exp();
                    assert!((row[class * 2 + j] - want).abs() < 1e-15, "({r}, {c}) class {class}");
                }
            }
            assert_eq!(row[6], -1.0);
        }
    }

    #[test]
    fn box_blur_averages_the_window_clamped_at_the_edges() {
        assert_eq!(box_blur(&[0.0, 3.0, 6.0], 3, 1, 1), vec![1.5, 3.0, 4.5], "along a row");
        assert_eq!(
            box_blur(&[0.0, 3.0, 6.0], 1, 3, 1),
            vec![1.5, 3.0, 4.5],
            "down a column"
        );
        let mut spike = vec![0.0; 9];
        spike[4] = 9.0;
        let corner_edge = [2.25, 1.5, 2.25];
        let middle = [1.5, 1.0, 1.5];
        let blurred = box_blur(&spike, 3, 3, 1);
        assert_eq!(blurred, [corner_edge, middle, corner_edge].concat());
        assert_eq!(box_blur(&spike, 3, 3, 0), spike, "radius 0 keeps the field");
        assert!(
            box_blur(&spike, 3, 3, 5).iter().all(|&v| v == 1.0),
            "a window wider than the grid"
        );
    }

    #[test]
    fn blob_features_are_seeded_and_non_positive() {
        let (a, masks) = blob_features(12, 10, 3, &[3.0, 10.0], 7).unwrap();
        let (b, _) = blob_features(12, 10, 3, &[3.0, 10.0], 7).unwrap();
        let (c, _) = blob_features(12, 10, 3, &[3.0, 10.0], 8).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.n_features(), 7);
        assert!(a.is_non_positive());
        assert_eq!(masks.len(), 3);
        // on a blob cell the distance is 0 and the feature -1
        let s = masks[1].iter().position(|&m| m).unwrap();
        assert_eq!(a.state_row(StateId::new(s))[2], -1.0);
    }
}
