//! The statistics panel: each pane's state, iterations, rays, unshot power, passes, speed and
//! error side by side, and their convergence plot against iterations or time.

use egui::Color32;

use crate::solver::{Mode, RayBudget};
use crate::viewer::pane::Pane;
use crate::viewer::worker::Progress;

use super::group_colour;

/// A line of the table: its name, and how a pane reads it.
type Row<'a> = (&'a str, &'a dyn Fn(&Pane) -> String);

pub struct StatisticsPanel {
    /// Plot against wall time rather than iterations.
    pub against_time: bool,
}

/// Against time by default: grouped and ungrouped compared at equal time, as the paper
/// compares them (a grouped pane's iterations cost more).
impl Default for StatisticsPanel {
    fn default() -> Self {
        StatisticsPanel { against_time: true }
    }
}

/// What the statistics panel shows.
#[derive(Clone, Copy)]
pub struct StatisticsView<'a> {
    pub panes: &'a [Pane],
    /// Where the reference the panes are measured against came from, when they are.
    pub reference: Option<&'a str>,
    /// The UI thread's time per frame and from one frame to the next (ms); `None` hides wall
    /// times and rates (for pictures that must not vary).
    pub timings: Option<(f32, f32)>,
    /// The scene's name, for the command that makes a reference.
    pub scene: &'a str,
}

impl StatisticsPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, view: StatisticsView) {
        let StatisticsView { panes, reference, timings, scene } = view;
        // The table and its notes on the left, the plot filling the rest.
        ui.horizontal_top(|ui| {
            let plot_room = ui.available_width() * 0.4;
            ui.vertical(|ui| {
                // The plot keeps its room however long a pane's figures run.
                ui.set_max_width(ui.available_width() - plot_room);
                egui::Grid::new("statistics").num_columns(panes.len() + 1).show(ui, |ui| {
                    ui.label("");
                    for pane in panes {
                        ui.strong(if pane.label.is_empty() { "solve" } else { &pane.label });
                    }
                    ui.end_row();
                    let rows: [Row; 11] = [
                        ("mode", &|p| match p.settings.mode {
                            Mode::Undirected => format!(
                                "undirected{}{}",
                                if p.settings.ray_budget == RayBudget::ByPower { ", by power" } else { "" },
                                if p.settings.gather.is_some() { ", gathered" } else { "" }
                            ),
                            Mode::Directed => format!("directed, {} delta areas", p.settings.delta_areas),
                        }),
                        ("state", &|p| format!("{:?}", p.state).to_lowercase()),
                        ("iteration", &|p| p.last().map_or("0".into(), |l| l.iteration.to_string())),
                        ("rays", &|p| p.last().map_or("0".into(), |l| format!("{:.3} M", l.rays as f64 / 1e6))),
                        ("unshot", &|p| {
                            p.last().map_or("100 %".into(), |l| format!("{:.3} %", l.unshot_fraction * 100.0))
                        }),
                        ("pass", &|p| match p.last() {
                            Some(Progress { pass, standard_error: Some(e), .. }) => {
                                format!("{pass}, mean ± {:.2} %", e * 100.0)
                            }
                            Some(Progress { pass, awaits_samples: true, .. }) => {
                                format!("{pass}, error estimated after the second round")
                            }
                            Some(l) => l.pass.to_string(),
                            None => "1".into(),
                        }),
                        ("rays/s", &|p| {
                            p.last()
                                .map_or("-".into(), |l| format!("{:.2} M", l.rays as f64 / l.seconds.max(1e-9) / 1e6))
                        }),
                        ("time", &|p| p.last().map_or("0 s".into(), |l| format!("{:.2} s", l.seconds))),
                        ("error", &|p| p.error_curve.last().map_or("-".into(), |(_, e)| format!("{:.3} %", e * 100.0))),
                        ("update", &|p| {
                            p.update_size.map_or("-".into(), |(values, bytes)| {
                                format!("{values} values, {:.0} KB", bytes as f64 / 1024.0)
                            })
                        }),
                        ("worst object", &|p| {
                            p.worst_curve
                                .last()
                                .map_or("-".into(), |(_, e)| format!("{} {:.2} %", p.worst_object, e * 100.0))
                        }),
                    ];
                    for (name, value) in rows {
                        if timings.is_none() && matches!(name, "rays/s" | "time" | "update")
                            || reference.is_none() && matches!(name, "error" | "worst object")
                        {
                            continue;
                        }
                        let label = ui.label(name);
                        if name == "mode" {
                            label.on_hover_text("the shooting mode; by power: rays in proportion to each shot's power; gathered: the small pieces gather their own light at each pass's end");
                        } else if name == "worst object" {
                            label.on_hover_text("the object whose own RMS error against the reference is largest: what the eye finds first");
                        } else if name == "update" {
                            label.on_hover_text("the last update from the solver's thread: the patch, unshot and vertex radiosities that changed, and its size");
                        }
                        for pane in panes {
                            ui.label(value(pane));
                        }
                        ui.end_row();
                    }
                });
                for pane in panes {
                    if let Some(e) = &pane.error {
                        ui.colored_label(Color32::from_rgb(240, 120, 90), e);
                    }
                }
                if let Some((frame_ms, interval_ms)) = timings {
                    ui.label(format!("frame: {frame_ms:.1} ms in the UI thread, one every {interval_ms:.1} ms"));
                }
                match reference {
                    Some(source) => ui.add(egui::Label::new(format!("error: RMS relative to the reference {source}")).wrap()),
                    None => ui
                        .label(format!("no reference: `grouprad reference {scene}` makes one"))
                        .on_hover_text("the viewer loads the kept reference of the scene when it opens"),
                };
                ui.horizontal(|ui| {
                    ui.label("against");
                    ui.radio_value(&mut self.against_time, false, "iteration")
                        .on_hover_text("the plot's curves against the iterations done");
                    ui.radio_value(&mut self.against_time, true, "time (s)")
                        .on_hover_text("the plot's curves against the solver's seconds (default)");
                });
            });
            let against_time = self.against_time && timings.is_some();
            egui_plot::Plot::new("convergence")
                .height(ui.available_height().max(120.0))
                .legend(egui_plot::Legend::default())
                .y_axis_label(if reference.is_some() { "log10 unshot, error" } else { "log10 unshot" })
                .show(ui, |plot| {
                    let x = |p: &Progress| if against_time { p.seconds } else { p.iteration as f64 };
                    for (i, pane) in panes.iter().enumerate() {
                        let points: Vec<[f64; 2]> = thinned(&pane.curve)
                            .filter(|p| p.unshot_fraction > 0.0)
                            .map(|p| [x(p), p.unshot_fraction.log10()])
                            .collect();
                        let name = if pane.label.is_empty() { "solve".to_owned() } else { pane.label.clone() };
                        let colour = group_colour(i + 3);
                        if reference.is_some() {
                            let curves = [
                                ("error", &pane.error_curve, egui_plot::LineStyle::dashed_loose()),
                                ("worst object", &pane.worst_curve, egui_plot::LineStyle::dotted_loose()),
                            ];
                            for (what, curve, style) in curves {
                                let points: Vec<[f64; 2]> =
                                    thinned(curve).filter(|(_, e)| *e > 0.0).map(|(p, e)| [x(p), e.log10()]).collect();
                                plot.line(
                                    egui_plot::Line::new(format!("{name} {what}"), points).color(colour).style(style),
                                );
                            }
                        }
                        plot.line(egui_plot::Line::new(format!("{name} unshot"), points).color(colour));
                    }
                });
        });
    }
}

/// The most points a curve is drawn with: a solve of a large scene runs millions of
/// iterations, and drawing each would take most of a frame.
const MOST_PLOTTED: usize = 2000;

/// A curve's points, evenly thinned to at most [`MOST_PLOTTED`] and its last.
fn thinned<T>(curve: &[T]) -> impl Iterator<Item = &T> {
    let step = curve.len().div_ceil(MOST_PLOTTED).max(1);
    let last = curve.len().checked_sub(1).filter(|last| last % step != 0);
    curve.iter().step_by(step).chain(last.map(|last| &curve[last]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A short curve is drawn whole; a long one with at most the most points, its first and
    /// last among them, evenly spaced.
    #[test]
    fn a_long_curve_is_thinned_to_its_first_last_and_evenly_spaced_points() {
        let short: Vec<usize> = (0..MOST_PLOTTED).collect();
        assert_eq!(thinned(&short).copied().collect::<Vec<_>>(), short);
        let long: Vec<usize> = (0..1_900_207).collect();
        let drawn: Vec<usize> = thinned(&long).copied().collect();
        assert!(drawn.len() <= MOST_PLOTTED + 1, "{}", drawn.len());
        assert_eq!((drawn[0], *drawn.last().unwrap()), (0, 1_900_206));
        let step = drawn[1] - drawn[0];
        assert!(drawn[..drawn.len() - 1].windows(2).all(|w| w[1] - w[0] == step));
        assert!(thinned::<usize>(&[]).next().is_none());
    }
}
