"""PerceptionConfig: everything that decides what the perception chain sees, in one object.

Every job (observe, train, imitate, evaluate, figure, bench) takes one and hands it to
gest_drake.diagrams.build_perception_diagram, so the colour model (skin or the paper's blue glove), the
tracker and its settings, the flow, the neurons and the motion history's memory are the same wherever a
video is observed. A trained model records its config (``model.info["perception"]``,
:meth:`PerceptionConfig.to_json`), and imitate and evaluate use it by default
(:meth:`PerceptionConfig.of_model`).

The tracker is SSGA-1 unless ``tracker`` names another: a function ``(config, source_name) -> Tracker``
(gest_drake.core.tracking.Tracker), called once per video with the video's name (its path for a file),
so a tracker may read something that belongs to that video (gest_drake.core.tracking.MaskTracker.of_take).
Parallel jobs pickle the config: the function must be importable (defined at a module's top level).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

from gest_drake.core.flow import FlowConfig
from gest_drake.core.hand import ColourModel, HandConfig
from gest_drake.core.mhi import PAPER_DURATION
from gest_drake.core.neurons import NeuronConfig
from gest_drake.core.view import ViewConfig
from gest_drake.errors import GestDrakeError, InvalidArgument

COLOUR_MODELS: dict[str, Callable[[], ColourModel]] = {"skin": ColourModel.skin, "glove": ColourModel.glove}


def ssga1_tracker(config: "PerceptionConfig", source_name: str = ""):
    """The default tracker: SSGA-1 with the config's hand settings, colour model and seed ("skin" is the
    tracker's own default skin model, which it may calibrate on the person's face)."""
    from gest_drake.core.tracking import SSGA1Tracker

    colour = None if isinstance(config.colour, str) and config.colour == "skin" else config.colour_model()
    return SSGA1Tracker(config.hand, colour, config.seed)


def mask_tracker_of_take(config: "PerceptionConfig", source_name: str):
    """A tracker factory reading each dataset video's true hand masks (gest_drake.core.tracking.MaskTracker)."""
    from gest_drake.core.tracking import MaskTracker

    return MaskTracker.of_take(source_name)


@dataclass(frozen=True)
class PerceptionConfig:
    """The settings of hand_segmenter -> affine_flow -> tuned_neurons -> motion_history.

    Attributes:
        hand: the SSGA-1 tracker's settings (gest_drake.core.hand.HandConfig).
        colour: "skin" (the tracker's default skin model, which SSGA-1 calibrates on the person's face
            where it finds one), "glove" (the paper's blue glove) or a gest_drake.core.hand.ColourModel
            (used as it is).
        flow: the affine flow's settings (gest_drake.core.flow.FlowConfig).
        neurons: receptive fields and tuning (gest_drake.core.neurons.NeuronConfig).
        mhi_duration: the motion history's memory, frames at 30 fps (seed 000: 5, i.e. 1/6 s; a video at
            fps f keeps it for mhi_duration * f / 30 frames, gest_drake.core.mhi.frames_of_memory).
        view: how the working view is chosen (gest_drake.core.view.ViewConfig: black bars, the person's
            scale, the largest working height).
        seed: the tracker's seed.
        tracker: ``(config, source_name) -> Tracker``; None: SSGA-1 (:func:`ssga1_tracker`).
    """

    hand: HandConfig = field(default_factory=HandConfig)
    colour: str | ColourModel = "skin"
    flow: FlowConfig = field(default_factory=FlowConfig)
    neurons: NeuronConfig = field(default_factory=NeuronConfig)
    mhi_duration: int = PAPER_DURATION
    seed: int = 0
    tracker: Callable | None = None
    view: ViewConfig = field(default_factory=ViewConfig)

    def __post_init__(self):
        if isinstance(self.colour, str) and self.colour not in COLOUR_MODELS:
            raise InvalidArgument("colour", f"must be one of {', '.join(COLOUR_MODELS)} or a ColourModel, "
                                  f"not {self.colour!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidArgument("seed", f"must be a non-negative integer, not {self.seed!r}")
        if isinstance(self.mhi_duration, bool) or not isinstance(self.mhi_duration, int) or self.mhi_duration < 1:
            raise InvalidArgument("mhi_duration", f"must be a positive number of frames, not {self.mhi_duration!r}")

    @property
    def colour_name(self) -> str:
        return self.colour if isinstance(self.colour, str) else self.colour.name

    def colour_model(self) -> ColourModel:
        return COLOUR_MODELS[self.colour]() if isinstance(self.colour, str) else self.colour

    def make_tracker(self, source_name: str = ""):
        """A new tracker for one video (named ``source_name``)."""
        return (self.tracker or ssga1_tracker)(self, str(source_name))

    def replace(self, **changes) -> "PerceptionConfig":
        return dataclasses.replace(self, **changes)

    def with_seed(self, seed: int | None) -> "PerceptionConfig":
        """This config with tracker seed ``seed`` (unchanged when None)."""
        return self if seed is None or seed == self.seed else dataclasses.replace(self, seed=seed)

    def to_json(self) -> dict:
        """What a model's manifest records: the colour model's name, the settings that differ from the
        defaults, the MHI memory and the tracker's name (a custom tracker is recorded, not restored)."""
        out = dict(colour=self.colour_name, mhi_duration=self.mhi_duration,
                   tracker="ssga1" if self.tracker is None else _qualified_name(self.tracker))
        for key, value in (("hand", self.hand), ("flow", self.flow), ("neurons", self.neurons), ("view", self.view)):
            changed = _changed_fields(value)
            if changed:
                out[key] = changed
        return out

    @classmethod
    def from_json(cls, data: dict, where: str = "perception settings") -> "PerceptionConfig":
        """The config :meth:`to_json` recorded (SSGA-1 whatever tracker it names; seed 0).

        Raises:
            GestDrakeError: a colour model or a setting this version does not know, naming ``where``.
        """
        if not isinstance(data, dict):
            raise GestDrakeError(f"{where}: expected an object, not {type(data).__name__}")
        colour = data.get("colour", "skin")
        if colour not in COLOUR_MODELS:
            raise GestDrakeError(f"{where}: colour model {colour!r} cannot be restored (known: "
                                 f"{', '.join(COLOUR_MODELS)}); pass the colour model explicitly")
        parts = {}
        for key, kind in (("hand", HandConfig), ("flow", FlowConfig), ("neurons", NeuronConfig), ("view", ViewConfig)):
            parts[key] = _restored(kind, data.get(key, {}), f"{where}: {key}")
        try:
            return cls(colour=colour, mhi_duration=int(data.get("mhi_duration", PAPER_DURATION)), **parts)
        except (TypeError, ValueError, InvalidArgument) as error:
            raise GestDrakeError(f"{where}: {error}") from None

    @classmethod
    def of_model(cls, model, seed: int | None = None) -> "PerceptionConfig":
        """The config a model was trained with (``model.info["perception"]``; the defaults for a model that
        records none), with tracker seed ``seed`` when given."""
        recorded = (getattr(model, "info", None) or {}).get("perception")
        config = cls() if recorded is None else cls.from_json(recorded, f"{getattr(model, 'folder', 'model')}: "
                                                                        "perception")
        return config.with_seed(seed)


def _qualified_name(function) -> str:
    return f"{getattr(function, '__module__', '?')}:{getattr(function, '__qualname__', repr(function))}"


def _changed_fields(config) -> dict:
    default = type(config)()
    return {f.name: _jsonable(getattr(config, f.name)) for f in dataclasses.fields(config)
            if getattr(config, f.name) != getattr(default, f.name)}


def _jsonable(value):
    return list(value) if isinstance(value, tuple) else value


def _restored(kind, fields: dict, where: str):
    if not isinstance(fields, dict):
        raise GestDrakeError(f"{where}: expected an object of settings")
    known = {f.name: f for f in dataclasses.fields(kind)}
    unknown = sorted(set(fields) - set(known))
    if unknown:
        raise GestDrakeError(f"{where}: setting {unknown[0]!r} is unknown to this gest-drake; train the model again")
    default = kind()
    values = {name: (tuple(value) if isinstance(getattr(default, name), tuple) else value)
              for name, value in fields.items()}
    return kind(**values)
