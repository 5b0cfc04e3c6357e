"""The recorded page's geometry and annotations without a browser (tests/test_imitation.py opens the
page in Chromium): the paths' tubes, the two viewpoints, the title, legend and side viewer."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from gest_drake.playback import (END_EFFECTOR_RGB, OBSERVED_HAND_RGB, PlaybackPage, View, frame_views, page_html,
                                 tube_mesh)


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(np.einsum("sk,nsk->ns", ab, points[:, None] - a) / np.einsum("sk,sk->s", ab, ab), 0, 1)
    nearest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


@pytest.mark.parametrize("name", ["helix", "there and back"])
def test_tube_vertices_lie_at_the_radius_around_the_path(name):
    s = np.linspace(0, 1, 40)
    if name == "helix":
        path = np.column_stack([0.1 * np.cos(8 * s), 0.1 * np.sin(8 * s), 0.3 * s])
    else:  # closer/away: straight along a line and back, with a repeated point at the turn
        depth = np.concatenate([s, s[::-1]])
        path = np.column_stack([np.zeros_like(depth), depth * 0.3, np.zeros_like(depth)])
    vertices, faces = tube_mesh(path, 0.004, sides=8)
    assert np.all(np.isfinite(vertices)) and faces.dtype == np.int32
    distinct = 1 + int(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9))
    assert vertices.shape == (3, 8 * distinct) and faces.shape == (3, 2 * 8 * (distinct - 1))
    assert faces.min() == 0 and faces.max() == vertices.shape[1] - 1
    # every ring vertex is the radius away from its own path point, and no nearer to the path
    rings = vertices.T.reshape(distinct, 8, 3)
    centres = path[np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])]
    np.testing.assert_allclose(np.linalg.norm(rings - centres[:, None], axis=2), 0.004, rtol=1e-9)
    if name == "helix":  # (at a turn straight back the ring's plane holds the path: no minimum there)
        assert _distance_to_polyline(vertices.T, path).min() > 0.0035


def test_a_path_without_length_gives_no_tube():
    vertices, faces = tube_mesh(np.ones((5, 3)), 0.01)
    assert vertices.shape == (3, 0) and faces.shape == (3, 0)


def _look_at_camera(eye, target) -> RigidTransform:
    """A Drake camera frame (x right, y down, z forward) at ``eye`` looking at ``target``, no roll."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    return RigidTransform(RotationMatrix(np.column_stack([right, np.cross(forward, right), forward])), eye)


def _picture_x(view: View, point: np.ndarray) -> float:
    """Where ``point`` lands across a z-up look-at camera's picture (positive: right of centre)."""
    forward = (view.target - view.position) / np.linalg.norm(view.target - view.position)
    return float(np.dot(point - view.position, np.cross(forward, [0, 0, 1.0])))


def test_the_views_stand_at_the_camera_and_beside_it():
    rng = np.random.default_rng(0)
    points = np.array([-0.2, 0.0, 1.4]) + rng.normal(scale=0.15, size=(50, 3))
    eye = np.array([0.3, -2.6, 1.5])
    X_WC = _look_at_camera(eye, np.array([0.0, 0.0, 1.3]))
    person, side, towards = frame_views(X_WC, points, margin=1.4)
    np.testing.assert_array_equal(person.position, eye)  # the video's centre of projection
    axis = (person.target - eye) / np.linalg.norm(person.target - eye)
    angles = np.degrees(np.arccos((points - eye) @ axis / np.linalg.norm(points - eye, axis=1)))
    assert angles.max() * 1.4 == pytest.approx(person.fov_deg / 2)  # every point inside, with the margin
    # The side view looks across the camera's line of sight (perpendicular to its forward axis) from
    # the picture's left, and the camera lies on the side it reports.
    side_axis = (side.target - side.position) / np.linalg.norm(side.target - side.position)
    assert abs(side_axis @ X_WC.rotation().matrix()[:, 2]) < 1e-9
    assert side_axis @ X_WC.rotation().matrix()[:, 0] > 0.99
    assert (_picture_x(side, eye) > 0) == (towards == "right")
    # all points inside the side view too
    side_angles = np.degrees(np.arccos((points - side.position) @ side_axis
                                       / np.linalg.norm(points - side.position, axis=1)))
    assert side_angles.max() < side.fov_deg / 2


STATIC = """<!DOCTYPE html>
<html>
<head>
  <meta charset=utf-8>
  <title>Drake MeshCat</title>
</head>
<body>
  <div id="meshcat-pane"></div>
  <script type="text/javascript">/* the library */</script>
  <script>
    var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  </script>
</body>
</html>
"""


def test_the_page_gets_title_heading_legend_and_side_viewer():
    view = View(np.array([1.0, 2.0, 3.0]), np.zeros(3), 40.0)
    page = PlaybackPage(title="rotating, trajectory mode: a<b>.avi", details=("Table 1 indicator: 97.0",),
                        legend=(("end effector path", END_EFFECTOR_RGB), ("observed hand path", OBSERVED_HAND_RGB)),
                        side_view=view, side_caption="side view")
    text = page_html(STATIC, page)
    assert "<title>rotating, trajectory mode: a&lt;b&gt;.avi</title>" in text and "Drake MeshCat" not in text
    assert "<h1>rotating, trajectory mode: a&lt;b&gt;.avi</h1>" in text and "Table 1 indicator: 97.0" in text
    # the swatches carry the lines' own colours
    assert "background:rgb(26, 102, 255)" in text and "background:rgb(26, 178, 64)" in text
    # the overlay comes first in the body; the patch runs after the library, before the page's viewer
    assert text.index("gest-drake-overlay") > text.index("<body>")
    assert text.index("/* the library */") < text.index("MeshCat.Viewer.prototype.handle_command") \
        < text.index("var viewer = new MeshCat.Viewer")
    # the side camera in Meshcat's y-up frame: (x, y, z) -> (x, z, -y)
    assert '"position": [1.0, 3.0, -2.0]' in text
    # without a viewer to patch, no side pane is promised
    bare = page_html(STATIC.replace("var viewer = new MeshCat.Viewer", "var other = 1; //"), page)
    assert 'id="gest-drake-side"' not in bare and "handle_command" not in bare and "<h1>" in bare
