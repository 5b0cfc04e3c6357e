"""The evaluation report: report.md (our tables beside the papers') and its PNG plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gest_drake.demonstrator.gestures import GESTURE_NAMES as NAMES
from gest_drake.robot.models import JOINT_NAMES

GESTURES = tuple(NAMES)
COLUMNS = [(preset, mode) for preset in ("default", "paper") for mode in ("visuomotor", "trajectory")]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _f(value, digits: int = 1) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def write_report(folder: Path, results: dict, truths: list, specs: list, trajectories: dict, models: dict,
                 timings: dict) -> None:
    """Writes report.md and the plots into ``folder`` (the evaluation's temporary report folder)."""
    figures = []
    figures += _plot_paths(folder, results, truths, specs, trajectories)
    if any("observer_confusion" in results["presets"][p]["modes"][m] for p, m in COLUMNS):
        figures.append(_plot_confusions(folder, results))
    figures.append(_plot_fig8(folder, results))
    neuron = _plot_neurons(folder, results)
    if neuron:
        figures.append(neuron)
    (folder / "report.md").write_text(_markdown(results, figures, timings), encoding="utf-8")


def _markdown(results: dict, figures: list[str], timings: dict) -> str:
    paper = results["paper"]
    presets = results["presets"]
    ceiling = results["demonstrator_ceiling"]
    labels = np.array(results["labels"])
    out = ["# gest-drake evaluation", "",
           f"Dataset `{results['dataset']}`: {int((labels > 0).sum())} validation takes of gestures 1-4 and "
           f"{int((labels == 0).sum())} of random motion. Models: "
           + ", ".join(f"{p} `{f}`" for p, f in results["model"].items())
           + f". SSGA-2: {results['ssga_budget_per_configuration']} T evaluations (the paper: 1000 T). "
           f"Seed {results['seed']}. Every number here is in results.json.", ""]
    out += ["## Table 1: imitation indicators (seed 000, Table 1)", "",
            "100 x R^2 of the gesture's shape fitted to the end effector's path as the take's camera sees it "
            "(greeting: two parabolas, y dependent; fanning: two parabolas, x dependent; rotating: an ellipse; "
            "closer/away: a Gaussian of size over time; gest_drake.core.metrics). The demonstrator column "
            "scores the person's own hand (the ceiling).", ""]
    header = ["gesture", "paper", "demonstrator"] + [f"{p} {m}" for p, m in COLUMNS]
    rows = []
    for key in [NAMES[g] for g in GESTURES] + ["mean"]:
        row = [key, _f(paper["table1"].get(key, paper["mean"] if key == "mean" else None)), _f(ceiling[key])]
        row += [_f(presets[p]["modes"][m]["table1"][key]) for p, m in COLUMNS]
        rows.append(row)
    out += [_table(header, rows), ""]
    if any("observer_recognition" in presets[p]["modes"][m] for p, m in COLUMNS):
        out += ["## Table 3: the robot's gesture recognised by the automated observer (seed 000, Table 2's "
                "diagonal)", "",
                "The imitation is rendered by the take's camera in the take's room, run back through the same "
                "perception (without its face prior: the robot has no face, and the prior took its hand for "
                "one) and the same preset's classifier trained on human demonstrations (in place of "
                "the paper's poll of people). Percent of takes recognised as the gesture performed. The "
                "demonstrator columns are the same classifier on the person's own takes: the observer's "
                "ceiling.", ""]
        header = (["gesture", "paper (poll)"] + [f"{p} demonstrator" for p in ("default", "paper")]
                  + [f"{p} {m}" for p, m in COLUMNS])
        rows = [[NAMES[g], _f(paper["recognition"][NAMES[g]])]
                + [_f(presets[p].get("human_recognition", {}).get(NAMES[g])) for p in ("default", "paper")]
                + [_f(presets[p]["modes"][m].get("observer_recognition", {}).get(NAMES[g])) for p, m in COLUMNS]
                for g in GESTURES]
        out += [_table(header, rows), ""]
        out += ["## Table 2: observer confusion (rows: performed; columns: recognised)", ""]
        for p, m in COLUMNS:
            table = presets[p]["modes"][m].get("observer_confusion")
            if table is None:
                continue
            out += [f"{p} preset, {m} mode:", "", _confusion_md(np.array(table)), ""]
    out += ["## Recognition of the human demonstrations (SNN + SOM)", ""]
    rows = []
    for p in ("default", "paper"):
        section = presets[p]
        rows.append([p, _f(100 * section["human_accuracy"]),
                     "n/a" if section["random_unidentified"] is None else
                     f"{_f(100 * section['random_unidentified'])} (of {section['random_takes']})"])
    out += [_table(["preset", "gestures 1-4 recognised (%)", "random motion unidentified (%)"], rows), ""]
    for p in ("default", "paper"):
        out += [f"{p} preset, validation demonstrations:", "", _confusion_md(np.array(presets[p]["human_confusion"])), ""]
    out += ["## GRNN visuo-motor map: joint-angle RMSE on the validation takes (degrees)", ""]
    out += [_table(["preset"] + list(JOINT_NAMES),
                   [[p] + [_f(v) for v in presets[p]["grnn_rmse_deg"]] for p in ("default", "paper")]), ""]
    out += ["## SSGA-2 (trajectory mode)", ""]
    rows = []
    for p in ("default", "paper"):
        s = presets[p]["ssga2"]
        speed = s["speedup"]
        rows.append([p, _f(timings.get(f"ssga2_{p}_s_per_take"), 2), _f(s["f_p_cm_mean"], 2),
                     _f(100 * s["seeded_share"]),
                     f"{speed['reached_first_final']}/{speed['trials']}",
                     _f(speed["median_fraction_of_budget"], 3), _f(None if speed["share_within_a_third"] is None
                                                                    else 100 * speed["share_within_a_third"])])
    out += [_table(["preset", "s per take (wall)", "mean f_p (cm)", "seeded from the knowledge DB (%)",
                    "later trials reaching the node's first final cost", "median evaluations needed / first trial's",
                    "within a third (%)"], rows), ""]
    if "real" in results:
        real = results["real"]
        out += ["## Real clips", "", "Labelled real recordings (gesture 0 = none of the four).", ""]
        rows = [[clip, motion, str(label), _f(100 * found, 0)]
                + [str(real["presets"][p]["predicted"][i]) for p in ("default", "paper")]
                + [_f(real["presets"][p]["indicator"][m][i]) for p in ("default", "paper")
                   for m in ("visuomotor", "trajectory")]
                for i, (clip, motion, label, found) in enumerate(zip(real["clips"], real["motion"], real["labels"],
                                                                     real["found"]))]
        out += ["Recognised gesture per preset, and the indicator of the labelled gesture on the robot's "
                "imitation (nominal camera), per preset and mode.", ""]
        out += [_table(["clip", "motion", "label", "hand found (%)", "default", "paper", "default visuomotor",
                        "default trajectory", "paper visuomotor", "paper trajectory"], rows), ""]
        out += ["Share classified as labelled: " + ", ".join(
            f"{p} {_f(100 * real['presets'][p]['correct'])} %" for p in ("default", "paper")), ""]
    out += ["## Figures", ""] + [f"![{name}]({name})" for name in figures] + [""]
    out += ["## Time", "", ", ".join(f"{key} {value:.1f}" for key, value in timings.items()), ""]
    return "\n".join(out)


def _confusion_md(table: np.ndarray) -> str:
    header = ["performed"] + [NAMES[g] for g in GESTURES] + ["unidentified", "takes"]
    rows = []
    for i, g in enumerate(GESTURES):
        total = table[i].sum()
        rows.append([NAMES[g]] + [f"{100 * c / total:.0f}%" if total else "-" for c in table[i]] + [str(int(total))])
    return _table(header, rows)


def _first_take(labels: list, gesture: int) -> int | None:
    return next((k for k, label in enumerate(labels) if label == gesture), None)


def _plot_paths(folder: Path, results: dict, truths: list, specs: list, trajectories: dict) -> list[str]:
    from gest_drake.core import metrics
    from gest_drake.evaluation import _end_effector_view

    plt = _pyplot()
    names = []
    for g in GESTURES:
        k = _first_take(results["labels"], g)
        if k is None:
            continue
        truth = truths[k]
        figure, axes = plt.subplots(1, 3, figsize=(13, 4.2))
        series = [("demonstrator's hand", truth["hand_px"], truth["hand_area_px"])]
        for mode in ("trajectory", "visuomotor"):
            path, size = _end_effector_view(specs[k], trajectories["default"][mode][k])
            series.append((f"robot, default preset, {mode}", path, size))
        for ax, (title, path, size) in zip(axes, series):
            times = np.arange(len(path)) / specs[k].fps
            try:
                if g == 4:
                    fit = metrics.closer_away_indicator(size, times)
                    ax.plot(times, np.sqrt(size), ".", ms=3, color="0.3", label="sqrt(area)")
                    for curve in fit.cycle_curves(60):
                        ax.plot(curve[:, 0], curve[:, 1], "-", color="tab:red")
                    ax.set_xlabel("time (s)")
                    ax.set_ylabel("apparent size sqrt(area) (px)")
                else:
                    fit = {1: metrics.greeting_indicator, 2: metrics.fanning_indicator,
                           3: metrics.rotating_indicator}[g](path)
                    ax.plot(path[:, 0], path[:, 1], ".-", ms=3, lw=0.6, color="0.3", label="path")
                    curves = fit.stroke_curves(60) if hasattr(fit, "stroke_curves") else [fit.curve(120)]
                    for curve in curves:
                        ax.plot(curve[:, 0], curve[:, 1], "-", color="tab:red")
                    ax.set_xlabel("x (px, image frame)")
                    ax.set_ylabel("y (px, up)")
                    ax.set_aspect("equal", adjustable="datalim")
                score = fit.score
            except Exception:  # a degenerate path: draw it without a fit
                ax.plot(path[:, 0], path[:, 1], ".-", ms=3, lw=0.6, color="0.3")
                score = 0.0
            ax.set_title(f"{title}\nindicator {score:.1f}", fontsize=9)
        figure.suptitle(f"gesture {g} ({NAMES[g]}), take {results['takes'][k]}: path and fitted shape (red)")
        figure.tight_layout()
        name = f"paths_{NAMES[g]}.png"
        figure.savefig(folder / name, dpi=90)
        plt.close(figure)
        names.append(name)
    return names


def _plot_confusions(folder: Path, results: dict) -> str:
    plt = _pyplot()
    figure, axes = plt.subplots(1, 4, figsize=(16, 4.2))
    for ax, (p, m) in zip(axes, COLUMNS):
        table = np.array(results["presets"][p]["modes"][m].get("observer_confusion", np.zeros((4, 5))), float)
        share = table / np.maximum(table.sum(axis=1, keepdims=True), 1)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for i in range(4):
            for j in range(5):
                ax.text(j, i, f"{100 * share[i, j]:.0f}", ha="center", va="center", fontsize=8,
                        color="white" if share[i, j] > 0.5 else "black")
        ax.set_xticks(range(5), [NAMES[g][:8] for g in GESTURES] + ["unident."], fontsize=7, rotation=30)
        ax.set_yticks(range(4), [NAMES[g] for g in GESTURES], fontsize=7)
        ax.set_title(f"{p}, {m}", fontsize=9)
    figure.suptitle("Automated observer: gesture performed (rows) vs recognised in the robot's imitation (%)")
    figure.tight_layout()
    figure.savefig(folder / "confusion.png", dpi=90)
    plt.close(figure)
    return "confusion.png"


def _plot_fig8(folder: Path, results: dict) -> str:
    plt = _pyplot()
    nodes = results["presets"]["default"]["fig8"]
    figure, axes = plt.subplots(1, max(len(nodes), 1), figsize=(5 * max(len(nodes), 1), 3.8), squeeze=False)
    for ax, node in zip(axes[0], nodes):
        colours = plt.cm.viridis(np.linspace(0, 0.9, len(node["trials"])))
        for i, (trial, colour) in enumerate(zip(node["trials"], colours)):
            ax.plot(trial["evaluations"], trial["best_cost"], color=colour, lw=1.2,
                    label=f"trial {i + 1}" + (" (seeded)" if trial["seeded"] else ""))
        ax.set_yscale("log")
        ax.set_xlabel("evaluations")
        ax.set_ylabel("best fitness f_p + mu f_d")
        ax.set_title(f"SOM node {node['node']} ({NAMES.get(node['gesture'], '?')})", fontsize=9)
        ax.legend(fontsize=6)
    figure.suptitle("SSGA-2 fitness trial after trial, seeded from the knowledge database (seed 001, Fig. 8)")
    figure.tight_layout()
    figure.savefig(folder / "ssga2_fig8.png", dpi=90)
    plt.close(figure)
    return "ssga2_fig8.png"


def _plot_neurons(folder: Path, results: dict) -> str | None:
    from gest_drake.diagrams import build_perception_diagram, observe_frame
    from gest_drake.figures import neuron_figure
    from gest_drake.training import dataset_takes

    k = _first_take(results["labels"], 3)
    if k is None:
        return None
    video = dataset_takes(results["dataset"], "validation", gestures_only=False).video_paths()[k]
    perception = build_perception_diagram(video, seed=results["seed"])
    frame = perception.num_frames // 2
    seen = observe_frame(perception, frame)
    fields = perception.neurons.fields
    neuron_figure(seen["mst"], fields, folder / "neurons.png", frame_rgb=seen["image"], hand_mask=seen["hand_mask"],
                  title=f"{Path(video).name}, frame {frame} (rotating)", speeds=tuple(fields.config.speeds))
    return "neurons.png"
