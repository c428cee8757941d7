//! One module per subcommand.

pub(crate) mod hierarchy;
pub(crate) mod inspect;
pub(crate) mod irl;
pub(crate) mod nav;
pub(crate) mod partition;
pub(crate) mod solve;
pub(crate) mod subgoals;
