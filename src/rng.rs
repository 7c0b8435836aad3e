//! The random number generator behind every random choice.

/// The random number generator behind every random choice: seeded
/// explicitly, so that a seed reproduces a run on every platform.
pub type SeededRng = rand_pcg::Pcg64;
