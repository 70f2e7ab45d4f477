//! Text on images (labels of mosaics and strips) with the bundled font.
use image::RgbImage;
use plotters::prelude::*;

/// Draws `s` at `(x, y)` (top-left) in white, `size` px high, with the bundled font.
pub fn draw_text(img: &mut RgbImage, x: i32, y: i32, s: &str, size: f64) {
    crate::plot::ensure_font();
    let (w, h) = img.dimensions();
    let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
    let style = (crate::plot::FONT_FAMILY, size).into_font().color(&WHITE);
    // Only labels are lost if the font failed to load.
    let _ = root.draw_text(s, &style, (x, y));
    let _ = root.present();
}
