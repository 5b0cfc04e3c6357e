"""The evaluation report: report.md (our tables beside the papers') and its PNG plots.

It only formats what gest_drake.evaluation hands it: the results (results.json's content), the
figures' data (:class:`ReportFigures`) and the timings.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gest_drake.core.gestures import GESTURES, PLOT_SIZE, none_of_them
from gest_drake.core.presets import MODES, PRESETS
from gest_drake.robot.models import JOINT_NAMES

COLUMNS = [(preset.name, mode.name) for preset in PRESETS for mode in MODES]
PRESET_NAMES = [preset.name for preset in PRESETS]
# The papers by their authors (the published figures), never "paper", which names a preset here
PUBLISHED = "published (Nope et al.)"
PUBLISHED_POLL = "published poll (Nope et al.)"


def preset_label(preset: str) -> str:
    """A preset as tables name it: "default", "paper preset" (not to be read as the published paper)."""
    return f"{preset} preset" if preset == "paper" else preset


def column_label(preset: str, what: str) -> str:
    """A table column of one preset: "default, visuomotor", "paper preset, demonstrator" (the README's)."""
    return f"{preset_label(preset)}, {what}"


def table1_header() -> list[str]:
    """Table 1's columns, as in the README."""
    return ["gesture", PUBLISHED, "demonstrator"] + [column_label(p, m) for p, m in COLUMNS]


def table3_header() -> list[str]:
    """Table 3's columns, as in the README: per preset its demonstrator (the ceiling), then its modes."""
    return ["gesture", PUBLISHED_POLL] + [column_label(p, what) for p in PRESET_NAMES
                                          for what in ["demonstrator"] + [mode.name for mode in MODES]]


@dataclass(frozen=True)
class Panel:
    """One plot: a path in the image (``plot`` PLOT_PATH: x, y in px) or a hand size over time
    (PLOT_SIZE: t in s, sqrt(area) in px), with the indicator's fitted curves and score."""

    title: str
    plot: str
    points: np.ndarray
    curves: list
    score: float
    fitted: bool = True


@dataclass(frozen=True)
class GestureFigure:
    """The panels of one gesture's first validation take."""

    gesture: int
    take: str
    panels: list


@dataclass(frozen=True)
class NeuronFigure:
    """What gest_drake.figures.neuron_figure draws: the MST population of one frame and its context."""

    mst: np.ndarray
    fields: object
    image: np.ndarray
    hand_mask: np.ndarray
    title: str
    speeds: tuple


@dataclass(frozen=True)
class ReportFigures:
    """The figures' data, computed by the evaluation."""

    paths: list
    neurons: NeuronFigure | None = None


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


def write_report(folder: Path, results: dict, figures: ReportFigures, timings: dict) -> None:
    """Writes report.md and the plots into ``folder`` (the evaluation's temporary report folder)."""
    names = [_plot_paths(folder, results, figure) for figure in figures.paths]
    if any("observer_confusion" in results["presets"][p]["modes"][m] for p, m in COLUMNS):
        names.append(_plot_confusions(folder, results))
    names.append(_plot_fig8(folder, results))
    if figures.neurons is not None:
        names.append(_plot_neurons(folder, figures.neurons))
    (folder / "report.md").write_text(_markdown(results, names, timings), encoding="utf-8")


def _markdown(results: dict, figures: list[str], timings: dict) -> str:
    paper = results["paper"]
    presets = results["presets"]
    ceiling = results["demonstrator_ceiling"]
    labels = np.array(results["labels"])
    in_report = set(results.get("models_in_report", []))
    models = ", ".join(f"{preset_label(p)} `{f}/`" + (" (trained by this evaluation on the same training takes; "
                                                      "in this report folder)" if p in in_report else "")
                       for p, f in results["model"].items())
    out = ["# gest-drake evaluation", "",
           f"Dataset `{results['dataset']}`: {int((labels > 0).sum())} validation takes of the {len(GESTURES)} "
           f"gestures and {int((labels == 0).sum())} of random motion. Models: {models}. "
           f"SSGA-2: {results['ssga_budget_per_configuration']} T evaluations per configuration (Kubota et al.: "
           f"1000 T). Random seed (--seed) {results['seed']}. Every number here is in results.json.", ""]
    shapes = "; ".join(f"{g.name}: {g.shape}" for g in GESTURES if g.shape)
    out += ["## Table 1: imitation indicators (Nope et al., Table 1)", "",
            "100 x R^2 of the gesture's shape fitted to the end effector's path as the take's camera sees it "
            f"({shapes}; gest_drake.core.metrics). The demonstrator column "
            "scores the person's own hand (the ceiling).", ""]
    rows = []
    for key, name in [(g.slug, g.name) for g in GESTURES] + [("mean", "mean")]:
        row = [name, _f(paper["table1"].get(key, paper["mean"] if key == "mean" else None)), _f(ceiling[key])]
        row += [_f(presets[p]["modes"][m]["table1"][key]) for p, m in COLUMNS]
        rows.append(row)
    out += [_table(table1_header(), rows), ""]
    if any("observer_recognition" in presets[p]["modes"][m] for p, m in COLUMNS):
        out += ["## Table 2: observer confusion (Nope et al., Table 2; rows: performed, columns: recognised)", "",
                "The imitation is rendered by the take's camera in the take's room, run back through the same "
                "perception (without its face prior: the robot has no face, and the prior took its hand for "
                "one) and the same preset's classifier trained on human demonstrations: the automated "
                "observer, in place of Nope et al.'s poll of people.", ""]
        for p, m in COLUMNS:
            table = presets[p]["modes"][m].get("observer_confusion")
            if table is None:
                continue
            out += [f"{column_label(p, m)}:", "", _confusion_md(np.array(table)), ""]
        out += ["## Table 3: the robot's gesture recognised by the automated observer (Nope et al., Table 3: "
                "Table 2's diagonal)", "",
                "Percent of takes recognised as the gesture performed. The demonstrator columns are the same "
                "classifier on the person's own takes: the observer's ceiling.", ""]
        rows = [[g.name, _f(paper["recognition"].get(g.slug))]
                + [_f(presets[p].get("human_recognition", {}).get(g.slug) if what == "demonstrator" else
                      presets[p]["modes"][what].get("observer_recognition", {}).get(g.slug))
                   for p in PRESET_NAMES for what in ["demonstrator"] + [mode.name for mode in MODES]]
                for g in GESTURES]
        out += [_table(table3_header(), rows), ""]
    out += ["## Recognition of the human demonstrations (SNN + SOM)", ""]
    rows = []
    for p in PRESET_NAMES:
        section = presets[p]
        rows.append([preset_label(p), _f(100 * section["human_accuracy"]),
                     "n/a" if section["random_unidentified"] is None else
                     f"{_f(100 * section['random_unidentified'])} (of {section['random_takes']})"])
    out += [_table(["preset", "gestures recognised (%)", "random motion unidentified (%)"], rows), ""]
    for p in PRESET_NAMES:
        out += [f"{preset_label(p)}, validation demonstrations:", "", _confusion_md(np.array(presets[p]["human_confusion"])), ""]
    out += ["## GRNN visuo-motor map: joint-angle RMSE on the validation takes (degrees)", ""]
    out += [_table(["preset"] + list(JOINT_NAMES),
                   [[preset_label(p)] + [_f(v) for v in presets[p]["grnn_rmse_deg"]] for p in PRESET_NAMES]), ""]
    out += ["## SSGA-2 (trajectory mode)", ""]
    rows = []
    for p in PRESET_NAMES:
        s = presets[p]["ssga2"]
        speed = s["speedup"]
        rows.append([preset_label(p), _f(timings.get(f"ssga2_{p}_s_per_take"), 2), _f(s["f_p_cm_mean"], 2),
                     _f(100 * s["seeded_share"]),
                     f"{speed['reached_first_final']}/{speed['trials']}",
                     _f(speed["median_fraction_of_budget"], 3), _f(None if speed["share_within_a_third"] is None
                                                                    else 100 * speed["share_within_a_third"])])
    out += [_table(["preset", "s per take (wall)", "mean f_p (cm)", "seeded from the knowledge DB (%)",
                    "later trials reaching the node's first final cost", "median evaluations needed / first trial's",
                    "within a third (%)"], rows), ""]
    if "real" in results:
        out += _real_markdown(results["real"])
    out += ["## Figures", ""] + [f"![{name}]({name})" for name in figures] + [""]
    out += ["## Time", "", ", ".join(f"{key} {value:.1f}" for key, value in timings.items()), ""]
    return "\n".join(out)


def _real_markdown(real: dict) -> list[str]:
    from gest_drake.labelled_clips import k_of_n

    models = (("synthetic", "synthetic-only"), ("leave_one_condition_out", "leave-one-condition-out"))
    out = ["## Real clips", "", f"Labelled real recordings (label 0 = {none_of_them()}: should come out "
           "unidentified), classified by each preset's synthetic-only model and by leave-one-condition-out "
           "models (the classifier trained again with the other conditions' clips added; the condition is a "
           "clip's first folder). Labelled clips and none-clips are counted apart.", ""]
    totals = []
    for p in PRESET_NAMES:
        for key, name in models:
            c = real["presets"][p][key]
            totals.append([preset_label(p), name, k_of_n(c["recognised"]), k_of_n(c["unidentified"])]
                          + [f"{slug} {k_of_n(count)}" for slug, count in c["per_gesture"].items()])
    width = max(len(row) for row in totals)
    out += [_table(["preset", "model", "recognised (labelled clips)", "unidentified (none-clips)"]
                   + ["per gesture"] * (width - 4), [row + [""] * (width - len(row)) for row in totals]), ""]
    rows = [[clip, condition, str(label), _f(100 * found, 0)]
            + [f"{real['presets'][p][key]['predicted'][i]} ({real['presets'][p][key]['verdicts'][i]})"
               for p in PRESET_NAMES for key, _ in models]
            + [_f(real["presets"][p]["indicator"][m][i]) for p, m in COLUMNS]
            for i, (clip, condition, label, found) in enumerate(zip(real["clips"], real["conditions"],
                                                                    real["labels"], real["found"]))]
    out += ["Per clip: the gesture named (right / wrong) per preset and model, and the indicator of the "
            "labelled gesture on the synthetic-only model's imitation (nominal camera), per preset and mode.", ""]
    out += [_table(["clip", "condition", "label", "hand found (%)"]
                   + [column_label(p, name) for p in PRESET_NAMES for _, name in models]
                   + [column_label(p, m) for p, m in COLUMNS], rows), ""]
    out += _real_imitation_markdown(real)
    return out


REAL_IMITATION_NAMES = {"labels": "the label (as given)", "synthetic": "synthetic-only verdict",
                        "leave_one_condition_out": "leave-one-condition-out verdict"}


def _real_imitation_markdown(real: dict) -> list[str]:
    """The trajectory-mode imitations of the labelled real clips: per preset and per whose gesture was
    imitated, the indicator of the label and the observer's verdict per clip, and k of n that pass."""
    presets = [p for p in PRESET_NAMES if "imitation" in real["presets"].get(p, {})]
    if not presets:
        return []
    threshold = real.get("imitation_threshold", 85.0)
    out = ["### Imitations of the labelled real clips", "",
           f"Trajectory mode, nominal camera, no knowledge database. An imitation passes when the Table 1 "
           f"indicator of the clip's label is >= {threshold:g} and the automated observer (the preset's "
           "synthetic-only model on the imitation rendered by the nominal camera) names the label. The "
           "gesture imitated is the label as given (`imitate --gesture`), or the verdict of a classifier "
           "(unidentified: the observed hand path is followed).", ""]
    totals = [[preset_label(p), REAL_IMITATION_NAMES[source], f"{entry['k']} of {entry['n']}"]
              for p in presets for source, entry in real["presets"][p]["imitation"].items()]
    out += [_table(["preset", "gesture imitated", "passed (labelled clips)"], totals), ""]
    labelled = [i for i, label in enumerate(real["labels"]) if label]
    rows = []
    for i in labelled:
        row = [real["clips"][i], GESTURES.name(real["labels"][i])]
        for p in presets:
            for entry in real["presets"][p]["imitation"].values():
                row.append(f"{GESTURES.name(entry['gesture'][i])}: {_f(entry['indicator'][i])}, sees "
                           f"{GESTURES.name(entry['observer'][i])} ({'pass' if entry['passed'][i] else 'fail'})")
        rows.append(row)
    out += [_table(["clip", "label"] + [f"{preset_label(p)}, {REAL_IMITATION_NAMES[source]}" for p in presets
                                        for source in real["presets"][p]["imitation"]], rows), ""]
    return out


def _confusion_md(table: np.ndarray) -> str:
    header = ["performed"] + GESTURES.names() + ["unidentified", "takes"]
    rows = []
    for i, g in enumerate(GESTURES):
        total = table[i].sum()
        rows.append([g.name] + [f"{100 * c / total:.0f}%" if total else "-" for c in table[i]] + [str(int(total))])
    return _table(header, rows)


def _plot_paths(folder: Path, results: dict, figure_data: GestureFigure) -> str:
    plt = _pyplot()
    gesture = GESTURES[figure_data.gesture]
    # sizes over time (closer/away) are compared panel to panel: one y scale for all of them
    sizes_only = all(panel.plot == PLOT_SIZE and panel.fitted for panel in figure_data.panels)
    figure, axes = plt.subplots(1, len(figure_data.panels), figsize=(13, 4.2), squeeze=False, sharey=sizes_only)
    for ax, panel in zip(axes[0], figure_data.panels):
        points = panel.points
        if not panel.fitted:  # a degenerate path: drawn without a fit
            ax.plot(points[:, 0], points[:, 1], ".-", ms=3, lw=0.6, color="0.3")
        elif panel.plot == PLOT_SIZE:
            ax.plot(points[:, 0], points[:, 1], ".", ms=3, color="0.3", label="sqrt(area)")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("apparent size sqrt(area) (px)")
        else:
            ax.plot(points[:, 0], points[:, 1], ".-", ms=3, lw=0.6, color="0.3", label="path")
            ax.set_xlabel("x (px, image frame)")
            ax.set_ylabel("y (px, up)")
            ax.set_aspect("equal", adjustable="datalim")
        for curve in panel.curves:
            ax.plot(curve[:, 0], curve[:, 1], "-", color="tab:red")
        ax.set_title(f"{panel.title}\nindicator {panel.score:.1f}", fontsize=9)
    figure.suptitle(f"gesture {gesture.id} ({gesture.name}), take {figure_data.take}: path and fitted shape (red)")
    figure.tight_layout()
    name = f"paths_{gesture.slug}.png"
    figure.savefig(folder / name, dpi=90)
    plt.close(figure)
    return name


def _plot_confusions(folder: Path, results: dict) -> str:
    plt = _pyplot()
    n = len(GESTURES)
    figure, axes = plt.subplots(1, len(COLUMNS), figsize=(4 * len(COLUMNS), 4.2), squeeze=False)
    for ax, (p, m) in zip(axes[0], COLUMNS):
        table = np.array(results["presets"][p]["modes"][m].get("observer_confusion", np.zeros((n, n + 1))), float)
        share = table / np.maximum(table.sum(axis=1, keepdims=True), 1)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for i in range(n):
            for j in range(n + 1):
                ax.text(j, i, f"{100 * share[i, j]:.0f}", ha="center", va="center", fontsize=8,
                        color="white" if share[i, j] > 0.5 else "black")
        ax.set_xticks(range(n + 1), [name[:8] for name in GESTURES.names()] + ["unident."], fontsize=7, rotation=30)
        ax.set_yticks(range(n), GESTURES.names(), fontsize=7)
        ax.set_title(column_label(p, m), fontsize=9)
    figure.suptitle("Automated observer: gesture performed (rows) vs recognised in the robot's imitation (%)")
    figure.tight_layout()
    figure.savefig(folder / "confusion.png", dpi=90)
    plt.close(figure)
    return "confusion.png"


def _plot_fig8(folder: Path, results: dict) -> str:
    plt = _pyplot()
    nodes = results["presets"][PRESET_NAMES[0]]["fig8"]
    figure, axes = plt.subplots(1, max(len(nodes), 1), figsize=(5 * max(len(nodes), 1), 3.8), squeeze=False)
    for ax, node in zip(axes[0], nodes):
        colours = plt.cm.viridis(np.linspace(0, 0.9, len(node["trials"])))
        for i, (trial, colour) in enumerate(zip(node["trials"], colours)):
            ax.plot(trial["evaluations"], trial["best_cost"], color=colour, lw=1.2,
                    label=f"trial {i + 1}" + (" (seeded)" if trial["seeded"] else ""))
        ax.set_yscale("log")
        ax.set_xlabel("evaluations")
        ax.set_ylabel("best fitness f_p + mu f_d")
        ax.set_title(f"SOM node {node['node']} ({GESTURES.name(node['gesture'])})", fontsize=9)
        ax.legend(fontsize=6)
    figure.suptitle("SSGA-2 fitness trial after trial, seeded from the knowledge database (Kubota et al., Fig. 8)")
    figure.tight_layout()
    figure.savefig(folder / "ssga2_fig8.png", dpi=90)
    plt.close(figure)
    return "ssga2_fig8.png"


def _plot_neurons(folder: Path, neurons: NeuronFigure) -> str:
    from gest_drake.figures import neuron_figure

    neuron_figure(neurons.mst, neurons.fields, folder / "neurons.png", frame_rgb=neurons.image,
                  hand_mask=neurons.hand_mask, title=neurons.title, speeds=neurons.speeds)
    return "neurons.png"
