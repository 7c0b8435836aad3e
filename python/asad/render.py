"""Pictures of worlds and walks, from the crate's ``render`` module.

>>> import asad
>>> w = asad.world("grid:10x10:0.2:7")
>>> t = asad.learn(w, steps=100_000, seed=1)
>>> gif = asad.render.animate(t, "0,0", "9,9", size=200)
>>> gif[:6]
b'GIF89a'

In Jupyter, a ``World`` or a ``Table`` shows as a picture by itself
(``_repr_png_``). To show an animation there:
``IPython.display.Image(asad.render.animate(t, a, b))``.
"""

from __future__ import annotations

from typing import Union

from ._asad import Table

State = Union[int, str]

__all__ = ["animate"]


def animate(table: Table, from_: State, to: State, *, size: int = 360) -> bytes:
    """A GIF animation of the agent following ``table`` from ``from_`` to ``to``.

    One frame at the start, then one per step (at most 400, evenly spaced
    for longer walks); the path is drawn up to where the agent is, and the
    agent is a magenta disc in the cells. An arm shows its workspace (the arm
    moving) and its configuration space (the dot moving) side by side, each
    ``size`` pixels (64 to 4096). The walk is the table's own, Lyapunov
    checked as ``Table.path`` does.

    Raises ``KeyError`` for an unknown state, ``ValueError`` when the table
    knows no path or the world has no picture (graphs are not animated), and
    the error of ``Table.world`` for a table of an external environment.
    """
    return table.animate(from_, to, size=size)
