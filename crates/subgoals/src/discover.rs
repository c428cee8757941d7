//! Subgoal discovery: counts, ratios and the threshold ρ, exhaustive or by Monte Carlo.

use crate::bound::CountBound;
use crate::chain::{PolicyChain, SelfLoops};
use crate::count::{CountParams, count_metric};
use crate::error::{Result, SubgoalError, check_range};
use crate::ratio::{Aggregate, ratios_along_paths, ratios_exhaustive};
use hirl_mdp::{Mdp, Policy, StateId, StateSet};
use rand::Rng;

/// Parameters of subgoal discovery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubgoalParams {
    /// The threshold `ρ > 1`: states whose aggregated ratio exceeds it are subgoals.
    pub rho: f64,
    /// What a self-loop does to a path.
    pub self_loops: SelfLoops,
    /// How a state's ratios at several path positions become one.
    pub aggregate: Aggregate,
    /// The horizon `H`: most moves of a path and most terms of equation 5 (`None`: the
    /// number of states).
    pub max_steps: Option<usize>,
    /// The exhaustive sum stops when its next term is at most this (see [`CountParams`]).
    pub tolerance: Option<f64>,
}

impl SubgoalParams {
    /// The defaults with threshold `rho`: skipped self-loops, mean aggregation, horizon
    /// `|S|`, tolerance `1e-9`.
    pub fn new(rho: f64) -> Self {
        Self {
            rho,
            self_loops: SelfLoops::default(),
            aggregate: Aggregate::default(),
            max_steps: None,
            tolerance: CountParams::default().tolerance,
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`SubgoalError::InvalidParameter`] for
    /// `ρ ≤ 1` (or not finite) and for bad [`CountParams`].
    pub fn check(&self) -> Result<()> {
        check_range(
            "rho",
            self.rho,
            self.rho.is_finite() && self.rho > 1.0,
            "must be finite and > 1",
        )?;
        self.count_params().check()
    }

    fn count_params(&self) -> CountParams {
        CountParams {
            max_steps: self.max_steps,
            tolerance: self.tolerance,
        }
    }
}

/// What discovery found.
#[derive(Debug, Clone, PartialEq)]
pub struct Subgoals {
    /// The states whose ratio exceeds `ρ`.
    pub subgoals: StateSet,
    /// Each state's aggregated gradient ratio; `None` where it has none (never at an
    /// interior path position: terminal states, unreachable predecessors-less states).
    pub ratios: Vec<Option<f64>>,
    /// The count metric used: exhaustive `C(s)` or sampled `Ĉ(s)`.
    pub counts: Vec<f64>,
    /// Number of sampled paths (0 for the exhaustive method).
    pub samples: usize,
    /// Exhaustive: terms of equation 5 summed; Monte Carlo: moves of the longest path.
    pub steps: usize,
    /// Exhaustive: whether the sum stopped because its next term vanished (rather than
    /// at `n = |S|`); Monte Carlo: whether every path is shorter than the horizon of `H`
    /// moves (a path of exactly `H` moves counts as cut off even if it ended there: a
    /// path does not say why it stopped).
    pub stationary: bool,
    /// The threshold used.
    pub rho: f64,
}

impl Subgoals {
    /// The ratio of `s`, if it has one.
    pub fn ratio(&self, s: StateId) -> Option<f64> {
        self.ratios.get(s.index()).copied().flatten()
    }

    /// The states above another threshold (no recomputation).
    pub fn above(&self, rho: f64) -> StateSet {
        threshold(&self.ratios, rho)
    }

    /// A threshold that follows the scale of the ratios: `mean + k · std` over the states
    /// that have a ratio ([`Subgoals::ratio_stats`]), at least just above 1.
    ///
    /// The paper leaves `ρ` to the user ("appropriate values … depend largely on the
    /// characteristics of the state space"); the ratios grow with the number of start
    /// states, so a rule in units of their spread carries from one world to another.
    pub fn spread_threshold(&self, k: f64) -> f64 {
        let (mean, std) = self.ratio_stats();
        (mean + k * std).max(1.0 + f64::EPSILON)
    }

    /// The same result thresholded at another `ρ`.
    ///
    /// # Errors
    /// [`SubgoalError::InvalidParameter`] unless
    /// `ρ > 1` and finite.
    pub fn with_rho(mut self, rho: f64) -> Result<Self> {
        check_range("rho", rho, rho.is_finite() && rho > 1.0, "must be finite and > 1")?;
        self.subgoals = threshold(&self.ratios, rho);
        self.rho = rho;
        Ok(self)
    }

    /// The states with a ratio, by decreasing ratio (ties by id).
    pub fn ranked(&self) -> Vec<(StateId, f64)> {
        let mut v: Vec<(StateId, f64)> = self
            .ratios
            .iter()
            .enumerate()
            .filter_map(|(s, r)| r.map(|r| (StateId::new(s), r)))
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        v
    }

    /// Mean and population standard deviation of the ratio over the states that have one
    /// (`(0, 0)` when none has).
    pub fn ratio_stats(&self) -> (f64, f64) {
        let xs: Vec<f64> = self.ratios.iter().flatten().copied().collect();
        if xs.is_empty() {
            return (0.0, 0.0);
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
        (mean, var.sqrt())
    }
}

fn threshold(ratios: &[Option<f64>], rho: f64) -> StateSet {
    StateSet::from_mask(ratios.iter().map(|r| r.is_some_and(|r| r > rho)).collect())
}

/// Subgoal discovery on one policy: holds the policy chain, so that the exhaustive and
/// the Monte Carlo method (and Monte Carlo runs of several sizes) share it.
///
/// # Example
/// ```
/// use hirl_mdp::{ActionId, DeterministicPolicy, FiniteMdp, rng_stream};
/// use hirl_subgoals::{SubgoalDiscovery, SubgoalParams};
///
/// // two rooms {0, 1, 2} and {4, 5} joined by the doorway 3; 5 is the goal
/// let mut b = FiniteMdp::builder(6, 1);
/// for (s, t) in [(0, 1), (1, 3), (2, 3), (3, 4), (4, 5)] {
///     b.transition(s, 0, t, 1.0, -1.0);
/// }
/// b.terminal(5);
/// let m = b.build()?;
/// let pi = DeterministicPolicy::for_model(&m, (0..6).map(|s| (s < 5).then_some(ActionId(0))).collect())?;
/// let d = SubgoalDiscovery::new(&m, &pi, SubgoalParams::new(1.5))?;
/// let exact = d.exhaustive()?;
/// // C = (0, 1, 0, 3, 4, 5): entering the doorway from 1 the count rises by 2, from 2 by
/// // 3, and by 1 after it; paths are twice as often in 1 as in 2: (2·2 + 3) / 3
/// assert_eq!(exact.counts, vec![0.0, 1.0, 0.0, 3.0, 4.0, 5.0]);
/// assert!((exact.ratio(hirl_mdp::StateId(3)).unwrap() - 7.0 / 3.0).abs() < 1e-12);
/// assert_eq!(exact.subgoals.iter().collect::<Vec<_>>(), vec![hirl_mdp::StateId(3)]);
/// let sampled = d.monte_carlo(400, &mut rng_stream(7, 0))?;
/// assert_eq!(sampled.subgoals, exact.subgoals);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct SubgoalDiscovery {
    chain: PolicyChain,
    params: SubgoalParams,
}

impl SubgoalDiscovery {
    /// Checks the parameters and the policy and builds the policy chain.
    ///
    /// # Errors
    /// Invalid parameters; whatever [`Policy::check`] finds wrong with the policy.
    ///
    /// # Complexity
    /// O(transitions of the policy's actions).
    pub fn new<M: Mdp + ?Sized, P: Policy>(model: &M, policy: &P, params: SubgoalParams) -> Result<Self> {
        params.check()?;
        Ok(Self {
            chain: PolicyChain::new(model, policy, params.self_loops)?,
            params,
        })
    }

    /// The policy chain.
    pub fn chain(&self) -> &PolicyChain {
        &self.chain
    }

    /// The parameters.
    pub fn params(&self) -> &SubgoalParams {
        &self.params
    }

    /// The horizon `H` of paths and of equation 5.
    pub fn horizon(&self) -> usize {
        self.params.max_steps.unwrap_or(self.chain.n_states()).max(1)
    }

    /// The bound of equation 7 for this chain and horizon, over every state.
    pub fn bound(&self) -> CountBound {
        CountBound::new(self.chain.starts().len().max(1), self.horizon(), self.chain.n_states())
    }

    /// The exhaustive method: `C(s)` by equations 3–5 over the whole state space and the
    /// ratio of every state over all paths weighted by their likelihood
    /// ([`ratios_exhaustive`]). No sampling.
    ///
    /// # Errors
    /// None once constructed (kept for symmetry with [`SubgoalDiscovery::monte_carlo`]).
    ///
    /// # Complexity
    /// O(n · edges) for the counts, O(Σ in · out degree) for the ratios.
    pub fn exhaustive(&self) -> Result<Subgoals> {
        let metric = count_metric(&self.chain, &self.params.count_params())?;
        let ratios = ratios_exhaustive(&self.chain, &metric, self.params.aggregate);
        Ok(Subgoals {
            subgoals: threshold(&ratios, self.params.rho),
            ratios,
            counts: metric.counts,
            samples: 0,
            steps: metric.steps,
            stationary: metric.stationary,
            rho: self.params.rho,
        })
    }

    /// Draws `samples` paths of at most `H` moves from uniformly drawn non-terminal start
    /// states.
    ///
    /// # Errors
    /// [`SubgoalError::NoStartState`] when every state
    /// is terminal.
    pub fn sample_paths(&self, samples: usize, rng: &mut impl Rng) -> Result<Vec<Vec<StateId>>> {
        let h = self.horizon();
        (0..samples)
            .map(|_| {
                let s0 = self.chain.random_start(rng)?;
                Ok(self.chain.sample_path(s0, h, rng))
            })
            .collect()
    }

    /// Checks that every path is one the policy chain can take: not empty, every state in
    /// the model, every move an edge of the chain (a stay is not a move, see
    /// [`SelfLoops`]), and nothing after a move that ends the path.
    ///
    /// # Errors
    /// [`SubgoalError::InvalidPath`] naming the first path and position that is not.
    pub fn check_paths(&self, paths: &[Vec<StateId>]) -> Result<()> {
        let n = self.chain.n_states();
        let bad = |path: usize, position: usize, problem: String| SubgoalError::InvalidPath {
            path,
            position,
            problem,
        };
        for (i, p) in paths.iter().enumerate() {
            if p.is_empty() {
                return Err(bad(i, 0, "the path is empty: it needs at least its start state".into()));
            }
            let mut ended = false;
            for (t, &to) in p.iter().enumerate() {
                if to.index() >= n {
                    return Err(bad(
                        i,
                        t,
                        format!("state {} is out of range: the model has {n} states", to.index()),
                    ));
                }
                if t == 0 {
                    continue;
                }
                let from = p[t - 1];
                if ended {
                    return Err(bad(
                        i,
                        t,
                        format!("the path goes on after it ended in state {}", from.index()),
                    ));
                }
                match self.chain.edges(from).iter().find(|e| e.next == to) {
                    Some(e) => ended = e.ends,
                    None => {
                        return Err(bad(
                            i,
                            t,
                            format!(
                                "state {} -> {} is not a move the policy can make (probability 0, or a stay)",
                                from.index(),
                                to.index()
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The sampled count metric of definition 3: `Ĉ(s) = (m / N) Σ_i c_i(s)`, with `c_i(s)`
    /// the arrivals of path `i` at `s` and `m` the number of start states (see
    /// [`crate::bound`]).
    ///
    /// # Errors
    /// As [`SubgoalDiscovery::check_paths`].
    pub fn sampled_counts(&self, paths: &[Vec<StateId>]) -> Result<Vec<f64>> {
        self.check_paths(paths)?;
        Ok(self.counts_of(paths))
    }

    /// [`SubgoalDiscovery::sampled_counts`] of paths already checked.
    fn counts_of(&self, paths: &[Vec<StateId>]) -> Vec<f64> {
        let mut visits = vec![0u64; self.chain.n_states()];
        for p in paths {
            for s in p.iter().skip(1) {
                visits[s.index()] += 1;
            }
        }
        if paths.is_empty() {
            return vec![0.0; visits.len()];
        }
        let scale = self.chain.starts().len() as f64 / paths.len() as f64;
        visits.into_iter().map(|v| v as f64 * scale).collect()
    }

    /// Discovery from given paths: sampled counts and the ratios along the paths.
    ///
    /// # Errors
    /// As [`SubgoalDiscovery::check_paths`].
    pub fn from_paths(&self, paths: &[Vec<StateId>]) -> Result<Subgoals> {
        self.check_paths(paths)?;
        Ok(self.discover_on_checked_paths(paths))
    }

    fn discover_on_checked_paths(&self, paths: &[Vec<StateId>]) -> Subgoals {
        let counts = self.counts_of(paths);
        let ratios = ratios_along_paths(&counts, paths, self.params.aggregate);
        let h = self.horizon();
        let steps = paths.iter().map(|p| p.len() - 1).max().unwrap_or(0);
        Subgoals {
            subgoals: threshold(&ratios, self.params.rho),
            ratios,
            counts,
            samples: paths.len(),
            steps,
            stationary: steps < h,
            rho: self.params.rho,
        }
    }

    /// The Monte Carlo method: `samples` paths ([`SubgoalDiscovery::sample_paths`]), the
    /// sampled count metric, and the ratios along those paths.
    ///
    /// # Errors
    /// As [`SubgoalDiscovery::sample_paths`].
    ///
    /// # Complexity
    /// O(samples · H) at worst; O(total path length) in practice.
    pub fn monte_carlo(&self, samples: usize, rng: &mut impl Rng) -> Result<Subgoals> {
        let paths = self.sample_paths(samples, rng)?;
        Ok(self.discover_on_checked_paths(&paths))
    }
}

/// The exhaustive method on `policy` over `model` (see [`SubgoalDiscovery::exhaustive`]).
///
/// # Errors
/// Invalid parameters or policy.
pub fn discover_exhaustive<M: Mdp + ?Sized, P: Policy>(
    model: &M,
    policy: &P,
    params: SubgoalParams,
) -> Result<Subgoals> {
    SubgoalDiscovery::new(model, policy, params)?.exhaustive()
}

/// The Monte Carlo method with `samples` paths (see [`SubgoalDiscovery::monte_carlo`]).
///
/// # Errors
/// Invalid parameters or policy; a model whose states are all terminal.
pub fn discover_monte_carlo<M: Mdp + ?Sized, P: Policy>(
    model: &M,
    policy: &P,
    samples: usize,
    params: SubgoalParams,
    rng: &mut impl Rng,
) -> Result<Subgoals> {
    SubgoalDiscovery::new(model, policy, params)?.monte_carlo(samples, rng)
}
