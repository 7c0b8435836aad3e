//! Moving AI benchmark maps (`.map`) and scenarios (`.scen`), from
//! Sturtevant's grid-based path-finding benchmarks.
//!
//! # `.map` files
//!
//! ```text
//! type octile
//! height 4
//! width 5
//! map
//! @@@@@
//! @..T@
//! @.G.@
//! @@@@@
//! ```
//!
//! A header of `type octile`, `height H` and `width W` lines (in any order,
//! each once), then the line `map`, then `H` rows of exactly `W` cells. `.`, `G` and `S`
//! are passable; `@`, `O`, `T` and `W` are blocked. Trailing white space
//! (a Windows `\r` included) is ignored, and so are blank lines after the last
//! row. The map becomes a [`GridWorld`] whose states are the passable cells,
//! labelled `x,y` with `x` the column and `y` the row, both from 0 at the top
//! left, as in the scenario files.
//!
//! A map loads with one of two move sets ([`Moves`]), chosen by the spec:
//! `PATH.map` or `PATH.map:8` gives 8-connected octile moves (diagonals take
//! √2 and may not cut corners), `PATH.map:4` gives 4-connected unit moves.
//!
//! # `.scen` files
//!
//! ```text
//! version 1
//! 0  maps/dao/arena.map  49  49  1  11  1  12  1
//! 0  maps/dao/arena.map  49  49  1  13  4  12  3.41421
//! ```
//!
//! A `version 1` line, then one scenario per line, tab-separated: bucket, map
//! name, map width, map height, start x, start y, goal x, goal y, optimal
//! length (8-connected, no corner cutting). (Shown here with spaces; a line
//! without tabs is split at white space.) [`parse_scen`] reads them;
//! [`crate::eval::scen`] compares each optimal length with a table's
//! distance.

use std::borrow::Cow;

use super::World;
use super::grid::{GridWorld, Moves};
use crate::error::{Error, Result};

/// Parses a `.map` file (see the [module docs](self)). `file` names it in
/// error messages.
///
/// # Errors
/// [`Error::Parse`] naming the line of a malformed or repeated header line, a row of the
/// wrong width, an unknown cell character (with its column), missing rows or
/// text after the last row; [`Error::InvalidWorld`] when no cell is passable.
///
/// # Examples
/// ```
/// use asad::world::{World, movingai, grid::Moves};
/// let map = "type octile\nheight 2\nwidth 3\nmap\n..@\n.T.\n";
/// let g = movingai::parse_map(map, "tiny.map", Moves::Octile).unwrap();
/// assert_eq!(g.free_count(), 4);
/// assert!(!g.is_free(2, 0));
/// let err = movingai::parse_map("type octile\nheight 1\nwidth 3\nmap\n.x.\n", "bad.map", Moves::Four);
/// assert_eq!(
///     err.unwrap_err().to_string(),
///     "bad.map:5: unexpected 'x' in column 2: expected '.', 'G' or 'S' (passable) or '@', 'O', 'T' or 'W' (blocked)"
/// );
/// ```
pub fn parse_map(text: &str, file: &str, moves: Moves) -> Result<GridWorld> {
    let err = |(line, message): LineError| Error::Parse {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
    let header = read_header(&mut lines).map_err(err)?;
    // Each cell takes a character of the text: a header announcing more
    // cells than that is refused by read_rows, without allocating for them
    // first.
    let blocked = read_rows(&mut lines, &header, header.cells.min(text.len())).map_err(err)?;
    GridWorld::new(file, header.width, header.height, &blocked, moves, false)
}

/// A parse error: the line (from 1) and the message.
type LineError = (usize, String);

/// What a `.map` header announces.
struct Header {
    width: usize,
    height: usize,
    /// `width · height`, at most [`MAX_CELLS`](super::grid::MAX_CELLS).
    cells: usize,
    /// The line of `map`, the last of the header.
    map_line: usize,
}

/// Reads the header lines of a `.map` file up to and including `map`.
fn read_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> std::result::Result<Header, LineError> {
    // Each field with the line that gave it: a second line for a field is
    // refused rather than letting the later one win unseen.
    let (mut height, mut width, mut typed) = (None, None, None);
    let mut last_line = 0;
    let again = |n: usize, field: &str, first: usize| {
        (
            n,
            format!("the header gives '{field}' a second time (first on line {first})"),
        )
    };
    loop {
        let Some((n, line)) = lines.next() else {
            return Err((
                last_line + 1,
                "the file ends before the 'map' line that starts the rows".into(),
            ));
        };
        last_line = n;
        let mut words = line.split_whitespace();
        match (words.next(), words.next(), words.next()) {
            (None, _, _) => continue,
            (Some("map"), None, _) => break,
            (Some("type"), Some(t), None) => {
                if let Some(first) = typed {
                    return Err(again(n, "type octile", first));
                }
                if t != "octile" {
                    return Err((
                        n,
                        format!("map type '{t}' is not supported: expected 'type octile'"),
                    ));
                }
                typed = Some(n);
            }
            (Some(key @ ("height" | "width")), Some(v), None) => {
                let (field, slot) = if key == "height" {
                    ("height H", &mut height)
                } else {
                    ("width W", &mut width)
                };
                if let Some((_, first)) = *slot {
                    return Err(again(n, field, first));
                }
                let v = v
                    .parse::<usize>()
                    .ok()
                    .filter(|&v| v > 0)
                    .ok_or_else(|| (n, format!("{key} '{v}' is not a positive integer")))?;
                *slot = Some((v, n));
            }
            _ => {
                return Err((
                    n,
                    format!(
                        "expected a header line 'type octile', 'height H', 'width W' or 'map', found '{line}'"
                    ),
                ));
            }
        }
    }
    let map_line = last_line;
    let missing = |what: &str| (map_line, format!("the header before 'map' gives no {what}"));
    if typed.is_none() {
        return Err(missing("'type octile'"));
    }
    let (height, _) = height.ok_or_else(|| missing("'height H'"))?;
    let (width, _) = width.ok_or_else(|| missing("'width W'"))?;
    let cells = width
        .checked_mul(height)
        .filter(|&c| c <= super::grid::MAX_CELLS)
        .ok_or_else(|| {
            (
                map_line,
                format!(
                    "a {width}x{height} map has more than {} cells",
                    super::grid::MAX_CELLS
                ),
            )
        })?;
    Ok(Header {
        width,
        height,
        cells,
        map_line,
    })
}

/// Reads the rows a `.map` header announced, and checks that nothing but
/// blank lines follows them: whether each cell is blocked, row by row.
/// `capacity` is what to reserve for the cells.
fn read_rows<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    header: &Header,
    capacity: usize,
) -> std::result::Result<Vec<bool>, LineError> {
    let (width, height) = (header.width, header.height);
    let mut last_line = header.map_line;
    let mut blocked = Vec::with_capacity(capacity);
    for row in 0..height {
        let Some((n, line)) = lines.next() else {
            return Err((
                last_line + 1,
                format!("the file ends after {row} of {height} map rows"),
            ));
        };
        last_line = n;
        let found = line.chars().count();
        if found != width {
            return Err((
                n,
                format!("map row {row} has {found} cells, expected width {width}"),
            ));
        }
        for (col, c) in line.chars().enumerate() {
            blocked.push(match c {
                '.' | 'G' | 'S' => false,
                '@' | 'O' | 'T' | 'W' => true,
                _ => {
                    return Err((
                        n,
                        format!(
                            "unexpected '{c}' in column {}: expected '.', 'G' or 'S' (passable) or '@', 'O', 'T' or 'W' (blocked)",
                            col + 1
                        ),
                    ));
                }
            });
        }
    }
    if let Some((n, _)) = lines.find(|(_, l)| !l.is_empty()) {
        return Err((
            n,
            format!("text after the {height} map rows the header announced"),
        ));
    }
    Ok(blocked)
}

/// One line of a `.scen` file.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Scenario {
    /// Line in the file, from 1.
    pub line: usize,
    /// Difficulty bucket.
    pub bucket: u32,
    /// Map name as written.
    pub map: String,
    /// Map width the scenario was made for.
    pub width: usize,
    /// Map height the scenario was made for.
    pub height: usize,
    /// Start cell `(x, y)`.
    pub start: (usize, usize),
    /// Goal cell `(x, y)`.
    pub goal: (usize, usize),
    /// Optimal path length as written.
    pub optimal: f64,
    /// How far the true length may be from `optimal` because the file
    /// rounded it: half a unit in the last written digit when the written
    /// length has a fraction or at least six significant digits (Moving AI
    /// writes six, e.g. 3.41421 for 2 + √2), else 0 (a short integer is
    /// exact).
    pub rounding: f64,
}

/// Parses a `.scen` file (see the [module docs](self)).
///
/// # Errors
/// [`Error::Parse`] naming the line: a missing or unknown version line, a
/// line without nine fields, or a field that is not a number.
///
/// # Examples
/// ```
/// let s = asad::world::movingai::parse_scen("version 1\n0\tm.map\t49\t49\t1\t13\t4\t12\t3.41421\n", "m.scen").unwrap();
/// assert_eq!((s[0].start, s[0].goal, s[0].rounding), ((1, 13), (4, 12), 5e-6));
/// ```
pub fn parse_scen(text: &str, file: &str) -> Result<Vec<Scenario>> {
    let err = |line: usize, message: String| Error::Parse {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
    let first = lines.find(|(_, l)| !l.is_empty());
    match first {
        Some((_, l))
            if matches!(
                l.split_whitespace().collect::<Vec<_>>()[..],
                ["version", "1" | "1.0"]
            ) => {}
        Some((n, l)) => {
            return Err(err(
                n,
                format!("expected the line 'version 1' first, found '{l}'"),
            ));
        }
        None => {
            return Err(err(
                1,
                "empty file: expected 'version 1' and scenario lines".into(),
            ));
        }
    }
    let mut out = Vec::new();
    for (n, line) in lines {
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = if line.contains('\t') {
            line.split('\t').map(str::trim).collect()
        } else {
            line.split_whitespace().collect()
        };
        if fields.len() != 9 {
            return Err(err(
                n,
                format!(
                    "expected 9 tab-separated fields (bucket, map, width, height, start x, start y, goal x, goal y, optimal length), found {}",
                    fields.len()
                ),
            ));
        }
        let int = |i: usize, what: &str| -> Result<usize> {
            fields[i]
                .parse::<usize>()
                .map_err(|_| err(n, format!("{what} '{}' is not a non-negative integer", fields[i])))
        };
        let optimal = fields[8]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                err(
                    n,
                    format!("optimal length '{}' is not a non-negative number", fields[8]),
                )
            })?;
        let rounding = written_rounding(fields[8]);
        out.push(Scenario {
            line: n,
            bucket: int(0, "bucket")? as u32,
            map: fields[1].to_string(),
            width: int(2, "map width")?,
            height: int(3, "map height")?,
            start: (int(4, "start x")?, int(5, "start y")?),
            goal: (int(6, "goal x")?, int(7, "goal y")?),
            optimal,
            rounding,
        });
    }
    Ok(out)
}

/// See [`Scenario::rounding`]; `written` is a valid number.
fn written_rounding(written: &str) -> f64 {
    let (mantissa, exp) = match written.split_once(['e', 'E']) {
        Some((m, e)) => (m, e.parse::<i32>().unwrap_or(0)),
        None => (written, 0),
    };
    let frac = mantissa.split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    let significant = mantissa
        .chars()
        .filter(char::is_ascii_digit)
        .skip_while(|&c| c == '0')
        .count();
    if frac > 0 || significant >= 6 {
        0.5 * 10f64.powi(exp - frac)
    } else {
        0.0
    }
}

/// Labels of a scenario's start and goal in `world`, for messages.
pub fn scenario_labels<'a>(world: &'a GridWorld, sc: &Scenario) -> (Cow<'a, str>, Cow<'a, str>) {
    let label = |(x, y): (usize, usize)| match world.state_at(x, y) {
        Some(s) => world.state_label(s),
        None => Cow::Owned(format!("{x},{y} (blocked)")),
    };
    (label(sc.start), label(sc.goal))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = "type octile\nheight 3\nwidth 4\nmap\n.@..\n..T.\nSG.W\n";

    #[test]
    fn parses_cells_and_header() {
        let g = parse_map(TINY, "t.map", Moves::Four).unwrap();
        assert_eq!((g.width(), g.height(), g.free_count()), (4, 3, 9));
        let free: String = (0..3)
            .map(|y| {
                (0..4)
                    .map(|x| if g.is_free(x, y) { '.' } else { '#' })
                    .collect::<String>()
                    + "/"
            })
            .collect();
        assert_eq!(free, ".#../..#./...#/");
        // Header lines in another order, CRLF line ends and trailing blank lines.
        let crlf = "height 1\r\nwidth 2\r\ntype octile\r\nmap\r\n.@\r\n\r\n";
        let g = parse_map(crlf, "c.map", Moves::Octile).unwrap();
        assert_eq!(g.free_count(), 1);
    }

    #[test]
    fn malformed_maps_name_the_line() {
        let cases = [
            (
                "type octile\nheight 3\nwidth 4\nmap\n....\n...\n....\n",
                "m.map:6: map row 1 has 3 cells, expected width 4",
            ),
            (
                "type octile\nheight 3\nwidth 4\nmap\n....\n",
                "m.map:6: the file ends after 1 of 3 map rows",
            ),
            (
                "type octile\nheight 1\nwidth 1\nmap\n.\n.\n",
                "m.map:6: text after the 1 map rows the header announced",
            ),
            (
                "type octile\nheight x\nwidth 4\nmap\n",
                "m.map:2: height 'x' is not a positive integer",
            ),
            (
                "type grid\n",
                "m.map:1: map type 'grid' is not supported: expected 'type octile'",
            ),
            (
                "type octile\nheight 1\n\nmap\n.\n",
                "m.map:4: the header before 'map' gives no 'width W'",
            ),
            (
                "type octile\nheight 1\nwidth 1\n",
                "m.map:4: the file ends before the 'map' line that starts the rows",
            ),
            (
                "type octile\nheight 2\nwidth 1\nheight 1\nmap\n.\n",
                "m.map:4: the header gives 'height H' a second time (first on line 2)",
            ),
            (
                "width 1\ntype octile\nheight 1\n\nwidth 1\nmap\n.\n",
                "m.map:5: the header gives 'width W' a second time (first on line 1)",
            ),
            (
                "type octile\nheight 1\ntype octile\nwidth 1\nmap\n.\n",
                "m.map:3: the header gives 'type octile' a second time (first on line 1)",
            ),
            (
                "type octile\nlength 1\n",
                "m.map:2: expected a header line 'type octile', 'height H', 'width W' or 'map', found 'length 1'",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(
                parse_map(text, "m.map", Moves::Four).unwrap_err().to_string(),
                want
            );
        }
        let err = parse_map("type octile\nheight 1\nwidth 2\nmap\n@T\n", "m.map", Moves::Four).unwrap_err();
        assert_eq!(
            err.to_string(),
            "m.map: every cell is blocked: a world needs at least one free cell"
        );
    }

    #[test]
    fn malformed_scenarios_name_the_line() {
        let cases = [
            (
                "0\tm\t1\t1\t0\t0\t0\t0\t0\n",
                "s.scen:1: expected the line 'version 1' first, found '0\tm\t1\t1\t0\t0\t0\t0\t0'",
            ),
            (
                "version 1\n0\tm\t1\t1\t0\t0\t0\t0\n",
                "s.scen:2: expected 9 tab-separated fields",
            ),
            (
                "version 1\n\n0\tm\t1\t1\t0\t-1\t0\t0\t0\n",
                "s.scen:3: start y '-1' is not a non-negative integer",
            ),
            (
                "version 1\n0\tm\t1\t1\t0\t0\t0\t0\tinf\n",
                "s.scen:2: optimal length 'inf' is not a non-negative number",
            ),
            ("", "s.scen:1: empty file"),
        ];
        for (text, want) in cases {
            let err = parse_scen(text, "s.scen").unwrap_err().to_string();
            assert!(err.starts_with(want), "{err}");
        }
    }
}
