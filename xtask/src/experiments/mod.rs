//! `cargo xtask experiment NAME`: the experiments of the two documents.
//!
//! Each experiment writes to `target/experiments/NAME/` (or `--out DIR`): `config.json`
//! (the resolved configuration, seed included), `report.md` (every measured number beside
//! the figure the document reports), `metrics.json`, and figures as SVG and PNG.

mod branches;
mod four_rooms;
mod hierarchy;
mod maxent_recovery;
mod nav;
mod planner;
mod scene;
mod subgoal_common;
mod three_rooms;
mod three_rooms_transfer;
mod two_rooms;

use crate::util::{write_atomic, write_json};
use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// Arguments of `experiment`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The experiment to run (`cargo xtask experiment list` lists them).
    name: String,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (default target/experiments/NAME).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// What an experiment gets: its seed and where to write.
#[allow(dead_code)] // used by the experiments as they are added
pub(crate) struct Context {
    pub(crate) seed: u64,
    pub(crate) out: PathBuf,
}

#[allow(dead_code)]
impl Context {
    /// Path of an output file.
    pub(crate) fn path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }
    /// Writes a JSON output file.
    pub(crate) fn write_json<T: serde::Serialize>(&self, file: &str, value: &T) -> Result<()> {
        write_json(&self.path(file), value)
    }
    /// Writes a text output file.
    pub(crate) fn write_text(&self, file: &str, text: &str) -> Result<()> {
        write_atomic(&self.path(file), text.as_bytes())
    }
    /// The output directory.
    pub(crate) fn dir(&self) -> &Path {
        &self.out
    }
}

/// One registered experiment.
pub(crate) struct Experiment {
    pub(crate) name: &'static str,
    pub(crate) about: &'static str,
    pub(crate) run: fn(&Context) -> Result<()>,
}

/// Every experiment, in the order they are listed.
const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "two-rooms",
        about: "subgoal paper §III.A: count metric and gradient ratio on the two-room world (figure 1)",
        run: two_rooms::run,
    },
    Experiment {
        name: "three-rooms",
        about: "subgoal paper §VI: exhaustive vs Monte Carlo subgoals on the stairway world (figure 4)",
        run: three_rooms::run,
    },
    Experiment {
        name: "four-rooms",
        about: "subgoals of the four-rooms world over several start/goal pairs, beside betweenness",
        run: four_rooms::run,
    },
    Experiment {
        name: "three-rooms-transfer",
        about: "subgoal paper §IV–VI: options and partitions from the first task, learning 20 new tasks",
        run: three_rooms_transfer::run,
    },
    Experiment {
        name: "maxent-recovery",
        about: "MaxEnt IRL recovers known grid rewards: EVD, policy agreement, visitation gap vs demonstrations",
        run: maxent_recovery::run,
    },
    Experiment {
        name: "scene",
        about: "the table-setting world: room, zones, feature maps, recorded paths, demonstrator round trip",
        run: scene::run,
    },
    Experiment {
        name: "nav",
        about: "H3: MaxEnt IRL cost map from walking paths, leave-one-out NLL and Hausdorff distance vs baselines",
        run: nav::run,
    },
    Experiment {
        name: "branches",
        about: "H2: the six option branches, leave-one-out per branch and feature set (figure 5.1)",
        run: branches::run,
    },
    Experiment {
        name: "planner",
        about: "H1: the macro planner learned by MaxEnt IRL from H1 sequences, leave-one-out per task",
        run: planner::run,
    },
    Experiment {
        name: "hierarchy",
        about: "the whole model: H1, H2 and H3 from recordings, runs beside the recordings, leave-one-out",
        run: hierarchy::run,
    },
];

pub(crate) fn run(args: &Args) -> Result<()> {
    if args.name == "list" {
        if EXPERIMENTS.is_empty() {
            println!("no experiments yet");
        }
        for e in EXPERIMENTS {
            println!("{:<24} {}", e.name, e.about);
        }
        return Ok(());
    }
    let Some(exp) = EXPERIMENTS.iter().find(|e| e.name == args.name) else {
        let names: Vec<&str> = EXPERIMENTS.iter().map(|e| e.name).collect();
        bail!(
            "unknown experiment {:?}; available: {}",
            args.name,
            if names.is_empty() {
                "none yet".to_owned()
            } else {
                names.join(", ")
            }
        );
    };
    let ctx = Context {
        seed: args.seed,
        out: crate::output_dir(args.out.as_ref(), exp.name),
    };
    std::fs::create_dir_all(&ctx.out)?;
    (exp.run)(&ctx)?;
    println!("wrote {}", ctx.out.display());
    Ok(())
}
