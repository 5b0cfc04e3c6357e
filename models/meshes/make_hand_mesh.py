"""Writes hand_open.obj: a low-poly open right hand (palm, four fingers, thumb), in the frame of the
demonstrator's ``right_hand`` link (wrist at the origin, fingers along -z, palm normal along x, width
along y), the size of the model's hand ellipsoid (0.04 x 0.09 x 0.17 m). About 200 triangles: Drake's
VTK renderer under software GL pays per triangle, so every part is a six-sided prism or a frustum.

Run from this folder: ``python make_hand_mesh.py`` (not needed at run time; the .obj is shipped).
"""

from __future__ import annotations

import numpy as np


def _frustum(base_centre, tip_centre, base_half, tip_half, sides=6, tip_point=True):
    """A prism/frustum with elliptical sections: base_half/tip_half are (a, b) half sizes along x, y."""
    base_centre, tip_centre = np.asarray(base_centre, float), np.asarray(tip_centre, float)
    axis = tip_centre - base_centre
    axis /= np.linalg.norm(axis)
    u = np.cross(axis, [0.0, 1.0, 0.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    angles = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    ring = lambda c, half: [c + half[0] * np.cos(a) * u + half[1] * np.sin(a) * v for a in angles]
    vertices = ring(base_centre, base_half) + ring(tip_centre, tip_half)
    faces = []
    for i in range(sides):
        j = (i + 1) % sides
        faces += [(i, j, sides + j), (i, sides + j, sides + i)]
    base = len(vertices)
    vertices.append(base_centre)
    faces += [(base, j, i) for i, j in ((i, (i + 1) % sides) for i in range(sides))]
    tip = len(vertices)
    vertices.append(tip_centre + (0.6 * max(tip_half) * axis if tip_point else 0.0))
    faces += [(tip, sides + i, sides + (i + 1) % sides) for i in range(sides)]
    return np.array(vertices), faces


def hand_parts():
    parts = []
    # Palm: a flattened octagonal frustum from the wrist (narrow) to the knuckles (wide).
    parts.append(_frustum((0, 0, 0.0), (0, 0, -0.095), (0.012, 0.030), (0.014, 0.043), sides=8, tip_point=False))
    # Fingers (index to little finger, across y), slightly spread, each a tapering hexagonal prism.
    for y, length, spread in ((-0.031, 0.068, -0.12), (-0.010, 0.076, -0.04), (0.011, 0.071, 0.04),
                              (0.031, 0.056, 0.12)):
        base = np.array([0.0, y, -0.090])
        tip = base + length * np.array([0.0, np.sin(spread), -np.cos(spread)])
        parts.append(_frustum(base, tip, (0.0095, 0.0095), (0.0075, 0.0075)))
    # Thumb: from the palm's side near the wrist, out and down, a little in front of the palm.
    base = np.array([0.004, -0.036, -0.030])
    tip = base + 0.062 * np.array([0.30, -0.62, -0.72]) / np.linalg.norm([0.30, -0.62, -0.72])
    parts.append(_frustum(base, tip, (0.011, 0.011), (0.008, 0.008)))
    return parts


def write_obj(path: str) -> None:
    lines = ["# open right hand: palm, four fingers, thumb; written by make_hand_mesh.py (gest-drake)"]
    vertex_lines, normal_lines, face_lines = [], [], []
    offset = 0
    for vertices, faces in hand_parts():
        normals = np.zeros_like(vertices)
        for a, b, c in faces:
            n = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
            normals[[a, b, c]] += n
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        vertex_lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
        normal_lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals]
        face_lines += [f"f {a + 1 + offset}//{a + 1 + offset} {b + 1 + offset}//{b + 1 + offset} "
                       f"{c + 1 + offset}//{c + 1 + offset}" for a, b, c in faces]
        offset += len(vertices)
    with open(path, "w") as handle:
        handle.write("\n".join(lines + vertex_lines + normal_lines + face_lines) + "\n")


if __name__ == "__main__":
    write_obj("hand_open.obj")
