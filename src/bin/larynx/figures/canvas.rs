//! Drawing primitives on a plotters bitmap: anti-aliased pixel-space lines
//! (solid, dashed, dash-dot), filled polygons, markers, text rasterised with
//! ab_glyph from the embedded font (plotters' own ab_glyph text drops the
//! glyphs' side bearings), and a small matplotlib-like axes helper (nice
//! ticks, grid, frame, labels, legends).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
pub(crate) use plotters::style::text_anchor::{HPos, VPos};

use super::FigureError;

/// Pixels per typographic point (the Python figures' 130 dpi).
pub(crate) const PX_PER_PT: f64 = 130.0 / 72.0;

/// Size in pixels (ab_glyph scale: ascent to descent) of a font of `pt`
/// points, so that the em is `pt` points at 130 dpi as in matplotlib.
pub(crate) fn font_px(pt: f64) -> f64 {
    pt * PX_PER_PT * 1.16
}

/// A line width given in points, in pixels.
pub(crate) fn lw(pt: f64) -> f64 {
    (pt * PX_PER_PT).max(1.0)
}

pub(crate) type P = (f64, f64);

/// The bounding box (x_min, x_max, y_min, y_max) of points (infinite and
/// inverted for none).
pub(crate) fn bounding_box(points: impl IntoIterator<Item = P>) -> (f64, f64, f64, f64) {
    points.into_iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(x0, x1, y0, y1), p| (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1)),
    )
}

pub(crate) fn rgb(hex: u32) -> RGBColor {
    RGBColor((hex >> 16) as u8, (hex >> 8) as u8, hex as u8)
}

pub(crate) fn rgba(hex: u32, alpha: f64) -> RGBAColor {
    rgb(hex).mix(alpha)
}

pub(crate) fn opaque(c: RGBColor) -> RGBAColor {
    c.mix(1.0)
}

fn draw_err<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError::Draw(e.to_string())
}

/// Line pattern; dash lengths scale with the line width as in matplotlib.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum LineStyle {
    Solid,
    Dashed,
    DashDot,
}

impl LineStyle {
    fn pattern(self, width: f64) -> Option<Vec<f64>> {
        let w = width.max(1.2);
        match self {
            LineStyle::Solid => None,
            LineStyle::Dashed => Some(vec![3.7 * w, 1.6 * w]),
            LineStyle::DashDot => Some(vec![6.4 * w, 1.6 * w, 1.0 * w, 1.6 * w]),
        }
    }
}

/// Marker shapes of the figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Marker {
    Circle,
    Square,
    TriangleDown,
}

/// Splits a polyline into its "on" pieces for a dash `pattern` (on, off, ...).
pub(crate) fn dash_split(pts: &[P], pattern: &[f64]) -> Vec<Vec<P>> {
    let mut out = vec![];
    if pts.len() < 2 || pattern.is_empty() {
        return out;
    }
    let mut k = 0;
    let mut left = pattern[0];
    let mut on = true;
    let mut cur = vec![pts[0]];
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut t0 = 0.0;
        while len - t0 > left {
            t0 += left;
            let s = t0 / len;
            let p = (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1));
            if on {
                cur.push(p);
                out.push(std::mem::take(&mut cur));
            } else {
                cur = vec![p];
            }
            on = !on;
            k = (k + 1) % pattern.len();
            left = pattern[k];
        }
        left -= len - t0;
        if on {
            cur.push(b);
        }
    }
    if on && cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Glyphs of `text` on a baseline at y = 0 from x = 0 (with kerning), the
/// advance width, ascent and descent (negative).
fn layout(
    f: &ab_glyph::FontRef<'static>,
    text: &str,
    size: f64,
) -> (Vec<ab_glyph::Glyph>, f64, f64, f64) {
    use ab_glyph::{Font, ScaleFont};
    let sf = f.as_scaled(size as f32);
    let mut x = 0f32;
    let mut prev = None;
    let mut glyphs = vec![];
    for ch in text.chars() {
        let id = sf.glyph_id(ch);
        if let Some(p) = prev {
            x += sf.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(size as f32, ab_glyph::point(x, 0.0)));
        x += sf.h_advance(id);
        prev = Some(id);
    }
    (glyphs, x as f64, sf.ascent() as f64, sf.descent() as f64)
}

fn l2_len(a: P, b: P) -> f64 {
    (b.0 - a.0).hypot(b.1 - a.1)
}

fn ipt(p: P) -> (i32, i32) {
    (p.0.round() as i32, p.1.round() as i32)
}

/// A white bitmap of `w` × `h` pixels that is written to `path` by `finish`.
pub(crate) struct Canvas<'a> {
    pub area: DrawingArea<BitMapBackend<'a>, Shift>,
    pub w: u32,
    pub h: u32,
    path: &'a Path,
}

impl<'a> Canvas<'a> {
    pub fn new(path: &'a Path, w: u32, h: u32) -> Result<Self, FigureError> {
        super::font()?;
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("png") => {}
            _ => {
                return Err(FigureError::Output {
                    path: path.to_path_buf(),
                    reason: "the figure file must end in .png".into(),
                })
            }
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| FigureError::Output {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        }
        let area = BitMapBackend::new(path, (w, h)).into_drawing_area();
        area.fill(&WHITE).map_err(draw_err)?;
        Ok(Canvas { area, w, h, path })
    }

    /// Encodes and writes the PNG.
    pub fn finish(self) -> Result<(), FigureError> {
        self.area.present().map_err(|e| FigureError::Output {
            path: self.path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    pub fn polyline(
        &self,
        pts: &[P],
        color: RGBAColor,
        width: f64,
        dash: LineStyle,
    ) -> Result<(), FigureError> {
        if pts.len() < 2 {
            return Ok(());
        }
        match dash.pattern(width) {
            None => self.solid(pts, color, width, false),
            Some(pat) => {
                for piece in dash_split(pts, &pat) {
                    self.solid(&piece, color, width, true)?;
                }
                Ok(())
            }
        }
    }

    /// A solid polyline with butt (square, not extended) ends.
    pub fn polyline_butt(
        &self,
        pts: &[P],
        color: RGBAColor,
        width: f64,
    ) -> Result<(), FigureError> {
        if pts.len() < 2 {
            return Ok(());
        }
        self.solid(pts, color, width, true)
    }

    /// An anti-aliased polyline of `width` pixels (round joins; round caps,
    /// or butt caps if `butt`): the coverage of each pixel is that of its
    /// nearest segment.
    fn solid(
        &self,
        pts: &[P],
        color: RGBAColor,
        width: f64,
        butt: bool,
    ) -> Result<(), FigureError> {
        let hw = 0.5 * width.max(1.0);
        let (x0, x1, y0, y1) = bounding_box(pts.iter().copied());
        let (xa, ya) = (
            ((x0 - hw - 1.0).floor() as i64).max(0),
            ((y0 - hw - 1.0).floor() as i64).max(0),
        );
        let (xb, yb) = (
            ((x1 + hw + 1.0).ceil() as i64).min(self.w as i64 - 1),
            ((y1 + hw + 1.0).ceil() as i64).min(self.h as i64 - 1),
        );
        if xb < xa || yb < ya {
            return Ok(());
        }
        let gw = (xb - xa + 1) as usize;
        let mut cov = vec![0f32; gw * (yb - ya + 1) as usize];
        let nseg = pts.len() - 1;
        for (i, s) in pts.windows(2).enumerate() {
            let (a, b) = (s[0], s[1]);
            let len = l2_len(a, b);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let l2 = dx * dx + dy * dy;
            let sx0 = ((a.0.min(b.0) - hw - 1.0).floor() as i64).max(xa);
            let sx1 = ((a.0.max(b.0) + hw + 1.0).ceil() as i64).min(xb);
            let sy0 = ((a.1.min(b.1) - hw - 1.0).floor() as i64).max(ya);
            let sy1 = ((a.1.max(b.1) + hw + 1.0).ceil() as i64).min(yb);
            for y in sy0..=sy1 {
                for x in sx0..=sx1 {
                    let q = (x as f64 + 0.5, y as f64 + 0.5);
                    let tu = if l2 > 0.0 {
                        ((q.0 - a.0) * dx + (q.1 - a.1) * dy) / l2
                    } else {
                        0.0
                    };
                    let over = if tu < 0.0 && i == 0 {
                        -tu * len
                    } else if tu > 1.0 && i == nseg - 1 {
                        (tu - 1.0) * len
                    } else {
                        0.0
                    };
                    let c = if butt && over > 0.0 {
                        // distance to the infinite line, cut at the end
                        let d = (q.0 - a.0 - tu * dx).hypot(q.1 - a.1 - tu * dy);
                        (hw + 0.5 - d)
                            .clamp(0.0, 1.0)
                            .min((0.5 - over).clamp(0.0, 1.0)) as f32
                    } else {
                        let t = tu.clamp(0.0, 1.0);
                        let d = (q.0 - a.0 - t * dx).hypot(q.1 - a.1 - t * dy);
                        (hw + 0.5 - d).clamp(0.0, 1.0) as f32
                    };
                    let k = (y - ya) as usize * gw + (x - xa) as usize;
                    if c > cov[k] {
                        cov[k] = c;
                    }
                }
            }
        }
        for (k, &c) in cov.iter().enumerate() {
            if c > 0.0 {
                let (x, y) = (xa + (k % gw) as i64, ya + (k / gw) as i64);
                self.blend(x as i32, y as i32, color, c as f64)?;
            }
        }
        Ok(())
    }

    fn blend(&self, x: i32, y: i32, color: RGBAColor, coverage: f64) -> Result<(), FigureError> {
        self.area
            .draw_pixel((x, y), &color.mix(coverage))
            .map_err(draw_err)
    }

    /// An anti-aliased filled disc.
    pub fn disc(&self, c: P, r: f64, color: RGBAColor) -> Result<(), FigureError> {
        let (xa, xb) = (
            (c.0 - r - 1.0).floor() as i32,
            (c.0 + r + 1.0).ceil() as i32,
        );
        let (ya, yb) = (
            (c.1 - r - 1.0).floor() as i32,
            (c.1 + r + 1.0).ceil() as i32,
        );
        for y in ya.max(0)..=yb.min(self.h as i32 - 1) {
            for x in xa.max(0)..=xb.min(self.w as i32 - 1) {
                let d = (x as f64 + 0.5 - c.0).hypot(y as f64 + 0.5 - c.1);
                let cov = (r + 0.5 - d).clamp(0.0, 1.0);
                if cov > 0.0 {
                    self.blend(x, y, color, cov)?;
                }
            }
        }
        Ok(())
    }

    pub fn fill(&self, pts: &[P], color: RGBAColor) -> Result<(), FigureError> {
        if pts.len() < 3 {
            return Ok(());
        }
        let v: Vec<(i32, i32)> = pts.iter().map(|&p| ipt(p)).collect();
        self.area
            .draw(&Polygon::new(v, color.filled()))
            .map_err(draw_err)
    }

    pub fn closed_outline(
        &self,
        pts: &[P],
        color: RGBAColor,
        width: f64,
        dash: LineStyle,
    ) -> Result<(), FigureError> {
        let mut v = pts.to_vec();
        if let Some(&p) = pts.first() {
            v.push(p);
        }
        self.polyline(&v, color, width, dash)
    }

    pub fn rect(
        &self,
        a: P,
        b: P,
        fill: Option<RGBAColor>,
        edge: Option<(RGBAColor, f64)>,
    ) -> Result<(), FigureError> {
        let pts = [a, (b.0, a.1), b, (a.0, b.1)];
        if let Some(f) = fill {
            self.area
                .draw(&Rectangle::new([ipt(a), ipt(b)], f.filled()))
                .map_err(draw_err)?;
        }
        if let Some((c, w)) = edge {
            self.closed_outline(&pts, c, w, LineStyle::Solid)?;
        }
        Ok(())
    }

    /// A rectangle with rounded corners (radius `r`), filled and outlined.
    pub fn round_rect(
        &self,
        a: P,
        b: P,
        r: f64,
        fill: RGBAColor,
        edge: RGBAColor,
    ) -> Result<(), FigureError> {
        let mut pts = vec![];
        let corners = [
            ((b.0 - r, a.1 + r), -90.0f64),
            ((b.0 - r, b.1 - r), 0.0),
            ((a.0 + r, b.1 - r), 90.0),
            ((a.0 + r, a.1 + r), 180.0),
        ];
        for (c, start) in corners {
            for k in 0..=6 {
                let t = (start + 15.0 * k as f64).to_radians();
                pts.push((c.0 + r * t.cos(), c.1 + r * t.sin()));
            }
        }
        self.fill(&pts, fill)?;
        self.closed_outline(&pts, edge, 1.0, LineStyle::Solid)
    }

    /// A marker of `size` pixels centred on `c`.
    pub fn marker(
        &self,
        kind: Marker,
        c: P,
        size: f64,
        face: RGBAColor,
        edge: RGBAColor,
    ) -> Result<(), FigureError> {
        let h = 0.5 * size;
        let pts: Vec<P> = match kind {
            Marker::Circle => {
                // matplotlib: `size` is the face's diameter, the 1-pt edge
                // centred on its boundary
                let ew = lw(1.0);
                self.disc(c, h + 0.5 * ew, edge)?;
                return self.disc(c, (h - 0.5 * ew).max(0.5), face);
            }
            Marker::Square => vec![
                (c.0 - h, c.1 - h),
                (c.0 + h, c.1 - h),
                (c.0 + h, c.1 + h),
                (c.0 - h, c.1 + h),
            ],
            Marker::TriangleDown => vec![(c.0 - h, c.1 - h), (c.0 + h, c.1 - h), (c.0, c.1 + h)],
        };
        self.fill(&pts, face)?;
        self.closed_outline(&pts, edge, 1.0, LineStyle::Solid)
    }

    /// Width and height (ascent to descent) in pixels of `text` at font
    /// size `size` (ab_glyph's pixel scale).
    pub fn text_size(&self, text: &str, size: f64) -> (f64, f64) {
        match super::font() {
            Ok(f) => {
                let (_, w, asc, desc) = layout(f, text, size);
                (w, asc - desc)
            }
            Err(_) => (0.6 * size * text.chars().count() as f64, size),
        }
    }

    /// Anti-aliased text anchored at `p` (h: left/centre/right, v:
    /// top/centre/bottom of the ascent-descent box, in the text's own
    /// direction); `rotate`: reads bottom to top (for y-axis labels).
    #[allow(clippy::too_many_arguments)]
    pub fn text(
        &self,
        text: &str,
        p: P,
        size: f64,
        color: RGBAColor,
        h: HPos,
        v: VPos,
        rotate: bool,
    ) -> Result<(), FigureError> {
        use ab_glyph::Font;
        if text.is_empty() {
            return Ok(());
        }
        let f = super::font()?;
        let (glyphs, w, asc, desc) = layout(f, text, size);
        let dx = match h {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * w,
            HPos::Right => -w,
        };
        let base = match v {
            VPos::Top => asc,
            VPos::Center => 0.5 * (asc + desc),
            VPos::Bottom => desc,
        };
        let mut res = Ok(());
        for g in glyphs {
            if let Some(o) = f.outline_glyph(g) {
                let b = o.px_bounds();
                o.draw(|gx, gy, cov| {
                    if cov <= 0.0 || res.is_err() {
                        return;
                    }
                    let tx = b.min.x as f64 + gx as f64 + dx;
                    let ty = b.min.y as f64 + gy as f64 + base;
                    let (x, y) = if rotate {
                        (p.0 + ty, p.1 - tx)
                    } else {
                        (p.0 + tx, p.1 + ty)
                    };
                    res = self.blend(
                        x.floor() as i32,
                        y.floor() as i32,
                        color,
                        cov.min(1.0) as f64,
                    );
                });
            }
        }
        res
    }

    /// Sets one pixel (for image-like fills).
    pub fn pixel(&self, x: i32, y: i32, color: RGBColor) -> Result<(), FigureError> {
        self.area.draw_pixel((x, y), &color).map_err(draw_err)
    }
}

/// "Nice" tick positions in [lo, hi] (steps 1, 2, 2.5, 5 × 10^k, at most
/// `bins` intervals, as matplotlib's default locator) and the number of
/// decimals their labels need.
pub(crate) fn ticks(lo: f64, hi: f64, bins: usize) -> (Vec<f64>, usize) {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater)
        || !lo.is_finite()
        || !hi.is_finite()
    {
        return (vec![], 0);
    }
    let raw = (hi - lo) / bins.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let m = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|m| m * mag >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0);
    let step = m * mag;
    let mut out = vec![];
    let mut k = (lo / step - 1e-9).ceil();
    while k * step <= hi + 1e-9 * step {
        let v = k * step;
        out.push(if v.abs() < 1e-12 * step { 0.0 } else { v });
        k += 1.0;
    }
    let mut dec = 0;
    while dec < 10 {
        let s = step * 10f64.powi(dec as i32);
        if (s - s.round()).abs() < 1e-6 * s.max(1.0) {
            break;
        }
        dec += 1;
    }
    (out, dec)
}

/// A tick label as matplotlib writes it (a real minus sign).
pub(crate) fn tick_label(v: f64, dec: usize) -> String {
    let s = format!("{v:.dec$}");
    if let Some(r) = s.strip_prefix('-') {
        if r.chars().all(|c| c == '0' || c == '.') {
            return r.to_string();
        }
        format!("\u{2212}{r}")
    } else {
        s
    }
}

/// A number as Python's `{:g}` for the values of the figures (times in s).
pub(crate) fn fmt_g(v: f64) -> String {
    if v == v.round() && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Data limits with matplotlib's 5 % margins.
pub(crate) fn auto_range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        return (lo - d, hi + d);
    }
    let m = 0.05 * (hi - lo);
    (lo - m, hi + m)
}

/// A rectangle of the figure in pixels with data ranges: maps data to pixels
/// and draws the grid, frame, ticks and labels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Axes {
    pub x0: f64,
    pub y0: f64,
    pub w: f64,
    pub h: f64,
    pub xr: (f64, f64),
    pub yr: (f64, f64),
    /// Font sizes relative to the 130-dpi lateral figures.
    pub font: f64,
}

pub(crate) const TICK_PT: f64 = 10.0;

/// The centre of the pixel that holds `v` (crisp 1-px axis-parallel lines).
fn snap(v: f64) -> f64 {
    v.floor() + 0.5
}
const TICK_LEN: f64 = 6.0;

impl Axes {
    pub fn px(&self, p: P) -> P {
        (
            self.x0 + (p.0 - self.xr.0) / (self.xr.1 - self.xr.0) * self.w,
            self.y0 + self.h - (p.1 - self.yr.0) / (self.yr.1 - self.yr.0) * self.h,
        )
    }

    pub fn pxs(&self, pts: &[P]) -> Vec<P> {
        pts.iter().map(|&p| self.px(p)).collect()
    }

    /// matplotlib's tick space: the axis length over 3 (x) or 2 (y) tick
    /// label font sizes, at most 9 intervals.
    fn bins(&self, len: f64, per: f64) -> usize {
        let pt = len / (PX_PER_PT * self.font);
        ((pt / (TICK_PT * per)) as usize).clamp(2, 9)
    }

    pub fn xticks(&self) -> (Vec<f64>, usize) {
        ticks(self.xr.0, self.xr.1, self.bins(self.w, 3.0))
    }

    pub fn yticks(&self) -> (Vec<f64>, usize) {
        ticks(self.yr.0, self.yr.1, self.bins(self.h, 2.0))
    }

    /// Grid lines at the ticks (matplotlib's grey #b0b0b0 at `alpha`).
    pub fn grid(&self, c: &Canvas, alpha: f64) -> Result<(), FigureError> {
        let col = rgba(0xb0b0b0, alpha);
        for x in self.xticks().0 {
            let px = snap(self.px((x, 0.0)).0);
            c.polyline(
                &[(px, self.y0), (px, self.y0 + self.h)],
                col,
                1.0,
                LineStyle::Solid,
            )?;
        }
        for y in self.yticks().0 {
            let py = snap(self.px((0.0, y)).1);
            c.polyline(
                &[(self.x0, py), (self.x0 + self.w, py)],
                col,
                1.0,
                LineStyle::Solid,
            )?;
        }
        Ok(())
    }

    /// A horizontal line across the axes at data `y`.
    pub fn hline(
        &self,
        c: &Canvas,
        y: f64,
        color: RGBAColor,
        width: f64,
        dash: LineStyle,
    ) -> Result<(), FigureError> {
        let py = self.px((0.0, y)).1;
        let py = if width <= 1.5 { snap(py) } else { py };
        c.polyline(&[(self.x0, py), (self.x0 + self.w, py)], color, width, dash)
    }

    /// The frame, the ticks and their labels (bottom and left).
    pub fn frame(&self, c: &Canvas) -> Result<(), FigureError> {
        let fs = font_px(TICK_PT * self.font);
        let k = opaque(BLACK);
        let (xt, xd) = self.xticks();
        for x in xt {
            let px = snap(self.px((x, 0.0)).0);
            let yb = snap(self.y0 + self.h);
            c.polyline(&[(px, yb), (px, yb + TICK_LEN)], k, 1.0, LineStyle::Solid)?;
            c.text(
                &tick_label(x, xd),
                (px, yb + TICK_LEN + 3.0),
                fs,
                k,
                HPos::Center,
                VPos::Top,
                false,
            )?;
        }
        let (yt, yd) = self.yticks();
        for y in yt {
            let py = snap(self.px((0.0, y)).1);
            let x0 = snap(self.x0);
            c.polyline(&[(x0 - TICK_LEN, py), (x0, py)], k, 1.0, LineStyle::Solid)?;
            c.text(
                &tick_label(y, yd),
                (self.x0 - TICK_LEN - 4.0, py),
                fs,
                k,
                HPos::Right,
                VPos::Center,
                false,
            )?;
        }
        self.border(c)
    }

    pub fn border(&self, c: &Canvas) -> Result<(), FigureError> {
        let (a, b) = (
            (snap(self.x0), snap(self.y0)),
            (snap(self.x0 + self.w), snap(self.y0 + self.h)),
        );
        c.rect(a, b, None, Some((opaque(BLACK), 1.0)))
    }

    /// Ticks and labels of a second y axis on the right, range `yr`.
    pub fn right_axis(&self, c: &Canvas, yr: (f64, f64), label: &str) -> Result<(), FigureError> {
        let fs = font_px(TICK_PT * self.font);
        let k = opaque(BLACK);
        let (yt, yd) = ticks(yr.0, yr.1, self.bins(self.h, 2.0));
        let xr = self.x0 + self.w;
        let mut widest: f64 = 0.0;
        for y in yt {
            let py = snap(self.y0 + self.h - (y - yr.0) / (yr.1 - yr.0) * self.h);
            let xr = snap(xr);
            c.polyline(&[(xr, py), (xr + TICK_LEN, py)], k, 1.0, LineStyle::Solid)?;
            let s = tick_label(y, yd);
            widest = widest.max(c.text_size(&s, fs).0);
            c.text(
                &s,
                (xr + TICK_LEN + 4.0, py),
                fs,
                k,
                HPos::Left,
                VPos::Center,
                false,
            )?;
        }
        let x = xr + TICK_LEN + 4.0 + widest + 8.0 + 0.5 * fs;
        c.text(
            label,
            (x, self.y0 + 0.5 * self.h),
            fs,
            k,
            HPos::Center,
            VPos::Center,
            true,
        )
    }

    /// The label below the x tick labels.
    pub fn xlabel(&self, c: &Canvas, text: &str) -> Result<(), FigureError> {
        let fs = font_px(TICK_PT * self.font);
        let y = self.y0 + self.h + TICK_LEN + 3.0 + fs + 6.0;
        c.text(
            text,
            (self.x0 + 0.5 * self.w, y),
            fs,
            opaque(BLACK),
            HPos::Center,
            VPos::Top,
            false,
        )
    }

    /// The label left of the y tick labels (rotated).
    pub fn ylabel(&self, c: &Canvas, text: &str) -> Result<(), FigureError> {
        let fs = font_px(TICK_PT * self.font);
        let (yt, yd) = self.yticks();
        let widest = yt
            .iter()
            .map(|&y| c.text_size(&tick_label(y, yd), fs).0)
            .fold(0.0, f64::max);
        let x = self.x0 - TICK_LEN - 4.0 - widest - 6.0 - 0.5 * fs;
        c.text(
            text,
            (x, self.y0 + 0.5 * self.h),
            fs,
            opaque(BLACK),
            HPos::Center,
            VPos::Center,
            true,
        )
    }

    /// Title lines centred above the axes (the last line just above).
    pub fn title(&self, c: &Canvas, lines: &[&str], pt: f64) -> Result<(), FigureError> {
        let fs = font_px(pt * self.font);
        let lh = 1.2 * fs;
        let n = lines.len() as f64;
        for (i, l) in lines.iter().enumerate() {
            let y = self.y0 - 8.0 - (n - 1.0 - i as f64) * lh;
            c.text(
                l,
                (self.x0 + 0.5 * self.w, y),
                fs,
                opaque(BLACK),
                HPos::Center,
                VPos::Bottom,
                false,
            )?;
        }
        Ok(())
    }
}

/// What a legend entry shows beside its label.
#[derive(Clone, Debug)]
pub(crate) enum Handle {
    Patch {
        face: RGBAColor,
        edge: RGBAColor,
    },
    Line {
        color: RGBAColor,
        width: f64,
        dash: LineStyle,
    },
    Mark {
        kind: Marker,
        size: f64,
        face: RGBAColor,
        edge: RGBAColor,
    },
    LineMark {
        color: RGBAColor,
        width: f64,
        size: f64,
    },
}

const HANDLE_W: f64 = 36.0;

fn draw_handle(c: &Canvas, h: &Handle, x: f64, y: f64) -> Result<(), FigureError> {
    match *h {
        Handle::Patch { face, edge } => c.rect(
            (x, y - 6.0),
            (x + HANDLE_W, y + 6.0),
            Some(face),
            Some((edge, 1.5)),
        ),
        Handle::Line {
            color,
            width,
            dash: LineStyle::Solid,
        } => c.polyline_butt(&[(x, y), (x + HANDLE_W, y)], color, width),
        Handle::Line { color, width, dash } => {
            c.polyline(&[(x, y), (x + HANDLE_W, y)], color, width, dash)
        }
        Handle::Mark {
            kind,
            size,
            face,
            edge,
        } => c.marker(kind, (x + 0.5 * HANDLE_W, y), size, face, edge),
        Handle::LineMark { color, width, size } => {
            c.polyline_butt(&[(x, y), (x + HANDLE_W, y)], color, width)?;
            c.marker(Marker::Circle, (x + 0.5 * HANDLE_W, y), size, color, color)
        }
    }
}

/// Row height of a legend at font `pt`.
pub(crate) fn legend_row_h(pt: f64) -> f64 {
    1.45 * font_px(pt)
}

/// Size of a legend laid out in `ncol` columns (filled column by column).
pub(crate) fn legend_size(
    c: &Canvas,
    entries: &[(Handle, String)],
    ncol: usize,
    pt: f64,
) -> (f64, f64, Vec<f64>) {
    let fs = font_px(pt);
    let ncol = ncol.clamp(1, entries.len().max(1));
    let nrow = entries.len().div_ceil(ncol);
    let mut widths = vec![0.0f64; ncol];
    for (i, (_, l)) in entries.iter().enumerate() {
        let col = i / nrow.max(1);
        widths[col] = widths[col].max(HANDLE_W + 8.0 + c.text_size(l, fs).0);
    }
    let gap = 2.0 * fs;
    let w = widths.iter().sum::<f64>() + gap * (ncol.saturating_sub(1)) as f64;
    (w, nrow as f64 * legend_row_h(pt), widths)
}

/// Draws a legend with its top-left corner at `at`; `boxed`: a white box
/// with a grey edge behind it (matplotlib's in-axes legend).
pub(crate) fn legend(
    c: &Canvas,
    entries: &[(Handle, String)],
    ncol: usize,
    pt: f64,
    at: P,
    boxed: bool,
) -> Result<(), FigureError> {
    if entries.is_empty() {
        return Ok(());
    }
    let fs = font_px(pt);
    let ncol = ncol.clamp(1, entries.len());
    let nrow = entries.len().div_ceil(ncol);
    let (w, h, widths) = legend_size(c, entries, ncol, pt);
    let rh = legend_row_h(pt);
    if boxed {
        c.round_rect(
            (at.0 - 6.0, at.1 - 4.0),
            (at.0 + w + 6.0, at.1 + h + 4.0),
            4.0,
            WHITE.mix(0.8),
            rgba(0xcccccc, 1.0),
        )?;
    }
    let gap = 2.0 * fs;
    let mut x = at.0;
    for (col, cw) in widths.iter().enumerate() {
        for row in 0..nrow {
            let i = col * nrow + row;
            let Some((hd, label)) = entries.get(i) else {
                break;
            };
            let y = at.1 + (row as f64 + 0.5) * rh;
            draw_handle(c, hd, x, y)?;
            c.text(
                label,
                (x + HANDLE_W + 8.0, y),
                fs,
                opaque(BLACK),
                HPos::Left,
                VPos::Center,
                false,
            )?;
        }
        x += cw + gap;
    }
    Ok(())
}

/// The viridis colour map (matplotlib's, sampled at k/16, linear in between).
pub(crate) fn viridis(t: f64) -> RGBColor {
    const V: [(u8, u8, u8); 17] = [
        (68, 1, 84),
        (72, 24, 106),
        (71, 45, 123),
        (66, 64, 134),
        (59, 82, 139),
        (51, 99, 141),
        (44, 114, 142),
        (38, 130, 142),
        (33, 145, 140),
        (31, 160, 136),
        (40, 174, 128),
        (63, 188, 115),
        (94, 201, 98),
        (132, 212, 75),
        (173, 220, 48),
        (216, 226, 25),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * 16.0;
    let k = (s.floor() as usize).min(15);
    let f = s - k as f64;
    let (a, b) = (V[k], V[k + 1]);
    let mix = |x: u8, y: u8| (x as f64 + f * (y as f64 - x as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Even-odd point-in-polygon test.
pub(crate) fn inside(poly: &[P], q: P) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a.1 > q.1) != (b.1 > q.1) && q.0 < (b.0 - a.0) * (q.1 - a.1) / (b.1 - a.1) + a.0 {
            c = !c;
        }
    }
    c
}
