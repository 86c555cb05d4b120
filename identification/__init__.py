"""identification: fit the mecanum-robot dynamics parameters A, B, C and f to logs.

``fit(logs, FitOptions(...), ...) -> FitResult`` runs a closed-form weighted least-squares initial estimate, a
multiple-shooting simulation-error refinement (Levenberg-Marquardt with the exact forward-mode
Jacobian, or optax L-BFGS/Adam), Gauss-Newton covariance corrected for correlated residuals,
and an identifiability verdict from the Fisher information in the modal basis of M
(whose eigenvectors do not depend on A, B, C, (3.27)). The CLI is ``mecanum-jax identify``
(``mecanum_jax.cli._identify``). ``FitResult.validate(held_out)`` simulates the fit on logs it
has not seen (``ValidationResult``; ``identify --validate``).

Export (``identification.export``): ``robot_from(fit=..., calibration=..., mass=...) ->
RobotDescription`` and ``export_mjcf(robot, path)``, the identified robot as MJCF
(``export_urdf``, ``export_controller_yaml``, ``export_sdf``: URDF with ros2_control,
mecanum_drive_controller parameters, gz-sim SDF); the MuJoCo test plant ``simulate_mujoco`` /
``mujoco_log`` (CLI ``mecanum-jax export``).

Experiment design (``identification.design``): ``design_excitation(nominal, DesignOptions(...),
Limits(...)) -> ExcitationPlan``, the reference motion that makes the fit's targets most precise
within the robot's limits (CLI ``mecanum-jax excite``).

This package imports optax (lazily, inside the optax path) but not mcap. Like ``mecanum_jax``,
its public names load their modules on first use (``mecanum_jax.internal.lazy_attach``), so
``mecanum-jax identify --help`` lists the option choices (``FIXABLE``, ``METHODS``, ...)
without loading JAX or NumPy.
"""

import importlib as _importlib

from mecanum_jax.internal import lazy_attach as _attach

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy, pyright read it so)
if TYPE_CHECKING:  # what type checkers and editors see; at run time, _LAZY
    from ._choices import INITIALS as INITIALS
    from ._choices import METHODS as METHODS
    from ._choices import VISCOUS as VISCOUS
    from ._data import noise_std as noise_std
    from ._data import savgol as savgol
    from ._fit import choose_model as choose_model
    from ._fit import fit as fit
    from ._held_out import check_held_out as check_held_out
    from ._options import FitOptions as FitOptions
    from ._params import FIXABLE as FIXABLE
    from ._params import FRICTION as FRICTION
    from ._params import FrictionTerm as FrictionTerm
    from ._regression import RegressionResult as RegressionResult
    from ._regression import regression as regression
    from ._residuals import ResidualTest as ResidualTest
    from ._residuals import ResidualTests as ResidualTests
    from ._result import Estimate as Estimate
    from ._result import FitMetrics as FitMetrics
    from ._result import FitResult as FitResult
    from ._structure import EXTENSIONS as EXTENSIONS
    from ._structure import Extension as Extension
    from ._structure import StructureCandidate as StructureCandidate
    from ._structure import StructureSearch as StructureSearch
    from ._structure import structure_search as structure_search
    from ._synthetic import SensorNoise as SensorNoise
    from ._synthetic import log_from_trajectory as log_from_trajectory
    from ._synthetic import synthetic_log as synthetic_log
    from ._validation import HorizonValidation as HorizonValidation
    from ._validation import ValidationResult as ValidationResult
    from .calibration import CalibrationResult as CalibrationResult
    from .calibration import calibrate as calibrate
    from .calibration import calibration_log as calibration_log
    from .design import DesignOptions as DesignOptions
    from .design import ExcitationPlan as ExcitationPlan
    from .design import Limits as Limits
    from .design import ModelError as ModelError
    from .design import design_excitation as design_excitation
    from .export import RobotDescription as RobotDescription
    from .export import export_controller_yaml as export_controller_yaml
    from .export import export_mjcf as export_mjcf
    from .export import export_sdf as export_sdf
    from .export import export_urdf as export_urdf
    from .export import mujoco_log as mujoco_log
    from .export import robot_from as robot_from
    from .export import simulate_mujoco as simulate_mujoco

del TYPE_CHECKING

_LAZY = {  # public name -> its module (the same names as the imports above)
    "INITIALS": "_choices",
    "METHODS": "_choices",
    "VISCOUS": "_choices",
    "noise_std": "_data",
    "savgol": "_data",
    "choose_model": "_fit",
    "fit": "_fit",
    "check_held_out": "_held_out",
    "FitOptions": "_options",
    "FIXABLE": "_params",
    "FRICTION": "_params",
    "FrictionTerm": "_params",
    "RegressionResult": "_regression",
    "regression": "_regression",
    "Estimate": "_result",
    "FitMetrics": "_result",
    "FitResult": "_result",
    "ResidualTest": "_residuals",
    "ResidualTests": "_residuals",
    "EXTENSIONS": "_structure",
    "Extension": "_structure",
    "StructureCandidate": "_structure",
    "StructureSearch": "_structure",
    "structure_search": "_structure",
    "SensorNoise": "_synthetic",
    "log_from_trajectory": "_synthetic",
    "synthetic_log": "_synthetic",
    "HorizonValidation": "_validation",
    "ValidationResult": "_validation",
    "CalibrationResult": "calibration",
    "calibrate": "calibration",
    "calibration_log": "calibration",
    "DesignOptions": "design",
    "ExcitationPlan": "design",
    "Limits": "design",
    "ModelError": "design",
    "design_excitation": "design",
    "RobotDescription": "export",
    "export_controller_yaml": "export",
    "export_mjcf": "export",
    "export_sdf": "export",
    "export_urdf": "export",
    "mujoco_log": "export",
    "robot_from": "export",
    "simulate_mujoco": "export",
}

_public, __dir__, _ = _attach(__name__, _LAZY)
_SUBPACKAGES = ("calibration", "design", "export")  # attributes of the package, as when it imported them


def __getattr__(name: str) -> object:
    if name in _SUBPACKAGES:
        return _importlib.import_module(f"{__name__}.{name}")
    return _public(name)
__all__ = [
    "CalibrationResult",
    "DesignOptions",
    "EXTENSIONS",
    "Estimate",
    "ExcitationPlan",
    "Extension",
    "FIXABLE",
    "FRICTION",
    "FitMetrics",
    "FitOptions",
    "FitResult",
    "FrictionTerm",
    "HorizonValidation",
    "INITIALS",
    "Limits",
    "METHODS",
    "ModelError",
    "RegressionResult",
    "ResidualTest",
    "ResidualTests",
    "RobotDescription",
    "SensorNoise",
    "StructureCandidate",
    "StructureSearch",
    "VISCOUS",
    "ValidationResult",
    "calibrate",
    "calibration_log",
    "check_held_out",
    "choose_model",
    "design_excitation",
    "export_controller_yaml",
    "export_mjcf",
    "export_sdf",
    "export_urdf",
    "fit",
    "log_from_trajectory",
    "mujoco_log",
    "noise_std",
    "regression",
    "robot_from",
    "savgol",
    "simulate_mujoco",
    "structure_search",
    "synthetic_log",
]
