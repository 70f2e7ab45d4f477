//! A trainee compared with a master (run from the repository root): here two views of one
//! performance, so the findings are about the views, not the movement.
//!
//! ```text
//! cargo run --release -p viewsync-pipeline --example coach
//! ```
use std::error::Error;
use std::path::Path;
use viewsync_io::track::{load_track, TrackOptions};
use viewsync_pipeline::coach::coach;
use viewsync_pipeline::{AlignOptions, Aligner};

fn main() -> Result<(), Box<dyn Error>> {
    let dir = Path::new("data/real/pose2sim_demo/keypoints");
    let master = load_track(&dir.join("cam01.csv"), &TrackOptions::default())?.track;
    let trainee = load_track(&dir.join("cam04.csv"), &TrackOptions::default())?.track;
    // The default method (coaching needs its geometry); 60 frames a second for the durations.
    let analysis = coach(&master, &trainee, None, &Aligner::new(AlignOptions::default()), 60.0)?;
    let report = &analysis.report;
    println!(
        "{} pauses, {} slower, {} faster, {} deviations",
        report.pauses.len(),
        report.slower.len(),
        report.faster.len(),
        report.deviations.len()
    );
    for f in &report.findings {
        println!("- {f}");
    }
    Ok(())
}
