"""The constants of the paper's Section 5 check ([HR2017]): the speed profile (4.1) and the line (5.1).

Plain numbers, no JAX, so that ``mecanum-jax paper --help`` shows them without importing JAX;
``_trajectories`` and ``_paper_check`` use them.
"""

import math

V_UST, C_PROFILE, T_R, T_H, DURATION = 0.5, 5.0, 2.0, 8.0, 10.0
# Section 5 of [HR2017]: the line at alpha = pi/6 to the world x axis, constant beta = -pi/4
ALPHA_SECTION5, BETA_SECTION5 = math.pi / 6, -math.pi / 4
MAX_STEPS = 1_000_000  # duration / dt; each step keeps about 1 kB of trajectories (float64)
