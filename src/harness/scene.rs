//! Scene files (`validation/scenes/*.toml`): what to build, the physics, the perturbation and
//! the solver settings (DESIGN.md section 10). Parsing validates every key and reports bad
//! input as [`SceneError`] naming the file, the key, the value and what was expected.
//!
//! ```toml
//! name = "hex-cell"
//! [foam]
//! builder = "hexagonal"     # the only builder so far
//! cells = [1, 1]            # m x n minimal cells (one bubble each)
//! bubble_area = 1.0
//! [physics]
//! theta_deg = 10.0          # or gamma = 0.5077 (2 gamma_f = 1); theta in [0, 30)
//! phi = 0.05                # liquid fraction > 0, or dry = true
//! [perturb]
//! amplitude = 0.05          # vertex displacement, fraction of the shortest edge (film or PB side)
//! alpha_amplitude = 0.05    # half-angle perturbation, radians on the shortest edge, scaled by
//!                           # shortest / chord on the others (default: amplitude / 5)
//! seed = 1
//! [solver]
//! tolerance = 1e-12         # force residual relative to E / N
//! area_tolerance = 1e-13
//! max_iterations = 200
//! certify = true
//! [sweep]                   # the solves of `wetfoam sweep` (solver.* do not reach them)
//! tolerance = 1e-10         # force residual relative to E / N (default 1e-10)
//! max_iterations = 1000     # Newton steps of a solve (default 1000)
//! corrections_after_poor_steps = 2   # second-order corrections in a whole-foam solve after
//!                           # this many poor steps (default 2; "never": the sweeps of before,
//!                           # whose solves crawl after events at 1500 bubbles: SolverParams)
//! event_location = "bisection"   # how a step's events are located: "bisection" (default)
//!                           # or "secant" (fewer locating solves: crate::sweep::EventLocation)
//! event_bisections = 8      # events located to step / 2^k (default 8; 1..=20: how closely
//!                           # the sweep follows the path, barely its speed: README)
//! inexact_steps = true      # KKT solves refined to 1e-10 relative (default; false: to the
//!                           # round-off floor, the sweeps before 76f231c: SweepParams)
//! crossing_stop = true      # at theta = 0 no solve step makes arcs cross; sides that would
//!                           # are split where they cross (default; false: the sweeps before
//!                           # December 25, 2026: SweepParams)
//! [topology]
//! enabled = false           # hexagonal Princen scenes: a topological change is a failure
//! ```
//!
//! A disordered foam (issue 3) is a periodic Voronoi tessellation relaxed dry with T1s
//! ([`crate::topology::relax_dry`]) and, for `phi > 0`, decorated with triangular borders:
//!
//! ```toml
//! [foam]
//! builder = "voronoi"
//! n_bubbles = 1500          # 10..=100000, in a square box of area n_bubbles * bubble_area
//! seed = 1                  # every random choice (points, areas)
//! points = "poisson"        # or "hard-core" with min_distance = 0.6 (of the mean spacing, <= 0.8)
//! area_distribution = "cells"   # the cells' own areas; or "lognormal" with sigma = 0.5
//!                               # (of ln A, <= 2), or "bidisperse" with ratio = 4.0 (area
//!                               # ratio, 1..=100) and fraction = 0.3 (of large bubbles)
//! bubble_area = 1.0         # mean bubble area
//! [topology]
//! enabled = true            # default for voronoi: T1s during the dry relaxation
//! critical_length = 1e-4    # L_c, relative to sqrt(bubble_area); 0 < L_c < 0.1
//! ```

use super::theory;
use crate::math::Real;
use crate::network::disorder::{AreaDistribution, DisorderSpec, PointProcess};
use crate::solver::SolverParams;
use std::collections::BTreeSet;
use std::path::Path;

/// Bad scene input, always with the file and (where there is one) the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}: malformed TOML: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: key `{key}` = {value}: expected {expected}")]
    Invalid { file: String, key: String, value: String, expected: String },
    #[error("{file}: unknown key `{key}` (known keys: {known})")]
    UnknownKey { file: String, key: String, known: String },
    #[error("{file}: bad --set `{arg}`: expected KEY=VALUE with a TOML value")]
    BadOverride { file: String, arg: String },
}

/// Which foam to build.
#[derive(Clone, Debug, PartialEq)]
pub enum FoamSpec {
    /// `m x n` minimal hexagonal cells.
    Hexagonal { cells: [u32; 2] },
    /// A periodic Voronoi foam relaxed dry with T1s of critical length `critical_length`
    /// (in units of `sqrt(bubble_area)`). The critical length lives here rather than in
    /// [`Scene`] so that the field set of `Scene` (built literally by the Princen checks)
    /// stays as it was.
    Voronoi { disorder: DisorderSpec, critical_length: Real },
}

/// Default minimum distance of hard-core points, in mean spacings (`foam.min_distance`).
pub const DEFAULT_MIN_DISTANCE: Real = 0.6;
/// Default lognormal width of `ln A` (`foam.sigma`).
pub const DEFAULT_SIGMA: Real = 0.5;
/// Default bidisperse area ratio (`foam.ratio`).
pub const DEFAULT_RATIO: Real = 4.0;
/// Default bidisperse number fraction of the large bubbles (`foam.fraction`).
pub const DEFAULT_FRACTION: Real = 0.3;
/// Default critical film length `L_c` (`topology.critical_length`), the paper's value.
pub const DEFAULT_CRITICAL_LENGTH: Real = 1e-4;
/// Smallest and largest `foam.n_bubbles` of a Voronoi scene (issue 3: N from 10 to 10^5).
pub const VORONOI_BUBBLES: (i64, i64) = (10, 100_000);

/// Random perturbation of the start.
#[derive(Clone, Debug, PartialEq)]
pub struct Perturb {
    pub amplitude: Real,
    pub alpha_amplitude: Real,
    pub seed: u64,
}

/// A parsed, validated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub file: String,
    pub name: String,
    pub foam: FoamSpec,
    pub bubble_area: Real,
    /// Contact angle in degrees.
    pub theta_deg: Real,
    /// Liquid fraction; `None` for a dry foam.
    pub phi: Option<Real>,
    pub perturb: Perturb,
    pub solver: SolverParams,
    /// The solver of `wetfoam sweep`'s solves: [`crate::sweep::SweepParams`]'s default with
    /// the `[sweep]` keys (`solver.*` set the dry relaxation and `wetfoam run` only).
    pub sweep_solver: SolverParams,
    /// How `wetfoam sweep` locates a step's events (`sweep.event_location`, `"bisection"` by
    /// default or `"secant"`: [`crate::sweep::EventLocation`]).
    pub sweep_event_location: crate::sweep::EventLocation,
    /// How finely `wetfoam sweep` locates a step's events: to `step / 2^k`
    /// (`sweep.event_bisections`, 8 by default: [`crate::sweep::SweepParams::event_bisections`]).
    pub sweep_event_bisections: usize,
    /// Whether `wetfoam sweep` takes inexact Newton steps (`sweep.inexact_steps`, true by
    /// default: [`crate::sweep::SweepParams::inexact_steps`]).
    pub sweep_inexact_steps: bool,
    /// Whether `wetfoam sweep`'s solves at theta = 0 keep their steps free of crossing arcs
    /// (`sweep.crossing_stop`, true by default: [`crate::sweep::SweepParams::crossing_stop`]).
    pub sweep_crossing_stop: bool,
    pub topology: bool,
}

impl Scene {
    /// Where a state of this scene, with these `--set` overrides, came from: the scene, its
    /// seeds (the perturbation's and, for a disordered foam, the foam's) and this program.
    pub fn provenance(&self, overrides: &[String]) -> crate::io::state::Provenance {
        crate::io::state::Provenance {
            scene: self.name.clone(),
            scene_file: self.file.clone(),
            seed: self.perturb.seed,
            foam_seed: match &self.foam {
                FoamSpec::Voronoi { disorder, .. } => Some(disorder.seed),
                FoamSpec::Hexagonal { .. } => None,
            },
            overrides: overrides.to_vec(),
            wetfoam_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    pub fn theta(&self) -> Real {
        self.theta_deg.to_radians()
    }
    /// PB-side tension `gamma = 1 / (2 cos theta)`.
    pub fn gamma(&self) -> Real {
        0.5 / self.theta().cos()
    }
}

/// Default half-angle perturbation as a fraction of `perturb.amplitude` (radians on the
/// shortest edge). Near `phim(theta)` the metastable hexagonal state keeps its film only
/// against small bends: at theta = 6.26 deg, phi = 0.995 phim, a 0.05 rad bend of the
/// 0.0017-long film takes the solve out of its basin toward the collapsed film (measured),
/// while 0.01 rad returns.
pub const ALPHA_AMPLITUDE_FACTOR: Real = 0.2;

const KNOWN: &[&str] = &[
    "name",
    "foam.builder",
    "foam.cells",
    "foam.bubble_area",
    "foam.n_bubbles",
    "foam.seed",
    "foam.points",
    "foam.min_distance",
    "foam.area_distribution",
    "foam.sigma",
    "foam.ratio",
    "foam.fraction",
    "physics.theta_deg",
    "physics.gamma",
    "physics.phi",
    "physics.dry",
    "perturb.amplitude",
    "perturb.alpha_amplitude",
    "perturb.seed",
    "solver.tolerance",
    "solver.area_tolerance",
    "solver.max_iterations",
    "solver.certify",
    "sweep.tolerance",
    "sweep.max_iterations",
    "sweep.corrections_after_poor_steps",
    "sweep.event_location",
    "sweep.event_bisections",
    "sweep.inexact_steps",
    "sweep.crossing_stop",
    "topology.enabled",
    "topology.critical_length",
];

/// The finest event location a scene may ask for (`sweep.event_bisections`): `step / 2^20`,
/// a millionth of the step, is already below the solves' resolution of a film's length
/// against `phi` at the paper's step (1e-3 / 2^20 ~ 1e-9 in phi).
const MAX_EVENT_BISECTIONS: i64 = 20;

/// What `sweep.event_location` takes.
const LOCATIONS: &str = "\"secant\" or \"bisection\" (how a sweep locates its events)";

struct Reader<'a> {
    file: &'a str,
    table: &'a toml::Table,
    used: BTreeSet<String>,
}

impl<'a> Reader<'a> {
    fn get(&mut self, key: &str) -> Option<&'a toml::Value> {
        self.used.insert(key.to_string());
        let mut t = self.table;
        let parts: Vec<&str> = key.split('.').collect();
        for (k, part) in parts.iter().enumerate() {
            let v = t.get(*part)?;
            if k + 1 == parts.len() {
                return Some(v);
            }
            t = v.as_table()?;
        }
        None
    }

    fn invalid(&self, key: &str, value: &toml::Value, expected: &str) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }

    fn real(
        &mut self,
        key: &str,
        expected: &str,
        ok: impl Fn(Real) -> bool,
    ) -> Result<Option<Real>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => {
                let x = match v {
                    toml::Value::Float(x) => *x,
                    toml::Value::Integer(i) => *i as Real,
                    _ => return Err(self.invalid(key, v, expected)),
                };
                if x.is_finite() && ok(x) {
                    Ok(Some(x))
                } else {
                    Err(self.invalid(key, v, expected))
                }
            }
        }
    }

    fn int(
        &mut self,
        key: &str,
        expected: &str,
        ok: impl Fn(i64) -> bool,
    ) -> Result<Option<i64>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => match v {
                toml::Value::Integer(i) if ok(*i) => Ok(Some(*i)),
                _ => Err(self.invalid(key, v, expected)),
            },
        }
    }

    /// A solver tolerance (relative, `0 < t < 1`): `solver.tolerance`, `sweep.tolerance`, ...
    fn tolerance(&mut self, key: &str) -> Result<Option<Real>, SceneError> {
        self.real(key, "a relative tolerance 0 < t < 1", |x| x > 0.0 && x < 1.0)
    }

    /// A cap on Newton steps (`1..=100000`): `solver.max_iterations`, `sweep.max_iterations`.
    fn max_iterations(&mut self, key: &str) -> Result<Option<usize>, SceneError> {
        Ok(self
            .int(key, "an integer 1..=100000", |k| (1..=100_000).contains(&k))?
            .map(|k| k as usize))
    }

    /// Poor Newton steps before second-order corrections: an integer `1..=100000`, or
    /// `"never"` ([`crate::solver::CORRECTIONS_NEVER`], the sweeps of before the corrections
    /// were their default).
    fn corrections_after(&mut self, key: &str) -> Result<Option<usize>, SceneError> {
        const EXPECTED: &str =
            "an integer 1..=100000 (poor Newton steps before second-order corrections) or \"never\"";
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Integer(k)) if (1..=100_000).contains(k) => Ok(Some(*k as usize)),
            Some(toml::Value::String(s)) if s == "never" => {
                Ok(Some(crate::solver::CORRECTIONS_NEVER))
            }
            Some(v) => Err(self.invalid(key, v, EXPECTED)),
        }
    }

    fn boolean(&mut self, key: &str) -> Result<Option<bool>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Boolean(b)) => Ok(Some(*b)),
            Some(v) => Err(self.invalid(key, v, "true or false")),
        }
    }

    fn string(&mut self, key: &str, expected: &str) -> Result<Option<String>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.invalid(key, v, expected)),
        }
    }

    fn unknown_keys(&self) -> Result<(), SceneError> {
        fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    toml::Value::Table(sub) => walk(&key, sub, out),
                    _ => out.push(key),
                }
            }
        }
        let mut keys = Vec::new();
        walk("", self.table, &mut keys);
        for k in keys {
            if !KNOWN.contains(&k.as_str()) {
                return Err(SceneError::UnknownKey {
                    file: self.file.to_string(),
                    key: k,
                    known: KNOWN.join(", "),
                });
            }
        }
        Ok(())
    }
}

/// Apply `KEY=VALUE` overrides (VALUE is TOML; a bare word is taken as a string).
pub fn apply_overrides(
    file: &str,
    table: &mut toml::Table,
    sets: &[String],
) -> Result<(), SceneError> {
    for arg in sets {
        let bad = || SceneError::BadOverride { file: file.to_string(), arg: arg.clone() };
        let (key, raw) = arg.split_once('=').ok_or_else(bad)?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
            return Err(bad());
        }
        let value = match format!("v = {raw}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").ok_or_else(bad)?,
            Err(_) => toml::Value::String(raw.trim().to_string()),
        };
        let parts: Vec<&str> = key.split('.').collect();
        let mut t = &mut *table;
        for part in &parts[..parts.len() - 1] {
            let entry =
                t.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(sub) => sub,
                _ => return Err(bad()),
            };
        }
        t.insert(parts[parts.len() - 1].to_string(), value);
    }
    Ok(())
}

/// Keys of the Voronoi builder only.
const VORONOI_KEYS: &[&str] = &[
    "foam.n_bubbles",
    "foam.seed",
    "foam.points",
    "foam.min_distance",
    "foam.area_distribution",
    "foam.sigma",
    "foam.ratio",
    "foam.fraction",
];

/// An error if `key` is present (it does not belong with the rest of the scene).
fn reject(r: &mut Reader<'_>, key: &str, expected: &str) -> Result<(), SceneError> {
    match r.get(key) {
        None => Ok(()),
        Some(v) => Err(r.invalid(key, v, expected)),
    }
}

/// The `[foam]` keys of `builder = "voronoi"` and `topology.critical_length`.
fn voronoi_spec(r: &mut Reader<'_>) -> Result<FoamSpec, SceneError> {
    reject(r, "foam.cells", "only with foam.builder = \"hexagonal\"")?;
    let (lo, hi) = VORONOI_BUBBLES;
    let n_bubbles = r
        .int("foam.n_bubbles", "an integer 10..=100000", |k| (lo..=hi).contains(&k))?
        .unwrap_or(1500) as usize;
    let seed = r.int("foam.seed", "a non-negative integer", |s| s >= 0)?.unwrap_or(1) as u64;
    let points_expected = "\"poisson\" or \"hard-core\"";
    let points_name = r.string("foam.points", points_expected)?.unwrap_or_else(|| "poisson".into());
    let min_distance = r.real(
        "foam.min_distance",
        "a fraction of the mean spacing, 0 <= d <= 0.8 (random sequential addition jams near 0.83)",
        |x| (0.0..=0.8).contains(&x),
    )?;
    let points = match points_name.as_str() {
        "poisson" => {
            if let Some(d) = min_distance {
                let v = toml::Value::Float(d);
                return Err(r.invalid(
                    "foam.min_distance",
                    &v,
                    "only with foam.points = \"hard-core\"",
                ));
            }
            PointProcess::Poisson
        }
        "hard-core" => {
            PointProcess::HardCore { min_distance: min_distance.unwrap_or(DEFAULT_MIN_DISTANCE) }
        }
        _ => {
            let v = toml::Value::String(points_name);
            return Err(r.invalid("foam.points", &v, points_expected));
        }
    };
    let dist_expected = "\"cells\", \"lognormal\" or \"bidisperse\"";
    let dist_name =
        r.string("foam.area_distribution", dist_expected)?.unwrap_or_else(|| "cells".into());
    let sigma = r.real("foam.sigma", "a width of ln A, 0 < sigma <= 2", |x| x > 0.0 && x <= 2.0)?;
    let ratio =
        r.real("foam.ratio", "an area ratio 1 <= r <= 100", |x| (1.0..=100.0).contains(&x))?;
    let fraction =
        r.real("foam.fraction", "a number fraction 0 < f < 1", |x| x > 0.0 && x < 1.0)?;
    let stray = |r: &mut Reader<'_>, key: &str, value: Option<Real>, with: &str| match value {
        None => Ok(()),
        Some(x) => Err(r.invalid(key, &toml::Value::Float(x), with)),
    };
    let areas = match dist_name.as_str() {
        "cells" => {
            stray(r, "foam.sigma", sigma, "only with foam.area_distribution = \"lognormal\"")?;
            stray(r, "foam.ratio", ratio, "only with foam.area_distribution = \"bidisperse\"")?;
            stray(
                r,
                "foam.fraction",
                fraction,
                "only with foam.area_distribution = \"bidisperse\"",
            )?;
            AreaDistribution::Cells
        }
        "lognormal" => {
            stray(r, "foam.ratio", ratio, "only with foam.area_distribution = \"bidisperse\"")?;
            stray(
                r,
                "foam.fraction",
                fraction,
                "only with foam.area_distribution = \"bidisperse\"",
            )?;
            AreaDistribution::Lognormal { sigma: sigma.unwrap_or(DEFAULT_SIGMA) }
        }
        "bidisperse" => {
            stray(r, "foam.sigma", sigma, "only with foam.area_distribution = \"lognormal\"")?;
            AreaDistribution::Bidisperse {
                ratio: ratio.unwrap_or(DEFAULT_RATIO),
                fraction: fraction.unwrap_or(DEFAULT_FRACTION),
            }
        }
        _ => {
            let v = toml::Value::String(dist_name);
            return Err(r.invalid("foam.area_distribution", &v, dist_expected));
        }
    };
    let critical_length = r
        .real(
            "topology.critical_length",
            "a length 0 < L_c < 0.1 (units of the bubble size)",
            |x| x > 0.0 && x < 0.1,
        )?
        .unwrap_or(DEFAULT_CRITICAL_LENGTH);
    let disorder = DisorderSpec { n_bubbles, seed, points, areas };
    Ok(FoamSpec::Voronoi { disorder, critical_length })
}

/// Read and validate a scene file with overrides.
pub fn load(path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneError::Io { file: file.clone(), message: e.to_string() })?;
    parse(&file, &text, sets)
}

/// Parse and validate scene text (`file` names it in errors).
pub fn parse(file: &str, text: &str, sets: &[String]) -> Result<Scene, SceneError> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| SceneError::Parse {
        file: file.to_string(),
        message: e.to_string().trim().replace('\n', " "),
    })?;
    apply_overrides(file, &mut table, sets)?;
    let mut r = Reader { file, table: &table, used: BTreeSet::new() };
    r.unknown_keys()?;
    let name = r.string("name", "a string")?.unwrap_or_else(|| {
        Path::new(file).file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned())
    });
    let builder = r
        .string("foam.builder", "\"hexagonal\" or \"voronoi\"")?
        .unwrap_or_else(|| "hexagonal".into());
    let foam = match builder.as_str() {
        "hexagonal" | "hex-cell" | "hex-lattice" => {
            for key in VORONOI_KEYS {
                reject(&mut r, key, "only with foam.builder = \"voronoi\"")?;
            }
            let cells = match r.get("foam.cells") {
                None => [1, 1],
                Some(v) => {
                    let expected = "an array of two integers [m, n], each 1..=1000";
                    let arr = v.as_array().ok_or_else(|| r.invalid("foam.cells", v, expected))?;
                    let ints: Vec<i64> = arr.iter().filter_map(|x| x.as_integer()).collect();
                    if arr.len() != 2
                        || ints.len() != 2
                        || ints.iter().any(|&k| !(1..=1000).contains(&k))
                    {
                        return Err(r.invalid("foam.cells", v, expected));
                    }
                    [ints[0] as u32, ints[1] as u32]
                }
            };
            reject(&mut r, "topology.critical_length", "only with foam.builder = \"voronoi\"")?;
            FoamSpec::Hexagonal { cells }
        }
        "voronoi" => voronoi_spec(&mut r)?,
        _ => {
            return Err(r.invalid(
                "foam.builder",
                &toml::Value::String(builder),
                "\"hexagonal\" or \"voronoi\"",
            ));
        }
    };
    let bubble_area = r.real("foam.bubble_area", "a positive number", |x| x > 0.0)?.unwrap_or(1.0);
    let theta_deg =
        r.real("physics.theta_deg", "a contact angle in degrees, 0 <= theta < 30", |x| {
            (0.0..30.0).contains(&x)
        })?;
    let gamma =
        r.real("physics.gamma", "a PB tension 0.5 <= gamma < 1/sqrt(3) (2 gamma_f = 1)", |g| {
            (0.5..1.0 / (3.0 as Real).sqrt()).contains(&g)
        })?;
    let theta_deg = match (theta_deg, gamma) {
        (Some(t), None) => t,
        (None, Some(g)) => (0.5 / g).acos().to_degrees(),
        (None, None) => 0.0,
        (Some(_), Some(_)) => {
            let v = r.get("physics.gamma").expect("present").clone();
            return Err(r.invalid(
                "physics.gamma",
                &v,
                "either physics.theta_deg or physics.gamma, not both",
            ));
        }
    };
    let dry = r.boolean("physics.dry")?.unwrap_or(false);
    let phi = r.real(
        "physics.phi",
        "a liquid fraction 0 < phi < 1 (for a dry foam set physics.dry = true)",
        |x| x > 0.0 && x < 1.0,
    )?;
    let phi = match (dry, phi) {
        (true, None) => None,
        (false, Some(p)) => Some(p),
        (true, Some(p)) => {
            return Err(r.invalid(
                "physics.phi",
                &toml::Value::Float(p),
                "no liquid fraction with physics.dry = true",
            ));
        }
        (false, None) => {
            return Err(SceneError::Invalid {
                file: file.to_string(),
                key: "physics.phi".into(),
                value: "(missing)".into(),
                expected: "a liquid fraction 0 < phi < 1, or physics.dry = true".into(),
            });
        }
    };
    let amplitude = r
        .real("perturb.amplitude", "a fraction of the shortest edge, 0 <= a < 0.5", |x| {
            (0.0..0.5).contains(&x)
        })?
        .unwrap_or(0.0);
    let alpha_amplitude = r
        .real("perturb.alpha_amplitude", "radians, 0 <= a < 0.5", |x| (0.0..0.5).contains(&x))?
        .unwrap_or(ALPHA_AMPLITUDE_FACTOR * amplitude);
    let seed = r.int("perturb.seed", "a non-negative integer", |s| s >= 0)?.unwrap_or(0) as u64;
    let mut solver = SolverParams::default();
    if let Some(t) = r.tolerance("solver.tolerance")? {
        solver.tolerance = t;
        solver.area_tolerance = 0.1 * t;
    }
    if let Some(t) = r.tolerance("solver.area_tolerance")? {
        solver.area_tolerance = t;
    }
    if let Some(k) = r.max_iterations("solver.max_iterations")? {
        solver.max_iterations = k;
    }
    if let Some(c) = r.boolean("solver.certify")? {
        solver.certify = c;
    }
    let mut sweep_solver = crate::sweep::SweepParams::default().solver;
    if let Some(t) = r.tolerance("sweep.tolerance")? {
        sweep_solver.tolerance = t;
    }
    if let Some(k) = r.max_iterations("sweep.max_iterations")? {
        sweep_solver.max_iterations = k;
    }
    if let Some(k) = r.corrections_after("sweep.corrections_after_poor_steps")? {
        sweep_solver.corrections_after_poor_steps = k;
    }
    let sweep_event_location = match r.string("sweep.event_location", LOCATIONS)?.as_deref() {
        None => crate::sweep::SweepParams::default().event_location,
        Some("secant") => crate::sweep::EventLocation::Secant,
        Some("bisection") => crate::sweep::EventLocation::Bisection,
        Some(other) => {
            let v = toml::Value::String(other.to_string());
            return Err(r.invalid("sweep.event_location", &v, LOCATIONS));
        }
    };
    let expected = format!("an integer 1..={MAX_EVENT_BISECTIONS} (events located to step / 2^k)");
    let sweep_event_bisections = r
        .int("sweep.event_bisections", &expected, |k| (1..=MAX_EVENT_BISECTIONS).contains(&k))?
        .map_or(crate::sweep::SweepParams::default().event_bisections, |k| k as usize);
    let sweep_inexact_steps = r
        .boolean("sweep.inexact_steps")?
        .unwrap_or(crate::sweep::SweepParams::default().inexact_steps);
    let sweep_crossing_stop = r
        .boolean("sweep.crossing_stop")?
        .unwrap_or(crate::sweep::SweepParams::default().crossing_stop);
    // A Voronoi foam relaxes with T1s unless told not to; a hexagonal one has none.
    let topology_default = matches!(foam, FoamSpec::Voronoi { .. });
    let topology = r.boolean("topology.enabled")?.unwrap_or(topology_default);
    let scene = Scene {
        file: file.to_string(),
        name,
        foam,
        bubble_area,
        theta_deg,
        phi,
        perturb: Perturb { amplitude, alpha_amplitude, seed },
        solver,
        sweep_solver,
        sweep_event_location,
        sweep_event_bisections,
        sweep_inexact_steps,
        sweep_crossing_stop,
        topology,
    };
    // A hexagonal foam without topological changes exists only up to phim(theta).
    if let (FoamSpec::Hexagonal { .. }, Some(p), false) = (&scene.foam, scene.phi, scene.topology) {
        let pm = theory::phim(scene.theta());
        if p >= pm {
            return Err(SceneError::Invalid {
                file: file.to_string(),
                key: "physics.phi".into(),
                value: p.to_string(),
                expected: format!(
                    "phi < phim(theta) = {pm:.12} for a hexagonal foam at theta = {} deg without topological changes (its films vanish there)",
                    scene.theta_deg
                ),
            });
        }
    }
    Ok(scene)
}
