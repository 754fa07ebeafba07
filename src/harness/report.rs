//! Regenerate `REPORT.md`.
use std::path::Path;
pub fn generate(_out: &Path) -> Result<(), String> {
    Err("not yet".into())
}
