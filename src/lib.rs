//! # asad — model-free all-source-all-destination learning
//!
//! An agent that knows only its actions explores an unknown deterministic
//! world. Per state it remembers the time since its last visit and the last
//! action it took there. On arriving anywhere it updates, for every earlier
//! state, the shortest time and best action to reach where it is now. After
//! exploring once it reaches any goal from any state by table look-up.
//!
//! This crate implements Knudsen, Hendseth, Tufte and Sandvig, *Model-Free
//! All-Source-All-Destination Learning as a Model for Biological Reactive
//! Control*:
//!
//! - [`learn::Rule::Paper`]: the paper's update rule, bit for bit.
//! - [`learn::Rule::Bellman`]: the paper's rule plus a one-step Bellman
//!   backup, which makes the table converge to the exact all-pairs solution.
//! - [`baseline`]: BFS/Dijkstra all-pairs (ground truth) and Floyd–Warshall
//!   with path reconstruction, as in the paper's Listing 1.
//! - [`exploit`]: reactive control: the next action toward a goal, or a whole
//!   path, read from the table.
//! - [`train`]: training runs as the command line and Python run them
//!   ([`train::Session`]: stopping rules, learning curves, checkpoints,
//!   resumption), with the defaults both share.
//!
//! The modules sit on floors and import only from lower ones
//! (docs/architecture.md): ids and distance types, worlds, the table,
//! baselines and reactive control, learners and evaluation, files and
//! pictures, training runs.
//!
//! # Examples
//! ```
//! use asad::{learn::{self, ExplorerKind, Learner, Rule}, world, SeededRng};
//! use rand::SeedableRng;
//!
//! let w = world::load("paper-graph").unwrap().world;
//! let mut learner = Learner::<u16>::new(Rule::Bellman, w.action_count());
//! let mut rng = SeededRng::seed_from_u64(1);
//! learn::run(&*w, &mut learner, &mut *ExplorerKind::Random.build(), &mut rng, 2_000, |_| {}).unwrap();
//!
//! let (c, e) = (w.state_by_label("C").unwrap(), w.state_by_label("E").unwrap());
//! let path = asad::exploit::walk(&*w, learner.table(), c, e).unwrap();
//! assert_eq!(path.cost, 1.0); // C --2--> E, as in the paper's Table 4
//! ```

#[macro_use]
mod names;
#[macro_use]
pub mod simd;

pub mod atomic_file;
pub mod baseline;
pub mod compress;
pub mod distance;
pub mod error;
pub mod eval;
pub mod exploit;
pub mod export;
pub mod ids;
pub mod input;
pub mod learn;
pub mod memory;
pub mod path;
pub mod persist;
pub mod render;
pub mod rng;
pub mod table;
pub mod threads;
pub mod train;
pub mod world;

pub use distance::{Distance, DistanceKind};
pub use error::{Error, Holding, Result};
pub use rng::SeededRng;
pub use table::Table;
pub use world::{Model, World};
