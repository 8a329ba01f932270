//! The embedded font: DejaVu Sans, registered once with plotters' `ab_glyph` text renderer.

use std::sync::OnceLock;

/// Family name every figure uses for its text.
///
/// Written as a CSS font list so the SVG files (which carry real `<text>` elements with this
/// `font-family`) fall back to a generic sans-serif face where DejaVu Sans is not installed. The
/// PNG files are rasterized with the embedded DejaVu Sans, registered under this name.
pub const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Register the embedded font under [`FONT_FAMILY`] (and under `sans-serif`, which plotters uses
/// for text whose style is not set explicitly). Idempotent and thread-safe; returns whether the
/// font is available.
pub(crate) fn ensure_registered() -> bool {
    *REGISTERED.get_or_init(|| {
        let bytes = dejavu::sans::regular();
        let normal = plotters::style::FontStyle::Normal;
        plotters::style::register_font(FONT_FAMILY, normal, bytes).is_ok()
            && plotters::style::register_font("sans-serif", normal, bytes).is_ok()
    })
}
