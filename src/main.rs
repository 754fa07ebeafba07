//! The `wetfoam` command line: `run`, `report`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use wetfoam::harness::{report, run, scene};

#[derive(Parser)]
#[command(
    name = "wetfoam",
    version,
    about = "Ideal 2D wet foams with a finite contact angle: solver and validation suite"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scene and print its summary.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key: KEY=VALUE (VALUE in TOML), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Regenerate REPORT.md and its figures.
    Report {
        /// Output file.
        #[arg(long, default_value = "REPORT.md")]
        out: PathBuf,
    },
}

/// Exit status: the state is converged and valid.
const EXIT_OK: u8 = 0;
/// Exit status: bad input.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit status: the solve failed or the state is invalid.
const EXIT_FAILED: u8 = 3;

fn main() -> ExitCode {
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, sets, json } => {
            let sc = match scene::load(&scene, &sets) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            let out = match run::run(&sc) {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: {}: {e}", sc.file);
                    return ExitCode::from(EXIT_FAILED);
                }
            };
            let s = &out.summary;
            if json {
                println!("{}", serde_json::to_string(s).expect("summary serialises"));
            } else {
                println!(
                    "{}: {} bubbles, theta = {} deg, phi = {:.6}\n  energy per bubble {:.15}\n  osmotic pressure {:.6e}\n  converged {} (iterations {}, force residual {:.2e}, area error {:.2e}), valid {}, certified minimum {}\n  {:.3} ms",
                    s.scene, s.n_bubbles, s.theta_deg, s.phi, s.energy_per_bubble, s.osmotic_pressure,
                    s.converged, s.iterations, s.max_force_residual, s.max_area_error, s.valid,
                    s.certified_minimum, 1e3 * s.wall_time_s
                );
            }
            if !s.converged || !s.valid {
                eprintln!(
                    "error: {}: solve {} (termination {}, force residual {:.3e}, area error {:.3e}){}",
                    sc.file,
                    if s.converged { "converged but the state is invalid" } else { "did not converge" },
                    s.termination,
                    s.max_force_residual,
                    s.max_area_error,
                    if s.defects.is_empty() { String::new() } else { format!("; defects: {}", s.defects.join("; ")) }
                );
                return ExitCode::from(EXIT_FAILED);
            }
            ExitCode::from(EXIT_OK)
        }
        Command::Report { out } => match report::generate(&out) {
            Ok(()) => ExitCode::from(EXIT_OK),
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_FAILED)
            }
        },
    }
}
