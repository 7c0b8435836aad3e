"""asad: model-free all-source-all-destination learning.

An agent that knows only its actions explores an unknown deterministic
world once, and learns the shortest time and the best first action from
every state it visited to every other. It then reaches any goal by table
look-up. This package is the Python face of the Rust crate of the same name
(Knudsen, Hendseth, Tufte and Sandvig, *Model-Free All-Source-All-Destination
Learning as a Model for Biological Reactive Control*).

Build a world, learn it, use the table:

>>> import asad
>>> w = asad.world("paper-graph")
>>> table = asad.learn(w, steps=2_000, seed=1)
>>> table.distance("C", "E")
1.0
>>> table.path("B", "D").labels
['B', 'A', 'E', 'D']
>>> table.distances().shape         # numpy, [source, goal] by state id
(5, 5)

Gymnasium environments with discrete observations and actions:
see :mod:`asad.gym`.
"""

from __future__ import annotations

import os
from typing import Iterable, Sequence, Union

from ._asad import (
    DEFAULT_EXPLORER,
    DEFAULT_RULE,
    DEFAULT_SEED,
    DEFAULT_STEPS,
    EXPLORERS,
    RULES,
    CompressedTable,
    Learner,
    Path,
    Table,
    World,
    __version__,
    learn,
    load,
    load_compressed,
)
from . import render

__all__ = [
    "DEFAULT_EXPLORER",
    "DEFAULT_RULE",
    "DEFAULT_SEED",
    "DEFAULT_STEPS",
    "EXPLORERS",
    "RULES",
    "CompressedTable",
    "Learner",
    "Path",
    "Table",
    "World",
    "__version__",
    "arm",
    "graph",
    "grid",
    "learn",
    "load",
    "load_compressed",
    "movingai",
    "render",
    "world",
]

Label = Union[str, int]


def world(spec: Union[str, os.PathLike]) -> World:
    """A world by spec, as the ``asad`` command line takes it.

    Built-ins: ``paper-graph``, ``paper-arm[:R]``,
    ``grid:WxH[:DENSITY[:SEED]][:wrap]``. Files: ``PATH.map[:4|:8]`` (Moving
    AI map), ``PATH.toml`` (arm scene), any other path (graph file).
    """
    return World.load(os.fspath(spec))


def _token(value: Label, what: str, index: int) -> str:
    text = str(value)
    if not text or any(c.isspace() for c in text) or "#" in text:
        raise ValueError(
            f"transition {index}: {what} {text!r} is not a valid name "
            "(names are non-empty, without white space or '#')"
        )
    return text


def graph(
    transitions: Iterable[Sequence],
    *,
    name: str = "python-graph",
) -> World:
    """A graph world from its transitions.

    Each transition is ``(source, action, target)`` or
    ``(source, action, target, cost)``; states and actions are names (``str``
    or ``int``), the cost a positive number (default 1). Every action must be
    given exactly once for every state, as in graph files. State ids follow
    the order in which names first appear.

    >>> w = graph([("a", "go", "b"), ("b", "go", "a", 2.5)])
    >>> w.step("b", "go")
    (0, 2.5)
    """
    lines = []
    for i, t in enumerate(transitions):
        t = tuple(t)
        if len(t) not in (3, 4):
            raise ValueError(
                f"transition {i}: expected (source, action, target) or "
                f"(source, action, target, cost), got {t!r}"
            )
        src, act, dst = (_token(v, w, i) for v, w in zip(t[:3], ("state", "action", "state")))
        cost = ""
        if len(t) == 4 and isinstance(t[3], int) and not isinstance(t[3], bool):
            # As written, so that the crate refuses an integer a float would round.
            cost = f" {t[3]}"
        elif len(t) == 4:
            try:
                c = float(t[3])
            except (TypeError, ValueError):
                raise ValueError(f"transition {i}: cost {t[3]!r} is not a number") from None
            cost = f" {c!r}"
        lines.append(f"{src} {act} {dst}{cost}")
    _check_graph_name(name)
    return World.from_text("\n".join(lines) + "\n", name)


def _check_graph_name(name: str) -> None:
    lower = name.lower()
    if lower.endswith((".map", ".toml", ".scen")) or ".map:" in lower:
        raise ValueError(
            f"name {name!r} would be read back as another kind of world file; "
            "give a graph a name without .map, .toml or .scen"
        )


def grid(
    spec_or_rows: Union[str, Sequence[str]],
    *,
    moves: int = 4,
    name: str = "python-grid.map",
) -> World:
    """A grid world.

    - ``grid("grid:20x10:0.2:7")``: the built-in random grid (width 20,
      height 10, 20% blocked, seed 7; append ``:wrap`` for a torus).
    - ``grid(["....", ".@@.", "...."], moves=4)``: explicit rows, ``.``
      free and ``@`` blocked (any Moving AI map character). ``moves=4``:
      up/down/left/right at cost 1; ``moves=8``: diagonals too, at cost √2,
      without cutting corners. Stored as a Moving AI map named ``name``.

    States are the free cells, labelled ``"x,y"`` (column, row from the top
    left); ``World.state_at(x, y)`` and ``World.cell_of(state)`` convert.
    """
    if isinstance(spec_or_rows, str):
        if not spec_or_rows.startswith("grid:"):
            raise ValueError(
                f"{spec_or_rows!r} is not a grid spec: expected grid:WxH[:DENSITY[:SEED]][:wrap], "
                "or a list of rows"
            )
        return World.load(spec_or_rows)
    rows = list(spec_or_rows)
    if not rows:
        raise ValueError("a grid needs at least one row")
    width = len(rows[0])
    for i, r in enumerate(rows):
        if len(r) != width:
            raise ValueError(f"row {i} has {len(r)} cells, row 0 has {width}")
    text = f"type octile\nheight {len(rows)}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n"
    try:
        return movingai_text(text, moves=moves, name=name)
    except ValueError as e:
        # The map's line n + 5 is row n: name the row the caller gave.
        prefix, sep, message = str(e).partition(": ")
        line = prefix[len(name) + 1 :] if prefix.startswith(f"{name}:") else ""
        if sep and line.isdigit() and int(line) > 4:
            raise ValueError(f"row {int(line) - 5}: {message}") from None
        raise


def movingai(path: Union[str, os.PathLike], *, moves: int = 8) -> World:
    """A Moving AI benchmark map (``.map`` file): 8-connected with octile
    costs (``moves=8``) or 4-connected with unit costs (``moves=4``)."""
    if moves not in (4, 8):
        raise ValueError(f"moves={moves}: expected 4 or 8")
    return World.load(f"{os.fspath(path)}:{moves}")


def movingai_text(text: str, *, moves: int = 8, name: str = "python.map") -> World:
    """A Moving AI map from its text (see :func:`movingai`)."""
    if moves not in (4, 8):
        raise ValueError(f"moves={moves}: expected 4 or 8")
    if not name.lower().endswith(".map"):
        raise ValueError(f"name {name!r}: a map's name ends in .map")
    return World.from_text(text, f"{name}:{moves}")


def arm(scene: Union[str, os.PathLike, None] = None, *, cells: int = 64, name: str = "python-arm.toml") -> World:
    """The paper's 2-link arm.

    - ``arm()``: the paper's scene with ``cells`` cells per joint.
    - ``arm("scene.toml")`` or ``arm(pathlib.Path(...))``: a scene file.
    - ``arm(toml_text)``: a scene given as TOML text (any string with a
      newline), stored under ``name``.

    The scene format is documented in the crate (``asad::world::arm``) and
    ``docs/worlds.md``.
    """
    if scene is None:
        return World.load(f"paper-arm:{cells}")
    if isinstance(scene, str) and "\n" in scene:
        if not name.lower().endswith(".toml"):
            raise ValueError(f"name {name!r}: a scene's name ends in .toml")
        return World.from_text(scene, name)
    path = os.fspath(scene)
    if not path.lower().endswith(".toml"):
        raise ValueError(f"{path!r}: an arm scene file ends in .toml (or pass the TOML text itself)")
    return World.load(path)
