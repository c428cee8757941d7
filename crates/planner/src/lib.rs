//! # hirl-planner: the macro planner H1
//!
//! The top level of the table-setting hierarchy (thesis §4.3.2): which object kind to carry
//! next, and in which direction, until the table is as the task wants it.
//!
//! - **States**: the 75 [`H1State`]s `[cupTable, cupShelves, plateTable, plateShelves,
//!   jugbowlTable, jugbowlShelves]` (the two shelves are one place at this level; 5 × 5 × 3
//!   table counts).
//! - **Actions**: the six [`MacroAction`]s of table 4.2, H21–H26, each moving one object
//!   between the table and the shelves; a macro action is available where an object of
//!   its kind is at its source. Each is run by its H2 branch (hirl-branches).
//! - **Goal**: a set of terminal states, so that every task of table 4.1 can be planned,
//!   not only the first ([`H1Model::for_task`]: task 1's single `[1,3,1,3,1,1]`, task 7's
//!   15 states with no cup on the table, …).
//! - **Reward**: learned by MaxEnt IRL ([`Planner::learn`], hirl-maxent) from the H1
//!   sequences of demonstrations ([`hirl_scene::Sequences::h1`]): one weight per non-goal
//!   state — the thesis's top level "was not integrated with any features" (§5.1) — and a
//!   cost per macro action shared by all states ([`H1Features`]).
//! - **Evaluation**: [`leave_one_out`] (§5.1, where the thesis reports 83% "success") and
//!   [`Planner::reachability`], which runs the planner from every state ("all the states
//!   were tested against the final obtained policy").
//!
//! ```
//! use hirl_planner::{H1Model, Outcome, Planner, PlannerParams};
//! use hirl_scene::{H1State, Task};
//!
//! let model = H1Model::for_task(Task::TableForOne)?;
//! let s = |t: &str| t.parse::<H1State>().unwrap();
//! // clear two cups, then bring the jug; and a second person who brings the jug first
//! let demos = vec![
//!     vec![s("3,1,1,3,0,2"), s("2,2,1,3,0,2"), s("1,3,1,3,0,2"), s("1,3,1,3,1,1")],
//!     vec![s("2,2,1,3,0,2"), s("2,2,1,3,1,1"), s("1,3,1,3,1,1")],
//! ];
//! let planner = Planner::learn(&model, &demos, &PlannerParams::default())?;
//! let run = planner.run(s("3,1,1,3,0,2"));
//! assert_eq!(run.outcome, Outcome::Reached);
//! assert_eq!(run.states.last(), Some(&H1State::TASK1_GOAL));
//! # Ok::<(), hirl_planner::PlannerError>(())
//! ```
//!
//! ## The design choice a reader may question
//!
//! The planner acts on the most probable macro action of the learned soft policy, not on
//! samples of it, so a run is reproducible and a cycle is certain once a state repeats
//! ([`Outcome::Cycles`]).
//!
//! With a weight per state and nothing else the likelihood has no maximum: the weights of
//! states the demonstrations avoid fall for ever (the gradient there is minus their
//! expected visitation). The fit is therefore a maximum a posteriori under a Gaussian
//! prior ([`PlannerParams::l2`], 0.1 by default; `0` is plain maximum likelihood, stopped
//! by the iteration cap). A prior alone pulls the rewards of states no demonstration
//! visits towards 0, and there the soft policy's entropy — about `ln 3` nats per step of
//! wandering among three macro actions — outweighs finishing (a goal state is worth 0), so
//! the planner cycles from most states. The shared step cost is learned from every
//! demonstrated decision and carries "finish soon" to the states no demonstration visits.
//! `cargo xtask experiment planner` measures the three variants side by side.
//!
//! ## References
//!
//! - The thesis, `../shared/papers/001_8b95805bf4592aca.txt`, §4.3.2, §4.4, §5.1.
//! - B. D. Ziebart, *Modeling Purposeful Adaptive Behavior with the Principle of Maximum
//!   Causal Entropy*, PhD thesis, Carnegie Mellon University, 2010.

#![warn(missing_docs)]

mod error;
mod eval;
mod learn;
mod model;

pub use error::{PlannerError, Result};
pub use eval::{Fold, LeaveOneOut, leave_one_out};
pub use learn::{Outcome, Planner, PlannerFit, PlannerParams, Run, macro_actions};
pub use model::{H1Features, H1Model};

pub use hirl_scene::{H1State, MacroAction};
