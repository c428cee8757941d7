//! Reading inputs and writing outputs, with the file named in every error.

use anyhow::{Context, Result};
use hirl_gridworld::GridWorld;
use hirl_mdp::FiniteMdp;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Reads a whole text file.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))
}

/// An MDP file as read.
pub(crate) enum ModelFile {
    /// A grid domain (a RON document `Grid(...)`).
    Grid(GridWorld),
    /// A tabular model: the RON spec or Gymnasium JSON.
    Table(FiniteMdp),
}

/// Reads an MDP file: for `.ron` files a grid domain or the RON spec, Gymnasium JSON
/// otherwise.
pub(crate) fn load_model(path: &Path) -> Result<ModelFile> {
    let text = read_text(path)?;
    let is_ron = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ron"));
    let named = || path.display().to_string();
    Ok(if is_ron && hirl_gridworld::looks_like_domain(&text) {
        ModelFile::Grid(hirl_gridworld::parse_domain(&text).with_context(named)?)
    } else if is_ron {
        ModelFile::Table(hirl_mdp::parse_ron(&text).with_context(named)?)
    } else {
        ModelFile::Table(hirl_mdp::parse_json(&text).with_context(named)?)
    })
}

/// Loads a tabular MDP: a grid domain compiled to its table, or a tabular model.
pub(crate) fn load_mdp(path: &Path) -> Result<FiniteMdp> {
    match load_model(path)? {
        ModelFile::Grid(world) => FiniteMdp::from_model(&world).with_context(|| path.display().to_string()),
        ModelFile::Table(mdp) => Ok(mdp),
    }
}

/// Writes `value` as one JSON document and a newline to stdout.
pub(crate) fn print_json<T: Serialize>(value: &T) -> Result<()> {
    let mut text = serde_json::to_string(value).context("cannot encode the result as JSON")?;
    text.push('\n');
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        // a closed pipe (`hirl ... | head`) is not an error of ours
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(e).context("cannot write to stdout"),
    }
}
