//! SVG to PNG in-process (resvg), so figures need nothing outside Cargo: no `rsvg-convert`, no
//! system fonts. The text font, DejaVu Sans (Bitstream Vera licence, `bench-reproduce/assets/fonts`), is
//! compiled in and stands for the generic `sans-serif` the plots ask for, so a PNG looks the same
//! on a bare CI machine as on a desktop.

use std::sync::OnceLock;

use resvg::{tiny_skia, usvg};

const DEJAVU_SANS: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn options() -> &'static usvg::Options<'static> {
    static OPTIONS: OnceLock<usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut opt = usvg::Options::default();
        let db = opt.fontdb_mut();
        db.load_font_data(DEJAVU_SANS.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        opt.font_family = "DejaVu Sans".into();
        opt
    })
}

/// Rasterises `svg` at `width_px` wide (height in proportion) and encodes it as PNG.
pub fn svg_to_png(svg: &str, width_px: u32) -> Result<Vec<u8>, String> {
    let tree = usvg::Tree::from_str(svg, options()).map_err(|e| format!("SVG not readable: {e}"))?;
    let size = tree.size();
    let scale = width_px as f32 / size.width().max(1.0);
    let height_px = (size.height() * scale).ceil().max(1.0) as u32;
    let mut pixmap = tiny_skia::Pixmap::new(width_px.max(1), height_px)
        .ok_or_else(|| format!("no {width_px}×{height_px} pixmap"))?;
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| format!("PNG encoding: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_rasterises_with_its_text() {
        let with_text = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="50" font-family="sans-serif"><rect width="200" height="50" fill="#fff"/><text x="10" y="30" font-size="20">Speed 60 km/h</text></svg>"##;
        let blank = r##"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="50"><rect width="200" height="50" fill="#fff"/></svg>"##;
        let a = svg_to_png(with_text, 400).expect("png");
        let b = svg_to_png(blank, 400).expect("png");
        assert_eq!(&a[1..4], b"PNG");
        // Width 400 → height 100, read back from the IHDR chunk.
        assert_eq!(u32::from_be_bytes([a[16], a[17], a[18], a[19]]), 400);
        assert_eq!(u32::from_be_bytes([a[20], a[21], a[22], a[23]]), 100);
        // The text drew something: the compiled-in font was found for "sans-serif".
        let dark = |png: &[u8]| {
            let mut p = tiny_skia::Pixmap::decode_png(png).expect("decode");
            p.pixels_mut().iter().filter(|c| c.red() < 128).count()
        };
        assert!(dark(&a) > 200, "{} dark pixels", dark(&a));
        assert_eq!(dark(&b), 0);
        assert!(svg_to_png("not svg", 100).is_err());
    }
}
