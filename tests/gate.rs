//! The correctness gate (`cargo test --release`): one test binary, one module per concern.

mod gate {
    pub mod arc;
    pub mod assembly;
    pub mod cli;
    pub mod common;
    pub mod disordered;
    pub mod events;
    pub mod interop;
    pub mod merge;
    pub mod network;
    pub mod princen;
    pub mod regression;
    pub mod resume;
}
