//! The PNG figures of `larynx`, drawn in Rust with plotters' bitmap backend
//! and an embedded font (DejaVu Sans): no Python, no system fonts.
//!
//! * [`lateral_png`], [`lateral_sequence_png`]: the lateral (mid-sagittal)
//!   view of one frame document (`model::Frame::lateral`) or of several side
//!   by side (formerly `scripts/plot_lateral.py`);
//! * [`views_png`]: the view of the cords against time and against force of
//!   several `larynx simulate` runs (formerly `scripts/plot_views.py`);
//! * [`block_png`]: the tongue-block benchmark curves (formerly
//!   `scripts/plot_block.py`);
//! * [`snapshot_pngs`]: the three-dimensional deformation snapshots of the
//!   paper's Figs. 19–21 (lateral, down the throat, in line), shaded by the
//!   elements' largest principal stress (`larynx figures snapshots`).
//!
//! [`lateral_cli`], [`views_cli`] and [`block_cli`] take the same arguments
//! as the Python scripts' command lines did (and print what they printed).
//!
//! In `larynx simulate` (`cli::figures`), with `frame_at` as there:
//!
//! ```ignore
//! let peak = frame_at(crate::loading::PEAK_TIME);
//! figures::lateral_png(&frames[peak].lateral, &out.join("lateral.png"))?;
//! let seq = [frame_at(2.0), frame_at(7.0), peak].map(|k| &frames[k].lateral);
//! figures::lateral_sequence_png(&seq, &out.join("lateral_sequence.png"))?;
//! ```
//!
//! and for `scripts/run`: `figures::views_cli(Path::new("out"), &runs)`
//! (writes `out/views.png`) and `figures::block_cli(Path::new("out/block"))`
//! (writes `out/block/tongue_block.png`).

mod canvas;
mod curves;
pub mod discover;
mod lateral;
mod reproduce;
mod snapshots;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

// The whole API is used by the tests; the binary uses a part of it.
#[cfg_attr(not(test), allow(unused_imports))]
pub use curves::{
    block_cli, block_png, read_block_dir, read_views, views_cli, views_png, BLOCK_FILES,
};
#[cfg_attr(not(test), allow(unused_imports))]
pub use lateral::{lateral_cli, lateral_panels_png, lateral_png, lateral_sequence_png};
pub use reproduce::reproduce_figures;
pub use snapshots::snapshot_pngs;

/// What went wrong while reading the data of a figure or drawing it.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The frame document is not a JSON object.
    #[error("the lateral frame document is not a JSON object")]
    NotAnObject,
    /// A required entry of a document is missing.
    #[error("`{field}` is missing: {reason}")]
    MissingField { field: String, reason: String },
    /// An entry of a document has the wrong type, shape or value.
    #[error("`{field}` is invalid: {reason}")]
    InvalidField { field: String, reason: String },
    /// The document has none of the geometric entries: nothing to draw.
    #[error("nothing to draw: the document has none of {0}")]
    NothingToDraw(String),
    /// No frame (or no run) was given.
    #[error("no {0} to draw")]
    Empty(&'static str),
    /// A data file could not be read.
    #[error("{path}: {reason}")]
    Read { path: PathBuf, reason: String },
    /// A column is missing from a CSV file.
    #[error("{path}: column `{column}` is missing")]
    MissingColumn { path: PathBuf, column: String },
    /// The figure file could not be written.
    #[error("{path}: {reason}")]
    Output { path: PathBuf, reason: String },
    /// The embedded font could not be loaded or plotters failed to draw.
    #[error("drawing failed: {0}")]
    Draw(String),
}

/// The embedded DejaVu Sans, parsed once.
pub(crate) fn font() -> Result<&'static ab_glyph::FontRef<'static>, FigureError> {
    use std::sync::OnceLock;
    static FONT: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| ab_glyph::FontRef::try_from_slice(dejavu::sans::regular()).ok())
        .as_ref()
        .ok_or_else(|| FigureError::Draw("the embedded font could not be loaded".into()))
}

pub(crate) fn read_err(path: &Path, e: impl std::fmt::Display) -> FigureError {
    FigureError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}
