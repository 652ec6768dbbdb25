//! The experiments' plots, as PNG and SVG, drawn with plotters.
//!
//! Text is drawn with DejaVu Sans, built into the binary (assets/, under its Bitstream
//! Vera licence) and registered with plotters' ab_glyph renderer: plots render on a
//! machine without any system fonts.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() {
    static REGISTER: Once = Once::new();
    REGISTER.call_once(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the built-in DejaVu Sans is a valid font"));
    });
}

/// Something that can draw itself on any plotters backend.
pub trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `stem.png` and `stem.svg`.
pub fn save(stem: &Path, figure: &impl Figure) -> Result<(), String> {
    register_font();
    let size = (960, 640);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        figure.draw(&root)?;
        root.present()
            .map_err(|e| format!("{}: {e}", png.display()))?;
    }
    let root = SVGBackend::new(&svg, size).into_drawing_area();
    figure.draw(&root)?;
    root.present()
        .map_err(|e| format!("{}: {e}", svg.display()))
}

fn drawing<E: std::fmt::Display>(e: E) -> String {
    format!("drawing failed: {e}")
}

/// A box plot with the raw points and the means, like the paper's Fig. 5: red boxes for
/// the quartiles (whiskers to the extremes), black raw points, green diamonds at means.
pub struct BoxPlot {
    pub title: String,
    pub y_label: String,
    pub groups: Vec<(String, Vec<f64>)>,
}

impl Figure for BoxPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(drawing)?;
        let all: Vec<f64> = self
            .groups
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .collect();
        let (low, high) = padded_range(&all, false);
        let k = self.groups.len();
        let names: Vec<String> = self.groups.iter().map(|(n, _)| n.clone()).collect();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, 24))
            .margin(20)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5f64..k as f64 + 0.5, low..high)
            .map_err(drawing)?;
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 1.0 && (i as usize) <= names.len() {
                names[i as usize - 1].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(k * 2 + 1)
            .x_label_formatter(&label)
            .y_desc(&self.y_label)
            .label_style((FAMILY, 16))
            .draw()
            .map_err(drawing)?;
        for (i, (_, values)) in self.groups.iter().enumerate() {
            let x = i as f64 + 1.0;
            let d = crate::stats::describe(values);
            let jitter = |j: usize| ((j * 7919) % 101) as f64 / 100.0 * 0.3 - 0.15;
            chart
                .draw_series(
                    values
                        .iter()
                        .enumerate()
                        .map(|(j, &y)| Circle::new((x + jitter(j), y), 2, BLACK.mix(0.6).filled())),
                )
                .map_err(drawing)?;
            let red = RED.stroke_width(2);
            chart
                .draw_series([Rectangle::new([(x - 0.25, d.q1), (x + 0.25, d.q3)], red)])
                .map_err(drawing)?;
            chart
                .draw_series([
                    PathElement::new(vec![(x - 0.25, d.median), (x + 0.25, d.median)], red),
                    PathElement::new(vec![(x, d.q3), (x, d.max)], red),
                    PathElement::new(vec![(x, d.q1), (x, d.min)], red),
                ])
                .map_err(drawing)?;
            let diamond = EmptyElement::at((x, d.mean))
                + Polygon::new(
                    vec![(0, -8), (8, 0), (0, 8), (-8, 0)],
                    GREEN.mix(0.85).filled(),
                );
            chart.draw_series([diamond]).map_err(drawing)?;
        }
        Ok(())
    }
}

/// Lines of (x, y) points, one per series, optionally with a log10 y axis.
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_y: bool,
    /// A log2 x axis (for budgets that double).
    pub log_x: bool,
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

impl Figure for LinePlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(drawing)?;
        let transform = |y: f64| if self.log_y { y.max(1e-3).log10() } else { y };
        let transform_x = |x: f64| if self.log_x { x.max(1e-9).log2() } else { x };
        let xs: Vec<f64> = self
            .series
            .iter()
            .flat_map(|(_, p)| p.iter().map(|q| transform_x(q.0)))
            .collect();
        let ys: Vec<f64> = self
            .series
            .iter()
            .flat_map(|(_, p)| p.iter().map(|q| transform(q.1)))
            .collect();
        let (x_low, x_high) = padded_range(&xs, !self.log_x);
        let (y_low, y_high) = padded_range(&ys, !self.log_y);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, 24))
            .margin(20)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x_low..x_high, y_low..y_high)
            .map_err(drawing)?;
        let log_label = |v: &f64| format_number(10f64.powf(*v));
        let log2_label = |v: &f64| format_number(2f64.powf(*v));
        let plain_label = |v: &f64| format_number(*v);
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FAMILY, 16));
        if self.log_x {
            mesh.x_label_formatter(&log2_label);
        } else {
            mesh.x_label_formatter(&plain_label);
        }
        if self.log_y {
            mesh.y_label_formatter(&log_label);
        } else {
            mesh.y_label_formatter(&plain_label);
        }
        mesh.draw().map_err(drawing)?;
        for (i, (name, points)) in self.series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let line: Vec<(f64, f64)> = points
                .iter()
                .map(|&(x, y)| (transform_x(x), transform(y)))
                .collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(drawing)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(line.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                .map_err(drawing)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 16))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(drawing)?;
        Ok(())
    }
}

/// The range of the values with 5 % padding each side (from zero when `from_zero` and all
/// values are positive).
fn padded_range(values: &[f64], from_zero: bool) -> (f64, f64) {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (mut low, mut high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !low.is_finite() {
        return (0.0, 1.0);
    }
    if from_zero && low > 0.0 {
        low = 0.0;
    }
    if high - low < 1e-9 {
        high = low + 1.0;
    }
    let pad = (high - low) * 0.05;
    (low - pad, high + pad)
}

fn format_number(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 || (a < 0.01 && a > 0.0) {
        format!("{v:.1e}")
    } else if a >= 10.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_and_line_plots_render_to_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("forage-lab-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let boxes = BoxPlot {
            title: "test".into(),
            y_label: "s".into(),
            groups: vec![
                ("a".into(), vec![1.0, 2.0, 3.0]),
                ("b".into(), vec![2.0, 4.0]),
            ],
        };
        save(&dir.join("boxes"), &boxes).unwrap();
        let lines = LinePlot {
            title: "test".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            log_y: true,
            log_x: true,
            series: vec![("s".into(), vec![(1.0, 1.0), (2.0, 100.0)])],
        };
        save(&dir.join("lines"), &lines).unwrap();
        for file in ["boxes.png", "boxes.svg", "lines.png", "lines.svg"] {
            let bytes = std::fs::read(dir.join(file)).unwrap();
            assert!(bytes.len() > 1000, "{file} is {} bytes", bytes.len());
        }
        let svg = std::fs::read_to_string(dir.join("boxes.svg")).unwrap();
        assert!(svg.contains("<text"), "the SVG has text");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
