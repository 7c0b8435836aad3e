//! Graph worlds read from a plain-text transition list.
//!
//! # Format
//!
//! One transition per line: `FROM ACTION TO [COST]`, separated by white space.
//! `#` starts a comment that runs to the end of the line; blank lines are
//! ignored. State and action names are any tokens without white space or `#`.
//! `COST` is a positive number and defaults to 1. Every action that appears
//! anywhere must be defined, exactly once, for every state (a state that only
//! appears as a destination included), because the paper's agent may try any
//! action anywhere. Write `S a S` for an action that leaves `S` where it is.
//!
//! ```text
//! # the paper's Figure 1
//! A 1 A
//! A 2 E
//! B 1 A
//! ...
//! ```

use std::borrow::Cow;
use std::collections::HashMap;

use super::{ActionId, CostKind, MAX_ACTIONS, Model, StateId, Step, World};
use crate::error::{Error, Result};
use crate::rng::SeededRng;
use rand::RngExt;

/// A world given as an explicit list of transitions.
#[derive(Clone, Debug)]
pub struct GraphWorld {
    states: Vec<String>,
    actions: Vec<String>,
    state_index: HashMap<String, StateId>,
    /// `next[s * A + a]`
    next: Vec<StateId>,
    /// `cost[s * A + a]`
    cost: Vec<f64>,
    cost_kind: CostKind,
}

impl GraphWorld {
    /// Parses the text format described in the [module docs](self).
    /// `file` names the source in error messages.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line of a malformed or duplicate transition,
    /// [`Error::InvalidWorld`] for a missing transition, an empty world, or more
    /// than [`MAX_ACTIONS`] actions.
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let mut reader = Reader::default();
        for (lineno, raw) in text.lines().enumerate() {
            let line_no = lineno + 1;
            let content = raw.split('#').next().unwrap_or("");
            let tokens: Vec<&str> = content.split_whitespace().collect();
            if tokens.is_empty() {
                continue;
            }
            reader
                .transition(line_no, &tokens)
                .map_err(|message| Error::Parse {
                    file: file.to_string(),
                    line: line_no,
                    message,
                })?;
        }
        let invalid = |message: String| Error::InvalidWorld {
            file: file.to_string(),
            message,
        };
        if reader.states.is_empty() {
            return Err(invalid(
                "no transitions: expected lines of the form 'FROM ACTION TO [COST]'".into(),
            ));
        }
        reader.check_complete().map_err(invalid)?;
        reader.check_cost_span().map_err(|(line, message)| Error::Parse {
            file: file.to_string(),
            line,
            message,
        })?;
        Ok(reader.into_world())
    }

    /// The transitions as `(from, action, to, cost)`, in state then action order.
    pub fn transitions(&self) -> impl Iterator<Item = (StateId, ActionId, StateId, f64)> + '_ {
        let a_count = self.actions.len();
        (0..self.next.len()).map(move |i| ((i / a_count) as StateId, i % a_count, self.next[i], self.cost[i]))
    }
}

/// What [`GraphWorld::parse`] has read so far: state and action names in
/// order of first appearance, and the transitions.
#[derive(Default)]
struct Reader {
    states: Vec<String>,
    state_index: HashMap<String, StateId>,
    actions: Vec<String>,
    action_index: HashMap<String, u32>,
    /// (from, action) -> (to, cost, line)
    edges: HashMap<(StateId, usize), (StateId, f64, usize)>,
}

impl Reader {
    /// Adds the transition on line `line_no`, given as its (at least one)
    /// tokens; the error is the message for that line.
    fn transition(&mut self, line_no: usize, tokens: &[&str]) -> std::result::Result<(), String> {
        if tokens.len() < 3 || tokens.len() > 4 {
            // A Moving AI map under another name (`arena.map.txt`) is read
            // as a graph file, by its name: say what it looks like.
            let map = if tokens == ["type", "octile"] {
                "; this looks like a Moving AI map: asad reads a file as one when its name ends in .map"
            } else {
                ""
            };
            return Err(format!(
                "expected 'FROM ACTION TO [COST]', found {} field{}{map}",
                tokens.len(),
                if tokens.len() == 1 { "" } else { "s" }
            ));
        }
        let cost = match tokens.get(3) {
            None => 1.0,
            Some(t) => match t.parse::<f64>() {
                Ok(c) if c.is_finite() && c > 0.0 => {
                    if t.parse::<u128>().is_ok_and(|whole| c as u128 != whole) {
                        return Err(format!(
                            "cost '{t}' cannot be held exactly: integers above 2^53 = 9007199254740992 are rounded in 64-bit floats"
                        ));
                    }
                    c
                }
                _ => return Err(format!("cost '{t}' is not a positive finite number")),
            },
        };
        let from = intern(&mut self.states, &mut self.state_index, tokens[0]);
        let action = intern(&mut self.actions, &mut self.action_index, tokens[1]) as usize;
        if self.actions.len() > MAX_ACTIONS {
            return Err(format!(
                "more than {MAX_ACTIONS} distinct actions; asad supports at most {MAX_ACTIONS}"
            ));
        }
        let to = intern(&mut self.states, &mut self.state_index, tokens[2]);
        if self.states.len() > u32::MAX as usize - 1 {
            return Err("too many states".into());
        }
        if let Some(&(_, _, first)) = self.edges.get(&(from, action)) {
            return Err(format!(
                "state '{}' already has a transition for action '{}' (line {first}); a world must be deterministic",
                tokens[0], tokens[1]
            ));
        }
        self.edges.insert((from, action), (to, cost, line_no));
        Ok(())
    }

    /// Checks that every state has a transition for every action; the error
    /// names the first missing one.
    fn check_complete(&self) -> std::result::Result<(), String> {
        // Complete before anything is allocated from states × actions: a few
        // lines naming many states and many actions must not allocate their
        // product.
        if self.edges.len() == self.states.len() * self.actions.len() {
            return Ok(());
        }
        for (s, s_name) in self.states.iter().enumerate() {
            for (a, a_name) in self.actions.iter().enumerate() {
                if !self.edges.contains_key(&(s as StateId, a)) {
                    return Err(format!(
                        "state '{s_name}' has no transition for action '{a_name}': every action must be defined in every state (write '{s_name} {a_name} {s_name}' to stay put)"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks that the costs span a range whose path sums stay exact: a
    /// path of up to one step per state must not overflow, and one smallest
    /// step must stay larger than the billionth by which distances are
    /// compared ([`same_distance`](crate::eval::same_distance)), else a
    /// table one step off a shortest path would be called exact. The same
    /// bound, states × largest cost, as the one that chooses the distance
    /// type. The error names the line of the largest cost.
    fn check_cost_span(&self) -> std::result::Result<(), (usize, String)> {
        // (cost, line), ties to the first line: the message does not depend
        // on the map's order.
        let (mut low, mut high) = ((f64::INFINITY, 0), (0.0, 0));
        for &(_, c, line) in self.edges.values() {
            if c < low.0 || (c == low.0 && line < low.1) {
                low = (c, line);
            }
            if c > high.0 || (c == high.0 && line < high.1) {
                high = (c, line);
            }
        }
        let states = self.states.len();
        let longest = states as f64 * high.0;
        if !longest.is_finite() {
            return Err((
                high.1,
                format!(
                    "cost {} is too large: with {states} states a path may sum past the largest 64-bit float ({:e})",
                    cost_text(high.0),
                    f64::MAX
                ),
            ));
        }
        if longest / low.0 < MAX_COST_SPAN {
            return Ok(());
        }
        Err((
            high.1,
            format!(
                "cost {} is too far from cost {} (line {}): with {states} states a path may sum to {longest:e}, where a difference of {} is within the billionth that distances are compared to; states × largest cost / smallest cost must stay under 1e9",
                cost_text(high.0),
                cost_text(low.0),
                low.1,
                cost_text(low.0)
            ),
        ))
    }

    /// The world of a complete list of transitions.
    fn into_world(self) -> GraphWorld {
        let a_count = self.actions.len();
        let mut next = vec![0; self.states.len() * a_count];
        let mut cost = vec![0.0; self.states.len() * a_count];
        for (&(s, a), &(to, c, _)) in &self.edges {
            next[s as usize * a_count + a] = to;
            cost[s as usize * a_count + a] = c;
        }
        let cost_kind = cost_kind_of(&cost);
        GraphWorld {
            states: self.states,
            actions: self.actions,
            state_index: self.state_index,
            next,
            cost,
            cost_kind,
        }
    }
}

/// A cost as written in messages: exponent notation where the digits would
/// run long.
pub(crate) fn cost_text(c: f64) -> String {
    if (1e-6..1e15).contains(&c) {
        c.to_string()
    } else {
        format!("{c:e}")
    }
}

/// The most that states × largest cost / smallest cost may be
/// ([`Reader::check_cost_span`]).
pub(crate) const MAX_COST_SPAN: f64 = 1e9;

/// The number of `name` in `names`, adding it at the end if it is new.
fn intern(names: &mut Vec<String>, index: &mut HashMap<String, u32>, name: &str) -> u32 {
    if let Some(&i) = index.get(name) {
        return i;
    }
    let i = names.len() as u32;
    names.push(name.to_string());
    index.insert(name.to_string(), i);
    i
}

/// Classifies a list of positive costs.
pub(crate) fn cost_kind_of(costs: &[f64]) -> CostKind {
    if costs.iter().all(|&c| c == 1.0) {
        CostKind::Unit
    } else if costs.iter().all(|&c| c.fract() == 0.0 && c <= u32::MAX as f64) {
        CostKind::Integer {
            max: costs.iter().fold(0.0f64, |m, &c| m.max(c)) as u64,
        }
    } else {
        CostKind::Real
    }
}

impl World for GraphWorld {
    fn action_count(&self) -> usize {
        self.actions.len()
    }
    fn action_label(&self, action: ActionId) -> Cow<'_, str> {
        Cow::Borrowed(&self.actions[action])
    }
    fn state_label(&self, state: StateId) -> Cow<'_, str> {
        Cow::Borrowed(&self.states[state as usize])
    }
    fn state_by_label(&self, label: &str) -> Option<StateId> {
        self.state_index.get(label).copied()
    }
    #[inline]
    fn step(&self, state: StateId, action: ActionId) -> Step {
        let i = state as usize * self.actions.len() + action;
        Step {
            to: self.next[i],
            cost: self.cost[i],
        }
    }
    fn start_state(&self, rng: &mut SeededRng) -> StateId {
        // Listing 2 of the paper: `s = npr.randint(nStates)`.
        rng.random_range(0..self.states.len()) as StateId
    }
    fn cost_kind(&self) -> CostKind {
        self.cost_kind
    }
    fn state_count_hint(&self) -> Option<usize> {
        Some(self.states.len())
    }
}

impl Model for GraphWorld {
    fn state_count(&self) -> usize {
        self.states.len()
    }
    fn layout(&self) -> super::Layout<'_> {
        super::Layout::Graph(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_paper_graph() {
        let w = GraphWorld::parse(crate::world::PAPER_GRAPH, "paper-graph").unwrap();
        assert_eq!(w.state_count(), 5);
        assert_eq!(w.action_count(), 2);
        let d = w.state_by_label("D").unwrap();
        let c = w.state_by_label("C").unwrap();
        assert_eq!(w.step(d, 0).to, c);
        assert_eq!(w.action_label(0), "1");
        assert_eq!(w.cost_kind(), CostKind::Unit);
    }

    #[test]
    fn errors_name_the_line() {
        let err = GraphWorld::parse("A x A\nA y\n", "g.txt").unwrap_err();
        assert_eq!(
            err.to_string(),
            "g.txt:2: expected 'FROM ACTION TO [COST]', found 2 fields"
        );
        let err = GraphWorld::parse("type octile\nheight 1\nwidth 1\nmap\n.\n", "m.txt").unwrap_err();
        assert_eq!(
            err.to_string(),
            "m.txt:1: expected 'FROM ACTION TO [COST]', found 2 fields; this looks like a Moving AI map: asad reads a file as one when its name ends in .map"
        );
        let err = GraphWorld::parse("A x A 0\n", "g.txt").unwrap_err();
        assert!(err.to_string().starts_with("g.txt:1: cost '0'"), "{err}");
        let err = GraphWorld::parse("A x A\n# c\nA x B\n", "g.txt").unwrap_err();
        assert!(err.to_string().starts_with("g.txt:3:"), "{err}");
        assert!(err.to_string().contains("line 1"), "{err}");
    }

    #[test]
    fn missing_transition_is_refused() {
        let err = GraphWorld::parse("A x B\n", "g.txt").unwrap_err();
        assert!(
            err.to_string()
                .contains("state 'B' has no transition for action 'x'"),
            "{err}"
        );
    }

    #[test]
    fn costs_whose_sums_cannot_be_compared_are_refused() {
        let err = GraphWorld::parse("a x b 1e308\nb x c 1e308\nc x a 1\n", "o.txt").unwrap_err();
        assert_eq!(
            err.to_string(),
            "o.txt:1: cost 1e308 is too large: with 3 states a path may sum past the largest 64-bit float (1.7976931348623157e308)"
        );
        let err = GraphWorld::parse("a x b 1e308\nb x c 1e308\nc x a 1e308\n", "o.txt").unwrap_err();
        assert!(
            err.to_string().starts_with("o.txt:1: cost 1e308 is too large"),
            "{err}"
        );
        let err = GraphWorld::parse("x go y 1\ny go g 1e17\ng go x 1\n", "p.txt").unwrap_err();
        assert!(
            err.to_string().starts_with(
                "p.txt:2: cost 1e17 is too far from cost 1 (line 1): with 3 states a path may sum to 3e17"
            ),
            "{err}"
        );
        let err = GraphWorld::parse("a x b 9007199254740993\nb x a 9007199254740993\n", "i.txt").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("i.txt:1: cost '9007199254740993' cannot be held exactly"),
            "{err}"
        );
        // The widest span allowed: 2 states × 4.9e8 / 1 < 1e9.
        GraphWorld::parse("a x b 490000000\nb x a 1\n", "ok.txt").unwrap();
        GraphWorld::parse("a x b 9007199254740992\nb x a 9007199254740992\n", "ok.txt").unwrap();
        GraphWorld::parse("a x b 0.000001\nb x a 0.0001\n", "ok.txt").unwrap();
        assert!(GraphWorld::parse("a x b 500000000\nb x a 1\n", "no.txt").is_err());
    }

    #[test]
    fn costs_are_classified() {
        let w = GraphWorld::parse("A x B 2\nB x A 3\n", "g").unwrap();
        assert_eq!(w.cost_kind(), CostKind::Integer { max: 3 });
        let w = GraphWorld::parse("A x B 2.5\nB x A\n", "g").unwrap();
        assert_eq!(w.cost_kind(), CostKind::Real);
    }
}
