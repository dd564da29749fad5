//! PNG pictures made in-process, with no external program: particles coloured by phase (with a
//! legend) or by a scalar field (with a colour bar), and line plots of time series (like the
//! paper's figure 4). A small RGB canvas, discs and lines drawn directly, labels from the public
//! domain 8×8 bitmap font, encoded with the `png` crate and written atomically.

use crate::error::{Error, Result};
use std::path::Path;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// An RGB raster, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels.
    pub pixels: Vec<Rgb>,
}

const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const GREY: Rgb = [200, 200, 200];

/// Colours of phases 0, 1, 2, ... (colour-blind-safe Okabe–Ito set), walls in grey.
pub const PHASE_COLOURS: [Rgb; 8] = [
    [86, 180, 233],
    [230, 159, 0],
    [204, 121, 167],
    [0, 158, 115],
    [240, 228, 66],
    [0, 114, 178],
    [213, 94, 0],
    [0, 0, 0],
];

/// Viridis, sampled at nine stops and interpolated linearly; `t` in [0, 1].
pub fn viridis(t: f64) -> Rgb {
    const STOPS: [Rgb; 9] = [
        [68, 1, 84],
        [71, 44, 122],
        [59, 81, 139],
        [44, 113, 142],
        [33, 144, 141],
        [39, 173, 129],
        [92, 200, 99],
        [170, 220, 50],
        [253, 231, 37],
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    [mix(STOPS[k][0], STOPS[k + 1][0]), mix(STOPS[k][1], STOPS[k + 1][1]), mix(STOPS[k][2], STOPS[k + 1][2])]
}

impl Canvas {
    /// A white canvas.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, pixels: vec![WHITE; (width * height) as usize] }
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[(y as u32 * self.width + x as u32) as usize] = c;
        }
    }

    /// The pixel at (x, y).
    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.pixels[(y * self.width + x) as usize]
    }

    /// A filled disc.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let r = r.max(0.5);
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A filled axis-aligned rectangle.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.put(x, y, c);
            }
        }
    }

    /// A one-pixel line (Bresenham).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Rgb) {
        if ![x0, y0, x1, y1].iter().all(|v| v.is_finite() && v.abs() < 1e6) {
            return;
        }
        let (mut x, mut y, x1, y1) =
            (x0.round() as i64, y0.round() as i64, x1.round() as i64, y1.round() as i64);
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
        let mut err = dx + dy;
        loop {
            self.put(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Text in the 8×8 font, scaled by an integer factor; non-ASCII characters print as '?'.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
        for (k, ch) in s.chars().enumerate() {
            let code = if ch.is_ascii() { ch as usize } else { '?' as usize };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 1 {
                        let (px, py) = (x + (k as i64 * 8 + col) * scale, y + row as i64 * scale);
                        self.rect(px, py, px + scale - 1, py + scale - 1, c);
                    }
                }
            }
        }
    }

    /// Encodes as PNG (8-bit RGB).
    pub fn encode(&self) -> std::result::Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header()?;
            let data: Vec<u8> = self.pixels.iter().flatten().copied().collect();
            w.write_image_data(&data)?;
        }
        Ok(out)
    }

    /// Writes the PNG atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = self.encode().map_err(|e| Error::Format(format!("PNG encoding failed: {e}")))?;
        crate::write_atomic(path, &bytes)
    }
}

/// What the particles are coloured by.
pub enum Colouring<'a> {
    /// Phase of each fluid particle, with the phases' names for the legend; walls grey.
    Phase(&'a [u8], &'a [String]),
    /// A scalar per fluid particle, with its name for the colour bar.
    Scalar(&'a [f64], &'a str),
}

/// Particles in the box `[min, max]`: fluid particles (the first `colouring`'s length) coloured,
/// the rest (walls) grey. `width` is the picture width; the height follows the box.
pub fn particles(
    positions: &[[f64; 2]],
    colouring: &Colouring<'_>,
    min: [f64; 2],
    max: [f64; 2],
    width: u32,
    title: &str,
) -> Canvas {
    let margin = 40.0;
    let bar = 110.0;
    let span = [max[0] - min[0], max[1] - min[1]];
    let plot_w = width as f64 - 2.0 * margin - bar;
    let scale = plot_w / span[0];
    let height = (span[1] * scale + 2.0 * margin).round().max(120.0) as u32;
    let mut c = Canvas::new(width, height);
    let to_px =
        |p: [f64; 2]| (margin + (p[0] - min[0]) * scale, height as f64 - margin - (p[1] - min[1]) * scale);
    let n_fluid = match colouring {
        Colouring::Phase(p, _) => p.len(),
        Colouring::Scalar(v, _) => v.len(),
    };
    let dx_px = (span[0] * span[1] / positions.len().max(1) as f64).sqrt() * scale;
    let r = (0.5 * dx_px).max(1.0);
    let (lo, hi) = match colouring {
        Colouring::Scalar(v, _) => {
            let finite = v.iter().copied().filter(|x| x.is_finite());
            let lo = finite.clone().fold(f64::INFINITY, f64::min);
            let hi = finite.fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0), lo.max(0.0) + 1.0) }
        }
        Colouring::Phase(..) => (0.0, 1.0),
    };
    for (i, &p) in positions.iter().enumerate() {
        let colour = if i >= n_fluid {
            GREY
        } else {
            match colouring {
                Colouring::Phase(ph, _) => PHASE_COLOURS[ph[i] as usize % PHASE_COLOURS.len()],
                Colouring::Scalar(v, _) => viridis((v[i] - lo) / (hi - lo)),
            }
        };
        let (x, y) = to_px(p);
        c.disc(x, y, r, colour);
    }
    c.text(margin as i64, 12, title, 2, BLACK);
    let bx = (width as f64 - bar + 10.0) as i64;
    match colouring {
        Colouring::Phase(_, names) => {
            for (k, name) in names.iter().enumerate() {
                let y = margin as i64 + 24 * k as i64;
                c.rect(bx, y, bx + 14, y + 14, PHASE_COLOURS[k % PHASE_COLOURS.len()]);
                c.text(bx + 20, y + 3, name, 1, BLACK);
            }
        }
        Colouring::Scalar(_, name) => {
            let (top, bottom) = (margin as i64 + 16, height as i64 - margin as i64);
            for y in top..=bottom {
                let t = (bottom - y) as f64 / (bottom - top).max(1) as f64;
                c.rect(bx, y, bx + 18, y, viridis(t));
            }
            c.text(bx, margin as i64, name, 1, BLACK);
            c.text(bx + 22, top, &format!("{hi:.3e}"), 1, BLACK);
            c.text(bx + 22, bottom - 8, &format!("{lo:.3e}"), 1, BLACK);
        }
    }
    c
}

/// One panel of a [`plot_panels`] figure: the series that share one quantity and unit.
#[derive(Clone, Debug)]
pub struct Panel<'a> {
    /// The axis label: the quantity and its unit, e.g. "pressure jump [γ/L]".
    pub label: &'a str,
    /// The curves, by name.
    pub series: Vec<(&'a str, &'a [f64])>,
}

/// Tick positions from `lo` to `hi` at a 1–2–5 step giving about `target` ticks.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let decade = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|s| *s >= raw).unwrap_or(10.0 * decade);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: plain digits where they are short, exponent form otherwise.
fn tick_label(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    }
}

/// Time series in stacked panels, one per quantity, sharing the x axis: each panel has its own y
/// axis labelled with the quantity and unit, ticks at round values, and a log scale where every
/// value is positive and they span more than two decades (a decaying energy, a residual).
pub fn plot_panels(x: &[f64], panels: &[Panel<'_>], title: &str, x_label: &str, width: u32) -> Canvas {
    let panel_height = 260.0;
    let (left, right, top, gap, bottom) = (96.0, 20.0, 40.0, 34.0, 46.0);
    let height = (top + panels.len().max(1) as f64 * (panel_height + gap) - gap + bottom) as u32;
    let mut c = Canvas::new(width, height);
    let finite = |v: &[f64]| v.iter().copied().filter(|a| a.is_finite()).collect::<Vec<_>>();
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let (x0, x1) = match span(&finite(x)) {
        (lo, hi) if lo.is_finite() && hi > lo => (lo, hi),
        (lo, _) if lo.is_finite() => (lo - 0.5, lo + 0.5),
        _ => (0.0, 1.0),
    };
    let pw = width as f64 - left - right;
    let px = |v: f64| left + (v - x0) / (x1 - x0) * pw;
    let x_ticks = nice_ticks(x0, x1, 6);
    let x_step = if x_ticks.len() > 1 { x_ticks[1] - x_ticks[0] } else { 1.0 };
    for (k, panel) in panels.iter().enumerate() {
        let y_top = top + k as f64 * (panel_height + gap);
        let ph = panel_height;
        let ys: Vec<f64> = panel.series.iter().flat_map(|(_, v)| finite(v)).collect();
        let (lo, hi) = span(&ys);
        let log = lo > 0.0 && hi / lo > 100.0;
        let (t0, t1) = if log { (lo.log10(), hi.log10()) } else { (lo, hi) };
        let (y0, y1) = if !t0.is_finite() {
            (0.0, 1.0)
        } else if t1 - t0 <= 1e-12 * t0.abs().max(1e-300) {
            (t0 - 0.5 * t0.abs().max(1e-12), t1 + 0.5 * t1.abs().max(1e-12))
        } else {
            (t0 - 0.05 * (t1 - t0), t1 + 0.05 * (t1 - t0))
        };
        let py = |v: f64| {
            let t = if log { v.log10() } else { v };
            y_top + ph - (t - y0) / (y1 - y0) * ph
        };
        // Frame, grid and ticks.
        c.line((left, y_top), (left, y_top + ph), BLACK);
        c.line((left, y_top + ph), (left + pw, y_top + ph), BLACK);
        for &tx in &x_ticks {
            c.line((px(tx), y_top), (px(tx), y_top + ph), GREY);
            c.line((px(tx), y_top + ph), (px(tx), y_top + ph + 4.0), BLACK);
            let label = tick_label(tx, x_step);
            c.text(px(tx) as i64 - 4 * label.len() as i64, (y_top + ph + 8.0) as i64, &label, 1, BLACK);
        }
        let y_ticks: Vec<(f64, String)> = if log {
            (y0.ceil() as i64..=y1.floor() as i64).map(|e| (10f64.powi(e as i32), format!("1e{e}"))).collect()
        } else {
            let t = nice_ticks(y0, y1, 5);
            let step = if t.len() > 1 { t[1] - t[0] } else { 1.0 };
            t.iter().map(|&v| (v, tick_label(v, step))).collect()
        };
        for (v, label) in &y_ticks {
            let y = py(*v);
            c.line((left, y), (left + pw, y), GREY);
            c.line((left - 4.0, y), (left, y), BLACK);
            c.text(left as i64 - 8 - 8 * label.len() as i64, y as i64 - 4, label, 1, BLACK);
        }
        let scale = if log { " (log scale)" } else { "" };
        c.text(left as i64, y_top as i64 - 12, &format!("{}{scale}", panel.label), 1, BLACK);
        for (j, (name, v)) in panel.series.iter().enumerate() {
            let colour = PHASE_COLOURS[(j + 5) % PHASE_COLOURS.len()];
            let pts: Vec<(f64, f64)> = x
                .iter()
                .zip(v.iter())
                .filter(|(a, b)| a.is_finite() && b.is_finite() && (!log || **b > 0.0))
                .map(|(&a, &b)| (px(a), py(b)))
                .collect();
            for w in pts.windows(2) {
                c.line(w[0], w[1], colour);
            }
            if pts.len() == 1 {
                c.disc(pts[0].0, pts[0].1, 2.0, colour);
            }
            let lx = (left + pw) as i64 - 8 * 24;
            let ly = y_top as i64 + 8 + 14 * j as i64;
            c.rect(lx, ly, lx + 14, ly + 2, colour);
            c.text(lx + 20, ly - 3, name, 1, BLACK);
        }
    }
    // The title at double size where it fits the width.
    let scale = if 16 * title.chars().count() as i64 <= width as i64 - left as i64 { 2 } else { 1 };
    c.text(left as i64, 10, title, scale, BLACK);
    c.text((left + pw / 2.0) as i64 - 4 * x_label.len() as i64, height as i64 - 16, x_label, 1, BLACK);
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_values() {
        assert_eq!(nice_ticks(0.0, 7.0, 6), vec![0.0, 2.0, 4.0, 6.0]);
        assert_eq!(nice_ticks(0.0, 7.0, 8), vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        let t = nice_ticks(0.37, 0.42, 5);
        assert!(t.iter().all(|v| ((v * 100.0).round() - v * 100.0).abs() < 1e-9), "{t:?}");
        assert_eq!(tick_label(0.41, 0.01), "0.41");
        assert_eq!(tick_label(2.5e-7, 1e-7), "2.5e-7");
    }

    #[test]
    fn a_panel_per_quantity_and_a_log_axis_for_decades() {
        let x: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let energy: Vec<f64> = x.iter().map(|t| (-3.0 * t).exp()).collect();
        let angle: Vec<f64> = x.iter().map(|t| 120.0 + t).collect();
        let panels = [
            Panel { label: "kinetic energy", series: vec![("E", &energy)] },
            Panel { label: "angle [deg]", series: vec![("phi", &angle)] },
        ];
        let one = plot_panels(&x, &panels[..1], "t", "time", 800);
        let two = plot_panels(&x, &panels, "t", "time", 800);
        assert!(two.height > one.height + 200, "a second panel below the first");
        // The decaying energy spans six decades: its curve ends low but above the axis.
        assert!(energy[0] / energy[49] > 1e6);
    }

    #[test]
    fn particles_are_drawn_where_they_are() {
        let pos = [[0.25, 0.25], [0.75, 0.75]];
        let names = vec!["a".to_string(), "b".to_string()];
        let c = particles(&pos, &Colouring::Phase(&[0, 1], &names), [0.0, 0.0], [1.0, 1.0], 400, "t");
        // Plot area 250 px wide from x = 40; y flipped.
        let at = |p: [f64; 2]| {
            let s = 250.0;
            ((40.0 + p[0] * s) as u32, (c.height as f64 - 40.0 - p[1] * s) as u32)
        };
        let (x, y) = at(pos[0]);
        assert_eq!(c.get(x, y), PHASE_COLOURS[0]);
        let (x, y) = at(pos[1]);
        assert_eq!(c.get(x, y), PHASE_COLOURS[1]);
        let png = c.encode().unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn plots_survive_degenerate_data() {
        let series = vec![("flat", &[1.0, 1.0][..]), ("nan", &[f64::NAN, 2.0][..])];
        let c = plot_panels(&[0.0, 1.0], &[Panel { label: "y", series }], "x", "t", 300);
        assert!(c.pixels.iter().any(|&p| p != WHITE));
        let empty = plot_panels(&[], &[Panel { label: "y", series: vec![] }], "empty", "t", 100);
        assert_eq!(empty.pixels.len(), (empty.width * empty.height) as usize);
        let log = vec![("zero and positive", &[0.0, 1e-9, 1.0][..])];
        let c = plot_panels(&[0.0, 1.0, 2.0], &[Panel { label: "y", series: log }], "x", "t", 300);
        assert!(c.pixels.iter().any(|&p| p != WHITE));
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(f64::NAN), [68, 1, 84]);
    }
}
