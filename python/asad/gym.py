"""Learn any Gymnasium environment with discrete observations and actions.

:func:`learn` explores the environment by calling ``env.step`` and
``env.reset`` only. It is model-free: it never reads ``env.P`` or any other
model of the environment. The learner (in Rust) picks every action; every
random choice comes from ``seed``.

When an episode ends (``terminated`` or ``truncated``) the environment is
reset; where it terminated is marked terminal (``Learner.mark_terminal``), so
that explorers do not keep returning there to try actions it does not have. A reset is a teleport, not a walk, so the learner starts a new
episode there and records no path across it (``Learner.begin_episode``);
environments whose parts are not connected (Taxi's four destinations) keep
them apart in the table: between them the distance is ``inf``.

Observations are the table's states: state ``obs - observation_space.start``,
labelled ``str(obs)``; actions likewise. Every action costs 1, so distances
are numbers of steps.

>>> import gymnasium as gym, asad.gym
>>> env = gym.make("FrozenLake-v1", is_slippery=False)
>>> table = asad.gym.learn(env, steps=5_000, seed=0)
>>> table.distance(0, 15)
6.0
>>> pi = asad.gym.policy(table, goal=15)
>>> obs, _ = env.reset(seed=0)
>>> pi(obs) in (1, 2)   # down or right
True
"""

from __future__ import annotations

from typing import Any, List, Optional

from . import Learner, Table

__all__ = ["learn", "policy", "Policy", "drive"]


# The most states a Learner takes (its states=): state ids are 32-bit.
_MAX_OBSERVATIONS = 2**32 - 2


def _discrete(space: Any, what: str):
    from gymnasium.spaces import Discrete

    if not isinstance(space, Discrete):
        raise TypeError(
            f"asad.gym needs a Discrete {what} space, not {space!r}: "
            "asad learns worlds with finitely many numbered states and actions"
        )
    return int(space.n), int(space.start)


def _name(env: Any) -> str:
    spec = getattr(env, "spec", None)
    env_id = getattr(spec, "id", None)
    if env_id:
        return f"gymnasium:{env_id}"
    return f"gymnasium:{type(getattr(env, 'unwrapped', env)).__name__}"


def learn(
    env: Any,
    steps: int,
    seed: int,
    *,
    rule: Optional[str] = None,
    explore: Optional[str] = None,
    consolidate: Optional[bool] = None,
    strict: bool = False,
) -> Table:
    """Explores ``env`` for ``steps`` steps and returns the learned table.

    ``env`` is any Gymnasium environment (``gymnasium.Env`` or something
    with the same ``reset``/``step`` interface) with a ``Discrete``
    observation space and a ``Discrete`` action space. It is reset with
    ``seed`` once at the start (so the run is reproducible) and without a
    seed after every episode. ``rule``, ``explore`` and ``consolidate``
    are as for :func:`asad.learn` (see ``asad.RULES`` and
    ``asad.EXPLORERS``), with the same defaults as the ``asad learn``
    command (``asad.DEFAULT_RULE``, ``asad.DEFAULT_EXPLORER``, and
    consolidation for every model-free rule but the paper's). With
    consolidation the table is also relaxed through itself at the end,
    which makes it exact over every transition walked.

    The learner watches its own outcomes (``Learner(watch=True)``): if the
    environment's dynamics change between steps, the entries that relied on
    the old outcome are raised and repaired. If the same (state, action)
    keeps leading to different places (a slippery FrozenLake), the
    environment is not deterministic and the learned distances are
    optimistic: ``learn`` warns (``RuntimeWarning``) naming the state and
    action, or with ``strict=True`` raises ``RuntimeError``.

    The table's states are the observations visited (``str(obs)`` labels);
    ``Table.save`` writes it for the ``asad`` command line, which can show
    it but cannot rebuild the environment.
    """
    if steps < 0:
        raise ValueError(f"steps={steps}: expected a number of steps, at least 0")
    n_obs, obs0 = _discrete(env.observation_space, "observation")
    n_act, act0 = _discrete(env.action_space, "action")
    if n_obs > _MAX_OBSERVATIONS:
        # Learner's own message names its states= argument, not the space.
        raise ValueError(
            f"the observation space {env.observation_space!r} has {n_obs} observations: "
            f"asad numbers states with 32 bits, at most {_MAX_OBSERVATIONS}"
        )
    learner = Learner(n_act, rule=rule, explore=explore, seed=seed, states=n_obs, consolidate=consolidate, watch=True)

    def state(obs: Any) -> int:
        s = int(obs) - obs0
        if not 0 <= s < n_obs:
            raise ValueError(f"observation {obs!r} is outside the observation space {env.observation_space!r}")
        return s

    obs, _info = env.reset(seed=seed)
    learner.begin_episode(state(obs))
    choose, observe, begin = learner.choose, learner.observe, learner.begin_episode
    step = env.step
    for i in range(steps):
        action = choose()
        obs, _reward, terminated, truncated, _info = step(action + act0)
        observe(action, state(obs))
        if strict and i % 1024 == 0 and learner.nondeterministic is not None:
            _nondeterministic(learner, obs0, act0, strict)
        if terminated:
            # No action can be tried where the episode ended: tell the
            # explorer, or it would keep heading there to try them.
            learner.mark_terminal()
        if terminated or truncated:
            obs, _info = env.reset()
            begin(state(obs))
    if learner.nondeterministic is not None:
        _nondeterministic(learner, obs0, act0, strict)
    if learner.consolidates:
        learner.consolidate()
    return learner.table(
        name=_name(env),
        state_offset=obs0,
        action_labels=[str(act0 + a) for a in range(n_act)],
    )


def _nondeterministic(learner: Learner, obs0: int, act0: int, strict: bool) -> None:
    import warnings

    s, a = learner.nondeterministic
    message = (
        f"observation {s + obs0}, action {a + act0} keeps leading to different places: "
        "the environment is not deterministic, and the learned distances are optimistic "
        "(asad learns deterministic worlds)"
    )
    if strict:
        raise RuntimeError(message)
    warnings.warn(message, RuntimeWarning, stacklevel=3)


class Policy:
    """The learned table's reactive controller for one goal.

    ``policy(obs)`` is the best known action from observation ``obs`` toward
    the goal, or ``None`` when no path from ``obs`` is known (``obs`` never
    visited, or the goal not reachable from it, such as a Taxi state with
    another destination). At the goal itself it is the first action of the
    shortest known cycle back to it. ``policy.distance(obs)`` is the learned
    number of steps (``inf`` when none is known).
    """

    def __init__(self, table: Table, goal: Any):
        self.table = table
        self.goal = int(goal)
        label = str(self.goal)
        if label not in table:
            raise KeyError(f"goal {goal!r} was never visited while the table was learned")
        actions = [int(a) for a in table.actions]
        best = table.best_actions_to(label).tolist()
        dist = table.distances_to(label).tolist()
        self._action = {}
        self._distance = {}
        for label_, s in zip(table.labels, table.states.tolist()):
            obs = int(label_)
            self._distance[obs] = dist[s]
            if best[s] >= 0:
                self._action[obs] = actions[best[s]]

    def __call__(self, obs: Any) -> Optional[int]:
        return self._action.get(int(obs))

    def distance(self, obs: Any) -> float:
        return self._distance.get(int(obs), float("inf"))

    def __repr__(self) -> str:
        return f"asad.gym.Policy(goal={self.goal}, {len(self._action)} states with an action)"


def policy(table: Table, goal: Any) -> Policy:
    """The action toward ``goal`` (an observation) for any observation:
    ``policy(table, goal)(obs)``. See :class:`Policy`."""
    return Policy(table, goal)


def drive(env: Any, table: Table, goal: Any, obs: Any, *, max_steps: Optional[int] = None) -> List[int]:
    """Drives ``env``, now at observation ``obs``, to ``goal`` by the table's
    best actions, and returns the observations visited (``obs`` first,
    ``goal`` last; just ``[obs]`` if it is already there).

    The learned distance must fall by one at every step, as it does for a
    table learned on this environment; a step that breaks this (the
    environment is not deterministic, or not the one learned) raises
    ``RuntimeError`` rather than wandering. So does an episode that ends
    before the goal, and a goal with no known path (``ValueError``).
    """
    pi = policy(table, goal)
    goal = pi.goal
    seen = [int(obs)]
    remaining = pi.distance(obs)
    if seen[-1] == goal:
        return seen
    if remaining == float("inf"):
        raise ValueError(f"no path from {obs!r} to {goal!r} has been learned")
    limit = max_steps if max_steps is not None else int(remaining)
    while seen[-1] != goal:
        if len(seen) > limit:
            raise RuntimeError(f"did not reach {goal!r} within {limit} steps")
        action = pi(seen[-1])
        if action is None:
            raise RuntimeError(f"the table knows a distance but no action from {seen[-1]!r} to {goal!r}")
        obs, _reward, terminated, truncated, _info = env.step(action)
        seen.append(int(obs))
        if seen[-1] == goal:
            break
        d = pi.distance(obs)
        if not d < remaining:
            raise RuntimeError(
                f"the learned distance to {goal!r} did not fall at {obs!r} ({d} after {remaining}): "
                "is the environment deterministic, and the one the table was learned on?"
            )
        if terminated or truncated:
            raise RuntimeError(f"the episode ended at {obs!r} before reaching {goal!r}")
        remaining = d
    return seen

