//! What the end-to-end tests of `hirl` share: running the binary, scratch files, and the
//! check that a bad input gives one `error:` line and exit status 2.

// Each test binary compiles this module and uses only part of it.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository's `fixtures/` directory.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

/// The command `hirl args`, for a test to set up further (its folder, its stdout).
pub fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hirl"));
    c.args(args);
    c
}

/// Runs `hirl` with `args`; returns (exit code, stdout, stderr).
pub fn hirl(args: &[&str]) -> (i32, String, String) {
    let out = command(args).output().expect("run hirl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// Runs `hirl` with `args`, which must succeed; returns its output as JSON.
pub fn run_ok(args: &[&str]) -> Value {
    let (code, stdout, stderr) = hirl(args);
    assert_eq!(code, 0, "args {args:?}: stderr {stderr}");
    serde_json::from_str(&stdout).unwrap()
}

/// A scratch directory unique to this test binary and process.
pub fn scratch_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "hirl-cli-{}-test-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scratch file holding `contents` (text or bytes), unique to this test binary and
/// process.
pub fn scratch(name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = scratch_dir().join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

/// Checks that `args` fail with status 2, print nothing on stdout and exactly one stderr
/// line that starts with `error: ` and contains every fragment of `expected`.
pub fn check_error(args: &[&str], expected: &[&str]) {
    let (code, stdout, stderr) = hirl(args);
    assert_eq!(code, 2, "args {args:?}: stderr {stderr}");
    assert!(stdout.is_empty(), "args {args:?}: stdout {stdout}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "args {args:?}: stderr {stderr:?}");
    assert!(lines[0].starts_with("error: "), "{}", lines[0]);
    for frag in expected {
        assert!(lines[0].contains(frag), "{:?} lacks {frag:?}", lines[0]);
    }
}

/// `p` as a command-line argument.
pub fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Checks that `args` fail with status 2, print nothing on stdout and exactly the one
/// stderr line `expected`.
pub fn check_error_is(args: &[&str], expected: &str) {
    let (code, stdout, stderr) = hirl(args);
    assert_eq!(code, 2, "args {args:?}: stderr {stderr}");
    assert!(stdout.is_empty(), "args {args:?}: stdout {stdout}");
    assert_eq!(stderr, format!("{expected}\n"), "args {args:?}");
}

/// The Gymnasium JSON layout of the grid domain in `path`, compiled by hirl-gridworld.
pub fn gymnasium_layout_of(path: &Path) -> String {
    let world = hirl_gridworld::parse_domain(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mdp = hirl_mdp::FiniteMdp::from_model(&world).unwrap();
    serde_json::to_string(&hirl_mdp::spec::TabularSpec::from_mdp(world.name(), &mdp)).unwrap()
}
