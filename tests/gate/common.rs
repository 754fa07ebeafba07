//! Shared helpers of the gate.

use std::path::PathBuf;
use wetfoam::harness::{run, scene};

/// Path of a scene under `validation/scenes/`.
pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/scenes").join(name)
}

/// Load a scene with overrides, panicking with the scene error (a test bug).
pub fn load(name: &str, sets: &[&str]) -> scene::Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    scene::load(&scene_path(name), &sets).unwrap_or_else(|e| panic!("{e}"))
}

/// Run a scene with overrides.
pub fn run_scene(name: &str, sets: &[&str]) -> run::RunOutcome {
    faer::set_global_parallelism(faer::Par::Seq);
    let sc = load(name, sets);
    run::run(&sc).unwrap_or_else(|e| panic!("{e}"))
}
