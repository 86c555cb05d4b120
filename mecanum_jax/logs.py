"""MCAP robot logs: write simulated runs as ROS 2 / Foxglove logs, read real and simulated ones.

``from mecanum_jax.logs import write_log, read_log``. This is the only public module that
imports ``mcap`` (``import mecanum_jax`` does not). See :func:`write_log`, :func:`read_log`,
:func:`simulate_log` and :func:`inspect_log`; bad input raises :class:`LogError`, a
``ValueError`` whose message names the file and the problem.
"""

from ._log_types import Log as Log
from ._logs_errors import LogError as LogError
from ._logs_info import LogInfo as LogInfo
from ._logs_info import inspect_log as inspect_log
from ._logs_joints import wheel_of as wheel_of
from ._logs_read import EFFORT_MISSING as EFFORT_MISSING
from ._logs_read import read_log as read_log
from ._logs_read import read_log_segments as read_log_segments
from ._logs_sensor import Sensor as Sensor
from ._logs_sim import EXCITATIONS as EXCITATIONS
from ._logs_sim import simulate_log as simulate_log
from ._logs_write import DEFAULT_JOINTS as DEFAULT_JOINTS
from ._logs_write import write_log as write_log

__all__ = ["DEFAULT_JOINTS", "EFFORT_MISSING", "EXCITATIONS", "Log", "LogError", "LogInfo",
           "Sensor", "inspect_log", "read_log", "read_log_segments", "simulate_log",
           "wheel_of", "write_log"]
