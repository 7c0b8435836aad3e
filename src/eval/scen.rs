//! Moving AI scenarios (`.scen`, read by
//! [`movingai::parse_scen`](crate::world::movingai::parse_scen)) checked
//! against a table: each scenario's written optimal length against the
//! table's distance from its start to its goal.

use crate::distance::Distance;
use crate::error::{Error, Result};
use crate::table::Table;
use crate::world::StateId;
use crate::world::grid::GridWorld;
use crate::world::movingai::Scenario;

/// Relative tolerance [`check_scenarios`] is usually run with.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// Why a scenario did not match.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Mismatch {
    /// The start or goal is a blocked cell of the map.
    Blocked,
    /// The start or goal lies outside the map.
    OutsideMap,
    /// The table knows no distance between them.
    NoDistance,
    /// The table's distance differs from the optimal length.
    Differs,
}

/// A scenario whose optimal length the table did not reproduce.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScenarioFailure {
    /// Line in the `.scen` file.
    pub line: usize,
    /// Start cell `(x, y)`.
    pub start: (usize, usize),
    /// Goal cell `(x, y)`.
    pub goal: (usize, usize),
    /// The file's optimal length.
    pub expected: f64,
    /// The table's distance, if it has one.
    pub found: Option<f64>,
    /// Why it failed.
    pub reason: Mismatch,
}

/// The outcome of [`check_scenarios`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScenarioCheck {
    /// Scenarios checked.
    pub total: usize,
    /// Scenarios whose table distance matched.
    pub matched: usize,
    /// The others, in file order.
    pub failures: Vec<ScenarioFailure>,
}

impl ScenarioCheck {
    /// Whether every scenario matched.
    pub fn all_match(&self) -> bool {
        self.matched == self.total
    }
}

/// Whether a distance matches a scenario's written optimal length: within
/// `rel_tol` relative to the length, or within the file's rounding
/// ([`Scenario::rounding`]), whichever is looser. The rounding matters:
/// arena.map.scen writes 3.41421 for 2 + √2 = 3.4142136, which is 1.04e-6
/// off in relative terms.
pub fn length_matches(distance: f64, scenario: &Scenario, rel_tol: f64) -> bool {
    // The factor absorbs the binary representation of the written decimal.
    let tol = (rel_tol * scenario.optimal).max(scenario.rounding * (1.0 + 1e-9));
    (distance - scenario.optimal).abs() <= tol
}

/// Checks every scenario's optimal length against a table learned (or
/// computed) on `world`; see [`check_scenarios_with`].
///
/// # Errors
/// As [`check_scenarios_with`].
///
/// # Examples
/// ```
/// use asad::{eval::scen, world::{movingai, grid::Moves}};
/// let map = movingai::parse_map("type octile\nheight 2\nwidth 2\nmap\n..\n..\n", "m.map", Moves::Octile).unwrap();
/// let table = asad::baseline::all_pairs_bfs::<f64, _>(&map, u128::MAX).unwrap();
/// let scenarios = movingai::parse_scen("version 1\n0\tm.map\t2\t2\t0\t0\t1\t1\t1.41421\n", "m.scen").unwrap();
/// let check = scen::check_scenarios(&map, &table, &scenarios, "m.scen", scen::DEFAULT_TOLERANCE).unwrap();
/// assert!(check.all_match());
/// ```
pub fn check_scenarios<D: Distance>(
    world: &GridWorld,
    table: &Table<D>,
    scenarios: &[Scenario],
    file: &str,
    rel_tol: f64,
) -> Result<ScenarioCheck> {
    check_scenarios_with(world, scenarios, file, rel_tol, |from, to| {
        table.distance(from, to).map(Distance::to_f64)
    })
}

/// Checks every scenario's optimal length against `distance(start, goal)`,
/// which gives a table's distance between two states (`None` or infinity
/// when it has none). A scenario whose start is its goal matches a length of
/// 0 (tables hold the shortest cycle there, not 0). Matching is
/// [`length_matches`] with `rel_tol`.
///
/// # Errors
/// [`Error::Parse`] naming `file` and the scenario's line when a scenario
/// was made for a map of another size than `world`.
pub fn check_scenarios_with<F>(
    world: &GridWorld,
    scenarios: &[Scenario],
    file: &str,
    rel_tol: f64,
    mut distance: F,
) -> Result<ScenarioCheck>
where
    F: FnMut(StateId, StateId) -> Option<f64>,
{
    let mut check = ScenarioCheck {
        total: scenarios.len(),
        matched: 0,
        failures: Vec::new(),
    };
    for sc in scenarios {
        if (sc.width, sc.height) != (world.width(), world.height()) {
            return Err(Error::Parse {
                file: file.to_string(),
                line: sc.line,
                message: format!(
                    "the scenario is for a {}x{} map ({}), but the world is {}x{}",
                    sc.width,
                    sc.height,
                    sc.map,
                    world.width(),
                    world.height()
                ),
            });
        }
        let fail = |found, reason| ScenarioFailure {
            line: sc.line,
            start: sc.start,
            goal: sc.goal,
            expected: sc.optimal,
            found,
            reason,
        };
        let (Some(from), Some(to)) = (
            world.state_at(sc.start.0, sc.start.1),
            world.state_at(sc.goal.0, sc.goal.1),
        ) else {
            let outside = |(x, y): (usize, usize)| x >= world.width() || y >= world.height();
            let reason = if outside(sc.start) || outside(sc.goal) {
                Mismatch::OutsideMap
            } else {
                Mismatch::Blocked
            };
            check.failures.push(fail(None, reason));
            continue;
        };
        let found = if from == to {
            Some(0.0)
        } else {
            distance(from, to).filter(|d| d.is_finite())
        };
        match found {
            None => check.failures.push(fail(None, Mismatch::NoDistance)),
            Some(d) if length_matches(d, sc, rel_tol) => check.matched += 1,
            Some(d) => check.failures.push(fail(Some(d), Mismatch::Differs)),
        }
    }
    Ok(check)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::grid::Moves;
    use crate::world::movingai::{parse_map, parse_scen};

    const TINY: &str = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\nSG.W\n";

    #[test]
    fn checks_count_matches_and_say_why_others_fail() {
        let g = parse_map(TINY, "t.map", Moves::Octile).unwrap();
        let scen = "version 1\n\
            0\tt.map\t4\t3\t0\t0\t0\t1\t1\n\
            0\tt.map\t4\t3\t0\t0\t0\t1\t2\n\
            0\tt.map\t4\t3\t1\t0\t0\t1\t1\n\
            0\tt.map\t4\t3\t0\t0\t3\t1\t4\n\
            0\tt.map\t4\t3\t2\t0\t2\t0\t0\n";
        let scens = parse_scen(scen, "t.scen").unwrap();
        // A stand-in table: only (0,0) -> (0,1) is known, at distance 1.
        let (a, b) = (g.state_at(0, 0).unwrap(), g.state_at(0, 1).unwrap());
        let check = check_scenarios_with(&g, &scens, "t.scen", DEFAULT_TOLERANCE, |f, t| {
            ((f, t) == (a, b)).then_some(1.0)
        })
        .unwrap();
        assert_eq!((check.total, check.matched), (5, 2));
        let reasons: Vec<_> = check.failures.iter().map(|f| (f.line, f.reason)).collect();
        assert_eq!(
            reasons,
            [
                (3, Mismatch::Differs),
                (4, Mismatch::Blocked),
                (5, Mismatch::NoDistance)
            ]
        );
        let wrong = parse_scen("version 1\n0\tx.map\t5\t3\t0\t0\t0\t1\t1\n", "x.scen").unwrap();
        let err = check_scenarios_with(&g, &wrong, "x.scen", 1e-6, |_, _| None).unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.scen:2: the scenario is for a 5x3 map (x.map), but the world is 4x3"
        );
    }

    #[test]
    fn scenarios_off_the_map_are_told_from_blocked_ones() {
        let g = parse_map(TINY, "t.map", Moves::Octile).unwrap();
        let scen = "version 1\n0\tt.map\t4\t3\t4\t0\t0\t0\t1\n0\tt.map\t4\t3\t0\t0\t0\t3\t1\n0\tt.map\t4\t3\t0\t0\t1\t0\t1\n";
        let scens = parse_scen(scen, "t.scen").unwrap();
        let check = check_scenarios_with(&g, &scens, "t.scen", DEFAULT_TOLERANCE, |_, _| None).unwrap();
        let reasons: Vec<_> = check.failures.iter().map(|f| (f.line, f.reason)).collect();
        assert_eq!(
            reasons,
            [
                (2, Mismatch::OutsideMap),
                (3, Mismatch::OutsideMap),
                (4, Mismatch::Blocked)
            ]
        );
    }

    #[test]
    fn written_lengths_match_within_their_rounding() {
        let sc = |len: &str| {
            parse_scen(&format!("version 1\n0\tm\t1\t1\t0\t0\t0\t0\t{len}\n"), "s").unwrap()[0].clone()
        };
        let two_plus_root2 = 2.0 + std::f64::consts::SQRT_2;
        assert!(length_matches(two_plus_root2, &sc("3.41421"), 1e-6));
        assert!(length_matches(two_plus_root2, &sc("3.4142136"), 1e-6));
        assert!(!length_matches(two_plus_root2, &sc("3.41422"), 1e-6));
        assert!(length_matches(two_plus_root2, &sc("3.4142"), 1e-6));
        assert!(!length_matches(two_plus_root2, &sc("3.4143"), 1e-6));
        // Short integers are exact; six significant digits are rounded.
        assert!(length_matches(3.0, &sc("3"), 1e-6));
        assert!(!length_matches(3.1, &sc("3"), 1e-6));
        assert_eq!(sc("123457").rounding, 0.5);
        assert_eq!(sc("1.23457e+06").rounding, 5.0);
        assert!(length_matches(123_456.7, &sc("123457"), 1e-6));
        // Long lengths: the relative tolerance is the looser one.
        assert!(length_matches(1_000_000.5, &sc("1000000.0"), 1e-6));
    }
}
