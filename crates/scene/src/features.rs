//! Rasterisation of the scene and the 25 feature maps of thesis §4.2.1.
//!
//! For each of six physical attributes — table, chairs, small shelf, big shelf, walls and
//! free floor — four maps (Ziebart et al. 2009, Kitani et al. 2012): the *presence* (the
//! fraction of the cell the attribute covers, by 8 × 8 supersampling) and three *proximity*
//! maps `exp(−d²/σ²)` with σ² = 3, 5 and 10 (cells²), `d` being the Euclidean distance in
//! cells from the cell's centre to the nearest cell the attribute covers at least half of
//! (exact distance transform). Then one constant map. 6 · 4 + 1 = 25. Everything comes from
//! the scene's geometry, never from demonstrations.
//!
//! The thesis calls σ² "variance" and gives no formula. Read as the variance of a Gaussian,
//! the maps would be `exp(−d²/(2σ²))`; the form here, `exp(−d²/σ²)`, is that Gaussian at
//! variance σ²/2 (1.5, 2.5 and 5 cells²), narrower by a factor √2. Every H3 figure of
//! `docs/experiments/` is of this form.
//!
//! # Sign convention
//!
//! Every map is normalised to `[−1, 0]` by `f = −(m − min m)/(max m − min m)` over the grid
//! (a map that is constant over the grid becomes 0 everywhere); the constant map is −1. So a
//! feature is −1 where its attribute is most present or nearest and 0 where it is absent or
//! farthest. With weights θ ≥ 0 (as hirl-nav learns them) the reward `r = θᵀf` is ≤ 0 in
//! every cell and the cost `c = −r = θᵀ(−f) ≥ 0` grows with presence and proximity; the
//! weight of the constant map is a cost per step. Dijkstra over `c` is then valid.

use crate::error::SceneError;
use crate::grid::{Cell, Grid};
use crate::scene::{FurnitureKind, Scene};
use hirl_mdp::StateId;
use serde::{Deserialize, Serialize};

/// A physical attribute of the scene with its own four feature maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Attribute {
    /// The table's footprint.
    Table,
    /// The chairs' footprints.
    Chairs,
    /// The small shelf's footprint.
    SmallShelf,
    /// The big shelf's footprint.
    BigShelf,
    /// The walls (a band of the wall thickness along the room's edge).
    Walls,
    /// The floor not covered by walls or furniture.
    FreeFloor,
}

impl Attribute {
    /// The six attributes, in feature order.
    pub const ALL: [Attribute; 6] = [
        Attribute::Table,
        Attribute::Chairs,
        Attribute::SmallShelf,
        Attribute::BigShelf,
        Attribute::Walls,
        Attribute::FreeFloor,
    ];

    /// The lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Attribute::Table => "table",
            Attribute::Chairs => "chairs",
            Attribute::SmallShelf => "small_shelf",
            Attribute::BigShelf => "big_shelf",
            Attribute::Walls => "walls",
            Attribute::FreeFloor => "free_floor",
        }
    }

    fn of_furniture(kind: FurnitureKind) -> Attribute {
        match kind {
            FurnitureKind::Table => Attribute::Table,
            FurnitureKind::Chair => Attribute::Chairs,
            FurnitureKind::SmallShelf => Attribute::SmallShelf,
            FurnitureKind::BigShelf => Attribute::BigShelf,
        }
    }
}

/// The variances of the three proximity maps, in cells².
pub const SIGMA2: [f64; 3] = [3.0, 5.0, 10.0];

/// Supersamples per cell side.
const SUPERSAMPLE: usize = 8;

/// The scene on its grid: the fraction of every cell each attribute covers.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    grid: Grid,
    coverage: Vec<Vec<f64>>,
}

impl Raster {
    /// Rasterises the scene's walls and furniture on its grid, by 8 × 8 supersampling of
    /// every cell.
    ///
    /// Complexity: `O(cells · 64 · furniture)`.
    pub fn new(scene: &Scene) -> Raster {
        let grid = *scene.grid();
        let (w, d) = scene.size();
        let t = scene.wall_thickness();
        let n = grid.n_cells();
        let mut coverage = vec![vec![0.0; n]; Attribute::ALL.len()];
        let step = grid.cell_size() / SUPERSAMPLE as f64;
        let weight = 1.0 / (SUPERSAMPLE * SUPERSAMPLE) as f64;
        for cell in grid.cells() {
            let id = grid.id(cell).index();
            let x0 = f64::from(cell.ix) * grid.cell_size();
            let y0 = f64::from(cell.iy) * grid.cell_size();
            for sy in 0..SUPERSAMPLE {
                for sx in 0..SUPERSAMPLE {
                    let p = crate::geometry::Point::new(x0 + (sx as f64 + 0.5) * step, y0 + (sy as f64 + 0.5) * step);
                    let mut covered = false;
                    if p.x < t || p.y < t || p.x > w - t || p.y > d - t {
                        coverage[Attribute::Walls as usize][id] += weight;
                        covered = true;
                    }
                    let mut hit = [false; 4];
                    for f in scene.furniture() {
                        if f.footprint().contains(p) {
                            hit[Attribute::of_furniture(f.kind()) as usize] = true;
                        }
                    }
                    for (a, h) in hit.iter().enumerate() {
                        if *h {
                            coverage[a][id] += weight;
                            covered = true;
                        }
                    }
                    if !covered {
                        coverage[Attribute::FreeFloor as usize][id] += weight;
                    }
                }
            }
        }
        Raster { grid, coverage }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The fraction of each cell (in id order) that `attribute` covers.
    pub fn coverage(&self, attribute: Attribute) -> &[f64] {
        &self.coverage[attribute as usize]
    }

    /// Whether at least half the cell is free floor.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.coverage[Attribute::FreeFloor as usize][self.grid.id(cell).index()] >= 0.5
    }
}

/// The 25 feature maps of thesis §4.2.1 as a dense `cells × 25` matrix (row-major: row `s`
/// holds the features of the cell with id `s`), with their names. See the module
/// documentation for the order and the sign convention.
///
/// ```
/// use hirl_scene::{FeatureMaps, Scene};
///
/// let scene = Scene::lab();
/// let f = FeatureMaps::new(&scene);
/// assert_eq!((f.n_cells(), f.n_features()), (10_000, 25));
/// assert_eq!(f.names()[0], "table.presence");
/// assert_eq!(f.names()[24], "constant");
/// assert!(f.matrix().iter().all(|v| (-1.0..=0.0).contains(v)));
/// // a cell in the middle of the table is fully table and next to no wall
/// let c = scene.grid().cell_at(scene.furniture()[0].footprint().center()).unwrap();
/// assert_eq!(f.row(c)[0], -1.0);
/// assert!(f.row(c)[f.index("walls.presence").unwrap()] == 0.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureMaps {
    grid: Grid,
    names: Vec<String>,
    values: Vec<f64>,
}

impl FeatureMaps {
    /// Number of features, 25.
    pub const N_FEATURES: usize = 25;

    /// Computes the 25 maps of a scene.
    ///
    /// Complexity: the rasterisation, then `O(cells)` per map (linear-time distance
    /// transform, Felzenszwalb & Huttenlocher 2012).
    pub fn new(scene: &Scene) -> FeatureMaps {
        FeatureMaps::from_raster(&Raster::new(scene))
    }

    /// The 25 maps of a rasterised scene.
    pub fn from_raster(raster: &Raster) -> FeatureMaps {
        let grid = raster.grid;
        let n = grid.n_cells();
        let mut names = Vec::with_capacity(Self::N_FEATURES);
        let mut maps: Vec<Vec<f64>> = Vec::with_capacity(Self::N_FEATURES);
        for a in Attribute::ALL {
            let cov = raster.coverage(a);
            names.push(format!("{}.presence", a.name()));
            maps.push(normalise(cov));
            let mask: Vec<bool> = cov.iter().map(|c| *c >= 0.5).collect();
            let d2 = squared_distance_transform(&mask, grid.nx(), grid.ny());
            for s2 in SIGMA2 {
                names.push(format!("{}.proximity_s2_{}", a.name(), s2 as u32));
                let raw: Vec<f64> = d2.iter().map(|d| (-d / s2).exp()).collect();
                maps.push(normalise(&raw));
            }
        }
        names.push("constant".to_owned());
        maps.push(vec![-1.0; n]);
        let k = maps.len();
        let mut values = vec![0.0; n * k];
        for (j, m) in maps.iter().enumerate() {
            for (s, v) in m.iter().enumerate() {
                values[s * k + j] = *v;
            }
        }
        FeatureMaps { grid, names, values }
    }

    /// The grid the maps live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Number of cells (rows of the matrix).
    pub fn n_cells(&self) -> usize {
        self.grid.n_cells()
    }

    /// Number of features (columns), 25.
    pub fn n_features(&self) -> usize {
        self.names.len()
    }

    /// The feature names, in column order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column of a feature name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The dense `cells × 25` matrix, row-major, rows in cell-id order.
    pub fn matrix(&self) -> &[f64] {
        &self.values
    }

    /// The features of a cell.
    pub fn row(&self, cell: Cell) -> &[f64] {
        self.row_of(self.grid.id(cell))
    }

    /// The features of the cell with id `id`.
    ///
    /// # Panics
    /// If `id` is not a cell of the grid.
    pub fn row_of(&self, id: StateId) -> &[f64] {
        let k = self.n_features();
        &self.values[id.index() * k..(id.index() + 1) * k]
    }

    /// One map, in cell-id order.
    ///
    /// # Panics
    /// If `feature ≥ 25`.
    pub fn map(&self, feature: usize) -> Vec<f64> {
        let k = self.n_features();
        assert!(feature < k, "feature {feature} of {k}");
        self.values.iter().skip(feature).step_by(k).copied().collect()
    }

    /// The linear reward `θᵀf` of every cell, in cell-id order.
    ///
    /// # Errors
    /// [`SceneError::WeightCount`] unless there is one weight per feature.
    pub fn linear(&self, weights: &[f64]) -> Result<Vec<f64>, SceneError> {
        let k = self.n_features();
        if weights.len() != k {
            return Err(SceneError::WeightCount {
                expected: k,
                found: weights.len(),
            });
        }
        Ok(self
            .values
            .chunks_exact(k)
            .map(|row| row.iter().zip(weights).map(|(f, w)| f * w).sum())
            .collect())
    }
}

/// `−(m − min)/(max − min)`, or 0 everywhere for a constant map.
fn normalise(m: &[f64]) -> Vec<f64> {
    let (lo, hi) = m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if hi - lo <= 1e-12 || !(hi - lo).is_finite() {
        return vec![0.0; m.len()];
    }
    m.iter().map(|v| (-(v - lo) / (hi - lo)).clamp(-1.0, 0.0)).collect()
}

/// Squared Euclidean distance (in cells²) from every cell to the nearest `true` cell, exact,
/// by two passes of the one-dimensional lower-envelope transform (Felzenszwalb &
/// Huttenlocher). Without any `true` cell every distance is `f64::INFINITY`.
pub fn squared_distance_transform(mask: &[bool], nx: usize, ny: usize) -> Vec<f64> {
    const FAR: f64 = 1e20;
    if !mask.iter().any(|b| *b) {
        return vec![f64::INFINITY; mask.len()];
    }
    let mut g: Vec<f64> = mask.iter().map(|b| if *b { 0.0 } else { FAR }).collect();
    let mut buf_in = vec![0.0; nx.max(ny)];
    let mut buf_out = vec![0.0; nx.max(ny)];
    // along x, row by row
    for y in 0..ny {
        buf_in[..nx].copy_from_slice(&g[y * nx..(y + 1) * nx]);
        transform_1d(&buf_in[..nx], &mut buf_out[..nx]);
        g[y * nx..(y + 1) * nx].copy_from_slice(&buf_out[..nx]);
    }
    // along y, column by column
    for x in 0..nx {
        for y in 0..ny {
            buf_in[y] = g[y * nx + x];
        }
        transform_1d(&buf_in[..ny], &mut buf_out[..ny]);
        for y in 0..ny {
            g[y * nx + x] = buf_out[y];
        }
    }
    g
}

/// `out[q] = min_p (q − p)² + f[p]`: the lower envelope of parabolas rooted at every `p`.
fn transform_1d(f: &[f64], out: &mut [f64]) {
    let n = f.len();
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    // abscissa where the parabola of q overtakes that of p (p < q)
    let cross = |q: usize, p: usize| ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
    for q in 1..n {
        let mut s = cross(q, v[k]);
        // z[0] is −∞, so the loop stops at k = 0 at the latest
        while s <= z[k] {
            k -= 1;
            s = cross(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let d = q as f64 - p as f64;
        *o = d * d + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(mask: &[bool], nx: usize, ny: usize) -> Vec<f64> {
        (0..nx * ny)
            .map(|i| {
                let (x, y) = ((i % nx) as f64, (i / nx) as f64);
                mask.iter()
                    .enumerate()
                    .filter(|(_, b)| **b)
                    .map(|(j, _)| ((j % nx) as f64 - x).powi(2) + ((j / nx) as f64 - y).powi(2))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    #[test]
    fn the_distance_transform_is_exact() {
        let (nx, ny) = (13, 9);
        let mut seed = 7u64;
        for density in [1, 3, 10, 40] {
            let mask: Vec<bool> = (0..nx * ny)
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    seed % 100 < density
                })
                .collect();
            if !mask.iter().any(|b| *b) {
                continue;
            }
            assert_eq!(squared_distance_transform(&mask, nx, ny), brute_force(&mask, nx, ny));
        }
        let one = {
            let mut m = vec![false; nx * ny];
            m[nx * ny - 1] = true;
            m
        };
        assert_eq!(squared_distance_transform(&one, nx, ny), brute_force(&one, nx, ny));
        assert!(
            squared_distance_transform(&[false; 4], 2, 2)
                .iter()
                .all(|d| d.is_infinite())
        );
    }

    #[test]
    fn the_lab_has_25_maps_in_range_each_spanning_it() {
        let scene = Scene::lab();
        let f = FeatureMaps::new(&scene);
        assert_eq!(f.n_features(), 25);
        assert_eq!(f.matrix().len(), 10_000 * 25);
        for j in 0..25 {
            let m = f.map(j);
            let lo = m.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if j == 24 {
                assert_eq!((lo, hi), (-1.0, -1.0));
            } else {
                assert_eq!(lo, -1.0, "{}", f.names()[j]);
                assert_eq!(hi, 0.0, "{}", f.names()[j]);
            }
        }
        let names: std::collections::BTreeSet<&String> = f.names().iter().collect();
        assert_eq!(names.len(), 25);
    }

    #[test]
    fn presence_is_the_covered_fraction_and_partitions_the_floor() {
        let scene = Scene::lab();
        let r = Raster::new(&scene);
        let g = *r.grid();
        // the room is covered exactly once except where chairs touch the table (they do not)
        for cell in g.cells() {
            let id = g.id(cell).index();
            let total: f64 = Attribute::ALL.iter().map(|a| r.coverage(*a)[id]).sum();
            assert!(total >= 1.0 - 1e-9, "{cell:?}: {total}");
        }
        // table area 1.2 × 0.8 m = 0.96 m² = 600 cells of 16 cm²
        let table: f64 = r.coverage(Attribute::Table).iter().sum();
        assert!((table - 600.0).abs() < 1e-6, "{table}");
        let chairs: f64 = r.coverage(Attribute::Chairs).iter().sum();
        assert!((chairs - 2.0 * 0.45 * 0.45 / 0.0016).abs() < 1.0, "{chairs}");
        assert!(!r.is_free(Cell::new(0, 50)));
        assert!(r.is_free(g.cell_at(scene.way_point(crate::Zone::Away)).unwrap()));
    }

    #[test]
    fn proximity_decays_with_distance_and_variance() {
        let scene = Scene::lab();
        let f = FeatureMaps::new(&scene);
        let g = scene.grid();
        let near = g.cell_at(crate::geometry::Point::new(1.9, 2.5)).unwrap(); // 10 cm from the table
        let far = g.cell_at(crate::geometry::Point::new(1.5, 2.5)).unwrap();
        let j3 = f.index("table.proximity_s2_3").unwrap();
        let j10 = f.index("table.proximity_s2_10").unwrap();
        assert!(f.row(near)[j3] < f.row(far)[j3]);
        assert!(
            f.row(near)[j10] < f.row(near)[j3],
            "wider blur is nearer −1 off the table"
        );
        assert!(f.linear(&[1.0; 25]).unwrap().iter().all(|r| *r <= 0.0));
        assert!(f.linear(&[1.0; 3]).is_err());
    }

    #[test]
    fn the_linear_reward_weighs_every_feature_of_its_cell() {
        let f = FeatureMaps::new(&Scene::lab());
        let weights: Vec<f64> = (0..25).map(|j| 0.5 + 0.25 * j as f64).collect();
        let r = f.linear(&weights).unwrap();
        assert_eq!(r.len(), 10_000);
        for id in [0, 1234, 5050, 9999] {
            let row = f.row_of(StateId::new(id));
            let expected: f64 = (0..25).map(|j| row[j] * (0.5 + 0.25 * j as f64)).sum();
            assert!(
                (r[id] - expected).abs() < 1e-12,
                "cell {id}: {} against {expected}",
                r[id]
            );
        }
        // the constant map's weight alone is a cost of 1 per unit weight in every cell
        let mut constant = vec![0.0; 25];
        constant[24] = 3.0;
        assert!(f.linear(&constant).unwrap().iter().all(|r| *r == -3.0));
    }

    #[test]
    fn maps_are_normalised_to_minus_one_at_their_largest_and_zero_where_flat() {
        assert_eq!(normalise(&[2.0, 3.0, 4.0, 2.5]), [0.0, -0.5, -1.0, -0.25]);
        assert_eq!(normalise(&[-4.0, -2.0, 0.0]), [0.0, -0.5, -1.0]);
        assert_eq!(normalise(&[5.0, 5.0, 5.0]), [0.0; 3], "a flat map");
        assert_eq!(normalise(&[1.0, 1.0 + 1e-13]), [0.0; 2], "flat to within 10⁻¹²");
        assert_eq!(normalise(&[0.0, f64::INFINITY]), [0.0; 2], "an infinite span");
        assert_eq!(
            normalise(&[1.0e308, 1.7e308]),
            [0.0, -1.0],
            "a finite span of huge values"
        );
        // without chairs, the chairs' maps are flat and become 0 everywhere
        let mut r = Raster::new(&Scene::lab());
        r.coverage[Attribute::Chairs as usize].fill(0.0);
        let f = FeatureMaps::from_raster(&r);
        for j in 4..8 {
            assert!(f.map(j).iter().all(|v| *v == 0.0), "{}", f.names()[j]);
        }
    }
}
