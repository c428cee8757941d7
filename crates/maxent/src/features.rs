//! [`Features`]: the dense feature matrix of a linear reward, and [`Reward`].

use crate::error::{MaxEntError, Result};
use hirl_mdp::{ActionId, StateId};

/// What a feature row describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureKind {
    /// One row per state: `r(s) = θᵀφ(s)`, the same for every action of `s`.
    State,
    /// One row per state and action: `r(s, a) = θᵀφ(s, a)`.
    StateAction,
}

/// A dense feature matrix: `S × K` ([`FeatureKind::State`]) or `S·A × K`
/// ([`FeatureKind::StateAction`], row `s · A + a`), every value finite.
///
/// The reward of weights `θ` is `r = Φθ`. Rows of terminal states (and of unavailable
/// actions) are never used: a terminal state takes no action and earns nothing.
///
/// # Example
/// ```
/// use hirl_maxent::Features;
/// use hirl_mdp::StateId;
///
/// // two states, two features: a constant step cost and a "bad cell" indicator
/// let phi = Features::state(2, 2, vec![-1.0, 0.0, -1.0, -1.0])?;
/// let r = phi.rewards(&[1.0, 2.5])?;
/// assert!((r.state(StateId(1)) + 3.5).abs() < 1e-12);
/// assert!(phi.is_non_positive());
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    kind: FeatureKind,
    n_states: usize,
    n_actions: usize,
    n_features: usize,
    data: Vec<f64>,
    names: Vec<String>,
}

impl Features {
    /// State features from a row-major `n_states × n_features` table.
    ///
    /// # Errors
    /// [`MaxEntError::NoFeatures`], [`MaxEntError::Length`],
    /// [`MaxEntError::NonFiniteFeature`].
    pub fn state(n_states: usize, n_features: usize, data: Vec<f64>) -> Result<Self> {
        Self::build(FeatureKind::State, n_states, 1, n_features, data)
    }

    /// State-action features from a row-major `(n_states · n_actions) × n_features` table,
    /// row `s · n_actions + a`.
    ///
    /// # Errors
    /// As [`Features::state`].
    pub fn state_action(n_states: usize, n_actions: usize, n_features: usize, data: Vec<f64>) -> Result<Self> {
        Self::build(FeatureKind::StateAction, n_states, n_actions, n_features, data)
    }

    /// State features from one row per state.
    ///
    /// # Errors
    /// As [`Features::state`]; rows of unequal length give [`MaxEntError::Length`].
    pub fn from_state_rows(rows: &[Vec<f64>]) -> Result<Self> {
        let k = rows.first().map_or(0, Vec::len);
        let mut data = Vec::with_capacity(rows.len() * k);
        for row in rows {
            if row.len() != k {
                return Err(MaxEntError::Length {
                    what: "feature row",
                    expected: k,
                    found: row.len(),
                });
            }
            data.extend_from_slice(row);
        }
        Self::state(rows.len(), k, data)
    }

    fn build(kind: FeatureKind, n_states: usize, n_actions: usize, n_features: usize, data: Vec<f64>) -> Result<Self> {
        let rows = n_states * n_actions;
        if rows == 0 || n_features == 0 {
            return Err(MaxEntError::NoFeatures {
                rows,
                features: n_features,
            });
        }
        if data.len() != rows * n_features {
            return Err(MaxEntError::Length {
                what: "feature table",
                expected: rows * n_features,
                found: data.len(),
            });
        }
        if let Some(i) = data.iter().position(|x| !x.is_finite()) {
            let row = i / n_features;
            return Err(MaxEntError::NonFiniteFeature {
                state: StateId::new(row / n_actions),
                action: (kind == FeatureKind::StateAction).then(|| ActionId::new(row % n_actions)),
                feature: i % n_features,
                value: data[i],
            });
        }
        Ok(Self {
            kind,
            n_states,
            n_actions,
            n_features,
            data,
            names: (0..n_features).map(|k| format!("f{k}")).collect(),
        })
    }

    /// Names the features (`f0, f1, …` until named).
    ///
    /// # Errors
    /// [`MaxEntError::FeatureNames`] when the count differs from the number of features.
    pub fn with_names(mut self, names: Vec<String>) -> Result<Self> {
        if names.len() != self.n_features {
            return Err(MaxEntError::FeatureNames {
                expected: self.n_features,
                found: names.len(),
            });
        }
        self.names = names;
        Ok(self)
    }

    /// What a row describes.
    pub fn kind(&self) -> FeatureKind {
        self.kind
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions of a state-action matrix; `None` for state features.
    pub fn n_actions(&self) -> Option<usize> {
        (self.kind == FeatureKind::StateAction).then_some(self.n_actions)
    }

    /// Number of features `K`.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// The feature names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The row of `(s, a)`; for state features the row of `s` whatever `a`.
    ///
    /// # Panics
    /// If `s` or `a` is out of range.
    #[inline]
    pub fn row(&self, s: StateId, a: ActionId) -> &[f64] {
        let r = match self.kind {
            FeatureKind::State => s.index(),
            FeatureKind::StateAction => s.index() * self.n_actions + a.index(),
        };
        &self.data[r * self.n_features..(r + 1) * self.n_features]
    }

    /// The row of state `s` (state features), or of `(s, action 0)`.
    ///
    /// # Panics
    /// If `s` is out of range.
    #[inline]
    pub fn state_row(&self, s: StateId) -> &[f64] {
        self.row(s, ActionId(0))
    }

    /// The whole row-major table.
    pub fn table(&self) -> &[f64] {
        &self.data
    }

    /// Whether every feature value is `<= 0`, so that weights `>= 0` give rewards `<= 0`
    /// (the sign constraint of [`crate::ExponentiatedGradient`] and of Dijkstra over the
    /// cost map `-r`).
    pub fn is_non_positive(&self) -> bool {
        self.data.iter().all(|&x| x <= 0.0)
    }

    /// Checks a weight vector: one finite weight per feature.
    ///
    /// # Errors
    /// [`MaxEntError::WeightsLength`], [`MaxEntError::NonFiniteWeight`].
    pub fn check_weights(&self, theta: &[f64]) -> Result<()> {
        if theta.len() != self.n_features {
            return Err(MaxEntError::WeightsLength {
                expected: self.n_features,
                found: theta.len(),
            });
        }
        if let Some(k) = theta.iter().position(|x| !x.is_finite()) {
            return Err(MaxEntError::NonFiniteWeight {
                feature: k,
                value: theta[k],
            });
        }
        Ok(())
    }

    /// The reward `r = Φθ`.
    ///
    /// # Errors
    /// As [`Features::check_weights`].
    ///
    /// # Complexity
    /// O(rows · K).
    pub fn rewards(&self, theta: &[f64]) -> Result<Reward> {
        self.check_weights(theta)?;
        Ok(Reward {
            kind: self.kind,
            n_actions: self.n_actions,
            values: self.dot_rows(theta),
        })
    }

    /// `Φθ`, one value per row.
    pub(crate) fn dot_rows(&self, theta: &[f64]) -> Vec<f64> {
        self.data
            .chunks_exact(self.n_features)
            .map(|row| row.iter().zip(theta).map(|(f, w)| f * w).sum())
            .collect()
    }
}

/// A reward per state ([`FeatureKind::State`]) or per state and action.
#[derive(Debug, Clone, PartialEq)]
pub struct Reward {
    kind: FeatureKind,
    n_actions: usize,
    values: Vec<f64>,
}

impl Reward {
    /// What the values are indexed by.
    pub fn kind(&self) -> FeatureKind {
        self.kind
    }

    /// `r(s, a)` (for state rewards, `r(s)`).
    ///
    /// # Panics
    /// If `s` or `a` is out of range.
    pub fn get(&self, s: StateId, a: ActionId) -> f64 {
        match self.kind {
            FeatureKind::State => self.values[s.index()],
            FeatureKind::StateAction => self.values[s.index() * self.n_actions + a.index()],
        }
    }

    /// `r(s)` for state rewards; for state-action rewards the largest `r(s, a)`.
    ///
    /// # Panics
    /// If `s` is out of range.
    pub fn state(&self, s: StateId) -> f64 {
        match self.kind {
            FeatureKind::State => self.values[s.index()],
            FeatureKind::StateAction => {
                let row = &self.values[s.index() * self.n_actions..(s.index() + 1) * self.n_actions];
                row.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            }
        }
    }

    /// The values: one per state, or one per `(s, a)` at `s · A + a`.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Consumes the reward into its values.
    pub fn into_values(self) -> Vec<f64> {
        self.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_action_reward_is_read_at_its_own_cell_and_its_state_maximum_in_its_row() {
        // 3 states × 3 actions, one feature of weight 1: the rewards are the table
        let table = vec![1.0, 3.0, 2.0, 11.0, 12.0, 19.0, 5.0, 1.0, 2.0];
        let phi = Features::state_action(3, 3, 1, table.clone()).unwrap();
        let r = phi.rewards(&[1.0]).unwrap();
        assert_eq!(r.kind(), FeatureKind::StateAction);
        for s in StateId::all(3) {
            for a in ActionId::all(3) {
                assert_eq!(r.get(s, a), table[s.index() * 3 + a.index()], "{s:?} {a:?}");
            }
        }
        let maxima: Vec<f64> = StateId::all(3).map(|s| r.state(s)).collect();
        assert_eq!(maxima, [3.0, 19.0, 5.0]);
        assert_eq!(r.values(), &table[..]);
        assert_eq!(r.into_values(), table);
    }

    #[test]
    fn rejects_bad_tables_naming_the_cell() {
        assert!(matches!(
            Features::state(2, 2, vec![0.0; 3]),
            Err(MaxEntError::Length {
                expected: 4,
                found: 3,
                ..
            })
        ));
        let e = Features::state_action(2, 3, 1, vec![0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0]).unwrap_err();
        assert!(matches!(
            e,
            MaxEntError::NonFiniteFeature { state: StateId(1), action: Some(ActionId(1)), feature: 0, value } if value.is_nan()
        ));
        assert!(e.to_string().contains("state 1, action 1"), "{e}");
        // 3 states × 2 actions × 3 features: the last entry is state 2, action 1, feature 2
        assert!(matches!(
            Features::state_action(3, 2, 3, vec![0.0; 17]),
            Err(MaxEntError::Length {
                expected: 18,
                found: 17,
                ..
            })
        ));
        let mut data = vec![0.0; 18];
        data[17] = f64::INFINITY;
        assert!(matches!(
            Features::state_action(3, 2, 3, data).unwrap_err(),
            MaxEntError::NonFiniteFeature { state: StateId(2), action: Some(ActionId(1)), feature: 2, value } if value == f64::INFINITY
        ));
        assert!(matches!(
            Features::state(0, 2, vec![]),
            Err(MaxEntError::NoFeatures { .. })
        ));
        assert!(matches!(
            Features::from_state_rows(&[vec![1.0], vec![1.0, 2.0]]),
            Err(MaxEntError::Length { .. })
        ));
        let phi = Features::state(1, 2, vec![0.0, -1.0]).unwrap();
        assert_eq!(phi.table(), &[0.0, -1.0]);
        assert!(matches!(phi.rewards(&[1.0]), Err(MaxEntError::WeightsLength { .. })));
        assert!(matches!(
            phi.rewards(&[1.0, f64::INFINITY]),
            Err(MaxEntError::NonFiniteWeight { feature: 1, .. })
        ));
        assert!(phi.clone().with_names(vec!["a".into()]).is_err());
        assert_eq!(phi.with_names(vec!["a".into(), "b".into()]).unwrap().names()[1], "b");
    }

    #[test]
    fn state_action_rewards_index_by_state_and_action() {
        let phi = Features::state_action(2, 2, 1, vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        let r = phi.rewards(&[0.5]).unwrap();
        assert_eq!(r.get(StateId(1), ActionId(0)), 1.5);
        assert_eq!(r.state(StateId(1)), 2.0);
        assert_eq!(phi.row(StateId(0), ActionId(1)), &[2.0]);
        assert!(!phi.is_non_positive());
    }
}
