"""The webcam look of the simulated demonstrator (``gest-drake dataset --realism``).

A realistic take differs from a default one in what it shows and in how it is filmed:

- the person: full body (legs, shoes, a rounder torso), short sleeves on part of the takes (the forearms
  are skin, labelled ARM_SKIN_LABEL in the label image), an open hand with a palm and fingers
  (models/meshes/hand_open.obj, ~150 triangles) in place of the ellipsoid mitt, and a face that OpenCV's
  frontal-face cascade finds as it finds a real one (models/meshes/face.png on the face ellipsoid: eye
  sockets, eyes, faint brows, nose shading, mouth; made by models/meshes/make_face_mesh.py);
- the room: floor, ceiling, back and side walls, furniture built of boxes and low-poly meshes (sofa,
  shelves with books, table, floor lamp, plant, pictures, door) and bright windows with curtains;
- the framing: a webcam's field of view (38-50 degrees vertically at 4:3, 0.8 of it at 16:9; the real
  clips' about 31-36), the camera 1.5-4 m away but no farther than where the face is still MIN_FACE_PX
  wide, 0.9-1.6 m high, pitched at the person, with the person anywhere in the frame (not always centred)
  and the arm's working region, from the hand hanging at rest to the raised hand, in view, the person
  facing the camera within ~14 degrees (the camera in front of them, turned to its framing);
- the camera: motion blur (sub-frames averaged over the exposure), then gest_drake.core.webcam's
  pipeline: white balance off, auto-exposure to a mean grey level (windows clip, walls do not),
  vignetting, lens softness, shot and read noise with chroma noise, and Motion-JPEG compression at a low
  quality;
- the performance: as people perform the gestures on webcams (gest_drake.demonstrator.gestures,
  "How people perform them on webcams"): whole-arm variants of fanning and rotating besides the paper's,
  0.25-2 Hz, at least 1.25 cycles, amplitude 0.6-1.6 of the variant's nominal one, most takes starting
  from the arm at rest; the negatives likewise (gest_drake.demonstrator.negatives.sample_webcam_negative),
  and a shrug among them.

Everything is drawn from the take's seed through a second generator (``realism_rng``; the performance
through a third, ``performance_rng``), so the draws of a default take are untouched:
``sample_take(..., realism=False)`` is bit for bit what it was.
"""

from __future__ import annotations

import colorsys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace

import numpy as np

from gest_drake.core.webcam import WebcamLook
from gest_drake.demonstrator.body import DRAKE_NS, MAIN_RENDERER

# Webcam formats of --mixed-format takes (width, height) and frame rates.
MIXED_SIZES = ((160, 120), (320, 180), (320, 240), (640, 360), (640, 480))
MIXED_FPS = (15.0, 20.0, 24.0, 25.0, 30.0)
DISTANCE_M = (1.5, 4.0)
# The farthest a take is filmed from is also where its face is still MIN_FACE_PX wide (the face ellipsoid,
# 0.15 m x body scale). Measured on 100 realistic 320 x 180 takes (1.5-4 m): the tracker knew the face on 8%
# of the frames of takes with faces of 10-12 px, 40% at 12-14, 76% at 14-16 and 91-94% above; without it the
# tracker runs uncalibrated, with no face to leave out and no arm to find the hand at the end of (within one
# hand size of the hand on 13% of those frames, 49% with the face). The shared real clips' farthest faces
# (3 m) are ~15 px wide and always found. So a 320 x 180 take drawn beyond ~2.7 m (2.3-3.2 by its field of
# view and the person's size) is filmed from there; 640 x 480 ones keep the whole 1.5-4 m; 160 x 120 ones,
# whose faces are under MIN_FACE_PX even at 1.5 m, keep the distance drawn.
MIN_FACE_PX = 16.0
FACE_WIDTH_M = 0.15
FOV_Y_DEG = (38.0, 50.0)  # of a 4:3 frame; 0.8 of it for a wider one
SHORT_SLEEVE_SHARE = 0.6

_MESH = "package://gest_drake/meshes/"


@dataclass(frozen=True)
class Item:
    """One piece of the room: a box, or a low-poly mesh (``cylinder`` | ``sphere``) scaled by ``size``.

    Attributes:
        name: its role (the visual is named ``clutter_<name>_<index>``: the label image's room label).
        shape: "box", "cylinder" (size: diameter x, diameter y, height) or "sphere" (size: diameters).
        size: metres (3).
        position: centre, metres, world frame.
        yaw: rotation about z, radians.
        rgb: colour in [0, 1].
    """

    name: str
    shape: str
    size: tuple
    position: tuple
    yaw: float
    rgb: tuple

    def to_json(self) -> dict:
        return dict(name=self.name, shape=self.shape, size=list(self.size), position=list(self.position),
                    yaw=self.yaw, rgb=list(self.rgb))

    @classmethod
    def from_json(cls, data: dict) -> "Item":
        return cls(data["name"], data["shape"], tuple(data["size"]), tuple(data["position"]), float(data["yaw"]),
                   tuple(data["rgb"]))


@dataclass(frozen=True)
class Realism:
    """What a realistic take adds to its :class:`~gest_drake.demonstrator.take.TakeSpec`.

    Attributes:
        sleeves: "short" (skin forearms, sleeves to mid upper arm) or "long".
        sleeve_fraction: share of the upper arm the short sleeve covers.
        trousers_rgb, hair_rgb, shoes_rgb: colours.
        room: the room's pieces (walls, floor, ceiling, furniture, windows), :class:`Item` s.
        shutter: exposure time as a share of the frame interval (motion blur).
        blur_samples: the most sub-frames rendered over the exposure and averaged (each frame renders as
            many as its hand's image travel needs: webcam.blur_sample_counts; 1: no motion blur).
        look: the webcam pipeline's parameters (gest_drake.core.webcam.WebcamLook).
        shadows: whether the lights cast shadows (never drawn: it doubles the render cost and darkens
            the room; kept so a caller can ask for it).
    """

    sleeves: str
    sleeve_fraction: float
    trousers_rgb: tuple
    hair_rgb: tuple
    shoes_rgb: tuple
    room: tuple
    shutter: float
    blur_samples: int
    look: WebcamLook
    shadows: bool = False

    def to_json(self) -> dict:
        return dict(sleeves=self.sleeves, sleeve_fraction=self.sleeve_fraction,
                    trousers_rgb=list(self.trousers_rgb), hair_rgb=list(self.hair_rgb),
                    shoes_rgb=list(self.shoes_rgb), room=[item.to_json() for item in self.room],
                    shutter=self.shutter, blur_samples=self.blur_samples, look=self.look.to_json(),
                    shadows=self.shadows)

    @classmethod
    def from_json(cls, data: dict) -> "Realism":
        data = dict(data)
        for key in ("trousers_rgb", "hair_rgb", "shoes_rgb"):
            data[key] = tuple(data[key])
        data["room"] = tuple(Item.from_json(item) for item in data["room"])
        data["look"] = WebcamLook.from_json(data["look"])
        return cls(**data)


def realism_rng(seed: int) -> np.random.Generator:
    """The generator of a take's realism draws: derived from the take's seed, apart from its default draws."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0x7EBCA3]))


def performance_rng(seed: int) -> np.random.Generator:
    """The generator of a realistic take's performance (gesture variant, tempo, lead-in): apart from the
    room and camera draws, so tuning the performance leaves the filming as it was."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0x7EBCA3, 0x9E57]))


def _hsv(rng, hue, sat, val) -> tuple:
    h = rng.uniform(*hue) % 360.0 if isinstance(hue, tuple) else hue
    return tuple(float(c) for c in colorsys.hsv_to_rgb(h / 360.0, rng.uniform(*sat), rng.uniform(*val)))


def _fabric(rng) -> tuple:
    """A furniture fabric or paint: mostly greys and muted colours."""
    if rng.random() < 0.5:
        return _hsv(rng, (0.0, 360.0), (0.0, 0.12), (0.25, 0.75))
    return _hsv(rng, (0.0, 360.0), (0.15, 0.5), (0.2, 0.7))


def _wood(rng) -> tuple:
    return _hsv(rng, (20.0, 38.0), (0.35, 0.65), (0.35, 0.85))


def sample_room(rng: np.random.Generator, cluttered: bool) -> tuple[tuple, dict]:
    """A room around the person (who stands at x = 0, y = 0 facing -y): returns (items, its shape)."""
    wall_y = float(rng.uniform(1.2, 2.5))  # the sofa (up to 0.95 m deep) stays behind the person
    half_width = float(rng.uniform(2.4, 3.6))
    height = float(rng.uniform(2.4, 2.9))
    front_y = -6.5
    depth = wall_y - front_y
    wall = _hsv(rng, (0.0, 360.0), (0.0, 0.1), (0.45, 0.92)) if rng.random() < 0.85 else _fabric(rng)
    side = tuple(float(c) for c in np.clip(np.asarray(wall) * rng.uniform(0.85, 1.1), 0, 1))
    floor = _wood(rng) if rng.random() < 0.6 else _hsv(rng, (0.0, 360.0), (0.0, 0.12), (0.35, 0.75))
    items = [
        Item("back_wall", "box", (2 * half_width, 0.06, height), (0.0, wall_y + 0.03, height / 2), 0.0, wall),
        Item("floor", "box", (2 * half_width, depth, 0.04), (0.0, (wall_y + front_y) / 2, -0.02), 0.0, floor),
        Item("ceiling", "box", (2 * half_width, depth, 0.04), (0.0, (wall_y + front_y) / 2, height + 0.02), 0.0,
             tuple(float(c) for c in np.clip(np.asarray(wall) * 0.15 + 0.85, 0, 1))),
        Item("side_wall", "box", (0.06, depth, height), (-half_width - 0.03, (wall_y + front_y) / 2, height / 2),
             0.0, side),
        Item("side_wall", "box", (0.06, depth, height), (half_width + 0.03, (wall_y + front_y) / 2, height / 2),
             0.0, side),
    ]
    # Bright windows with curtains, on the back wall or a side wall.
    n_windows = int(rng.choice([0, 1, 1, 2]))
    for _ in range(n_windows):
        width, tall = float(rng.uniform(0.7, 1.6)), float(rng.uniform(1.0, min(1.6, height - 1.0)))
        bottom = float(rng.uniform(0.7, height - tall - 0.15))
        glass = _hsv(rng, (190.0, 215.0), (0.0, 0.12), (0.93, 1.0))
        curtain = _fabric(rng) if rng.random() < 0.6 else _hsv(rng, (20.0, 45.0), (0.15, 0.45), (0.6, 0.9))
        if rng.random() < 0.6:  # back wall
            x = float(rng.uniform(-half_width + width / 2 + 0.4, half_width - width / 2 - 0.4))
            z = bottom + tall / 2
            items.append(Item("window", "box", (width, 0.02, tall), (x, wall_y - 0.005, z), 0.0, glass))
            for dx in (-1, 1):
                cw = float(rng.uniform(0.25, 0.5))
                items.append(Item("curtain", "box", (cw, 0.05, height - 0.15),
                                  (x + dx * (width / 2 + cw / 2 - 0.05), wall_y - 0.06, (height - 0.15) / 2), 0.0,
                                  curtain))
        else:  # side wall, towards the back
            sign = float(rng.choice([-1.0, 1.0]))
            y = float(rng.uniform(-2.5, wall_y - width / 2 - 0.2))
            items.append(Item("window", "box", (0.02, width, tall), (sign * (half_width - 0.005), y, bottom + tall / 2),
                              0.0, glass))
            cw = float(rng.uniform(0.25, 0.5))
            items.append(Item("curtain", "box", (0.05, cw, height - 0.15),
                              (sign * (half_width - 0.06), y + width / 2 + cw / 2 - 0.05, (height - 0.15) / 2), 0.0,
                              curtain))
    # Furniture along the back wall and the sides, behind the person (y > 0.3) or well to the side.
    slots = list(rng.permutation([-1, 1]))

    def side_x(width):
        sign = slots.pop() if slots else float(rng.choice([-1.0, 1.0]))
        return float(sign * rng.uniform(0.55 + width / 2, max(0.6 + width / 2, half_width - width / 2 - 0.1)))

    n_furniture = int(rng.integers(3, 7)) if cluttered else int(rng.integers(0, 3))
    kinds = rng.permutation(["sofa", "shelf", "table", "lamp", "plant", "picture", "door", "cabinet"])[:n_furniture]
    for kind in kinds:
        if kind == "sofa":
            length, depth_s, colour = float(rng.uniform(1.5, 2.3)), float(rng.uniform(0.75, 0.95)), _fabric(rng)
            x = float(rng.uniform(-half_width + length / 2 + 0.1, half_width - length / 2 - 0.1))
            y = wall_y - depth_s / 2 - 0.02
            items += [
                Item("sofa", "box", (length, depth_s, 0.42), (x, y, 0.21), 0.0, colour),
                Item("sofa", "box", (length, 0.22, 0.48), (x, wall_y - 0.13, 0.66), 0.0, colour),
                Item("sofa", "box", (0.2, depth_s, 0.62), (x - length / 2 + 0.1, y, 0.31), 0.0, colour),
                Item("sofa", "box", (0.2, depth_s, 0.62), (x + length / 2 - 0.1, y, 0.31), 0.0, colour),
            ]
            for _ in range(int(rng.integers(0, 3))):
                items.append(Item("cushion", "box", (0.42, 0.14, 0.38),
                                  (x + float(rng.uniform(-length / 3, length / 3)), wall_y - 0.3, 0.6),
                                  float(rng.uniform(-0.2, 0.2)), _fabric(rng)))
        elif kind == "shelf":
            width, tall, colour = float(rng.uniform(0.7, 1.2)), float(rng.uniform(1.2, 2.1)), _wood(rng) \
                if rng.random() < 0.6 else _hsv(rng, 0.0, (0.0, 0.05), (0.8, 0.95))
            x = side_x(width)
            y = wall_y - 0.2
            items.append(Item("shelf", "box", (width, 0.36, tall), (x, y, tall / 2), 0.0, colour))
            shelves = int(tall / 0.38)
            for level in range(shelves):
                z = 0.06 + level * tall / shelves
                filled = 0.0
                while filled < width - 0.15 and rng.random() < 0.93:
                    w = float(rng.uniform(0.06, 0.2))  # a few books of one colour: fewer visuals to draw
                    h = float(rng.uniform(0.16, 0.3)) if rng.random() < 0.8 else float(rng.uniform(0.05, 0.12))
                    items.append(Item("book", "box", (w, 0.24, h),
                                      (x - width / 2 + 0.07 + filled + w / 2, y - 0.1, z + h / 2), 0.0,
                                      _hsv(rng, (0.0, 360.0), (0.2, 0.8), (0.2, 0.85))))
                    filled += w + 0.005
        elif kind == "table":
            width, colour = float(rng.uniform(0.8, 1.4)), _wood(rng)
            x = side_x(width)
            y = float(rng.uniform(0.4, max(0.45, wall_y - 0.5)))
            tall = float(rng.uniform(0.45, 0.78))
            items.append(Item("table", "box", (width, 0.7, 0.04), (x, y, tall), 0.0, colour))
            for dx in (-1, 1):
                for dy in (-1, 1):
                    items.append(Item("table", "box", (0.05, 0.05, tall), (x + dx * (width / 2 - 0.05), y + dy * 0.3,
                                                                         tall / 2), 0.0, colour))
            if rng.random() < 0.7:
                items.append(Item("thing", "box", (0.3, 0.22, 0.06), (x + 0.1, y, tall + 0.05),
                                  float(rng.uniform(0, 1)), _hsv(rng, (0.0, 360.0), (0.0, 0.6), (0.5, 0.95))))
        elif kind == "lamp":
            x, y = side_x(0.4), float(rng.uniform(0.3, wall_y - 0.2))
            tall = float(rng.uniform(1.4, 1.8))
            items += [Item("lamp", "cylinder", (0.03, 0.03, tall), (x, y, tall / 2), 0.0, (0.2, 0.2, 0.2)),
                      Item("lamp", "cylinder", (0.3, 0.3, 0.03), (x, y, 0.015), 0.0, (0.2, 0.2, 0.2)),
                      Item("lamp", "cylinder", (0.36, 0.36, 0.26), (x, y, tall), 0.0,
                           _hsv(rng, (30.0, 50.0), (0.05, 0.3), (0.8, 1.0)))]
        elif kind == "plant":
            x, y = side_x(0.5), float(rng.uniform(0.3, wall_y - 0.25))
            pot = float(rng.uniform(0.25, 0.4))
            items.append(Item("plant", "cylinder", (pot, pot, pot), (x, y, pot / 2), 0.0,
                              _hsv(rng, (0.0, 360.0), (0.0, 0.5), (0.3, 0.9))))
            for _ in range(3):
                d = float(rng.uniform(0.3, 0.55))
                items.append(Item("plant", "sphere", (d, d, d * 1.2),
                                  (x + float(rng.uniform(-0.12, 0.12)), y + float(rng.uniform(-0.1, 0.1)),
                                   pot + d * 0.5 + float(rng.uniform(0, 0.35))), 0.0,
                                  _hsv(rng, (85.0, 140.0), (0.4, 0.8), (0.2, 0.55))))
        elif kind == "picture":
            for _ in range(int(rng.integers(1, 3))):
                w, h = float(rng.uniform(0.35, 0.8)), float(rng.uniform(0.3, 0.7))
                x = float(rng.uniform(-half_width + w, half_width - w))
                z = float(rng.uniform(1.3, height - h / 2 - 0.2))
                items += [Item("picture", "box", (w, 0.03, h), (x, wall_y - 0.015, z), 0.0,
                               _hsv(rng, (0.0, 360.0), (0.0, 0.4), (0.1, 0.95))),
                          Item("picture", "box", (w * 0.8, 0.035, h * 0.8), (x, wall_y - 0.02, z), 0.0,
                               _hsv(rng, (0.0, 360.0), (0.0, 0.7), (0.2, 0.95)))]
        elif kind == "door":
            x = float(rng.uniform(-half_width + 0.6, half_width - 0.6))
            items.append(Item("door", "box", (0.85, 0.04, 2.05), (x, wall_y - 0.02, 1.025), 0.0,
                              _wood(rng) if rng.random() < 0.5 else _hsv(rng, 0.0, (0.0, 0.05), (0.8, 0.97))))
        elif kind == "cabinet":
            width, tall = float(rng.uniform(0.8, 1.6)), float(rng.uniform(0.5, 0.9))
            x = side_x(width)
            colour = _wood(rng) if rng.random() < 0.5 else _fabric(rng)
            items.append(Item("cabinet", "box", (width, 0.45, tall), (x, wall_y - 0.24, tall / 2), 0.0, colour))
            if rng.random() < 0.6:  # a screen or a box on top
                items.append(Item("thing", "box", (0.6, 0.06, 0.36), (x, wall_y - 0.3, tall + 0.2), 0.0,
                                  (0.05, 0.05, 0.06)))
    # Ceiling lights.
    for _ in range(int(rng.integers(0, 3))):
        items.append(Item("ceiling_light", "cylinder", (0.12, 0.12, 0.02),
                          (float(rng.uniform(-half_width + 0.5, half_width - 0.5)), float(rng.uniform(-3.0, wall_y - 0.3)),
                           height - 0.01), 0.0, (1.0, 1.0, 0.97)))
    return tuple(items), dict(wall_y=wall_y, half_width=half_width, height=height)


def room_sdf(realism: Realism) -> str:
    """A static SDF model of a realistic take's room (every visual labelled as the room)."""
    visuals = []
    for index, item in enumerate(realism.room):
        sx, sy, sz = item.size
        if item.shape == "box":
            geometry = f"<box><size>{sx:.4f} {sy:.4f} {sz:.4f}</size></box>"
        elif item.shape in ("cylinder", "sphere"):
            # Low-poly meshes: the unit cylinder has radius 1 and height 1, the unit sphere radius 1.
            scale = (sx / 2, sy / 2, sz if item.shape == "cylinder" else sz / 2)
            geometry = (f"<mesh><uri>{_MESH}{item.shape}.obj</uri>"
                        f"<scale>{scale[0]:.4f} {scale[1]:.4f} {scale[2]:.4f}</scale></mesh>")
        else:
            raise ValueError(f"unknown room shape {item.shape!r}")
        x, y, z = item.position
        visuals.append(
            f"<visual name=\"clutter_{item.name}_{index}\"><pose>{x:.4f} {y:.4f} {z:.4f} 0 0 {item.yaw:.4f}</pose>"
            f"<geometry>{geometry}</geometry><material><diffuse>{_rgba(item.rgb)}</diffuse></material>"
            f"<drake:accepting_renderer>{MAIN_RENDERER}</drake:accepting_renderer></visual>")
    body = "\n".join(visuals)
    return f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="{DRAKE_NS}"><model name="room"><static>true</static><link name="room">
{body}
</link></model></sdf>"""


def _rgba(rgb) -> str:
    return " ".join(f"{float(c):.4f}" for c in rgb) + " 1"


def _visual(name, pose, geometry, rgb, renderers=(MAIN_RENDERER,)) -> ET.Element:
    element = ET.fromstring(
        f"<visual name=\"{name}\"><pose>{' '.join(f'{v:.6g}' for v in pose)}</pose><geometry>{geometry}</geometry>"
        f"<material><diffuse>{_rgba(rgb)}</diffuse></material></visual>")
    for renderer in renderers:
        ET.SubElement(element, f"{{{DRAKE_NS}}}accepting_renderer").text = renderer
    return element


def _mesh(name: str, sx: float, sy: float, sz: float) -> str:
    return f"<mesh><uri>{_MESH}{name}.obj</uri><scale>{sx:.6g} {sy:.6g} {sz:.6g}</scale></mesh>"


# The realistic person's head (face ellipsoid and hair) and right hand, relative to the model's. In the shared
# real clips the resting hand hangs 3.8 face-box heights below the face's centre (median of 72 annotated
# frames; quartiles 3.5-4.4) and the tracked hand is 0.77 face widths; the model's proportions, true to an
# adult in metres, gave 5.1 and 0.67 in its renders, so its hand hung beyond the tracker's reach (3.5 face
# heights from the shoulder) and the face was a smaller target for the cascade. 1.25 and 1.2 bring the
# renders to ~4.1 and ~0.64.
HEAD_SCALE = 1.25
HAND_SCALE = 1.2

# Radii of the bare forearm's parts relative to the sleeved model's (short sleeves).
_BARE_FOREARM = {"right_forearm": 0.8, "right_forearm_cap1": 0.875, "right_forearm_cap2": 0.75}


def realistic_body_sdf(base_sdf: str, realism: Realism, body_scale: float, arm_scale: float, hand_scale: float,
                       skin_rgb) -> str:
    """The demonstrator of a realistic take, from the default model's SDF text (body.demonstrator_sdf):
    legs and shoes, a rounder torso, the hair's colour, the open hand mesh, and short sleeves when asked.

    Short sleeves turn the forearms (and the right upper arm below the sleeve) into skin, named
    ``skin_arm_*`` (the label image's ARM_SKIN_LABEL).
    """
    root = ET.fromstring(base_sdf)
    model = root.find("model")
    links = {link.get("name"): link for link in model.findall("link")}
    torso = links["torso"]
    visuals = {visual.get("name"): (link, visual) for link in links.values() for visual in link.findall("visual")}
    b, a = body_scale, arm_scale

    def recolour(visual, rgb):
        visual.find("material/diffuse").text = _rgba(rgb)

    # A rounder torso: an elliptic 16-sided prism in place of the box.
    _, box = visuals["shirt_torso"]
    box.find("geometry").clear()
    box.find("geometry").append(ET.fromstring(_mesh("cylinder", 0.18 * b, 0.105 * b, 0.58 * b)))
    # The head HEAD_SCALE times the model's, its chin where it was (see HEAD_SCALE).
    k = HEAD_SCALE
    face_z = (1.62 - 0.11 + 0.11 * k) * b
    _, hair = visuals["hair_head"]
    recolour(hair, realism.hair_rgb)
    hair.find("pose").text = f"0 {0.025 * k * b:.6g} {face_z + 0.055 * k * b:.6g} 0 0 0"  # on top, not only behind
    hair.find("geometry").clear()
    hair.find("geometry").append(ET.fromstring(_mesh("sphere", 0.082 * k * b, 0.092 * k * b, 0.085 * k * b)))
    for frame in model.findall("frame"):
        if frame.get("name") == "face_center":
            frame.find("pose").text = f"0 0 {face_z:.6g} 0 0 0"
        elif frame.get("name") == "hand_center":  # the open hand's centre, HAND_SCALE times farther out
            values = [float(v) for v in frame.find("pose").text.split()]
            values[2] *= HAND_SCALE
            frame.find("pose").text = " ".join(f"{v:.6g}" for v in values)
    recolour(visuals["trousers_hips"][1], realism.trousers_rgb)
    for sign in (-1, 1):
        torso.append(_visual(f"trousers_leg_{'left' if sign > 0 else 'right'}", (sign * 0.09 * b, 0, 0.435 * b, 0, 0, 0),
                             _mesh("cylinder", 0.072 * b, 0.075 * b, 0.80 * b), realism.trousers_rgb))
        torso.append(_visual(f"trousers_shoe_{'left' if sign > 0 else 'right'}", (sign * 0.09 * b, -0.05 * b, 0.035 * b,
                                                                                  0, 0, 0),
                             f"<box><size>{0.1 * b:.4f} {0.26 * b:.4f} {0.07 * b:.4f}</size></box>", realism.shoes_rgb))
    # The face: the face ellipsoid wears face.png (eyes, brows, nose shading, mouth: a multiplier of the
    # skin colour; models/meshes/make_face_mesh.py), so that OpenCV's frontal-face cascades find it. The
    # texture is for the cameras only: an illustration role would ignore it (and Drake warns about it).
    _, face = visuals["skin_face"]
    scale = " ".join(f"{float(v) * k:.6g}" for v in face.find("geometry/mesh/scale").text.split())
    face.find("pose").text = f"0 0 {face_z:.6g} 0 0 0"
    face.find("geometry").clear()
    face.find("geometry").append(ET.fromstring(f"<mesh><uri>{_MESH}face.obj</uri><scale>{scale}</scale></mesh>"))
    ET.SubElement(face.find("material"), f"{{{DRAKE_NS}}}diffuse_map").text = f"{_MESH}face.png"
    ET.SubElement(face, f"{{{DRAKE_NS}}}illustration_properties", enabled="false")
    # The open hand (palm and fingers): the mesh's origin is the wrist.
    _, hand = visuals["hand"]
    hand.find("pose").text = "0 0 0 0 0 0"
    hand.find("geometry").clear()
    h = hand_scale * HAND_SCALE
    hand.find("geometry").append(ET.fromstring(_mesh("hand_open", h, h, h)))
    _, left_hand = visuals["skin_left_hand"]
    left_hand.find("geometry").clear()
    left_hand.find("geometry").append(ET.fromstring(_mesh("hand_open", b, b, b)))
    pose = [float(v) for v in left_hand.find("pose").text.split()]
    pose[2] += 0.085 * b  # the ellipsoid's centre -> the wrist (the hand hangs down)
    left_hand.find("pose").text = " ".join(f"{v:.6g}" for v in pose)
    if realism.sleeves == "short":
        for name in ("shirt_right_forearm", "shirt_right_forearm_cap1", "shirt_right_forearm_cap2",
                     "shirt_right_upper_arm_cap2", "shirt_left_forearm", "shirt_left_forearm_cap1",
                     "shirt_left_forearm_cap2", "shirt_left_upper_arm_cap2"):
            _, visual = visuals[name]
            visual.set("name", "skin_arm_" + name[len("shirt_"):])
            recolour(visual, skin_rgb)
            # A bare forearm is thinner than the sleeve was (the model's 8 cm): 6.4 cm across, tapering
            # from the elbow (7 cm) to the wrist (6 cm), narrower than the open hand at its end, as the
            # shared real clips show it (a forearm as wide as the palm made one blob of hand and arm).
            thin = _BARE_FOREARM.get(name[len("shirt_"):].replace("left_", "right_"))
            if thin is not None:
                node = visual.find("geometry/mesh/scale")
                sx, sy, sz = (float(v) for v in node.text.split())
                node.text = f"{sx * thin:.6g} {sy * thin:.6g} {sz * (thin if 'cap' in name else 1.0):.6g}"
        # The right upper arm: the sleeve covers its top share, skin below.
        link, sleeve = visuals["shirt_right_upper_arm"]
        top, bottom = -0.055 * a, -0.245 * a
        cut = top + (bottom - top) * realism.sleeve_fraction
        sleeve.find("pose").text = f"0 0 {(top + cut) / 2:.6g} 0 0 0"
        sleeve.find("geometry").clear()
        sleeve.find("geometry").append(ET.fromstring(_mesh("cylinder", 0.05 * a, 0.05 * a, (top - cut) + 0.03 * a)))
        link.append(_visual("skin_arm_right_upper_arm", (0, 0, (cut + bottom) / 2, 0, 0, 0),
                            _mesh("cylinder", 0.043 * a, 0.043 * a, cut - bottom), skin_rgb))
    return ET.tostring(root, encoding="unicode")


def sample_realism(spec, rng: np.random.Generator, mixed_format: bool):
    """The realistic version of the default take ``spec`` (same person, colours and gesture), drawn from
    ``rng`` (:func:`realism_rng` of the take's seed). Returns the new TakeSpec."""
    from gest_drake.core.gestures import GESTURES
    from gest_drake.demonstrator.gestures import sample_webcam_motion
    from gest_drake.demonstrator.negatives import NONE, sample_webcam_negative

    if mixed_format:
        width, height = MIXED_SIZES[int(rng.integers(len(MIXED_SIZES)))]
        fps = float(MIXED_FPS[int(rng.integers(len(MIXED_FPS)))])
    else:
        width, height, fps = spec.width, spec.height, spec.fps
    motion = spec.motion
    if spec.gesture in GESTURES:
        motion = sample_webcam_motion(spec.gesture, motion, performance_rng(spec.seed))
    elif spec.gesture == NONE:
        motion = sample_webcam_negative(motion.random_terms["negative"], performance_rng(spec.seed), motion)
    cluttered = bool(rng.random() < 0.7)
    room, shape = sample_room(rng, cluttered)
    # Framing: distance, field of view, camera height; the person anywhere the gesture stays in view.
    # A webcam's field of view: the real clips' 4:3 picture spans about 31-36 degrees vertically (their
    # face box, ~0.16 m, is 23 px of 180 at 2 m and 17.5 at 3 m); a 16:9 frame of the same sensor less.
    b = spec.body_scale
    distance = float(rng.uniform(*DISTANCE_M))
    fov_y = float(rng.uniform(*FOV_Y_DEG)) * (0.8 if width / height > 1.5 else 1.0)
    # no farther than where the face is MIN_FACE_PX wide (a take drawn nearer keeps its distance; so does one
    # whose frame is too small for such a face at any distance: 160 x 120)
    farthest = FACE_WIDTH_M * HEAD_SCALE * b * height / 2 / np.tan(np.deg2rad(fov_y) / 2) / MIN_FACE_PX
    if farthest >= DISTANCE_M[0]:
        distance = min(distance, farthest)
    half_h = distance * np.tan(np.deg2rad(fov_y) / 2)
    half_w = half_h * width / height
    # The region the arm works in (x: the right arm reaches to -0.75 m; z: the hand hanging at rest to the
    # raised hand).
    x_lo, x_hi = float(np.clip(0.3 * b - 0.85 * half_w, -2.0, 2.0)), float(np.clip(-0.75 * b + 0.85 * half_w, -2.0, 2.0))
    z_lo, z_hi = 1.9 * b - 0.85 * half_h, 0.75 * b + 0.85 * half_h
    look_x = float(rng.uniform(x_lo, x_hi)) if x_lo < x_hi else (x_lo + x_hi) / 2
    look_z = float(rng.uniform(z_lo, z_hi)) if z_lo < z_hi else (z_lo + z_hi) / 2
    look_z = float(np.clip(look_z, 0.6, 1.8))
    camera_height = float(rng.uniform(0.9, 1.6))
    pitch = float(np.arcsin(np.clip((camera_height - look_z) / distance, -0.35, 0.35)))
    # The person faces the webcam (within ~14 degrees) wherever the framing puts them: the camera stands in
    # front of the person (d sin(facing) aside) and turns to its look-at point. (Before, it moved aside with
    # the look-at point, and a person at the frame's edge was seen from up to 30 degrees aside: a face the
    # frontal cascade does not find, and without it the tracker ran uncalibrated; on 12 takes 38 -> 92% of
    # the frames with the face known.)
    facing = float(np.deg2rad(rng.uniform(-12, 12)))
    across = (distance * np.cos(pitch) * np.sin(facing) - look_x) / (distance * np.cos(pitch))
    yaw = float(np.arcsin(np.clip(across, -0.8, 0.8)))
    short = bool(rng.random() < SHORT_SLEEVE_SHARE)
    trousers = _hsv(rng, (200.0, 230.0), (0.2, 0.6), (0.15, 0.55)) if rng.random() < 0.5 else _fabric(rng)
    hair = _hsv(rng, (15.0, 40.0), (0.3, 0.7), (0.05, 0.45))
    shoes = _hsv(rng, (0.0, 360.0), (0.0, 0.3), (0.05, 0.9))
    # Light: a key from the windows' side, the camera's fill, and the room's light from above.
    key_dir = np.array([rng.uniform(-0.8, 0.8), rng.uniform(0.3, 1.0), rng.uniform(-0.9, -0.3)])
    warm = float(rng.uniform(-1.0, 1.0))  # colour temperature of the room's light: + warm, - cool
    light = tuple(float(c) for c in np.clip([1.0 + 0.06 * warm, 1.0, 1.0 - 0.10 * warm], 0.8, 1.0))
    # The webcam's white balance corrects part of the cast at most.
    cast = float(rng.uniform(-0.12, 0.12))
    # Auto-exposure to a mean grey level of 95-150 (the shared real clips' frames: 86-147), metering the whole
    # picture as a webcam does; it clips the windows, not the walls. (One draw, as the fixed exposure of
    # 0-1 stop that it replaces was: the draws after it are unchanged.)
    metered = float(rng.uniform(0.0, 1.0))
    look = WebcamLook(
        exposure_ev=0.0,
        auto_exposure=95.0 + 55.0 * metered,
        white_balance=tuple(float(g) for g in (1.0 + cast, 1.0, 1.0 - cast + rng.uniform(-0.04, 0.04))),
        gamma=float(rng.uniform(0.40, 0.50)),
        contrast=float(rng.uniform(-0.3, 0.3)),
        saturation=float(rng.uniform(0.65, 1.05)),
        vignetting=float(rng.uniform(0.0, 0.45)),
        light_centre=(float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.6, 0.3))),
        black_level=float(rng.uniform(0.0, 22.0)),
        lens_blur_px=float(rng.uniform(0.2, 0.6)),  # a downscaled webcam picture is sharp-ish; more hides the face
        shot_noise=float(rng.uniform(0.03, 0.3)),
        read_noise=float(rng.uniform(0.5, 2.0)),
        chroma_noise=float(rng.uniform(0.2, 0.6)),
        gain_jitter=float(rng.uniform(0.0, 0.02)),
        jpeg_quality=int(rng.integers(25, 71)),
    )
    realism = Realism(
        sleeves="short" if short else "long", sleeve_fraction=float(rng.uniform(0.3, 0.65)),
        trousers_rgb=trousers, hair_rgb=hair, shoes_rgb=shoes, room=room,
        shutter=float(rng.uniform(0.3, 1.0)), blur_samples=4, look=look)
    return replace(
        spec, width=int(width), height=int(height), fps=fps, motion=motion,
        camera_distance=distance, camera_yaw=yaw, camera_pitch=pitch, look_at=(look_x, 0.0, look_z),
        fov_y_deg=fov_y, key_light_direction=tuple(float(d) for d in key_dir / np.linalg.norm(key_dir)),
        key_light_intensity=float(rng.uniform(0.5, 0.9)), fill_light_intensity=float(rng.uniform(0.25, 0.5)),
        light_rgb=light, background_rgb=room[0].rgb, clutter=(), noise_sigma=0.0, gain_jitter=0.0,
        realism=realism)
