//! Reading and writing states (DESIGN.md section 11, issue 6).
//!
//! * [`state`]: a state (topology, positions, half-angles, box, targets, physics, provenance)
//!   as versioned JSON, [`state::save`] / [`state::load`], exact to the last bit;
//! * [`fe`]: a state as a Surface Evolver 2.70 datafile (string model on the torus, exact
//!   circular arcs, bubbles as area-constrained bodies), [`fe::to_fe`] / [`fe::write`].
//!
//! Every file is written atomically by [`write_atomic`]: the bytes go to a temporary file in
//! the destination's directory, are flushed to disk, and the temporary file is renamed over
//! the destination, so a reader (or a run killed half-way) sees either the old file or the
//! complete new one, never a torn one.

pub mod fe;
pub mod state;

use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically: temporary file in the same directory (a rename is
/// atomic only within one file system), `fsync`, then rename over `path`. On error the
/// temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `dir/.name.tmp.PID` beside `path`: hidden, and unique per process so that two processes
/// writing the same destination do not share a temporary file.
fn temporary_path(path: &Path) -> PathBuf {
    let name = path.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = format!(".{name}.tmp.{}", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}
