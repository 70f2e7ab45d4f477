//! `viewsync`: view-invariant temporal alignment of videos and tracked points.
//!
//! A thin layer: parse the command line, hand each command to its module in [`cmd`], print.
//! Every error is reported on one line in the command line's words ([`errors`]), exit code 2.
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `println!` that returns an error instead of panicking when standard output cannot be
/// written (a full disk, `/dev/full`, a closed pipe): the one standard-output policy of every
/// command. A closed pipe (`viewsync … | head -1`) then ends the command quietly ([`main`]).
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($t)*).map_err(crate::StdoutError)?;
    }};
}

/// A failed write to standard output.
#[derive(Debug)]
pub(crate) struct StdoutError(pub std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write to standard output: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

mod args;
mod cmd;
mod errors;
mod progress;

#[derive(Parser)]
#[command(
    name = "viewsync",
    version,
    about = "View-invariant alignment of video sequences (Rao et al., ICCV 2003, and beyond)"
)]
struct Cli {
    /// Worker threads (default: all cores; more than the cores are not used).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Align track B to track A and write the warping path.
    Align(cmd::align::AlignArgs),
    /// Generate a two-view case with known ground truth.
    Synth(cmd::synth::SynthArgs),
    /// Score an alignment against ground truth (JSON on stdout).
    Score(cmd::score::ScoreArgs),
    /// Evaluate methods × noise × seeds on generated cases and print the table.
    Eval(cmd::eval::EvalArgs),
    /// Synthesise a case from bundled data, align it, write plots and scores.
    Demo(cmd::demo::DemoArgs),
    /// Time each kernel at several sizes, beside the naive reference (one thread).
    Bench(cmd::bench::BenchArgs),
    /// Synchronise N tracks onto one reference timeline (all pairs, consistency check).
    Sync(cmd::sync::SyncArgs),
    /// Write a sync folder's synchronized player (OUT/player.html) again and print its address.
    View(cmd::player::ViewArgs),
    /// Recognise an action by view-invariant matching against a labelled library.
    Recognize(cmd::recognize::RecognizeArgs),
    /// Compare a trainee with a master: pauses, tempo, movements that differ (report.json/html).
    Coach(cmd::coach::CoachArgs),
    /// Convert pose-estimator output (OpenPose folder, COCO JSON, DeepLabCut CSV) to a track CSV.
    Convert(cmd::convert::ConvertArgs),
    /// Body keypoints from a real video (MediaPipe Pose, offline), one person followed.
    Pose(cmd::pose::PoseArgs),
    /// Track points through a video with mean shift (markers, high-contrast points; for people
    /// use `pose`): writes a track CSV with confidence.
    Track(cmd::track::TrackArgs),
    /// Render synchronized videos side by side (mosaic MP4) and a key-frame strip.
    Render(cmd::render::RenderArgs),
    /// The keypoints kept for videos already posed: `viewsync cache clear`, `viewsync cache dir`.
    Cache(cmd::cache::CacheArgs),
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        // The reader went away (`| head`): nothing left to tell it, and no error of ours.
        Err(e)
            if e.downcast_ref::<StdoutError>()
                .is_some_and(|s| s.0.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("viewsync: error: {}", errors::render(&e));
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    let t = cli.threads;
    match cli.command {
        Command::Align(a) => cmd::align::run(a, t),
        Command::Synth(s) => cmd::synth::run(s),
        Command::Score(s) => cmd::score::run(s),
        Command::Eval(e) => cmd::eval::run(e, t),
        Command::Demo(d) => cmd::demo::run(&d.output, d.seed, args::par(t)),
        Command::Bench(b) => cmd::bench::run(b, t),
        Command::Sync(a) => cmd::sync::run(a, t),
        Command::View(a) => cmd::player::run(a),
        Command::Recognize(a) => cmd::recognize::run(a, t),
        Command::Coach(a) => cmd::coach::run(a, t),
        Command::Convert(c) => cmd::convert::run(c),
        Command::Pose(a) => cmd::pose::run(a),
        Command::Track(a) => cmd::track::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Cache(a) => cmd::cache::run(a),
    }
}
