//! Training runs: one driver, [`Session`], for the command line and Python,
//! with the stopping rules, the learning curve, checkpoints and interrupts;
//! checkpoint files ([`checkpoint`]); learning until exact ([`until`]).

pub mod checkpoint;
mod session;
pub mod until;

pub use session::{
    Config, DEFAULT_CHECKPOINT_SECS, DEFAULT_EXPLORER, DEFAULT_RULE, DEFAULT_STEPS, Finished, Interrupted,
    Outcome, ResumeOverrides, Session, Stopped, check_memory, default_consolidation, learner_bytes_for,
    resume_config,
};
