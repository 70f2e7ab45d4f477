//! `OUT/player.html` (written by `sync` with videos) and `viewsync view OUT/` (the page again,
//! from `OUT/player.json`).
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_pipeline::sync::SyncResult;
use viewsync_report::player::{PlayerCamera, PlayerData};
use viewsync_types::Track;

/// `path` relative to the folder `from` (both made absolute), as a URL path: how the page
/// finds the videos from its own folder.
fn relative_url(path: &Path, from: &Path) -> String {
    let abs =
        |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| std::env::current_dir().unwrap_or_default().join(p));
    let (p, f) = (abs(path), abs(from));
    let pc: Vec<_> = p.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = pc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), fc.len() - common).collect();
    parts.extend(pc[common..].iter().map(|c| c.as_os_str().to_string_lossy().to_string()));
    parts
        .iter()
        .map(|s| {
            s.replace('%', "%25")
                .replace('#', "%23")
                .replace('?', "%3F")
                .replace(' ', "%20")
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// The player's data for `r` (the sync of `tracks`, whose videos are `videos`), the page to be
/// in `final_dir`.
pub fn data(tracks: &[(String, Track)], videos: &[PathBuf], r: &SyncResult, final_dir: &Path) -> Result<PlayerData> {
    let reference = r.reference;
    let ref_track = &tracks[reference].1;
    let ref_frames = &ref_track.frames;
    let mut order = vec![reference];
    order.extend((0..tracks.len()).filter(|&s| s != reference && !r.is_misfit(s)));
    let mut cameras = Vec::new();
    let mut fps_ref = None;
    for s in order {
        let (name, track) = &tracks[s];
        let video = &videos[s];
        let info = viewsync_io::video::probe(video)?;
        let times = match viewsync_io::video::frame_times(video)? {
            Some(t) => t.iter().map(|x| x - t[0]).collect(),
            None => (0..info.frames.unwrap_or(track.len()))
                .map(|k| k as f64 / info.fps)
                .collect::<Vec<f64>>(),
        };
        if s == reference {
            fps_ref = Some(ref_track.time_base().map_or(info.fps, |t| t.fps));
        }
        let map: Vec<f64> = if s == reference {
            ref_frames.iter().map(|&f| f as f64).collect()
        } else {
            r.from_reference(s, ref_frames).frame_b
        };
        // The track's points at each of the video's frames.
        let np = track.points.len();
        let mut xy = vec![Vec::new(); times.len()];
        for (i, &f) in track.frames.iter().enumerate() {
            if let Some(row) = usize::try_from(f).ok().and_then(|f| xy.get_mut(f)) {
                *row = (0..np)
                    .map(|p| {
                        let c = track.coords[i * np + p];
                        c[0].is_finite().then_some([c[0] as f32, c[1] as f32])
                    })
                    .collect();
            }
        }
        let q = r.offsets.as_ref().map(|o| o.sequences[s]);
        let confidence = q.map_or_else(
            || {
                let c: Vec<f64> = r
                    .pairs
                    .iter()
                    .filter(|(a, b, _)| *a == s || *b == s)
                    .map(|(_, _, o)| o.confidence())
                    .collect();
                c.iter().sum::<f64>() / c.len().max(1) as f64
            },
            |q| q.confidence,
        );
        cameras.push(PlayerCamera::new(
            name.clone(),
            relative_url(video, final_dir),
            times,
            map,
            q.map(|q| (q.offset, q.rate)),
            confidence,
            track.points.clone(),
            xy,
        ));
    }
    let mut table = vec![(
        "median consistency error, frames".to_string(),
        format!("{:.3}", r.median_consistency()),
    )];
    for t in &r.consistency {
        table.push((
            format!("triple {}", t.names.join(", ")),
            format!("median {:.3} frames", t.median_error),
        ));
    }
    if let Some(o) = &r.offsets {
        for (a, b, e) in &o.pair_residuals {
            table.push((
                format!("pair {} vs {}", r.names[*a], r.names[*b]),
                format!("residual {e:.3} frames"),
            ));
        }
    }
    for m in &r.misfits {
        table.push((format!("inconsistent: {}", r.names[m.sequence]), "left out".into()));
    }
    Ok(PlayerData::new(
        r.names[reference].clone(),
        fps_ref.unwrap_or(30.0),
        ref_frames.len(),
        cameras,
        table,
    ))
}

/// Writes `dir/player.json` and `dir/player.html`.
pub fn write(dir: &Path, data: &PlayerData) -> Result<()> {
    viewsync_io::atomic::write_bytes(&dir.join("player.json"), serde_json::to_string(data)?.as_bytes())?;
    viewsync_report::player::write(&dir.join("player.html"), data)?;
    Ok(())
}

/// Arguments of `viewsync view`.
#[derive(Args)]
pub struct ViewArgs {
    /// A `sync -o OUT` folder made with videos: writes OUT/player.html again from OUT/player.json
    /// and prints its address.
    pub dir: PathBuf,
}

/// `viewsync view OUT/`.
pub fn run(args: ViewArgs) -> Result<ExitCode> {
    let json = args.dir.join("player.json");
    if !json.is_file() {
        bail!(
            "{}: no player.json: run `viewsync sync … -o {}` with videos first",
            json.display(),
            args.dir.display()
        );
    }
    let text = std::fs::read_to_string(&json).with_context(|| format!("{}: cannot read", json.display()))?;
    let data: PlayerData = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}:{}: not a player.json: {e}", json.display(), e.line()))?;
    let page = args.dir.join("player.html");
    viewsync_report::player::write(&page, &data)?;
    let abs = std::fs::canonicalize(&page).unwrap_or(page);
    outln!("file://{}", abs.display());
    Ok(ExitCode::SUCCESS)
}
