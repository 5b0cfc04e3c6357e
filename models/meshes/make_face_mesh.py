"""Writes face.obj and face.png: the realistic demonstrator's face (``gest-drake dataset --realism``).

face.obj is the unit sphere of sphere_fine.obj with texture coordinates projected from the front
(u = (1 + x) / 2, v = (1 + z) / 2: the camera, in front of the person, sees the texture as drawn, the
ellipsoid's shading on top). The demonstrator scales it to the face ellipsoid (0.075 x 0.095 x 0.11 m
half-axes) and colours it with the take's skin colour: face.png is a MULTIPLIER of that colour (Drake's
VTK renderer multiplies a diffuse map by the material's diffuse colour), 1 on the bare skin.

face.png paints what makes a face a face to OpenCV's frontal Haar cascades and to a webcam at 2-4 m:
shadowed eye sockets with dark eyes and brows (the dark band across the upper face), a bright nose
bridge with shaded sides and the shadow under it, the mouth's dark line between tinted lips and the
shadow under the lower lip, cheeks falling off towards the jaw. Every mark is smooth (Gaussian
profiles, edges a few texels wide) so that a face of 15-60 px is not aliased. The layout is in metres on
the face (the eyes 64 mm apart, 22 mm above the ellipsoid's centre), an average adult face.

Run from this folder: ``python make_face_mesh.py`` (not needed at run time; the files are shipped).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HALF_WIDTH_M, HALF_HEIGHT_M = 0.075, 0.11  # the face ellipsoid's half-axes across and up (skin_face)
TEXTURE_SIZE = 256


def _gauss(x, z, cx, cz, sx, sz):
    return np.exp(-0.5 * (((x - cx) / sx) ** 2 + ((z - cz) / sz) ** 2))


def _inside(x, z, cx, cz, ax, az, edge):
    """A soft ellipse: 1 inside, 0 outside, over a rim ``edge`` (share of the radius) wide."""
    r = np.sqrt(((x - cx) / ax) ** 2 + ((z - cz) / az) ** 2)
    return np.clip((1.0 + edge / 2 - r) / edge, 0.0, 1.0)


# The marks' strengths (darkening shares, values; see face_texture). Chosen on rendered realistic takes at
# 1.5-4 m (the share of frames on which OpenCV's frontal-face cascade finds the face), within the ranges
# of real faces under room light.
FACE = dict(socket=0.75, socket_sx=0.0123, socket_sz=0.0062, white=0.397, iris=0.147, brow=0.2,
            brow_thick=0.0057, brow_lift=0.0306, nose_side=0.312, under_nose=0.722, nostril=0.502,
            lip_line=0.925, under_lip=0.565, cheek=0.179, chin=0.349, temple=0.114, eye_z=0.0197,
            hairline=None, hair=0.152)


def face_texture(size: int = TEXTURE_SIZE, **changes) -> np.ndarray:
    """The face's colour multiplier, size x size x 3 float in [0, 1]; row 0 is the top (v = 1).
    ``changes`` override entries of FACE."""
    p = dict(FACE, **changes)
    centres = (np.arange(size) + 0.5) / size
    x = (2 * centres[None, :] - 1) * HALF_WIDTH_M            # metres, right of the picture = +x
    z = (1 - 2 * centres[:, None]) * HALF_HEIGHT_M           # metres, up
    x, z = np.broadcast_arrays(x, z)
    grey = np.ones_like(x)
    tint = np.ones(x.shape + (3,))
    ax = np.abs(x)
    # Cheeks and jaw fall off towards the sides and under the chin (the ellipsoid's own shading adds to it).
    grey *= 1 - p["cheek"] * np.clip((ax - 0.045) / 0.03, 0, 1) ** 1.5
    grey *= 1 - p["chin"] * np.clip((-z - 0.07) / 0.035, 0, 1)
    # Temples a little darker beside the eyes; the forehead bright.
    grey *= 1 - p["temple"] * _gauss(ax, z, 0.066, 0.03, 0.008, 0.025)
    for sign in (-1.0, 1.0):
        ex, ez = sign * 0.032, p["eye_z"]
        # The eye socket's shadow, wide and soft, deepest at the inner corner under the brow.
        grey *= 1 - p["socket"] * _gauss(x, z, ex - sign * 0.002, ez + 0.002, p["socket_sx"], p["socket_sz"])
        # The eye: white, then iris and pupil, the upper lid's lash line.
        white = _inside(x, z, ex, ez, 0.0135, 0.0062, 0.35)
        grey = grey * (1 - white) + white * p["white"] * grey ** 0.5
        iris = _inside(x, z, ex, ez - 0.0005, 0.0062, 0.0062, 0.4) * white
        grey = grey * (1 - iris) + iris * p["iris"]
        lid = np.exp(-0.5 * ((z - (ez + 0.0055 - 9 * (x - ex) ** 2)) / 0.0018) ** 2) * (np.abs(x - ex) < 0.015)
        grey *= 1 - 0.75 * lid
        # The brow: a thick dark arc above the eye, thicker at its inner end.
        t = (x - ex) * sign                                    # along the brow, + outwards
        arc = ez + p["brow_lift"] + 0.004 * np.cos(np.clip(t / 0.024, -1, 1) * np.pi / 2) - 0.003 * (t > 0) * (t / 0.02)
        thick = p["brow_thick"] - 0.0012 * np.clip(t / 0.022, -1, 1)
        brow = np.exp(-0.5 * ((z - arc) / thick) ** 2) * np.clip((0.026 - np.abs(t + 0.002)) / 0.004, 0, 1)
        grey *= 1 - p["brow"] * brow
        # The nose's shaded sides, nostrils.
        grey *= 1 - p["nose_side"] * _gauss(x, z, sign * 0.0125, -0.008, 0.0045, 0.017)
        grey *= 1 - p["nostril"] * _gauss(x, z, sign * 0.0075, -0.029, 0.003, 0.0022)
    # The bridge of the nose stays bright between the sockets; the shadow under the nose.
    grey *= 1 - p["under_nose"] * _gauss(x, z, 0.0, -0.032, 0.013, 0.0035)
    # The mouth: tinted lips, the dark line between them, the shadow under the lower lip.
    mz = -0.055
    lips = _inside(x, z, 0.0, mz, 0.024, 0.0085, 0.5)
    tint = tint * (1 - lips[..., None]) + lips[..., None] * np.array([0.88, 0.62, 0.62])
    line = np.exp(-0.5 * ((z - (mz + 0.0006 - 2.5 * x ** 2)) / 0.0017) ** 2) * np.clip((0.024 - ax) / 0.004, 0, 1)
    grey *= 1 - p["lip_line"] * line
    grey *= 1 - p["under_lip"] * _gauss(x, z, 0.0, mz - 0.0135, 0.014, 0.004)
    if p["hairline"] is not None:
        # Hair over the top of the forehead and at the temples (a multiplier of the skin: dark brown).
        edge = p["hairline"] - 0.25 * np.clip(ax - 0.03, 0, None) ** 2 / 0.01 * 0.4
        hair = np.clip((z - edge) / 0.006, 0, 1)
        side = np.clip((ax - 0.062) / 0.006, 0, 1) * np.clip((z - 0.0) / 0.01, 0, 1)
        hair = np.maximum(hair, side)
        grey = grey * (1 - hair) + hair * p["hair"]
    return np.clip(grey[..., None] * tint, 0.0, 1.0)


def face_obj(sphere_obj: str) -> str:
    """sphere_obj's unit sphere with front-projected texture coordinates (and its normals)."""
    vertices, faces = [], []
    for line in sphere_obj.splitlines():
        parts = line.split()
        if parts and parts[0] == "v":
            vertices.append([float(v) for v in parts[1:4]])
        elif parts and parts[0] == "f":
            faces.append([int(p.split("/")[0]) for p in parts[1:]])
    lines = ["# the face: unit sphere (sphere_fine.obj) with front-projected texture coordinates (gest-drake;",
             "# written by make_face_mesh.py); no material library: the SDF gives the colour and face.png"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"vt {0.5 + 0.5 * x:.6f} {0.5 + 0.5 * z:.6f}" for x, _, z in vertices]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]  # a unit sphere's normals are its points
    lines += ["f " + " ".join(f"{i}/{i}/{i}" for i in face) for face in faces]
    return "\n".join(lines) + "\n"


def main() -> None:
    import cv2

    here = Path(__file__).resolve().parent
    (here / "face.obj").write_text(face_obj((here / "sphere_fine.obj").read_text()))
    texture = np.round(face_texture() * 255).astype(np.uint8)
    cv2.imwrite(str(here / "face.png"), cv2.cvtColor(texture, cv2.COLOR_RGB2BGR))


if __name__ == "__main__":
    main()
