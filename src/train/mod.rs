//! Training runs: one driver, [`Session`], for the command line and Python,
//! with the stopping rules, the learning curve, checkpoints and interrupts;
//! its [`Config`] and the defaults both share; checkpoint files
//! ([`checkpoint`]); learning until exact ([`until`]).
//!
//! This is the floor above [`crate::learn`], [`crate::eval`] and
//! [`crate::persist`]: it uses all three, and none of them uses it.

pub mod changing;
pub mod checkpoint;
mod config;
mod outcome;
mod outputs;
mod session;
pub mod until;

pub use config::{
    Config, DEFAULT_CHECKPOINT_SECS, DEFAULT_EXPLORER, DEFAULT_RULE, DEFAULT_SEED, DEFAULT_STEPS,
    ResumeOverrides, check_memory, default_consolidation, learner_bytes_for, resume_config,
};
pub use outcome::{Finished, Interrupted, Outcome, Phase, Stopped, Unsaved};
pub use outputs::{rescue, rescue_paths};
pub use session::Session;
