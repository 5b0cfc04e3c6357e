"""How well an imitation came out, for one imitation (``gest-drake imitate``) and for a whole evaluation.

- The shape indicator of seed 000's Table 1 (the gesture's, gest_drake.core.gestures) on the end effector's path as the
  demonstrator's camera sees it, its size the apparent area of a sphere of END_EFFECTOR_RADIUS_M metres
  about it (the closer/away indicator needs a size; its R^2 does not depend on the radius).
- The automated observer (in place of seed 000's poll, Tables 2-3): the robot's imitation rendered by the
  take's camera in the take's room (gest_drake.demonstrator.robot_scene), run back through the people's
  perception without its face prior (the robot has no face, and the prior boxed the robot's hand, the
  only skin in view, as one) and classified.
"""

from __future__ import annotations

import numpy as np

from gest_drake.errors import InvalidArgument

END_EFFECTOR_RADIUS_M = 0.05


def project_to_camera(points_world: np.ndarray, X_WC, K: np.ndarray, width: int, height: int) -> np.ndarray:
    """World points (T x 3) -> image frame (T x 2, px) of the camera X_WC, K."""
    from gest_drake.core.camera import project

    X_CW = X_WC.inverse()
    p_c = points_world @ X_CW.rotation().matrix().T + X_CW.translation()
    return project(p_c, K, width, height)


def end_effector_view(chain, q: np.ndarray, camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(T x 2 image-frame path, T apparent areas in px) of the end effector of ``chain`` at joint angles
    ``q`` (T x 6) seen by ``camera`` = (X_WC, K) at ``width`` x ``height``."""
    from gest_drake.core.kinematics import forward_kinematics

    X_WC, K = camera
    world = forward_kinematics(chain, q)
    path = project_to_camera(world, X_WC, K, width, height)
    X_CW = X_WC.inverse()
    depth = (world @ X_CW.rotation().matrix().T + X_CW.translation())[:, 2]
    area = np.pi * (K[0, 0] * END_EFFECTOR_RADIUS_M / np.maximum(depth, 1e-3)) ** 2
    return path, area


def indicator_score(gesture: int, path: np.ndarray, size: np.ndarray, fps: float) -> float:
    """Table 1's indicator of ``gesture`` (100 R^2) for an image path and size at ``fps``; 0 for a path
    the indicator cannot fit (too short, no cycle)."""
    from gest_drake.core.gestures import indicator

    try:
        return float(indicator(gesture, path, size, np.arange(len(path)) / fps))
    except InvalidArgument:
        return 0.0


def imitation_indicator(gesture: int, chain, q: np.ndarray, camera, width: int, height: int, fps: float) -> float:
    """Table 1's indicator of ``gesture`` on the imitation ``q``'s end effector as ``camera`` sees it."""
    path, size = end_effector_view(chain, q, camera, width, height)
    return indicator_score(gesture, path, size, fps)


def observe_imitation(spec, trajectory: np.ndarray, models, perception=None) -> list[int]:
    """The automated observer's verdicts: the imitation ``trajectory`` (T x 6) rendered by TakeSpec
    ``spec``'s camera in its room, observed with ``perception`` (a gest_drake.core.perception
    PerceptionConfig, default the people's; its face prior is turned off here: the robot has no face),
    classified by each of ``models`` (GestureModel); 0 is unidentified."""
    import dataclasses

    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.demonstrator.robot_scene import render_imitation
    from gest_drake.observe import observe_frames

    perception = perception or PerceptionConfig()
    rendered = render_imitation(spec, trajectory, truth=False)
    observation = observe_frames(rendered.frames, spec.fps, name=f"imitation of {spec.take_id}",
                                 perception=perception.replace(hand=dataclasses.replace(perception.hand,
                                                                                        face_prior=False)))
    return [int(model.classify(observation).gesture) for model in models]
