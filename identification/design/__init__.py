"""Experiment design: the reference motion that tells ``identify`` most about the robot.

``design_excitation(nominal, DesignOptions(...), Limits(...), model=..., mass=...,
noise=Sensor.realistic(), log_rate=200.0) -> ExcitationPlan`` (``mecanum_jax.logs.Sensor``).
The CLI is ``mecanum-jax excite`` (``mecanum_jax.cli._excite``); the plan MCAP is written by
``mecanum_jax.logs.write_plan`` (this package imports no mcap). Its names load their modules on
first use (``mecanum_jax.internal.lazy_attach``): ``CRITERIA`` loads without JAX, for the CLI.

Modules, one concept each:

* ``_options``: the settings;
* ``_criteria``: the design criteria, a table;
* ``_path``: the Fourier pose path;
* ``_signals``: inverse kinematics and dynamics along it;
* ``_limits``: usage per sample;
* ``_targets``: what to identify, and why;
* ``_information``: Fisher information and the predicted covariance, from the fit's own
  simulation kernel;
* ``_problem``: the jitted functions of a plan;
* ``_build``: the design problem of a robot;
* ``_optimize``: random starts, L-BFGS with continuation over harmonics;
* ``_model_error``: the model-error term of a prediction (from an earlier fit, or the default);
* ``_prediction``: each target's predicted precision;
* ``_baseline``: what a user would drive instead (random plans of a rich family, a torque
  multisine, the paper's trajectory);
* ``_plan``: the result;
* ``_design``: the entry point;
* ``_plot``: the figure.
"""

from mecanum_jax.internal import lazy_attach as _attach

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy, pyright read it so)
if TYPE_CHECKING:  # what type checkers and editors see; at run time, _LAZY
    from ._build import default_footprint as default_footprint
    from ._criteria import CRITERIA as CRITERIA
    from ._design import design_excitation as design_excitation
    from ._model_error import ModelError as ModelError
    from ._options import DesignOptions as DesignOptions
    from ._options import Limits as Limits
    from ._path import FourierPath as FourierPath
    from ._plan import ExcitationPlan as ExcitationPlan
    from ._prediction import Prediction as Prediction

del TYPE_CHECKING

_LAZY = {  # public name -> its module (the same names as the imports above)
    "default_footprint": "_build",
    "CRITERIA": "_criteria",
    "design_excitation": "_design",
    "ModelError": "_model_error",
    "DesignOptions": "_options",
    "Limits": "_options",
    "FourierPath": "_path",
    "ExcitationPlan": "_plan",
    "Prediction": "_prediction",
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY)

__all__ = ["CRITERIA", "DesignOptions", "ExcitationPlan", "FourierPath", "Limits", "ModelError", "Prediction",
           "default_footprint", "design_excitation"]
