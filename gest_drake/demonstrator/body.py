"""Varies the shipped demonstrator model (models/demonstrator.sdf) per take: proportions and colours.

The SDF stays the source of truth; this module scales its lengths and recolours its visuals by role
(the prefix of each visual's name: skin_*, shirt_*, trousers_*, hair_*, and the hand), and tags each
visual with the renderers that may see it. Torso, head and the still left arm scale with the body; the
right arm's links with the arm; the hand with the hand.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from gest_drake.robot.models import model_path

MAIN_RENDERER = "main"
HAND_ONLY_RENDERER = "hand_only"
DRAKE_NS = "http://drake.mit.edu"

# Which scale factor each link's lengths follow.
_LINK_SEGMENT = {
    "torso": "body",
    "right_shoulder_link1": "arm",
    "right_shoulder_link2": "arm",
    "right_upper_arm": "arm",
    "right_forearm": "arm",
    "right_wrist_link": "arm",
    "right_hand": "hand",
}


def _scale_pose(element, factor: float) -> None:
    pose = element.find("pose")
    if pose is None or not (pose.text or "").strip():
        return
    values = [float(v) for v in pose.text.split()]
    values[:3] = [v * factor for v in values[:3]]
    pose.text = " ".join(f"{v:.6g}" for v in values)


def _scale_geometry(geometry, factor: float) -> None:
    for tag in ("radius", "length", "size", "radii", "scale"):
        for node in geometry.iter(tag):
            node.text = " ".join(f"{float(v) * factor:.6g}" for v in node.text.split())


def _rgba(rgb) -> str:
    return " ".join(f"{float(c):.4f}" for c in rgb) + " 1"


def demonstrator_sdf(arm_scale: float = 1.0, body_scale: float = 1.0, hand_scale: float = 1.0,
                     skin_rgb=None, shirt_rgb=None, hand_rgb=None) -> str:
    """Returns the demonstrator's SDF text with the given proportions and colours.

    Args:
        arm_scale, body_scale, hand_scale: factors on the right arm's, the body's and the hand's lengths.
        skin_rgb, shirt_rgb, hand_rgb: colours in [0, 1]; None keeps the model's own.

    Every visual accepts the ``main`` renderer; the right hand also accepts ``hand_only``, which renders
    the hand alone so that the dataset can tell when it is occluded.
    """
    for name, value in (("arm_scale", arm_scale), ("body_scale", body_scale), ("hand_scale", hand_scale)):
        if not (np.isfinite(value) and 0.5 <= value <= 2.0):
            raise ValueError(f"{name} must be within [0.5, 2], not {value}")
    ET.register_namespace("drake", DRAKE_NS)
    tree = ET.parse(model_path("demonstrator.sdf"))
    model = tree.getroot().find("model")
    factors = {"body": body_scale, "arm": arm_scale, "hand": hand_scale}
    links = {link.get("name"): link for link in model.findall("link")}
    for name, link in links.items():
        factor = factors[_LINK_SEGMENT[name]]
        for child in list(link.findall("visual")) + list(link.findall("collision")) + list(link.findall("inertial")):
            _scale_pose(child, factor)
            geometry = child.find("geometry")
            if geometry is not None:
                _scale_geometry(geometry, factor)
        for visual in link.findall("visual"):
            role = visual.get("name")
            colour = None
            if role == "hand":
                colour = hand_rgb
            elif role.startswith("skin_"):
                colour = skin_rgb
            elif role.startswith("shirt_"):
                colour = shirt_rgb
            if colour is not None:
                visual.find("material/diffuse").text = _rgba(colour)
            renderers = [MAIN_RENDERER] + ([HAND_ONLY_RENDERER] if role == "hand" else [])
            for renderer in renderers:
                ET.SubElement(visual, f"{{{DRAKE_NS}}}accepting_renderer").text = renderer
    for joint in model.findall("joint"):
        parent = joint.findtext("parent")
        if parent in links:
            _scale_pose(joint, factors[_LINK_SEGMENT[parent]])
    for frame in model.findall("frame"):
        _scale_pose(frame, factors[_LINK_SEGMENT[frame.get("attached_to")]])
    return ET.tostring(tree.getroot(), encoding="unicode")


def clutter_sdf(clutter, background_rgb) -> str:
    """Returns a static SDF model of the room: a back wall in ``background_rgb`` and the clutter objects."""
    visuals = [
        f"""<visual name="wall"><pose>0 1.4 1.2 0 0 0</pose><geometry><box><size>6 0.05 4</size></box></geometry>
<material><diffuse>{_rgba(background_rgb)}</diffuse></material><drake:accepting_renderer>{MAIN_RENDERER}</drake:accepting_renderer></visual>"""
    ]
    for index, item in enumerate(clutter):
        sx, sy, sz = item.size
        if item.shape == "box":
            geometry = f"<box><size>{sx:.4f} {sy:.4f} {sz:.4f}</size></box>"
        elif item.shape == "cylinder":
            geometry = f"<cylinder><radius>{sx / 2:.4f}</radius><length>{sz:.4f}</length></cylinder>"
        elif item.shape == "sphere":
            geometry = f"<sphere><radius>{sx / 2:.4f}</radius></sphere>"
        else:
            raise ValueError(f"unknown clutter shape {item.shape!r}")
        x, y, z = item.position
        visuals.append(
            f"""<visual name="clutter_{index}"><pose>{x:.4f} {y:.4f} {z:.4f} 0 0 {item.yaw:.4f}</pose><geometry>{geometry}</geometry>
<material><diffuse>{_rgba(item.rgb)}</diffuse></material><drake:accepting_renderer>{MAIN_RENDERER}</drake:accepting_renderer></visual>"""
        )
    body = "\n".join(visuals)
    return f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="{DRAKE_NS}"><model name="room"><static>true</static><link name="room">
{body}
</link></model></sdf>"""
