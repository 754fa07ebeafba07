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
//! [topology]
//! enabled = false           # hexagonal Princen scenes: a topological change is a failure
//! ```

use super::theory;
use crate::math::Real;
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
}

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
    pub topology: bool,
}

impl Scene {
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
    "topology.enabled",
];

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
    let builder = r.string("foam.builder", "\"hexagonal\"")?.unwrap_or_else(|| "hexagonal".into());
    let foam = match builder.as_str() {
        "hexagonal" | "hex-cell" | "hex-lattice" => {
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
            FoamSpec::Hexagonal { cells }
        }
        _ => {
            return Err(r.invalid("foam.builder", &toml::Value::String(builder), "\"hexagonal\""));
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
    if let Some(t) =
        r.real("solver.tolerance", "a relative tolerance 0 < t < 1", |x| x > 0.0 && x < 1.0)?
    {
        solver.tolerance = t;
        solver.area_tolerance = 0.1 * t;
    }
    if let Some(t) =
        r.real("solver.area_tolerance", "a relative tolerance 0 < t < 1", |x| x > 0.0 && x < 1.0)?
    {
        solver.area_tolerance = t;
    }
    if let Some(k) =
        r.int("solver.max_iterations", "an integer 1..=100000", |k| (1..=100_000).contains(&k))?
    {
        solver.max_iterations = k as usize;
    }
    if let Some(c) = r.boolean("solver.certify")? {
        solver.certify = c;
    }
    let topology = r.boolean("topology.enabled")?.unwrap_or(false);
    let scene = Scene {
        file: file.to_string(),
        name,
        foam,
        bubble_area,
        theta_deg,
        phi,
        perturb: Perturb { amplitude, alpha_amplitude, seed },
        solver,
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
