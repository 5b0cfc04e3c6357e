"""Train a small model, then watch the arm imitate one gesture: the imitation diagram in a few lines.

    python examples/imitate_a_gesture.py [GESTURE] [--meshcat]   # 1 greeting ... 4 closer/away

Renders a small dataset of the simulated demonstrator (about 30 s), trains the default preset, builds the
imitation diagram (video -> perception -> GRNN -> arm, with the SNN + SOM classifier beside it) on one
validation take, plans the trajectory with SSGA-2 and writes imitation.html (open it in a browser). With
--meshcat the arm is also shown live at the printed URL.
"""

import sys
from pathlib import Path

from gest_drake.demonstrator.dataset import write_dataset
from gest_drake.imitation import imitate, new_meshcat
from gest_drake.training import dataset_takes, train_model


def main(gesture: int, live: bool) -> None:
    folder = Path("example-data")
    write_dataset(folder / "dataset", per_gesture=4, train_per_gesture=2, jobs=2)
    model, _ = train_model(folder / "dataset", folder / "model", preset="default")
    takes = dataset_takes(folder / "dataset", "validation")
    video = takes.video_paths()[takes.labels.index(gesture)]
    meshcat = new_meshcat()
    if live:
        print(f"Meshcat: {meshcat.web_url()}")
    result = imitate(video, model, mode="trajectory", html="imitation.html", meshcat=meshcat, progress=True)
    print(f"{video.name}: recognised {result.gesture_name} (SOM node {result.som_node}); SSGA-2 f_p "
          f"{100 * result.ssga.f_p:.1f} cm after {result.ssga.n_evaluations} evaluations; wrote {result.html}")
    if live:
        input("press Enter to exit ")


if __name__ == "__main__":  # the dataset is rendered in worker processes (spawn)
    arguments = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(arguments[0]) if arguments else 3, "--meshcat" in sys.argv)
