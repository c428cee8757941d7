//! One module per subcommand.

pub(crate) mod irl;
pub(crate) mod solve;
