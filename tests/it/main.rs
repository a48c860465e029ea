//! The integration tests: one module per subject, all in one test binary. Each file of its own
//! under `tests/` would be a crate of its own that cargo compiles, and links with the whole
//! library, its dependencies and their debug info, by itself (ten links instead of one).
//! `tests/no_alloc.rs` stays a binary of its own: its counting `#[global_allocator]` would be
//! every test's allocator here.
//!
//! Run one module's tests with its name as the filter: `cargo test --release --test it cli::`.

mod common;

mod analysis;
mod cli;
mod completions;
mod corrupt_files;
mod json_keys;
mod legacy_recordings;
mod optimize;
mod progress;
mod security;
mod semi_active;
