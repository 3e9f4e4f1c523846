//! Trajectory figures (PNG or SVG by extension) with plotters.
//!
//! Text uses a DejaVu/Liberation sans font found on the system at run time (none is shipped);
//! without one the figure is drawn without text.

use std::path::Path;
use std::sync::OnceLock;

use crate::{Result, VizError};
use lfd_core::Trajectory;
use plotters::prelude::*;

/// The plotting backend's error, as the figure's.
fn draw_error(e: impl std::fmt::Debug) -> VizError {
    VizError::Draw(format!("{e:?}"))
}

/// One curve of a figure.
pub struct Curve<'a> {
    /// Legend label.
    pub label: String,
    /// The trajectory (its first two position dimensions are drawn).
    pub trajectory: &'a Trajectory,
    /// Colour.
    pub color: RGBColor,
    /// Line width in pixels.
    pub width: u32,
}

/// Palette: demonstrations grey, then distinct colours.
pub const DEMO: RGBColor = RGBColor(170, 170, 170);
/// Colour of the main adapted trajectory.
pub const ADAPTED: RGBColor = RGBColor(214, 39, 40);
/// Colour of a second adapted trajectory (e.g. a baseline).
pub const BASELINE: RGBColor = RGBColor(31, 119, 180);
/// Colour of desired points.
pub const DESIRED: RGBColor = RGBColor(20, 20, 20);

/// The colour of a path tuned with `metric`: [`ADAPTED`] for the learned metric, [`BASELINE`]
/// for a classic one.
pub fn metric_color(metric: tuner::MetricKind) -> RGBColor {
    if metric == tuner::MetricKind::Learned {
        ADAPTED
    } else {
        BASELINE
    }
}

/// The desired positions (start, via-points, end), for figures.
pub fn desired_positions(c: &lfd_core::Constraints) -> Vec<&[f64]> {
    c.start
        .iter()
        .chain(c.via.iter().map(|v| &v.point))
        .chain(c.end.iter())
        .map(|w| w.position.as_slice())
        .collect()
}

/// The desired positions' first two coordinates, for x-y figures.
pub fn desired_xy(c: &lfd_core::Constraints) -> Vec<(f64, f64)> {
    desired_positions(c)
        .into_iter()
        .map(|p| (p[0], p.get(1).copied().unwrap_or(0.0)))
        .collect()
}

/// Demonstrations as grey curves, the first labelled "demonstration".
pub fn demo_curves(demos: &[Trajectory]) -> Vec<Curve<'_>> {
    demos
        .iter()
        .enumerate()
        .map(|(i, t)| Curve {
            label: if i == 0 {
                "demonstration".into()
            } else {
                String::new()
            },
            trajectory: t,
            color: DEMO,
            width: 2,
        })
        .collect()
}

/// Colours of a task frame's x, y and z axes.
pub const FRAME_AXES: [RGBColor; 3] = [
    RGBColor(230, 120, 0),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// A task frame's three axes, `length` long, as two-point world trajectories (x, y, z).
pub fn frame_axes(frame: &lfd_core::TaskFrame, length: f64) -> Result<Vec<Trajectory>> {
    (0..3)
        .map(|axis| {
            let mut positions = nalgebra::DMatrix::zeros(3, 2);
            let tip = frame.origin() + frame.rotation().column(axis) * length;
            positions.set_column(0, frame.origin());
            positions.set_column(1, &tip);
            Ok(Trajectory::from_positions(vec![0.0, 1.0], positions)?)
        })
        .collect()
}

/// The curves of `axes` (from [`frame_axes`]), labelled once.
pub fn frame_curves<'a>(axes: &'a [Trajectory], label: &str) -> Vec<Curve<'a>> {
    axes.iter()
        .zip(FRAME_AXES)
        .enumerate()
        .map(|(i, (t, color))| Curve {
            label: if i == 0 {
                format!("{label} (x, y, z)")
            } else {
                String::new()
            },
            trajectory: t,
            color,
            width: 3,
        })
        .collect()
}

fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let candidates = [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        ];
        for c in candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, leaked).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Draws `curves` and the desired positions `points` (full coordinates) into `path` in the x-y
/// plane and, when the trajectories are 3-D, their x-z and y-z views beside it
/// (`<stem>-xz.<ext>`, `<stem>-yz.<ext>`).
pub fn views(path: &Path, title: &str, curves: &[Curve], points: &[&[f64]]) -> Result<()> {
    let dim = curves.first().map_or(2, |c| c.trajectory.dim());
    let coordinate = |p: &[f64], i: usize| p.get(i).copied().unwrap_or(0.0);
    let project = |a: [usize; 2]| -> Vec<(f64, f64)> {
        points
            .iter()
            .map(|p| (coordinate(p, a[0]), coordinate(p, a[1])))
            .collect()
    };
    if dim != 3 {
        return plane(path, title, curves, &project([0, 1]), [0, 1]);
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("figure");
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("png");
    for (axes, suffix, view) in [
        ([0, 1], "", "x-y"),
        ([0, 2], "-xz", "x-z"),
        ([1, 2], "-yz", "y-z"),
    ] {
        let file = path.with_file_name(format!("{stem}{suffix}.{ext}"));
        plane(
            &file,
            &format!("{title} ({view})"),
            curves,
            &project(axes),
            axes,
        )?;
    }
    Ok(())
}

/// Draws `curves` and `points` (desired positions) in the x-y plane into `path`.
pub fn xy(path: &Path, title: &str, curves: &[Curve], points: &[(f64, f64)]) -> Result<()> {
    plane(path, title, curves, points, [0, 1])
}

/// Draws `curves` projected on the position dimensions `axes` (e.g. `[0, 2]`: a side view of a
/// 3-D path) and `points` (already in those coordinates) into `path`, with equal aspect.
pub fn plane(
    path: &Path,
    title: &str,
    curves: &[Curve],
    points: &[(f64, f64)],
    axes: [usize; 2],
) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let staged = stage(path)?;
    let tmp = staged.path().to_path_buf();
    match ext.as_str() {
        "png" => draw(
            BitMapBackend::new(&tmp, (900, 800)).into_drawing_area(),
            title,
            curves,
            points,
            axes,
        )?,
        "svg" => draw(
            SVGBackend::new(&tmp, (900, 800)).into_drawing_area(),
            title,
            curves,
            points,
            axes,
        )?,
        _ => return Err(VizError::Format(path.display().to_string())),
    }
    staged.commit()?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    curves: &[Curve],
    points: &[(f64, f64)],
    axes: [usize; 2],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let text = font_available();
    root.fill(&WHITE).map_err(draw_error)?;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut extend = |x: f64, y: f64| {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    };
    let coordinate = |p: &nalgebra::DMatrix<f64>, axis: usize, k: usize| {
        if axis < p.nrows() { p[(axis, k)] } else { 0.0 }
    };
    for c in curves {
        let p = c.trajectory.positions();
        for k in 0..p.ncols() {
            extend(coordinate(p, axes[0], k), coordinate(p, axes[1], k));
        }
    }
    for &(x, y) in points {
        extend(x, y);
    }
    // equal aspect: the same span on both axes
    let span = (x1 - x0).max(y1 - y0).max(1e-9) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let mut builder = chart_on(&root, text.then_some((title, 22)), 45);
    let mut chart = builder
        .build_cartesian_2d(
            cx - span / 2.0..cx + span / 2.0,
            cy - span / 2.0..cy + span / 2.0,
        )
        .map_err(draw_error)?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(RGBColor(235, 235, 235));
    if !text {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(draw_error)?;
    for c in curves {
        let p = c.trajectory.positions();
        let series = (0..p.ncols()).map(|k| (coordinate(p, axes[0], k), coordinate(p, axes[1], k)));
        let style = c.color.stroke_width(c.width);
        let drawn = chart
            .draw_series(LineSeries::new(series, style))
            .map_err(draw_error)?;
        if text && !c.label.is_empty() {
            let color = c.color;
            drawn.label(c.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
        }
    }
    if !points.is_empty() {
        let drawn = chart
            .draw_series(
                points
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 6, DESIRED.filled())),
            )
            .map_err(draw_error)?;
        if text {
            drawn
                .label("desired points")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, DESIRED.filled()));
        }
    }
    if text {
        let view = ([cx - span / 2.0, cy - span / 2.0], span);
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(legend_corner(curves, points, axes, view))
            .draw()
            .map_err(draw_error)?;
    }
    root.present().map_err(draw_error)?;
    Ok(())
}

/// The corner of the plane's view (`[x, y]` of its lower left corner, its span) where the
/// legend hides least: each curve counts the share of its samples under the legend's box, a
/// desired point under it as much as a whole curve; ties go upper right, upper left, lower
/// right, lower left.
fn legend_corner(
    curves: &[Curve],
    points: &[(f64, f64)],
    axes: [usize; 2],
    ([x0, y0], span): ([f64; 2], f64),
) -> SeriesLabelPosition {
    // the legend's size as a share of the view: about 22 px per entry of a 700 px tall plot,
    // 7 px per label character plus the sample line, of 820 px across
    let labels: Vec<&str> = curves
        .iter()
        .map(|c| c.label.as_str())
        .filter(|l| !l.is_empty())
        .chain((!points.is_empty()).then_some("desired points"))
        .collect();
    let height = ((labels.len() as f64 * 22.0 + 12.0) / 700.0).min(1.0) * span;
    let width = ((labels.iter().map(|l| l.len()).max().unwrap_or(0) as f64 * 7.0 + 45.0) / 820.0)
        .min(1.0)
        * span;
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            [x0 + span - width, y0 + span - height],
        ),
        (SeriesLabelPosition::UpperLeft, [x0, y0 + span - height]),
        (SeriesLabelPosition::LowerRight, [x0 + span - width, y0]),
        (SeriesLabelPosition::LowerLeft, [x0, y0]),
    ];
    let inside = |[bx, by]: [f64; 2], x: f64, y: f64| {
        (bx..=bx + width).contains(&x) && (by..=by + height).contains(&y)
    };
    let hidden = |corner: [f64; 2]| {
        let by_curves: f64 = curves
            .iter()
            .map(|c| {
                let p = c.trajectory.positions();
                let at = |axis: usize, k: usize| if axis < p.nrows() { p[(axis, k)] } else { 0.0 };
                let under = (0..p.ncols())
                    .filter(|&k| inside(corner, at(axes[0], k), at(axes[1], k)))
                    .count();
                under as f64 / p.ncols().max(1) as f64
            })
            .sum();
        by_curves
            + points
                .iter()
                .filter(|&&(x, y)| inside(corner, x, y))
                .count() as f64
    };
    let mut best = (SeriesLabelPosition::UpperRight, f64::INFINITY);
    for (position, corner) in corners {
        let cost = hidden(corner);
        // a strictly better corner only: ties keep the earlier one
        if cost < best.1 - 1e-12 {
            best = (position, cost);
        }
    }
    best.0
}

/// The temporary file a figure at `path` is drawn into (its folder made), renamed into place
/// when complete: no half-written figure is left behind.
fn stage(path: &Path) -> Result<lfd_core::io::StagedOutput> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| VizError::Io {
            path: dir.display().to_string(),
            source,
        })?;
    }
    Ok(lfd_core::io::StagedOutput::new(path)?)
}

/// Cost per evaluation with the running minimum, as a PNG.
pub fn cost_curve(path: &Path, title: &str, costs: &[f64]) -> Result<()> {
    let staged = stage(path)?;
    let tmp = staged.path().to_path_buf();
    {
        let text = font_available();
        let root = BitMapBackend::new(&tmp, (900, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let finite: Vec<f64> = costs.iter().copied().filter(|c| c.is_finite()).collect();
        let (lo, hi) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                (a.min(c), b.max(c))
            });
        let (lo, hi) = if lo < hi {
            (lo, hi)
        } else {
            (lo - 1.0, lo + 1.0)
        };
        let mut builder = chart_on(&root, text.then_some((title, 22)), 55);
        let mut chart = builder
            .build_cartesian_2d(0usize..costs.len().max(2), lo..hi + 0.05 * (hi - lo))
            .map_err(draw_error)?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("evaluation").y_desc("cost");
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(draw_error)?;
        chart
            .draw_series(
                costs
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.is_finite())
                    .map(|(i, &c)| Circle::new((i, c), 3, BASELINE.filled())),
            )
            .map_err(draw_error)?;
        let mut best = f64::INFINITY;
        let running: Vec<(usize, f64)> = costs
            .iter()
            .enumerate()
            .filter(|(_, c)| c.is_finite())
            .map(|(i, &c)| {
                best = best.min(c);
                (i, best)
            })
            .collect();
        chart
            .draw_series(LineSeries::new(running, ADAPTED.stroke_width(3)))
            .map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    staged.commit()?;
    Ok(())
}

/// One line of a [`panels`] chart: its label, colour and a value per x position (NaN: none).
pub struct Line {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// A value per x position.
    pub values: Vec<f64>,
}

/// Side-by-side panels sharing categorical x positions (`x`), each titled and holding lines,
/// as a PNG: e.g. a score against the displacement grade, one line per metric.
pub fn panels(path: &Path, title: &str, x: &[&str], panels: &[(&str, Vec<Line>)]) -> Result<()> {
    let staged = stage(path)?;
    let tmp = staged.path().to_path_buf();
    {
        let text = font_available();
        let root =
            BitMapBackend::new(&tmp, (560 * panels.len().max(1) as u32, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let root = if text {
            root.titled(title, ("sans-serif", 22)).map_err(draw_error)?
        } else {
            root
        };
        for (area, (name, lines)) in root
            .split_evenly((1, panels.len().max(1)))
            .iter()
            .zip(panels)
        {
            let finite = lines
                .iter()
                .flat_map(|l| &l.values)
                .copied()
                .filter(|v| v.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            let (lo, hi) = if lo < hi {
                (lo, hi)
            } else if lo.is_finite() {
                (lo - 0.5, lo + 0.5)
            } else {
                (0.0, 1.0)
            };
            let pad = 0.08 * (hi - lo);
            let mut builder = chart_on(area, text.then_some((*name, 18)), 50);
            let n = x.len().max(1);
            let mut chart = builder
                .build_cartesian_2d(-0.3f64..(n as f64 - 0.7), (lo - pad)..(hi + pad))
                .map_err(draw_error)?;
            let grade_label = |v: &f64| {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < x.len() {
                    x[k as usize].to_string()
                } else {
                    String::new()
                }
            };
            let mut mesh = chart.configure_mesh();
            if text {
                mesh.x_labels(n).x_label_formatter(&grade_label);
            } else {
                mesh.disable_x_axis().disable_y_axis();
            }
            mesh.draw().map_err(draw_error)?;
            for line in lines {
                let points: Vec<(f64, f64)> = line
                    .values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(k, &v)| (k as f64, v))
                    .collect();
                let color = line.color;
                let series = chart
                    .draw_series(LineSeries::new(points.clone(), color.stroke_width(3)))
                    .map_err(draw_error)?;
                if text {
                    series.label(line.label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
                    });
                }
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))
                    .map_err(draw_error)?;
            }
            if text {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(draw_error)?;
            }
        }
        root.present().map_err(draw_error)?;
    }
    staged.commit()?;
    Ok(())
}

/// A chart builder with the figures' margin and, where text can be drawn, a caption of `size`
/// and axis label areas (`y_label` pixels wide for the y axis).
fn chart_on<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: Option<(&str, u32)>,
    y_label: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder.margin(15);
    if let Some((title, size)) = caption {
        builder
            .caption(title, ("sans-serif", size))
            .x_label_area_size(35)
            .y_label_area_size(y_label);
    }
    builder
}
