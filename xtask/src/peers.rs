//! The Python references of `../shared/peers`: locating them and their interpreter.

use crate::util::workspace_root;
use anyhow::{Context, Result, bail};
use serde::de::DeserializeOwned;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The peers folder: `$HIRL_PEERS`, or `../shared/peers` beside the workspace.
pub(crate) fn peers_dir() -> Result<PathBuf> {
    let dir = match std::env::var_os("HIRL_PEERS") {
        Some(d) => PathBuf::from(d),
        None => workspace_root().join("..").join("shared").join("peers"),
    };
    if !dir.join("setup.sh").is_file() {
        bail!(
            "{}: no setup.sh here; set HIRL_PEERS to the peers folder",
            dir.display()
        );
    }
    Ok(dir)
}

/// Sets up the reference virtualenv with the peers' `setup.sh` and returns its python.
pub(crate) fn python(peers: &Path) -> Result<PathBuf> {
    eprintln!("setting up the Python references ({}/setup.sh) ...", peers.display());
    let out = Command::new("bash")
        .arg(peers.join("setup.sh"))
        .output()
        .context("cannot run bash setup.sh")?;
    if !out.status.success() {
        bail!("setup.sh failed: {}", String::from_utf8_lossy(&out.stderr).trim());
    }
    let py = String::from_utf8(out.stdout)?
        .trim()
        .lines()
        .last()
        .unwrap_or_default()
        .to_owned();
    if py.is_empty() {
        bail!("setup.sh printed no python path");
    }
    Ok(PathBuf::from(py))
}

/// Runs one of the project's Python scripts (under `xtask/python/`) with `args`, its
/// output passed through.
pub(crate) fn run_script(python: &Path, script: &str, args: &[&OsStr]) -> Result<()> {
    let path = workspace_root().join("xtask").join("python").join(script);
    let status = Command::new(python)
        .arg(&path)
        .args(args)
        .status()
        .with_context(|| format!("cannot run {}", path.display()))?;
    if !status.success() {
        bail!("{script} failed with {status}");
    }
    Ok(())
}

/// What a comparison's reference script measured.
pub(crate) struct PeerRun<T> {
    /// The peers folder.
    pub(crate) peers: PathBuf,
    /// The script's scratch folder (`OUT/NAME-peer`), holding the files it wrote.
    pub(crate) scratch: PathBuf,
    /// Its `NAME_peer.json`.
    pub(crate) measured: T,
}

/// Sets up the references and runs `xtask/python/compare_NAME.py PEERS SCRATCH ARGS...`
/// with their python, `SCRATCH` being `out/NAME-peer`; returns what it wrote to
/// `SCRATCH/NAME_peer.json`.
pub(crate) fn run_peer<T: DeserializeOwned>(name: &str, out: &Path, args: &[&OsStr]) -> Result<PeerRun<T>> {
    let peers = peers_dir()?;
    let py = python(&peers)?;
    let scratch = out.join(format!("{name}-peer"));
    let mut script_args = vec![peers.as_os_str(), scratch.as_os_str()];
    script_args.extend_from_slice(args);
    run_script(&py, &format!("compare_{name}.py"), &script_args)?;
    let file = format!("{name}_peer.json");
    let path = scratch.join(&file);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {file}"))?;
    let measured = serde_json::from_str(&text).with_context(|| path.display().to_string())?;
    Ok(PeerRun {
        peers,
        scratch,
        measured,
    })
}
