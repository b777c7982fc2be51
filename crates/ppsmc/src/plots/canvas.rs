//! Fonts, colours and rendering: one drawing routine per figure ([`Figure`]) drawn on a
//! PNG and an SVG backend, each written to a hidden temporary file and renamed into
//! place.

use std::ffi::OsString;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Font family name under which the embedded DejaVu Sans is registered.
const FAMILY: &str = "sans-serif";

/// Figure title size, pixels.
pub(super) const TITLE_PX: f64 = 30.0;
/// Panel caption size.
pub(super) const CAPTION_PX: f64 = 21.0;
/// Axis description size.
pub(super) const AXIS_DESC_PX: f64 = 18.0;
/// Tick label size.
pub(super) const TICK_PX: f64 = 15.0;
/// Legend text size.
pub(super) const LEGEND_PX: f64 = 15.0;
/// Text size of the notes box.
pub(super) const NOTE_PX: f64 = 17.0;

/// Line colours of the overlaid runs (the "tab10" palette); cycled past ten runs.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Fill of the ±rho envelope.
pub(super) const ENVELOPE_FILL: RGBColor = RGBColor(150, 150, 150);
/// Boundary lines of the envelope and reference lines.
pub(super) const REFERENCE: RGBColor = RGBColor(70, 70, 70);
/// Light grid lines.
pub(super) const GRID: RGBColor = RGBColor(228, 228, 228);
/// Axis lines and frames.
pub(super) const AXIS: RGBColor = RGBColor(60, 60, 60);

/// A cartesian chart of f64 coordinates.
pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The colour of run `k`.
pub(super) fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Registers the embedded DejaVu Sans (regular and bold) as `"sans-serif"`, once per
/// process; later calls return the first call's outcome.
pub(super) fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "cannot load the embedded DejaVu Sans font".to_string())?;
            plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "cannot load the embedded DejaVu Sans Bold font".to_string())
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

/// The regular font at `px` pixels.
pub(super) fn font(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), px, FontStyle::Normal)
}

/// The bold font at `px` pixels.
pub(super) fn bold(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), px, FontStyle::Bold)
}

/// Width of `text` in pixels in the embedded font (an estimate if the font is missing).
pub(super) fn text_width(px: f64, text: &str) -> f64 {
    font(px)
        .box_size(text)
        .map(|(w, _)| f64::from(w))
        .unwrap_or(text.chars().count() as f64 * 0.6 * px)
}

/// `<stem>.<ext>`, appending (a stem such as `fig.v2` keeps its dot).
pub(super) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A figure: one drawing routine for any backend, so that PNG and SVG look the same.
pub(super) trait Figure {
    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// An exclusively created temporary file with a random name in `dir`, ending in
/// `suffix`; on Unix with the permissions a new file gets (0o666 less the umask), not
/// tempfile's 0o600, since figures are meant to be shared like any other output.
fn temp_in(dir: &Path, suffix: &str) -> Result<tempfile::NamedTempFile> {
    let mut b = tempfile::Builder::new();
    b.prefix(".ppsmc-").suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
        .with_context(|| format!("cannot create a temporary file in {}", dir.display()))
}

/// Moves the finished temporary file to `target`.
fn persist(tmp: tempfile::NamedTempFile, target: &Path) -> Result<()> {
    tmp.persist(target)
        .map_err(|e| e.error)
        .with_context(|| format!("cannot write {}", target.display()))?;
    Ok(())
}

/// Draws `fig` on a PNG and an SVG backend and moves both files into place. Each is
/// drawn into a temporary file beside it ([`temp_in`]; the PNG's keeps the `.png`
/// extension, from which the encoder picks the format) and then renamed, so a reader
/// never sees a half-written figure.
pub(super) fn render<F: Figure>(stem: &Path, size: (u32, u32), fig: &F) -> Result<()> {
    ensure_fonts()?;
    let dir = match stem.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;

    let png = with_ext(stem, "png");
    let drawn = (|| -> Result<()> {
        let tmp = temp_in(dir, ".tmp.png")?;
        {
            let png = super::glyphs::Glyphs(BitMapBackend::new(tmp.path(), size));
            let root = png.into_drawing_area();
            fig.draw(&root)?;
            root.present()?;
        }
        persist(tmp, &png)
    })();
    drawn.with_context(|| format!("rendering {}", png.display()))?;

    let svg = with_ext(stem, "svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        fig.draw(&root)
            .with_context(|| format!("rendering {}", svg.display()))?;
        root.present()?;
    }
    let mut tmp = temp_in(dir, ".tmp.svg")?;
    tmp.write_all(text.as_bytes())
        .and_then(|()| tmp.flush())
        .with_context(|| format!("cannot write {}", svg.display()))?;
    persist(tmp, &svg)
}
