//! `symdyn sweep-merge DIR`: joins the shards of a sharded sweep.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `symdyn sweep-merge`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The directory the shards wrote to.
    pub dir: PathBuf,
}

impl Args {
    /// Checks every shard is there and complete, then writes the merged CSV.
    pub fn run(self) -> ExitCode {
        super::finish(
            crate::sweep::merge(&self.dir)
                .map(|(path, n)| format!("{n} cases -> {}\n", path.display())),
        )
    }
}
