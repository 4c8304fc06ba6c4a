//! The sweep's plot: mean true cross-track RMS against one numeric `--set` key, one line
//! per combination of the other keys, error bars of ± one standard deviation over the
//! seeds. The x axis is logarithmic (ticks labelled in the key's own values) when the
//! values are all positive and span more than two decades.
//!
//! Rendered to an SVG string with `plotters` (its SVG backend, text measured by its built-in
//! approximate font, so no system font library is needed). The shell writes the file.

use plotters::prelude::*;

use super::SweepError;
use super::aggregate::SettingAggregate;
use super::plan::SweepPlan;

/// The index of the plot's x key: `requested` if given (it must be a `--set` key whose
/// values are all numbers), else the first such key. `Ok(None)`: no numeric key, no plot.
pub fn plot_key(plan: &SweepPlan, requested: Option<&str>) -> Result<Option<usize>, SweepError> {
    let numeric = |index: usize| {
        plan.settings
            .iter()
            .all(|s| s.values.get(index).and_then(|v| v.as_f64()).is_some())
    };
    match requested {
        Some(key) => match plan.keys.iter().position(|k| k == key) {
            Some(index) if numeric(index) => Ok(Some(index)),
            Some(_) => Err(SweepError::PlotKey {
                key: key.to_owned(),
                message: "its values are not all numbers".to_owned(),
            }),
            None => Err(SweepError::PlotKey {
                key: key.to_owned(),
                message: format!("not a --set key (the keys are: {})", plan.keys.join(", ")),
            }),
        },
        None => Ok((0..plan.keys.len()).find(|&i| numeric(i))),
    }
}

struct Point {
    x: f64,
    mean: f64,
    std: f64,
}

/// The plot as an SVG document.
pub fn plot_svg(
    plan: &SweepPlan,
    aggregates: &[SettingAggregate],
    x_index: usize,
    title: &str,
) -> Result<String, SweepError> {
    let x_key = plan
        .keys
        .get(x_index)
        .ok_or_else(|| SweepError::Plot("no such key".to_owned()))?;
    // Group the settings by the values of the other keys.
    let mut groups: Vec<(String, Vec<Point>)> = Vec::new();
    for aggregate in aggregates {
        let (Some(setting), Some(stats)) =
            (plan.settings.get(aggregate.setting), aggregate.cte_rms_m)
        else {
            continue;
        };
        let Some(x) = setting.values.get(x_index).and_then(|v| v.as_f64()) else {
            continue;
        };
        let name = plan
            .keys
            .iter()
            .zip(&setting.values)
            .enumerate()
            .filter(|(i, _)| *i != x_index)
            .map(|(_, (key, value))| format!("{key} = {}", value.text))
            .collect::<Vec<_>>()
            .join(", ");
        let point = Point {
            x,
            mean: stats.mean,
            std: stats.std,
        };
        match groups.iter_mut().find(|(n, _)| *n == name) {
            Some((_, points)) => points.push(point),
            None => groups.push((name, vec![point])),
        }
    }
    for (_, points) in &mut groups {
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
    }
    let xs: Vec<f64> = groups
        .iter()
        .flat_map(|(_, p)| p.iter().map(|p| p.x))
        .collect();
    if xs.is_empty() {
        return Err(SweepError::Plot("no finished run to plot".to_owned()));
    }
    let (x_min, x_max) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let log = x_min > 0.0 && x_max / x_min > 100.0;
    let to_axis = |x: f64| if log { x.log10() } else { x };
    let (a_min, a_max) = (to_axis(x_min), to_axis(x_max));
    let pad = if a_max > a_min {
        0.05 * (a_max - a_min)
    } else {
        0.5
    };
    let y_max = groups
        .iter()
        .flat_map(|(_, p)| p.iter().map(|p| p.mean + p.std))
        .fold(0.0f64, f64::max);
    let y_max = if y_max > 0.0 { 1.1 * y_max } else { 1.0 };

    let unit = if x_key.ends_with("_m") || x_key.ends_with("distance") {
        " [m]"
    } else if x_key.ends_with("_deg") {
        " [deg]"
    } else if x_key.ends_with("_s") {
        " [s]"
    } else {
        ""
    };
    let x_desc = format!("{x_key}{unit}{}", if log { ", log scale" } else { "" });
    let formatter = |v: &f64| {
        let value = if log { 10f64.powf(*v) } else { *v };
        compact(value)
    };

    let mut svg = String::new();
    {
        let plot_error = |e: &dyn std::fmt::Display| SweepError::Plot(e.to_string());
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d((a_min - pad)..(a_max + pad), 0.0..y_max)
            .map_err(|e| plot_error(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("mean true cross-track RMS [m] (± 1 std)")
            .x_label_formatter(&formatter)
            .draw()
            .map_err(|e| plot_error(&e))?;
        for (i, (name, points)) in groups.iter().enumerate() {
            let color = Palette99::pick(i).mix(1.0);
            let label = if name.is_empty() {
                "all runs".to_owned()
            } else {
                name.clone()
            };
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (to_axis(p.x), p.mean)),
                    color.stroke_width(2),
                ))
                .map_err(|e| plot_error(&e))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new((to_axis(p.x), p.mean), 3, color.filled())),
                )
                .map_err(|e| plot_error(&e))?;
            chart
                .draw_series(points.iter().map(|p| {
                    PathElement::new(
                        vec![
                            (to_axis(p.x), p.mean - p.std),
                            (to_axis(p.x), p.mean + p.std),
                        ],
                        color,
                    )
                }))
                .map_err(|e| plot_error(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }
    Ok(svg)
}

/// `1`, `2.5`, `1e6`: short tick labels.
fn compact(value: f64) -> String {
    if value != 0.0 && (value.abs() >= 1e4 || value.abs() < 1e-2) {
        format!("{value:.0e}")
    } else if (value - value.round()).abs() < 1e-9 {
        format!("{value:.0}")
    } else {
        format!("{value:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_labels() {
        assert_eq!(compact(1.0), "1");
        assert_eq!(compact(100.0), "100");
        assert_eq!(compact(1e6), "1e6");
        assert_eq!(compact(2.5), "2.50");
    }
}
