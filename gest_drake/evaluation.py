"""``gest-drake evaluate``: every validation take, both imitation modes, both presets, beside the papers.

For each validation take of a dataset (every gesture of gest_drake.core.gestures and random motion),
in named stages that :func:`evaluate` calls in turn:

0. ``_train_other_preset``: the preset the given model does not have, trained on the same training
   takes (their observations can be handed in, so a run that has just trained observes them once).
1. ``_observe``: perception runs once on each take's video (it does not depend on the preset).
2. ``_imitate_preset``, per preset (the given model's, and the other one trained here on the same training takes): the
   GRNN's joint angles per frame (per-joint RMSE against the demonstrator's truth) and the SNN + SOM
   verdict (recognition of the human demonstration; random motion should come out "unidentified").
3. ... and per mode, the robot's imitation: ``visuomotor`` (the GRNN's joint angles) and
   ``trajectory`` (SSGA-2 on the retargeted hand path, seeded from the knowledge database of the SOM
   node, Drake IK and the GRNN). The end effector's path as the take's camera sees it is scored by the
   indicator of the gesture performed (seed 000 Table 1); the demonstrator's own hand is the ceiling.
4. ``_automated_observer`` (in place of seed 000's poll): the robot's imitation rendered by the take's
   camera in the take's room (gest_drake.demonstrator.robot_scene), run back through the same
   perception (less its face prior: the robot has no face, and the prior boxed the robot's hand, the
   only skin in view, as one) and the same preset's classifier; Table 2 (confusion with an
   "unidentified" column) and Table 3 (share recognised as the gesture performed; beside it the same
   classifier on the person's own takes, the observer's ceiling).
5. ``_evaluate_real``: the labelled real clips, classified by the synthetic-only and the
   leave-one-condition-out models (labelled clips and none-clips counted apart) and imitated.
6. ``_write_report``: results.json, and the report (gest_drake.report), handed everything it shows.

The numbers come from the same numpy cores the Drake systems wrap, called directly (no simulator) so
that hundreds of imitations fit in minutes; tests check the two paths agree. Work is spread over
``jobs`` processes or a Dask cluster's workers (``scheduler``, gest_drake.cluster) and gives exactly the
serial result: perception and rendering are per take; SSGA-2 runs per SOM node, each node's takes in
dataset order, and hands its knowledge database writes back to the client, which applies them in the
order of the nodes' first takes: the database stays one SQLite file here, with the same rows whatever
ran the work. A cluster's workers receive the videos' and the models' bytes, not their paths.
"""

from __future__ import annotations

import functools
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gest_drake.core.gestures import GESTURES, NEURON_FIGURE_GESTURE, PAPER_TABLE1_MEAN
from gest_drake.core.presets import DEFAULT, MODES, PRESETS, TRAJECTORY, VISUOMOTOR, other_preset
from gest_drake.errors import InvalidArgument


# ------------------------------------------------------------------------------------------- workers

_MODELS: dict = {}  # gest_drake.cluster.payload_key -> GestureModel, in this process


def _model(payload):
    """The GestureModel of a model folder's path or of its :func:`_model_payload`, loaded once per process."""
    from gest_drake.cluster import FolderData, local_folder, payload_key
    from gest_drake.model import GestureModel

    key = payload_key(payload)
    if key not in _MODELS:
        with local_folder(payload) as folder:
            model = GestureModel.load(folder)
        if isinstance(payload, FolderData):
            model.folder = None  # a temporary copy, gone
        if len(_MODELS) >= 4:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = model
    return _MODELS[key]


def _model_payload(folder: str, executor):
    """What a task of ``executor`` needs to load the model at ``folder``: its path, or for a cluster the
    bytes of its manifest and arrays (gest_drake.cluster.folder_payload; not its knowledge database)."""
    from gest_drake.cluster import folder_payload
    from gest_drake.model import MANIFEST, read_model_manifest

    names = []
    if executor.remote:
        listed = read_model_manifest(Path(folder)).get("files")
        names = [MANIFEST] + (list(listed) if listed else sorted(p.name for p in Path(folder).glob("*.npz")))
    return folder_payload(folder, names, executor)


@functools.lru_cache(maxsize=2)
def _chain():
    from gest_drake.robot.kinematics import default_robot_base, load_arm_chain

    return load_arm_chain(default_robot_base())


def _retarget(observation: dict, spec) -> np.ndarray:
    from gest_drake.imitation import retarget_observation
    from gest_drake.robot.kinematics import default_robot_base

    # (T, 4): the path on the rays of the take's camera and the hand's relative log size, which SSGA-2
    # asks the mitt to reproduce
    return retarget_observation(observation, default_robot_base(), _camera(spec)).targets_with_size


class _KnowledgeJournal:
    """The knowledge database as one chain of SSGA-2 runs (one SOM node's takes) sees it in a worker: the
    node's stored best trajectory when the chain starts, then the chain's own offers, kept by the rule of
    gest_drake.knowledge.KnowledgeBase.offer (a lower cost replaces). Every write is recorded in
    ``writes``, for the client to apply to the SQLite file in task order (:func:`_apply_journal`): the
    database never leaves the client, and its rows do not depend on which worker finished first."""

    def __init__(self, stored):
        self._best = {} if stored is None else {stored.node: stored}
        self.writes: list[tuple] = []

    def best(self, node: int):
        return self._best.get(int(node))

    def offer(self, node: int, gesture: int, trajectory: np.ndarray, cost: float) -> bool:
        from gest_drake.knowledge import StoredTrajectory

        node, cost = int(node), float(cost)
        trajectory = np.array(trajectory, dtype=np.float64)  # what the database stores, bit for bit
        self.writes.append(("offer", node, int(gesture), trajectory, cost))
        current = self._best.get(node)
        better = current is None or cost < current.cost
        trial = 1 if current is None else current.trial + 1
        self._best[node] = (StoredTrajectory(node, int(gesture), cost, trajectory, trial) if better
                            else StoredTrajectory(current.node, current.gesture, current.cost, current.trajectory,
                                                  trial))
        return better

    def record_trial(self, node: int, gesture: int, evaluations, best_cost, final_cost: float, seeded: bool) -> int:
        self.writes.append(("record_trial", int(node), int(gesture), np.asarray(evaluations), np.asarray(best_cost),
                            float(final_cost), bool(seeded)))
        return sum(1 for write in self.writes if write[0] == "record_trial" and write[1] == int(node))


def _apply_journal(knowledge, writes: list[tuple]) -> None:
    """Applies a :class:`_KnowledgeJournal`'s writes to the knowledge database, in order."""
    for kind, *arguments in writes:
        getattr(knowledge, kind)(*arguments)


def _plan_node_chain(jobs: list[dict], stored, budget: int | None, seed: int) -> tuple[list[dict], list[tuple]]:
    """SSGA-2 for the takes of one SOM node, in order, from ``stored`` (the node's best trajectory in the
    knowledge database, or None). Returns (the plans, the knowledge database writes to apply in order)."""
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.imitation import plan_trajectory

    chain = _chain()
    config = SSGA2Config() if budget is None else SSGA2Config(evaluations_per_configuration=int(budget))
    results = []
    knowledge = _KnowledgeJournal(stored)
    for job in jobs:
        started = time.perf_counter()
        result, seeded, ik = plan_trajectory(job["targets"], job["grnn_q"], chain, job["node"], job["gesture"],
                                             knowledge, seed, config, ik=job.get("ik"),
                                             camera=_camera(TakeSpec.from_json(job["spec"])))
        results.append(dict(index=job["index"], q=result.best, best_cost=result.best_cost, f_p=result.f_p,
                            f_d=result.f_d, evaluations=result.evaluations, curve=result.best_cost_curve,
                            seeded=seeded, seconds=time.perf_counter() - started, ik=ik))
    return results, knowledge.writes


def _observe_imitation(spec_json: dict, trajectory: np.ndarray, preset: str, perception, models: dict) -> list[int]:
    """The automated observer (gest_drake.scoring.observe_imitation) in a worker: the take's camera and
    room from its JSON, ``preset``'s model from ``models`` (preset name -> :func:`_model_payload`,
    shared by the tasks), ``perception`` a PerceptionConfig."""
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.scoring import observe_imitation

    return observe_imitation(TakeSpec.from_json(spec_json), trajectory, [_model(models[preset])], perception)


# ------------------------------------------------------------------------------------------- helpers

def _camera(spec):
    from gest_drake.imitation import demonstrator_camera

    return demonstrator_camera(spec.width, spec.height, spec)


def _end_effector_view(spec, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T x 2 image-frame path, T apparent areas in px) of the end effector seen by the take's camera."""
    from gest_drake.scoring import end_effector_view

    return end_effector_view(_chain(), q, _camera(spec), spec.width, spec.height)


def _score(gesture: int, path: np.ndarray, size: np.ndarray, fps: float) -> float:
    from gest_drake.scoring import indicator_score

    return indicator_score(gesture, path, size, fps)


# ------------------------------------------------------------------------------------------- the run

@dataclass
class _Run:
    """What the stages of one evaluation share."""

    dataset: Path
    report: Path            # the report folder being written (renamed into place at the end)
    pool: object            # the gest_drake.cluster executor of the run's parallel work
    jobs: int
    seed: int
    progress: bool
    ssga_budget: int | None
    timings: dict
    perception: object      # gest_drake.core.perception.PerceptionConfig of every observation
    train_observations: list | None = None  # the training takes' observations (set by _train_other_preset)


@dataclass
class _Takes:
    """The validation takes and what perception saw in them."""

    entries: list[dict]
    labels: np.ndarray      # gesture id per take, 0 for random motion
    truths: list[dict]
    specs: list             # TakeSpec per take
    observations: list[dict]
    targets: list[np.ndarray]  # the retargeted hand path per take (T x 4)
    videos: list[Path]

    @property
    def gesture_indices(self) -> list[int]:
        return [k for k in range(len(self.entries)) if self.labels[k]]


def evaluate(dataset: os.PathLike | str, model_dir: os.PathLike | str, out_dir: os.PathLike | str,
             real: os.PathLike | str | None = None, jobs: int = 1, seed: int = 0, progress: bool = True,
             ssga_budget: int | None = None, observer: bool = True, force: bool = False,
             perception=None, train_observations: list[dict] | None = None, scheduler: str | None = None) -> dict:
    """Evaluates a model on a dataset's validation takes and writes the report folder (atomically).

    Args:
        dataset: a dataset folder (``gest-drake dataset``).
        model_dir: a model folder (``gest-drake train``); the other preset is trained here on the same
            training takes and saved in ``out_dir/models/``.
        out_dir: the report folder: report.md, results.json, PNG plots (replaced as a whole).
        real: a folder of labelled real clips (``labels.csv``: path, gesture; gest_drake.labelled_clips),
            classified by the synthetic-only and leave-one-condition-out models, imitated, reported apart.
        jobs: worker processes (the results do not depend on it).
        scheduler: the address of a Dask cluster's scheduler to run the parallel work on, in place of
            ``jobs`` (gest_drake.cluster; the results do not depend on it).
        seed: seed of the trackers, the SOM of the other preset and SSGA-2.
        progress: progress bars on stderr.
        ssga_budget: SSGA-2 evaluations per configuration (default: the paper's 1000 T).
        observer: run the automated observer (rendering every imitation).
        force: replace a report folder at ``out_dir``; a folder holding anything else is refused
            whatever ``force`` (gest_drake.store.prepare_output_folder).
        perception: gest_drake.core.perception.PerceptionConfig of every observation (default: the
            model's, PerceptionConfig.of_model); its tracker seed is replaced by ``seed``.
        train_observations: the training takes' observations when the caller has them already (what
            ``gest_drake.training.train_model`` returns for this model, observed with the same
            ``seed`` and perception), so they are not observed twice; None: observed here.

    Returns:
        The results (also in results.json).
    """
    from gest_drake.model import GestureModel
    from gest_drake.store import atomic_directory
    from gest_drake.training import dataset_takes

    real_clips = None
    if real is not None:  # checked before any work
        from gest_drake.labelled_clips import labels_of_folder, read_labels

        real_clips = read_labels(labels_of_folder(real))
    if scheduler:
        from gest_drake.cluster import check_scheduler_address

        scheduler = check_scheduler_address(scheduler)  # before anything is written
    out_dir = _check_arguments(out_dir, jobs, ssga_budget, force)
    started = time.perf_counter()
    given = GestureModel.load(model_dir)
    from gest_drake.core.perception import PerceptionConfig

    perception = (perception or PerceptionConfig.of_model(given)).with_seed(seed)
    validation = dataset_takes(dataset, "validation", gestures_only=False)
    from gest_drake.cluster import open_executor

    pool = open_executor(jobs, scheduler, announce=progress)
    try:
        with atomic_directory(out_dir, kind="report") as report:
            run = _Run(Path(dataset), report, pool, jobs, seed, progress, ssga_budget, {}, perception)
            folders = _train_other_preset(run, given, Path(model_dir), train_observations)
            takes = _observe(run, validation)
            results = _results_header(run, takes, given.preset, Path(model_dir))
            results["demonstrator_ceiling"] = _demonstrator_ceiling(takes)
            trajectories, ik_cache = {}, {}
            for preset in PRESETS:
                results["presets"][preset.name], trajectories[preset.name] = _imitate_preset(
                    run, preset, folders[preset.name], takes, ik_cache)
            if observer:
                _automated_observer(run, takes, folders, trajectories, results)
            if real is not None:
                real_started = time.perf_counter()
                results["real"] = _evaluate_real(run, Path(real), real_clips, folders)
                run.timings["real_s"] = time.perf_counter() - real_started
            results["paper"] = _paper_figures()
            run.timings["total_s"] = time.perf_counter() - started
            results_for_file = _write_report(run, results, takes, trajectories)
    finally:
        pool.close()
    return results_for_file


def _check_arguments(out_dir, jobs, ssga_budget, force: bool) -> Path:
    from gest_drake.store import prepare_output_folder

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    if ssga_budget is not None and (not isinstance(ssga_budget, int) or ssga_budget < 1):
        raise InvalidArgument("ssga_budget", f"must be a positive integer, not {ssga_budget!r}")
    out_dir = Path(out_dir)
    prepare_output_folder(out_dir, "report", force)
    return out_dir


# ------------------------------------------------------------------------------------------- stages

def _train_other_preset(run: _Run, given, model_dir: Path, train_observations: list[dict] | None) -> dict:
    """Stage: the other preset's model, trained on the same training takes into the report's models/.
    Returns the model folder of each preset name."""
    from gest_drake.observe import observe_videos
    from gest_drake.training import dataset_takes, train_model

    started = time.perf_counter()
    other = other_preset(given.preset)
    models_dir = run.report / "models"
    models_dir.mkdir()
    if train_observations is None:
        train_observations = observe_videos(dataset_takes(run.dataset, "train").video_paths(), executor=run.pool,
                                            progress=run.progress, desc="observing training takes",
                                            perception=run.perception)
    _, run.train_observations = train_model(run.dataset, models_dir / other.name, preset=other.name, seed=run.seed,
                                            progress=False, observations=train_observations, perception=run.perception)
    run.timings["train_other_preset_s"] = time.perf_counter() - started
    return {given.preset.name: str(model_dir.resolve()), other.name: str((models_dir / other.name).resolve())}


def _observe(run: _Run, validation) -> _Takes:
    """Stage: perception of every validation take (once: it does not depend on the preset)."""
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.observe import observe_videos
    from gest_drake.store import load_npz
    from gest_drake.training import check_take_lengths

    started = time.perf_counter()
    observations = observe_videos(validation.video_paths(), executor=run.pool, progress=run.progress,
                                  desc="observing validation takes", perception=run.perception)
    run.timings["observe_s"] = time.perf_counter() - started
    entries = validation.entries
    truths = [load_npz(run.dataset / e["truth"]) for e in entries]
    check_take_lengths(validation, observations, [truth["joint_angles"] for truth in truths])
    specs = [TakeSpec.from_json(entry["demonstrator"]) for entry in entries]
    return _Takes(entries, np.array(validation.labels), truths, specs, observations, [_retarget(o, spec) for o, spec in zip(observations, specs)],
                  validation.video_paths())


def _results_header(run: _Run, takes: _Takes, given_preset, model_dir: Path) -> dict:
    run.timings["jobs"] = run.jobs
    other = other_preset(given_preset).name
    # the other preset's model is trained here and saved in the report: its path is the report's own
    model_names = {given_preset.name: str(model_dir.resolve()), other: f"models/{other}"}
    return dict(dataset=str(run.dataset.resolve()), model=model_names, models_in_report=[other], seed=run.seed,
                ssga_budget_per_configuration=run.ssga_budget or 1000, takes=[e["id"] for e in takes.entries],
                labels=takes.labels.tolist(), presets={})


def _demonstrator_ceiling(takes: _Takes) -> dict:
    """Stage: the indicators of the person's own hand (Table 1's ceiling)."""
    ceiling = {g.id: [] for g in GESTURES}
    for k in takes.gesture_indices:
        truth = takes.truths[k]
        ceiling[takes.labels[k]].append(_score(takes.labels[k], truth["hand_px"], truth["hand_area_px"],
                                               float(truth["fps"])))
    out = {GESTURES[g].slug: _mean(v) for g, v in ceiling.items()}
    out["mean"] = _mean([_mean(v) for v in ceiling.values()])
    return out


def _imitate_preset(run: _Run, preset, folder: str, takes: _Takes, ik_cache: dict) -> tuple[dict, dict]:
    """Stage: one preset's recognition of the people, its imitations in every mode and their Table 1.
    Returns (the preset's results, mode name -> the joint trajectory of each take)."""
    started = time.perf_counter()
    model = _model(folder)
    section, grnn_q, verdicts = _recognition(model, takes)
    chain = _chain()
    visuomotor = [model.imitation_joint_angles(o, chain.position_lower, chain.position_upper, raw=q)
                  for o, q in zip(takes.observations, grnn_q)]
    plans = _plan_trajectories(run, preset, folder, takes, verdicts, visuomotor, ik_cache)
    trajectories = {VISUOMOTOR.name: visuomotor, TRAJECTORY.name: [plans[k]["q"] for k in range(len(takes.entries))]}
    run.timings[f"ssga2_{preset.name}_s_per_take"] = _mean([p["seconds"] for p in plans.values()])
    section["ssga2"] = dict(
        f_p_cm_mean=100 * _mean([p["f_p"] for p in plans.values()]),
        evaluations_mean=_mean([float(p["evaluations"][-1]) for p in plans.values()]),
        seeded_share=_mean([float(p["seeded"]) for p in plans.values()]),
        speedup=_fig8_speedup(plans, takes.entries, verdicts))
    section["fig8"] = _fig8_curves(plans, verdicts)
    section["modes"] = {mode.name: _table1(takes, trajectories[mode.name]) for mode in MODES}
    run.timings[f"{preset.name}_imitation_s"] = time.perf_counter() - started
    return section, trajectories


def _recognition(model, takes: _Takes) -> tuple[dict, list, list]:
    """The GRNN's joint errors and the classifier's verdicts on the people's own takes.
    Returns (results, GRNN joint angles per take, verdict per take)."""
    from gest_drake.core.metrics import confusion_table, recognition_rates

    labels = takes.labels
    grnn_q = [model.joint_angles(o) for o in takes.observations]
    verdicts = [model.classify(o) for o in takes.observations]
    errors = np.vstack([grnn_q[k] - takes.truths[k]["joint_angles"] for k in takes.gesture_indices])
    predicted = np.array([v.gesture for v in verdicts])
    human = confusion_table(labels[labels > 0], predicted[labels > 0], GESTURES.ids)
    random_idx = labels == 0
    section = dict(
        grnn_rmse_deg=np.degrees(np.sqrt((errors ** 2).mean(axis=0))).tolist(),
        human_confusion=human.tolist(),
        human_accuracy=float(np.trace(human[:, :-1]) / max(human.sum(), 1)),
        # The observer's ceiling: how often it names the person's own take right (Table 3)
        human_recognition=dict(zip([g.slug for g in GESTURES], recognition_rates(human).tolist())),
        random_unidentified=float(np.mean(predicted[random_idx] == 0)) if random_idx.any() else None,
        random_takes=int(random_idx.sum()),
        som_nodes=[v.node for v in verdicts],
        predicted=predicted.tolist())
    return section, grnn_q, verdicts


def _plan_trajectories(run: _Run, preset, folder: str, takes: _Takes, verdicts: list, visuomotor: list,
                       ik_cache: dict) -> dict:
    """SSGA-2 for every take, one chain of takes per SOM node through the preset's knowledge database.
    Returns take index -> plan; fills ``ik_cache`` (take index -> Drake IK seed) for the next preset."""
    from gest_drake.knowledge import KnowledgeBase

    node_jobs: dict[int, list[dict]] = {}
    for k, verdict in enumerate(verdicts):
        node = verdict.node if verdict.gesture else -1 - k  # unidentified: a chain of its own
        node_jobs.setdefault(node, []).append(dict(index=k, targets=takes.targets[k], grnn_q=visuomotor[k],
                                                   gesture=verdict.gesture, node=verdict.node, ik=ik_cache.get(k),
                                                   spec=takes.entries[k]["demonstrator"]))
    # The database stays here: each chain starts from its node's row and hands back its writes, applied
    # in chain order (the order of the chains' first takes), whatever finished first.
    with KnowledgeBase(run.report / f"knowledge_{preset.name}.sqlite", clock=lambda: 0.0) as knowledge:
        chains = list(node_jobs.values())
        stored = [knowledge.best(c[0]["node"]) if c[0]["gesture"] else None for c in chains]
        planned = run.pool.map(_plan_node_chain, [(c, s, run.ssga_budget, run.seed) for c, s in zip(chains, stored)],
                               run.progress, f"SSGA-2 ({preset.name})", "node")
        for _, writes in planned:
            _apply_journal(knowledge, writes)
    plans = {r["index"]: r for chain_results, _ in planned for r in chain_results}
    for k, plan in plans.items():
        ik_cache[k] = plan["ik"]
    return plans


def _table1(takes: _Takes, trajectories: list) -> dict:
    """Table 1 of one preset and mode: the indicator of each take's imitation as its camera sees it."""
    scores = {g.id: [] for g in GESTURES}
    per_take = [None] * len(takes.entries)
    for k in takes.gesture_indices:
        path, size = _end_effector_view(takes.specs[k], trajectories[k])
        per_take[k] = _score(takes.labels[k], path, size, takes.specs[k].fps)
        scores[takes.labels[k]].append(per_take[k])
    table1 = {GESTURES[g].slug: _mean(v) for g, v in scores.items()}
    table1["mean"] = _mean([table1[g.slug] for g in GESTURES])
    return dict(table1=table1, indicator_per_take=per_take)


def _automated_observer(run: _Run, takes: _Takes, folders: dict, trajectories: dict, results: dict) -> None:
    """Stage: every imitation rendered by its take's camera and recognised by its preset's classifier
    (Tables 2 and 3), into ``results``."""
    from gest_drake.core.metrics import confusion_table, recognition_rates

    started = time.perf_counter()
    order = [(preset.name, mode.name) for preset in PRESETS for mode in MODES]
    idx = takes.gesture_indices
    calls = [(takes.entries[k]["demonstrator"], trajectories[preset][mode][k], preset, run.perception)
             for preset, mode in order for k in idx]
    models = {preset: _model_payload(folder, run.pool) for preset, folder in folders.items()}
    seen = run.pool.map(_observe_imitation, calls, run.progress, "observer (rendering imitations)", "imitation",
                        shared=dict(models=models))
    for n, (preset, mode) in enumerate(order):
        observed = np.array([verdict[0] for verdict in seen[n * len(idx):(n + 1) * len(idx)]])
        table2 = confusion_table(takes.labels[idx], observed, GESTURES.ids)
        section = results["presets"][preset]["modes"][mode]
        section["observer_confusion"] = table2.tolist()
        section["observer_recognition"] = dict(zip([g.slug for g in GESTURES], recognition_rates(table2).tolist()))
        section["observer_predicted"] = observed.tolist()
    run.timings["observer_s"] = time.perf_counter() - started


def _paper_figures() -> dict:
    """Seed 000's published figures beside ours."""
    published = GESTURES.with_paper_figures()
    return dict(table1={g.slug: g.paper.table1 for g in published}, mean=PAPER_TABLE1_MEAN,
                recognition={g.slug: g.paper.recognition for g in published})


def _write_report(run: _Run, results: dict, takes: _Takes, trajectories: dict) -> dict:
    """Stage: results.json, timings.json, and report.md with its plots (from what the stages found)."""
    from gest_drake.report import ReportFigures, write_report

    results_for_file = json.loads(json.dumps(results, default=_jsonable))
    figures = ReportFigures(paths=_path_figures(takes, trajectories[DEFAULT.name]),
                            neurons=_neuron_figure(takes, run.seed))
    write_report(run.report, results_for_file, figures, run.timings)
    (run.report / "results.json").write_text(json.dumps(results_for_file, indent=2, sort_keys=True) + "\n")
    (run.report / "timings.json").write_text(json.dumps(run.timings, indent=2) + "\n")
    return results_for_file


# ------------------------------------------------------------------------------------------- figures

def _path_figures(takes: _Takes, trajectories: dict) -> list:
    """For the first validation take of each gesture: the person's hand and the default preset's
    imitations (trajectory, visuomotor), each with its indicator's fitted shape."""
    from gest_drake.report import GestureFigure

    figures = []
    for gesture in GESTURES:
        k = next((k for k in takes.gesture_indices if takes.labels[k] == gesture.id), None)
        if k is None:
            continue
        truth, spec = takes.truths[k], takes.specs[k]
        series = [("demonstrator's hand", truth["hand_px"], truth["hand_area_px"])]
        for mode in (TRAJECTORY, VISUOMOTOR):
            series.append((f"robot, {DEFAULT.name} preset, {mode.name}", *_end_effector_view(spec, trajectories[mode.name][k])))
        figures.append(GestureFigure(gesture.id, takes.entries[k]["id"],
                                     [_panel(gesture, title, path, size, spec.fps) for title, path, size in series]))
    return figures


def _panel(gesture, title: str, path: np.ndarray, size: np.ndarray, fps: float):
    """One plot of a path (or a hand size over time) with the indicator's fitted curves."""
    from gest_drake.core.gestures import PLOT_PATH, PLOT_SIZE
    from gest_drake.report import Panel

    times = np.arange(len(path)) / fps
    try:
        fit = gesture.fit(path, size, times, None)
    except InvalidArgument:  # a degenerate path: drawn without a fit
        return Panel(title, PLOT_PATH, np.asarray(path, float), [], 0.0, fitted=False)
    points = np.column_stack([times, np.sqrt(size)]) if gesture.plot == PLOT_SIZE else np.asarray(path, float)
    return Panel(title, gesture.plot, points, list(gesture.curves(fit)), float(fit.score))


def _neuron_figure(takes: _Takes, seed: int):
    """Seed 000's Figure 1 (the MST population) at the middle frame of the first validation take of
    NEURON_FIGURE_GESTURE, or None without one."""
    from gest_drake.diagrams import build_perception_diagram, observe_frame
    from gest_drake.report import NeuronFigure

    k = next((k for k in takes.gesture_indices if takes.labels[k] == NEURON_FIGURE_GESTURE), None)
    if k is None:
        return None
    video = takes.videos[k]
    perception = build_perception_diagram(video, seed=seed)
    frame = perception.num_frames // 2
    seen = observe_frame(perception, frame)
    fields = perception.neurons.fields
    return NeuronFigure(seen["mst"], fields, seen["image"], seen["hand_mask"],
                        f"{video.name}, frame {frame} ({GESTURES.name(NEURON_FIGURE_GESTURE)})",
                        tuple(fields.config.speeds))


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def _fig8_curves(plans: dict, verdicts) -> list[dict]:
    """Best cost against evaluations of every trial of the three SOM nodes with the most trials."""
    by_node: dict[int, list[int]] = {}
    for k in sorted(plans):
        if verdicts[k].gesture:
            by_node.setdefault(verdicts[k].node, []).append(k)
    busiest = sorted(by_node, key=lambda node: (-len(by_node[node]), node))[:3]
    return [dict(node=node, gesture=int(verdicts[by_node[node][0]].gesture),
                 trials=[dict(take=k, evaluations=plans[k]["evaluations"][::10].tolist(),
                              best_cost=plans[k]["curve"][::10].tolist(), seeded=bool(plans[k]["seeded"]))
                         for k in by_node[node]]) for node in busiest]


def _fig8_speedup(plans: dict, entries, verdicts) -> dict:
    """How much sooner seeded trials reach the final cost of their node's first trial (seed 001, Fig. 8):
    per node, evaluations the first trial needed to reach its own final cost, against the evaluations the
    later (seeded) trials need to reach it."""
    ratios = []
    by_node: dict[int, list[int]] = {}
    for k in sorted(plans):
        if verdicts[k].gesture:
            by_node.setdefault(verdicts[k].node, []).append(k)
    for node, ks in by_node.items():
        if len(ks) < 2:
            continue
        first = plans[ks[0]]
        goal = first["best_cost"]
        needed_first = float(first["evaluations"][np.flatnonzero(first["curve"] <= goal)[0]])
        for k in ks[1:]:
            curve, evaluations = plans[k]["curve"], plans[k]["evaluations"]
            reached = np.flatnonzero(curve <= goal)
            needed = float(evaluations[reached[0]]) if reached.size else float("inf")
            ratios.append(needed / needed_first)
    finite = [r for r in ratios if np.isfinite(r)]
    return dict(trials=len(ratios), reached_first_final=len(finite),
                median_fraction_of_budget=float(np.median(finite)) if finite else None,
                share_within_a_third=float(np.mean([r <= 1 / 3 for r in ratios])) if ratios else None)


# An imitation of a labelled real clip passes when Table 1's indicator of its label is at least this and the
# automated observer recognises it as the label (issue 14 item 7).
REAL_IMITATION_INDICATOR = 85.0
# Whose gesture the real clips' trajectory-mode imitations imitate: the label (a user who knows the gesture:
# ``imitate --gesture``), the synthetic-only model's verdict, the leave-one-condition-out model's verdict.
REAL_IMITATION_SOURCES = ("labels", "synthetic", "leave_one_condition_out")


def _evaluate_real(run: _Run, folder: Path, clips: list, folders: dict) -> dict:
    """Stage: the labelled real clips (gest_drake.labelled_clips), observed once with the run's perception,
    classified per preset by (1) the synthetic-only model (the preset's model of this evaluation) and (2)
    leave-one-condition-out models: for each condition (the clips' first folder; a clip without one is
    its own), the model's classifier trained again with the other conditions' clips added (as ``train
    --videos`` does), naming the held-out condition's clips. Labelled clips and none-clips are counted
    apart (gest_drake.labelled_clips.count_verdicts).

    Imitations of the labelled clips (no knowledge database: each clip once; the nominal camera at the
    clip's size and rate): visuomotor (the synthetic-only model's GRNN) scored by the indicator of the
    label; trajectory mode (as ``gest-drake imitate``: SSGA-2 following the gesture's path,
    gest_drake.imitation.gesture_path, when a gesture is known, else the observed path) for the gesture of
    each of :data:`REAL_IMITATION_SOURCES`, each scored by the indicator of the label and by the automated
    observer (the preset's synthetic-only model); it passes with indicator >= REAL_IMITATION_INDICATOR and
    the observer naming the label: k of n labelled clips."""
    from gest_drake.imitation import nominal_take_spec
    from gest_drake.labelled_clips import count_verdicts, leave_one_condition_out
    from gest_drake.observe import observe_videos
    from gest_drake.training import dataset_takes

    observations = observe_videos([clip.file for clip in clips], executor=run.pool, progress=run.progress,
                                  desc="observing real clips", perception=run.perception)
    labels = np.array([clip.gesture for clip in clips], int)
    train_labels = dataset_takes(run.dataset, "train").labels
    splits = leave_one_condition_out(clips)
    out = dict(folder=str(folder.resolve()), clips=[clip.path for clip in clips],
               conditions=[clip.condition for clip in clips], labels=labels.tolist(),
               found=[float(np.mean(o["found"])) for o in observations], presets={},
               imitation_threshold=REAL_IMITATION_INDICATOR)
    # The nominal demonstrator camera at each clip's size: the camera assumed for a video without one.
    specs = [nominal_take_spec(*(int(v) for v in o["image_size"]), float(o["fps"])) for o in observations]
    labelled = [k for k in range(len(clips)) if labels[k]]
    for preset, model_folder in folders.items():
        model = _model(model_folder)
        verdicts = [model.classify(o) for o in observations]
        synthetic = [v.gesture for v in verdicts]
        som_seed = int(model.info.get("som", {}).get("seed", run.seed))
        held_out = np.zeros(len(clips), int)
        for condition, test, train in splits:
            loco = model.with_clips(run.train_observations, train_labels, [observations[k] for k in train],
                                    labels[train].tolist(), seed=som_seed)
            for k in test:
                held_out[k] = loco.classify(observations[k]).gesture
        section = out["presets"][preset] = dict(
            model_clips=len(model.info.get("videos", {}).get("clips", [])),
            synthetic=dict(predicted=synthetic, **count_verdicts(labels, synthetic)),
            leave_one_condition_out=dict(predicted=held_out.tolist(), **count_verdicts(labels, held_out)),
            indicator={mode.name: [None] * len(clips) for mode in MODES})
        imitated = {source: dict(gesture=[None] * len(clips), indicator=[None] * len(clips),
                                 observer=[None] * len(clips), passed=[None] * len(clips), followed=[None] * len(clips))
                    for source in REAL_IMITATION_SOURCES}
        started = time.perf_counter()
        calls = [(observations[k], specs[k].to_json(), int(labels[k]),
                  (int(labels[k]), int(synthetic[k]), int(held_out[k])), int(verdicts[k].node)) for k in labelled]
        shared = dict(seed=run.seed, budget=run.ssga_budget, perception=run.perception,
                      model=_model_payload(model_folder, run.pool) if run.pool is not None else model_folder)
        if run.pool is None:
            done = [_imitate_real_clip(*call, **shared) for call in calls]
        else:
            done = run.pool.map(_imitate_real_clip, calls, run.progress, f"imitating real clips ({preset})", "clip",
                                shared=shared)
        for k, clip in zip(labelled, done):
            section["indicator"][VISUOMOTOR.name][k] = clip["visuomotor_indicator"]
            for source, result in zip(REAL_IMITATION_SOURCES, clip["imitations"]):
                entry = imitated[source]
                for key in ("gesture", "indicator", "observer", "followed"):
                    entry[key][k] = result[key]
                entry["passed"][k] = bool(result["indicator"] >= REAL_IMITATION_INDICATOR
                                          and result["observer"] == labels[k])
            section["indicator"][TRAJECTORY.name][k] = imitated["synthetic"]["indicator"][k]
        run.timings[f"real_imitation_{preset}_s"] = time.perf_counter() - started
        for entry in imitated.values():
            entry["k"] = sum(1 for k in labelled if entry["passed"][k])
            entry["n"] = len(labelled)
        section["imitation"] = imitated
    return out


def _imitate_real_clip(observation: dict, spec_json: dict, label: int, gestures: tuple, verdict_node: int,
                       seed: int, budget: int | None, perception, model) -> dict:
    """One labelled real clip's imitations in a worker (``model``: a :func:`_model_payload` or folder): the
    visuomotor one's indicator of ``label``, and per gesture of ``gestures`` (one per
    REAL_IMITATION_SOURCES) the trajectory-mode imitation's gesture, indicator of ``label``, observer verdict
    and what it followed; a gesture given twice is one imitation."""
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.scoring import observe_imitation

    model = _model(model)
    spec = TakeSpec.from_json(spec_json)
    config = SSGA2Config() if budget is None else SSGA2Config(evaluations_per_configuration=int(budget))
    chain = _chain()
    q_visuomotor = model.imitation_joint_angles(observation, chain.position_lower, chain.position_upper)
    done = {}  # gesture -> its imitation's scores
    for gesture in gestures:
        if gesture not in done:
            q, followed = _imitate_real(model, observation, spec, q_visuomotor, gesture, verdict_node, seed, config)
            done[gesture] = dict(gesture=int(gesture), followed=followed,
                                 indicator=_score(label, *_end_effector_view(spec, q), spec.fps),
                                 observer=int(observe_imitation(spec, q, [model], perception)[0]))
    return dict(visuomotor_indicator=_score(label, *_end_effector_view(spec, q_visuomotor), spec.fps),
                imitations=[done[gesture] for gesture in gestures])


def _imitate_real(model, observation: dict, spec, q_visuomotor: np.ndarray, gesture: int, verdict_node: int,
                  seed: int, config) -> tuple[np.ndarray, str]:
    """A trajectory-mode imitation of a real clip as ``gest-drake imitate`` plans it (without a knowledge
    database) for ``gesture`` (0: none known): (joint trajectory T x 6, "gesture" or "path" followed)."""
    from gest_drake.imitation import follows_gesture, gesture_node, gesture_path, plan_trajectory, retarget_observation
    from gest_drake.robot.kinematics import default_robot_base

    camera, chain, X_WB = _camera(spec), _chain(), default_robot_base()
    followed = follows_gesture("auto", gesture, camera_known=False)
    node = gesture_node(model, observation, gesture, verdict_node) if gesture else verdict_node
    if followed:
        observation = gesture_path(observation, gesture, chain, camera).observation
    targets = retarget_observation(observation, X_WB, camera).targets_with_size
    plan, _, _ = plan_trajectory(targets, q_visuomotor, chain, node=node, gesture=gesture, seed=seed, config=config,
                                 camera=camera)
    return plan.best, "gesture" if followed else "path"
