"""Pictures from Python: GIF animations of walks, and the PNG Jupyter shows."""

import struct

import pytest

import asad


def gif_frames(data):
    """The number of image descriptors in a GIF (frames), walking its blocks."""
    assert data[:6] == b"GIF89a"
    flags = data[10]
    i = 13 + (3 * 2 ** ((flags & 7) + 1) if flags & 0x80 else 0)
    frames = 0
    while data[i] != 0x3B:  # trailer
        if data[i] == 0x21:  # extension: label, then sub-blocks
            i += 2
        else:
            assert data[i] == 0x2C, f"block {data[i]:#x} at {i}"
            frames += 1
            lflags = data[i + 9]
            i += 10 + (3 * 2 ** ((lflags & 7) + 1) if lflags & 0x80 else 0)
            i += 1  # LZW minimum code size
        while data[i] != 0:
            i += data[i] + 1
        i += 1
    return frames


def test_animate_a_grid_walk_one_frame_per_step():
    w = asad.world("grid:10x10:0.2:7")
    t = asad.learn(w, steps=100_000, seed=1)
    gif = asad.render.animate(t, "0,0", "9,9", size=200)
    assert isinstance(gif, bytes)
    assert gif_frames(gif) == len(t.path("0,0", "9,9").states) == 19
    width, height = struct.unpack("<HH", gif[6:10])
    assert width >= 200 and height >= 200
    assert gif == t.animate("0,0", "9,9", size=200), "the same bytes for the same walk"


def test_animate_an_arm_side_by_side():
    w = asad.world("paper-arm:20")
    t = asad.learn(w, steps=100_000, seed=1)
    gif = asad.render.animate(t, "0,5", "10,10", size=160)
    assert gif_frames(gif) == len(t.path("0,5", "10,10").states)
    width, height = struct.unpack("<HH", gif[6:10])
    assert width > 2 * 160, "workspace and configuration space side by side"


def test_animate_refuses_clearly():
    w = asad.world("grid:10x10:0.2:7")
    t = asad.learn(w, steps=100_000, seed=1)
    with pytest.raises(KeyError):
        asad.render.animate(t, "0,0", "nowhere")
    with pytest.raises(ValueError, match="64..=4096"):
        asad.render.animate(t, "0,0", "9,9", size=10)
    g = asad.learn(asad.world("paper-graph"), steps=2_000, seed=1)
    with pytest.raises(ValueError, match="animations exist for grids, maps and arms"):
        asad.render.animate(g, "B", "D")


def test_worlds_and_tables_show_as_png_in_jupyter():
    for spec in ["grid:10x10:0.2:7", "paper-arm:20", "paper-graph"]:
        w = asad.world(spec)
        png = w._repr_png_()
        assert png[:8] == b"\x89PNG\r\n\x1a\n", spec
        width, height = struct.unpack(">II", png[16:24])
        assert width >= 480 and height >= 480, spec
    t = asad.learn(asad.world("paper-graph"), steps=2_000, seed=1)
    assert t._repr_png_() == asad.world("paper-graph")._repr_png_()
