"""The gesture registry: every gesture the system knows, in one place (core: numpy only, no pydrake).

One :class:`Gesture` entry per gesture holds its id (the label in datasets, models and tables), its
display name and a file-safe slug, the key of the demonstrator's motion that performs it (the motion
itself is registered by ``gest_drake.demonstrator.gestures``, which core does not import), its seed 000
Table 1 indicator (a shape fit of the path or of the hand size over time), what the report plots for
it, and seed 000's published figures. Every other module iterates over :data:`GESTURES` rather than
naming gestures, so adding one is one entry (plus its motion and its indicator)::

    from gest_drake.core.gestures import GESTURES, Gesture, PLOT_PATH
    from gest_drake.demonstrator.gestures import MOTIONS, periodic_motion

    MOTIONS["hand_wiggle"] = periodic_motion(pose=[0.9, 0.3, 0.0, 1.3, 0.0, 0.0],
                                             amplitude=[0.0, 0.0, 0.0, 0.0, 0.6, 0.0])
    GESTURES.register(Gesture(5, "wiggling", "wiggling", motion="hand_wiggle", fit=my_fit, plot=PLOT_PATH))

(:meth:`GestureRegistry.added` adds an entry for the duration of a ``with`` block; worker processes
started by ``--jobs N`` import the package afresh, so a gesture added at run time needs ``jobs=1`` or a
module that registers it on import.)

Label 0 is "unidentified" (the classifier's answer far from every gesture, and the label of random
motion and of the real clips that show none of the gestures): :data:`UNIDENTIFIED`,
:data:`UNIDENTIFIED_NAME`, :func:`none_of_them`.
"""

from __future__ import annotations

import numbers
import re
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

from gest_drake.core import metrics
from gest_drake.errors import InvalidArgument

UNIDENTIFIED = 0
UNIDENTIFIED_NAME = "unidentified"
# What the report plots for a gesture: its path in the image with the fitted curves, or the hand's
# apparent size sqrt(area) over time with the fitted curves.
PLOT_PATH = "path"
PLOT_SIZE = "size"
PLOTS = (PLOT_PATH, PLOT_SIZE)
_SLUG = re.compile(r"^[a-z0-9_]+$")


@dataclass(frozen=True)
class PaperFigures:
    """Seed 000's published figures for one gesture (percent).

    Attributes:
        table1: Table 1, average indicator over the 23 executions.
        table1_std, table1_max, table1_min: Table 1's other columns.
        recognition: Table 2's diagonal: the poll identified the robot's imitation correctly.
        table2_row: Table 2's row: identified as each of the paper's gestures (in id order), then
            "unidentified gesture" (the poll's "other").
        imitation_yes: Table 3, YES to "Do you consider that the robot imitated the gesture?".
    """

    table1: float
    table1_std: float
    table1_max: float
    table1_min: float
    recognition: float
    table2_row: tuple[float, ...]
    imitation_yes: float


def _no_curves(fit) -> list[np.ndarray]:
    return []


@dataclass(frozen=True)
class Gesture:
    """One gesture.

    Attributes:
        id: its label, an integer >= 1 (0 is unidentified).
        name: display name (tables, plots, messages).
        slug: file-safe name (lower-case letters, digits, underscores): file names, JSON keys of files.
        motion: key of the demonstrator's motion that performs it (gest_drake.demonstrator.gestures.MOTIONS).
        fit: its Table 1 indicator: ``fit(path_xy, size, times, config)`` -> a fit whose ``.score`` is in
            [0, 100]; path_xy (T, 2) image frame px (checked), size (T,) apparent hand area px^2 (given
            when ``uses_size``), times (T,) s or None, config a metrics.IndicatorConfig.
        plot: what the report plots: PLOT_PATH (y against x) or PLOT_SIZE (sqrt(area) against time).
        curves: the fit's fitted curves to draw, ``curves(fit)`` -> list of (N, 2) arrays in the plot's axes.
        uses_size: whether the indicator needs the hand size (then it is required, one value per point).
        shape: the shape the indicator fits, in words (the report's Table 1 caption).
        paper: seed 000's figures for it, or None for a gesture the paper did not have.
    """

    id: int
    name: str
    slug: str
    motion: str
    fit: Callable[..., Any]
    plot: str = PLOT_PATH
    curves: Callable[[Any], list] = _no_curves
    uses_size: bool = False
    shape: str = ""
    paper: PaperFigures | None = None

    def indicator(self, path_xy: np.ndarray, size: np.ndarray | None = None, times: np.ndarray | None = None,
                  config: metrics.IndicatorConfig | None = None) -> float:
        """Seed 000's Table 1 indicator of one execution, percent in [0, 100].

        Raises:
            InvalidArgument: malformed inputs, or no (or a mismatched) size when the indicator needs it.
        """
        config = metrics.indicator_config(config)
        path = metrics.check_path(path_xy, config)
        if self.uses_size:
            if size is None:
                raise InvalidArgument("size", f"is required for gesture {self.id} ({self.name}): the hand area "
                                      "per frame")
            if np.shape(size) != (path.shape[0],):
                raise InvalidArgument("size", f"must have one value per path point, shape ({path.shape[0]},), "
                                      f"not {np.shape(size)}")
        return float(self.fit(path, size, times, config).score)


class GestureRegistry:
    """The gestures in id order; iterate over it, look one up by id, add or remove one."""

    def __init__(self, entries=()):
        self._entries: dict[int, Gesture] = {}
        for entry in entries:
            self.register(entry)

    # -------------------------------------------------------------------------------- reading

    def __iter__(self) -> Iterator[Gesture]:
        return iter(self._entries[g] for g in sorted(self._entries))

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, gesture) -> bool:
        if isinstance(gesture, Gesture):
            return self._entries.get(gesture.id) == gesture
        return _is_id(gesture) and int(gesture) in self._entries

    def __getitem__(self, gesture_id) -> Gesture:
        if gesture_id not in self:
            raise KeyError(gesture_id)
        return self._entries[int(gesture_id)]

    def __repr__(self) -> str:
        return "GESTURES(" + ", ".join(f"{g.id}: {g.name}" for g in self) + ")"

    @property
    def ids(self) -> tuple[int, ...]:
        """The gesture ids in order, e.g. (1, 2, 3, 4)."""
        return tuple(sorted(self._entries))

    def name(self, gesture_id) -> str:
        """The display name of a gesture id, UNIDENTIFIED_NAME for 0 (and any id that is not a gesture)."""
        return self._entries[int(gesture_id)].name if gesture_id in self else UNIDENTIFIED_NAME

    def names(self) -> list[str]:
        """The display names in id order."""
        return [g.name for g in self]

    def check(self, gesture_id, argument: str = "gesture") -> Gesture:
        """The entry of ``gesture_id``, or InvalidArgument naming ``argument``."""
        if isinstance(gesture_id, bool) or gesture_id not in self:
            raise InvalidArgument(argument, f"must be one of {self.ids}, not {gesture_id!r}")
        return self._entries[int(gesture_id)]

    def describe(self) -> str:
        """"1 greeting, 2 fanning, ..." (help texts)."""
        return ", ".join(f"{g.id} {g.name}" for g in self)

    def with_paper_figures(self) -> list[Gesture]:
        """The gestures seed 000 reports on (those with ``paper`` figures), in id order."""
        return [g for g in self if g.paper is not None]

    # -------------------------------------------------------------------------------- changing

    def register(self, gesture: Gesture) -> Gesture:
        """Adds an entry (checked: a new id >= 1, a new name and slug, a known plot kind)."""
        if not isinstance(gesture, Gesture):
            raise InvalidArgument("gesture", f"must be a Gesture, not {type(gesture).__name__}")
        if not _is_id(gesture.id) or int(gesture.id) < 1:
            raise InvalidArgument("gesture", f"id must be an integer >= 1 (0 is unidentified), not {gesture.id!r}")
        if gesture.id in self._entries:
            raise InvalidArgument("gesture", f"id {gesture.id} is taken by {self._entries[gesture.id].name!r}")
        if not _SLUG.match(str(gesture.slug)):
            raise InvalidArgument("gesture", f"slug must be lower-case letters, digits and underscores, not "
                                  f"{gesture.slug!r}")
        for other in self:
            if gesture.name == other.name or gesture.slug == other.slug:
                raise InvalidArgument("gesture", f"name {gesture.name!r} or slug {gesture.slug!r} is taken by "
                                      f"gesture {other.id}")
        if gesture.name == UNIDENTIFIED_NAME:
            raise InvalidArgument("gesture", f"name {UNIDENTIFIED_NAME!r} means label 0")
        if gesture.plot not in PLOTS:
            raise InvalidArgument("gesture", f"plot must be one of {PLOTS}, not {gesture.plot!r}")
        self._entries[int(gesture.id)] = gesture
        return gesture

    def unregister(self, gesture_id: int) -> Gesture:
        """Removes an entry and returns it."""
        return self._entries.pop(self.check(gesture_id).id)

    @contextmanager
    def added(self, gesture: Gesture) -> Iterator[Gesture]:
        """``with GESTURES.added(entry):`` the entry is registered inside the block only."""
        self.register(gesture)
        try:
            yield gesture
        finally:
            self._entries.pop(gesture.id, None)


def _is_id(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def none_of_them() -> str:
    """How label 0 reads for a clip that shows none of the gestures: "none of the four"."""
    words = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}
    return f"none of the {words.get(len(GESTURES), str(len(GESTURES)))}"


# ------------------------------------------------------------------------------------ the indicators

def _greeting_fit(path_xy, size, times, config):
    return metrics.greeting_indicator(path_xy, config)


def _fanning_fit(path_xy, size, times, config):
    return metrics.fanning_indicator(path_xy, config)


def _rotating_fit(path_xy, size, times, config):
    return metrics.rotating_indicator(path_xy, config)


def _closer_away_fit(path_xy, size, times, config):
    return metrics.closer_away_indicator(size, times, config)


def _stroke_curves(fit) -> list[np.ndarray]:
    return fit.stroke_curves(60)


def _ellipse_curve(fit) -> list[np.ndarray]:
    return [fit.curve(120)]


def _cycle_curves(fit) -> list[np.ndarray]:
    return fit.cycle_curves(60)


# ------------------------------------------------------------------------------------ the four gestures

# Seed 000, Tables 1-3. Table 2's columns: identified as gesture 1, 2, 3, 4, "unidentified gesture".
GESTURES = GestureRegistry([
    Gesture(1, "greeting", "greeting", motion="forearm_swing", fit=_greeting_fit, plot=PLOT_PATH,
            curves=_stroke_curves, shape="two parabolas, y dependent",
            paper=PaperFigures(86.0, 9.6, 100.0, 62.0, recognition=62.0, table2_row=(62.0, 17.9, 1.6, 14.1, 4.4),
                               imitation_yes=75.0)),
    Gesture(2, "fanning", "fanning", motion="hand_fan", fit=_fanning_fit, plot=PLOT_PATH,
            curves=_stroke_curves, shape="two parabolas, x dependent",
            paper=PaperFigures(79.5, 12.4, 100.0, 58.1, recognition=63.0, table2_row=(18.5, 63.0, 1.6, 11.4, 5.4),
                               imitation_yes=79.4)),
    Gesture(3, "rotating", "rotating", motion="arm_circle", fit=_rotating_fit, plot=PLOT_PATH,
            curves=_ellipse_curve, shape="an ellipse",
            paper=PaperFigures(71.8, 15.5, 98.0, 41.2, recognition=83.2, table2_row=(7.6, 1.6, 83.2, 3.3, 4.4),
                               imitation_yes=88.0)),
    Gesture(4, "closer/away", "closer_away", motion="reach_along_ray", fit=_closer_away_fit, plot=PLOT_SIZE,
            curves=_cycle_curves, uses_size=True, shape="a Gaussian of size over time",
            paper=PaperFigures(77.2, 17.1, 100.0, 47.4, recognition=39.7, table2_row=(8.7, 4.4, 7.1, 39.7, 40.2),
                               imitation_yes=44.0)),
])

# The report's neuron figure (seed 000's Figure 1) shows a take of this gesture: a circling hand's flow
# turns through every direction, so every pattern angle responds at some point.
NEURON_FIGURE_GESTURE = 3

# Mean of seed 000's four Table 1 averages (78.625; the paper does not print it).
PAPER_TABLE1_MEAN = 78.6


def paper_table2() -> np.ndarray:
    """Seed 000's Table 2 (rows: the paper's gestures performed; columns: identified as each, then
    unidentified), percent, read-only."""
    table = np.array([g.paper.table2_row for g in GESTURES.with_paper_figures()])
    table.setflags(write=False)
    return table


def indicator(gesture: int, path_xy: np.ndarray, size: np.ndarray | None = None, times: np.ndarray | None = None,
              config: metrics.IndicatorConfig | None = None) -> float:
    """Seed 000's Table 1 indicator of one execution of gesture ``gesture`` (an id), percent in [0, 100].

    Raises:
        InvalidArgument: an unknown gesture, malformed inputs, or no size for a gesture that needs it.
    """
    return GESTURES.check(gesture).indicator(path_xy, size, times, config)
