"""The Gymnasium adapter on FrozenLake, CliffWalking and Taxi.

Only these tests read ``env.unwrapped.P`` (the environments' model), to
compute the truth by BFS; ``asad.gym.learn`` never does.
"""

import json
import math
import subprocess
from collections import deque

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import asad  # noqa: E402
import asad.gym  # noqa: E402


def truth_from_P(env):
    """Shortest numbers of steps over the model, as an episodic walk can use it.

    Returns ``(states, dist)``: every state a walk can reach from the
    initial states, and ``dist[s][g]`` for each pair with a path (BFS, so
    ``dist[s][s]`` is the shortest cycle). A state that the walk only ever
    reaches by a terminating transition is a dead end: the episode ends
    there, so none of its transitions in ``P`` can be walked.
    """
    u = env.unwrapped
    P = u.P
    initial = [s for s in range(u.observation_space.n) if u.initial_state_distrib[s] > 0]
    live, frontier, reached, succ = set(initial), list(initial), set(initial), {}
    while frontier:
        s = frontier.pop()
        succ[s] = []
        for outcomes in P[s].values():
            assert len(outcomes) == 1 and outcomes[0][0] == 1.0, "a deterministic environment"
            _, t, _, done = outcomes[0]
            succ[s].append(t)
            reached.add(t)
            if not done and t not in live:
                live.add(t)
                frontier.append(t)
    dist = {}
    for s in reached:
        d, queue = {}, deque()
        for t in succ.get(s, []):
            if t not in d:
                d[t] = 1
                queue.append(t)
        while queue:
            x = queue.popleft()
            for t in succ.get(x, []):
                if t not in d:
                    d[t] = d[x] + 1
                    queue.append(t)
        dist[s] = d
    return sorted(reached), dist


class NoModel(gym.Wrapper):
    """An environment whose model cannot be read: ``unwrapped`` (and so
    ``unwrapped.P``) raises. Proves the learner only steps and resets."""

    @property
    def unwrapped(self):
        raise AssertionError("asad.gym.learn read the environment's model")


CASES = {
    "FrozenLake-4x4": ("FrozenLake-v1", dict(is_slippery=False)),
    "FrozenLake-8x8": ("FrozenLake-v1", dict(is_slippery=False, map_name="8x8")),
    "CliffWalking": ("CliffWalking-v1", {}),
    "Taxi": ("Taxi-v4", {}),
}

# (case, explorer, consolidate, steps): every case with the frontier
# explorer and consolidation, and with the default random walk and the
# Bellman rule alone where that converges in a few seconds.
RUNS = [
    ("FrozenLake-4x4", "random", False, 5_000),
    ("FrozenLake-4x4", "frontier", False, 2_000),
    ("FrozenLake-8x8", "frontier", True, 5_000),
    ("CliffWalking", "random", False, 50_000),
    ("CliffWalking", "frontier", True, 5_000),
    ("Taxi", "frontier", True, 30_000),
    ("Taxi", "random", False, 200_000),
]


def check_against_truth(env, table):
    states, dist = truth_from_P(env)
    d = table.distances(size=env.observation_space.n)
    mismatches = [
        (s, g, d[s, g], dist[s].get(g, math.inf))
        for s in states
        for g in states
        if d[s, g] != dist[s].get(g, math.inf)
    ]
    assert not mismatches, f"{len(mismatches)} pairs differ, e.g. (source, goal, learned, true) {mismatches[:5]}"
    return states, dist


@pytest.mark.parametrize("case,explore,consolidate,steps", RUNS)
def test_learned_distances_equal_bfs_over_the_model(case, explore, consolidate, steps):
    name, kwargs = CASES[case]
    env = gym.make(name, **kwargs)
    table = asad.gym.learn(NoModel(env), steps=steps, seed=0, explore=explore, consolidate=consolidate)
    assert table.external == f"gymnasium:{name}" and table.steps == steps
    states, dist = check_against_truth(env, table)
    # Every reachable state was visited, and nothing else.
    assert sorted(table.states.tolist()) == states


def test_taxi_keeps_its_four_destinations_apart():
    env = gym.make("Taxi-v4")
    table = asad.gym.learn(env, steps=30_000, seed=1, explore="frontier", consolidate=True)
    states, dist = check_against_truth(env, table)
    u = env.unwrapped
    dest = {s: u.decode(s)[3] for s in states}
    d = table.distances(size=500)
    across = [(s, g) for s in states for g in states if dest[s] != dest[g]]
    assert len(across) > 100_000
    assert all(d[s, g] == math.inf for s, g in across)
    # Within a destination, from any live state every live state is reachable.
    same = [(s, g) for s in states for g in states if dest[s] == dest[g] and g in dist[s]]
    assert all(d[s, g] < math.inf for s, g in same)
    pi = asad.gym.policy(table, goal=states[0])
    other = next(s for s in states if dest[s] != dest[states[0]])
    assert pi(other) is None and pi.distance(other) == math.inf


def test_learning_is_reproducible_from_the_seed():
    env = gym.make("CliffWalking-v1")
    a = asad.gym.learn(env, steps=3_000, seed=5)
    b = asad.gym.learn(env, steps=3_000, seed=5)
    c = asad.gym.learn(env, steps=3_000, seed=6)
    assert np.array_equal(a.raw_distances, b.raw_distances) and a.states.tolist() == b.states.tolist()
    assert not (a.states.tolist() == c.states.tolist() and np.array_equal(a.raw_distances, c.raw_distances))


class Line(gym.Env):
    """States 0..5 in a line: action 0 moves right, action 1 stays. The
    episode terminates at 5 and resets to 0. A learner that took the reset
    for a step would learn 5 -> 1 in one or two steps; there is no such path."""

    observation_space = gym.spaces.Discrete(6)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 0
        return self.s, {}

    def step(self, action):
        if action == 0:
            self.s += 1
        return self.s, -1.0, self.s == 5, False, {}


def test_no_path_is_learned_across_a_reset():
    table = asad.gym.learn(Line(), steps=2_000, seed=0)
    assert len(table) == 6
    for g in range(6):
        assert table.distance(5, g) == math.inf, g
    for s in range(5):
        for g in range(6):
            expected = g - s if g > s else (1 if g == s else math.inf)
            assert table.distance(s, g) == expected, (s, g)
    assert table.external == "gymnasium:Line"


class Shifted(gym.Env):
    """Observations 10..12 and actions -1 (left) and 0 (right): Discrete
    spaces with a start."""

    observation_space = gym.spaces.Discrete(3, start=10)
    action_space = gym.spaces.Discrete(2, start=-1)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = 10
        return self.s, {}

    def step(self, action):
        assert action in (-1, 0)
        self.s = min(12, max(10, self.s + (1 if action == 0 else -1)))
        return self.s, 0.0, False, False, {}


def test_spaces_that_do_not_start_at_zero():
    env = Shifted()
    table = asad.gym.learn(env, steps=500, seed=0)
    assert sorted(table.labels) == ["10", "11", "12"] and table.actions == ["-1", "0"]
    assert table.distance("10", "12") == 2
    pi = asad.gym.policy(table, goal=12)
    assert pi(10) == 0 and pi(11) == 0 and pi.distance(10) == 2
    obs, _ = env.reset()
    assert asad.gym.drive(env, table, 12, obs) == [10, 11, 12]
    assert asad.gym.drive(env, table, 10, 12) == [12, 11, 10]


def test_spaces_must_be_discrete():
    env = gym.make("CartPole-v1")
    with pytest.raises(TypeError, match="needs a Discrete observation space"):
        asad.gym.learn(env, steps=10, seed=0)


def test_policy_drives_frozenlake_to_every_reachable_goal():
    env = gym.make("FrozenLake-v1", is_slippery=False, map_name="8x8")
    table = asad.gym.learn(env, steps=5_000, seed=0, explore="frontier", consolidate=True)
    _, dist = truth_from_P(env)
    desc = env.unwrapped.desc
    frozen = [s for s in range(64) if desc.flat[s] in (b"F", b"S")]
    reached = 0
    for goal in frozen + [63]:
        obs, _ = env.reset(seed=0)
        if goal == obs:
            continue
        path = asad.gym.drive(env, table, goal, obs)
        assert path[0] == obs and path[-1] == goal
        assert len(path) - 1 == dist[obs][goal], goal
        reached += 1
    assert reached == len(frozen)  # every frozen tile but the start, and the goal
    # From the goal tile no path is known: the episode ends there.
    assert asad.gym.policy(table, goal=0)(63) is None


def test_external_tables_save_load_and_the_cli(tmp_path, asad_bin):
    env = gym.make("FrozenLake-v1", is_slippery=False)
    table = asad.gym.learn(env, steps=3_000, seed=0)
    path = tmp_path / "lake.tbl"
    table.save(path)
    back = asad.load(path)
    assert back.external == "gymnasium:FrozenLake-v1" and back.spec == "external:gymnasium:FrozenLake-v1"
    assert np.array_equal(back.raw_distances, table.raw_distances) and back.labels == table.labels
    assert asad.gym.policy(back, 15)(14) == 2
    with pytest.raises(ValueError, match="external environment"):
        back.world
    with pytest.raises(ValueError, match="external environment"):
        back.path(0, 15)
    for args in (["eval", str(path)], ["query", str(path), "0", "15"]):
        out = subprocess.run([asad_bin, *args], capture_output=True, text=True)
        assert out.returncode == 1
        assert "is an external environment that asad walked through but cannot rebuild" in out.stderr, out.stderr


def test_a_slippery_frozenlake_is_not_learned_in_silence():
    env = gym.make("FrozenLake-v1", is_slippery=True)
    with pytest.warns(RuntimeWarning, match="keeps leading to different places"):
        asad.gym.learn(env, steps=5_000, seed=0)
    with pytest.raises(RuntimeError, match="not deterministic"):
        asad.gym.learn(env, steps=5_000, seed=0, strict=True)


class SwitchingMap(gym.Env):
    """FrozenLake whose map changes part-way: the first ``switch`` steps
    walk ``first``, the rest ``second`` (the same size, so the same states)."""

    def __init__(self, first, second, switch):
        self.envs = [gym.make("FrozenLake-v1", is_slippery=False, desc=d) for d in (first, second)]
        self.observation_space = self.envs[0].observation_space
        self.action_space = self.envs[0].action_space
        self.switch, self.steps, self.now = switch, 0, 0

    def reset(self, *, seed=None, options=None):
        return self.envs[self.now].reset(seed=seed)

    def step(self, action):
        self.steps += 1
        out = self.envs[self.now].step(action)
        if self.steps == self.switch:
            # The agent stays where it is; only the dynamics change.
            here = self.envs[0].unwrapped.s if self.now == 0 else self.envs[1].unwrapped.s
            self.now = 1
            self.envs[1].reset()
            self.envs[1].unwrapped.s = here
        return out


def test_frozenlake_whose_map_changes_is_relearned():
    first = ["SFFF", "FHFH", "FFFH", "HFFG"]
    second = ["SFFF", "FFFH", "FHFH", "HFFG"]  # one hole moves
    env = SwitchingMap(first, second, switch=4_000)
    table = asad.gym.learn(env, steps=12_000, seed=0, explore="recent")
    # The truth of the second map. A cell that became a hole ends every
    # episode there: nothing can be learned from it any more, so it is
    # checked as a goal only.
    states, dist = truth_from_P(env.envs[1])
    d = table.distances(size=16)
    holes = {s for s in states if "".join(second)[s] in "HG"}
    wrong = [
        (s, g, d[s, g], dist[s].get(g, math.inf))
        for s in states
        if s not in holes
        for g in states
        if d[s, g] != dist[s].get(g, math.inf)
    ]
    assert not wrong, f"{len(wrong)} pairs differ, e.g. {wrong[:5]}"
    # It did have something to repair: the first map's table is wrong here.
    first_table = asad.gym.learn(SwitchingMap(first, second, switch=10**9), steps=4_000, seed=0, explore="recent")
    d1 = first_table.distances(size=16)
    assert any(d1[s, g] != dist[s].get(g, math.inf) for s in states if s not in holes for g in states)


class UniformStarts(gym.Env):
    """A 4x4 grid (actions left, down, right, up; a move off the grid stays)
    whose episodes end on arriving at the goal, 5, and start anywhere,
    the goal included: the walk leaves the goal only after resets there.
    ``P`` and ``initial_state_distrib`` as the toy-text environments have
    them, for the truth."""

    observation_space = gym.spaces.Discrete(16)
    action_space = gym.spaces.Discrete(4)
    GOAL = 5

    def __init__(self):
        self.P = {}
        for s in range(16):
            r, c = divmod(s, 4)
            self.P[s] = {}
            for a, (dr, dc) in enumerate([(0, -1), (1, 0), (0, 1), (-1, 0)]):
                t = min(3, max(0, r + dr)) * 4 + min(3, max(0, c + dc))
                self.P[s][a] = [(1.0, t, 0.0, t == self.GOAL)]
        self.initial_state_distrib = np.ones(16) / 16

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = int(self.np_random.integers(16))
        return self.s, {}

    def step(self, action):
        _, self.s, reward, done = self.P[self.s][int(action)][0]
        return self.s, reward, done, False, {}


@pytest.mark.parametrize("explore", ["frontier", "random"])
def test_a_goal_where_episodes_also_start_keeps_its_paths(explore):
    # The watcher took every arrival at the goal for a change (the goal
    # turned into a dead end, its actions gone): the goal's row went to
    # inf (5 -> 1, walked after every reset there, unknown) and 24 pairs
    # differed from the model.
    env = UniformStarts()
    table = asad.gym.learn(env, steps=20_000, seed=0, explore=explore)
    check_against_truth(env, table)
    assert table.distance(5, 1) == 1


class Huge(gym.Env):
    observation_space = gym.spaces.Discrete(10**12)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 0, 0.0, False, False, {}


def test_an_observation_space_beyond_32_bits_is_refused_naming_it():
    # It said "states=1000000000000: expected 1 to 4294967294", naming an
    # argument that asad.gym.learn's caller never gave.
    with pytest.raises(ValueError, match=r"the observation space Discrete\(1000000000000\) has 1000000000000 observations: asad numbers states with 32 bits, at most 4294967294"):
        asad.gym.learn(Huge(), steps=10, seed=0)
