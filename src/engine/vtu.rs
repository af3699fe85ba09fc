//! ParaView output: VTK XML unstructured grids (`.vtu`) and time-series
//! collections (`.pvd`), written as plain ASCII XML without any external crate.
//!
//! * [`write_unstructured_grid`] writes one frame: `Float64` points, `Int64`
//!   connectivity and offsets, `UInt8` cell types, and any number of named
//!   point and cell arrays ([`DataArray`], 1 or 3 components);
//!   [`write_unstructured_grid_with_fields`] adds the grid's `<FieldData>`:
//!   one-tuple arrays of values for the whole frame ([`FieldArray`]:
//!   `Float64`, or `Int64` for integers and Booleans as 0/1).
//! * [`write_pvd`] writes a collection that lists the frames with their times
//!   and file names relative to the `.pvd`, so ParaView opens the whole time
//!   series at once.
//!
//! Numbers are written with Rust's shortest round-trip formatting (`{:e}`), so
//! a reader parsing the text gets back exactly the same `f64`. Both writers
//! check their input completely before touching the file system, and write to
//! a temporary file in the target directory that is renamed over the target
//! only once it is complete: a failure never leaves a truncated or half-written
//! file behind (an existing file stays as it was).
//!
//! Hexahedra use the VTK_HEXAHEDRON node order, which is also the order of
//! [`crate::engine::mesh`]: nodes 0-3 the bottom face counter-clockwise, 4-7 the top
//! face in the same order.

use crate::error::{Error, Result};
use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// VTK_VERTEX.
pub const VTK_VERTEX: u8 = 1;
/// VTK_LINE.
pub const VTK_LINE: u8 = 3;
/// VTK_POLY_LINE.
pub const VTK_POLY_LINE: u8 = 4;
/// VTK_QUAD.
pub const VTK_QUAD: u8 = 9;
/// VTK_HEXAHEDRON.
pub const VTK_HEXAHEDRON: u8 = 12;

/// One cell of an unstructured grid; the indices refer to the `points` slice.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Cell {
    /// VTK_VERTEX (1): a single point.
    Vertex(usize),
    /// VTK_LINE (3): a two-node segment.
    Line([usize; 2]),
    /// VTK_POLY_LINE (4): an open chain of at least two nodes.
    PolyLine(Vec<usize>),
    /// VTK_QUAD (9): four nodes counter-clockwise.
    Quad([usize; 4]),
    /// VTK_HEXAHEDRON (12): nodes 0-3 bottom face counter-clockwise, 4-7 top.
    Hexahedron([usize; 8]),
}

impl Cell {
    /// The VTK cell type number.
    pub fn vtk_type(&self) -> u8 {
        match self {
            Cell::Vertex(_) => VTK_VERTEX,
            Cell::Line(_) => VTK_LINE,
            Cell::PolyLine(_) => VTK_POLY_LINE,
            Cell::Quad(_) => VTK_QUAD,
            Cell::Hexahedron(_) => VTK_HEXAHEDRON,
        }
    }

    /// The node indices, in VTK order.
    pub fn nodes(&self) -> &[usize] {
        match self {
            Cell::Vertex(n) => std::slice::from_ref(n),
            Cell::Line(n) => n,
            Cell::PolyLine(n) => n,
            Cell::Quad(n) => n,
            Cell::Hexahedron(n) => n,
        }
    }
}

/// A named field on the points or on the cells of a grid.
///
/// `values` holds `components` numbers per point (or cell), interleaved:
/// `[x0, y0, z0, x1, y1, z1, ...]` for a vector.
#[derive(Debug, Clone, PartialEq)]
pub struct DataArray {
    /// Name shown in ParaView; non-empty and unique within its point or cell list.
    pub name: String,
    /// Number of components: 1 (scalar) or 3 (vector).
    pub components: usize,
    /// `components × count` values.
    pub values: Vec<f64>,
}

impl DataArray {
    /// A scalar field, one value per point (or cell).
    pub fn scalar(name: impl Into<String>, values: Vec<f64>) -> Self {
        DataArray {
            name: name.into(),
            components: 1,
            values,
        }
    }

    /// A vector field, one 3-vector per point (or cell).
    pub fn vector(name: impl Into<String>, values: &[[f64; 3]]) -> Self {
        DataArray {
            name: name.into(),
            components: 3,
            values: values.iter().flatten().copied().collect(),
        }
    }
}

/// The value of a [`FieldArray`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValue {
    /// A real number (`Float64`); non-finite values are written as `inf`,
    /// `-inf` or `nan`.
    Float64(f64),
    /// An integer or a Boolean as 0/1 (`Int64`).
    Int64(i64),
}

/// A one-tuple array of the grid's `<FieldData>`: one value for the whole
/// data set (a scalar output of the frame, say), shown by ParaView in the
/// spreadsheet view's "Field Data".
#[derive(Debug, Clone, PartialEq)]
pub struct FieldArray {
    /// Name; non-empty and unique within the field data.
    pub name: String,
    /// The value.
    pub value: FieldValue,
}

impl FieldArray {
    /// A `Float64` field value.
    pub fn real(name: impl Into<String>, value: f64) -> Self {
        FieldArray {
            name: name.into(),
            value: FieldValue::Float64(value),
        }
    }

    /// An `Int64` field value.
    pub fn integer(name: impl Into<String>, value: i64) -> Self {
        FieldArray {
            name: name.into(),
            value: FieldValue::Int64(value),
        }
    }
}

/// Writes a VTK XML UnstructuredGrid (`.vtu`, ASCII) atomically.
///
/// All input is checked first (cell node indices in range, a polyline has at
/// least two nodes, coordinates and values finite, data arrays with 1 or 3
/// components, `components × count` values and unique non-empty names); on
/// any error nothing is written.
pub fn write_unstructured_grid(
    path: &Path,
    points: &[[f64; 3]],
    cells: &[Cell],
    point_data: &[DataArray],
    cell_data: &[DataArray],
) -> Result<()> {
    write_unstructured_grid_with_fields(path, points, cells, point_data, cell_data, &[])
}

/// [`write_unstructured_grid`] with the grid's `<FieldData>` (written
/// before the `<Piece>`; nothing if `field_data` is empty). Field names must
/// be non-empty and unique.
pub fn write_unstructured_grid_with_fields(
    path: &Path,
    points: &[[f64; 3]],
    cells: &[Cell],
    point_data: &[DataArray],
    cell_data: &[DataArray],
    field_data: &[FieldArray],
) -> Result<()> {
    validate_grid(points, cells)?;
    validate_data("point_data", point_data, points.len(), "points")?;
    validate_data("cell_data", cell_data, cells.len(), "cells")?;
    validate_fields(field_data)?;

    let mut s = String::with_capacity(64 * (points.len() + cells.len()) + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n",
    );
    s.push_str("  <UnstructuredGrid>\n");
    write_field_data(&mut s, field_data);
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        points.len(),
        cells.len()
    );
    write_attribute_section(&mut s, "PointData", point_data);
    write_attribute_section(&mut s, "CellData", cell_data);

    s.push_str("      <Points>\n");
    s.push_str(
        "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" \
         format=\"ascii\">\n",
    );
    for p in points {
        let _ = writeln!(s, "          {:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    s.push_str("        </DataArray>\n");
    s.push_str("      </Points>\n");

    s.push_str("      <Cells>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in cells {
        s.push_str("         ");
        for n in c.nodes() {
            let _ = write!(s, " {n}");
        }
        s.push('\n');
    }
    s.push_str("        </DataArray>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    let mut offset = 0usize;
    for (i, c) in cells.iter().enumerate() {
        offset += c.nodes().len();
        s.push_str(if i % 10 == 0 { "          " } else { " " });
        let _ = write!(s, "{offset}");
        if i % 10 == 9 || i + 1 == cells.len() {
            s.push('\n');
        }
    }
    s.push_str("        </DataArray>\n");
    s.push_str("        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for (i, c) in cells.iter().enumerate() {
        s.push_str(if i % 20 == 0 { "          " } else { " " });
        let _ = write!(s, "{}", c.vtk_type());
        if i % 20 == 19 || i + 1 == cells.len() {
            s.push('\n');
        }
    }
    s.push_str("        </DataArray>\n");
    s.push_str("      </Cells>\n");
    s.push_str("    </Piece>\n");
    s.push_str("  </UnstructuredGrid>\n");
    s.push_str("</VTKFile>\n");
    write_atomically(path, s.as_bytes())
}

/// Writes a ParaView collection (`.pvd`) of time steps atomically.
///
/// Each frame is `(time in s, path of its .vtu file)`, the path given the way
/// the caller opens the file (absolute, or relative to the current directory —
/// typically the very path passed to [`write_unstructured_grid`]). It is stored
/// relative to the directory of the `.pvd`, with `/` separators, so the output
/// directory can be moved as a whole. The frame files need not exist yet.
pub fn write_pvd(path: &Path, frames: &[(f64, PathBuf)]) -> Result<()> {
    let base = absolute_dir_of(path)?;
    let mut entries = Vec::with_capacity(frames.len());
    for (i, (time, file)) in frames.iter().enumerate() {
        if !time.is_finite() {
            return Err(Error::invalid(
                format!("frames[{i}].time"),
                time,
                "a finite time in s",
            ));
        }
        let rel = relative_file_name(&base, file)?;
        entries.push((*time, rel));
    }

    let mut s = String::with_capacity(96 * frames.len() + 256);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    s.push_str("  <Collection>\n");
    for (time, rel) in &entries {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{time:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(rel)
        );
    }
    s.push_str("  </Collection>\n");
    s.push_str("</VTKFile>\n");
    write_atomically(path, s.as_bytes())
}

// ---------------------------------------------------------------------------
// validation

fn validate_grid(points: &[[f64; 3]], cells: &[Cell]) -> Result<()> {
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|v| v.is_finite()) {
            return Err(Error::Mesh(format!(
                "vtu: point {i} has a non-finite coordinate {p:?}"
            )));
        }
    }
    for (i, c) in cells.iter().enumerate() {
        if let Cell::PolyLine(nodes) = c {
            if nodes.len() < 2 {
                return Err(Error::Mesh(format!(
                    "vtu: cell {i} is a polyline with {} node(s); at least 2 are needed",
                    nodes.len()
                )));
            }
        }
        if let Some(&n) = c.nodes().iter().find(|&&n| n >= points.len()) {
            return Err(Error::Mesh(format!(
                "vtu: cell {i} ({:?}) references node {n}, but there are only {} points",
                c,
                points.len()
            )));
        }
    }
    Ok(())
}

fn validate_data(kind: &str, arrays: &[DataArray], count: usize, what: &str) -> Result<()> {
    for (i, a) in arrays.iter().enumerate() {
        let field = format!("{kind}[{i}] `{}`", a.name);
        if a.name.trim().is_empty() {
            return Err(Error::invalid(
                format!("{kind}[{i}].name"),
                format!("{:?}", a.name),
                "a non-empty name",
            ));
        }
        if let Some(j) = arrays[..i].iter().position(|b| b.name == a.name) {
            return Err(Error::invalid(
                format!("{kind}[{i}].name"),
                &a.name,
                format!("a name not already used by {kind}[{j}]"),
            ));
        }
        if a.components != 1 && a.components != 3 {
            return Err(Error::invalid(
                format!("{field}.components"),
                a.components,
                "1 (scalar) or 3 (vector)",
            ));
        }
        let expected = a.components * count;
        if a.values.len() != expected {
            return Err(Error::invalid(
                format!("{field}.values.len()"),
                a.values.len(),
                format!(
                    "components × number of {what} = {} × {count} = {expected}",
                    a.components
                ),
            ));
        }
        if let Some(j) = a.values.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("{field}.values[{j}]"),
                a.values[j],
                "a finite number",
            ));
        }
    }
    Ok(())
}

fn validate_fields(fields: &[FieldArray]) -> Result<()> {
    for (i, f) in fields.iter().enumerate() {
        if f.name.trim().is_empty() {
            return Err(Error::invalid(
                format!("field_data[{i}].name"),
                format!("{:?}", f.name),
                "a non-empty name",
            ));
        }
        if let Some(j) = fields[..i].iter().position(|g| g.name == f.name) {
            return Err(Error::invalid(
                format!("field_data[{i}].name"),
                &f.name,
                format!("a name not already used by field_data[{j}]"),
            ));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// XML pieces

fn write_field_data(s: &mut String, fields: &[FieldArray]) {
    if fields.is_empty() {
        return;
    }
    s.push_str("    <FieldData>\n");
    for f in fields {
        let (ty, text) = match f.value {
            FieldValue::Float64(v) if v.is_nan() => ("Float64", "nan".to_string()),
            FieldValue::Float64(v) => ("Float64", format!("{v:e}")),
            FieldValue::Int64(v) => ("Int64", v.to_string()),
        };
        let _ = writeln!(
            s,
            "      <DataArray type=\"{ty}\" Name=\"{}\" NumberOfTuples=\"1\" format=\"ascii\">",
            xml_escape(&f.name)
        );
        let _ = writeln!(s, "        {text}");
        s.push_str("      </DataArray>\n");
    }
    s.push_str("    </FieldData>\n");
}

fn write_attribute_section(s: &mut String, tag: &str, arrays: &[DataArray]) {
    let _ = write!(s, "      <{tag}");
    // mark the first scalar and the first vector as the active attributes
    if let Some(a) = arrays.iter().find(|a| a.components == 1) {
        let _ = write!(s, " Scalars=\"{}\"", xml_escape(&a.name));
    }
    if let Some(a) = arrays.iter().find(|a| a.components == 3) {
        let _ = write!(s, " Vectors=\"{}\"", xml_escape(&a.name));
    }
    s.push_str(">\n");
    for a in arrays {
        let _ = writeln!(
            s,
            "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" \
             format=\"ascii\">",
            xml_escape(&a.name),
            a.components
        );
        // one tuple per line for vectors, six values per line for scalars
        let per_line = if a.components == 1 { 6 } else { a.components };
        for row in a.values.chunks(per_line) {
            s.push_str("         ");
            for v in row {
                let _ = write!(s, " {v:e}");
            }
            s.push('\n');
        }
        s.push_str("        </DataArray>\n");
    }
    let _ = writeln!(s, "      </{tag}>");
}

fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

// ---------------------------------------------------------------------------
// paths and atomic writing

fn io_error(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// `path` made absolute against the current directory, with `.` and `..`
/// removed lexically.
fn absolute_normalised(path: &Path) -> Result<PathBuf> {
    let abs = std::path::absolute(path).map_err(|e| io_error(path, e))?;
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    Ok(out)
}

/// The absolute directory that holds `path`.
fn absolute_dir_of(path: &Path) -> Result<PathBuf> {
    let abs = absolute_normalised(path)?;
    match abs.parent() {
        Some(dir) if abs.file_name().is_some() => Ok(dir.to_path_buf()),
        _ => Err(Error::invalid(
            "path",
            path.display(),
            "a file path (with a file name)",
        )),
    }
}

/// `file` relative to the absolute directory `base`, `/`-separated.
fn relative_file_name(base: &Path, file: &Path) -> Result<String> {
    let target = absolute_normalised(file)?;
    if target.file_name().is_none() {
        return Err(Error::invalid(
            "frame file",
            file.display(),
            "a file path (with a file name)",
        ));
    }
    let b: Vec<Component> = base.components().collect();
    let t: Vec<Component> = target.components().collect();
    // different prefixes (Windows drives) cannot be made relative
    if b.first() != t.first() {
        return Err(Error::invalid(
            "frame file",
            file.display(),
            format!("a path on the same volume as {}", base.display()),
        ));
    }
    let common = b.iter().zip(&t).take_while(|(x, y)| x == y).count();
    let mut parts: Vec<String> = vec!["..".to_string(); b.len() - common];
    for c in &t[common..] {
        match c.as_os_str().to_str() {
            Some(s) => parts.push(s.to_string()),
            None => {
                return Err(Error::invalid(
                    "frame file",
                    file.display(),
                    "a path that is valid UTF-8",
                ))
            }
        }
    }
    Ok(parts.join("/"))
}

/// Writes `bytes` to a fresh temporary file next to `path`, syncs it and
/// renames it over `path`. On any failure the temporary file is removed and
/// `path` is left untouched.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| Error::invalid("path", path.display(), "a file path (with a file name)"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    match result {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(io_error(path, e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_names_go_up_and_down() {
        let base = Path::new("/a/b");
        assert_eq!(
            relative_file_name(base, Path::new("/a/b/f.vtu")).unwrap(),
            "f.vtu"
        );
        assert_eq!(
            relative_file_name(base, Path::new("/a/b/frames/./f.vtu")).unwrap(),
            "frames/f.vtu"
        );
        assert_eq!(
            relative_file_name(base, Path::new("/a/c/../d/f.vtu")).unwrap(),
            "../d/f.vtu"
        );
    }

    #[test]
    fn xml_special_characters_are_escaped() {
        assert_eq!(xml_escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
    }
}
