//! ParaView output (`laryngoscopy::engine::vtu`): the `.vtu` and `.pvd` files are
//! parsed back with a tiny hand-rolled reader (no XML crate in the
//! dependencies) and checked for counts, connectivity, offsets, types and
//! exact round-tripping of the numbers, and the grid's field data; bad
//! input writes nothing.

use laryngoscopy::engine::vtu::{
    write_pvd, write_unstructured_grid, write_unstructured_grid_with_fields, Cell, DataArray,
    FieldArray,
};
use laryngoscopy::Error;
use std::path::{Path, PathBuf};

/// A fresh temporary directory (removed when dropped) and its path.
fn tempdir() -> (tempfile::TempDir, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().to_path_buf();
    (t, p)
}

/// Names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Value of attribute `key` in the text of an opening tag.
fn attr(tag: &str, key: &str) -> Option<String> {
    let pat = format!(" {key}=\"");
    let start = tag.find(&pat)? + pat.len();
    let end = start + tag[start..].find('"')?;
    Some(tag[start..end].to_string())
}

/// Every `<DataArray ...>text</DataArray>` of the document, as (tag, text).
fn data_arrays(xml: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find("<DataArray") {
        rest = &rest[i..];
        let close = rest.find('>').expect("unterminated DataArray tag");
        let tag = rest[..close].to_string();
        rest = &rest[close + 1..];
        let end = rest.find("</DataArray>").expect("DataArray not closed");
        out.push((tag, rest[..end].to_string()));
        rest = &rest[end..];
    }
    out
}

/// The text of the DataArray named `name` (the first one, if several).
fn array<'a>(arrays: &'a [(String, String)], name: &str) -> &'a (String, String) {
    arrays
        .iter()
        .find(|(tag, _)| attr(tag, "Name").as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no DataArray named {name}"))
}

fn floats(text: &str) -> Vec<f64> {
    text.split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

fn ints(text: &str) -> Vec<i64> {
    text.split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

/// Two unit hexes sharing the face x = 1, a quad on the far face and a
/// polyline along the bottom edge. Coordinates have awkward binary
/// expansions on purpose.
fn two_hex_grid() -> (Vec<[f64; 3]>, Vec<Cell>) {
    let mut pts = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                let (x, y, z) = (i as f64, j as f64, k as f64);
                pts.push([
                    x * 0.1 + 1e-17 * y,
                    y * (1.0 / 3.0) - 2.0e-300 * x,
                    z * std::f64::consts::PI - 0.1 * x,
                ]);
            }
        }
    }
    // node (i, j, k) = i + 3 j + 6 k
    let n = |i: usize, j: usize, k: usize| i + 3 * j + 6 * k;
    let hex = |i: usize| {
        Cell::Hexahedron([
            n(i, 0, 0),
            n(i + 1, 0, 0),
            n(i + 1, 1, 0),
            n(i, 1, 0),
            n(i, 0, 1),
            n(i + 1, 0, 1),
            n(i + 1, 1, 1),
            n(i, 1, 1),
        ])
    };
    let cells = vec![
        hex(0),
        hex(1),
        Cell::Quad([n(2, 0, 0), n(2, 1, 0), n(2, 1, 1), n(2, 0, 1)]),
        Cell::PolyLine(vec![n(0, 0, 0), n(1, 0, 0), n(2, 0, 0)]),
    ];
    (pts, cells)
}

#[test]
fn grid_round_trips_counts_connectivity_offsets_types_and_exact_numbers() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("two_hexes.vtu");
    let (pts, cells) = two_hex_grid();
    let temperature: Vec<f64> = (0..pts.len())
        .map(|i| (i as f64).sqrt() * 1.0e-7 - 0.3)
        .collect();
    let displacement: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| [p[0] / 7.0, -p[1] * 1e-12, p[2] * 123456.789])
        .collect();
    let von_mises = vec![1.5e3, 2.0 / 3.0 * 1e4, 0.0, -0.0];
    let point_data = [
        DataArray::scalar("temperature", temperature.clone()),
        DataArray::vector("displacement", &displacement),
    ];
    let cell_data = [DataArray::scalar("von Mises <Pa>", von_mises.clone())];
    write_unstructured_grid(&path, &pts, &cells, &point_data, &cell_data).unwrap();

    assert_eq!(
        listing(&dir),
        ["two_hexes.vtu"],
        "no temporary file is left"
    );
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""));
    assert!(xml.trim_end().ends_with("</VTKFile>"));
    assert!(xml.contains("<Piece NumberOfPoints=\"12\" NumberOfCells=\"4\">"));
    assert!(xml.contains("Scalars=\"temperature\" Vectors=\"displacement\""));
    for tag in ["PointData", "CellData", "Points", "Cells", "Piece"] {
        assert_eq!(xml.matches(&format!("<{tag}")).count(), 1, "{tag}");
        assert_eq!(xml.matches(&format!("</{tag}>")).count(), 1, "{tag}");
    }

    let arrays = data_arrays(&xml);
    assert_eq!(
        arrays.len(),
        2 + 1 + 1 + 3,
        "point, cell, points, cells arrays"
    );

    let (tag, text) = array(&arrays, "Points");
    assert_eq!(attr(tag, "type").as_deref(), Some("Float64"));
    assert_eq!(attr(tag, "NumberOfComponents").as_deref(), Some("3"));
    assert_eq!(attr(tag, "format").as_deref(), Some("ascii"));
    let back = floats(text);
    let flat: Vec<f64> = pts.iter().flatten().copied().collect();
    assert_eq!(back.len(), 36);
    for (a, b) in back.iter().zip(&flat) {
        assert_eq!(a.to_bits(), b.to_bits(), "{a:e} != {b:e}");
    }

    let (tag, text) = array(&arrays, "connectivity");
    assert_eq!(attr(tag, "type").as_deref(), Some("Int64"));
    let conn = ints(text);
    #[rustfmt::skip]
    let expected: Vec<i64> = vec![
        0, 1, 4, 3, 6, 7, 10, 9,
        1, 2, 5, 4, 7, 8, 11, 10,
        2, 5, 11, 8,
        0, 1, 2,
    ];
    assert_eq!(conn, expected);
    // the shared face x = 1: nodes 1, 4, 7, 10 are in both hexes
    for shared in [1, 4, 7, 10] {
        assert!(conn[..8].contains(&shared) && conn[8..16].contains(&shared));
    }

    let (tag, text) = array(&arrays, "offsets");
    assert_eq!(attr(tag, "type").as_deref(), Some("Int64"));
    assert_eq!(ints(text), [8, 16, 20, 23]);

    let (tag, text) = array(&arrays, "types");
    assert_eq!(attr(tag, "type").as_deref(), Some("UInt8"));
    assert_eq!(ints(text), [12, 12, 9, 4]);

    let (tag, text) = array(&arrays, "temperature");
    assert_eq!(attr(tag, "NumberOfComponents").as_deref(), Some("1"));
    assert_eq!(attr(tag, "type").as_deref(), Some("Float64"));
    let back = floats(text);
    assert_eq!(back.len(), 12);
    assert!(back
        .iter()
        .zip(&temperature)
        .all(|(a, b)| a.to_bits() == b.to_bits()));

    let (tag, text) = array(&arrays, "displacement");
    assert_eq!(attr(tag, "NumberOfComponents").as_deref(), Some("3"));
    let back = floats(text);
    let flat: Vec<f64> = displacement.iter().flatten().copied().collect();
    assert_eq!(back.len(), 36);
    assert!(back
        .iter()
        .zip(&flat)
        .all(|(a, b)| a.to_bits() == b.to_bits()));

    // the name is XML-escaped in the attribute
    let (tag, text) = array(&arrays, "von Mises &lt;Pa&gt;");
    assert_eq!(attr(tag, "NumberOfComponents").as_deref(), Some("1"));
    let back = floats(text);
    assert_eq!(back.len(), 4);
    assert!(back
        .iter()
        .zip(&von_mises)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(back[3].is_sign_negative(), "-0 keeps its sign");

    // the cell sections are inside the Piece, in the order VTK writes them
    let pos = |s: &str| xml.find(s).unwrap();
    assert!(pos("<PointData") < pos("<CellData"));
    assert!(pos("<CellData") < pos("<Points>"));
    assert!(pos("<Points>") < pos("<Cells>"));
    assert!(pos("</Cells>") < pos("</Piece>"));
}

#[test]
fn vertices_and_lines_have_their_vtk_types() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("small.vtu");
    let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let cells = [Cell::Vertex(2), Cell::Line([0, 1])];
    write_unstructured_grid(&path, &pts, &cells, &[], &[]).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    let arrays = data_arrays(&xml);
    assert_eq!(ints(&array(&arrays, "connectivity").1), [2, 0, 1]);
    assert_eq!(ints(&array(&arrays, "offsets").1), [1, 3]);
    assert_eq!(ints(&array(&arrays, "types").1), [1, 3]);
    assert!(xml.contains("<PointData>") && xml.contains("<CellData>"));
}

#[test]
fn pvd_lists_three_frames_with_times_and_relative_names() {
    let (_tmp, dir) = tempdir();
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir).unwrap();
    let (pts, cells) = two_hex_grid();
    let times = [0.0, 5.5, 11.0 + 1.0 / 3.0];
    let mut frames = Vec::new();
    for (i, &t) in times.iter().enumerate() {
        let p = frames_dir.join(format!("tongue_{i:04}.vtu"));
        write_unstructured_grid(&p, &pts, &cells, &[], &[]).unwrap();
        frames.push((t, p));
    }
    let pvd = dir.join("tongue.pvd");
    write_pvd(&pvd, &frames).unwrap();
    assert_eq!(listing(&dir), ["frames", "tongue.pvd"]);
    assert_eq!(listing(&frames_dir).len(), 3);

    let xml = std::fs::read_to_string(&pvd).unwrap();
    assert!(xml.contains("<VTKFile type=\"Collection\""));
    let sets: Vec<&str> = xml
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("<DataSet"))
        .collect();
    assert_eq!(sets.len(), 3);
    for (i, set) in sets.iter().enumerate() {
        let t: f64 = attr(set, "timestep").unwrap().parse().unwrap();
        assert_eq!(t.to_bits(), times[i].to_bits());
        let file = attr(set, "file").unwrap();
        assert_eq!(file, format!("frames/tongue_{i:04}.vtu"));
        assert!(
            dir.join(&file).is_file(),
            "{file} resolves from the .pvd directory"
        );
    }

    // a frame outside the .pvd directory is reached with `..`
    let sub = dir.join("series");
    std::fs::create_dir_all(&sub).unwrap();
    let other = sub.join("other.pvd");
    write_pvd(&other, &frames[..1]).unwrap();
    let xml = std::fs::read_to_string(&other).unwrap();
    assert!(xml.contains("file=\"../frames/tongue_0000.vtu\""), "{xml}");
}

#[test]
fn wrong_data_length_is_an_error_and_writes_nothing() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("bad.vtu");
    let (pts, cells) = two_hex_grid();

    let short = DataArray::scalar("pressure", vec![1.0; pts.len() - 1]);
    let err = write_unstructured_grid(&path, &pts, &cells, &[short], &[]).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::InvalidParameter { .. }), "{err:?}");
    assert!(
        msg.contains("pressure") && msg.contains("11") && msg.contains("12"),
        "{msg}"
    );
    assert!(
        listing(&dir).is_empty(),
        "nothing written: {:?}",
        listing(&dir)
    );

    // a vector with the scalar count
    let vec_short = DataArray {
        name: "u".into(),
        components: 3,
        values: vec![0.0; cells.len()],
    };
    let err = write_unstructured_grid(&path, &pts, &cells, &[], &[vec_short]).unwrap_err();
    assert!(err.to_string().contains("3 × 4 = 12"), "{err}");

    // two components are not supported
    let two = DataArray {
        name: "uv".into(),
        components: 2,
        values: vec![0.0; 2 * pts.len()],
    };
    let err = write_unstructured_grid(&path, &pts, &cells, &[two], &[]).unwrap_err();
    assert!(err.to_string().contains("components"), "{err}");

    // duplicate names, non-finite values, out-of-range nodes, short polyline
    let a = DataArray::scalar("p", vec![0.0; pts.len()]);
    assert!(write_unstructured_grid(&path, &pts, &cells, &[a.clone(), a], &[]).is_err());
    let nan = DataArray::scalar("p", vec![f64::NAN; cells.len()]);
    assert!(write_unstructured_grid(&path, &pts, &cells, &[], &[nan]).is_err());
    let err = write_unstructured_grid(&path, &pts, &[Cell::Line([0, 12])], &[], &[]).unwrap_err();
    assert!(
        matches!(err, Error::Mesh(_)) && err.to_string().contains("12"),
        "{err}"
    );
    let err = write_unstructured_grid(&path, &pts, &[Cell::PolyLine(vec![3])], &[], &[]);
    assert!(err.is_err());
    assert!(
        listing(&dir).is_empty(),
        "nothing written: {:?}",
        listing(&dir)
    );

    // a bad time in a collection
    let err = write_pvd(&dir.join("bad.pvd"), &[(f64::INFINITY, path.clone())]);
    assert!(err.is_err());
    assert!(listing(&dir).is_empty());
}

#[test]
fn a_failed_write_keeps_the_previous_file_and_leaves_no_temporary() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("frame.vtu");
    let (pts, cells) = two_hex_grid();
    write_unstructured_grid(&path, &pts, &cells, &[], &[]).unwrap();
    let before = std::fs::read(&path).unwrap();

    // invalid input: the good file is not touched
    let bad = DataArray::scalar("p", vec![0.0; 3]);
    assert!(write_unstructured_grid(&path, &pts, &cells, &[bad], &[]).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);

    // an I/O failure (the target is a directory): typed error, no leftovers
    let blocked = dir.join("blocked.vtu");
    std::fs::create_dir_all(blocked.join("inside")).unwrap();
    let err = write_unstructured_grid(&blocked, &pts, &cells, &[], &[]).unwrap_err();
    match &err {
        Error::Io { path, .. } => assert_eq!(path, &blocked),
        other => panic!("expected Error::Io, got {other:?}"),
    }
    assert_eq!(listing(&dir), ["blocked.vtu", "frame.vtu"]);

    // a missing directory is an I/O error too
    let err = write_unstructured_grid(&dir.join("nope/f.vtu"), &pts, &cells, &[], &[]);
    assert!(matches!(err, Err(Error::Io { .. })));

    // overwriting with new content replaces the file completely
    write_unstructured_grid(&path, &pts[..1], &[Cell::Vertex(0)], &[], &[]).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.contains("NumberOfPoints=\"1\" NumberOfCells=\"1\""));
    assert_eq!(listing(&dir), ["blocked.vtu", "frame.vtu"]);
}

/// Reads the grid back with the VTK Python bindings when they are installed
/// (`cargo test --test vtu_output -- --ignored`).
#[test]
#[ignore = "needs python3 with the `vtk` module"]
fn vtk_python_reads_the_grid() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("two_hexes.vtu");
    let (pts, cells) = two_hex_grid();
    let p = DataArray::scalar("p", (0..pts.len()).map(|i| i as f64).collect());
    let fields = [
        FieldArray::real("view_m", -4.7531177528408654e-3),
        FieldArray::real("unobstructed", f64::INFINITY),
        FieldArray::integer("newton_iterations", 7),
    ];
    write_unstructured_grid_with_fields(&path, &pts, &cells, &[p], &[], &fields).unwrap();
    let script = format!(
        "import vtk\n\
         r = vtk.vtkXMLUnstructuredGridReader()\n\
         r.SetFileName({:?})\n\
         r.Update()\n\
         g = r.GetOutput()\n\
         assert g.GetNumberOfPoints() == 12, g.GetNumberOfPoints()\n\
         assert g.GetNumberOfCells() == 4, g.GetNumberOfCells()\n\
         assert [g.GetCellType(i) for i in range(4)] == [12, 12, 9, 4]\n\
         assert g.GetPointData().GetArray('p').GetValue(11) == 11.0\n\
         f = g.GetFieldData()\n\
         assert f.GetNumberOfArrays() == 3\n\
         assert f.GetArray('view_m').GetValue(0) == -4.7531177528408654e-3\n\
         assert f.GetArray('unobstructed').GetValue(0) == float('inf')\n\
         assert f.GetArray('newton_iterations').GetDataTypeAsString() == 'long long'\n\
         assert f.GetArray('newton_iterations').GetValue(0) == 7\n",
        path.to_str().unwrap()
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The frame-wide `<FieldData>`: one-tuple arrays before the piece,
/// `Float64` values round-tripping exactly (infinities as `inf`), integers
/// and Booleans as `Int64`; no section without fields; a bad name writes
/// nothing.
#[test]
fn field_data_holds_one_tuple_per_array_before_the_piece() {
    let (_tmp, dir) = tempdir();
    let path = dir.join("fields.vtu");
    let (pts, cells) = two_hex_grid();
    let fields = [
        FieldArray::real("time_s", 11.0),
        FieldArray::real("view_m", -4.7531177528408654e-3),
        FieldArray::real("unobstructed", f64::INFINITY),
        FieldArray::integer("newton_iterations", 7),
        FieldArray::integer("converged", 1),
    ];
    write_unstructured_grid_with_fields(&path, &pts, &cells, &[], &[], &fields).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    let (open, close) = (
        xml.find("<FieldData>").expect("FieldData"),
        xml.find("</FieldData>").unwrap(),
    );
    assert!(xml.find("<UnstructuredGrid>").unwrap() < open);
    assert!(
        close < xml.find("<Piece").unwrap(),
        "field data precede the piece"
    );
    let arrays = data_arrays(&xml[open..close]);
    assert_eq!(arrays.len(), fields.len());
    for ((tag, text), f) in arrays.iter().zip(&fields) {
        assert_eq!(attr(tag, "Name").as_deref(), Some(f.name.as_str()));
        assert_eq!(attr(tag, "NumberOfTuples").as_deref(), Some("1"));
        assert_eq!(attr(tag, "format").as_deref(), Some("ascii"));
        let ty = attr(tag, "type").unwrap();
        match f.value {
            laryngoscopy::engine::vtu::FieldValue::Float64(v) => {
                assert_eq!(ty, "Float64");
                assert_eq!(floats(text), [v], "{}", f.name);
            }
            laryngoscopy::engine::vtu::FieldValue::Int64(v) => {
                assert_eq!(ty, "Int64");
                assert_eq!(ints(text), [v], "{}", f.name);
            }
        }
    }
    // the rest of the file is the grid without fields
    let plain = dir.join("plain.vtu");
    write_unstructured_grid(&plain, &pts, &cells, &[], &[]).unwrap();
    let plain = std::fs::read_to_string(&plain).unwrap();
    assert!(!plain.contains("FieldData"));
    let cut = format!(
        "{}{}",
        &xml[..open - 4],
        &xml[close + "</FieldData>\n".len()..]
    );
    assert_eq!(cut, plain);
    // duplicate or empty names: an error, nothing written
    for bad in [
        vec![FieldArray::real("a", 1.0), FieldArray::integer("a", 2)],
        vec![FieldArray::real(" ", 1.0)],
    ] {
        let p = dir.join("bad_fields.vtu");
        let err = write_unstructured_grid_with_fields(&p, &pts, &cells, &[], &[], &bad);
        assert!(
            matches!(err, Err(Error::InvalidParameter { .. })),
            "{err:?}"
        );
        assert!(!p.exists());
    }
}
