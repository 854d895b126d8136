"""A picture of each catalogue item lifted by the expert-family member best on it (docs/img/daily_objects_oracle.png).

    python scripts/analyses/object_frames.py docs/img/daily_objects_oracle.png

The expert "object" (expert/scripted_expert.py: OBJECT_MEMBERS, the member with the highest success on each item
in `prosthetic-grasp solvable --objects ycb`) runs up to 20 episodes per item (seeds 0-19); the last frame of its
first success is shown, or a blank tile if none succeeds. `prosthetic-grasp figure frames RUN --objects ycb`
draws the same picture for a trained policy.
"""

from __future__ import annotations

import sys
from pathlib import Path

from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.figures import object_frames_figure
from prosthetic_grasp.expert.scripted_expert import ObjectExpert


def main(out: str) -> int:
    title = "Each YCB item lifted by the expert-family member best on it (the last frame of its first success)"
    print(object_frames_figure(ObjectExpert(), EnvOptions(objects="ycb"), 0, Path(out), title=title))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python scripts/analyses/object_frames.py OUT.png")
    sys.exit(main(sys.argv[1]))
