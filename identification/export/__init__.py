"""export: the identified robot as a model file, and the MuJoCo test plant.

* [`robot_from`][identification.export.robot_from] builds a
  [`RobotDescription`][identification.export.RobotDescription] from an ``identify --json``
  result, a ``calibrate --json`` result and the nominal robot: every number with its source
  ('fit', 'calibration', 'nominal', 'assumption') and interval, and the provenance (digests).
* [`export_mjcf`][identification.export.export_mjcf] writes it as MJCF (MuJoCo):
  platform, wheels on hinges with ``frictionloss = N f``, passive rollers at 45 degrees,
  motors; [`mjcf_text`][identification.export.mjcf_text] gives the text,
  [`load_mjcf`][identification.export.load_mjcf] loads it.
* [`simulate_mujoco`][identification.export.simulate_mujoco] and
  [`mujoco_log`][identification.export.mujoco_log]: the independent test plant, a robot
  simulated in MuJoCo and written as an MCAP log that ``identify`` reads.

``mujoco`` is an optional dependency (the ``sim`` extra), imported only by the functions that
run MuJoCo. The CLI is ``mecanum-jax export``.

Example::

    import mecanum_jax as mj
    from identification.export import export_mjcf, robot_from

    robot = robot_from(fit="fit.json", mass=3.6, torque=0.5)
    export_mjcf(robot, "robot.xml")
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
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY)
__all__ = [
    "Quantity",
    "RobotDescription",
    "SOURCES",
    "export_mjcf",
    "joint_names",
    "load_mjcf",
    "mjcf_text",
    "mujoco_log",
    "robot_from",
    "roller_layout",
    "settle_sink",
    "simulate_mujoco",
    "wheel_bodies",
]
