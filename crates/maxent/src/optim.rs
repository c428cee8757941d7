//! Optimisers of the log-likelihood: [`GradientAscent`] (fixed steps, as the reference),
//! [`ExponentiatedGradient`] with Kitani's step rule for sign-constrained weights, and
//! [`Lbfgs`] for unconstrained ones.

use crate::error::{MaxEntError, Result, check_count, check_non_negative, check_positive};
use crate::problem::{Evaluation, MaxEntProblem};
use hirl_mdp::Mdp;

/// When an optimiser stops.
#[derive(Debug, Clone, PartialEq)]
pub struct Stopping {
    /// Updates at most.
    pub max_iterations: usize,
    /// Converged when the (projected) gradient norm is at most this.
    pub gradient_tolerance: f64,
    /// Converged when an accepted update changes the log-likelihood by at most
    /// `ll_tolerance · max(1, |ℓ|)`.
    pub ll_tolerance: f64,
}

impl Default for Stopping {
    /// 500 updates, gradient norm 1e-6, relative log-likelihood change 1e-12.
    fn default() -> Self {
        Self {
            max_iterations: 500,
            gradient_tolerance: 1e-6,
            ll_tolerance: 1e-12,
        }
    }
}

impl Stopping {
    fn check(&self) -> Result<()> {
        check_non_negative("gradient_tolerance", self.gradient_tolerance)?;
        check_non_negative("ll_tolerance", self.ll_tolerance)
    }

    fn small_change(&self, old: f64, new: f64) -> bool {
        (new - old).abs() <= self.ll_tolerance * old.abs().max(1.0)
    }
}

/// One update of an optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct FitStep {
    /// Update number, from 1.
    pub iteration: usize,
    /// The objective at the weights tried: the log-likelihood, less the prior's penalty
    /// when [`crate::MaxEntParams::l2`] is above 0 ([`crate::Evaluation::objective`]).
    pub log_likelihood: f64,
    /// (Projected) gradient norm at the weights tried.
    pub grad_norm: f64,
    /// The step size used.
    pub step: f64,
    /// Whether the weights were kept.
    pub accepted: bool,
}

/// The result of an optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The learned weights.
    pub theta: Vec<f64>,
    /// Everything at `theta`: log-likelihood, gradient, visitation, per-demonstration
    /// log-likelihoods.
    pub evaluation: Evaluation,
    /// The gradient norm the stopping rule used (projected onto the constraint for
    /// [`ExponentiatedGradient`]).
    pub grad_norm: f64,
    /// Updates tried.
    pub iterations: usize,
    /// Evaluations of the objective.
    pub evaluations: usize,
    /// Whether a stopping rule was met (not just the iteration limit).
    pub converged: bool,
    /// Every update tried.
    pub history: Vec<FitStep>,
}

impl Fit {
    /// The fit at `theta` (with the stopping rule's `grad_norm`), evaluated as `evaluation`, after `history` (its length is the
    /// number of updates tried).
    fn finish(
        theta: Vec<f64>,
        grad_norm: f64,
        evaluation: Evaluation,
        evaluations: usize,
        converged: bool,
        history: Vec<FitStep>,
    ) -> Self {
        Self {
            theta,
            evaluation,
            grad_norm,
            iterations: history.len(),
            evaluations,
            converged,
            history,
        }
    }
}

fn evaluate_finite<M: Mdp + ?Sized>(problem: &MaxEntProblem<'_, M>, theta: &[f64]) -> Result<Option<Evaluation>> {
    if theta.iter().any(|x| !x.is_finite()) {
        return Ok(None);
    }
    match problem.evaluate(theta) {
        Ok(e) => Ok(Some(e)),
        Err(MaxEntError::NonFiniteObjective { .. } | MaxEntError::NonFiniteGradient { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Plain gradient ascent with a fixed step: `θ ← θ + η ∇ℓ`, as the reference benchmark
/// (`../shared/peers/bench_maxent.py`, 50 steps of 0.02 from 0).
///
/// # Example
/// ```
/// use hirl_maxent::{Demonstration, Features, GradientAscent, MaxEntParams, MaxEntProblem, Stopping};
/// use hirl_mdp::{DeterministicMdp, StateId};
///
/// let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
/// let mdp = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3])?;
/// let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0])?;
/// let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2)])?;
/// let problem = MaxEntProblem::new(&mdp, &phi, &[demo], &MaxEntParams::new(4))?;
/// let stop = Stopping { max_iterations: 3, ..Stopping::default() };
/// let fit = GradientAscent { step: 0.1, stopping: stop }.fit(&problem, &[0.0])?;
/// assert_eq!((fit.iterations, fit.evaluations), (3, 4));
/// assert!(fit.theta[0] > 0.0 && fit.evaluation.log_likelihood > fit.history[0].log_likelihood - 1.0);
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GradientAscent {
    /// Step size `η > 0`.
    pub step: f64,
    /// Stopping rules.
    pub stopping: Stopping,
}

impl GradientAscent {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`MaxEntError::InvalidParameter`].
    pub fn check(&self) -> Result<()> {
        check_positive("step", self.step)?;
        self.stopping.check()
    }

    /// Runs from `theta0`: at most `max_iterations` updates, fewer when the gradient norm
    /// or the log-likelihood change falls below its tolerance.
    ///
    /// # Errors
    /// Invalid parameters or weights; [`MaxEntError::NonFiniteObjective`] when a step
    /// leaves the finite range.
    pub fn fit<M: Mdp + ?Sized>(&self, problem: &MaxEntProblem<'_, M>, theta0: &[f64]) -> Result<Fit> {
        self.check()?;
        let mut theta = theta0.to_vec();
        let mut eval = problem.evaluate(&theta)?;
        let (mut evaluations, mut history, mut converged) = (1, Vec::new(), false);
        for it in 1..=self.stopping.max_iterations {
            if eval.grad_norm <= self.stopping.gradient_tolerance {
                converged = true;
                break;
            }
            let next: Vec<f64> = theta
                .iter()
                .zip(&eval.gradient)
                .map(|(t, g)| t + self.step * g)
                .collect();
            let next_eval = problem.evaluate(&next)?;
            evaluations += 1;
            history.push(FitStep {
                iteration: it,
                log_likelihood: next_eval.objective,
                grad_norm: next_eval.grad_norm,
                step: self.step,
                accepted: true,
            });
            let small = self.stopping.small_change(eval.objective, next_eval.objective);
            theta = next;
            eval = next_eval;
            if small || eval.grad_norm <= self.stopping.gradient_tolerance {
                converged = true;
                break;
            }
        }
        Ok(Fit::finish(
            theta,
            eval.grad_norm,
            eval,
            evaluations,
            converged,
            history,
        ))
    }
}

/// Exponentiated gradient ascent `θ ← θ ⊙ exp(λ ∇ℓ)` with the step rule of Kitani et al.
/// (2012): double `λ` after an update that raises the log-likelihood, halve it and retry
/// from the best weights after one that lowers it.
///
/// Every weight keeps its sign, so weights `> 0` over features `≤ 0` keep every reward
/// `≤ 0` and the cost map `−r` positive for Dijkstra. One update changes a weight by a
/// factor of at most `e^{±50}`, so that no weight is driven to exactly 0 (from where a
/// multiplicative update could never recover) or to ∞. The stopping rule uses the gradient
/// projected onto `θ ≥ 0`: a component whose weight is at its bound (below `1e-10` of the
/// largest weight) and whose gradient points out of the feasible set does not count.
/// When `λ` falls below `min_step` without an improvement, no update of any reachable size
/// raises the log-likelihood and the run counts as converged.
///
/// # Example
/// ```
/// use hirl_maxent::{Demonstration, ExponentiatedGradient, Features, MaxEntParams, MaxEntProblem};
/// use hirl_mdp::{DeterministicMdp, StateId};
///
/// let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
/// let mdp = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3])?;
/// let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0])?;
/// let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2)])?;
/// let problem = MaxEntProblem::new(&mdp, &phi, &[demo.clone(), demo], &MaxEntParams::new(4))?;
/// let fit = ExponentiatedGradient::default().fit(&problem, &[1.0])?;
/// assert!(fit.theta[0] > 1.0, "the shortest path is likelier with a larger step cost");
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ExponentiatedGradient {
    /// First step `λ > 0`.
    pub initial_step: f64,
    /// Stop when the step falls below this.
    pub min_step: f64,
    /// Stopping rules.
    pub stopping: Stopping,
}

impl Default for ExponentiatedGradient {
    /// Initial step 0.01, minimum step 1e-12, default stopping rules.
    fn default() -> Self {
        Self {
            initial_step: 0.01,
            min_step: 1e-12,
            stopping: Stopping::default(),
        }
    }
}

/// An update multiplies a weight by at most `e^50` and at least `e^-50`, so that no
/// weight reaches 0 (where a multiplicative update could never move it again) or ∞ in one
/// step, however large the step size has grown.
const MAX_EXPONENT: f64 = 50.0;

/// Norm of the gradient projected onto `θ ≥ 0`.
fn projected_norm(theta: &[f64], gradient: &[f64]) -> f64 {
    let scale = theta.iter().copied().fold(0.0, f64::max).max(1.0);
    let projected: Vec<f64> = theta
        .iter()
        .zip(gradient)
        .map(|(&t, &g)| if t <= 1e-10 * scale && g < 0.0 { 0.0 } else { g })
        .collect();
    crate::problem::norm(&projected)
}

impl ExponentiatedGradient {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`MaxEntError::InvalidParameter`].
    pub fn check(&self) -> Result<()> {
        check_positive("initial_step", self.initial_step)?;
        check_positive("min_step", self.min_step)?;
        self.stopping.check()
    }

    /// Runs from `theta0`, every weight `> 0`.
    ///
    /// # Errors
    /// Invalid parameters or weights; [`MaxEntError::NonPositiveWeight`].
    pub fn fit<M: Mdp + ?Sized>(&self, problem: &MaxEntProblem<'_, M>, theta0: &[f64]) -> Result<Fit> {
        self.check()?;
        problem.features().check_weights(theta0)?;
        if let Some(k) = theta0.iter().position(|&t| t <= 0.0) {
            return Err(MaxEntError::NonPositiveWeight {
                feature: k,
                value: theta0[k],
            });
        }
        let mut theta = theta0.to_vec();
        let mut eval = problem.evaluate(&theta)?;
        let mut norm = projected_norm(&theta, &eval.gradient);
        let mut lambda = self.initial_step;
        let (mut evaluations, mut history, mut converged) = (1, Vec::new(), false);
        for it in 1..=self.stopping.max_iterations {
            if norm <= self.stopping.gradient_tolerance {
                converged = true;
                break;
            }
            if lambda < self.min_step {
                converged = true;
                break;
            }
            let trial: Vec<f64> = theta
                .iter()
                .zip(&eval.gradient)
                .map(|(t, g)| t * (lambda * g).clamp(-MAX_EXPONENT, MAX_EXPONENT).exp())
                .collect();
            let trial_eval = evaluate_finite(problem, &trial)?;
            evaluations += 1;
            match trial_eval {
                Some(te) if te.objective > eval.objective => {
                    let trial_norm = projected_norm(&trial, &te.gradient);
                    history.push(FitStep {
                        iteration: it,
                        log_likelihood: te.objective,
                        grad_norm: trial_norm,
                        step: lambda,
                        accepted: true,
                    });
                    let small = self.stopping.small_change(eval.objective, te.objective);
                    theta = trial;
                    eval = te;
                    norm = trial_norm;
                    lambda *= 2.0;
                    if small {
                        converged = true;
                        break;
                    }
                }
                other => {
                    history.push(FitStep {
                        iteration: it,
                        log_likelihood: other.as_ref().map_or(f64::NEG_INFINITY, |e| e.objective),
                        grad_norm: other.as_ref().map_or(f64::NAN, |e| projected_norm(&trial, &e.gradient)),
                        step: lambda,
                        accepted: false,
                    });
                    lambda /= 2.0;
                }
            }
        }
        Ok(Fit::finish(theta, norm, eval, evaluations, converged, history))
    }
}

/// Limited-memory BFGS ascent with a backtracking (Armijo) line search, for unconstrained
/// weights (Nocedal & Wright, *Numerical Optimization*, 2nd ed., algorithms 7.4–7.5). The
/// log-likelihood is concave in `θ`, so the curvature pairs it keeps are those with
/// `sᵀy > 0`; an update whose line search fails restarts from the gradient.
///
/// # Example
/// ```
/// use hirl_maxent::{Demonstration, Features, Lbfgs, MaxEntParams, MaxEntProblem};
/// use hirl_mdp::{DeterministicMdp, StateId};
///
/// let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
/// let mdp = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3])?;
/// let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0])?;
/// let paths = [vec![0, 1, 2], vec![0, 1, 0, 1, 2]];
/// let demos: Vec<Demonstration> = paths
///     .iter()
///     .map(|p| Demonstration::new(p.iter().map(|&s| StateId(s)).collect()))
///     .collect::<Result<_, _>>()?;
/// let problem = MaxEntProblem::new(&mdp, &phi, &demos, &MaxEntParams::new(6))?;
/// let fit = Lbfgs::default().fit(&problem, &[0.0])?;
/// assert!(fit.converged && fit.grad_norm < 1e-6);
/// // at the optimum the expected step count matches the demonstrations' mean of 3
/// assert!((fit.evaluation.expected_features[0] + 3.0).abs() < 1e-6);
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Lbfgs {
    /// Curvature pairs kept (at least 1).
    pub memory: usize,
    /// Halvings of the step per line search at most.
    pub max_line_search: usize,
    /// Stopping rules.
    pub stopping: Stopping,
}

impl Default for Lbfgs {
    /// Memory 10, 40 halvings, default stopping rules.
    fn default() -> Self {
        Self {
            memory: 10,
            max_line_search: 40,
            stopping: Stopping::default(),
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Lbfgs {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`MaxEntError::InvalidParameter`].
    pub fn check(&self) -> Result<()> {
        check_count("memory", self.memory, 1, "must be at least 1")?;
        check_count("max_line_search", self.max_line_search, 1, "must be at least 1")?;
        self.stopping.check()
    }

    /// `H g` by the two-loop recursion, for ascent (`s` = weight steps, `y` = gradient
    /// decreases).
    fn direction(pairs: &[(Vec<f64>, Vec<f64>)], g: &[f64]) -> Vec<f64> {
        let mut q = g.to_vec();
        let mut alphas = Vec::with_capacity(pairs.len());
        for (s, y) in pairs.iter().rev() {
            let rho = 1.0 / dot(y, s);
            let a = rho * dot(s, &q);
            for (qi, yi) in q.iter_mut().zip(y) {
                *qi -= a * yi;
            }
            alphas.push((a, rho));
        }
        if let Some((s, y)) = pairs.last() {
            let gamma = dot(s, y) / dot(y, y);
            q.iter_mut().for_each(|x| *x *= gamma);
        }
        for ((s, y), (a, rho)) in pairs.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &q);
            for (qi, si) in q.iter_mut().zip(s) {
                *qi += (a - b) * si;
            }
        }
        q
    }

    /// Runs from `theta0`.
    ///
    /// # Errors
    /// Invalid parameters or weights.
    pub fn fit<M: Mdp + ?Sized>(&self, problem: &MaxEntProblem<'_, M>, theta0: &[f64]) -> Result<Fit> {
        self.check()?;
        let mut theta = theta0.to_vec();
        let mut eval = problem.evaluate(&theta)?;
        let mut pairs: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        let (mut evaluations, mut history, mut converged) = (1, Vec::new(), false);
        let mut first = true;
        for it in 1..=self.stopping.max_iterations {
            if eval.grad_norm <= self.stopping.gradient_tolerance {
                converged = true;
                break;
            }
            let mut p = Self::direction(&pairs, &eval.gradient);
            let mut slope = dot(&p, &eval.gradient);
            if slope.is_nan() || slope <= 0.0 {
                pairs.clear();
                p = eval.gradient.clone();
                slope = dot(&p, &p);
            }
            let mut step = if first || pairs.is_empty() {
                (1.0 / eval.grad_norm).min(1.0)
            } else {
                1.0
            };
            first = false;
            let mut accepted = None;
            for _ in 0..self.max_line_search {
                let trial: Vec<f64> = theta.iter().zip(&p).map(|(t, d)| t + step * d).collect();
                let te = evaluate_finite(problem, &trial)?;
                evaluations += 1;
                match te {
                    Some(te) if te.objective >= eval.objective + 1e-4 * step * slope => {
                        accepted = Some((trial, te));
                        break;
                    }
                    _ => step *= 0.5,
                }
            }
            let Some((trial, te)) = accepted else {
                history.push(FitStep {
                    iteration: it,
                    log_likelihood: eval.objective,
                    grad_norm: eval.grad_norm,
                    step,
                    accepted: false,
                });
                if pairs.is_empty() {
                    // not even a gradient step raises the log-likelihood: at the optimum
                    // within the resolution of the objective
                    converged = true;
                    break;
                }
                pairs.clear();
                continue;
            };
            history.push(FitStep {
                iteration: it,
                log_likelihood: te.objective,
                grad_norm: te.grad_norm,
                step,
                accepted: true,
            });
            let s: Vec<f64> = trial.iter().zip(&theta).map(|(a, b)| a - b).collect();
            let y: Vec<f64> = eval.gradient.iter().zip(&te.gradient).map(|(a, b)| a - b).collect();
            let sy = dot(&s, &y);
            if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
                pairs.push((s, y));
                if pairs.len() > self.memory {
                    pairs.remove(0);
                }
            }
            let small = self.stopping.small_change(eval.objective, te.objective);
            theta = trial;
            eval = te;
            if small {
                converged = true;
                break;
            }
        }
        Ok(Fit::finish(
            theta,
            eval.grad_norm,
            eval,
            evaluations,
            converged,
            history,
        ))
    }
}

/// Any of the optimisers.
#[derive(Debug, Clone, PartialEq)]
pub enum Optimizer {
    /// Fixed-step gradient ascent.
    GradientAscent(GradientAscent),
    /// Exponentiated gradient (weights keep their sign).
    ExponentiatedGradient(ExponentiatedGradient),
    /// L-BFGS (unconstrained).
    Lbfgs(Lbfgs),
}

impl Optimizer {
    /// Runs the optimiser from `theta0`.
    ///
    /// # Errors
    /// As the optimiser's `fit`.
    pub fn fit<M: Mdp + ?Sized>(&self, problem: &MaxEntProblem<'_, M>, theta0: &[f64]) -> Result<Fit> {
        match self {
            Optimizer::GradientAscent(o) => o.fit(problem, theta0),
            Optimizer::ExponentiatedGradient(o) => o.fit(problem, theta0),
            Optimizer::Lbfgs(o) => o.fit(problem, theta0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_projected_norm_drops_only_what_points_out_of_the_feasible_set() {
        let norm = |theta: &[f64], g: &[f64]| projected_norm(theta, g);
        // the largest weight is 2: the bound is 2e-10
        assert_eq!(norm(&[2e-10, 1.0, 2.0], &[-3.0, 4.0, -5.0]), 41f64.sqrt());
        assert_eq!(norm(&[2e-10, 1.0, 2.0], &[3.0, 4.0, -5.0]), 50f64.sqrt());
        assert_eq!(norm(&[4.1e-10, 1.0, 2.0], &[-3.0, 4.0, -5.0]), 50f64.sqrt());
        assert_eq!(norm(&[0.5, 1.0, 2.0], &[-3.0, 4.0, -5.0]), 50f64.sqrt());
        // weights below 1: the bound is 1e-10
        assert_eq!(norm(&[1e-10, 0.5], &[-3.0, -4.0]), 4.0);
        assert_eq!(norm(&[1.5e-10, 0.5], &[-3.0, -4.0]), 5.0);
    }

    #[test]
    fn a_small_change_is_relative_to_the_log_likelihood_above_one() {
        let stop = Stopping {
            ll_tolerance: 1e-3,
            ..Stopping::default()
        };
        assert!(stop.small_change(-1000.0, -1000.9));
        assert!(!stop.small_change(-1000.0, -1001.1));
        assert!(stop.small_change(-1000.0, -999.1));
        assert!(!stop.small_change(-1000.0, -998.9));
        // below 1 in size, the tolerance is absolute
        assert!(stop.small_change(-0.5, -0.5009));
        assert!(!stop.small_change(-0.5, -0.5011));
        assert!(stop.small_change(0.0, 0.0009));
    }
}
