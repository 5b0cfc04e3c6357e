"""One take of the simulated demonstrator: everything that varies from take to take, drawn from a seed.

A :class:`TakeSpec` is plain data (it goes into the dataset's manifest as JSON) and fully determines the
rendered video and its ground truth: the same spec renders the same frames, bit for bit.
"""

from __future__ import annotations

import colorsys
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from gest_drake.core.gestures import GESTURES
from gest_drake.demonstrator.gestures import RANDOM, MotionParams, sample_motion

DEFAULT_SIZE = (160, 120)
DEFAULT_FPS = 30.0
FOV_Y_DEG = 45.0
GLOVE_RGB = (0.10, 0.22, 0.80)  # seed 001, section 2.1: the demonstrator wears a blue glove

# Skin tones from light to dark (linear RGB in [0, 1]); a take interpolates between neighbours.
_SKIN_TONES = np.array([
    [0.95, 0.78, 0.68],
    [0.88, 0.66, 0.54],
    [0.76, 0.55, 0.42],
    [0.60, 0.42, 0.31],
    [0.45, 0.31, 0.23],
])


@dataclass(frozen=True)
class Clutter:
    """A background object: shape "box" | "cylinder" | "sphere", size (m, 3), position (m, world), rgb."""

    shape: str
    size: tuple
    position: tuple
    yaw: float
    rgb: tuple


@dataclass(frozen=True)
class TakeSpec:
    """Everything that one take varies, in world frame W of models/demonstrator.sdf (z up, the person
    faces -y, the camera stands on the -y side looking at the person).

    Attributes:
        take_id: unique name within a dataset, used for its file names.
        gesture: a gesture id (gest_drake.core.gestures.GESTURES) or "random".
        split: "train" or "validation".
        seed: the take's own seed (also seeds the sensor noise).
        width, height, fps: video format.
        arm_scale, body_scale, hand_scale: demonstrator proportions relative to the shipped model.
        skin_rgb, shirt_rgb, glove: colours; with ``glove`` the hand is blue (seed 001).
        hand_color: if set, the hand's colour regardless of skin and glove (tests use a flat colour).
        motion: the gesture's performance (speed, amplitude, cycles, start pose).
        camera_distance: metres from the look-at point; camera_yaw, camera_pitch: small change of
            viewpoint about the look-at point, radians; look_at: world point the camera aims at.
        fov_y_deg: vertical field of view.
        key_light_direction (world), key_light_intensity, fill_light_intensity, light_rgb: lighting.
        background_rgb: wall colour; clutter: objects in front of the wall.
        noise_sigma: standard deviation of the additive Gaussian sensor noise, grey levels (0-255).
        gain_jitter: per-frame relative exposure flicker (standard deviation).
        realism: None for a default take; for a realistic one (``--realism``), what it adds: body,
            room, motion blur and the webcam pipeline (gest_drake.demonstrator.webcam.Realism).
    """

    take_id: str
    gesture: object
    split: str
    seed: int
    width: int = DEFAULT_SIZE[0]
    height: int = DEFAULT_SIZE[1]
    fps: float = DEFAULT_FPS
    arm_scale: float = 1.0
    body_scale: float = 1.0
    hand_scale: float = 1.0
    skin_rgb: tuple = tuple(_SKIN_TONES[1])
    shirt_rgb: tuple = (0.20, 0.35, 0.55)
    glove: bool = False
    hand_color: tuple | None = None
    motion: MotionParams = field(default_factory=lambda: MotionParams(1.0, 1.0, 2.0, 0.0))
    camera_distance: float = 1.6
    camera_yaw: float = 0.0
    camera_pitch: float = 0.0
    look_at: tuple = (-0.22, 0.0, 1.30)
    fov_y_deg: float = FOV_Y_DEG
    key_light_direction: tuple = (0.3, 1.0, -0.5)
    key_light_intensity: float = 0.8
    fill_light_intensity: float = 0.35
    light_rgb: tuple = (1.0, 1.0, 1.0)
    background_rgb: tuple = (0.80, 0.80, 0.78)
    clutter: tuple = ()
    noise_sigma: float = 2.0
    gain_jitter: float = 0.01
    realism: object = None

    @property
    def hand_rgb(self) -> tuple:
        if self.hand_color is not None:
            return self.hand_color
        return GLOVE_RGB if self.glove else self.skin_rgb

    @property
    def num_frames(self) -> int:
        return max(1, int(round(self.motion.duration_s * self.fps)))

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def to_json(self) -> dict:
        data = asdict(self)
        data["motion"] = self.motion.to_json()
        del data["realism"]  # a default take's JSON stays what it was before realistic takes existed
        if self.realism is not None:
            data["realism"] = self.realism.to_json()
        return data

    @classmethod
    def from_json(cls, data: dict) -> "TakeSpec":
        data = dict(data)
        realism = data.pop("realism", None)
        data["motion"] = MotionParams.from_json(data["motion"])
        data["clutter"] = tuple(Clutter(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in c.items()})
                                for c in data.get("clutter", ()))
        for key, value in list(data.items()):
            if isinstance(value, list):
                data[key] = tuple(value)
        if realism is not None:
            from gest_drake.demonstrator.webcam import Realism

            data["realism"] = Realism.from_json(realism)
        return cls(**data)


def take_seed(dataset_seed: int, gesture, index: int) -> int:
    """The seed of take ``index`` of ``gesture`` in a dataset: independent of how many takes there are."""
    code = 0 if gesture == RANDOM else NONE_SEED_CODE if gesture == "none" else int(gesture)
    return int(np.random.SeedSequence([int(dataset_seed), code, int(index)]).generate_state(1)[0])


NONE_SEED_CODE = 1000  # take_seed's code of the negatives (gesture "none"), apart from any gesture id


def _random_colour(rng: np.random.Generator, avoid_hue_deg=(0.0, 50.0), sat=(0.2, 0.8), val=(0.25, 0.9)):
    """An HSV colour whose hue avoids skin's (so skin and glove stay the only skin-like colours)."""
    lo, hi = avoid_hue_deg
    hue = rng.uniform(hi, 360.0 + lo) % 360.0
    return tuple(float(c) for c in colorsys.hsv_to_rgb(hue / 360.0, rng.uniform(*sat), rng.uniform(*val)))


def sample_take(take_id: str, gesture, split: str, seed: int, width: int = DEFAULT_SIZE[0],
                height: int = DEFAULT_SIZE[1], fps: float = DEFAULT_FPS, glove: bool = False,
                realism: bool = False, mixed_format: bool = False) -> TakeSpec:
    """Draws a take of ``gesture`` from ``seed``: body, motion, camera, lighting, colours, clutter, noise.

    With ``realism`` the take is filmed like webcam footage (gest_drake.demonstrator.webcam): drawn from a
    second generator of the same seed on top of the default draws, which stay as they are. With
    ``mixed_format`` too, the take draws its size (160x120 to 640x480) and frame rate (15-30 fps)
    instead of taking ``width``, ``height`` and ``fps``.
    """
    if gesture != RANDOM and gesture not in GESTURES:
        raise ValueError(f"gesture must be one of {GESTURES.ids} or {RANDOM!r}, not {gesture!r} (negatives: "
                         "sample_negative_take)")
    rng = np.random.default_rng(seed)
    body_scale = float(rng.uniform(0.9, 1.1))
    arm_scale = float(body_scale * rng.uniform(0.93, 1.07))
    hand_scale = float(arm_scale * rng.uniform(0.95, 1.1))
    tone = rng.uniform(0, len(_SKIN_TONES) - 1)
    i = min(int(tone), len(_SKIN_TONES) - 2)
    skin = (1 - (tone - i)) * _SKIN_TONES[i] + (tone - i) * _SKIN_TONES[i + 1]
    skin = np.clip(skin * rng.uniform(0.97, 1.03, size=3), 0, 1)
    motion = sample_motion(gesture, rng)
    look_at = (float(-0.22 * body_scale + rng.uniform(-0.04, 0.04)), 0.0,
               float(1.30 * body_scale + rng.uniform(-0.04, 0.04)))
    n_clutter = 0 if rng.random() < 0.3 else int(rng.integers(3, 9))
    clutter = []
    for _ in range(n_clutter):
        shape = str(rng.choice(["box", "cylinder", "sphere"]))
        size = tuple(float(s) for s in rng.uniform(0.08, 0.4, size=3))
        position = (float(rng.uniform(-1.3, 1.0)), float(rng.uniform(0.5, 1.2)), float(rng.uniform(0.5, 2.3)))
        clutter.append(Clutter(shape, size, position, float(rng.uniform(0, np.pi)), _random_colour(rng)))
    key_dir = np.array([rng.uniform(-0.6, 0.6), 1.0, rng.uniform(-0.9, -0.2)])
    spec = TakeSpec(
        take_id=take_id, gesture=gesture, split=split, seed=int(seed), width=int(width), height=int(height),
        fps=float(fps), arm_scale=arm_scale, body_scale=body_scale, hand_scale=hand_scale,
        skin_rgb=tuple(float(c) for c in skin), shirt_rgb=_random_colour(rng, sat=(0.3, 0.9), val=(0.2, 0.7)),
        glove=bool(glove), motion=motion,
        camera_distance=float(rng.uniform(1.35, 1.9)), camera_yaw=float(np.deg2rad(rng.uniform(-8, 8))),
        camera_pitch=float(np.deg2rad(rng.uniform(-5, 5))), look_at=look_at,
        key_light_direction=tuple(float(d) for d in key_dir / np.linalg.norm(key_dir)),
        key_light_intensity=float(rng.uniform(0.55, 1.0)), fill_light_intensity=float(rng.uniform(0.2, 0.5)),
        light_rgb=tuple(float(c) for c in np.clip(rng.normal(1.0, 0.04, size=3), 0.85, 1.0)),
        background_rgb=_random_colour(rng, sat=(0.0, 0.35), val=(0.45, 0.95)),
        clutter=tuple(clutter), noise_sigma=float(rng.uniform(1.0, 4.0)), gain_jitter=float(rng.uniform(0.0, 0.02)),
    )
    if realism:
        from gest_drake.demonstrator.webcam import realism_rng, sample_realism

        spec = sample_realism(spec, realism_rng(seed), mixed_format)
    return spec


def sample_negative_take(take_id: str, kind: str, split: str, seed: int, width: int = DEFAULT_SIZE[0],
                         height: int = DEFAULT_SIZE[1], fps: float = DEFAULT_FPS, glove: bool = False,
                         realism: bool = False, mixed_format: bool = False) -> TakeSpec:
    """Draws a take of a motion that is none of the gestures (gest_drake.demonstrator.negatives: kind
    "circle_cw", "sweep", "idle", "face_touch" or "arms_cross") from ``seed``: gesture "none" (label 0).

    The person, camera and room are drawn as for a random-motion take of the same seed; the motion from
    a generator of its own.
    """
    from gest_drake.demonstrator.negatives import NONE, sample_negative_motion

    spec = sample_take(take_id, RANDOM, split, seed, width, height, fps, glove)
    motion = sample_negative_motion(kind, np.random.default_rng(np.random.SeedSequence([int(seed), 0x4E6A7])))
    spec = replace(spec, gesture=NONE, motion=motion)
    if realism:
        from gest_drake.demonstrator.webcam import realism_rng, sample_realism

        spec = sample_realism(spec, realism_rng(seed), mixed_format)
    return spec
