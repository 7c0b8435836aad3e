//! The update rules: what a learner does to its table on each transition.

/// How the table is updated on each transition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Rule {
    /// The paper's rule exactly (Section 3.3.1): on arriving at `s'`, every
    /// earlier-visited state `x` records the walked time since its last visit
    /// as its distance to `s'`, if that is shorter. It only ever learns the
    /// lengths of walked trajectory segments, so on worlds of a few hundred
    /// states it practically never becomes exact.
    Paper,
    /// The paper's rule, then the one-step Bellman backup over the transition
    /// `s —a→ s'`: for every goal `g`, `d[s][g] ← min(d[s][g], c + d[s'][g])`.
    /// Converges to the exact table.
    Bellman,
    /// The paper's rule fused with the *forward* one-step relaxation over
    /// `s —a→ s'`: for every source `x`, `d[x][s'] ← min(d[x][s'],
    /// d[x][s] + c)`, keeping `x`'s first action toward `s`. The same
    /// principle of optimality applied at a path's last edge instead of its
    /// first; it reads one more contiguous row, so it costs little more than
    /// the paper rule. The command line's default.
    Forward,
    /// Both backups: [`Rule::Bellman`]'s and [`Rule::Forward`]'s.
    Both,
    /// **Model-based** oracle, not a model-free learner: it stores every
    /// observed transition and answers by BFS/Dijkstra over what it has seen
    /// ([`Learner::refresh`](crate::learn::Learner::refresh)). No learner can do better from the same walk,
    /// so it marks the information limit of a walk. Between refreshes its
    /// table is maintained as by [`Rule::Bellman`].
    Model,
}

impl Rule {
    /// Whether the rule does the backward (source-row) Bellman backup, for
    /// which the learner keeps a second, source-major copy of the
    /// distances: its memory is then a table and a half's.
    pub fn backward(self) -> bool {
        matches!(self, Rule::Bellman | Rule::Both | Rule::Model)
    }

    /// Whether the rule does the forward (goal-row) relaxation.
    pub(crate) fn forward(self) -> bool {
        matches!(self, Rule::Forward | Rule::Both)
    }
}

named_enum!(Rule {
    Paper => "paper",
    Bellman => "bellman",
    Forward => "forward",
    Both => "both",
    Model => "model",
});
