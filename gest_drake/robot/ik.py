"""Drake inverse kinematics along a path of end-effector targets: seeds for the SSGA-2 planner.

Seed 001 (sec. 2.3, Eq. 3) initialises SSGA-2 from the best trajectory of the knowledge database; for a
gesture the database has not seen yet, gest-drake seeds it with a Drake IK solution of the retargeted
hand path (:mod:`gest_drake.core.retarget`) instead. Each target is one small nonlinear program, solved
once per path point on one program built once (only its bounds, cost and initial guess change):

    min_q  w ||q - q_prev||^2    s.t.  |p_WE(q) - target| <= tolerance (per axis),  q within the limits,

warm-started from q_prev, the previous point's solution (``q_seed`` for the first), which keeps the path
smooth (the f_d term of seed 001's Eq. 4 in spirit) and resolves the arm's three redundant degrees of
freedom by continuity. A target the constraint cannot meet (out of reach, or a local infeasibility from
the warm start) is retried from :data:`READY_POSE` and then from the configurations of a fixed sample of
the arm's workspace whose end effectors lie nearest the target (a cKDTree over the numpy FK of in-limit
configurations); failing all, the closest reachable point is sought by a position cost instead and the
result reports ``reached`` False with the residual. It never raises for an unreachable target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from gest_drake.core.kinematics import forward_kinematics
from gest_drake.errors import InvalidArgument
from gest_drake.robot.kinematics import END_EFFECTOR_FRAME, load_arm_chain, position_indices, shared_arm_plant
from gest_drake.robot.models import JOINT_NAMES

# Our choice (the papers are silent): the arm raised a little forward and out with the elbow bent
# (JOINT_NAMES order, radians), away from the straight-arm singularity of the home pose (all zeros,
# elbow on its limit) and from every joint limit; the default first warm start and the retry start.
READY_POSE = np.array([0.6, 0.3, 0.0, 1.2, 0.0, 0.0])
# The workspace sample for restarts: its size, and the fixed seed that makes it (and the IK) reproducible.
WORKSPACE_SAMPLES = 4096
_WORKSPACE_SEED = 20240604
# Slack on the box when judging "reached": the solvers' feasibility tolerance is ~1e-6 m.
_REACHED_SLACK_M = 1e-6


@dataclass(frozen=True)
class IKResult:
    """IK along a path of T targets.

    Attributes:
        q: (T, 6) joint angles, JOINT_NAMES order, radians, within the joint limits.
        reached: (T,) True where the end effector is within ``tolerance`` of the target on every axis.
        error_m: (T,) Euclidean distance from the end effector to the target, metres.
        solver: name of the solver that Drake's ``Solve`` chose (e.g. "SNOPT").
    """

    q: np.ndarray
    reached: np.ndarray
    error_m: np.ndarray
    solver: str


def _check_inputs(targets, q_seed, tolerance, smoothness_weight):
    targets = np.asarray(targets, dtype=np.float64)
    if targets.ndim != 2 or targets.shape[1] != 3 or targets.shape[0] < 1:
        raise InvalidArgument("targets", f"must have shape (T, 3) with T >= 1, not {targets.shape}")
    if not np.all(np.isfinite(targets)):
        raise InvalidArgument("targets", "must be finite (it has NaN or infinite values)")
    if q_seed is not None:
        q_seed = np.asarray(q_seed, dtype=np.float64)
        if q_seed.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q_seed)):
            raise InvalidArgument("q_seed", f"must be None or {len(JOINT_NAMES)} finite joint angles")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise InvalidArgument("tolerance", f"must be a positive distance in metres, not {tolerance!r}")
    if not (np.isfinite(smoothness_weight) and smoothness_weight > 0):
        raise InvalidArgument("smoothness_weight", f"must be a positive number, not {smoothness_weight!r}")
    return targets, q_seed


class _PathIK:
    """One IK program for the arm, reused for every target (bounds, cost and guess updated in place)."""

    def __init__(self, X_WB, tolerance: float, smoothness_weight: float, restarts: int):
        self.plant, instance = shared_arm_plant(X_WB)
        self.context = self.plant.CreateDefaultContext()
        self.indices = position_indices(self.plant, instance)
        self.end_effector = self.plant.GetFrameByName(END_EFFECTOR_FRAME, instance)
        self.lower = self.plant.GetPositionLowerLimits()[self.indices]
        self.upper = self.plant.GetPositionUpperLimits()[self.indices]
        self.tolerance = tolerance
        self.weight = smoothness_weight
        self.ik = InverseKinematics(self.plant, with_joint_limits=True)
        self.prog = self.ik.get_mutable_prog()
        q = self.ik.q()
        far = np.full(3, 1e3)  # placeholder bounds, replaced before every solve
        self.box = self.ik.AddPositionConstraint(self.end_effector, np.zeros(3), self.plant.world_frame(),
                                                 -far, far)
        num = self.plant.num_positions()
        self.cost = self.prog.AddQuadraticErrorCost(self.weight * np.eye(num), np.zeros(num), q)
        self.solver = ""
        self.restarts = restarts
        self._workspace = None  # (cKDTree of end-effector positions, configurations), built on first need
        self.X_WB = X_WB

    def _restart_guesses(self, target: np.ndarray) -> np.ndarray:
        if self.restarts == 0:
            return np.empty((0, len(JOINT_NAMES)))
        if self._workspace is None:
            chain = load_arm_chain(self.X_WB)
            rng = np.random.default_rng(_WORKSPACE_SEED)
            samples = chain.random_configurations(WORKSPACE_SAMPLES, rng)
            self._workspace = (cKDTree(forward_kinematics(chain, samples)), samples)
        tree, samples = self._workspace
        _, nearest = tree.query(target, k=self.restarts)
        return samples[np.atleast_1d(nearest)]

    def _full(self, q_arm: np.ndarray) -> np.ndarray:
        full = np.zeros(self.plant.num_positions())
        full[self.indices] = q_arm
        return full

    def end_effector_position(self, q_arm: np.ndarray) -> np.ndarray:
        self.plant.SetPositions(self.context, self._full(q_arm))
        return self.plant.CalcPointsPositions(self.context, self.end_effector, np.zeros(3),
                                              self.plant.world_frame())[:, 0]

    def _judge(self, q_arm: np.ndarray, target: np.ndarray):
        miss = self.end_effector_position(q_arm) - target
        return bool(np.all(np.abs(miss) <= self.tolerance + _REACHED_SLACK_M)), float(np.linalg.norm(miss))

    def _solve_box(self, target: np.ndarray, q_prev: np.ndarray, guess: np.ndarray) -> np.ndarray:
        self.box.evaluator().set_bounds(target - self.tolerance, target + self.tolerance)
        # (q - q_prev)' W (q - q_prev) = 0.5 q' (2W) q - 2 (W q_prev)' q + q_prev' W q_prev, W = w I.
        prev = self._full(q_prev)
        num = prev.size
        self.cost.evaluator().UpdateCoefficients(2.0 * self.weight * np.eye(num), -2.0 * self.weight * prev,
                                                 self.weight * float(prev @ prev))
        result = Solve(self.prog, self._full(guess))
        self.solver = result.get_solver_id().name()
        return np.clip(result.GetSolution(self.ik.q())[self.indices], self.lower, self.upper)

    def _closest(self, target: np.ndarray, guess: np.ndarray) -> np.ndarray:
        """Minimises the distance to an unreachable target (a fresh program: rare, and PositionCost has
        no setter for its target), plus a light pull towards the guess to fix the redundant joints."""
        ik = InverseKinematics(self.plant, with_joint_limits=True)
        ik.AddPositionCost(self.plant.world_frame(), target, self.end_effector, np.zeros(3), np.eye(3))
        full_guess = self._full(guess)
        ik.get_mutable_prog().AddQuadraticErrorCost(1e-4 * np.eye(full_guess.size), full_guess, ik.q())
        result = Solve(ik.prog(), full_guess)
        return np.clip(result.GetSolution(ik.q())[self.indices], self.lower, self.upper)

    def _guesses(self, target: np.ndarray, q_prev: np.ndarray):
        yield q_prev
        yield np.clip(READY_POSE, self.lower, self.upper)
        yield from self._restart_guesses(target)

    def step(self, target: np.ndarray, q_prev: np.ndarray):
        candidates = []
        for guess in self._guesses(target, q_prev):  # lazily: the restarts cost a workspace sample
            q = self._solve_box(target, q_prev, guess)
            reached, error = self._judge(q, target)
            if reached:
                return q, True, error
            candidates.append((error, q))
        q = self._closest(target, min(candidates, key=lambda item: item[0])[1])
        candidates.append((self._judge(q, target)[1], q))
        error, q = min(candidates, key=lambda item: item[0])  # the closest-point solve may still lose
        return q, self._judge(q, target)[0], error


def solve_path_ik(targets, q_seed=None, X_WB=None, tolerance: float = 0.005,
                  smoothness_weight: float = 1.0, restarts: int = 4) -> IKResult:
    """Joint angles that put the end effector on each target in turn, each close to the previous one.

    Args:
        targets: (T, 3) end-effector targets in the world frame, metres.
        q_seed: (6,) warm start for the first target (JOINT_NAMES order); None: :data:`READY_POSE`.
        X_WB: the arm's base pose (4x4 or RigidTransform); None: the evaluation's default
            (:func:`gest_drake.robot.kinematics.default_robot_base`).
        tolerance: half-width of the box around each target, metres, per axis.
        smoothness_weight: w of the cost w ||q - q_prev||^2, the program's only cost, which keeps
            consecutive solutions close (its scale matters only against the solver's tolerances).
        restarts: how many workspace-sample configurations to retry from when the warm start and
            :data:`READY_POSE` both fail on a target (0: none).

    Returns:
        An :class:`IKResult`; unreachable targets come back with ``reached`` False and their residual.
    """
    targets, q_seed = _check_inputs(targets, q_seed, tolerance, smoothness_weight)
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)) or not 0 <= restarts <= 64:
        raise InvalidArgument("restarts", f"must be an integer from 0 to 64, not {restarts!r}")
    path_ik = _PathIK(X_WB, float(tolerance), float(smoothness_weight), int(restarts))
    q_prev = np.clip(READY_POSE if q_seed is None else q_seed, path_ik.lower, path_ik.upper)
    num = targets.shape[0]
    q_out = np.empty((num, len(JOINT_NAMES)))
    reached = np.empty(num, dtype=bool)
    error = np.empty(num)
    for t in range(num):
        q_prev, reached[t], error[t] = path_ik.step(targets[t], q_prev)
        q_out[t] = q_prev
    return IKResult(q=q_out, reached=reached, error_m=error, solver=path_ik.solver)
