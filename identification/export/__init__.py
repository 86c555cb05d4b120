"""export: the identified robot as a model file, and the MuJoCo test plant.

* [`robot_from`][identification.export.robot_from] builds a
  [`RobotDescription`][identification.export.RobotDescription] from an ``identify --json``
  result, a ``calibrate --json`` result and the nominal robot: every number with its source
  ('fit', 'calibration', 'nominal', 'assumption') and interval, and the provenance (digests).
* [`export_mjcf`][identification.export.export_mjcf] writes it as MJCF (MuJoCo):
  platform, wheels on hinges with ``frictionloss = N f``, passive rollers at 45 degrees,
  motors; [`mjcf_text`][identification.export.mjcf_text] gives the text,
  [`load_mjcf`][identification.export.load_mjcf] loads it.
* [`export_urdf`][identification.export.export_urdf] writes it as URDF (inertial blocks,
  continuous wheel joints with ``friction = N f``, ``damping = b``, the torque limit; rollers
  lumped into the wheels), with a ``<ros2_control>`` block on request
  ([`ros2_control_block`][identification.export.ros2_control_block]);
  [`export_controller_yaml`][identification.export.export_controller_yaml] the ros2_controllers
  ``mecanum_drive_controller`` parameters; [`export_sdf`][identification.export.export_sdf] an
  SDF model with gz-sim's ``MecanumDrive`` system
  ([`mecanum_drive_block`][identification.export.mecanum_drive_block]).
* [`simulate_mujoco`][identification.export.simulate_mujoco] and
  [`mujoco_log`][identification.export.mujoco_log]: the independent test plant, a robot
  simulated in MuJoCo and written as an MCAP log that ``identify`` reads.

``mujoco`` is an optional dependency (the ``sim`` extra), imported only by the functions that
run MuJoCo. The CLI is ``mecanum-jax export``.

Examples:
    ```python
    import mecanum_jax as mj
    from identification.export import export_mjcf, robot_from

    robot = robot_from(fit="fit.json", mass=3.6, torque=0.5)
    export_mjcf(robot, "robot.xml")
    ```
"""

from mecanum_jax.internal import lazy_attach as _attach

TYPE_CHECKING = False
if TYPE_CHECKING:
    from ._mjcf import export_mjcf as export_mjcf
    from ._mjcf import joint_names as joint_names
    from ._mjcf import load_mjcf as load_mjcf
    from ._mjcf import mjcf_text as mjcf_text
    from ._mjcf import roller_layout as roller_layout
    from ._mjcf import settle_sink as settle_sink
    from ._mjcf import wheel_bodies as wheel_bodies
    from ._plant import mujoco_log as mujoco_log
    from ._plant import simulate_mujoco as simulate_mujoco
    from ._robot import SOURCES as SOURCES
    from ._robot import Quantity as Quantity
    from ._robot import RobotDescription as RobotDescription
    from ._robot import robot_from as robot_from
    from ._ros2 import controller_yaml_text as controller_yaml_text
    from ._ros2 import covariance_diagonals as covariance_diagonals
    from ._ros2 import export_controller_yaml as export_controller_yaml
    from ._ros2 import motion_limits as motion_limits
    from ._sdf import export_sdf as export_sdf
    from ._sdf import mecanum_drive_block as mecanum_drive_block
    from ._sdf import sdf_text as sdf_text
    from ._tracking import WheelPD as WheelPD
    from ._urdf import export_urdf as export_urdf
    from ._urdf import ros2_control_block as ros2_control_block
    from ._urdf import urdf_text as urdf_text

del TYPE_CHECKING

_LAZY = {
    "export_mjcf": "_mjcf",
    "joint_names": "_mjcf",
    "load_mjcf": "_mjcf",
    "mjcf_text": "_mjcf",
    "roller_layout": "_mjcf",
    "settle_sink": "_mjcf",
    "wheel_bodies": "_mjcf",
    "mujoco_log": "_plant",
    "simulate_mujoco": "_plant",
    "SOURCES": "_robot",
    "Quantity": "_robot",
    "RobotDescription": "_robot",
    "robot_from": "_robot",
    "controller_yaml_text": "_ros2",
    "covariance_diagonals": "_ros2",
    "export_controller_yaml": "_ros2",
    "motion_limits": "_ros2",
    "export_sdf": "_sdf",
    "WheelPD": "_tracking",
    "mecanum_drive_block": "_sdf",
    "sdf_text": "_sdf",
    "export_urdf": "_urdf",
    "ros2_control_block": "_urdf",
    "urdf_text": "_urdf",
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY)
__all__ = [
    "Quantity",
    "RobotDescription",
    "SOURCES",
    "WheelPD",
    "controller_yaml_text",
    "covariance_diagonals",
    "export_controller_yaml",
    "export_mjcf",
    "export_sdf",
    "export_urdf",
    "joint_names",
    "load_mjcf",
    "mecanum_drive_block",
    "mjcf_text",
    "motion_limits",
    "mujoco_log",
    "robot_from",
    "roller_layout",
    "ros2_control_block",
    "sdf_text",
    "settle_sink",
    "simulate_mujoco",
    "urdf_text",
    "wheel_bodies",
]
