"""Building worlds from Python: graphs, grids, Moving AI maps, arm scenes."""

import math
import os
import pathlib

import numpy as np
import pytest

import asad
from conftest import REPO


def test_world_by_spec_and_its_labels():
    w = asad.world("paper-graph")
    assert (w.state_count, w.action_count, len(w)) == (5, 2, 5)
    assert sorted(w.labels) == list("ABCDE")
    assert w.actions == ["1", "2"]
    assert w.kind == "graph" and w.costs == "unit" and w.spec == "paper-graph" and w.text is None
    c = w.state("C")
    assert w.label(c) == "C"
    # C --2--> E in the paper's Figure 1.
    assert w.label(w.step("C", "2")[0]) == "E"
    assert w.step(c, 1) == w.step("C", "2")
    with pytest.raises(KeyError, match="no state labelled 'Z'"):
        w.state("Z")
    with pytest.raises(IndexError, match="states 0 to 4"):
        w.step(5, 0)
    with pytest.raises(IndexError, match="actions 0 to 1"):
        w.step(0, 2)
    with pytest.raises(ValueError, match="unknown world"):
        asad.world("no-such-world")


def test_a_missing_world_file_is_an_os_error(tmp_path):
    # A spec that names a file (an extension, a directory) whose file is
    # missing is file trouble, as asad.load's: FileNotFoundError (an
    # OSError), with the message the command line prints.
    for spec in ["nope.map", "nope.map:4", "nope.toml", "nope.txt", str(tmp_path / "nope")]:
        with pytest.raises(FileNotFoundError, match="No such file") as e:
            asad.world(spec)
        assert spec.split(":")[0] in str(e.value)
    with pytest.raises(FileNotFoundError, match="nope.map"):
        asad.movingai(tmp_path / "nope.map")
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        asad.arm(tmp_path / "nope.toml")
    # Unknown built-in names stay ValueError, as do bad built-in specs.
    for spec in ["paper-grph", "grid"]:
        with pytest.raises(ValueError, match="unknown world"):
            asad.world(spec)
    with pytest.raises(ValueError):
        asad.world("grid:0x0")
    # A file that is there but may not be read is an OSError too.
    if os.geteuid() != 0:
        locked = tmp_path / "locked.txt"
        locked.write_text("A x A\n")
        locked.chmod(0)
        with pytest.raises(PermissionError, match="locked.txt"):
            asad.world(str(locked))


def test_graph_from_transitions():
    w = asad.graph(
        [("a", "go", "b"), ("a", "stay", "a", 2), ("b", "go", "a", 0.5), ("b", "stay", "b")],
        name="tiny",
    )
    assert w.labels == ["a", "b"] and w.actions == ["go", "stay"]
    assert w.step("b", "go") == (0, 0.5)
    assert w.costs == "real"
    nxt, cost = w.transitions()
    assert nxt.tolist() == [[1, 0], [0, 1]]
    assert cost.tolist() == [[1.0, 2.0], [0.5, 1.0]]
    # The world keeps its text, so tables learned on it can be used by the CLI.
    assert w.spec == "tiny" and "b go a 0.5" in w.text
    # Integer labels are names too.
    w = asad.graph([(0, 0, 1), (1, 0, 0)])
    assert w.labels == ["0", "1"]


def test_bad_transitions_name_the_transition():
    with pytest.raises(ValueError, match="transition 1: state 'x y'"):
        asad.graph([("a", "go", "a"), ("x y", "go", "a")])
    with pytest.raises(ValueError, match="transition 0: expected"):
        asad.graph([("a", "go")])
    with pytest.raises(ValueError, match="transition 0: cost 'fast'"):
        asad.graph([("a", "go", "a", "fast")])
    # An integer cost no float holds is refused, as in a graph file (it was
    # rounded to 2**53 through float()).
    with pytest.raises(ValueError, match="cost '9007199254740993' cannot be held exactly"):
        asad.graph([("a", "go", "a", 2**53 + 1)])
    assert asad.graph([("a", "go", "a", 3)]).step("a", "go") == (0, 3.0)
    # Every action must be defined for every state: the crate's message.
    with pytest.raises(ValueError, match="state 'b' has no transition for action 'go'"):
        asad.graph([("a", "go", "b")])
    with pytest.raises(ValueError, match="another kind of world file"):
        asad.graph([("a", "go", "a")], name="g.toml")


def test_grid_from_spec_and_rows():
    g = asad.grid("grid:10x8:0.2:7")
    assert g.kind == "grid" and g.action_count == 4
    assert g.state_count == 80 - round(0.2 * 80)
    rows = ["...", ".@.", "..."]
    g = asad.grid(rows)
    assert g.state_count == 8 and g.actions == ["up", "down", "left", "right"]
    s = g.state_at(0, 0)
    assert g.cell_of(s) == (0, 0) and g.label(s) == "0,0"
    assert g.state_at(1, 1) is None
    assert g.step(s, "right")[0] == g.state_at(1, 0)
    assert g.step(s, "up") == (s, 1.0)  # a wall: stays
    g8 = asad.grid(rows, moves=8)
    assert g8.action_count == 8
    # Diagonals cost sqrt(2) and may not cut the blocked centre's corners.
    assert g8.step(g8.state_at(0, 0), "down-right")[0] == g8.state_at(0, 0)
    assert g8.step(g8.state_at(0, 1), "down-right")[0] == g8.state_at(0, 1)
    with pytest.raises(ValueError, match="row 1 has 2 cells"):
        asad.grid(["...", ".."])
    # A cell is named by the row given (it was 'python-grid.map:6', the
    # line of the map text made from the rows).
    with pytest.raises(ValueError, match=r"^row 1: unexpected 'x' in column 2: expected '\.'"):
        asad.grid(["...", ".x."])
    with pytest.raises(ValueError, match="every cell is blocked"):
        asad.grid(["@@", "@@"])
    with pytest.raises(ValueError, match="not a grid spec"):
        asad.grid("paper-graph")


def test_moving_ai_map():
    arena = REPO / "tests" / "data" / "arena.map"
    w8 = asad.movingai(arena)
    w4 = asad.movingai(str(arena), moves=4)
    free = sum(r.count(".") for r in arena.read_text().splitlines()[4:])
    assert w8.state_count == w4.state_count == free
    assert (w8.action_count, w4.action_count) == (8, 4)
    assert w8.costs == "real" and w4.costs == "unit"
    assert w8.text == arena.read_text()
    with pytest.raises(ValueError, match="expected 4 or 8"):
        asad.movingai(arena, moves=6)


def test_octile_tables_are_exact_pairs():
    # An 8-connected map learns in exact a + b*sqrt(2) distances (4 bytes).
    g8 = asad.grid(["....", ".@..", "...."], moves=8)
    t = asad.learn(g8, steps=20_000, seed=0)
    assert t.distance_type == "octile"
    raw = t.raw_distances
    n = len(t)
    assert raw.dtype == np.uint16 and raw.shape == (n, n, 2)
    assert t.raw_infinity == 65535
    rows = t.states.tolist()
    dense = t.distances()
    for i, s in enumerate(rows):
        for j, g in enumerate(rows):
            a, b = int(raw[i, j, 0]), int(raw[i, j, 1])
            assert a < 65535, "every pair is known"
            assert dense[s, g] == a + b * np.sqrt(2)
    ev = t.evaluate()
    assert ev["exact"] == ev["pairs"]


def test_arm_scenes():
    paper = asad.arm(cells=20)
    assert paper.kind == "arm" and paper.spec == "paper-arm:20" and paper.state_count == 325
    scene = REPO / "examples" / "paper-arm.toml"
    from_file = asad.arm(scene)
    from_text = asad.arm(scene.read_text())
    assert from_file.state_count == from_text.state_count == asad.arm().state_count
    i, j = from_file.cell_of(0)
    assert from_file.state_at(i, j) == 0
    with pytest.raises(ValueError, match="unknown field|unknown key|unknown"):
        asad.arm(scene.read_text() + "\n[extra]\nx = 1\n")
    with pytest.raises(ValueError, match="ends in .toml"):
        asad.arm("scene.txt")
