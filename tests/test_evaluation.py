"""`gest-drake evaluate`: the same results for any number of jobs, a complete report, and agreement of
its direct (numpy) path with the imitation diagram."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gest_drake.cli import main


@pytest.fixture(scope="module")
def reports(small_dataset, small_model, tmp_path_factory):
    root = tmp_path_factory.mktemp("reports")
    for jobs in (1, 2):
        assert main(["evaluate", str(small_dataset), "--model", str(small_model.folder), "--out",
                     str(root / f"jobs{jobs}"), "--jobs", str(jobs), "--ssga-budget", "20", "--quiet"]) == 0
    return root


def test_jobs_do_not_change_the_results(reports):
    one = (reports / "jobs1" / "results.json").read_bytes()
    two = (reports / "jobs2" / "results.json").read_bytes()
    assert one == two


def test_report_has_the_tables_the_plots_and_every_number(reports):
    folder = reports / "jobs1"
    results = json.loads((folder / "results.json").read_text())
    text = (folder / "report.md").read_text()
    for heading in ("Table 1", "Table 2", "Table 3", "default, demonstrator", "GRNN", "SSGA-2", "human demonstrations"):
        assert heading in text
    for name in ("paths_greeting.png", "paths_fanning.png", "paths_rotating.png", "paths_closer_away.png",
                 "confusion.png", "ssga2_fig8.png", "neurons.png"):
        assert (folder / name).stat().st_size > 5000, name
    for preset in ("default", "paper"):
        section = results["presets"][preset]
        assert len(section["grnn_rmse_deg"]) == 6
        # The observer's ceiling: the share of each gesture's own takes recognised, from the confusion matrix
        human = np.array(section["human_confusion"])
        names = ("greeting", "fanning", "rotating", "closer_away")  # the confusion matrix's rows (the JSON sorts keys)
        np.testing.assert_allclose([section["human_recognition"][name] for name in names],
                                   100 * np.diag(human[:, :4]) / human.sum(axis=1), rtol=1e-12)
        for mode in ("visuomotor", "trajectory"):
            table = section["modes"][mode]
            assert set(table["table1"]) == {"greeting", "fanning", "rotating", "closer_away", "mean"}
            assert np.array(table["observer_confusion"]).shape == (4, 5)
            assert all(0 <= v <= 100 for v in table["table1"].values() if v is not None)
    assert results["paper"]["table1"]["rotating"] == 71.8 and results["paper"]["mean"] == 78.6
    ceiling = results["demonstrator_ceiling"]
    assert ceiling["rotating"] > 90  # the demonstrator's own circle is an ellipse


def _table_header_after(text: str, caption: str) -> list[str]:
    """The header row of the first markdown table after the first line starting with ``caption``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(caption))
    header = next(line for line in lines[start:] if line.startswith("| "))
    return [cell.strip() for cell in header.strip("|").split("|")]


def test_report_reads_like_the_readme(reports):
    """Tables 1, 2, 3 in that order with the README's columns; the papers named by their authors, the
    paper preset never a bare "paper"; the model trained here named by its path in the report."""
    from pathlib import Path

    text = (reports / "jobs1" / "report.md").read_text()
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert text.index("## Table 1") < text.index("## Table 2") < text.index("## Table 3")
    assert _table_header_after(text, "## Table 1") == _table_header_after(readme, "Table 1 (Nope et al.")
    assert _table_header_after(text, "## Table 3") == _table_header_after(readme, "Table 3 (Nope et al.")
    assert "seed 000" not in text and "seed 001" not in text and "Kubota et al." in text
    assert "(in the report)" not in text and "paper preset `models/paper/` (trained by this evaluation" in text
    results = json.loads((reports / "jobs1" / "results.json").read_text())
    assert results["model"]["paper"] == "models/paper" and (reports / "jobs1" / "models" / "paper").is_dir()
    header = _table_header_after(text, "## Table 1")
    assert "published (Nope et al.)" in header and not any(cell.startswith("paper,") for cell in header)


def test_evaluation_imitates_like_the_diagram(small_dataset, small_model):
    """The evaluation calls the cores directly; the imitation diagram must give the same numbers."""
    from gest_drake.imitation import imitate
    from gest_drake.observe import observe_video
    from gest_drake.robot.kinematics import load_arm_chain
    from gest_drake.training import dataset_takes

    video = dataset_takes(small_dataset, "validation").video_paths()[0]
    observation = observe_video(video)
    result = imitate(video, small_model, mode="visuomotor")
    chain = load_arm_chain()
    direct = small_model.imitation_joint_angles(observation, chain.position_lower, chain.position_upper)
    np.testing.assert_allclose(result.joint_trajectory, direct, rtol=0, atol=1e-12)
    verdict = small_model.classify(observation)
    assert (result.gesture or 0) == verdict.gesture and result.som_node == verdict.node
    assert result.som_distance == pytest.approx(verdict.distance, rel=1e-9)
