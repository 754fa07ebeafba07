//! Pictures of sweeps: the curves of `wetfoam sweep`'s CSV, one panel per observable (the
//! paper's figures 9 and 10, and what a sweep's log would otherwise have to be read for).
//!
//! * `wetfoam sweep` writes [`PICTURE_NAME`] next to its `sweep.csv`: at the end of the run
//!   (completed or stopped) and, on a long run, at most every [`PICTURE_EVERY_S`] seconds, so
//!   that a killed run leaves a picture at most that old;
//! * `wetfoam plot CSV... --out FILE.svg` draws one or more sweeps over each other (a CSV, or
//!   the directory of a sweep holding one), each run in one colour in every panel.
//!
//! The panels: the number of Plateau borders; the mean border area and the largest one over
//! the predicted mean `<A_pb>_pred` (the largest on a log axis, as in figure 9); the energy per
//! bubble; the osmotic pressure; the events so far (merges, splits and detachments, summed
//! from the first row). Only rows whose state is converged and valid are drawn: the row a
//! sweep stopped on is named in the figure's title instead.

use super::svg::{Legend, Marker, Plot, Series, PALETTE};
use crate::math::Real;
use crate::sweep::SweepRow;
use std::path::{Path, PathBuf};

/// The picture `wetfoam sweep` writes in its directory.
pub const PICTURE_NAME: &str = "sweep.svg";

/// Seconds between two refreshes of a running sweep's [`PICTURE_NAME`].
pub const PICTURE_EVERY_S: Real = 60.0;

/// A run with at most this many drawn rows is drawn with markers on its line (a line
/// through a handful of points hides where they are; one point draws no line at all).
const MARKERS_UP_TO: usize = 40;

/// Width and height of one panel, pixels.
const PANEL: (Real, Real) = (420.0, 300.0);

/// Panels to a row.
const COLUMNS: usize = 3;

/// One sweep to draw: its name in the legend and its rows (in the CSV's order).
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub rows: Vec<SweepRow>,
}

/// Whether a row is drawn: its state converged and valid.
fn drawn(r: &&SweepRow) -> bool {
    r.converged && r.valid
}

/// The last row of `rows` when it is not drawn: where a sweep stopped.
fn stopped_row(rows: &[SweepRow]) -> Option<&SweepRow> {
    rows.last().filter(|r| !drawn(r))
}

/// The figure's title: for one run its name, its rows and its range, and where it stopped;
/// for several, how many.
fn title(runs: &[Run], heading: &str) -> String {
    let mut t = heading.to_string();
    if let [run] = runs {
        let shown: Vec<&SweepRow> = run.rows.iter().filter(drawn).collect();
        if t.is_empty() {
            t = run.label.clone();
        }
        match (shown.first(), shown.last()) {
            (Some(a), Some(b)) => {
                t += &format!(": {} rows, phi {:.4} to {:.4}", shown.len(), a.phi, b.phi)
            }
            _ => t += ": no converged, valid row",
        }
        if let Some(s) = stopped_row(&run.rows) {
            let why = if s.converged { "invalid" } else { "not converged" };
            t += &format!("; stopped at phi {:.6} ({why})", s.phi);
        }
    } else {
        if t.is_empty() {
            t = format!("{} sweeps", runs.len());
        }
        let stopped: Vec<&str> = runs
            .iter()
            .filter(|r| stopped_row(&r.rows).is_some())
            .map(|r| r.label.as_str())
            .collect();
        if !stopped.is_empty() {
            t += &format!("; stopped: {}", stopped.join(", "));
        }
    }
    t
}

/// The osmotic pressure's panel.
const PRESSURE_PANEL: &str = "Osmotic pressure";

/// The share of the liquid-fraction range, from its low end, left out of the osmotic
/// pressure's vertical range.
const PRESSURE_RANGE_SKIP: Real = 0.1;

/// The osmotic pressure's vertical range: that of the drawn rows past the first
/// [`PRESSURE_RANGE_SKIP`] of the runs' liquid-fraction range. Towards the dry limit the
/// pressure grows as `phi^(-1/2)` (5.3 at phi = 0.001 against 0.21 at 0.03 on the 1500-bubble
/// sweeps), and drawn whole it flattens the rest, where it goes through zero (the curves are
/// clipped at the top instead). `None` when fewer than two rows lie past it.
fn pressure_range(runs: &[Run]) -> Option<(Real, Real)> {
    let rows = || runs.iter().flat_map(|r| &r.rows).filter(drawn);
    let (lo, hi) =
        rows().fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), r| (a.min(r.phi), b.max(r.phi)));
    let from = lo + PRESSURE_RANGE_SKIP * (hi - lo);
    let pi: Vec<Real> = rows()
        .filter(|r| r.phi >= from && r.osmotic_pressure.is_finite())
        .map(|r| r.osmotic_pressure)
        .collect();
    if pi.len() < 2 {
        return None;
    }
    let (a, b) =
        pi.iter().fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    (b > a).then_some((a, b))
}

/// The SVG of `runs`, titled `heading` (or, when empty, by the runs themselves).
pub fn figure(runs: &[Run], heading: &str) -> String {
    type Curve = fn(&SweepRow) -> Real;
    // Title, vertical axis, log axis, summed over the rows so far, the row's value.
    let panels: [(&str, &str, bool, bool, Curve); 6] = [
        ("Plateau borders", "N_pb", false, false, |r| r.n_borders as Real),
        ("Mean border area over predicted", "<A_pb> / <A_pb>_pred", false, false, |r| {
            r.mean_border_area / r.pred_border_area
        }),
        ("Largest border over predicted mean", "A_pb^max / <A_pb>_pred", true, false, |r| {
            r.max_border_area / r.pred_border_area
        }),
        ("Energy per bubble", "E / N", false, false, |r| r.energy_per_bubble),
        (PRESSURE_PANEL, "Pi", false, false, |r| r.osmotic_pressure),
        ("Events so far", "merges + splits + detachments", false, true, |r| {
            (r.merges + r.splits + r.detachments) as Real
        }),
    ];
    let several = runs.len() > 1;
    let style = |k: usize, name: &str, points: Vec<(Real, Real)>| {
        let n = points.len();
        let s = if n <= MARKERS_UP_TO {
            Series::line_markers(name, points, Marker::Circle)
        } else {
            Series::line(name, points)
        };
        s.with_colour(PALETTE[k % PALETTE.len()])
    };
    let plots: Vec<Plot> = panels
        .iter()
        .enumerate()
        .map(|(p, &(name, y, log, summed, f))| {
            let mut plot = Plot::new(name)
                .x_label("phi")
                .y_label(y)
                .y_log(log)
                .legend(if several && p == 0 { Legend::TopRight } else { Legend::Hidden });
            for (k, run) in runs.iter().enumerate() {
                let mut sum = 0.0;
                let pts = run
                    .rows
                    .iter()
                    .filter(drawn)
                    .map(|r| {
                        let v = f(r);
                        sum += v;
                        (r.phi, if summed { sum } else { v })
                    })
                    .collect();
                plot = plot.series(style(k, &run.label, pts));
            }
            if name == PRESSURE_PANEL {
                if let Some((lo, hi)) = pressure_range(runs) {
                    plot = plot.y_range(lo, hi);
                }
            }
            plot
        })
        .collect();
    Plot::panels_svg(&plots, COLUMNS, PANEL.0, PANEL.1, &title(runs, heading))
}

/// The CSV a `wetfoam plot` argument names: the file itself, or a sweep directory's
/// `sweep.csv`.
fn csv_of(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(super::sweep_cmd::CSV_NAME)
    } else {
        path.to_path_buf()
    }
}

/// A run's default name: the directory of its CSV (`DIR` of `DIR/sweep.csv`), else the file's
/// stem.
fn default_label(arg: &Path, csv: &Path) -> String {
    let from_dir = if arg.is_dir() { Some(arg) } else { csv.parent() };
    from_dir
        .and_then(|d| d.file_name())
        .or_else(|| csv.file_stem())
        .map_or_else(|| csv.display().to_string(), |s| s.to_string_lossy().into_owned())
}

/// Read the sweeps that `wetfoam plot` names: each path a CSV or a sweep's directory, named by
/// `labels` (as many as the paths) or by their directories. Errors name the file and what is
/// wrong with it (a missing file, a row that does not parse, a CSV without rows).
pub fn read_runs(paths: &[PathBuf], labels: &[String]) -> Result<Vec<Run>, String> {
    if paths.is_empty() {
        return Err("no sweep given: name at least one sweep.csv or sweep directory".into());
    }
    if !labels.is_empty() && labels.len() != paths.len() {
        return Err(format!(
            "--label given {} times for {} sweeps: give one per sweep, in their order, or none",
            labels.len(),
            paths.len()
        ));
    }
    paths
        .iter()
        .enumerate()
        .map(|(k, arg)| {
            let csv = csv_of(arg);
            if !csv.is_file() {
                return Err(if arg.is_dir() {
                    format!(
                        "{}: no {} in this directory",
                        arg.display(),
                        super::sweep_cmd::CSV_NAME
                    )
                } else {
                    format!("{}: no such file", csv.display())
                });
            }
            let rows = super::sweeps_1500::read_rows(&csv)?;
            if rows.is_empty() {
                return Err(format!("{}: no rows (only a header, or empty)", csv.display()));
            }
            let label = labels.get(k).cloned().unwrap_or_else(|| default_label(arg, &csv));
            Ok(Run { label, rows })
        })
        .collect()
}

/// Write `svg` to `path` whole or not at all ([`crate::io::write_atomic`]: a reader, or a
/// kill, never sees half a picture).
pub fn write_picture(path: &Path, svg: &str) -> Result<(), String> {
    crate::io::write_atomic(path, svg.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Redraw a sweep's own picture, `DIR/sweep.svg`, from its CSV `csv`, titled `heading`.
pub fn redraw(csv: &Path, heading: &str) -> Result<PathBuf, String> {
    let rows = super::sweeps_1500::read_rows(csv)?;
    let dir = csv.parent().unwrap_or(Path::new("."));
    let label = default_label(dir, csv);
    let path = dir.join(PICTURE_NAME);
    write_picture(&path, &figure(&[Run { label, rows }], heading))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: usize, phi: Real, converged: bool) -> SweepRow {
        SweepRow {
            step,
            phi,
            energy_per_bubble: 1.8 - phi,
            n_borders: 200 - step,
            mean_border_area: 0.01 * (1.0 + phi),
            max_border_area: 0.02 * (1.0 + 10.0 * phi),
            pred_border_area: 0.01,
            merges: 1,
            splits: step % 2,
            detachments: 0,
            holds: 0,
            min_film_length: 1e-3,
            osmotic_pressure: 0.1 - phi,
            iterations: 3,
            converged,
            valid: true,
            max_force_residual: 1e-12,
            max_area_error: 1e-14,
            max_event_area_error: 0.0,
            wall_time_s: step as Real,
            tolerance: 1e-10,
        }
    }

    /// Six panels, one series per run in each, the same colour for a run in all of them; the
    /// stopped row is named in the title and not drawn.
    #[test]
    fn a_figure_has_six_panels_and_names_the_stop() {
        let a = Run {
            label: "a".into(),
            rows: (0..5).map(|k| row(k, 0.03 + 0.001 * k as Real, true)).collect(),
        };
        let mut rows: Vec<SweepRow> =
            (0..3).map(|k| row(k, 0.03 + 0.001 * k as Real, true)).collect();
        rows.push(row(3, 0.0335, false));
        let b = Run { label: "b".into(), rows };
        let one = figure(std::slice::from_ref(&b), "");
        assert!(
            one.contains(
                "b: 3 rows, phi 0.0300 to 0.0320; stopped at phi 0.033500 (not converged)"
            ),
            "{one}"
        );
        for k in 0..6 {
            assert!(one.contains(&format!("id=\"p{k}\"")), "panel {k}");
        }
        assert!(!one.contains("id=\"p6\""));
        let two = figure(&[a, b], "");
        assert!(two.contains("2 sweeps; stopped: b"), "{two}");
        // Each run's colour in each of the six panels (and the legend of the first).
        assert!(two.matches(PALETTE[0]).count() >= 6);
        assert!(two.matches(PALETTE[1]).count() >= 6);
    }

    /// The osmotic pressure's range leaves out the first tenth of the liquid fractions, where
    /// it diverges towards the dry limit; with fewer than two rows past it, none is fixed.
    #[test]
    fn the_pressure_range_leaves_out_the_dry_limit() {
        let rows: Vec<SweepRow> = (1..=100)
            .map(|k| {
                let phi = 0.001 * k as Real;
                SweepRow { osmotic_pressure: 0.1 / phi.sqrt() - 0.5, ..row(k, phi, true) }
            })
            .collect();
        let run = Run { label: "a".into(), rows };
        let (lo, hi) = pressure_range(std::slice::from_ref(&run)).expect("a range");
        // From phi = 0.0109 on (0.001 + 0.1 x 0.099): the first row drawn is 0.011.
        assert_eq!(hi, 0.1 / 0.011_f64.sqrt() - 0.5);
        assert_eq!(lo, 0.1 / 0.1_f64.sqrt() - 0.5);
        let short = Run { label: "b".into(), rows: run.rows[..1].to_vec() };
        assert_eq!(pressure_range(&[short]), None);
    }

    /// Bad input is named: no paths, labels that do not match, a missing file.
    #[test]
    fn plot_input_errors_name_what_is_wrong() {
        assert!(read_runs(&[], &[]).unwrap_err().contains("no sweep given"));
        let p = vec![PathBuf::from("/nonexistent/x/sweep.csv")];
        let e = read_runs(&p, &["a".into(), "b".into()]).unwrap_err();
        assert!(e.contains("--label given 2 times for 1 sweeps"), "{e}");
        let e = read_runs(&p, &[]).unwrap_err();
        assert!(e.contains("/nonexistent/x/sweep.csv: no such file"), "{e}");
    }
}
