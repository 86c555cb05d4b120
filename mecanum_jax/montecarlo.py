"""Public API of batched rollouts, closed-loop tracking and Monte Carlo studies (issue 5).

``from mecanum_jax import montecarlo as mc``; see :func:`run_study` and :func:`rollout`.
Importing this module imports neither mcap nor optax.
"""

from ._batch import DIVERGED as DIVERGED
from ._batch import LIMIT as LIMIT
from ._batch import OK as OK
from ._batch import PEAK_TORQUE as PEAK_TORQUE
from ._batch import RolloutResult as RolloutResult
from ._batch import Summary as Summary
from ._batch import heading_error as heading_error
from ._batch import position_error as position_error
from ._batch import rollout as rollout
from ._batch import stack_params as stack_params
from ._controller import REFERENCES as REFERENCES
from ._controller import Circle as Circle
from ._controller import ComputedTorque as ComputedTorque
from ._controller import FigureEight as FigureEight
from ._controller import Line as Line
from ._controller import reference_state as reference_state
from ._controller import wrap_angle as wrap_angle
from ._montecarlo import INVALID as INVALID
from ._montecarlo import STATUS_NAMES as STATUS_NAMES
from ._montecarlo import FitSampler as FitSampler
from ._montecarlo import LogNormal as LogNormal
from ._montecarlo import Normal as Normal
from ._montecarlo import ParamSampler as ParamSampler
from ._montecarlo import StudyResult as StudyResult
from ._montecarlo import Uniform as Uniform
from ._montecarlo import default_outcomes as default_outcomes
from ._montecarlo import parse_spread as parse_spread
from ._montecarlo import quantiles as quantiles
from ._montecarlo import robot_keys as robot_keys
from ._montecarlo import run_study as run_study
from ._montecarlo import sample_params as sample_params
from ._montecarlo import summarise as summarise
from ._sincos import sincos as sincos
