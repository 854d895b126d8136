"""A picture of each catalogue item lifted by the expert-family member best on it (docs/img/daily_objects_oracle.png).

    python scripts/object_frames.py docs/data/objects/solvable_objects.csv docs/img/daily_objects_oracle.png

For each item, the member with the highest success in the table (`prosthetic-grasp solvable --objects ycb`)
runs up to 10 episodes (seeds 0-9); the frame 4.2 s in (the lift) of its first success is shown, or a blank
tile if none succeeds.
"""

from __future__ import annotations

import sys

import numpy as np

from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.experiments.plots import plt  # (a headless backend)
from prosthetic_grasp.experiments.studies.solvability import FAMILY, member_success, read_table
from prosthetic_grasp.expert import ScriptedExpert

FRAME_STEP = 210  # control steps: 4.2 s, the human is lifting
COLUMNS = 5


def lifted_frame(name: str, member: dict[str, float]) -> tuple[np.ndarray | None, str]:
    env = ProstheticGraspEnv(objects=name, render_mode="rgb_array", width=400, height=300)
    try:
        for seed in range(10):
            obs, info = env.reset(seed=seed)
            expert, frame, done = ScriptedExpert(**member), None, False
            while not done:
                obs, _, terminated, truncated, info = env.step(expert(obs, info))
                frame = env.render() if env._steps == FRAME_STEP else frame
                done = terminated or truncated
            if info["is_success"] and frame is not None:
                return frame, f"seed {seed}"
        return None, "no success in 10 episodes"
    finally:
        env.close()


def main(table: str, out: str) -> int:
    rows = read_table(table)
    items = list(dict.fromkeys(r["object"] for r in rows))
    matrix = member_success(rows)
    n_rows = (len(items) + COLUMNS - 1) // COLUMNS
    fig, axes = plt.subplots(n_rows, COLUMNS, figsize=(3.2 * COLUMNS, 2.7 * n_rows), squeeze=False)
    for ax, name in zip(axes.flat, items):
        mask = np.array([r["object"] == name for r in rows])
        frame, label = lifted_frame(name, FAMILY[int(np.argmax(matrix[mask].mean(0)))])
        ax.imshow(frame if frame is not None else np.full((300, 400, 3), 255, np.uint8))
        ax.set_title(f"{name}\n({label})", fontsize=9)
    for ax in axes.flat:
        ax.axis("off")
    fig.suptitle("Each YCB item lifted by the expert-family member best on it (frame at 4.2 s, the lift; blank: "
                 "none of 10 episodes)", fontsize=11)  # fmt: skip
    fig.tight_layout()
    fig.savefig(out, dpi=70)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
