"""A lab's own controller, scored with no training code of this package:

    prosthetic-grasp benchmark examples.lab_controller:act --tasks all --workers 2

`act` maps one observation to one synergy command in [-1, 1] (1 closes the fingers, -1 opens them). On the state
tasks the observation is a vector whose element 51 is the distance from the palm centre to the object (m; O0,
paper Table III, and O0 with touch appended on the prosthesis tasks). On the camera tasks it is O6's dict, which
holds no distance: the rule closes once a fingertip or the palm sensor feels the object (the last six values of
"sensed", in newtons).
"""

import numpy as np

CLOSE_WITHIN = 0.06  # (m) palm centre to the object's axis: close from here on
TOUCHED = 0.1  # (N) the pressure sensors' least reading (env/touch.py)


def act(obs):
    """Close when near (state tasks) or when touched (camera tasks); otherwise open."""
    if isinstance(obs, dict):
        touched = np.max(obs["sensed"][-6:]) >= TOUCHED
        return np.array([1.0 if touched else -1.0])
    return np.array([1.0 if obs[51] < CLOSE_WITHIN else -1.0])
