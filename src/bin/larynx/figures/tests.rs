//! Draws the figures into temporary files and checks the PNGs: they decode,
//! have the expected size, are not blank and show the expected colours where
//! expected. With `LARYNX_FIGURES_KEEP=DIR` the PNGs are also copied there
//! (to look at them).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::{json, Value};

use super::canvas::{inside, viridis};
use super::lateral::{tongue_fill_on_white, tongue_pixels};
use super::*;

/// A fresh temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let d = std::env::temp_dir().join(format!(
            "larynx-figures-{}-{}-{tag}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
    fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn keep(path: &Path, name: &str) {
    if let Some(dir) = std::env::var_os("LARYNX_FIGURES_KEEP") {
        let dir = PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(path, dir.join(name)).unwrap();
    }
}

fn example() -> Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lateral_frame_example.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn without_stress(mut v: Value) -> Value {
    v.as_object_mut()
        .unwrap()
        .remove("tongue_deformed_von_mises_pa");
    v
}

/// Decodes the PNG (checking its signature first).
fn decode(path: &Path) -> image::RgbImage {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8()
}

fn close(a: [u8; 3], b: (u8, u8, u8), tol: i32) -> bool {
    (a[0] as i32 - b.0 as i32).abs() <= tol
        && (a[1] as i32 - b.1 as i32).abs() <= tol
        && (a[2] as i32 - b.2 as i32).abs() <= tol
}

/// Fraction of pixels that are not white.
fn ink(img: &image::RgbImage) -> f64 {
    let n = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    n as f64 / (img.width() * img.height()) as f64
}

/// Fraction of the pixels inside `poly` (pixels) for which `pred` holds,
/// and how many pixels are inside.
fn inside_fraction(
    img: &image::RgbImage,
    poly: &[(f64, f64)],
    pred: impl Fn([u8; 3]) -> bool,
) -> (f64, usize) {
    let (mut n, mut yes) = (0, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if inside(poly, (x as f64 + 0.5, y as f64 + 0.5)) {
            n += 1;
            if pred(p.0) {
                yes += 1;
            }
        }
    }
    (yes as f64 / n.max(1) as f64, n)
}

fn count(img: &image::RgbImage, rgb: u32, tol: i32) -> usize {
    let c = ((rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8);
    img.pixels().filter(|p| close(p.0, c, tol)).count()
}

#[test]
fn lateral_example_without_stress_fills_the_tongue() {
    let t = TempDir::new("lateral");
    let doc = without_stress(example());
    let out = t.join("lateral.png");
    lateral_png(&doc, &out).unwrap();
    keep(&out, "lateral_example.png");
    let img = decode(&out);
    let (poly, size) = tongue_pixels(&doc).unwrap();
    assert_eq!((img.width(), img.height()), size);
    assert_eq!(img.width(), 988);
    assert!(ink(&img) > 0.05, "the figure is blank");
    let fill = tongue_fill_on_white();
    let (frac, n) = inside_fraction(&img, &poly, |p| close(p, fill, 4));
    assert!(n > 5000, "the tongue covers {n} pixels");
    assert!(
        frac > 0.6,
        "only {frac:.2} of the tongue has its fill colour"
    );
    // outside the tongue, not its colour (but for the legend's patch)
    assert!(
        count(&img, 0xd98b8b, 0) == 0,
        "the fill is blended over white"
    );
    // the cords (red), blade (dark), line of sight (orange) are drawn
    assert!(count(&img, 0xc0392b, 2) > 100);
    assert!(count(&img, 0x303030, 2) > 500);
    assert!(count(&img, 0xe67e22, 2) > 100);
}

#[test]
fn lateral_example_with_stress_fills_the_tongue_with_viridis() {
    let t = TempDir::new("lateral-stress");
    let doc = example();
    let out = t.join("lateral_stress.png");
    lateral_png(&doc, &out).unwrap();
    keep(&out, "lateral_example_stress.png");
    let img = decode(&out);
    let (poly, size) = tongue_pixels(&doc).unwrap();
    assert_eq!((img.width(), img.height()), size);
    assert!(ink(&img) > 0.05);
    let map: Vec<(u8, u8, u8)> = (0..=256)
        .map(|k| {
            let c = viridis(k as f64 / 256.0);
            (c.0, c.1, c.2)
        })
        .collect();
    let (frac, _) = inside_fraction(&img, &poly, |p| map.iter().any(|&c| close(p, c, 3)));
    assert!(
        frac > 0.6,
        "only {frac:.2} of the tongue has viridis colours"
    );
    let (pink, _) = inside_fraction(&img, &poly, |p| close(p, tongue_fill_on_white(), 4));
    assert!(pink < 0.01, "the stress figure has the plain tongue fill");
}

#[test]
fn lateral_sequence_draws_three_panels() {
    let t = TempDir::new("sequence");
    let mut docs = vec![];
    for (k, time) in [2.0, 7.0, 11.0].into_iter().enumerate() {
        let mut d = without_stress(example());
        d["time_s"] = json!(time);
        // move the blade a little per frame
        if let Some(b) = d["blade"].as_array_mut() {
            for p in b {
                p[1] = json!(p[1].as_f64().unwrap() - 0.002 * k as f64);
            }
        }
        docs.push(d);
    }
    let refs: Vec<&Value> = docs.iter().collect();
    let out = t.join("lateral_sequence.png");
    lateral_sequence_png(&refs, &out).unwrap();
    keep(&out, "lateral_sequence_example.png");
    let img = decode(&out);
    assert_eq!(img.width(), 1950);
    assert!(
        img.height() > 400 && img.height() < 900,
        "height {}",
        img.height()
    );
    assert!(ink(&img) > 0.05);
    // the tongue's fill in each third of the figure
    let fill = tongue_fill_on_white();
    for k in 0..3 {
        let (x0, x1) = (k * 650, (k + 1) * 650);
        let n = img
            .enumerate_pixels()
            .filter(|(x, _, p)| *x >= x0 && *x < x1 && close(p.0, fill, 4))
            .count();
        assert!(n > 2000, "panel {k}: {n} tongue pixels");
    }
    assert!(matches!(
        lateral_sequence_png(&[], &out),
        Err(FigureError::Empty(_))
    ));
}

#[test]
fn lateral_document_errors_name_the_field() {
    let t = TempDir::new("errors");
    let out = t.join("x.png");
    let field = |doc: Value| match lateral_png(&doc, &out) {
        Err(FigureError::MissingField { field, .. }) => format!("missing {field}"),
        Err(FigureError::InvalidField { field, .. }) => format!("invalid {field}"),
        Err(e) => format!("{e}"),
        Ok(()) => "ok".into(),
    };
    assert_eq!(
        field(json!({"tongue_deformed_von_mises_pa": [1.0, 2.0, 3.0]})),
        "missing tongue_deformed"
    );
    assert_eq!(field(json!({"cords": [[0.0, 0.0]]})), "invalid cords");
    assert_eq!(field(json!({"incisor": "upper"})), "invalid incisor");
    assert_eq!(
        field(json!({"tongue_deformed": [[0.0, 0.0], [1.0, 0.0]]})),
        "invalid tongue_deformed"
    );
    assert_eq!(
        field(json!({"larynx": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], "time_s": "late"})),
        "invalid time_s"
    );
    let mut doc = example();
    doc["tongue_deformed_von_mises_pa"] = json!([1.0, 2.0]);
    assert_eq!(field(doc), "invalid tongue_deformed_von_mises_pa");
    let e = lateral_png(&json!({"title": "empty"}), &out).unwrap_err();
    assert!(matches!(e, FigureError::NothingToDraw(_)));
    assert!(e.to_string().contains("tongue_deformed"), "{e}");
    assert!(matches!(
        lateral_png(&json!([1, 2]), &out),
        Err(FigureError::NotAnObject)
    ));
    let e = lateral_png(&without_stress(example()), &t.join("x.svg")).unwrap_err();
    assert!(matches!(e, FigureError::Output { .. }), "{e}");
    assert!(!out.exists());
}

#[test]
fn lateral_partial_documents_still_draw() {
    let t = TempDir::new("partial");
    let full = without_stress(example());
    let mut doc = json!({});
    for k in ["tongue_deformed", "cords", "view_m"] {
        doc[k] = full[k].clone();
    }
    doc["tangent_point"] = Value::Null;
    let out = t.join("partial.png");
    lateral_png(&doc, &out).unwrap();
    keep(&out, "lateral_partial.png");
    let img = decode(&out);
    let (poly, size) = tongue_pixels(&doc).unwrap();
    assert_eq!((img.width(), img.height()), size);
    let (frac, _) = inside_fraction(&img, &poly, |p| close(p, tongue_fill_on_white(), 4));
    assert!(frac > 0.6);
    assert!(count(&img, 0xc0392b, 2) > 50, "the cords are drawn");
    // only the blade
    let only = json!({"blade": full["blade"].clone(), "time_s": 3.5});
    let out2 = t.join("blade.png");
    lateral_png(&only, &out2).unwrap();
    assert!(count(&decode(&out2), 0x303030, 2) > 300);
    // through the command-line form
    let json_path = t.join("frame.json");
    std::fs::write(&json_path, serde_json::to_string(&doc).unwrap()).unwrap();
    let out3 = t.join("cli.png");
    let args = [json_path.to_str().unwrap(), out3.to_str().unwrap()];
    assert_eq!(lateral_cli(&args).unwrap(), out3);
    assert!(out3.exists());
}

#[test]
fn lateral_anterior_up_and_panels_command_line() {
    let t = TempDir::new("anterior");
    let doc = without_stress(example());
    // the example's cords run towards -z: anterior up mirrors z
    let out = t.join("up.png");
    lateral_panels_png(&[&doc], &out, true).unwrap();
    keep(&out, "lateral_anterior_up.png");
    let img = decode(&out);
    let (_, size) = tongue_pixels(&doc).unwrap();
    assert_eq!((img.width(), img.height()), size);
    assert!(ink(&img) > 0.05);
    // only a point still draws
    lateral_png(&json!({"incisor": [0.0, 0.0]}), &t.join("point.png")).unwrap();
    // --panels through the command-line form
    let mut paths = vec!["--panels".to_string()];
    for k in 0..2 {
        let p = t.join(&format!("f{k}.json"));
        std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
        paths.push(p.to_str().unwrap().to_string());
    }
    let png = t.join("panels.png");
    paths.push(png.to_str().unwrap().to_string());
    assert_eq!(lateral_cli(&paths).unwrap(), png);
    assert_eq!(
        decode(&png).width(),
        (130.0f64 * (4.6 * 2.0 + 1.2)).round() as u32
    );
    // several frames without --panels, no output, unreadable frame
    assert!(lateral_cli(&paths[1..]).is_err());
    assert!(lateral_cli(&paths[1..2]).is_err());
    let missing = [t.join("nope.json"), png.clone()];
    let missing: Vec<&str> = missing.iter().map(|p| p.to_str().unwrap()).collect();
    assert!(matches!(
        lateral_cli(&missing),
        Err(FigureError::Read { .. })
    ));
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

fn timeseries(peak_cm: f64, peak_n: f64) -> String {
    let mut s = String::from("time_s,blade_force_n,view_m,view_beyond_cords,converged\n");
    for k in 0..=17 {
        let t = k as f64;
        let f = if t <= 11.0 {
            peak_n * (t / 11.0).powi(2)
        } else {
            peak_n * (1.0 - (t - 11.0) / 6.0)
        };
        let v = -0.02 + (peak_cm / 100.0 + 0.02) * f / peak_n;
        s.push_str(&format!("{t},{f},{v:.9e},false,true\n"));
    }
    s
}

#[test]
fn views_figure_from_timeseries() {
    let t = TempDir::new("views");
    write(&t.join("a/timeseries.csv"), &timeseries(-0.5, 35.0));
    write(&t.join("b/timeseries.csv"), &timeseries(-1.5, 52.0));
    let png = views_cli(&t.0, &["a", "b"]).unwrap();
    assert_eq!(png, t.join("views.png"));
    keep(&png, "views_synthetic.png");
    let img = decode(&png);
    assert_eq!((img.width(), img.height()), (1320, 504));
    assert!(ink(&img) > 0.02);
    assert!(count(&img, 0x1f77b4, 2) > 200, "run a (blue)");
    assert!(count(&img, 0xff7f0e, 2) > 200, "run b (orange)");
    let runs = read_views(&t.0, &["a", "b"]).unwrap();
    let s = views_png(&runs, &t.join("v2.png")).unwrap();
    assert_eq!(s[0].at_time_s, 11.0);
    assert!((s[0].best_view_cm + 0.5).abs() < 1e-9);
    assert!((s[1].force_n - 52.0).abs() < 1e-9);
    // a missing column is named
    write(&t.join("c/timeseries.csv"), "time_s,blade_force_n\n0,0\n");
    match views_cli(&t.0, &["a", "c"]) {
        Err(FigureError::MissingColumn { column, .. }) => assert_eq!(column, "view_m"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(views_png(&[], &png), Err(FigureError::Empty(_))));
}

fn block_csv(scale: f64, visco: bool) -> String {
    let mut s = String::from("step,time_s,pressure_pa,uz_top_centre_m\n");
    let n = if visco { 68 } else { 10 };
    for k in 0..=n {
        let (t, p, u) = if visco {
            let t = 0.25 * k as f64;
            let p = 1e4 * (t / 11.0).min(1.0);
            (t, p, -scale * p / 1e4 * (1.0 + 0.02 * (t - 11.0).max(0.0)))
        } else {
            let p = 1e3 * k as f64;
            (k as f64, p, -scale * p / 1e4)
        };
        s.push_str(&format!("{k},{t},{p},{u:.12e}\n"));
    }
    s
}

#[test]
fn block_figure_from_csvs() {
    let t = TempDir::new("block");
    for (i, (_, f)) in BLOCK_FILES.iter().enumerate() {
        write(&t.join(f), &block_csv(1.19e-3 - 1e-5 * i as f64, false));
    }
    write(&t.join("viscoelastic.csv"), &block_csv(1.7e-3, true));
    let png = block_cli(&t.0).unwrap();
    assert_eq!(png, t.join("tongue_block.png"));
    keep(&png, "block_synthetic.png");
    let img = decode(&png);
    assert_eq!((img.width(), img.height()), (1320, 504));
    assert!(ink(&img) > 0.02);
    assert!(count(&img, 0x2ca02c, 2) > 200, "third elastic run (green)");
    assert!(count(&img, 0x808080, 2) > 100, "pressure (grey, dashed)");
    let curves = read_block_dir(&t.0).unwrap();
    let s = block_png(&curves, &t.join("b2.png")).unwrap();
    assert_eq!(s.visco_ramp_end.0, 11.0);
    assert_eq!(s.visco_end.0, 17.0);
    assert!((s.elastic_final_mm[0].1 + 1.19).abs() < 1e-9);
    std::fs::remove_file(t.join("viscoelastic.csv")).unwrap();
    assert!(matches!(block_cli(&t.0), Err(FigureError::Read { .. })));
}
