//! Planning with a known model: value iteration, policy evaluation, soft value iteration.

mod policy_evaluation;
mod soft;
mod value_iteration;

pub(crate) use policy_evaluation::check_dense;
pub use policy_evaluation::{DENSE_LIMIT, Evaluation, PolicyEvaluation, evaluate_policy_exact};
pub use soft::{SoftFiniteSolution, SoftSolution, SoftValueIteration, log_sum_exp, soft_value_iteration_finite};
pub use value_iteration::{ValueIteration, ValueSolution};

use crate::StateId;
use crate::error::{MdpError, Result};
use crate::model::Mdp;
use rayon::prelude::*;

/// Below this many updates a sweep runs on one thread: waking the pool costs more than it
/// saves (measured: at 10⁴ states a sweep takes about 70 µs, less than a wake-up).
const PARALLEL_MIN_STATES: usize = 32_768;
/// States per parallel work item.
const CHUNK: usize = 4_096;

/// Jacobi sweeps `new[s] = update(s, old)` that skip states whose value cannot change.
///
/// A state's update reads only the previous iterate at its successors. When no successor
/// of `s` changed in the last sweep (bit for bit) and `s` itself did not, the update of `s`
/// would reproduce its value exactly, so it is skipped. Once fewer than a quarter of the
/// states change in a sweep, the sweeper builds the predecessor lists (once, O(m)) and from
/// then on updates only the states that changed and their predecessors, going back to full
/// sweeps when more than half of the states are active. The iterates, the residuals and the
/// iteration counts are bit-identical to those of plain Jacobi sweeps, and to those of any
/// number of threads; only the work differs. On grid navigation problems, where most states
/// settle long before the last one, this saves most of the work.
pub(crate) struct Sweeper {
    track: bool,
    preds: Option<Predecessors>,
    /// Whether the next sweep updates only `active`.
    sparse: bool,
    /// The states to update in a sparse sweep, in increasing order.
    active: Vec<u32>,
    /// The states that changed in the last sweep, in increasing order.
    changed: Vec<u32>,
    /// Scratch: the states that change in the current sweep, and updated values.
    changing: Vec<u32>,
    values: Vec<f64>,
    mark: Vec<bool>,
}

/// Predecessor lists in compressed rows: the states that have `s` as a possible successor.
struct Predecessors {
    start: Vec<usize>,
    preds: Vec<u32>,
}

impl Predecessors {
    /// Counting sort of the (successor, state) pairs; a predecessor may be listed twice
    /// (two actions to the same successor), which the sweeper's marks absorb.
    fn new<M: Mdp + ?Sized>(model: &M) -> Self {
        let n = model.n_states();
        let mut start = vec![0usize; n + 1];
        let each = |f: &mut dyn FnMut(usize, u32)| {
            for s in StateId::all(n) {
                if model.is_terminal(s) {
                    continue;
                }
                for a in model.actions(s) {
                    for t in model.transitions(s, a) {
                        if !t.done && t.next != s {
                            f(t.next.index(), s.0);
                        }
                    }
                }
            }
        };
        each(&mut |x, _| start[x + 1] += 1);
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut preds = vec![0u32; start[n]];
        each(&mut |x, p| {
            preds[fill[x]] = p;
            fill[x] += 1;
        });
        Self { start, preds }
    }

    fn of(&self, s: usize) -> &[u32] {
        &self.preds[self.start[s]..self.start[s + 1]]
    }
}

impl Sweeper {
    fn with(track: bool) -> Self {
        Self {
            track,
            preds: None,
            sparse: false,
            active: Vec::new(),
            changed: Vec::new(),
            changing: Vec::new(),
            values: Vec::new(),
            mark: Vec::new(),
        }
    }

    /// A sweeper that skips settled states (for updates that read only the one-step
    /// successors of a state in the model).
    pub(crate) fn tracking() -> Self {
        Self::with(true)
    }

    /// A sweeper that always updates every state (for updates that read farther, such as
    /// option models).
    pub(crate) fn dense() -> Self {
        Self::with(false)
    }

    /// One sweep; returns `max_s |new[s] − old[s]|`, infinite when a value is not finite
    /// (see [`check_iterate`]).
    ///
    /// `new` must hold the iterate before `old` (the buffers of the previous sweep, swapped),
    /// or a copy of `old` on the first sweep.
    pub(crate) fn sweep<M, F>(&mut self, model: &M, old: &[f64], new: &mut [f64], update: F) -> f64
    where
        M: Mdp + ?Sized,
        F: Fn(StateId, &[f64]) -> f64 + Sync,
    {
        let n = model.n_states();
        if !self.sparse {
            let residual = dense_sweep(n, old, new, &update);
            if self.track {
                self.changing.clear();
                self.changing.extend(
                    (0..n)
                        .filter(|&s| new[s].to_bits() != old[s].to_bits())
                        .map(|s| s as u32),
                );
                if self.changing.len() * 4 < n {
                    if self.preds.is_none() {
                        self.preds = Some(Predecessors::new(model));
                    }
                    self.after_change(n);
                }
            }
            return residual;
        }
        let active = &self.active;
        self.values.clear();
        if active.len() >= PARALLEL_MIN_STATES && rayon::current_num_threads() > 1 {
            active
                .par_iter()
                .with_min_len(CHUNK)
                .map(|&s| update(StateId(s), old))
                .collect_into_vec(&mut self.values);
        } else {
            self.values.extend(active.iter().map(|&s| update(StateId(s), old)));
        }
        let mut residual = 0.0f64;
        self.changing.clear();
        for (&s, &v) in active.iter().zip(&self.values) {
            let s = s as usize;
            let d = change(v, old[s]);
            residual = if d > residual { d } else { residual };
            if v.to_bits() != old[s].to_bits() {
                self.changing.push(s as u32);
            }
            new[s] = v;
        }
        // states not updated kept their value over the last sweep: both buffers agree
        self.after_change(n);
        residual
    }

    /// Sets the states to update after `changing` changed: them and their predecessors;
    /// all states when that is more than half of them.
    fn after_change(&mut self, n: usize) {
        std::mem::swap(&mut self.changed, &mut self.changing);
        // the same states changed as last time: the active set is the same too
        if self.sparse && self.changed == self.changing {
            return;
        }
        let Some(preds) = self.preds.as_ref() else {
            self.sparse = false;
            return;
        };
        self.mark.resize(n, false);
        self.active.clear();
        let mut too_many = false;
        for &s in &self.changed {
            for &x in std::iter::once(&s).chain(preds.of(s as usize)) {
                if !std::mem::replace(&mut self.mark[x as usize], true) {
                    self.active.push(x);
                }
            }
            if self.active.len() * 2 > n {
                too_many = true;
                break;
            }
        }
        for &x in &self.active {
            self.mark[x as usize] = false;
        }
        self.sparse = !too_many;
        self.active.sort_unstable();
    }
}

/// `|new − old|`, infinite when it is NaN (a value that is or becomes infinite or NaN), so
/// that a sweep that leaves the range of `f64` never looks converged.
#[inline]
fn change(new: f64, old: f64) -> f64 {
    let d = (new - old).abs();
    if d.is_nan() { f64::INFINITY } else { d }
}

/// [`MdpError::NonFiniteIterate`] for the first state whose value is not finite after sweep
/// `sweep` of `what`. Solvers call it after each sweep whose residual is infinite, which
/// every sweep that makes a value infinite or NaN has.
pub(crate) fn check_iterate(what: &'static str, sweep: usize, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(s) => Err(MdpError::NonFiniteIterate {
            what,
            state: StateId::new(s),
            sweep,
            value: values[s],
        }),
        None => Ok(()),
    }
}

/// One full Jacobi sweep over all `n` states.
fn dense_sweep<F>(n: usize, old: &[f64], new: &mut [f64], update: &F) -> f64
where
    F: Fn(StateId, &[f64]) -> f64 + Sync,
{
    let chunk_sweep = |base: usize, chunk: &mut [f64]| {
        let mut residual = 0.0f64;
        for (i, out) in chunk.iter_mut().enumerate() {
            let s = base + i;
            let v = update(StateId::new(s), old);
            let d = change(v, old[s]);
            residual = if d > residual { d } else { residual };
            *out = v;
        }
        residual
    };
    if n >= PARALLEL_MIN_STATES && rayon::current_num_threads() > 1 {
        new.par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, chunk)| chunk_sweep(c * CHUNK, chunk))
            .reduce(|| 0.0, f64::max)
    } else {
        chunk_sweep(0, new)
    }
}

/// `max_a backup(s, a)` over the available actions of `s`; 0 in terminal states.
#[inline]
pub(crate) fn bellman_max<M: Mdp + ?Sized>(model: &M, s: StateId, gamma: f64, values: &[f64]) -> f64 {
    model.bellman_max(s, gamma, values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_between_infinities_or_to_nan_is_infinite() {
        assert_eq!(change(f64::INFINITY, f64::INFINITY), f64::INFINITY);
        assert_eq!(change(f64::NEG_INFINITY, f64::NEG_INFINITY), f64::INFINITY);
        assert_eq!(change(f64::NAN, 1.0), f64::INFINITY);
        assert_eq!(change(3.0, 1.0), 2.0);
        assert_eq!(
            check_iterate("x", 4, &[1.0, f64::NAN]).unwrap_err().to_string(),
            "x: the value of state 1 is NaN after sweep 4: the rewards are too large for the values to stay finite"
        );
    }

    /// A model whose states move a few places along a line: rewards at a few states only,
    /// so that values spread from them a little each sweep and most states stay settled.
    fn line(seed: u64) -> crate::FiniteMdp {
        use rand::RngExt;
        let mut rng = crate::rng_stream(seed, 0);
        let n = rng.random_range(8..120usize);
        let mut b = crate::FiniteMdp::builder(n, 2);
        for s in 0..n {
            let reward = if rng.random::<f64>() < 0.05 {
                rng.random_range(-5.0..5.0)
            } else {
                0.0
            };
            for a in 0..2 {
                let to = |step: usize| (s + n + step - 2) % n;
                let (x, y) = (to(rng.random_range(0..5)), to(rng.random_range(0..5)));
                if x == y {
                    b.transition(s, a, x, 1.0, reward);
                } else {
                    let p = rng.random_range(0.1..0.9);
                    b.transition(s, a, x, p, reward).transition(s, a, y, 1.0 - p, reward);
                }
            }
        }
        b.build().unwrap()
    }

    #[test]
    fn skipping_settled_states_changes_nothing_but_the_work() {
        let mut sparse_sweeps = 0;
        for seed in 0..64 {
            let m = line(seed);
            let n = m.n_states();
            let (mut tracking, mut plain) = (Sweeper::tracking(), Sweeper::dense());
            let (mut v, mut next) = (vec![0.0; n], vec![0.0; n]);
            let (mut w, mut w_next) = (vec![0.0; n], vec![0.0; n]);
            for sweep in 0..400 {
                sparse_sweeps += usize::from(tracking.sparse);
                let r = tracking.sweep(&m, &v, &mut next, |s, old| bellman_max(&m, s, 0.95, old));
                let q = plain.sweep(&m, &w, &mut w_next, |s, old| bellman_max(&m, s, 0.95, old));
                std::mem::swap(&mut v, &mut next);
                std::mem::swap(&mut w, &mut w_next);
                let bits = |x: &[f64]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(r.to_bits(), q.to_bits(), "seed {seed}, sweep {sweep}");
                assert_eq!(bits(&v), bits(&w), "seed {seed}, sweep {sweep}");
                if q == 0.0 {
                    break;
                }
            }
        }
        // the comparison covers the sparse sweeps
        assert!(sparse_sweeps > 1000, "{sparse_sweeps} sparse sweeps");
    }
}
