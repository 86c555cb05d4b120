"""mecanum-jax: differentiable, batched dynamics of a four-wheeled mecanum robot.

Implements Hendzel & Rykala (2017), "Modelling of dynamics of a wheeled mobile robot with
mecanum wheels with the use of Lagrange equations of the second kind", Int. J. of Applied
Mechanics and Engineering 22(1), cited as [HR2017] with its equation numbers, and a corrected
rolling-without-slip model (``model="rolling"``).

Importing this package imports neither mcap nor optax, and changes no JAX configuration.
"""

from ._dynamics import NULL_TORQUE as NULL_TORQUE
from ._dynamics import body_acceleration as body_acceleration
from ._dynamics import forward_dynamics as forward_dynamics
from ._dynamics import inverse_dynamics as inverse_dynamics
from ._dynamics import kinetic_energy as kinetic_energy
from ._dynamics import platform_dynamics as platform_dynamics
from ._dynamics import power as power
from ._errors import DataError as DataError
from ._errors import MecanumError as MecanumError
from ._errors import OptionError as OptionError
from ._errors import OutputError as OutputError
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
from ._paper_check import PathSpec as PathSpec
from ._paper_check import section5_check as section5_check
from ._params import ModelParams as ModelParams
from ._params import PhysicalParams as PhysicalParams
from ._params import effective_inertia as effective_inertia
from ._params import effective_mass as effective_mass
from ._params import normal_force as normal_force
from ._params import platform_mass as platform_mass
from ._regressor import THETA_NAMES as THETA_NAMES
from ._regressor import regressor as regressor
from ._regressor import theta_of as theta_of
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

__version__ = "0.1.0"
