//! Regression checking against `reference-data/baselines.json`.
//!
//! A baseline is a scene (file and `--set` overrides), a quantity of its JSON summary
//! ([`super::run::RunSummary`]), the value it had when blessed and a tolerance (relative or
//! absolute) with a one-line justification. `regress` reruns every scene once, compares,
//! prints `quantity / baseline / now / tolerance / verdict` and fails on any regression;
//! `--bless` rewrites the values on purpose and appends a line to `CHANGES.md`.

use super::run;
use super::scene;
use super::sweeps_1500::{over, AREA_RTOL};
use crate::math::Real;
use crate::network::Network;
use crate::sweep::{SweepRow, SweepStop};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How a quantity is compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tolerance {
    /// `|now - baseline| <= rel * |baseline|`.
    Relative(Real),
    /// `|now - baseline| <= abs`.
    Absolute(Real),
    /// `now <= baseline + slack` (iteration counts: fewer is never a regression).
    AtMost(Real),
    /// Booleans and exact values.
    Exact,
}

/// One baseline quantity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    pub scene: String,
    #[serde(default)]
    pub sets: Vec<String>,
    pub quantity: String,
    pub value: serde_json::Value,
    pub tolerance: Tolerance,
    pub why: String,
}

/// Where the baselines came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub solver_version: String,
    pub blessed: String,
    pub note: String,
}

/// The baseline file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baselines {
    pub provenance: Provenance,
    pub baselines: Vec<Baseline>,
}

/// The outcome for one quantity.
#[derive(Clone, Debug)]
pub struct Check {
    pub label: String,
    pub baseline: serde_json::Value,
    pub now: serde_json::Value,
    pub tolerance: Tolerance,
    pub ok: bool,
}

fn as_real(v: &serde_json::Value) -> Option<Real> {
    v.as_f64()
}

fn compare(base: &serde_json::Value, now: &serde_json::Value, tol: &Tolerance) -> bool {
    match tol {
        Tolerance::Exact => base == now,
        Tolerance::Relative(r) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => (n - b).abs() <= r * b.abs(),
            _ => false,
        },
        Tolerance::Absolute(a) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => (n - b).abs() <= *a,
            _ => false,
        },
        Tolerance::AtMost(s) => match (as_real(base), as_real(now)) {
            (Some(b), Some(n)) => n <= b + s,
            _ => false,
        },
    }
}

/// Path of the baseline file in this checkout.
pub fn default_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reference-data/baselines.json")
}

/// Load the baselines.
pub fn load(path: &Path) -> Result<Baselines, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Rerun every baseline scene (each distinct scene + overrides once), with `extra` overrides
/// appended to each (to see what a setting change does), and compare.
pub fn check(b: &Baselines, extra: &[String]) -> Result<Vec<Check>, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cache: BTreeMap<(String, Vec<String>), serde_json::Value> = BTreeMap::new();
    let mut out = Vec::new();
    for base in &b.baselines {
        let key = (base.scene.clone(), base.sets.clone());
        if !cache.contains_key(&key) {
            let mut sets = base.sets.clone();
            sets.extend(extra.iter().cloned());
            let sc = scene::load(&root.join(&base.scene), &sets).map_err(|e| e.to_string())?;
            let o = run::run(&sc).map_err(|e| format!("{}: {e}", base.scene))?;
            let v = serde_json::to_value(&o.summary).map_err(|e| e.to_string())?;
            cache.insert(key.clone(), v);
        }
        let summary = &cache[&key];
        let now = summary.get(&base.quantity).cloned().unwrap_or(serde_json::Value::Null);
        let ok = compare(&base.value, &now, &base.tolerance);
        out.push(Check {
            label: format!("{} [{}] {}", base.scene, base.sets.join(" "), base.quantity),
            baseline: base.value.clone(),
            now,
            tolerance: base.tolerance.clone(),
            ok,
        });
    }
    Ok(out)
}

/// Relative tolerance of a rerun row's real columns against its reference row
/// ([`check_sweeps`]): ten times the sweep's force tolerance (`sweep::SWEEP_TOLERANCE`,
/// 1e-10), so that a solver change which finds the same states to its tolerance passes and one
/// that moves the path does not. (With [`REFERENCE_SETS`] `main` computes the 9.53 deg
/// reference's rows bit for bit to 0.199 and within 2.4e-15 at 0.200 and 0.201, measured; with
/// the inexact KKT solves of 76f231c, the default, it takes another event path from 0.033:
/// reference-data/sweeps-1500/README.md.)
pub const SWEEP_ROW_RTOL: Real = 1e-9;

/// The first difference between a rerun `row` and its reference `base`: the column and the
/// two values. Counts and flags must be equal; the real observables within
/// [`SWEEP_ROW_RTOL`]; the areas within the gate's bound (1e-12). Residuals, iterations and
/// times are not compared.
fn row_difference(base: &SweepRow, row: &SweepRow) -> Option<String> {
    let counts = [
        ("step", base.step, row.step),
        ("n_borders", base.n_borders, row.n_borders),
        ("merges", base.merges, row.merges),
        ("splits", base.splits, row.splits),
        ("detachments", base.detachments, row.detachments),
        ("holds", base.holds, row.holds),
    ];
    if let Some((k, a, b)) = counts.iter().find(|(_, a, b)| a != b) {
        return Some(format!("{k} {a} -> {b}"));
    }
    if (base.converged, base.valid) != (row.converged, row.valid) {
        return Some(format!(
            "converged/valid {}/{} -> {}/{}",
            base.converged, base.valid, row.converged, row.valid
        ));
    }
    let reals = [
        ("phi", base.phi, row.phi),
        ("energy_per_bubble", base.energy_per_bubble, row.energy_per_bubble),
        ("mean_border_area", base.mean_border_area, row.mean_border_area),
        ("max_border_area", base.max_border_area, row.max_border_area),
        ("pred_border_area", base.pred_border_area, row.pred_border_area),
        ("min_film_length", base.min_film_length, row.min_film_length),
    ];
    let off = |a: Real, b: Real| over((a - b).abs(), SWEEP_ROW_RTOL * a.abs());
    if let Some((k, a, b)) = reals.iter().find(|(_, a, b)| off(*a, *b)) {
        return Some(format!("{k} {a:e} -> {b:e}"));
    }
    if over(row.max_area_error, AREA_RTOL) {
        return Some(format!("max_area_error {:e}", row.max_area_error));
    }
    None
}

/// The overrides, besides their scenes, with which the paper-size reference sweeps
/// (`reference-data/sweeps-1500/`) were made and are rerun: they ran before second-order
/// corrections were the default of the sweeps' whole-foam solves (December 23, 2026), and
/// with the corrections a step takes another event path (measured from the 2.56 deg state at
/// 0.215: 1922 borders at 0.216 against the reference's 1923), and they located their events
/// by bisection ([`crate::sweep::EventLocation`], the default, set here so that a change of
/// the default does not change what the references are compared with), and they refined
/// their KKT solves to the round-off floor ([`crate::sweep::SweepParams::inexact_steps`]
/// false; with the inexact steps, the default since 76f231c, the 9.53 deg sweep parts from
/// its reference at 0.033). [`check_known_stops`] also takes each kept step with the
/// defaults, where only that it ends well is checked.
pub const REFERENCE_SETS: [&str; 3] =
    [super::resume::BEFORE_CORRECTIONS, super::resume::BISECTED, super::resume::EXACT_STEPS];

/// [`REFERENCE_SETS`], then `extra` (which come later, so they win).
fn reference_sets(extra: &[String]) -> Vec<String> {
    REFERENCE_SETS.iter().map(|s| s.to_string()).chain(extra.iter().cloned()).collect()
}

/// Rerun the first `steps` rows of each paper-size reference sweep
/// (`reference-data/sweeps-1500/`, [`super::sweeps_1500`]) from its scene, with
/// [`REFERENCE_SETS`] and `extra` overrides, and compare them with the reference rows
/// ([`row_difference`]): one check per row, E/N shown. The early rows hold the foam's first
/// events (holds below phi = 0.03); at 1500 bubbles a row costs 5-20 s.
pub fn check_sweeps(steps: usize, extra: &[String]) -> Result<Vec<Check>, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for r in super::sweeps_1500::references(root)? {
        let Ok(Some(reference)) = r.rows else { continue };
        let (Some(first), Some(second)) = (reference.first(), reference.get(1)) else { continue };
        let (from, step) = (six(first.phi), six(second.phi - first.phi));
        let n = steps.min(reference.len());
        let to = from + (n.max(1) - 1) as Real * step;
        let mut sets = reference_sets(extra);
        sets.push(format!("physics.phi={from}"));
        let sc = scene::load(&r.scene_path, &sets).map_err(|e| e.to_string())?;
        let net = run::sweep_start(&sc).map_err(|e| format!("{}: {e}", r.stem))?;
        let (_, rows) = rerun(&sc, net, from, to, step, &r.stem);
        for (k, base) in reference.iter().take(n).enumerate() {
            let what = format!("sweeps-1500/{}.csv row {k}", r.stem);
            out.push(row_check(what, base, rows.get(k), "the rerun stopped before this row"));
        }
    }
    Ok(out)
}

/// A liquid fraction to the CSV's six digits: the `--from` and `--step` of the run that
/// wrote a row (rows are at the located phi, not the asked one).
fn six(x: Real) -> Real {
    (x * 1e6).round() / 1e6
}

/// Sweep `net` as `wetfoam sweep SCENE --from --to --step` does (events located, the scene's
/// sweep solver): how it ended and its rows. A line on stderr at the start and after each row
/// (`label` names the run): at 1500 bubbles a row takes 5 s to minutes.
fn rerun(
    sc: &scene::Scene,
    mut net: Network,
    from: Real,
    to: Real,
    step: Real,
    label: &str,
) -> (SweepStop, Vec<SweepRow>) {
    let params = super::sweep_cmd::sweep_params(sc, from, to, step, true);
    let tensions = crate::energy::Tensions::from_theta(sc.theta());
    let mut rows = Vec::new();
    let t0 = std::time::Instant::now();
    eprintln!("regress: {label}: phi {from:.6} -> {to:.6} in steps of {step}");
    let stop = crate::sweep::sweep(&mut net, &tensions, &params, |row, _| {
        let t = t0.elapsed().as_secs_f64();
        eprintln!("regress: {label}: row at phi {:.6} after {t:.1} s", row.phi);
        rows.push(row.clone());
    });
    (stop, rows)
}

/// The check of the rerun row `now` (`None`: the rerun ended before it, saying `missing`)
/// against the reference row `base` ([`row_difference`]), labelled `what`, E/N shown.
fn row_check(what: String, base: &SweepRow, now: Option<&SweepRow>, missing: &str) -> Check {
    let diff = match now {
        Some(row) => row_difference(base, row),
        None => Some(missing.to_string()),
    };
    let why = diff.as_ref().map_or(String::new(), |d| format!(": {d}"));
    Check {
        label: format!("{what} (phi {:.3}){why}", base.phi),
        baseline: serde_json::json!(base.energy_per_bubble),
        now: now.map_or(serde_json::Value::Null, |r| serde_json::json!(r.energy_per_bubble)),
        tolerance: Tolerance::Relative(SWEEP_ROW_RTOL),
        ok: diff.is_none(),
    }
}

/// Where the states are kept from which a paper-size reference sweep once stopped
/// (`<stem>/*.json`: a resume or state file at one of `<stem>.csv`'s rows, see
/// [`check_known_stops`]).
pub const KNOWN_STOPS_DIR: &str = "reference-data/sweeps-1500/known-stops";

/// Rerun, from each state kept in [`KNOWN_STOPS_DIR`], the one step of its reference sweep
/// that once stopped there, and compare the row with the reference's ([`row_difference`]):
/// a solver change that brings such a stop back fails here, in minutes, not hours into a
/// sweep. The state's liquid fraction names its row (to the CSV's six digits); the step is
/// run as the reference ran it (`--start FILE --from phi --to phi + step`, with
/// [`REFERENCE_SETS`] and `extra`). The step is then taken again with the defaults (and
/// `extra`), on the path a sweep of `main` would take from there: it must end converged and
/// valid (one check more per state), whatever its row.
pub fn check_known_stops(extra: &[String]) -> Result<Vec<Check>, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for r in super::sweeps_1500::references(root)? {
        let dir = root.join(KNOWN_STOPS_DIR).join(&r.stem);
        if !dir.is_dir() {
            continue;
        }
        let reference = match r.rows {
            Ok(Some(rows)) => rows,
            Ok(None) => return Err(format!("{}: no reference CSV for its states", dir.display())),
            Err(e) => return Err(e),
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        let sc = scene::load(&r.scene_path, &reference_sets(extra)).map_err(|e| e.to_string())?;
        let now_sc = scene::load(&r.scene_path, extra).map_err(|e| e.to_string())?;
        for file in files {
            let (net, _) =
                super::sweep_cmd::start_network(&file, &sc).map_err(|e| e.to_string())?;
            let default_run = net.clone();
            let phi = six(crate::sweep::liquid_fraction(&net));
            let k = reference.iter().position(|row| six(row.phi) == phi).ok_or_else(|| {
                format!("{}: phi = {phi}: no row of {}.csv at it", file.display(), r.stem)
            })?;
            let Some(base) = reference.get(k + 1) else {
                return Err(format!(
                    "{}: phi = {phi} is {}.csv's last row",
                    file.display(),
                    r.stem
                ));
            };
            let step = six(base.phi - reference[k].phi);
            let name = file.strip_prefix(root).unwrap_or(&file).display().to_string();
            let (stop, rows) = rerun(&sc, net, phi, phi + step, step, &name);
            // The rerun's step 1 is the reference's step k + 1.
            let now = rows.get(1).map(|row| SweepRow { step: base.step, ..row.clone() });
            let what = format!("{name} -> row {}", base.step);
            out.push(row_check(what, base, now.as_ref(), &format!("the rerun stopped: {stop:?}")));
            let label = format!("{name} with the defaults");
            let (stop, rows) = rerun(&now_sc, default_run, phi, phi + step, step, &label);
            out.push(ends_well(format!("{name} -> row {}, defaults", base.step), &stop, &rows));
        }
    }
    Ok(out)
}

/// The check that a rerun completed with every row converged and valid, labelled `what`.
fn ends_well(what: String, stop: &SweepStop, rows: &[SweepRow]) -> Check {
    const WELL: &str = "completed, converged and valid";
    let bad = rows.iter().find(|r| !(r.converged && r.valid));
    let ok = *stop == SweepStop::Completed && bad.is_none();
    let now = match (stop, bad) {
        (SweepStop::Completed, None) => WELL.to_string(),
        (SweepStop::Completed, Some(r)) => {
            format!("row at phi {:.6}: converged/valid {}/{}", r.phi, r.converged, r.valid)
        }
        (stop, _) => format!("stopped: {stop:?}"),
    };
    let e_n = rows.last().map_or(String::new(), |r| format!(", E/N {}", r.energy_per_bubble));
    Check {
        label: format!("{what}: ends well{e_n}"),
        baseline: serde_json::json!(WELL),
        now: serde_json::json!(now),
        tolerance: Tolerance::Exact,
        ok,
    }
}

/// A printable table of checks.
pub fn table(checks: &[Check]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<70} {:>24} {:>24} {:>16} verdict",
        "quantity", "baseline", "now", "tolerance"
    );
    for c in checks {
        let tol = match &c.tolerance {
            Tolerance::Relative(r) => format!("rel {r:.0e}"),
            Tolerance::Absolute(a) => format!("abs {a:.0e}"),
            Tolerance::AtMost(x) => format!("<= +{x}"),
            Tolerance::Exact => "exact".into(),
        };
        let _ = writeln!(
            s,
            "{:<70} {:>24} {:>24} {:>16} {}",
            c.label,
            c.baseline.to_string(),
            c.now.to_string(),
            tol,
            if c.ok { "ok" } else { "REGRESSION" }
        );
    }
    s
}

/// Rewrite the baseline values from a fresh run and record why in `CHANGES.md`.
pub fn bless(path: &Path, reason: &str) -> Result<usize, String> {
    let mut b = load(path)?;
    let checks = check(&b, &[])?;
    let mut changed = 0;
    for (base, c) in b.baselines.iter_mut().zip(&checks) {
        if base.value != c.now {
            changed += 1;
        }
        base.value = c.now.clone();
    }
    b.provenance.solver_version = env!("CARGO_PKG_VERSION").to_string();
    b.provenance.blessed = reason.to_string();
    let text = serde_json::to_string_pretty(&b).map_err(|e| e.to_string())?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n").map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))?;
    let changes = Path::new(env!("CARGO_MANIFEST_DIR")).join("CHANGES.md");
    let mut log = std::fs::read_to_string(&changes)
        .unwrap_or_else(|_| "# Changes that move reference numbers\n\n".into());
    let _ = writeln!(
        log,
        "- wetfoam {}: baselines blessed ({changed} values changed): {reason}",
        env!("CARGO_PKG_VERSION")
    );
    std::fs::write(&changes, log).map_err(|e| format!("{}: {e}", changes.display()))?;
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<SweepRow> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let path = root.join("reference-data/sweeps-1500/voronoi-sweep-theta15.9.csv");
        super::super::sweeps_1500::read_rows(&path).expect("reference CSV")
    }

    /// A rerun row passes when it is the reference's to the tolerance, and the first column
    /// that moves is named: a count, a flag, an observable, the area error.
    #[test]
    fn a_row_difference_names_its_column() {
        let base = rows().swap_remove(100);
        assert_eq!(row_difference(&base, &base), None);
        let mut near = base.clone();
        near.energy_per_bubble *= 1.0 + 0.5 * SWEEP_ROW_RTOL;
        near.wall_time_s += 10.0;
        near.iterations += 3;
        assert_eq!(row_difference(&base, &near), None, "within the tolerance; times not compared");
        let mut moved = base.clone();
        moved.energy_per_bubble *= 1.0 + 2.0 * SWEEP_ROW_RTOL;
        let d = row_difference(&base, &moved).unwrap_or_default();
        assert!(d.starts_with("energy_per_bubble"), "{d}");
        let mut counted = moved.clone();
        counted.merges += 1;
        let d = row_difference(&base, &counted).unwrap_or_default();
        assert!(d.starts_with("merges"), "counts first: {d}");
        let mut flagged = base.clone();
        flagged.valid = false;
        assert!(row_difference(&base, &flagged).unwrap_or_default().starts_with("converged/valid"));
        let mut lost = base.clone();
        lost.max_area_error = Real::NAN;
        assert!(row_difference(&base, &lost).unwrap_or_default().starts_with("max_area_error"));
    }
}
