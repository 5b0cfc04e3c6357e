"""The gesture registry (gest_drake.core.gestures): one entry per gesture, the only place that names one."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gest_drake.core import metrics
from gest_drake.core.gestures import (GESTURES, PLOT_PATH, UNIDENTIFIED, UNIDENTIFIED_NAME,
                                      Gesture, GestureRegistry, none_of_them, paper_table2)
from gest_drake.demonstrator.gestures import MOTIONS, joint_trajectory, motion_of, sample_motion
from gest_drake.errors import InvalidArgument

PACKAGE = Path(__file__).resolve().parent.parent / "gest_drake"
REGISTRY = PACKAGE / "core" / "gestures.py"


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring constants of a module, its classes and functions."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                found.add(id(first.value))
    return found


def gesture_name_literals(path: Path, words: list[str]) -> list[tuple[int, str]]:
    """(line, text) of every string literal in ``path`` (f-string parts included, docstrings not) that
    holds one of ``words`` as a word."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    docstrings = _docstrings(tree)
    pattern = re.compile(r"(?<![\w/])(" + "|".join(re.escape(w) for w in words) + r")(?![\w/])", re.IGNORECASE)
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings
            and pattern.search(node.value)]


def test_printing_the_registry_lists_the_four_gestures():
    out = subprocess.run([sys.executable, "-c", "import gest_drake.core.gestures as g; print(g.GESTURES)"],
                         capture_output=True, text=True, check=True, cwd=PACKAGE.parent).stdout
    assert out.strip() == "GESTURES(1: greeting, 2: fanning, 3: rotating, 4: closer/away)"


def test_one_name_and_one_slug_per_gesture():
    assert GESTURES.ids == (1, 2, 3, 4)
    assert [g.name for g in GESTURES] == ["greeting", "fanning", "rotating", "closer/away"]
    assert [g.slug for g in GESTURES] == ["greeting", "fanning", "rotating", "closer_away"]
    assert GESTURES.name(UNIDENTIFIED) == UNIDENTIFIED_NAME == "unidentified"
    assert GESTURES.name(4) == "closer/away" and GESTURES.name(np.int64(2)) == "fanning"
    assert none_of_them() == "none of the four"


def test_no_module_but_the_registry_holds_a_gesture_name_as_a_literal(tmp_path):
    words = [g.name for g in GESTURES] + [g.slug for g in GESTURES]
    # the check itself finds what it should, and leaves docstrings and other words alone
    probe = "'''greeting is documented'''\nx = 'a fanning take'\ny = f'{x} closer/away'\nz = 'rotatingly'\n"
    sample = tmp_path / "probe.py"
    sample.write_text(probe)
    assert [line for line, _ in gesture_name_literals(sample, words)] == [2, 3]
    offenders = {str(path.relative_to(PACKAGE.parent)): found for path in sorted(PACKAGE.rglob("*.py"))
                 if path != REGISTRY and (found := gesture_name_literals(path, words))}
    assert not offenders, f"gesture names spelt outside gest_drake/core/gestures.py: {offenders}"


def test_the_paper_figures_are_seed_000s_tables():
    assert [g.paper.table1 for g in GESTURES] == [86.0, 79.5, 71.8, 77.2]
    assert [g.paper.imitation_yes for g in GESTURES] == [75.0, 79.4, 88.0, 44.0]
    assert paper_table2().shape == (4, 5) and not paper_table2().flags.writeable


def test_every_gesture_has_a_motion_of_the_demonstrator():
    for gesture in GESTURES:
        assert gesture.motion in MOTIONS
        motion = sample_motion(gesture.id, np.random.default_rng(0))
        q = joint_trajectory(gesture.id, motion, np.linspace(0, motion.duration_s, 30))
        assert q.shape == (30, 6) and np.ptp(q, axis=0).max() > 0.1  # it moves
    with pytest.raises(ValueError, match="gesture must be one of"):
        motion_of(9)


def test_a_gesture_is_added_for_a_block_and_checked():
    def fit(path_xy, size, times, config):
        return metrics.greeting_indicator(path_xy, config)

    entry = Gesture(7, "waving", "waving", motion="forearm_swing", fit=fit, plot=PLOT_PATH)
    with GESTURES.added(entry):
        assert GESTURES.ids == (1, 2, 3, 4, 7) and GESTURES[7] is entry and 7 in GESTURES
        assert none_of_them() == "none of the five"
    assert GESTURES.ids == (1, 2, 3, 4) and 7 not in GESTURES
    registry = GestureRegistry()
    registry.register(entry)
    for bad, message in [(Gesture(7, "other", "other", "m", fit), "id 7 is taken"),
                         (Gesture(0, "zero", "zero", "m", fit), "id must be an integer >= 1"),
                         (Gesture(8, "waving", "w2", "m", fit), "is taken by gesture 7"),
                         (Gesture(8, "Eight", "Eight!", "m", fit), "slug must be"),
                         (Gesture(8, "eight", "eight", "m", fit, plot="bars"), "plot must be one of")]:
        with pytest.raises(InvalidArgument, match=message):
            registry.register(bad)
    assert registry.ids == (7,)
