//! A lap in TORCS as a picture (the paper's Figure 3, bottom): the track's edges and
//! the car's trajectory coloured by its speed, from the trace the rone module writes
//! (its format is in the `rone-torcs` crate's documentation).

use crate::figures::{FAMILY, FigureError, PNG_KIND, SVG_KIND, draw_error, write_figure};
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use rone::config::ProblemConfig;
use rone::controller::{ControllerError, ControllerFile};
use rone::files::{
    FileKind, TABLE_LIMIT, WriteError, check_writable, create_folder, read_text, write_atomically,
};
use rone::problems::EpisodeError;
use rone::problems::car_racing::{CarRacing, CarRacingConfig, Driver, EpisodeSpec};
use std::path::{Path, PathBuf};

/// One robot step of the car.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarPoint {
    /// Simulated time, s.
    pub time: f64,
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Speed, km/h.
    pub speed: f64,
    /// Distance raced so far, m.
    pub distance: f64,
}

/// A trace: the track's edges and the car's steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The left edge, one point per track piece.
    pub left: Vec<(f64, f64)>,
    /// The right edge.
    pub right: Vec<(f64, f64)>,
    /// The car, step by step.
    pub car: Vec<CarPoint>,
}

/// Why a trace file's text is not a trace ([`Trace::parse`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TraceError {
    /// A line that is not an edge or a car row.
    #[error("line {line}: {text:?} is not a trace row")]
    Row {
        /// The line's number, from 1.
        line: usize,
        /// The line.
        text: String,
    },
    /// Fewer than three track pieces, or no car step.
    #[error("the trace has no track or no car steps")]
    Empty,
}

impl Trace {
    /// Reads a trace file's text; the error names the line.
    pub fn parse(text: &str) -> Result<Self, TraceError> {
        let mut trace = Trace {
            left: Vec::new(),
            right: Vec::new(),
            car: Vec::new(),
        };
        for (n, line) in text.lines().enumerate().skip(1) {
            let cells: Vec<&str> = line.split(',').collect();
            let not_a_row = || TraceError::Row {
                line: n + 1,
                text: line.into(),
            };
            let number = |i: usize| -> Result<f64, TraceError> {
                cells
                    .get(i)
                    .and_then(|c| c.parse().ok())
                    .ok_or_else(not_a_row)
            };
            match cells[0] {
                "edge" => {
                    trace.left.push((number(1)?, number(2)?));
                    trace.right.push((number(3)?, number(4)?));
                }
                "car" => trace.car.push(CarPoint {
                    time: number(1)?,
                    x: number(2)?,
                    y: number(3)?,
                    speed: number(4)?,
                    distance: number(5)?,
                }),
                _ => return Err(not_a_row()),
            }
        }
        if trace.left.len() < 3 || trace.car.is_empty() {
            return Err(TraceError::Empty);
        }
        Ok(trace)
    }

    /// The car's steps up to one lap of `length` m raced (all of them if it raced less).
    pub fn first_lap(&self, length: f64) -> &[CarPoint] {
        let end = self
            .car
            .iter()
            .position(|p| p.distance >= length)
            .map_or(self.car.len(), |i| i + 1);
        &self.car[..end]
    }
}

/// The picture of `points` on the trace's track as SVG, `width` pixels wide (its
/// height follows the track's shape), with a colour bar of the speed.
pub fn lap_figure(
    trace: &Trace,
    points: &[CarPoint],
    title: &str,
    width: u32,
) -> Result<String, FigureError> {
    let all = trace.left.iter().chain(&trace.right);
    let (x0, x1, y0, y1) = all.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(x0, x1, y0, y1), &(x, y)| (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
    );
    let pad = 0.05 * (x1 - x0).max(y1 - y0);
    let (x_range, y_range) = ((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad));
    // Plot area in proportion to the track, plus room for the title, axes and bar.
    let plot_width = f64::from(width - 200);
    let height =
        (plot_width * (y_range.end - y_range.start) / (x_range.end - x_range.start)) as u32 + 150;
    let (slow, fast) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.speed), b.max(p.speed))
        });
    let fast = fast.max(slow + 1.0);
    let colour =
        |speed: f64| ViridisRGB::get_color_normalized(speed as f32, slow as f32, fast as f32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let (plot, bar) = root.split_horizontally(width - 120);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, (FAMILY, 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x_range, y_range)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(draw_error)?;
        for edge in [&trace.left, &trace.right] {
            let closed: Vec<(f64, f64)> = edge.iter().chain(edge.first()).copied().collect();
            chart
                .draw_series([PathElement::new(closed, BLACK.stroke_width(2))])
                .map_err(draw_error)?;
        }
        chart
            .draw_series(points.windows(2).map(|w| {
                PathElement::new(
                    vec![(w[0].x, w[0].y), (w[1].x, w[1].y)],
                    colour(w[0].speed).stroke_width(3),
                )
            }))
            .map_err(draw_error)?;
        // The colour bar: speed from slow (bottom) to fast (top).
        let bar_height = (height as i32 - 160).max(100);
        let steps = 50;
        for k in 0..steps {
            let speed = slow + (fast - slow) * f64::from(k) / f64::from(steps - 1);
            let top = 80 + bar_height - (k + 1) * bar_height / steps;
            bar.draw(&Rectangle::new(
                [(20, top), (45, top + bar_height / steps + 1)],
                colour(speed).filled(),
            ))
            .map_err(draw_error)?;
        }
        let text = |s: String, y: i32| bar.draw(&Text::new(s, (50, y), (FAMILY, 14)));
        text(format!("{fast:.0} km/h"), 72).map_err(draw_error)?;
        // (+ 0.0 turns a −0 into 0.)
        text(
            format!("{:.0} km/h", slow.max(0.0) + 0.0),
            80 + bar_height - 6,
        )
        .map_err(draw_error)?;
        text("speed".to_string(), 50).map_err(draw_error)?;
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A round track of radius 100 m, 15 m wide, and a car going round at speeds
    /// rising from 50 to 150 km/h.
    fn round() -> Trace {
        let mut text = String::from("kind,a,b,c,d,e\n");
        for k in 0..40 {
            let a = f64::from(k) * std::f64::consts::TAU / 40.0;
            let (c, s) = (libm::cos(a), libm::sin(a));
            text += &format!(
                "edge,{},{},{},{},\n",
                92.5 * c,
                92.5 * s,
                107.5 * c,
                107.5 * s
            );
        }
        for k in 0..200 {
            let a = f64::from(k) * std::f64::consts::TAU / 150.0;
            let (c, s) = (libm::cos(a), libm::sin(a));
            let d = 100.0 * a;
            text += &format!(
                "car,{k},{},{},{},{d}\n",
                100.0 * c,
                100.0 * s,
                50.0 + f64::from(k) / 2.0
            );
        }
        Trace::parse(&text).unwrap()
    }

    #[test]
    fn a_trace_reads_back_and_cuts_at_one_lap() {
        let trace = round();
        assert_eq!((trace.left.len(), trace.car.len()), (40, 200));
        // One lap of 628.3 m: steps 0…150.
        let lap = trace.first_lap(std::f64::consts::TAU * 100.0);
        assert_eq!(lap.len(), 151);
        assert_eq!(
            Trace::parse("kind\nwheel,1,2\n"),
            Err(TraceError::Row {
                line: 2,
                text: "wheel,1,2".into()
            })
        );
        assert_eq!(Trace::parse("kind\n"), Err(TraceError::Empty));
    }

    #[test]
    fn the_lap_figure_draws_edges_trajectory_and_speed_bar() {
        let trace = round();
        let svg = lap_figure(&trace, trace.first_lap(628.3), "A lap", 800).unwrap();
        for text in ["A lap", "x (m)", "y (m)", "speed", "50 km/h", "125 km/h"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // Two edges, then one coloured segment per step of the lap.
        assert!(
            svg.matches("<polyline").count() >= 2 + 150,
            "{}",
            svg.matches("<polyline").count()
        );
        let png = crate::figures::png(&svg).unwrap();
        let image = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!(image.width(), 800);
        // A round track: the plot is about as tall as it is wide.
        assert!((700..=900).contains(&image.height()), "{}", image.height());
    }
}

/// Who drives the lap of [`trace_lap`].
#[derive(Clone, Copy, Debug)]
pub enum LapDriver<'a> {
    /// The car-racing controller in this file (a run's `best.json`).
    Controller(&'a Path),
    /// TORCS's Inferno.
    Inferno,
}

/// A lap drawn by [`trace_lap`].
#[derive(Clone, Debug, PartialEq)]
pub struct Lap {
    /// Who drove: "Inferno" or "the controller".
    pub who: &'static str,
    /// The picture, `lap.png` (beside it `lap.svg` and the trace, `lap.csv`).
    pub png: PathBuf,
    /// The distance raced in the episode, m.
    pub distance: f64,
    /// Laps completed.
    pub laps: i64,
    /// Top speed, km/h.
    pub top_speed: f64,
}

/// A lap's trace, as the TORCS module writes it.
const TRACE_KIND: FileKind = FileKind::starting_with("a lap's trace", "kind,a,b,c,d,e\n");

/// Why a lap could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LapError {
    /// The controller file could not be used.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The controller is not a car-racing one.
    #[error("{}: not a car-racing controller", path.display())]
    NotCarRacing {
        /// The controller file.
        path: PathBuf,
    },
    /// The episode could not be run.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// The trace is not what the module writes.
    #[error("{}: {message}", path.display())]
    Trace {
        /// The trace file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A file could not be written, or is not rone's to replace.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A file or folder could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// Races one episode in TORCS from `start` m along the track, with its trace, and draws
/// its first lap into `out` (default: the controller's folder, or the current one for
/// Inferno) as `lap.svg` and `lap.png`, beside the trace `lap.csv`.
pub fn trace_lap(driver: LapDriver<'_>, start: f64, out: Option<&Path>) -> Result<Lap, LapError> {
    let (problem, spec, folder) = match driver {
        LapDriver::Controller(path) => {
            let (file, config) = ControllerFile::read(path)?;
            let ProblemConfig::CarRacing(config) = config else {
                return Err(LapError::NotCarRacing {
                    path: path.to_path_buf(),
                });
            };
            let problem = CarRacing::new(&config);
            let spec = problem.spec(Driver::Controller, Some(file.body), start);
            (problem, spec, path.parent().map(Path::to_path_buf))
        }
        LapDriver::Inferno => {
            let problem = CarRacing::new(&CarRacingConfig::default());
            let spec = problem.spec(Driver::Inferno, None, start);
            (problem, spec, None)
        }
    };
    let out = out
        .map(Path::to_path_buf)
        .or(folder)
        .unwrap_or_else(|| PathBuf::from("."));
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LapError::Io { path, source }
    };
    create_folder(&out).map_err(io(&out))?;
    let (csv, svg_path, png_path) = (
        out.join("lap.csv"),
        out.join("lap.svg"),
        out.join("lap.png"),
    );
    // Every file is checked before the race; the module writes the trace into a
    // folder of its own, and rone copies it into place.
    check_writable(&csv, &TRACE_KIND)?;
    check_writable(&svg_path, &SVG_KIND)?;
    check_writable(&png_path, &PNG_KIND)?;
    let scratch = tempfile::tempdir().map_err(io(Path::new("a temporary folder")))?;
    let raced = scratch.path().join("lap.csv");
    let record = problem.run(&EpisodeSpec {
        trace: Some(raced.clone()),
        ..spec
    })?;
    let text = read_text(&raced, "a trace", TABLE_LIMIT).map_err(|e| LapError::Trace {
        path: raced.clone(),
        message: e.to_string(),
    })?;
    let trace = Trace::parse(&text).map_err(|e| LapError::Trace {
        path: raced.clone(),
        message: e.to_string(),
    })?;
    write_atomically(&csv, text.as_bytes(), &TRACE_KIND)?;
    let who = match driver {
        LapDriver::Inferno => "Inferno",
        LapDriver::Controller(_) => "the controller",
    };
    let title = format!("One lap of {who} from {start} m on CG Speedway 1");
    let svg = lap_figure(&trace, trace.first_lap(record.track_length), &title, 1000)?;
    let (_, png_path) = write_figure(&out, "lap", &svg)?;
    Ok(Lap {
        who,
        png: png_path,
        distance: record.distance,
        laps: record.laps,
        top_speed: record.top_speed,
    })
}
