//! The coach's self-contained HTML report (the paper's Figs. 10–11): findings, the warping path,
//! speed and difference along the trainee's frames, per-point residuals; plots inline as SVG.
use crate::ReportError as AppError;
use viewsync_pipeline::coach::Analysis;

fn svg_err(e: impl std::fmt::Display) -> AppError {
    AppError::Plot {
        file: "report.html".into(),
        message: e.to_string(),
    }
}

/// The self-contained HTML report: findings, the warping path (Fig. 10), speed and difference
/// along the trainee's frames (Fig. 11), and the per-point breakdown; plots are inline SVG.
pub fn html(a: &Analysis, master: &str, trainee: &str) -> Result<String, AppError> {
    use plotters::prelude::*;
    crate::plot::ensure_font();
    let n = a.master_time.len();
    let mut path_svg = String::new();
    {
        let root = SVGBackend::with_string(&mut path_svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(svg_err)?;
        let mmax = a.master_time.iter().copied().fold(1.0, f64::max);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                "warping path: master time of each trainee frame",
                (crate::plot::FONT_FAMILY, 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..n as f64, 0f64..mmax)
            .map_err(svg_err)?;
        ch.configure_mesh()
            .x_desc("trainee frame")
            .y_desc("master frame")
            .draw()
            .map_err(svg_err)?;
        for p in &a.report.pauses {
            ch.draw_series(std::iter::once(Rectangle::new(
                [(p.start as f64, 0.0), (p.end as f64, mmax)],
                RGBColor(255, 200, 120).mix(0.5).filled(),
            )))
            .map_err(svg_err)?;
        }
        ch.draw_series(LineSeries::new(
            a.master_time.iter().enumerate().map(|(j, &m)| (j as f64, m)),
            RED.stroke_width(2),
        ))
        .map_err(svg_err)?;
        root.present().map_err(svg_err)?;
    }
    let mut diff_svg = String::new();
    {
        let root = SVGBackend::with_string(&mut diff_svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(svg_err)?;
        let top = a.deviation_level.iter().copied().fold(2.0, f64::max).min(10.0);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                "difference (1 = threshold) and speed ratio along the trainee",
                (crate::plot::FONT_FAMILY, 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..n as f64, 0f64..top)
            .map_err(svg_err)?;
        ch.configure_mesh().x_desc("trainee frame").draw().map_err(svg_err)?;
        ch.draw_series(LineSeries::new(
            a.deviation_level
                .iter()
                .enumerate()
                .map(|(j, &v)| (j as f64, v.min(top))),
            BLUE.stroke_width(2),
        ))
        .map_err(svg_err)?
        .label("difference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        ch.draw_series(LineSeries::new(
            a.ratio.iter().enumerate().map(|(j, &v)| (j as f64, v.clamp(0.0, top))),
            GREEN.stroke_width(2),
        ))
        .map_err(svg_err)?
        .label("speed ratio")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN.stroke_width(2)));
        ch.draw_series(LineSeries::new([(0.0, 1.0), (n as f64, 1.0)], BLACK.mix(0.4)))
            .map_err(svg_err)?;
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(svg_err)?;
        root.present().map_err(svg_err)?;
    }
    let esc = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let findings: String = a
        .report
        .findings
        .iter()
        .map(|f| format!("<li>{}</li>", esc(f)))
        .collect();
    let mut pts = a.report.per_point.clone();
    pts.sort_by(|x, y| y.1.total_cmp(&x.1));
    let rows: String = pts
        .iter()
        .map(|(p, v)| format!("<tr><td>{}</td><td>{v:.2}</td></tr>", esc(p)))
        .collect();
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>viewsync coaching report</title>\
<style>body{{font-family:sans-serif;max-width:1350px;margin:2em auto}}.plots{{display:flex;gap:1em;flex-wrap:wrap}}td,th{{padding:2px 10px;text-align:left}}</style></head>\
<body><h1>Coaching report</h1><p>Master: <code>{}</code><br>Trainee: <code>{}</code></p><h2>Findings</h2><ul>{findings}</ul>\
<div class=\"plots\"><div>{path_svg}</div><div>{diff_svg}</div></div>\
<h2>Per point</h2><p>Median distance (px) of each trainee point to the master's epipolar line; residual scale {:.2} px.</p>\
<table><tr><th>point</th><th>median residual (px)</th></tr>{rows}</table></body></html>\n",
        esc(master),
        esc(trainee),
        a.report.noise_px
    ))
}
