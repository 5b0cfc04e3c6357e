"""SSGA-2: the steady-state genetic algorithm that generates the imitation trajectory (seed 001, sec. 2.3).

Problem. Given the retargeted hand path ``targets`` (T x 3, metres, world frame), find a trajectory
``q`` (T x 6 joint angles, radians, within the joint limits) that minimises Eq. 4,

    f = f_p + mu * f_d,
    f_p = (1 / T) * sum_t ||FK(q_t) - target_t||            (metres: mean end-effector distance)
    f_d = sum_{t >= 1} ||q_t - q_{t-1}||^2                   (radians^2: "the sum of squares of the
                                                              difference between each joint angle
                                                              between two configurations of t and t-1")

The paper's f_p is "the distance between the human hand position and the position of robot
end-effector"; we take the mean over the T configurations (not the sum), so f_p reads as a tracking
error in metres whatever T is. mu is ours (the paper gives none); see :class:`SSGA2Config`.

Apparent size (ours, beside the paper's Eq. 4). The observer (a camera; seed 000's poll, our automated
observer) sees the hand's image position and its apparent size, and a point target leaves the hand's
orientation, hence its apparent size, to the 3 redundant degrees of freedom. ``targets`` may carry a
fourth column, the log of the hand's apparent size (any constant offset), with ``forward_kinematics``
then returning the same fourth column for the robot's hand (e.g. the projected area of its mitt,
gest_drake.imitation); the per-configuration tracking error becomes

    e_t = ||FK(q_t)[:3] - target_t[:3]|| + size_weight * |FK(q_t)[3] - target_t[3]|,

f_p = (1 / T) sum_t e_t, and :class:`SSGA2Result` reports the two parts apart (``f_p`` the mean
distance, ``f_s`` the mean log-size error). With 3 columns this is the paper's f_p exactly.

Chromosome. All joint variables of the T intermediate configurations (seed 001 Fig. 4, Table 1: 4T for
the paper's 4-DOF arm, 6T for ours), one member = one (T, 6) array.

Initialisation (Eq. 3). ``theta_{i,j,k} = theta*_{j,k} + beta_j * N(0, 1)`` around seed trajectories:
the knowledge database's previous best for this SOM node and any other seeds (Drake IK, GRNN). The
population is split evenly among the seeds; every seed (clipped to the limits) is also kept exactly as
one member, so the initial best is never worse than the best seed. Without seeds, members are random
still poses (a constant configuration drawn uniformly within the limits), which are smooth (f_d = 0).

Steady state (seed 001 sec. 2.1 and 2.3). Each step makes ``batch`` offspring from randomly selected
members and replaces the ``batch`` members of least fitness (largest cost), so the best is never lost:

- Elitist crossover (with probability ``crossover_rate``): "incorporating genetic information from
  the selected solution and best solution" is done configuration-wise: the offspring is the population's
  best with a contiguous run of configurations (1 to ``crossover_max_fraction * T``) taken from the
  selected member. A configuration copied whole keeps its cached end-effector error (no forward
  kinematics needed), and a contiguous run makes only two joins, where a gene-wise mix of two
  trajectories would be jagged. Taking the best as the base tries the member's piece of trajectory in
  the best's context, which is what moves the best forward on this nearly separable cost.
- Adaptive mutation (every offspring): a tapered Gaussian bend. A centre configuration and a half-width
  up to ``(mutation_window - 1) / 2`` are drawn; each joint is mutated with probability
  ``mutation_rate`` (at least one joint is) by one Gaussian step of standard deviation
  ``mutation_sigma_j * s``, applied at the centre and tapered linearly to zero across the window. The
  scale ``s = sigma_min_factor + (1 - sigma_min_factor) * (f_parent - f_best) / (f_worst - f_best)``
  makes the variance change with the member's fitness relative to the population's (as SSGA-1).
  The paper mutates genes independently with the mutation rate over the whole chromosome; we bend
  a window instead because an independent step on 20 % of 6T genes is almost never better than its
  parent (each step roughens the path, which f_d prices) and because a local change needs forward
  kinematics of the bent configurations only. Measured during development on a reachable
  30-configuration path from a random start (mean of 3 seeds, 1000 T evaluations; crossover then still
  inserting a run of the best into the member): independent per-gene steps in a 5-configuration window
  ended at f_p = 3.3 cm, the tapered bend of the same window at 2.4 cm; with the best as the crossover
  base, 1.5 cm; with a 15-configuration window (the default), 0.9 cm.
- Offspring are clipped to the joint limits.

Incremental evaluation. Each member caches its per-configuration end-effector errors
``||FK(q_t) - target_t||`` (P, T) and squared joint steps ``||q_t - q_{t-1}||^2`` (P, T - 1). An
offspring inherits them from its parent and the best; forward kinematics runs, in one batched call per
step, on the bent configurations only, and only the joint steps next to a bent configuration or a
crossover join are recomputed. One offspring evaluated = one evaluation; the initial population counts
too, and the run stops after exactly ``evaluations_per_configuration * T`` evaluations (Table 1:
1000 T), the last step shortened if needed.

Randomness: ``np.random.default_rng(np.random.SeedSequence(seed))``; the same seed gives the same
result bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from gest_drake.errors import InvalidArgument

N_JOINTS = 6

ForwardKinematics = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SSGA2Config:
    """Parameters of SSGA-2. Seed 001 Table 1 / sec. 2.3 where cited; the rest are ours.

    Attributes are documented inline; set fields by keyword.
    """

    # --- seed 001 Table 1 (SSGA-2 column) ---
    population: int = 200  # seed 001 Table 1: population size gn = 200
    evaluations_per_configuration: int = 1000  # seed 001 Table 1: number of evaluations 1000 T
    crossover_rate: float = 0.2  # seed 001 Table 1: crossover rate 0.2 (elitist crossover, sec. 2.1)
    mutation_rate: float = 0.2  # seed 001 Table 1: mutation rate 0.2 (here per joint of a bend, sec. 2.1)
    # seed 001 Table 1: chromosome length 4T for its 4-DOF arm; ours is all joint variables, 6T.
    joints: int = N_JOINTS
    # --- seed 001 Eq. 4: f = f_p + mu * f_d; mu is not given in the paper (ours, metres per radian^2).
    # A smooth gesture whose hand path spans 34 x 17 x 45 cm has f_d = 0.41 rad^2 at T = 30 and 0.14 at
    # T = 90 (f_d falls as 1 / T for a fixed motion), so mu * f_d is 1.4-4 mm, below the tracking error
    # worth caring about. Since f_p is a mean of distances (not squared), shrinking the motion by a
    # fraction a costs a * (mean deviation from the mean path, ~0.1 m) and gains at most 2 * mu * f_d * a
    # (< 0.01 m * a): exact tracking stays optimal, f_d does not dominate. Jitter is still priced: 0.1 rad
    # on one joint of one configuration costs 2e-4, as much as a 1.8 cm error there (T = 90), which keeps
    # the 3 redundant degrees of freedom from wandering.
    mu: float = 0.01
    # --- apparent size (ours, not in seed 001; module doc): metres of end-effector distance that one unit
    # of log apparent-size error costs. 0.3: a 10 % size error (0.1 in log) costs as much as a 3 mm miss,
    # the tracking error the position term achieves (f_p 0.3 cm). Measured on the default dataset's
    # closer/away validation takes (evaluate's trajectory mode, knowledge database included): the mitt's
    # modelled size change reaches 70 % of the person's (standard deviation of log size) at 0.1, 85 % at
    # 0.3 and 87 % at 0.5, while f_p grows from 0.24 to 0.29 and 0.37 cm; 0.3 is the knee.
    size_weight: float = 0.3
    # --- seed 001 Eq. 3: beta_j, the spread of the initial population around a seed (radians, ours;
    # a seeded second trial ended within 5 % of the same cost for beta from 0 to 0.2, measured at T = 30) ---
    init_beta: tuple[float, ...] = (0.05, 0.05, 0.05, 0.05, 0.05, 0.05)
    # --- operators (ours) ---
    batch: int = 20  # offspring per steady-state step; they replace the `batch` least fit members
    mutation_window: int = 15  # most consecutive configurations one mutation bends (half a second at 30 fps)
    # Standard deviation of the bend at the population's worst fitness (radians per joint)
    mutation_sigma: tuple[float, ...] = (0.1, 0.1, 0.1, 0.1, 0.1, 0.1)
    sigma_min_factor: float = 0.1  # the step of the best member, relative to the worst member's
    # Longest run taken from the selected member by elitist crossover, fraction of T (at least one)
    crossover_max_fraction: float = 0.5

    def validate(self) -> None:
        """Raises InvalidArgument (argument ``config``) if a field is out of range."""
        def bad(problem: str):
            raise InvalidArgument("config", problem)

        if self.joints != N_JOINTS:
            bad(f"joints must be {N_JOINTS} (the imitator arm), not {self.joints}")
        if self.population < 2:
            bad(f"population must be at least 2, not {self.population}")
        if not 1 <= self.batch < self.population:
            bad(f"batch must be at least 1 and below the population ({self.population}), not {self.batch}")
        if self.evaluations_per_configuration < 1:
            bad(f"evaluations_per_configuration must be at least 1, not {self.evaluations_per_configuration}")
        for name in ("crossover_rate", "mutation_rate", "sigma_min_factor", "crossover_max_fraction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 1.0):
                bad(f"{name} must lie in [0, 1], not {value}")
        if not (np.isfinite(self.mu) and self.mu >= 0.0):
            bad(f"mu must be finite and non-negative, not {self.mu}")
        if not (np.isfinite(self.size_weight) and self.size_weight >= 0.0):
            bad(f"size_weight must be finite and non-negative, not {self.size_weight}")
        if self.mutation_window < 1:
            bad(f"mutation_window must be at least 1, not {self.mutation_window}")
        for name in ("init_beta", "mutation_sigma"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (N_JOINTS,) or not np.all(np.isfinite(value)) or np.any(value < 0):
                bad(f"{name} must be {N_JOINTS} finite non-negative values (radians), not {getattr(self, name)}")


@dataclass(frozen=True)
class SSGA2Result:
    """The outcome of one SSGA-2 run.

    Attributes:
        best: (T, 6) best trajectory found (radians, within the limits).
        best_cost: its cost f = f_p + mu * f_d.
        f_p: its mean end-effector distance to the targets (metres).
        f_d: its sum of squared joint steps (radians^2).
        f_s: its mean absolute log apparent-size error (0 without a size column; module doc).
        evaluations: (n,) evaluations used after the initial population and after each step.
        best_cost_curve: (n,) the best cost at those points (non-increasing; seed 001 Fig. 8).
        n_evaluations: total evaluations used (``evaluations_per_configuration * T``).
    """

    best: np.ndarray
    best_cost: float
    f_p: float
    f_d: float
    evaluations: np.ndarray
    best_cost_curve: np.ndarray
    n_evaluations: int
    f_s: float = 0.0


# ----- cost (Eq. 4) -----
def _split_errors(reached: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance, |log-size error|) of (..., C) FK outputs against (..., C) targets; the size part is 0
    with C = 3."""
    offset = reached - targets
    distance = np.sqrt(np.einsum("...j,...j->...", offset[..., :3], offset[..., :3]))
    size = np.abs(offset[..., 3]) if targets.shape[-1] == 4 else np.zeros_like(distance)
    return distance, size


def _tracking_errors(reached: np.ndarray, targets: np.ndarray, size_weight: float) -> np.ndarray:
    """e_t (module doc) of (..., C) FK outputs against (..., C) targets: distance + size_weight |log-size error|."""
    distance, size = _split_errors(reached, targets)
    return distance + size_weight * size


def _evaluate_fk(forward_kinematics: ForwardKinematics, q: np.ndarray, columns: int) -> np.ndarray:
    """forward_kinematics of (N, 6) configurations, checked to be (N, columns) and finite."""
    reached = np.asarray(forward_kinematics(q), dtype=float)
    if reached.shape != (len(q), columns):
        raise InvalidArgument("forward_kinematics", f"must map (N, 6) joint angles to (N, {columns}) positions"
                                                    f"{' and log sizes' if columns == 4 else ''}, returned shape "
                                                    f"{reached.shape} for N = {len(q)}")
    if not np.all(np.isfinite(reached)):
        raise InvalidArgument("forward_kinematics", "returned NaN or infinite positions")
    return reached


def _position_errors(q: np.ndarray, targets: np.ndarray, forward_kinematics: ForwardKinematics,
                     size_weight: float = 0.0) -> np.ndarray:
    """Per-configuration tracking errors e_t (module doc) of (N, T, 6) trajectories, one batched FK call; (N, T)."""
    n, steps = q.shape[:2]
    reached = _evaluate_fk(forward_kinematics, q.reshape(-1, N_JOINTS), targets.shape[1])
    return _tracking_errors(reached.reshape(n, steps, -1), targets[None], size_weight)


def _step_squares(q: np.ndarray) -> np.ndarray:
    """||q_t - q_{t-1}||^2 of (N, T, 6) trajectories, (N, T - 1)."""
    step = np.diff(q, axis=1)
    return np.einsum("ntj,ntj->nt", step, step)


def _smoothness(q: np.ndarray) -> np.ndarray:
    """f_d of (N, T, 6) trajectories: the sum of squared joint steps between consecutive configurations."""
    return _step_squares(q).sum(axis=1)


def cost_terms(q: np.ndarray, targets: np.ndarray, forward_kinematics: ForwardKinematics,
               size_weight: float = SSGA2Config.size_weight) -> tuple[np.ndarray, np.ndarray]:
    """The two terms of Eq. 4 for a population of trajectories.

    Args:
        q: (P, T, 6) trajectories (radians); a single (T, 6) trajectory is accepted as P = 1.
        targets: (T, 3) hand path (metres), or (T, 4) with the log apparent size (module doc).
        forward_kinematics: maps (N, 6) joint angles to (N, 3) end-effector positions (metres), or to
            (N, 4) with the log apparent size when ``targets`` has 4 columns.
        size_weight: metres per unit of log-size error (4-column targets only).

    Returns:
        (f_p, f_d), each (P,): mean tracking error (metres; with 3 columns the mean end-effector distance)
        and sum of squared joint steps (rad^2).
    """
    targets = check_targets(targets)
    q = np.asarray(q, dtype=float)
    if q.ndim == 2:
        q = q[None]
    if q.ndim != 3 or q.shape[1:] != (targets.shape[0], N_JOINTS):
        raise InvalidArgument("q", f"must be (P, {targets.shape[0]}, {N_JOINTS}) trajectories, not shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidArgument("q", "must not contain NaN or infinite joint angles")
    return _position_errors(q, targets, forward_kinematics, size_weight).mean(axis=1), _smoothness(q)


def cost(q: np.ndarray, targets: np.ndarray, forward_kinematics: ForwardKinematics, mu: float = SSGA2Config.mu,
         size_weight: float = SSGA2Config.size_weight) -> np.ndarray:
    """Eq. 4 cost ``f_p + mu * f_d`` of each trajectory of a population, (P,); see :func:`cost_terms`."""
    f_p, f_d = cost_terms(q, targets, forward_kinematics, size_weight)
    return f_p + mu * f_d


# ----- input checks -----
def check_targets(targets) -> np.ndarray:
    """``targets`` as a float (T, 3) path or (T, 4) path and log sizes, T >= 1, finite; else InvalidArgument."""
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 2 or targets.shape[1] not in (3, 4):
        raise InvalidArgument("targets", f"must be a (T, 3) path in metres (or (T, 4) with log sizes), not shape "
                                         f"{targets.shape}")
    if targets.shape[0] == 0:
        raise InvalidArgument("targets", "must hold at least one position (T = 0)")
    if not np.all(np.isfinite(targets)):
        raise InvalidArgument("targets", "must not contain NaN or infinite positions")
    return targets


def _check_limits(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    for name, value in (("lower", lower), ("upper", upper)):
        if value.shape != (N_JOINTS,) or not np.all(np.isfinite(value)):
            raise InvalidArgument(name, f"must be {N_JOINTS} finite joint limits (radians), not {value}")
    if np.any(lower >= upper):
        raise InvalidArgument("upper", f"must exceed lower joint by joint, not lower {lower} / upper {upper}")
    return lower, upper


def _check_seeds(seeds, steps: int, lower, upper) -> np.ndarray:
    out = []
    for i, s in enumerate(seeds):
        s = np.asarray(s, dtype=float)
        if s.shape != (steps, N_JOINTS):
            raise InvalidArgument("seeds", f"must each be a ({steps}, {N_JOINTS}) trajectory, seed {i} has shape {s.shape}")
        if not np.all(np.isfinite(s)):
            raise InvalidArgument("seeds", f"must not contain NaN or infinite joint angles (seed {i})")
        out.append(np.clip(s, lower, upper))
    return np.array(out).reshape(len(out), steps, N_JOINTS)


# ----- the algorithm -----
def _initial_population(seeds: np.ndarray, steps: int, lower: np.ndarray, upper: np.ndarray,
                       config: SSGA2Config, rng: np.random.Generator) -> np.ndarray:
    """The (P, T, 6) initial population: Eq. 3 around the seeds (each kept once exactly), else random still poses."""
    size = config.population
    if len(seeds) == 0:
        poses = rng.uniform(lower, upper, (size, N_JOINTS))
        return np.repeat(poses[:, None, :], steps, axis=1)
    kept = min(len(seeds), size)
    which = np.arange(size - kept) % len(seeds)  # the rest split evenly among the seeds
    noise = rng.standard_normal((size - kept, steps, N_JOINTS)) * np.asarray(config.init_beta)
    return np.clip(np.concatenate([seeds[:kept], seeds[which] + noise]), lower, upper)


def ssga2(targets: np.ndarray, forward_kinematics: ForwardKinematics, lower: np.ndarray, upper: np.ndarray,
          seeds: Sequence[np.ndarray] = (), config: SSGA2Config | None = None, seed: int = 0,
          progress: Callable[[int, int, float], None] | None = None) -> SSGA2Result:
    """Generates an imitation trajectory by SSGA-2 (seed 001, sec. 2.3; see the module docstring).

    Args:
        targets: (T, 3) hand path to follow (metres, world frame); or (T, 4) with the log apparent hand
            size per configuration (module doc).
        forward_kinematics: maps (N, 6) joint angles (radians) to (N, 3) end-effector positions (metres,
            same frame as ``targets``), or (N, 4) with the log apparent size for 4-column targets; called
            with a batch of configurations per step.
        lower: (6,) lower joint limits (radians).
        upper: (6,) upper joint limits (radians).
        seeds: (T, 6) trajectories to start from, best first: the knowledge database's previous best
            for this SOM node, a Drake IK solution, the GRNN's per-frame output. Empty: random still poses.
        config: parameters (:class:`SSGA2Config`); the paper's settings by default.
        seed: seed of all randomness.
        progress: called as ``progress(evaluations_done, evaluations_total, best_cost)`` after each step.

    Returns:
        The best trajectory, its cost terms and the best-cost curve (:class:`SSGA2Result`).

    Raises:
        InvalidArgument: on an empty, NaN or badly shaped input, or a bad config.
    """
    config = config or SSGA2Config()
    config.validate()
    targets = check_targets(targets)
    lower, upper = _check_limits(lower, upper)
    seeds = _check_seeds(seeds, targets.shape[0], lower, upper)
    steps = targets.shape[0]
    size, mu, size_weight = config.population, float(config.mu), float(config.size_weight)
    budget = config.evaluations_per_configuration * steps
    if budget < size:
        raise InvalidArgument("config", f"evaluations_per_configuration x T ({budget}) must cover the population ({size})")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))

    pop = _initial_population(seeds, steps, lower, upper, config, rng)
    # Caches per member: end-effector error of each configuration (P, T) and squared joint step between
    # consecutive configurations (P, T - 1); an offspring inherits them and recomputes what it changed.
    err = _position_errors(pop, targets, forward_kinematics, size_weight)
    gaps = _step_squares(pop)
    fit = err.sum(axis=1) / steps + mu * gaps.sum(axis=1)
    used = size
    evaluations, curve = [used], [float(fit.min())]

    sigma = np.asarray(config.mutation_sigma, dtype=float)
    half = (config.mutation_window - 1) // 2  # an even window rounds down to the odd one below it
    offsets = np.arange(-half, half + 1)  # window slots around the mutation centre
    frames = np.arange(steps)
    max_run = max(1, int(round(config.crossover_max_fraction * steps)))
    while used < budget:
        batch = min(config.batch, budget - used)
        best = int(np.argmin(fit))
        parents = rng.integers(0, size, batch)
        child, child_err, child_gaps = pop[parents], err[parents], gaps[parents]
        stale = np.zeros((batch, steps + 1), bool)  # joint steps to recompute, shifted by one (pads both ends)

        # elitist crossover: the best trajectory with a contiguous run of configurations from the parent
        crossing = np.flatnonzero(rng.random(batch) < config.crossover_rate)
        if crossing.size:
            start = rng.integers(0, steps, crossing.size)
            run = rng.integers(1, max_run + 1, crossing.size)
            from_parent = (frames >= start[:, None]) & (frames < (start + run)[:, None])
            child[crossing] = np.where(from_parent[:, :, None], child[crossing], pop[best])
            child_err[crossing] = np.where(from_parent, child_err[crossing], err[best])
            child_gaps[crossing] = np.where(from_parent[:, 1:], child_gaps[crossing], gaps[best])
            stale[crossing, 1:-1] = from_parent[:, 1:] != from_parent[:, :-1]  # the two joins

        # adaptive mutation: a tapered Gaussian bend of the mutated joints over a window of configurations
        centre = rng.integers(0, steps, batch)
        reach = rng.integers(0, half + 1, batch)  # this offspring's window half-width
        joints = rng.random((batch, N_JOINTS)) < config.mutation_rate
        joints[np.arange(batch), rng.integers(0, N_JOINTS, batch)] = True  # at least one joint
        f_best, f_worst = fit[best], fit.max()
        scale = config.sigma_min_factor + (1.0 - config.sigma_min_factor) * (fit[parents] - f_best) / max(f_worst - f_best, 1e-300)
        bend = np.where(joints, rng.standard_normal((batch, N_JOINTS)), 0.0) * sigma * scale[:, None]
        slot_frames = centre[:, None] + offsets
        taper = 1.0 - np.abs(offsets) / (reach[:, None] + 1.0)  # triangle, 1 at the centre
        r, s = np.nonzero((taper > 0.0) & (slot_frames >= 0) & (slot_frames < steps))
        k = slot_frames[r, s]
        moved = np.minimum(np.maximum(child[r, k] + taper[r, s, None] * bend[r], lower), upper)
        child[r, k] = moved
        stale[r, k] = True  # the steps into and out of a moved configuration
        stale[r, k + 1] = True

        # incremental evaluation: forward kinematics of the moved configurations only
        child_err[r, k] = _tracking_errors(_evaluate_fk(forward_kinematics, moved, targets.shape[1]), targets[k],
                                           size_weight)
        g_r, g_t = np.nonzero(stale[:, 1:-1])
        jump = child[g_r, g_t + 1] - child[g_r, g_t]
        child_gaps[g_r, g_t] = np.einsum("ij,ij->i", jump, jump)
        child_fit = child_err.sum(axis=1) / steps + mu * child_gaps.sum(axis=1)
        if not np.isfinite(child_fit).all():
            raise InvalidArgument("forward_kinematics", "returned NaN or infinite positions")

        # delete least fitness: the batch replaces the `batch` members of largest cost
        worst = np.argpartition(fit, size - batch)[size - batch:]
        pop[worst], err[worst], gaps[worst], fit[worst] = child, child_err, child_gaps, child_fit
        used += batch
        evaluations.append(used)
        curve.append(float(fit.min()))
        if progress is not None:
            progress(used, budget, curve[-1])

    best = int(np.argmin(fit))
    best_q = pop[best].copy()
    f_d = float(_smoothness(best_q[None])[0])
    if targets.shape[1] == 4:  # the two parts of the tracking error, reported apart
        distance, size_error = _split_errors(_evaluate_fk(forward_kinematics, best_q, 4), targets)
        f_p, f_s = float(distance.mean()), float(size_error.mean())
    else:
        f_p, f_s = float(err[best].mean()), 0.0
    return SSGA2Result(best=best_q, best_cost=float(fit[best]), f_p=f_p, f_d=f_d,
                       evaluations=np.asarray(evaluations), best_cost_curve=np.asarray(curve),
                       n_evaluations=used, f_s=f_s)
