"""Public API of batched rollouts, closed-loop tracking and Monte Carlo studies.

``from mecanum_jax import montecarlo as mc``; see [`run_study`][mecanum_jax.montecarlo.run_study] and
[`rollout`][mecanum_jax.montecarlo.rollout]. Importing this module imports neither mcap nor optax.

Modules: ``_reference`` (paths), ``_controller`` (computed torque), ``_sincos`` (vectorisable
trigonometry and rotation), ``_options`` (settings objects), ``_summaries`` (per-robot outcomes),
``_tiling`` (batch layout), ``_engine`` (the batched time loop), ``_rollout`` (its driver over
all the steps at once), ``_segments`` (its driver in segments of fixed length, for studies),
``_sampling`` (parameter draws), ``_statistics`` (quantiles, statuses), ``_store`` (the output
folder), ``_study`` (the chunked study runner).
"""

from ._controller import ComputedTorque as ComputedTorque
from ._controller import TimeSplit as TimeSplit
from ._controller import reference_state as reference_state
from ._options import Execution as Execution
from ._options import Plant as Plant
from ._options import SavePaths as SavePaths
from ._reference import REFERENCES as REFERENCES
from ._reference import Circle as Circle
from ._reference import FigureEight as FigureEight
from ._reference import Line as Line
from ._reference import wrap_angle as wrap_angle
from ._rollout import DIVERGED as DIVERGED
from ._rollout import LIMIT as LIMIT
from ._rollout import OK as OK
from ._rollout import RolloutResult as RolloutResult
from ._rollout import rollout as rollout
from ._rollout import stack_params as stack_params
from ._sampling import FitSampler as FitSampler
from ._sampling import LogNormal as LogNormal
from ._sampling import Normal as Normal
from ._sampling import ParamSampler as ParamSampler
from ._sampling import Uniform as Uniform
from ._sampling import parse_spread as parse_spread
from ._sampling import robot_keys as robot_keys
from ._sampling import sample_params as sample_params
from ._sincos import sincos as sincos
from ._statistics import INVALID as INVALID
from ._statistics import STATUS_NAMES as STATUS_NAMES
from ._statistics import no_valid_robot as no_valid_robot
from ._statistics import quantiles as quantiles
from ._statistics import summarise as summarise
from ._store import StudyWarning as StudyWarning
from ._study import StudyResult as StudyResult
from ._study import default_outcomes as default_outcomes
from ._study import run_study as run_study
from ._summaries import PEAK_TORQUE as PEAK_TORQUE
from ._summaries import Summary as Summary
from ._summaries import heading_error as heading_error
from ._summaries import position_error as position_error
