//! The three feature sets of H2 (thesis §4.3.5 and figure 5.1): none (one indicator per
//! state), Euclidean distances, and path lengths, each distance set with grasp and release
//! indicators.
//!
//! # The features
//!
//! All three are state-action features `φ(s, a)`, so that one learner serves them all.
//!
//! - [`FeatureSet::Indicators`], the baseline "no features": `φ(s, a) = e_s`, one indicator
//!   per state, whatever the action. The thesis's "no features" bar of figure 5.1 is IRL
//!   without designed features, where "IOC was performed to get reward values for the
//!   states" (§5.1): a free reward per state is exactly that. (A single constant step cost
//!   would be the other reading; it has one weight and no way to prefer one shelf over the
//!   other, so the learned policy would break every tie the same way whatever was shown.
//!   The tabular reward can learn what was shown and nothing about states never shown,
//!   which is the contrast the thesis draws.)
//! - [`FeatureSet::Euclidean`]: for the zone `z` of `s`, the straight-line distances from
//!   the way point of `z` (where the navigation level puts the person in that zone) to the
//!   centres of the table, the big shelf and the small shelf; then `1[a = grasp]` and
//!   `1[a = release]` ("for grasp or release, the state in which it happens is set as 1",
//!   §4.3.5: the indicator is 1 on the state where the grasp or release is taken).
//! - [`FeatureSet::PathLength`]: the same with the lengths of the paths planned from the
//!   way point of `z` to the way points of the table, big shelf and small shelf zones,
//!   supplied by the caller (H3's way-point matrix, Dijkstra over the learned cost map).
//!
//! The **Away** zone has no rigid object and so no distance of its own, but it has a way
//! point (the lab's is at (0.9 m, 0.9 m), in the free bottom-left corner of the room), and the
//! person is put there when away: its row of distances is measured from that way point like
//! every other row. So an away state is as far from each rigid object as that point is,
//! which is the only position the rest of the hierarchy ever gives the person when away. No
//! fourth distance column is added: there is nothing to be near in the away zone.
//!
//! **Normalisation**: each distance set is divided by its largest entry, so that its values
//! lie in `[0, 1]` whatever the unit and the two sets have comparable weights; the
//! indicators are 0 or 1.

use crate::error::{BranchError, Result};
use crate::model::BranchModel;
use hirl_maxent::Features;
use hirl_scene::{BranchAction, Location, Scene, Zone};
use serde::Serialize;

/// The three rigid objects, in the column order of [`ZoneDistances`].
pub const RIGID_OBJECTS: [Location; 3] = Location::SURFACES;

/// A distance, in metres, from the way point of each zone (rows, in [`Zone::ALL`] order) to
/// each rigid object (columns: table, big shelf, small shelf), every entry finite and ≥ 0
/// and at least one above 0.
///
/// # Example
/// ```
/// use hirl_branches::ZoneDistances;
/// use hirl_scene::{Location, Scene, Zone};
///
/// let d = ZoneDistances::euclidean(&Scene::lab())?;
/// // the table's way point stands 0.94 m left of the table's centre
/// assert!((d.get(Zone::Table, Location::Table) - 0.94).abs() < 1e-9);
/// let n = d.normalised();
/// assert!(n.iter().flatten().all(|&x| (0.0..=1.0).contains(&x)));
/// # Ok::<(), hirl_branches::BranchError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneDistances {
    metres: [[f64; 3]; 4],
}

impl ZoneDistances {
    /// Checks and wraps a 4 × 3 table of distances.
    ///
    /// # Errors
    /// [`BranchError::BadDistance`] naming the zone and object of an entry that is negative
    /// or not finite; [`BranchError::ZeroDistances`] if all are 0.
    pub fn new(metres: [[f64; 3]; 4]) -> Result<ZoneDistances> {
        for z in Zone::ALL {
            for (j, to) in RIGID_OBJECTS.into_iter().enumerate() {
                let value = metres[z.index()][j];
                if !(value.is_finite() && value >= 0.0) {
                    return Err(BranchError::BadDistance { zone: z, to, value });
                }
            }
        }
        if metres.iter().flatten().all(|&x| x == 0.0) {
            return Err(BranchError::ZeroDistances);
        }
        Ok(ZoneDistances { metres })
    }

    /// Straight-line distances from each zone's way point to the centre of each rigid
    /// object's footprint in `scene`.
    ///
    /// # Errors
    /// As [`ZoneDistances::new`] (a scene whose way points all sit on the centres).
    pub fn euclidean(scene: &Scene) -> Result<ZoneDistances> {
        let mut metres = [[0.0; 3]; 4];
        for z in Zone::ALL {
            for (j, l) in RIGID_OBJECTS.into_iter().enumerate() {
                metres[z.index()][j] = scene.way_point(z).distance(scene.surface(l).footprint().center());
            }
        }
        ZoneDistances::new(metres)
    }

    /// Path lengths from a 4 × 4 matrix between the way points of the zones (rows and
    /// columns in [`Zone::ALL`] order, as `hirl_nav::WayPointMatrix::length_m`): row `z`
    /// keeps the columns of the table, big shelf and small shelf zones.
    ///
    /// # Errors
    /// [`BranchError::MatrixShape`] unless the matrix is 4 × 4; as [`ZoneDistances::new`]
    /// for the entries kept.
    pub fn from_way_point_lengths(lengths: &[Vec<f64>]) -> Result<ZoneDistances> {
        if lengths.len() != 4 {
            return Err(BranchError::MatrixShape {
                what: "rows".to_owned(),
                found: lengths.len(),
            });
        }
        let mut metres = [[0.0; 3]; 4];
        for (i, row) in lengths.iter().enumerate() {
            if row.len() != 4 {
                return Err(BranchError::MatrixShape {
                    what: format!("row {i}"),
                    found: row.len(),
                });
            }
            for (j, l) in RIGID_OBJECTS.into_iter().enumerate() {
                let zone = l.zone().unwrap_or(Zone::Away);
                metres[i][j] = row[zone.index()];
            }
        }
        ZoneDistances::new(metres)
    }

    /// The distance from the way point of `zone` to `to` (0 for [`Location::Person`]).
    pub fn get(&self, zone: Zone, to: Location) -> f64 {
        match to {
            Location::Person => 0.0,
            l => self.metres[zone.index()][l.index()],
        }
    }

    /// The table in metres.
    pub fn metres(&self) -> &[[f64; 3]; 4] {
        &self.metres
    }

    /// The table divided by its largest entry: every value in `[0, 1]`.
    pub fn normalised(&self) -> [[f64; 3]; 4] {
        let max = self.metres.iter().flatten().fold(0.0f64, |m, &x| m.max(x));
        self.metres.map(|row| row.map(|x| x / max))
    }
}

/// Which features the reward of a branch is linear in (see the [module
/// documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum FeatureSet {
    /// No designed features: one indicator per state.
    Indicators,
    /// Straight-line distances from the zone's way point to the three rigid objects, plus
    /// grasp and release indicators.
    Euclidean(ZoneDistances),
    /// Path lengths from the zone's way point to the way points of the three rigid
    /// objects, plus grasp and release indicators.
    PathLength(ZoneDistances),
}

impl FeatureSet {
    /// The Euclidean feature set of `scene`.
    ///
    /// # Errors
    /// As [`ZoneDistances::euclidean`].
    pub fn euclidean(scene: &Scene) -> Result<FeatureSet> {
        Ok(FeatureSet::Euclidean(ZoneDistances::euclidean(scene)?))
    }

    /// The path-length feature set of a 4 × 4 way-point matrix in metres.
    ///
    /// # Errors
    /// As [`ZoneDistances::from_way_point_lengths`].
    pub fn path_length(lengths: &[Vec<f64>]) -> Result<FeatureSet> {
        Ok(FeatureSet::PathLength(ZoneDistances::from_way_point_lengths(lengths)?))
    }

    /// A short name: `none`, `euclidean`, `path_length`.
    pub fn name(&self) -> &'static str {
        match self {
            FeatureSet::Indicators => "none",
            FeatureSet::Euclidean(_) => "euclidean",
            FeatureSet::PathLength(_) => "path_length",
        }
    }

    /// The name of each feature.
    pub fn feature_names(&self, model: &BranchModel) -> Vec<String> {
        match self {
            FeatureSet::Indicators => model.states().iter().map(|s| format!("state {s}")).collect(),
            FeatureSet::Euclidean(_) | FeatureSet::PathLength(_) => {
                let mut names: Vec<String> = RIGID_OBJECTS
                    .iter()
                    .map(|l| format!("{}_to_{}", self.name(), l.name()))
                    .collect();
                names.push("grasp".to_owned());
                names.push("release".to_owned());
                names
            }
        }
    }

    /// Number of features for `model`: S for the indicators, 5 otherwise.
    pub fn n_features(&self, model: &BranchModel) -> usize {
        match self {
            FeatureSet::Indicators => model.n_states(),
            FeatureSet::Euclidean(_) | FeatureSet::PathLength(_) => 5,
        }
    }

    /// The state-action feature matrix of `model` (`S × 6 × K`).
    ///
    /// # Errors
    /// None in practice ([`hirl_maxent::Features`] checks the table's size and values).
    ///
    /// # Complexity
    /// O(S · 6 · K).
    pub fn features(&self, model: &BranchModel) -> Result<Features> {
        let k = self.n_features(model);
        let n = model.n_states();
        let a_count = BranchAction::ALL.len();
        let mut data = vec![0.0; n * a_count * k];
        for (i, s) in model.states().iter().enumerate() {
            for a in BranchAction::ALL {
                let row = &mut data[(i * a_count + a.index()) * k..][..k];
                match self {
                    FeatureSet::Indicators => row[i] = 1.0,
                    FeatureSet::Euclidean(d) | FeatureSet::PathLength(d) => {
                        let norm = d.normalised();
                        row[..3].copy_from_slice(&norm[s.zone().index()]);
                        row[3] = f64::from(u8::from(a == BranchAction::Grasp));
                        row[4] = f64::from(u8::from(a == BranchAction::Release));
                    }
                }
            }
        }
        Ok(Features::state_action(n, a_count, k, data)?.with_names(self.feature_names(model))?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::{ActionId, StateId};
    use hirl_scene::MacroAction;

    #[test]
    fn distance_features_follow_the_zone_and_the_action() {
        let scene = Scene::lab();
        let model = BranchModel::new(MacroAction::CupTableToShelves).unwrap();
        let set = FeatureSet::euclidean(&scene).unwrap();
        let phi = set.features(&model).unwrap();
        assert_eq!(phi.n_features(), 5);
        let FeatureSet::Euclidean(d) = &set else { unreachable!() };
        let norm = d.normalised();
        for (i, s) in model.states().iter().enumerate() {
            for a in BranchAction::ALL {
                let row = phi.row(StateId::new(i), ActionId::new(a.index()));
                assert_eq!(&row[..3], &norm[s.zone().index()]);
                assert_eq!(row[3], if a == BranchAction::Grasp { 1.0 } else { 0.0 });
                assert_eq!(row[4], if a == BranchAction::Release { 1.0 } else { 0.0 });
            }
        }
        let max = norm.iter().flatten().fold(0.0f64, |m, &x| m.max(x));
        assert_eq!(max, 1.0);
        // the away way point (0.9, 0.9) to the small shelf's centre (3.2, 0.31)
        let away = d.get(Zone::Away, Location::SmallShelf);
        assert!((away - 2.3f64.hypot(0.59)).abs() < 1e-9, "{away}");
    }

    #[test]
    fn indicators_are_one_per_state() {
        let model = BranchModel::new(MacroAction::JugBowlShelvesToTable).unwrap();
        let phi = FeatureSet::Indicators.features(&model).unwrap();
        assert_eq!(phi.n_features(), 36);
        for i in 0..36 {
            for a in 0..6 {
                let row = phi.row(StateId::new(i), ActionId::new(a));
                assert_eq!(row.iter().sum::<f64>(), 1.0);
                assert_eq!(row[i], 1.0);
            }
        }
    }

    #[test]
    fn way_point_lengths_keep_the_columns_of_the_rigid_objects() {
        let m: Vec<Vec<f64>> = (0..4)
            .map(|i| (0..4).map(|j| if i == j { 0.0 } else { (10 * i + j) as f64 }).collect())
            .collect();
        let d = ZoneDistances::from_way_point_lengths(&m).unwrap();
        assert_eq!(d.metres()[3], [30.0, 31.0, 32.0]);
        assert_eq!(d.metres()[1], [10.0, 0.0, 12.0]);
        let short = vec![vec![0.0; 4]; 3];
        assert!(matches!(
            ZoneDistances::from_way_point_lengths(&short),
            Err(BranchError::MatrixShape { found: 3, .. })
        ));
        let mut bad = m.clone();
        bad[2][1] = f64::NAN;
        let e = ZoneDistances::from_way_point_lengths(&bad).unwrap_err();
        assert!(
            matches!(
                e,
                BranchError::BadDistance {
                    zone: Zone::SmallShelf,
                    to: Location::BigShelf,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            ZoneDistances::new([[0.0; 3]; 4]),
            Err(BranchError::ZeroDistances)
        ));
        let mut ragged = m;
        ragged[1].pop();
        assert!(
            ZoneDistances::from_way_point_lengths(&ragged)
                .unwrap_err()
                .to_string()
                .contains("row 1")
        );
    }
}
