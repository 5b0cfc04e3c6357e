"""``gest-drake evaluate``: every validation take, both imitation modes, both presets, beside the papers.

For each validation take of a dataset (gestures 1-4 and random motion):

1. Perception runs once on the take's video (it does not depend on the preset).
2. Per preset (the given model's, and the other one trained here on the same training takes): the
   GRNN's joint angles per frame (per-joint RMSE against the demonstrator's truth) and the SNN + SOM
   verdict (recognition of the human demonstration; random motion should come out "unidentified").
3. Per preset and mode, the robot's imitation: ``visuomotor`` (the GRNN's joint angles) and
   ``trajectory`` (SSGA-2 on the retargeted hand path, seeded from the knowledge database of the SOM
   node, Drake IK and the GRNN). The end effector's path as the take's camera sees it is scored by the
   indicator of the gesture performed (seed 000 Table 1); the demonstrator's own hand is the ceiling.
4. The automated observer (in place of seed 000's poll): the robot's imitation rendered by the take's
   camera in the take's room (gest_drake.demonstrator.robot_scene), run back through the same
   perception (less its face prior: the robot has no face, and the prior boxed the robot's hand, the
   only skin in view, as one) and the same preset's classifier; Table 2 (confusion with an
   "unidentified" column) and Table 3 (share recognised as the gesture performed; beside it the same
   classifier on the person's own takes, the observer's ceiling).

The numbers come from the same numpy cores the Drake systems wrap, called directly (no simulator) so
that hundreds of imitations fit in minutes; tests check the two paths agree. Work is spread over
``jobs`` processes and gives exactly the serial result: perception and rendering are per take; SSGA-2
runs per SOM node, each node's takes in dataset order, so each node's knowledge database history is
the same whatever the number of jobs.
"""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path

import numpy as np

from gest_drake.demonstrator.gestures import GESTURE_NAMES
from gest_drake.errors import InvalidArgument
from gest_drake.parallel import ProcessPool

PRESETS = ("default", "paper")
MODES = ("visuomotor", "trajectory")
GESTURES = tuple(GESTURE_NAMES)


# ------------------------------------------------------------------------------------------- workers

@functools.lru_cache(maxsize=4)
def _model(folder: str):
    from gest_drake.model import GestureModel

    return GestureModel.load(folder)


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


def _plan_node_chain(jobs: list[dict], model_folder: str, knowledge_path: str, budget: int | None,
                     seed: int) -> list[dict]:
    """SSGA-2 for the takes of one SOM node, in order, through that node's knowledge database rows."""
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.imitation import plan_trajectory
    from gest_drake.knowledge import KnowledgeBase

    chain = _chain()
    config = SSGA2Config() if budget is None else SSGA2Config(evaluations_per_configuration=int(budget))
    results = []
    with KnowledgeBase(knowledge_path, clock=lambda: 0.0) as knowledge:
        for job in jobs:
            started = time.perf_counter()
            result, seeded, ik = plan_trajectory(job["targets"], job["grnn_q"], chain, job["node"], job["gesture"],
                                                 knowledge, seed, config, ik=job.get("ik"),
                                                 camera=_camera(TakeSpec.from_json(job["spec"])))
            results.append(dict(index=job["index"], q=result.best, best_cost=result.best_cost, f_p=result.f_p,
                                f_d=result.f_d, evaluations=result.evaluations, curve=result.best_cost_curve,
                                seeded=seeded, seconds=time.perf_counter() - started, ik=ik))
    return results


def _observe_imitation(spec_json: dict, trajectory: np.ndarray, model_folders: tuple, perception) -> list[int]:
    """The automated observer (gest_drake.scoring.observe_imitation) in a worker: the take's camera and
    room from its JSON, the models from their folders, ``perception`` a PerceptionConfig."""
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.scoring import observe_imitation

    return observe_imitation(TakeSpec.from_json(spec_json), trajectory, [_model(f) for f in model_folders], perception)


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


# ------------------------------------------------------------------------------------------- main

def evaluate(dataset: os.PathLike | str, model_dir: os.PathLike | str, out_dir: os.PathLike | str,
             real: os.PathLike | str | None = None, jobs: int = 1, seed: int = 0, progress: bool = True,
             ssga_budget: int | None = None, observer: bool = True, force: bool = False,
             perception=None) -> dict:
    """Evaluates a model on a dataset's validation takes and writes the report folder (atomically).

    Args:
        dataset: a dataset folder (``gest-drake dataset``).
        model_dir: a model folder (``gest-drake train``); the other preset is trained here on the same
            training takes and saved in ``out_dir/models/``.
        out_dir: the report folder: report.md, results.json, PNG plots (replaced as a whole).
        real: a folder of labelled real clips (``labels.csv``: path, motion, gesture), classified and
            imitated and reported apart.
        jobs: worker processes (the results do not depend on it).
        seed: seed of the trackers, the SOM of the other preset and SSGA-2.
        progress: progress bars on stderr.
        ssga_budget: SSGA-2 evaluations per configuration (default: the paper's 1000 T).
        observer: run the automated observer (rendering every imitation).
        force: replace a report folder at ``out_dir``; a folder holding anything else is refused
            whatever ``force`` (gest_drake.store.prepare_output_folder).
        perception: gest_drake.core.perception.PerceptionConfig of every observation (default: the
            model's, PerceptionConfig.of_model); its tracker seed is replaced by ``seed``.

    Returns:
        The results (also in results.json).
    """
    from gest_drake.core.metrics import (PAPER_MEAN, PAPER_RECOGNITION, PAPER_TABLE1, confusion_table,
                                         recognition_rates)
    from gest_drake.demonstrator.take import TakeSpec
    from gest_drake.model import GestureModel
    from gest_drake.observe import observe_videos
    from gest_drake.store import atomic_directory, load_npz, prepare_output_folder
    from gest_drake.training import check_take_lengths, dataset_takes, train_model

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    if ssga_budget is not None and (not isinstance(ssga_budget, int) or ssga_budget < 1):
        raise InvalidArgument("ssga_budget", f"must be a positive integer, not {ssga_budget!r}")
    out_dir = Path(out_dir)
    prepare_output_folder(out_dir, "report", force)
    started_all = time.perf_counter()
    given = GestureModel.load(model_dir)
    from gest_drake.core.perception import PerceptionConfig

    perception = (perception or PerceptionConfig.of_model(given)).with_seed(seed)
    validation = dataset_takes(dataset, "validation", gestures_only=False)
    dataset = Path(dataset)
    pool = ProcessPool(jobs)
    timings = {}
    try:
        with atomic_directory(out_dir, kind="report") as report:
            models_dir = report / "models"
            models_dir.mkdir()
            # -- models of both presets
            started = time.perf_counter()
            folders = {given.preset: str(Path(model_dir).resolve())}
            other = "paper" if given.preset == "default" else "default"
            train_takes = dataset_takes(dataset, "train")
            train_obs = observe_videos(train_takes.video_paths(), jobs=jobs, progress=progress,
                                       desc="observing training takes", perception=perception)
            train_model(dataset, models_dir / other, preset=other, seed=seed, progress=False, observations=train_obs,
                        perception=perception)
            folders[other] = str((models_dir / other).resolve())
            timings["train_other_preset_s"] = time.perf_counter() - started
            # -- perception of every validation take
            started = time.perf_counter()
            observations = observe_videos(validation.video_paths(), jobs=jobs, progress=progress,
                                          desc="observing validation takes", perception=perception)
            timings["observe_s"] = time.perf_counter() - started
            entries = validation.entries
            labels = np.array(validation.labels)
            truths = [load_npz(dataset / entry["truth"]) for entry in entries]
            check_take_lengths(validation, observations, [truth["joint_angles"] for truth in truths])
            specs = [TakeSpec.from_json(entry["demonstrator"]) for entry in entries]
            targets = [_retarget(o, spec) for o, spec in zip(observations, specs)]
            timings["jobs"] = jobs
            model_names = {given.preset: str(Path(model_dir).resolve()), other: f"models/{other} (in the report)"}
            results: dict = dict(dataset=str(dataset.resolve()), model=model_names, seed=seed,
                                 ssga_budget_per_configuration=ssga_budget or 1000, takes=[e["id"] for e in entries],
                                 labels=labels.tolist(), presets={})
            ceiling = {g: [] for g in GESTURES}
            for k, entry in enumerate(entries):
                if labels[k]:
                    truth = truths[k]
                    ceiling[labels[k]].append(_score(labels[k], truth["hand_px"], truth["hand_area_px"],
                                                     float(truth["fps"])))
            results["demonstrator_ceiling"] = {GESTURE_NAMES[g]: _mean(v) for g, v in ceiling.items()}
            results["demonstrator_ceiling"]["mean"] = _mean([_mean(v) for v in ceiling.values()])
            ik_cache: dict[int, np.ndarray] = {}
            for preset in PRESETS:
                started = time.perf_counter()
                model = _model(folders[preset])
                section = results["presets"][preset] = {}
                grnn_q = [model.joint_angles(o) for o in observations]
                verdicts = [model.classify(o) for o in observations]
                gesture_idx = [k for k in range(len(entries)) if labels[k]]
                errors = np.vstack([grnn_q[k] - truths[k]["joint_angles"] for k in gesture_idx])
                section["grnn_rmse_deg"] = np.degrees(np.sqrt((errors ** 2).mean(axis=0))).tolist()
                predicted = np.array([v.gesture for v in verdicts])
                human = confusion_table(labels[labels > 0], predicted[labels > 0])
                section["human_confusion"] = human.tolist()
                section["human_accuracy"] = float(np.trace(human[:, :4]) / max(human.sum(), 1))
                # The observer's ceiling: how often it names the person's own take right (Table 3)
                section["human_recognition"] = dict(zip([GESTURE_NAMES[g] for g in GESTURES],
                                                        recognition_rates(human).tolist()))
                random_idx = labels == 0
                section["random_unidentified"] = (float(np.mean(predicted[random_idx] == 0))
                                                  if random_idx.any() else None)
                section["random_takes"] = int(random_idx.sum())
                section["som_nodes"] = [v.node for v in verdicts]
                section["predicted"] = predicted.tolist()
                # -- imitations
                chain = _chain()
                lower, upper = chain.position_lower, chain.position_upper
                trajectories = {"visuomotor": [model.imitation_joint_angles(o, lower, upper, raw=q)
                                               for o, q in zip(observations, grnn_q)]}
                node_jobs: dict[int, list[dict]] = {}
                for k, verdict in enumerate(verdicts):
                    node = verdict.node if verdict.gesture else -1 - k  # unidentified: a chain of its own
                    node_jobs.setdefault(node, []).append(dict(index=k, targets=targets[k],
                                                               grnn_q=trajectories["visuomotor"][k],
                                                               gesture=verdict.gesture, node=verdict.node,
                                                               ik=ik_cache.get(k), spec=entries[k]["demonstrator"]))
                knowledge = report / f"knowledge_{preset}.sqlite"
                from gest_drake.knowledge import KnowledgeBase

                KnowledgeBase(knowledge).close()  # created here, so the workers only open it
                chains = list(node_jobs.values())
                planned = pool.map(_plan_node_chain,
                                   [(c, folders[preset], str(knowledge), ssga_budget, seed) for c in chains],
                                   progress, f"SSGA-2 ({preset})", "node")
                plans = {r["index"]: r for chain_results in planned for r in chain_results}
                for k, plan in plans.items():
                    ik_cache[k] = plan["ik"]
                trajectories["trajectory"] = [plans[k]["q"] for k in range(len(entries))]
                timings[f"ssga2_{preset}_s_per_take"] = _mean([p["seconds"] for p in plans.values()])
                section["ssga2"] = dict(
                    f_p_cm_mean=100 * _mean([p["f_p"] for p in plans.values()]),
                    evaluations_mean=_mean([float(p["evaluations"][-1]) for p in plans.values()]),
                    seeded_share=_mean([float(p["seeded"]) for p in plans.values()]),
                    speedup=_fig8_speedup(plans, entries, verdicts))
                section["fig8"] = _fig8_curves(plans, verdicts)
                section["modes"] = {}
                for mode in MODES:
                    scores = {g: [] for g in GESTURES}
                    per_take = []
                    for k in range(len(entries)):
                        path, size = _end_effector_view(specs[k], trajectories[mode][k])
                        score = _score(labels[k], path, size, specs[k].fps) if labels[k] else None
                        if labels[k]:
                            scores[labels[k]].append(score)
                        per_take.append(score)
                    table1 = {GESTURE_NAMES[g]: _mean(v) for g, v in scores.items()}
                    table1["mean"] = _mean([table1[GESTURE_NAMES[g]] for g in GESTURES])
                    section["modes"][mode] = dict(table1=table1, indicator_per_take=per_take)
                timings[f"{preset}_imitation_s"] = time.perf_counter() - started
                section["_trajectories"] = trajectories
            # -- the automated observer (both presets' classifiers see every imitation once rendered)
            if observer:
                started = time.perf_counter()
                order = [(preset, mode) for preset in PRESETS for mode in MODES]
                calls = [(entries[k]["demonstrator"], results["presets"][preset]["_trajectories"][mode][k],
                          (folders[preset],), perception) for preset, mode in order for k in range(len(entries))
                         if labels[k]]
                seen = pool.map(_observe_imitation, calls, progress, "observer (rendering imitations)", "imitation")
                cursor = 0
                for preset, mode in order:
                    idx = [k for k in range(len(entries)) if labels[k]]
                    observed = np.array([seen[cursor + i][0] for i in range(len(idx))])
                    cursor += len(idx)
                    table2 = confusion_table(labels[idx], observed)
                    section = results["presets"][preset]["modes"][mode]
                    section["observer_confusion"] = table2.tolist()
                    section["observer_recognition"] = dict(zip([GESTURE_NAMES[g] for g in GESTURES],
                                                               recognition_rates(table2).tolist()))
                    section["observer_predicted"] = observed.tolist()
                timings["observer_s"] = time.perf_counter() - started
            if real is not None:
                started = time.perf_counter()
                results["real"] = _evaluate_real(Path(real), folders, seed, jobs, progress, ssga_budget, perception)
                timings["real_s"] = time.perf_counter() - started
            plot_trajectories = {preset: results["presets"][preset].pop("_trajectories") for preset in PRESETS}
            results["paper"] = dict(table1={GESTURE_NAMES[g]: v for g, v in PAPER_TABLE1.items()}, mean=PAPER_MEAN,
                                    recognition={GESTURE_NAMES[g]: v for g, v in PAPER_RECOGNITION.items()})
            timings["total_s"] = time.perf_counter() - started_all
            results_for_file = json.loads(json.dumps(results, default=_jsonable))
            from gest_drake.report import write_report

            write_report(report, results_for_file, truths, specs, plot_trajectories, folders, timings)
            (report / "results.json").write_text(json.dumps(results_for_file, indent=2, sort_keys=True) + "\n")
            (report / "timings.json").write_text(json.dumps(timings, indent=2) + "\n")
    finally:
        pool.close()
    return results_for_file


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


def _evaluate_real(folder: Path, folders: dict, seed: int, jobs: int, progress: bool, budget: int | None,
                   perception=None) -> dict:
    """Classifies and imitates (both modes) the labelled real clips."""
    import csv

    from gest_drake.observe import observe_videos

    labels_file = folder / "labels.csv"
    if not labels_file.is_file():
        raise InvalidArgument("real", f"{folder} has no labels.csv (path, motion, gesture)")
    with open(labels_file, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    if not rows or not {"path", "gesture"} <= set(rows[0]):
        raise InvalidArgument("real", f"{labels_file} must have columns path, motion, gesture")
    paths = [folder / row["path"] for row in rows]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise InvalidArgument("real", f"{missing[0]} (listed in {labels_file}) does not exist")
    observations = observe_videos(paths, seed=seed, jobs=jobs, progress=progress, desc="observing real clips",
                                  perception=perception)
    out = dict(clips=[row["path"] for row in rows], motion=[row.get("motion", "") for row in rows],
               labels=[int(row["gesture"]) if row["gesture"].strip() else 0 for row in rows],
               found=[float(np.mean(o["found"])) for o in observations], presets={})
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.imitation import nominal_take_spec, plan_trajectory
    from gest_drake.robot.ik import solve_path_ik

    chain = _chain()
    config = SSGA2Config() if budget is None else SSGA2Config(evaluations_per_configuration=int(budget))
    labels = np.array(out["labels"])
    # The nominal demonstrator camera at each clip's size: the camera assumed for a video without one.
    specs = [nominal_take_spec(*(int(v) for v in o["image_size"]), float(o["fps"])) for o in observations]
    targets = [_retarget(o, spec) for o, spec in zip(observations, specs)]
    iks = [solve_path_ik(t[:, :3]).q for t in targets]
    for preset, model_folder in folders.items():
        model = _model(model_folder)
        verdicts = [model.classify(o) for o in observations]
        predicted = [v.gesture for v in verdicts]
        section = out["presets"][preset] = dict(predicted=predicted,
                                                correct=float(np.mean(np.array(predicted) == labels)),
                                                indicator={"visuomotor": [], "trajectory": []})
        # Imitated too (no knowledge database: each clip once), scored by the indicator of its label as
        # the nominal demonstrator camera at the clip's size would see the robot.
        for k, observation in enumerate(observations):
            spec = specs[k]
            q_visuomotor = model.imitation_joint_angles(observation, chain.position_lower, chain.position_upper)
            plan, _, _ = plan_trajectory(targets[k], q_visuomotor, chain, node=0, gesture=0, seed=seed,
                                         config=config, ik=iks[k], camera=_camera(spec))
            for mode, q in (("visuomotor", q_visuomotor), ("trajectory", plan.best)):
                path, size = _end_effector_view(spec, q)
                section["indicator"][mode].append(_score(int(labels[k]), path, size, spec.fps) if labels[k] else None)
    return out
