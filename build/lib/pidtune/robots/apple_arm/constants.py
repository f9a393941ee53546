"""The thesis' task constants for its arm, each with where it comes from."""

import numpy as np

#: The thesis' single apple (5.1.1).
THESIS_APPLE = (0.0, 0.625, 0.5)

#: Workspace of thesis 5.1.2: x in [-0.5, 0.5], y in [0.5, 0.75], z in [0.3, 1.5] m.
WORKSPACE_LOW = np.array([-0.5, 0.5, 0.3])
WORKSPACE_HIGH = np.array([0.5, 0.75, 1.5])

#: The basket under the home pose (grasp point, m); the `home` keyframe of the MJCF is IK of it.
BASKET = (0.6, 0.2, 0.5)
