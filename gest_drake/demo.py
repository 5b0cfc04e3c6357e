"""``gest-drake demo``: the whole job on built-in defaults (176 s wall, 212 CPU-seconds on 2 cores; README, Benchmarks).

1. Render a small dataset of the simulated demonstrator (4 gestures x 8 takes, half to train, and a few
   takes of random motion).
2. Train the default preset (GRNN visuo-motor map, SNN + SOM classifier).
3. Evaluate: both presets, both imitation modes, the automated observer; report.md with the tables
   beside the papers', results.json, plots. The training takes' observations of step 2 are handed on,
   so every take is observed once per run.
4. Imitate one validation take of each gesture in trajectory mode (SSGA-2 seeded from the knowledge
   database) and record each to a self-contained HTML file (Meshcat).

SSGA-2 runs a quarter of the paper's budget here (DEMO_SSGA_BUDGET); the demo says so when it reports.

Everything goes under one folder; a second run into it needs ``force`` (the model, its knowledge database,
the report and the recordings are replaced) and reuses the dataset (the dataset command resumes).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from gest_drake.errors import InvalidArgument

DEMO_PER_GESTURE = 8
DEMO_TRAIN_PER_GESTURE = 4
DEMO_RANDOM = 4
# SSGA-2 evaluations per configuration in the demo: a quarter of the paper's 1000 T. SSGA-2 was most of
# the demo's work; on the demo's takes the quarter budget moves the trajectory-mode indicators by under a
# point (README, Benchmarks). `gest-drake evaluate` keeps the paper's budget unless told otherwise.
DEMO_SSGA_BUDGET = 250


@dataclass
class DemoResult:
    out_dir: Path
    report: Path
    html: dict
    results: dict
    seconds: float
    settings: str = ""   # what the demo ran with, in words (its results are of these settings)
    stages_s: dict = None  # wall seconds of each step: dataset, train, evaluate, recordings


def run_demo(out_dir: os.PathLike | str = "gest-drake-demo", jobs: int | None = None, seed: int = 0,
             progress: bool = True, log=print, force: bool = False) -> DemoResult:
    """Runs the demo into ``out_dir`` (see the module doc) and returns where everything is.

    ``out_dir`` must be absent, empty or a demo folder; replacing an earlier demo's model (knowledge
    database included), report and recordings needs ``force`` (its dataset is reused).
    """
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.evaluation import evaluate
    from gest_drake.core.gestures import GESTURES
    from gest_drake.core.presets import DEFAULT, TRAJECTORY
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.imitation import imitate, new_meshcat
    from gest_drake.knowledge import KnowledgeBase
    from gest_drake.training import dataset_takes, train_model

    jobs = jobs or os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    from gest_drake.store import prepare_output_folder

    out = prepare_output_folder(out_dir, "demo", force)
    for name, kind in (("model", "model"), ("report", "report")):  # their contents too, before any work
        if (out / name).exists():
            prepare_output_folder(out / name, kind, force=True)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    dataset, model_dir, report, html_dir = out / "dataset", out / "model", out / "report", out / "html"
    log(f"[1/4] rendering the demo dataset into {dataset} ({len(GESTURES) * DEMO_PER_GESTURE + DEMO_RANDOM} takes)")
    stages, mark = {}, time.perf_counter()

    def stage(name: str) -> None:
        nonlocal mark
        now = time.perf_counter()
        stages[name], mark = round(now - mark, 1), now

    write_dataset(dataset, per_gesture=DEMO_PER_GESTURE, train_per_gesture=DEMO_TRAIN_PER_GESTURE,
                  random=DEMO_RANDOM, seed=seed, jobs=jobs, progress=progress)
    stage("dataset")
    log(f"[2/4] training the default preset into {model_dir}")
    model, train_observations = train_model(dataset, model_dir, preset=DEFAULT, jobs=jobs, seed=seed,
                                            progress=progress, force=True)
    stage("train")
    log(f"[3/4] evaluating both presets and both modes into {report}")
    # the training takes were observed just now, with the same seed: evaluate trains the other preset on
    # those observations instead of observing every training take again
    results = evaluate(dataset, model_dir, report, jobs=jobs, seed=seed, progress=progress, force=True,
                       ssga_budget=DEMO_SSGA_BUDGET, train_observations=train_observations)
    stage("evaluate")
    log(f"[4/4] imitating one take of each gesture, recorded to {html_dir}")
    html_dir.mkdir(exist_ok=True)
    validation = dataset_takes(dataset, "validation")
    recorded = {}
    with KnowledgeBase(model_dir / "knowledge.sqlite") as knowledge:
        for gesture in GESTURES:
            k = validation.labels.index(gesture.id)
            path = html_dir / f"{gesture.slug}.html"
            meshcat = new_meshcat()
            result = imitate(validation.video_paths()[k], model, mode=TRAJECTORY, html=path, meshcat=meshcat,
                             ssga_config=SSGA2Config(evaluations_per_configuration=DEMO_SSGA_BUDGET),
                             knowledge=knowledge, seed=seed, progress=progress)
            recorded[gesture.slug] = dict(html=str(path), take=validation.ids[k],
                                          recognised=result.gesture_name, indicator=result.indicator)
    stage("recordings")
    settings = (f"{DEMO_PER_GESTURE} takes per gesture ({DEMO_TRAIN_PER_GESTURE} to train) and {DEMO_RANDOM} of "
                f"random motion, seed {seed}; SSGA-2 {DEMO_SSGA_BUDGET} T evaluations per configuration (the "
                "paper: 1000 T). A small run: the README's results come from the papers' 4 x 35 takes")
    return DemoResult(out, report / "report.md", recorded, results, time.perf_counter() - started, settings,
                      stages)
