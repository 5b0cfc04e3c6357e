"""The recorded imitation as one self-contained HTML page: Meshcat's static page, annotated.

Meshcat's page (``Meshcat.StaticHtml``) replays the scene and the recorded animation but says nothing
about them. :func:`write_html` adds what a reader needs: a title (gesture, mode, video), a legend whose
colours are the lines' own, the camera where the demonstrator's camera stood (framed on the arm, so the
paths look as the person's did), a loop, and a second, smaller view from the side, in which a motion
along the camera's line of sight (closer/away) reads as a motion across the picture.

Geometry is in the world frame (metres, z up); Meshcat's three.js frame is y up: (x, y, z) -> (x, z, -y).
"""

from __future__ import annotations

import html as html_text
import json
import os
from dataclasses import dataclass

import numpy as np

from gest_drake.errors import GestDrakeError

OBSERVED_HAND_RGB = (0.1, 0.7, 0.25)     # the retargeted observed hand path
END_EFFECTOR_RGB = (0.1, 0.4, 1.0)       # the end effector's path
LINE_OF_SIGHT_RGB = (0.45, 0.45, 0.45)   # towards the demonstrator's camera (a point in the person's view)
# three.js plays a clip `repetitions` times; an integer is all Meshcat's recording carries, and at 30 fps
# this one lasts for years
LOOP_REPETITIONS = 2 ** 31 - 1
CAMERA_OBJECT = "/Cameras/default/rotated/<object>"


@dataclass(frozen=True)
class View:
    """A viewpoint: camera position and the point it looks at (world, metres), vertical field of view."""

    position: np.ndarray
    target: np.ndarray
    fov_deg: float


@dataclass(frozen=True)
class PlaybackPage:
    """What the page shows beside the scene.

    Attributes:
        title: the page's title and heading.
        details: lines under the heading (plain text).
        legend: (label, rgb in 0..1) per line drawn.
        side_view: the second view, or None for none.
        side_caption: the second view's caption (plain text).
    """

    title: str
    details: tuple[str, ...] = ()
    legend: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    side_view: View | None = None
    side_caption: str = ""


def frame_views(X_WC, points_world: np.ndarray, margin: float = 1.4) -> tuple[View, View, str]:
    """The person's view and a side view of ``points_world`` (N x 3: the arm's base and both paths).

    The person's view stands at the demonstrator camera's centre (X_WC, a Drake camera frame: x right,
    y down, z forward), so the scene projects as in the video, and looks at the points' bounding sphere
    with a field of view ``margin`` times the widest angle of a point off its axis. The side view looks across the camera's line of
    sight from the picture's left (the arm's outer side: the robot stands at the person's right
    shoulder), at the same sphere.

    Returns:
        (person's view, side view, "right" or "left": where the demonstrator's camera lies in the side
        view's picture).
    """
    points = np.asarray(points_world, float).reshape(-1, 3)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(float(np.linalg.norm(points - centre, axis=1).max()), 0.05)
    eye = np.asarray(X_WC.translation(), float)
    axis = centre - eye
    if np.linalg.norm(axis) < 1e-6:
        axis = X_WC.rotation().matrix()[:, 2]
    axis = axis / np.linalg.norm(axis)
    rays = points - eye
    rays /= np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-9)
    # the widest angle of any point off the view's axis (near points count more, as in the video)
    widest = float(np.arccos(np.clip(rays @ axis, -1.0, 1.0)).max())
    half_angle = min(margin * max(widest, np.radians(2.0)), np.radians(60.0))
    person = View(eye, centre, float(np.degrees(2 * half_angle)))
    R = X_WC.rotation().matrix()
    right, forward = R[:, 0], R[:, 2]
    side_fov = 40.0
    side_distance = 1.15 * radius / np.sin(np.radians(side_fov / 2))
    side = View(centre - side_distance * right, centre, side_fov)
    # The side camera looks along `right` with z up: its picture's right is right x z.
    screen_right = np.cross(right, [0.0, 0.0, 1.0])
    towards = "right" if float(np.dot(screen_right, -forward)) > 0 else "left"
    return person, side, towards


def set_view(meshcat, view: View) -> None:
    """Puts Meshcat's camera at ``view`` (recorded in the static page too)."""
    meshcat.SetCameraPose(np.asarray(view.position, float), np.asarray(view.target, float))
    meshcat.SetProperty(CAMERA_OBJECT, "fov", float(view.fov_deg))


def tube_mesh(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """A closed-ring tube along a polyline, for paths a browser draws wider than one pixel (WebGL lines
    are one pixel wide whatever their width says).

    Args:
        points: (N, 3) polyline; consecutive repeats are dropped.
        radius: the tube's radius (same unit).
        sides: vertices per ring.

    Returns:
        (vertices 3 x V, faces 3 x F int32) for Meshcat.SetTriangleMesh; empty when fewer than two
        distinct points remain. Rings are carried along by double reflection (Wang et al. 2008), so they
        do not twist where the path turns.
    """
    points = np.asarray(points, float).reshape(-1, 3)
    if len(points):
        keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
        points = points[keep]
    if len(points) < 2:
        return np.zeros((3, 0)), np.zeros((3, 0), np.int32)
    segments = np.diff(points, axis=0)
    segments /= np.linalg.norm(segments, axis=1, keepdims=True)
    tangents = np.vstack([segments[:1], segments[:-1] + segments[1:], segments[-1:]])
    small = np.linalg.norm(tangents, axis=1) < 1e-9  # a path turning straight back
    tangents[small] = np.vstack([segments[:1], segments])[small]
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals = np.empty_like(tangents)
    helper = np.eye(3)[int(np.argmin(np.abs(tangents[0])))]
    normals[0] = np.cross(tangents[0], helper) / np.linalg.norm(np.cross(tangents[0], helper))
    for i in range(1, len(points)):
        v1 = points[i] - points[i - 1]
        r = normals[i - 1] - 2 * (v1 @ normals[i - 1]) / (v1 @ v1) * v1
        t = tangents[i - 1] - 2 * (v1 @ tangents[i - 1]) / (v1 @ v1) * v1
        v2 = tangents[i] - t
        c2 = v2 @ v2
        normals[i] = r if c2 < 1e-18 else r - 2 * (v2 @ r) / c2 * v2
    binormals = np.cross(tangents, normals)
    angles = 2 * np.pi * np.arange(sides) / sides
    rings = (points[:, None] + radius * (np.cos(angles)[None, :, None] * normals[:, None]
                                         + np.sin(angles)[None, :, None] * binormals[:, None]))
    i, k = np.meshgrid(np.arange(len(points) - 1), np.arange(sides), indexing="ij")
    a, b = i * sides + k, i * sides + (k + 1) % sides
    c, d = a + sides, b + sides
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return rings.reshape(-1, 3).T.copy(), faces.T.astype(np.int32).copy()


def draw_paths(meshcat, hand_targets_world: np.ndarray, end_effector_world: np.ndarray,
               line_of_sight: tuple[np.ndarray, np.ndarray] | None = None, radius: float = 0.004) -> None:
    """Draws the retargeted observed hand path and the end effector's path as tubes of ``radius``
    metres (colours above) and, optionally, a segment (start, end) of the camera's line of sight."""
    from pydrake.geometry import Rgba

    for name, path, rgb in (("observed_hand_path", hand_targets_world, OBSERVED_HAND_RGB),
                            ("end_effector_path", end_effector_world, END_EFFECTOR_RGB)):
        vertices, faces = tube_mesh(path, radius)
        if faces.size:
            meshcat.SetTriangleMesh(name, vertices, faces, Rgba(*rgb, 1.0))
    if line_of_sight is not None:
        segment = np.column_stack([np.asarray(p, float) for p in line_of_sight])
        meshcat.SetLine("line_of_sight", segment, 2.0, Rgba(*LINE_OF_SIGHT_RGB, 1.0))


def loop_recording(visualizer) -> None:
    """Makes a MeshcatVisualizer's recording play in a loop (before PublishRecording)."""
    from pydrake.geometry import MeshcatAnimation

    recording = visualizer.get_mutable_recording()
    recording.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    recording.set_repetitions(LOOP_REPETITIONS)


def _y_up(point) -> list[float]:
    x, y, z = (float(v) for v in point)
    return [x, z, -y]


def _css_rgb(rgb) -> str:
    return "rgb({}, {}, {})".format(*(int(round(255 * float(c))) for c in rgb))


def _overlay(page: PlaybackPage) -> str:
    escape = html_text.escape
    rows = "".join(f"<div>{escape(line)}</div>" for line in page.details)
    legend = "".join(
        f'<div class="gd-legend"><span class="gd-swatch" style="background:{_css_rgb(rgb)}"></span>'
        f"{escape(label)}</div>" for label, rgb in page.legend)
    side = ""
    if page.side_view is not None:
        side = (f'<div id="gest-drake-side"><div id="gest-drake-side-pane"></div>'
                f'<div class="gd-caption">{escape(page.side_caption)}</div></div>')
    return f"""
  <style>
    #gest-drake-overlay {{ position: fixed; top: 8px; left: 8px; z-index: 10; max-width: 46vw;
      font: 13px/1.4 system-ui, sans-serif; color: #111; background: rgba(255, 255, 255, 0.86);
      padding: 8px 12px; border-radius: 6px; pointer-events: none; }}
    #gest-drake-overlay h1 {{ font-size: 16px; margin: 0 0 4px; }}
    .gd-legend {{ margin-top: 2px; }}
    .gd-swatch {{ display: inline-block; width: 26px; height: 5px; margin-right: 8px; vertical-align: middle; }}
    #gest-drake-side {{ position: fixed; right: 8px; bottom: 8px; z-index: 10; width: 30vw; height: 34vh;
      background: #fff; border: 1px solid #888; border-radius: 6px; overflow: hidden; }}
    #gest-drake-side-pane {{ width: 100%; height: calc(100% - 20px); overflow: hidden; }}
    #gest-drake-side .dg {{ display: none !important; }}
    .gd-caption {{ height: 20px; font: 12px/20px system-ui, sans-serif; text-align: center; color: #222; }}
  </style>
  <div id="gest-drake-overlay"><h1>{escape(page.title)}</h1>{rows}{legend}</div>
  {side}
"""


def _side_viewer_script(view: View) -> str:
    """Patches MeshCat.Viewer so that every scene and animation command the page's viewer receives is
    replayed, cloned, on a second viewer with its own camera (the page's camera commands are not)."""
    camera = json.dumps(dict(position=_y_up(view.position), target=_y_up(view.target), fov=float(view.fov_deg)))
    return f"""<script>
  (function () {{
    const camera = {camera};
    const handle = MeshCat.Viewer.prototype.handle_command;
    let side = null;
    function is_camera_command(command) {{
      return command.type === "set_target" || String(command.path || "").startsWith("/Cameras");
    }}
    MeshCat.Viewer.prototype.handle_command = function (command) {{
      const mirrored = this === window.viewer && !is_camera_command(command);
      const copy = mirrored ? structuredClone(command) : null;  // set_animation rewrites its paths
      handle.call(this, command);
      if (!mirrored) return;
      if (side === null) {{
        side = new MeshCat.Viewer(document.getElementById("gest-drake-side-pane"));
        handle.call(side, {{type: "set_property", path: "{CAMERA_OBJECT}", property: "fov", value: camera.fov}});
        handle.call(side, {{type: "set_property", path: "{CAMERA_OBJECT}", property: "position",
                            value: camera.position}});
        handle.call(side, {{type: "set_target", value: camera.target}});
        // the page's own look (Drake's background and lights, which it sets by direct calls)
        side.set_property(["Background", "<object>"], "top_color", [.95, .95, 1.0]);
        side.set_property(["Background", "<object>"], "bottom_color", [.32, .32, .35]);
        side.set_property(["Lights", "SpotLight", "<object>"], "intensity", 30);
        side.set_property(["Lights", "PointLightNegativeX", "<object>"], "intensity", 25);
        side.set_property(["Lights", "PointLightPositiveX", "<object>"], "intensity", 25);
        side.set_property(["Lights", "AmbientLight", "<object>"], "intensity", 0.3);
        side.set_property(["Lights", "FillLight", "<object>"], "intensity", 0.5);
        window.gest_drake_side_viewer = side;
      }}
      handle.call(side, copy);
    }};
  }})();
  </script>
"""


def page_html(static_html: str, page: PlaybackPage) -> str:
    """Meshcat's static page with ``page``'s title, heading, legend and side view."""
    text = static_html
    title = f"<title>{html_text.escape(page.title)}</title>"
    start, end = text.find("<title>"), text.find("</title>")
    if 0 <= start < end:
        text = text[:start] + title + text[end + len("</title>"):]
    else:
        text = text.replace("<head>", "<head>\n  " + title, 1)
    side_view = page.side_view
    anchor = text.find("var viewer = new MeshCat.Viewer(")
    script_start = text.rfind("<script", 0, anchor) if anchor >= 0 else -1
    if side_view is not None and script_start < 0:
        side_view = None  # another Meshcat page layout: no second viewer rather than a broken one
    if side_view is not None:
        text = text[:script_start] + _side_viewer_script(side_view) + text[script_start:]
    overlay = _overlay(page if side_view is not None else PlaybackPage(page.title, page.details, page.legend))
    body = text.find("<body>")
    if body < 0:
        raise GestDrakeError("Meshcat returned an HTML page without a <body>")
    body += len("<body>")
    return text[:body] + overlay + text[body:]


def write_html(meshcat, path: os.PathLike | str, page: PlaybackPage | None = None) -> None:
    """Writes Meshcat's scene and recorded animation as one self-contained HTML file, atomically,
    annotated by ``page`` when given."""
    from gest_drake.store import atomic_path

    text = meshcat.StaticHtml()
    if "<html" not in text[:2000].lower():
        raise GestDrakeError("Meshcat returned no HTML page")
    if page is not None:
        text = page_html(text, page)
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
