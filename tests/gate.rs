//! The correctness gate (`cargo test --release`): one test binary, one module per concern.

mod gate {
    pub mod arc;
    pub mod assembly;
    pub mod common;
    pub mod network;
    pub mod princen;
}
