//! `random:K:SEED` schedules: K changes drawn from a seed, spread evenly
//! over a run.

use rand::{RngExt, SeedableRng};

use super::schedule::{Change, ChangeKind, Schedule};
use super::{ChangingWorld, Current, pt};
use crate::rng::SeededRng;
use crate::world::arm::Obstacle;

/// `count` random changes spread evenly over `steps` steps: on grids
/// alternately a free cell blocked and a blocked cell next to a free one
/// freed (so that it opens a way), on arms an obstacle moved by up to a
/// tenth of the workspace, on graphs a transition sent to a random state.
pub(super) fn random_schedule(
    current: &Current,
    cw: &ChangingWorld,
    count: usize,
    seed: u64,
    steps: u64,
) -> Schedule {
    let mut rng = SeededRng::seed_from_u64(seed);
    let at = |i: usize| steps.saturating_mul(i as u64 + 1) / (count as u64 + 1);
    let mut changes = Vec::with_capacity(count);
    match current {
        Current::Grid { world, blocked } => {
            let (w, h) = (world.width(), world.height());
            let mut blocked = blocked.clone();
            for i in 0..count {
                let free_cells: Vec<usize> = (0..w * h).filter(|&c| !blocked[c]).collect();
                let openings: Vec<usize> = (0..w * h)
                    .filter(|&c| {
                        blocked[c] && {
                            let (x, y) = (c % w, c / w);
                            [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)].iter().any(|&(dx, dy)| {
                                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                                nx >= 0
                                    && ny >= 0
                                    && (nx as usize) < w
                                    && (ny as usize) < h
                                    && !blocked[ny as usize * w + nx as usize]
                            })
                        }
                    })
                    .collect();
                let open = (i % 2 == 1 && !openings.is_empty()) || free_cells.len() < 2;
                let what = if open && !openings.is_empty() {
                    let c = openings[rng.random_range(0..openings.len())];
                    blocked[c] = false;
                    ChangeKind::Cells {
                        block: vec![],
                        free: vec![(c % w, c / w)],
                    }
                } else if free_cells.len() >= 2 {
                    let c = free_cells[rng.random_range(0..free_cells.len())];
                    blocked[c] = true;
                    ChangeKind::Cells {
                        block: vec![(c % w, c / w)],
                        free: vec![],
                    }
                } else {
                    continue;
                };
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what,
                });
            }
        }
        Current::Arm { scene } => {
            let n = scene.obstacles.len();
            let ws = scene.workspace;
            let (sx, sy) = ((ws.max.x - ws.min.x) / 10.0, (ws.max.y - ws.min.y) / 10.0);
            for i in 0..count {
                let what = if n == 0 {
                    let c = [
                        rng.random_range(ws.min.x..=ws.max.x),
                        rng.random_range(ws.min.y..=ws.max.y),
                    ];
                    ChangeKind::AddObstacle(Obstacle::Circle {
                        center: pt(c),
                        radius: sx.min(sy).max(f64::MIN_POSITIVE),
                    })
                } else {
                    ChangeKind::MoveObstacle {
                        obstacle: rng.random_range(0..n),
                        by: [rng.random_range(-sx..=sx), rng.random_range(-sy..=sy)],
                    }
                };
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what,
                });
            }
        }
        Current::Graph => {
            let n = cw.labels.len();
            let a_count = cw.actions.len();
            for i in 0..count {
                let s = rng.random_range(0..n);
                let a = rng.random_range(0..a_count);
                let t = rng.random_range(0..n);
                changes.push(Change {
                    at: at(i),
                    line: 0,
                    what: ChangeKind::Edge {
                        from: cw.labels[s].clone(),
                        action: cw.actions[a].clone(),
                        to: Some(cw.labels[t].clone()),
                        cost: None,
                    },
                });
            }
        }
    }
    Schedule { changes }
}
