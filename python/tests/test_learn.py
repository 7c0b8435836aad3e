"""Learning from Python, querying the table, numpy views, files."""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import asad
from conftest import LABELS, TABLE3, TABLE4


@pytest.fixture(scope="module")
def paper():
    return asad.world("paper-graph")


@pytest.fixture(scope="module")
def paper_table(paper):
    return asad.learn(paper, steps=2_000, seed=1)


def test_learned_paper_graph_is_tables_3_and_4(paper, paper_table):
    t = paper_table
    # The command line's defaults (asad.DEFAULT_RULE, asad.DEFAULT_EXPLORER).
    assert (t.rule, t.explorer, t.seed, t.steps, t.method) == ("forward", "frontier", 1, 2_000, "learn")
    assert (asad.DEFAULT_RULE, asad.DEFAULT_EXPLORER, asad.DEFAULT_SEED) == ("forward", "frontier", 0)
    assert asad.learn(paper, steps=10).seed == asad.DEFAULT_SEED
    assert asad.DEFAULT_STEPS == 100_000 and asad.learn(paper).steps == asad.DEFAULT_STEPS
    assert len(t) == 5 and t.action_count == 2 and t.distance_type == "u16"
    for i, src in enumerate(LABELS):
        for j, goal in enumerate(LABELS):
            assert t.distance(src, goal) == TABLE3[i][j], (src, goal)
            assert t.actions[t.best_action(src, goal)] == TABLE4[i][j], (src, goal)
    p = t.path("C", "E")
    assert (p.labels, p.cost, len(p)) == (["C", "E"], 1.0, 1)
    p = t.path("B", "D")
    assert p.cost == 3 and p.labels[0] == "B" and p.labels[-1] == "D"
    assert [paper.label(s) for s in p.states] == p.labels
    ev = t.evaluate()
    assert ev["is_exact"] and ev["pairs"] == 25 and ev["walks_optimal"] == 25 and ev["below_truth"] == 0


def test_numpy_arrays(paper, paper_table):
    t = paper_table
    d = t.distances()
    assert d.dtype == np.float64 and d.shape == (5, 5)
    ids = [paper.state(c) for c in LABELS]
    assert d[np.ix_(ids, ids)].tolist() == TABLE3
    b = t.best_actions()
    assert b.dtype == np.int16
    assert [[t.actions[b[i, j]] for j in ids] for i in ids] == TABLE4
    e = paper.state("E")
    assert t.distances_to(e).tolist() == d[:, e].tolist()
    assert t.best_actions_to("E").tolist() == b[:, e].tolist()


def test_raw_views_are_zero_copy_and_read_only(paper_table):
    t = paper_table
    raw = t.raw_distances
    assert raw.base is t and raw.dtype == np.uint16 and raw.shape == (5, 5)
    assert not raw.flags.writeable
    with pytest.raises(ValueError):
        raw[0, 0] = 7
    # The same memory every time: no copy is made.
    assert np.shares_memory(raw, t.raw_distances)
    assert np.shares_memory(t.raw_best_actions, t.raw_best_actions)
    states = t.states
    assert states.dtype == np.uint32 and states.base is t
    dense = t.distances()
    assert np.array_equal(dense[np.ix_(states, states)], raw.astype(np.float64))
    best = t.raw_best_actions
    assert best.dtype == np.uint8
    assert np.array_equal(t.best_actions()[np.ix_(states, states)], best.astype(np.int16))
    # The views outlive every other reference to the table.
    tab = asad.learn(asad.world("paper-graph"), steps=500, seed=2)
    view = tab.raw_distances
    expected = view.copy()
    del tab
    assert np.array_equal(view, expected)


def test_unknown_entries(paper):
    t = asad.learn(paper, steps=3, seed=0)
    assert len(t) <= 4
    unvisited = next(s for s in range(5) if s not in t)
    assert t.distance(unvisited, t.states[0]) == math.inf
    assert t.best_action(unvisited, t.states[0]) is None
    raw = t.raw_distances
    assert (raw == t.raw_infinity).any()
    assert np.isinf(t.distances()).any() and (t.best_actions() == -1).any()
    with pytest.raises(KeyError, match="unknown state"):
        t.path(unvisited, t.states[0])
    visited = t.states.tolist()
    src, goal = next((a, b) for a in visited for b in visited if t.distance(a, b) == math.inf)
    with pytest.raises(ValueError, match="no path from .* has been learned yet"):
        t.path(src, goal)


def test_every_rule_and_explorer_runs(paper):
    assert set(asad.RULES) == {"paper", "bellman", "forward", "both", "model"}
    assert set(asad.EXPLORERS) == {"different", "random", "least-tried", "anneal", "frontier", "recent"}
    for rule in asad.RULES:
        for explore in asad.EXPLORERS:
            t = asad.learn(paper, rule=rule, explore=explore, steps=3_000, seed=4, consolidate=True)
            assert t.rule == rule and t.explorer == explore
            ev = t.evaluate()
            assert ev["below_truth"] == 0, (rule, explore)
            if rule != "paper":
                assert ev["is_exact"], (rule, explore)
    with pytest.raises(ValueError, match="unknown rule 'greedy': expected one of paper, bellman"):
        asad.learn(paper, rule="greedy")
    with pytest.raises(ValueError, match="unknown explorer"):
        asad.learn(paper, explore="greedy")


def test_step_by_step_matches_a_run_in_rust(paper):
    """Driving a Learner by hand (choose, step, observe) makes the same
    choices from the same seed as asad.learn."""
    start = paper.state("B")
    by_hand = asad.Learner(paper, explore="different", seed=9)
    by_hand.begin_episode(start)
    for _ in range(300):
        a = by_hand.choose()
        to, cost = paper.step(by_hand.current_state, a)
        by_hand.observe(a, to, cost)
    t_hand = by_hand.table()
    t_rust = asad.learn(paper, explore="different", steps=300, seed=9, start="B")
    assert np.array_equal(t_hand.raw_distances, t_rust.raw_distances)
    assert np.array_equal(t_hand.raw_best_actions, t_rust.raw_best_actions)
    assert t_hand.states.tolist() == t_rust.states.tolist()
    # Learner.run continues the same walk.
    more = asad.Learner(paper, explore="different", seed=9)
    more.begin_episode(start)
    assert more.run(paper, 100) == 100 and more.run(paper, 200) == 200
    assert more.steps == 300
    assert np.array_equal(more.table().raw_distances, t_rust.raw_distances)


def test_learner_checks_its_input(paper):
    learner = asad.Learner(3)
    assert learner.distance_type == "u32" and learner.action_count == 3
    with pytest.raises(RuntimeError, match="begin_episode"):
        learner.choose()
    with pytest.raises(ValueError, match="before begin_episode"):
        learner.observe(0, 1)
    learner.begin_episode(0)
    with pytest.raises(IndexError, match="action 3 out of range"):
        learner.observe(3, 1)
    with pytest.raises(IndexError, match="state -1 out of range"):
        learner.observe(0, -1)
    with pytest.raises(ValueError, match="cost 1.5 cannot be stored in a u32 table"):
        learner.observe(0, 1, 1.5)
    assert asad.Learner(2, states=100).distance_type == "u16"
    assert asad.Learner(2, distance="f64").distance_type == "f64"
    with pytest.raises(ValueError, match="world has 2 actions, this learner 3"):
        learner.run(paper, 10)
    with pytest.raises(ValueError, match="0 actions"):
        asad.Learner(0)


def test_memory_limit_is_an_error_not_a_crash():
    big = asad.grid("grid:100x100:0")
    with pytest.raises(MemoryError, match="10000 states needs"):
        asad.learn(big, steps=10, memory_limit=1_000_000)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS as Linux enforces it")
def test_observing_ever_more_states_is_a_memory_error_not_an_abort():
    """A learner driven by `observe` grows its table as states appear; where
    the system refuses the memory, that is a MemoryError (it aborted the
    interpreter with SIGABRT, 'memory allocation of … bytes failed')."""
    script = (
        "import resource, asad\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, resource.RLIM_INFINITY))\n"
        "learner = asad.Learner(1, states=10**6, distance='f64')\n"
        "learner.begin_episode(0)\n"
        "try:\n"
        "    for s in range(1, 10**6):\n"
        "        learner.observe(0, s)\n"
        "except MemoryError as e:\n"
        "    print('refused', learner.states, e, flush=True)\n"
        "learner.observe(0, 1)\n"
        "print('goes on', learner.states, learner.steps, flush=True)\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    refused, goes_on = proc.stdout.splitlines()
    assert "the system refused the memory" in refused, refused
    states = int(refused.split()[1])
    assert goes_on == f"goes on {states} {states}", proc.stdout


def test_save_load_and_the_cli(tmp_path, paper, paper_table, asad_bin):
    path = tmp_path / "paper.tbl"
    paper_table.save(path)
    back = asad.load(path)
    assert np.array_equal(back.raw_distances, paper_table.raw_distances)
    assert back.labels == paper_table.labels and back.world.spec == "paper-graph"
    assert back.path("C", "E").cost == 1.0
    out = subprocess.run([asad_bin, "query", str(path), "C", "E", "--json"], capture_output=True, text=True, check=True)
    q = json.loads(out.stdout)
    assert q["distance"] == 1 and q["path"] == ["C", "E"]
    ev = json.loads(subprocess.run([asad_bin, "eval", str(path), "--json"], capture_output=True, text=True, check=True).stdout)
    assert ev["evaluation"]["pairs_exact"] == ev["evaluation"]["pairs"] == 25
    # A world built in Python travels in the file: the CLI rebuilds it.
    g = asad.grid(["....", ".@@.", "...."], name="ring.map")
    tg = asad.learn(g, steps=5_000, seed=0)
    tg.save(tmp_path / "ring.tbl")
    ev = json.loads(subprocess.run([asad_bin, "eval", str(tmp_path / "ring.tbl"), "--json"], capture_output=True, text=True, check=True).stdout)
    assert ev["world"] == "ring.map:4" and ev["evaluation"]["pairs_exact"] == ev["evaluation"]["pairs"] == 100
    # And Python reads what the CLI writes.
    subprocess.run([asad_bin, "learn", "paper-graph", "--seed", "3", "-o", str(tmp_path / "cli.tbl")], capture_output=True, check=True)
    cli = asad.load(tmp_path / "cli.tbl")
    assert cli.seed == 3 and cli.distance("C", "E") == 1.0


def test_load_refuses_a_corrupt_file(tmp_path, paper_table):
    path = tmp_path / "t.tbl"
    paper_table.save(path)
    data = bytearray(path.read_bytes())
    data[40] ^= 1
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="checksum mismatch"):
        asad.load(path)
    with pytest.raises(OSError, match="no-such.tbl"):
        asad.load(tmp_path / "no-such.tbl")


# A world whose table is large enough that each step takes a while, so a long
# run is long (2880 states).
SLOW_WORLD = "grid:60x60:0.2:1"


def test_long_runs_release_the_gil():
    """While asad.learn runs, other Python threads run too."""
    w = asad.grid(SLOW_WORLD)
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=tick)
    thread.start()
    time.sleep(0.05)
    began = time.perf_counter()
    asad.learn(w, steps=60_000, seed=0)
    ended = time.perf_counter()
    stop.set()
    thread.join()
    during = [t for t in ticks if began + 0.02 < t < ended - 0.02]
    assert ended - began > 0.1, "the run was too short to tell"
    # Holding the GIL, the thread could not have ticked at all.
    assert len(during) > 10, (len(during), ended - began)


def test_a_learner_busy_in_another_thread_says_so():
    """While Learner.run runs in one thread, another thread's calls on the
    same learner are refused with a RuntimeError saying it is busy (not
    pyo3's "Already mutably borrowed"); once run returns they work."""
    w = asad.grid(SLOW_WORLD)
    learner = asad.Learner(w, seed=0)
    started = threading.Event()
    errors = []

    def run():
        started.set()
        learner.run(w, 200_000)

    thread = threading.Thread(target=run)
    thread.start()
    started.wait()
    deadline = time.perf_counter() + 10
    while not errors and thread.is_alive() and time.perf_counter() < deadline:
        try:
            learner.steps
        except RuntimeError as e:
            errors.append(e)
        time.sleep(0.001)
    assert errors, "run ended before another call was made"
    message = str(errors[0])
    assert "busy" in message and "Learner.run" in message, message
    assert "borrowed" not in message, message
    for call in [lambda: learner.table(), lambda: learner.choose(), lambda: learner.run(w, 1), lambda: learner.consolidate()]:
        if not thread.is_alive():
            break
        try:
            call()
        except RuntimeError as e:
            assert "busy" in str(e), e
    assert "asad.Learner(" in repr(learner)
    thread.join()
    assert learner.steps == 200_000
    assert "200000 steps" in repr(learner)


def test_ctrl_c_stops_a_learner_run_and_keeps_its_progress():
    w = asad.grid(SLOW_WORLD)
    learner = asad.Learner(w, seed=0)
    main = threading.main_thread().ident
    timer = threading.Timer(0.3, lambda: signal.pthread_kill(main, signal.SIGINT))
    began = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        learner.run(w, 10**12)
    stopped = time.perf_counter() - began
    timer.join()
    assert stopped < 0.3 + 1.0, stopped
    assert 0 < learner.steps < 10**12
    assert learner.table().evaluate(walks=False)["below_truth"] == 0


def test_ctrl_c_stops_asad_learn_in_a_script():
    script = (
        "import asad, sys\n"
        f"w = asad.grid({SLOW_WORLD!r})\n"
        "print('ready', flush=True)\n"
        "asad.learn(w, steps=10**12)\n"
        "print('finished', flush=True)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert time.perf_counter() - sent < 2.0
    assert proc.returncode != 0 and "finished" not in out
    assert "KeyboardInterrupt" in err


def test_defaults_agree_with_the_command_line(tmp_path, asad_bin):
    """asad.learn with no options learns, step for step, what `asad learn`
    with no options does: the same rule, explorer and consolidation."""
    import subprocess

    path = tmp_path / "cli.tbl"
    subprocess.run([asad_bin, "learn", "paper-arm:20", "--steps", "3000", "--seed", "3", "-o", str(path)], check=True, capture_output=True)
    cli = asad.load(path)
    py = asad.learn(asad.world("paper-arm:20"), steps=3_000, seed=3)
    assert (py.rule, py.explorer, py.steps) == (cli.rule, cli.explorer, cli.steps)
    assert np.array_equal(py.raw_distances, cli.raw_distances)
    assert np.array_equal(py.raw_best_actions, cli.raw_best_actions)


def test_compressed_tables_give_the_tables_moves_and_walks(tmp_path, asad_bin):
    """A .cpd made by `asad compress` answers as the table it came from."""
    table = asad.learn(asad.world("paper-arm:16"), steps=20000, seed=2)
    path = tmp_path / "arm.tbl"
    table.save(path)
    cpd_path = tmp_path / "arm.cpd"
    subprocess.run([asad_bin, "compress", str(path), "-o", str(cpd_path)], capture_output=True, check=True)
    cpd = asad.load_compressed(cpd_path)
    assert len(cpd) == len(table)
    assert 0 < cpd.file_bytes < (tmp_path / "arm.tbl").stat().st_size
    states = list(table.states)
    for source in states[::7]:
        for goal in states[::5]:
            assert cpd.best_action(int(source), int(goal)) == table.best_action(int(source), int(goal))
            if table.best_action(int(source), int(goal)) is not None:
                walked = cpd.path(int(source), int(goal))
                assert walked.states == table.path(int(source), int(goal)).states
                assert walked.cost == table.distance(int(source), int(goal))
    damaged = bytearray(cpd_path.read_bytes())
    damaged[len(damaged) // 2] ^= 1
    (tmp_path / "bad.cpd").write_bytes(bytes(damaged))
    with pytest.raises(ValueError, match="checksum"):
        asad.load_compressed(tmp_path / "bad.cpd")


def test_load_takes_a_memory_limit_in_bytes(tmp_path):
    table = asad.learn(asad.world("grid:10x10:0.2:1"), steps=2_000, seed=0)
    path = tmp_path / "t.tbl"
    table.save(path)
    assert len(asad.load(path)) == len(table)
    with pytest.raises(MemoryError):
        asad.load(path, memory_limit=1_000)


def test_run_walks_only_the_learners_own_world():
    w1 = asad.world("paper-graph")
    w2 = asad.graph([(i, a, (i + 1) % 50 if a == "x" else (i * 7) % 50) for i in range(50) for a in "xy"])
    learner = asad.Learner(w1)
    learner.run(w1, 200)
    learner.run(asad.world("paper-graph"), 100)  # the same world, another object
    with pytest.raises(ValueError, match="this Learner learns world 'paper-graph'; run walks that world only"):
        learner.run(w2, 100)
    assert learner.table().evaluate()["below_truth"] == 0
    small = asad.Learner(2, states=3)
    with pytest.raises(ValueError, match="has 50 states; this Learner was made for states=3"):
        small.run(w2, 100)
    by_hand = asad.Learner(2)
    by_hand.begin_episode(0)
    by_hand.observe(0, 1)
    with pytest.raises(ValueError, match="has observed 1 steps of an environment of its own"):
        by_hand.run(w2, 100)
    fresh = asad.Learner(2)
    assert fresh.run(w2, 100) == 100


def test_a_state_beyond_64_bits_is_out_of_range():
    w = asad.world("paper-graph")
    table = asad.learn(w, steps=500, seed=0)
    for call in (lambda: asad.learn(w, steps=10, start=2**64), lambda: table.distance(0, 2**64)):
        with pytest.raises(IndexError, match="state 18446744073709551616 out of range"):
            call()


def test_external_labels_are_what_was_asked(tmp_path):
    """An offset near 2**63 labelled state 1 '-9223372036854775808' (the sum
    wrapped); two actions of one label made a best action ambiguous."""
    learner = asad.Learner(2)
    learner.begin_episode(0)
    learner.observe(0, 1)
    table = learner.table(state_offset=2**63 - 1)
    table.save(tmp_path / "t.tbl")
    assert table.distance("9223372036854775807", "9223372036854775808") == 1
    assert asad.load(tmp_path / "t.tbl").distance("9223372036854775807", "9223372036854775808") == 1
    with pytest.raises(ValueError, match="actions 0 and 1 are both labelled 'x'"):
        learner.table(action_labels=["x", "x"])


def test_a_self_loop_that_ends_an_episode_is_learned_with_watch():
    learner = asad.Learner(1, states=1, watch=True)
    learner.begin_episode(0)
    learner.observe(0, 0)
    learner.mark_terminal()
    assert learner.table(name="x").distances().tolist() == [[1.0]]
    assert learner.detections["outcome"] == 0
