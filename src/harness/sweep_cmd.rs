//! `wetfoam sweep SCENE --out DIR`: a liquid-fraction sweep of a scene's foam, one CSV row
//! per step written as it comes (`DIR/sweep.csv`, flushed per row: a killed run keeps what
//! it finished), a progress bar with phi, events and time left.

use super::run;
use super::scene::Scene;
use crate::energy::Tensions;
use crate::math::Real;
use crate::sweep::{self, SweepParams, SweepStop};
use std::path::Path;

/// Run the sweep and write `out_dir/sweep.csv`. Returns how it ended.
pub fn run_sweep(scene: &Scene, params: &SweepParams, out_dir: &Path) -> Result<SweepStop, String> {
    std::fs::create_dir_all(out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    let csv_path = out_dir.join("sweep.csv");
    let mut sc = scene.clone();
    sc.phi = Some(params.phi_start);
    let mut net = run::build(&sc)?;
    let tensions = Tensions::from_theta(sc.theta());
    let mut w =
        csv::Writer::from_path(&csv_path).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let n_steps = ((params.phi_end - params.phi_start) / params.step).round().max(0.0) as u64 + 1;
    let bar = indicatif::ProgressBar::new(n_steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} steps {msg} [{elapsed} < {eta}]",
        )
        .map_err(|e| e.to_string())?,
    );
    let mut write_err: Option<String> = None;
    let stop = sweep::sweep(&mut net, &tensions, params, |row, _| {
        if write_err.is_none() {
            if let Err(e) = w.serialize(row).and_then(|_| w.flush().map_err(csv::Error::from)) {
                write_err = Some(format!("{}: {e}", csv_path.display()));
            }
        }
        bar.set_message(format!(
            "phi {:.4} E/N {:.6} borders {} events {}",
            row.phi,
            row.energy_per_bubble,
            row.n_borders,
            row.merges + row.splits + row.detachments
        ));
        bar.inc(1);
    });
    bar.finish_and_clear();
    if let Some(e) = write_err {
        return Err(e);
    }
    let _: Real = 0.0;
    Ok(stop)
}
