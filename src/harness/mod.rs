//! The harness: closed forms, scenes, runs, report. It uses the core; the core never uses it.
//!
//! * [`theory`]: Princen's closed forms for the hexagonal foam (the only place they live);
//! * [`scene`]: scene files, overrides, validation with precise errors;
//! * [`run`]: build a scene's foam, perturb, solve, check, and summarise as JSON;
//! * [`report`]: regenerate `REPORT.md` ([`wet_report`]: its wet-sweep sections;
//!   [`sweeps_1500`]: the paper-size sweeps of `reference-data/`, [`sweep_statements`]: the
//!   paper's other statements measured along them; [`seed_spread`]: the spread of the
//!   disordered sweeps over independent foams; [`corrections`]: one slow
//!   step of them with and without second-order corrections);
//! * [`sweep_cmd`], [`resume`]: `wetfoam sweep`, its CSV and its resume file;
//!   [`sweep_plot`]: the picture of its curves, and `wetfoam plot`.

pub mod cluster_report;
pub mod corrections;
pub mod princen;
pub mod regress;
pub mod report;
pub mod resume;
pub mod run;
pub mod scene;
pub mod seed_spread;
pub mod svg;
pub mod sweep_cmd;
pub mod sweep_plot;
pub mod sweep_statements;
pub mod sweeps_1500;
pub mod theory;
pub mod wet_report;
