//! The paper's other statements about its disordered sweeps (section 5 and the captions of
//! figures 9 and 10), measured along the whole of the 1500-bubble sweeps of
//! `reference-data/sweeps-1500/` rather than at one liquid fraction: the angle orderings on
//! every row, how often the events come, where the largest border's drops come from, the
//! curvature of the inset, and the osmotic pressure, which the paper gives only for the
//! ordered foam (zero at `phi0(theta)`). The report's `sweeps-1500` section shows them; they
//! are measured and said as found, not judged (the section's verdict stays on the trends the
//! issue asks for).

use super::svg;
use super::theory;
use super::wet_report::{linear_fit, totals};
use crate::math::Real;
use crate::sweep::SweepRow;
use std::fmt::Write as _;

/// One completed sweep: its contact angle (degrees), its converged and valid rows, and the
/// foam's mean bubble area (for the reduced osmotic pressure `Pi sqrt(<A>) / (2 gamma_f)`,
/// with `2 gamma_f = 1`).
pub struct Sweep<'a> {
    pub theta_deg: Real,
    pub rows: &'a [SweepRow],
    pub mean_area: Real,
}

/// A fall of the largest border's area from one row to the next larger than this relative
/// amount counts as a drop. Between events every border's area changes smoothly; the largest
/// one's falls when it splits, or when the liquid it holds moves to borders that an event
/// made elsewhere (all borders are at the liquid's one pressure). Rounding of the areas is
/// about 1e-15 relative; the smallest fall in the five references is 5.9e-5, so any fall
/// above round-off is one.
pub const DROP_RTOL: Real = 1e-9;

/// The inset's slope is fitted over `[INSET_SPLIT_LO, INSET_SPLIT]` and
/// `[INSET_SPLIT, end]`: the two halves of the paper's range 0.03 -> 0.25.
pub const INSET_SPLIT_LO: Real = 0.03;
pub const INSET_SPLIT: Real = 0.14;

/// The key of a row for matching rows across sweeps: its step of 0.001 (the references'
/// step) from phi = 0.
fn step_key(phi: Real) -> i64 {
    (phi * 1000.0).round() as i64
}

/// Per row in common to every sweep (phi, and whether `order` holds across the sweeps
/// sorted by angle, smallest first).
fn row_orderings(
    sweeps: &[Sweep<'_>],
    order: impl Fn(&SweepRow, &SweepRow) -> bool,
) -> Vec<(Real, bool)> {
    let Some(first) = sweeps.first() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for r in first.rows {
        let k = step_key(r.phi);
        let at: Option<Vec<&SweepRow>> =
            sweeps.iter().map(|s| s.rows.iter().find(|x| step_key(x.phi) == k)).collect();
        if let Some(at) = at {
            out.push((r.phi, at.windows(2).all(|w| order(w[0], w[1]))));
        }
    }
    out
}

/// How an ordering fared on the common rows: rows where it holds, rows in all, and the
/// smallest phi from which it holds on every row to the end (`None` if the last fails).
struct Ordering {
    holds: usize,
    rows: usize,
    from: Option<Real>,
    /// The rows where it fails, as a range list (`0.001-0.004, 0.031`).
    fails: String,
}

fn ordering(per_row: &[(Real, bool)]) -> Ordering {
    let holds = per_row.iter().filter(|r| r.1).count();
    let tail = per_row.iter().rev().take_while(|r| r.1).count();
    let from = (tail > 0).then(|| per_row[per_row.len() - tail].0);
    let failing: Vec<i64> = per_row.iter().filter(|r| !r.1).map(|r| step_key(r.0)).collect();
    Ordering { holds, rows: per_row.len(), from, fails: ranges(&failing) }
}

/// Steps of 0.001 as ranges: `[1, 2, 3, 5]` -> `0.001-0.003, 0.005`.
fn ranges(keys: &[i64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i;
        while j + 1 < keys.len() && keys[j + 1] == keys[j] + 1 {
            j += 1;
        }
        let show = |k: i64| format!("{:.3}", k as Real / 1000.0);
        out.push(if i == j {
            show(keys[i])
        } else {
            format!("{}-{}", show(keys[i]), show(keys[j]))
        });
        i = j + 1;
    }
    out.join(", ")
}

/// What one sweep shows along its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Along {
    pub merges: usize,
    pub splits: usize,
    /// Reduced osmotic pressure at the first row at or above 0.03, and at the last row.
    pub pi_start: Real,
    pub pi_end: Real,
    /// The first row's phi (at or above 0.03) with a negative osmotic pressure.
    pub pi_negative_from: Option<Real>,
    /// The lowest reduced osmotic pressure and its phi.
    pub pi_min: (Real, Real),
    /// At the last row: the largest border's share of all the liquid, and its area over the
    /// actual mean border's.
    pub largest_share: Real,
    pub largest_over_mean: Real,
    /// Slopes of `<A_pb>/<A_pb>_pred` against phi over the two halves (`INSET_SPLIT`).
    pub inset_slopes: (Real, Real),
    /// Whether every row from `pi_negative_from` on has a negative osmotic pressure.
    pub pi_stays_negative: bool,
    /// Drops of the largest border's area ([`DROP_RTOL`]), how many of them came in a step
    /// with a split, and in a step with no event at all; the same two counts below
    /// [`LOW_PHI`] (`[drops, with a split]`).
    pub drops: usize,
    pub drops_with_split: usize,
    pub drops_without_events: usize,
    pub low_drops: [usize; 2],
}

/// "Low liquid fraction" for the drops of the caption of the paper's figure 9: below this
/// (the first half of its range, where the curves of figure 9 have most of their steps).
pub const LOW_PHI: Real = 0.1;

impl Along {
    pub fn of(s: &Sweep<'_>) -> Along {
        let rows: Vec<&SweepRow> = s.rows.iter().filter(|r| r.phi >= 0.03 - 1e-9).collect();
        let pi = |r: &SweepRow| r.osmotic_pressure * s.mean_area.sqrt();
        let [merges, splits, _, _] = totals(s.rows);
        let pi_min = rows
            .iter()
            .map(|r| (pi(r), r.phi))
            .fold((Real::INFINITY, Real::NAN), |a, b| if b.0 < a.0 { b } else { a });
        let last = rows.last();
        let share = last
            .map_or(Real::NAN, |r| r.max_border_area / (r.mean_border_area * r.n_borders as Real));
        let inset = |lo: Real, hi: Real| {
            let pts: Vec<(Real, Real)> = rows
                .iter()
                .filter(|r| r.phi >= lo - 1e-9 && r.phi <= hi + 1e-9)
                .map(|r| (r.phi, r.mean_border_area / r.pred_border_area))
                .collect();
            if pts.len() < 2 {
                Real::NAN
            } else {
                linear_fit(&pts).0
            }
        };
        let end = last.map_or(Real::NAN, |r| r.phi);
        let (mut drops, mut drops_with_split, mut drops_without_events) = (0, 0, 0);
        let mut low_drops = [0, 0];
        for w in s.rows.windows(2) {
            if w[1].max_border_area < w[0].max_border_area * (1.0 - DROP_RTOL) {
                let split = w[1].splits > 0;
                drops += 1;
                drops_with_split += usize::from(split);
                drops_without_events += usize::from(w[1].merges + w[1].splits == 0);
                if w[1].phi < LOW_PHI {
                    low_drops[0] += 1;
                    low_drops[1] += usize::from(split);
                }
            }
        }
        let pi_negative_from = rows.iter().position(|r| pi(r) < 0.0);
        Along {
            merges,
            splits,
            pi_start: rows.first().map_or(Real::NAN, |r| pi(r)),
            pi_end: last.map_or(Real::NAN, |r| pi(r)),
            pi_negative_from: pi_negative_from.map(|k| rows[k].phi),
            pi_stays_negative: pi_negative_from
                .is_some_and(|k| rows[k..].iter().all(|r| pi(r) < 0.0)),
            pi_min,
            largest_share: share,
            largest_over_mean: last.map_or(Real::NAN, |r| r.max_border_area / r.mean_border_area),
            inset_slopes: (inset(INSET_SPLIT_LO, INSET_SPLIT), inset(INSET_SPLIT, end)),
            drops,
            drops_with_split,
            drops_without_events,
            low_drops,
        }
    }
}

/// Whether `values` (by angle, smallest first) fall strictly with the angle.
fn falls(values: &[Real]) -> bool {
    values.windows(2).all(|w| w[0] > w[1])
}

/// The markdown of the statements, and the osmotic pressure's plot (`None` without sweeps).
/// `sweeps` are the completed sweeps, sorted by angle.
pub fn statements(sweeps: &[Sweep<'_>]) -> (String, Option<svg::Plot>) {
    let mut out = String::new();
    if sweeps.is_empty() {
        return (out, None);
    }
    let along: Vec<Along> = sweeps.iter().map(Along::of).collect();
    let _ = writeln!(
        out,
        "\n**The paper's other statements along the whole sweeps** (measured on the completed \
sweeps, not judged; Pi is the reduced osmotic pressure `Pi sqrt(<A>) / (2 gamma_f)`, \
`phi0(theta)` the hexagonal foam's zero of it, Princen's closed form; a drop is a fall of the \
largest border's area from one row to the next; the inset's slopes are fitted over \
{INSET_SPLIT_LO}-{INSET_SPLIT} and {INSET_SPLIT}-end):\n\n| theta (deg) | merges | splits | \
Pi at 0.03 | Pi < 0 from phi | hexagonal phi0(theta) | lowest Pi (phi) | Pi at the end | \
largest border's share of the liquid at the end | its area over <A_pb> | inset slope, first \
half -> second | drops of A_pb^max (with a split in the step) |\n\
|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (s, a) in sweeps.iter().zip(&along) {
        let _ = writeln!(
            out,
            "| {:.2} | {} | {} | {:.4} | {} | {:.4} | {:.4} ({:.3}) | {:.4} | {:.3} | {:.0} | {:.2} -> {:.2} | {} ({}) |",
            s.theta_deg,
            a.merges,
            a.splits,
            a.pi_start,
            a.pi_negative_from.map_or("–".into(), |p| format!("{p:.3}")),
            theory::phi0(s.theta_deg.to_radians()),
            a.pi_min.0,
            a.pi_min.1,
            a.pi_end,
            a.largest_share,
            a.largest_over_mean,
            a.inset_slopes.0,
            a.inset_slopes.1,
            a.drops,
            a.drops_with_split,
        );
    }
    let thetas: Vec<String> = sweeps.iter().map(|s| format!("{:.2}", s.theta_deg)).collect();
    let energy = ordering(&row_orderings(sweeps, |a, b| a.energy_per_bubble < b.energy_per_bubble));
    let mean = ordering(&row_orderings(sweeps, |a, b| {
        a.mean_border_area / a.pred_border_area > b.mean_border_area / b.pred_border_area
    }));
    let said = |o: &Ordering| {
        let from = o.from.map_or("it fails on the last row".into(), |p| {
            format!("on every row from phi = {p:.3} to the end")
        });
        let fails =
            if o.fails.is_empty() { String::new() } else { format!("; fails at {}", o.fails) };
        format!("holds on {} of {} rows, {from}{fails}", o.holds, o.rows)
    };
    let merges: Vec<Real> = along.iter().map(|a| a.merges as Real).collect();
    let events: Vec<Real> = along.iter().map(|a| (a.merges + a.splits) as Real).collect();
    let shares: Vec<Real> = along.iter().map(|a| a.largest_share).collect();
    let concave = along.iter().filter(|a| a.inset_slopes.1 < a.inset_slopes.0).count();
    let negative: Vec<Real> =
        along.iter().map(|a| a.pi_negative_from.unwrap_or(Real::INFINITY)).collect();
    let sum = |f: &dyn Fn(&Along) -> usize| along.iter().map(f).sum::<usize>();
    let (drops, with_split, quiet) =
        (sum(&|a| a.drops), sum(&|a| a.drops_with_split), sum(&|a| a.drops_without_events));
    let (low, low_split) = (sum(&|a| a.low_drops[0]), sum(&|a| a.low_drops[1]));
    let above_phi0 = along
        .iter()
        .zip(sweeps)
        .filter(|(a, s)| {
            a.pi_negative_from.is_some_and(|p| p > theory::phi0(s.theta_deg.to_radians()))
        })
        .count();
    let stays = along.iter().filter(|a| a.pi_stays_negative).count();
    let yes = |b: bool| if b { "yes" } else { "**no**" };
    let _ = writeln!(
        out,
        "\n* *\"An increase in contact angle leads to an increase in energy for a given value of \
the liquid fraction\"* (E/N larger at every larger angle, theta = {}): {}.\n\
* *\"The average Plateau border area rises more quickly at lower contact angles\"* \
(`<A_pb>/<A_pb>_pred`, which is `2N / N_pb` by the paper's eqn for it, larger at every smaller \
angle): {}.\n\
* *\"The tendency to combine is more pronounced when the contact angle is smaller ... \
topological transitions are more frequent\"*: merges fall with the angle: {}; merges and \
splits together: {}.\n\
* *\"A few, increasingly larger, Plateau borders, while most remain small\"*; *\"one large \
cluster of bubbles surrounded by liquid\"* further on: the largest border holds {} of the \
liquid at the end; its share grows with the angle: {}, where the mean border \
(`<A_pb>/pred`) falls with it.\n\
* *\"<A_pb> grows sublinearly with liquid fraction (inset)\"*: the inset's slope is smaller \
over the second half in {} of {} sweeps.\n\
* *\"The drops in area at low liquid fraction correspond to the splitting of a Plateau border\"*: \
{with_split} of the {drops} drops of the largest border came in a step with a split \
({low_split} of {low} below phi = {LOW_PHI}); {quiet} in a step with no event; the rest in \
steps of merges only (the liquid can move between borders: they are all at its one \
pressure).\n\
* *Osmotic pressure* (the paper gives it for the ordered foam only, zero at `phi0(theta)`): \
it becomes negative (the bubbles adhere: the foam would shrink if it could) above the \
hexagonal `phi0(theta)` in {above_phi0} of {n} sweeps, and stays negative to the end in \
{stays} of {n}; it turns negative earlier at every larger angle: {}.",
        thetas.join(", "),
        said(&energy),
        said(&mean),
        yes(falls(&merges)),
        yes(falls(&events)),
        along
            .iter()
            .zip(sweeps)
            .map(|(a, s)| format!("{:.0} % at {:.2}", 100.0 * a.largest_share, s.theta_deg))
            .collect::<Vec<_>>()
            .join(", "),
        yes(shares.windows(2).all(|w| w[0] < w[1])),
        concave,
        along.len(),
        yes(falls(&negative)),
        n = along.len(),
    );
    let mut plot = svg::Plot::new("Osmotic pressure of the 1500-bubble sweeps")
        .x_label("liquid fraction phi")
        .y_label("Pi sqrt(<A>) / (2 gamma_f)")
        .legend(svg::Legend::TopRight);
    for s in sweeps {
        // (From 0.03, the paper's range: below it Pi grows like phi^-1/2 and hides the zero.)
        let pts = s
            .rows
            .iter()
            .filter(|r| r.phi >= 0.03 - 1e-9)
            .map(|r| (r.phi, r.osmotic_pressure * s.mean_area.sqrt()))
            .collect();
        plot = plot.series(svg::Series::line(format!("theta {:.2}", s.theta_deg), pts));
    }
    (out, Some(plot))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row at `phi` with energy `e`, borders `n_pb`, largest border `max`, osmotic pressure
    /// `pi` and `splits` splits (2N = 3000 borders before any merge).
    fn row(phi: Real, e: Real, n_pb: usize, max: Real, pi: Real, splits: usize) -> SweepRow {
        let pred = 0.5 * phi / (1.0 - phi);
        SweepRow {
            step: (phi * 1000.0).round() as usize,
            energy_per_bubble: e,
            n_borders: n_pb,
            mean_border_area: pred * 3000.0 / n_pb as Real,
            max_border_area: max,
            pred_border_area: pred,
            splits,
            ..super::super::wet_report::tests::row(phi, pi, true)
        }
    }

    #[test]
    fn orderings_name_the_rows_that_fail() {
        let a: Vec<SweepRow> =
            (30..36).map(|k| row(k as Real / 1000.0, 1.0, 2990, 1.0, 0.1, 0)).collect();
        let mut b = a.clone();
        for (k, r) in b.iter_mut().enumerate() {
            // Higher energy (the larger angle) except at 0.031 and 0.032.
            r.energy_per_bubble = if k == 1 || k == 2 { 0.9 } else { 1.1 };
        }
        let sweeps = [
            Sweep { theta_deg: 1.0, rows: &a, mean_area: 1.0 },
            Sweep { theta_deg: 2.0, rows: &b, mean_area: 1.0 },
        ];
        let o = ordering(&row_orderings(&sweeps, |x, y| x.energy_per_bubble < y.energy_per_bubble));
        assert_eq!((o.holds, o.rows), (4, 6));
        assert_eq!(o.from, Some(0.033));
        assert_eq!(o.fails, "0.031-0.032");
        // Equal values do not count as ordered.
        let o = ordering(&row_orderings(&sweeps, |x, y| x.n_borders > y.n_borders));
        assert_eq!((o.holds, o.from), (0, None));
    }

    #[test]
    fn along_finds_the_pressure_zero_and_the_drops() {
        let rows = vec![
            row(0.029, 1.0, 3000, 1.0, 0.5, 0),
            row(0.030, 1.0, 3000, 1.0, 0.2, 0),
            row(0.031, 1.0, 2990, 0.9, 0.1, 1),
            row(0.032, 1.0, 2980, 0.8, -0.1, 0),
            row(0.033, 1.0, 2980, 0.8, -0.3, 0),
            row(0.034, 1.0, 2970, 0.9, -0.2, 0),
        ];
        let a = Along::of(&Sweep { theta_deg: 5.0, rows: &rows, mean_area: 4.0 });
        // Reduced by sqrt(<A>) = 2; rows from 0.03 only.
        assert_eq!(a.pi_start, 0.4);
        assert_eq!(a.pi_negative_from, Some(0.032));
        assert_eq!(a.pi_min, (-0.6, 0.033));
        assert_eq!(a.pi_end, -0.4);
        assert_eq!((a.drops, a.drops_with_split), (2, 1));
        assert_eq!(a.splits, 1);
        let last = &rows[5];
        let share = last.max_border_area / (last.mean_border_area * 2970.0);
        assert!((a.largest_share - share).abs() <= 1e-15 * share);
    }

    #[test]
    fn ranges_join_consecutive_steps() {
        assert_eq!(ranges(&[1, 2, 3, 5, 7, 8]), "0.001-0.003, 0.005, 0.007-0.008");
        assert_eq!(ranges(&[]), "");
    }
}
