"""mecanum-jax: differentiable, batched dynamics of a four-wheeled mecanum robot.

Implements Hendzel & Rykala (2017), "Modelling of dynamics of a wheeled mobile robot with
mecanum wheels with the use of Lagrange equations of the second kind", Int. J. of Applied
Mechanics and Engineering 22(1), cited as [HR2017] with its equation numbers, and a corrected
rolling-without-slip model (``model="rolling"``): the models are objects in the table
``MODELS`` (``Model``; ``model_of`` looks one up by name).

Importing this package imports neither JAX, mcap nor optax, and changes no JAX configuration:
the public names load their modules on first use (``mecanum_jax/_lazy.py``; SPEC 1), so
``mecanum-jax --help`` starts without JAX. ``dir()``, ``from mecanum_jax import *``, type
checkers and editors see every name (the ``TYPE_CHECKING`` imports below).
"""

from ._errors import DataError as DataError  # no JAX: the CLI's error handling needs them at once
from ._errors import MecanumError as MecanumError
from ._errors import OptionError as OptionError
from ._errors import OutputError as OutputError
from ._lazy import attach as _attach

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy, pyright read it so)
if TYPE_CHECKING:  # what type checkers and editors see; at run time, _LAZY
    from ._dynamics import NULL_TORQUE as NULL_TORQUE
    from ._dynamics import body_acceleration as body_acceleration
    from ._dynamics import forward_dynamics as forward_dynamics
    from ._dynamics import inverse_dynamics as inverse_dynamics
    from ._dynamics import kinetic_energy as kinetic_energy
    from ._dynamics import platform_dynamics as platform_dynamics
    from ._dynamics import power as power
    from ._friction import Smoothing as Smoothing
    from ._friction import friction_torque as friction_torque
    from ._friction import sgn as sgn
    from ._kinematics import body_to_world as body_to_world
    from ._kinematics import forward_kinematics as forward_kinematics
    from ._kinematics import inverse_kinematics as inverse_kinematics
    from ._kinematics import jacobian as jacobian
    from ._kinematics import jacobian_pinv as jacobian_pinv
    from ._kinematics import world_to_body as world_to_body
    from ._mass_matrix import eigenvalues as eigenvalues
    from ._mass_matrix import mass_matrix as mass_matrix
    from ._mass_matrix import mass_matrix_inv as mass_matrix_inv
    from ._models import MODELS as MODELS
    from ._models import Model as Model
    from ._models import model_of as model_of
    from ._models._paper import PaperModel as PaperModel
    from ._models._rolling import RollingModel as RollingModel
    from ._paper_check import PathSpec as PathSpec
    from ._paper_check import section5_check as section5_check
    from ._params import ArrayLike as ArrayLike
    from ._params import ModelParams as ModelParams
    from ._params import PhysicalParams as PhysicalParams
    from ._params import effective_inertia as effective_inertia
    from ._params import effective_mass as effective_mass
    from ._params import normal_force as normal_force
    from ._params import platform_mass as platform_mass
    from ._regressor import THETA_NAMES as THETA_NAMES
    from ._regressor import regressor as regressor
    from ._regressor import theta_of as theta_of
    from ._simulate import Torque as Torque
    from ._simulate import simulate as simulate
    from ._simulate import simulate_platform as simulate_platform
    from ._simulate import step as step
    from ._simulate import vector_field as vector_field
    from ._state import State as State
    from ._state import Trajectory as Trajectory
    from ._trajectories import Chirp as Chirp
    from ._trajectories import Multisine as Multisine
    from ._trajectories import chirp as chirp
    from ._trajectories import multisine as multisine
    from ._trajectories import path_wheel_kinematics as path_wheel_kinematics
    from ._trajectories import section5_path as section5_path
    from ._trajectories import speed_profile as speed_profile
    from ._types import Body as Body
    from ._types import Matrix4 as Matrix4
    from ._types import Scalar as Scalar
    from ._types import Wheels as Wheels

del TYPE_CHECKING

_LAZY = {  # public name -> its module (tests/test_startup.py: the same names as the imports above)
    "NULL_TORQUE": "_dynamics",
    "body_acceleration": "_dynamics",
    "forward_dynamics": "_dynamics",
    "inverse_dynamics": "_dynamics",
    "kinetic_energy": "_dynamics",
    "platform_dynamics": "_dynamics",
    "power": "_dynamics",
    "friction_torque": "_friction",
    "sgn": "_friction",
    "body_to_world": "_kinematics",
    "forward_kinematics": "_kinematics",
    "inverse_kinematics": "_kinematics",
    "jacobian": "_kinematics",
    "jacobian_pinv": "_kinematics",
    "world_to_body": "_kinematics",
    "eigenvalues": "_mass_matrix",
    "mass_matrix": "_mass_matrix",
    "mass_matrix_inv": "_mass_matrix",
    "MODELS": "_models",
    "Model": "_models",
    "model_of": "_models",
    "PaperModel": "_models._paper",
    "RollingModel": "_models._rolling",
    "PathSpec": "_paper_check",
    "section5_check": "_paper_check",
    "ModelParams": "_params",
    "PhysicalParams": "_params",
    "effective_inertia": "_params",
    "effective_mass": "_params",
    "normal_force": "_params",
    "platform_mass": "_params",
    "THETA_NAMES": "_regressor",
    "regressor": "_regressor",
    "theta_of": "_regressor",
    "simulate": "_simulate",
    "simulate_platform": "_simulate",
    "step": "_simulate",
    "vector_field": "_simulate",
    "State": "_state",
    "Trajectory": "_state",
    "Chirp": "_trajectories",
    "Multisine": "_trajectories",
    "chirp": "_trajectories",
    "multisine": "_trajectories",
    "path_wheel_kinematics": "_trajectories",
    "section5_path": "_trajectories",
    "speed_profile": "_trajectories",
    "Smoothing": "_friction",  # type aliases of the signatures
    "ArrayLike": "_params",
    "Torque": "_simulate",
    "Body": "_types",
    "Matrix4": "_types",
    "Scalar": "_types",
    "Wheels": "_types",
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY,
                                  eager=("DataError", "MecanumError", "OptionError", "OutputError"))
# the public names, literal for static tools (tests/test_startup.py: the lazy map's and the errors)
__all__ = ["Chirp", "DataError", "MODELS", "MecanumError", "Model", "ModelParams", "Multisine", "NULL_TORQUE",
           "OptionError", "OutputError", "PaperModel", "PathSpec", "PhysicalParams", "RollingModel", "State",
           "THETA_NAMES",
           "Trajectory", "body_acceleration", "body_to_world", "chirp", "effective_inertia",
           "effective_mass", "eigenvalues", "forward_dynamics", "forward_kinematics",
           "friction_torque", "inverse_dynamics", "inverse_kinematics", "jacobian",
           "jacobian_pinv", "kinetic_energy", "mass_matrix", "mass_matrix_inv", "model_of", "multisine",
           "normal_force", "path_wheel_kinematics", "platform_dynamics", "platform_mass", "power",
           "regressor", "section5_check", "section5_path", "sgn", "simulate", "simulate_platform",
           "speed_profile", "step", "theta_of", "vector_field", "world_to_body",
           "ArrayLike", "Body", "Matrix4", "Scalar", "Smoothing", "Torque", "Wheels"]
__version__ = "0.1.0"
