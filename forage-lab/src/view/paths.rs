//! The robots' paths over an episode, as a plot: the arena, the deposit, where the
//! objects lay at the start, and each robot's track.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::timeline::Timeline;
use crate::plot::Figure;

pub struct Paths<'a>(pub &'a Timeline);

impl Figure for Paths<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let timeline = self.0;
        let drawing = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing failed: {e}");
        root.fill(&WHITE).map_err(drawing)?;
        let [width, height] = timeline.arena;
        let title = format!(
            "robots' paths: {}, seed {} ({} robots, {} objects)",
            timeline.scenario,
            timeline.seed,
            timeline.capabilities.len(),
            timeline.objects.len()
        );
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(36)
            .y_label_area_size(44)
            // About a metre a metre on the 960 × 640 plot: the field keeps its shape.
            .build_cartesian_2d(0.0..width.max(height * 1.45), 0.0..height)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("x, m")
            .y_desc("y, m")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(drawing)?;
        let deposit = (timeline.deposit[0], timeline.deposit[1]);
        let deposit_ring: Vec<(f64, f64)> = (0..=64)
            .map(|i| {
                let a = i as f64 / 64.0 * std::f64::consts::TAU;
                let r = timeline.deposit_radius;
                (deposit.0 + r * a.cos(), deposit.1 + r * a.sin())
            })
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                deposit_ring,
                RGBColor(225, 225, 225).filled(),
            )))
            .map_err(drawing)?;
        let objects = timeline
            .objects
            .iter()
            .map(|o| Circle::new((o[0], o[1]), 3, RGBColor(232, 160, 0).filled()));
        chart.draw_series(objects).map_err(drawing)?;
        for robot in 0..timeline.capabilities.len() {
            let colour = Palette99::pick(robot).to_rgba();
            let label = format!("robot {robot} ({})", timeline.capabilities[robot]);
            // One line per stretch alive: a dead robot's track does not jump to where it
            // comes back.
            for (i, stretch) in stretches_alive(timeline, robot).into_iter().enumerate() {
                let series = chart
                    .draw_series(LineSeries::new(stretch, colour.stroke_width(2)))
                    .map_err(drawing)?;
                if i == 0 {
                    series.label(label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(drawing)?;
        Ok(())
    }
}

/// Robot `robot`'s positions, frame by frame, split where it was dead.
fn stretches_alive(timeline: &Timeline, robot: usize) -> Vec<Vec<(f64, f64)>> {
    let mut stretches = vec![Vec::new()];
    for frame in &timeline.robots {
        match frame.get(robot) {
            Some(r) if r[4] > 0.0 => stretches
                .last_mut()
                .expect("one at least")
                .push((r[0], r[1])),
            _ if !stretches.last().is_some_and(Vec::is_empty) => stretches.push(Vec::new()),
            _ => {}
        }
    }
    stretches.retain(|s| !s.is_empty());
    stretches
}
