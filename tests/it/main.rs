//! The integration tests: one test binary (`cargo test --test it`), one
//! module per suite. See tests/README.md for what each suite proves and how
//! to run one alone (`cargo test --test it <suite>::`).
//!
//! `fuzz_inputs` installs a tracking `#[global_allocator]`; it is the
//! allocator of this whole binary, but it only forwards to the system
//! allocator and records per thread, so the other suites do not see it.

mod common;

mod architecture;
mod arms;
mod boundaries;
mod bounds;
mod changing;
mod changing_resume;
mod checkpoint;
mod cli;
mod compress;
mod different_explorer;
mod episodes;
mod external;
mod fuzz_cli;
mod fuzz_inputs;
mod limits;
mod listing2_oracle;
mod octile;
mod oracle;
mod outputs;
mod paper_graph;
mod portable_kernels;
mod properties;
mod render;
mod resume;
mod rules_oracle;
mod serve;
mod table_equality;
mod threads;
mod user_text;
mod worlds;
