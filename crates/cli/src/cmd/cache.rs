//! `viewsync cache`: the keypoints kept for videos already posed (`pose`, and every command
//! that reads a video): where they are, and emptying them.
use anyhow::Result;
use clap::{Args, Subcommand};
use std::process::ExitCode;
use viewsync_vision::pose::{cache, CacheUse};

#[derive(Args)]
pub struct CacheArgs {
    #[command(subcommand)]
    pub action: CacheAction,
}

#[derive(Subcommand)]
pub enum CacheAction {
    /// Remove every cached keypoint file (the next command on a video computes them again).
    Clear,
    /// Print the cache folder.
    Dir,
}

pub fn run(args: CacheArgs) -> Result<ExitCode> {
    match args.action {
        CacheAction::Dir => match cache::pose_dir(&CacheUse::Default) {
            Some(d) => outln!("{}", d.display()),
            None => anyhow::bail!("no cache folder: set {} or HOME", cache::CACHE_ENV),
        },
        CacheAction::Clear => {
            let (n, bytes) = cache::clear(&CacheUse::Default)?;
            let dir = cache::pose_dir(&CacheUse::Default).map_or("(none)".into(), |d| d.display().to_string());
            outln!(
                "removed {n} cached keypoint file(s), {:.1} MB, from {dir}",
                bytes as f64 / 1e6
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
