"""Public API of batched rollouts, closed-loop tracking and Monte Carlo studies (issue 5).

``from mecanum_jax import montecarlo as mc``; see :func:`run_study` and :func:`rollout`.
Importing this module imports neither mcap nor optax.
"""

from ._controller import REFERENCES as REFERENCES
from ._controller import Circle as Circle
from ._controller import ComputedTorque as ComputedTorque
from ._controller import FigureEight as FigureEight
from ._controller import Line as Line
from ._controller import reference_state as reference_state
from ._controller import wrap_angle as wrap_angle
from ._rollout import DIVERGED as DIVERGED
from ._rollout import LIMIT as LIMIT
from ._rollout import OK as OK
from ._rollout import PEAK_TORQUE as PEAK_TORQUE
from ._rollout import RolloutResult as RolloutResult
from ._rollout import Summary as Summary
from ._rollout import heading_error as heading_error
from ._rollout import position_error as position_error
from ._rollout import rollout as rollout
from ._rollout import stack_params as stack_params
from ._sincos import sincos as sincos
from ._study import INVALID as INVALID
from ._study import STATUS_NAMES as STATUS_NAMES
from ._study import FitSampler as FitSampler
from ._study import LogNormal as LogNormal
from ._study import Normal as Normal
from ._study import ParamSampler as ParamSampler
from ._study import StudyResult as StudyResult
from ._study import Uniform as Uniform
from ._study import default_outcomes as default_outcomes
from ._study import parse_spread as parse_spread
from ._study import quantiles as quantiles
from ._study import robot_keys as robot_keys
from ._study import run_study as run_study
from ._study import sample_params as sample_params
from ._study import summarise as summarise
