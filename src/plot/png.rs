//! PNG export: the SVG of [`super::svg`] rasterised by resvg (pure Rust) at a scale, so a PNG
//! shows exactly what the SVG and the report show. Text uses the system fonts (DejaVu Sans where
//! installed); without any font the labels are missing, which [`render`] reports.

use std::sync::OnceLock;

use resvg::{tiny_skia, usvg};

fn fonts() -> &'static std::sync::Arc<usvg::fontdb::Database> {
    static DB: OnceLock<std::sync::Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_system_fonts();
        std::sync::Arc::new(db)
    })
}

/// Largest PNG, pixels (64 megapixels, 256 MB of RGBA while it is drawn).
pub const MAX_PIXELS: u64 = 64 << 20;

/// The share of `svg`'s pixels drawn in colour once rasterised (chroma above 60 of 255): the
/// series, since frames, grids, text and backgrounds are grey. A figure whose data did not draw
/// has none (the report's rendering check without a browser).
pub fn coloured_fraction(svg: &str) -> Result<f64, String> {
    let png = render(svg, 1.0)?;
    let pixmap = tiny_skia::Pixmap::decode_png(&png).map_err(|e| format!("the rendered PNG could not be read back: {e}"))?;
    let coloured = pixmap
        .pixels()
        .iter()
        .filter(|p| {
            let (r, g, b) = (p.red(), p.green(), p.blue());
            r.max(g).max(b) - r.min(g).min(b) > 60
        })
        .count();
    Ok(coloured as f64 / pixmap.pixels().len().max(1) as f64)
}

/// PNG bytes of `svg` at `scale` (2 = twice the SVG's pixel size, the window's "2x" export).
pub fn render(svg: &str, scale: f32) -> Result<Vec<u8>, String> {
    if fonts().is_empty() {
        return Err("no system fonts were found for the PNG's labels (install fonts-dejavu-core, or save as SVG)".into());
    }
    let opt = usvg::Options { fontdb: fonts().clone(), ..usvg::Options::default() };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| format!("the plot's SVG could not be read for the PNG: {e}"))?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or("the PNG would be empty")?;
    let pixels = u64::from(size.width()) * u64::from(size.height());
    if pixels > MAX_PIXELS {
        return Err(format!(
            "the PNG would be {} x {} px, more than the limit of {} megapixels (lower --width or --scale)",
            size.width(),
            size.height(),
            MAX_PIXELS >> 20
        ));
    }
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("the PNG would be too large")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| format!("PNG encoding failed: {e}"))
}
