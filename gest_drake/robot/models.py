"""Where the shipped models live and how a Drake Parser finds them.

The folder ``models/`` of the source tree is installed as the package ``gest_drake.models`` (see
pyproject.toml), so a plain ``pip install .`` carries it. Models are loaded by ``package://gest_drake/...``
URL through one function that configures a Parser's package map (the manipulation course's
``ConfigureParser`` idiom), never by a file path.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

PACKAGE_NAME = "gest_drake"
IMITATOR_URL = "package://gest_drake/imitator_arm.sdf"
DEMONSTRATOR_URL = "package://gest_drake/demonstrator.sdf"

# Joint order shared by the imitator, the demonstrator's right arm, the GRNN's outputs and every
# joint-angle array in gest-drake (radians). Signs: at zero the arm hangs straight down; positive
# flexion raises it forward (towards the camera), positive abduction raises it sideways, away from the
# body; positive elbow flexion bends the forearm forward.
JOINT_NAMES = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "wrist_pronation",
    "wrist_flexion",
)


def models_dir() -> Path:
    """Returns the folder that holds ``package.xml`` and the SDF models."""
    # A source checkout's own models first (a git worktree imported through PYTHONPATH while another
    # checkout is installed editable must see its own meshes), then the installed package's.
    checkout = Path(__file__).resolve().parents[2] / "models"
    if (checkout / "package.xml").is_file() and (checkout / "demonstrator.sdf").is_file():
        return checkout
    try:
        root = Path(str(importlib.resources.files("gest_drake.models")))
    except ModuleNotFoundError:  # pragma: no cover - only in a broken install
        root = Path(__file__).resolve().parents[2] / "models"
    if not (root / "package.xml").is_file():  # a source checkout run without installing
        root = Path(__file__).resolve().parents[2] / "models"
    if not (root / "package.xml").is_file():
        raise FileNotFoundError(f"gest-drake models not found (looked for package.xml in {root})")
    return root


def model_path(name: str) -> Path:
    """Returns the file path of a shipped model, e.g. ``model_path("imitator_arm.sdf")``."""
    path = models_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"no model named {name!r} in {models_dir()}")
    return path


def configure_parser(parser) -> None:
    """Adds the gest_drake package to a ``pydrake.multibody.parsing.Parser``'s package map."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(models_dir()))
