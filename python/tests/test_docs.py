"""The examples in the package's docstrings run and say what they show."""

import doctest

import pytest

import asad


def test_package_docstring_examples():
    failed, attempted = doctest.testmod(asad, verbose=False)
    assert attempted > 0 and failed == 0


def test_gym_docstring_examples():
    pytest.importorskip("gymnasium")
    import asad.gym

    failed, attempted = doctest.testmod(asad.gym, verbose=False)
    assert attempted > 0 and failed == 0


def test_render_docstring_examples():
    import asad.render

    failed, attempted = doctest.testmod(asad.render, verbose=False)
    assert attempted > 0 and failed == 0
