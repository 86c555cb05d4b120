"""MCAP robot logs: write simulated runs as ROS 2 / Foxglove logs, read real and simulated ones.

This is the only public module that uses ``mcap`` (``import mecanum_jax`` does not import it,
and even this module imports it lazily). Its names load their modules on first use
(``mecanum_jax/_lazy.py``), so ``mecanum-jax --help`` reads ``ReadOptions`` without NumPy and
``log-info`` reads a log with NumPy alone, no JAX. Bad input raises [`LogError`][mecanum_jax.logs.LogError], a
``ValueError`` whose one-line message names the file and the problem.

Examples:
    ```python
    import jax
    jax.config.update("jax_enable_x64", True)
    from mecanum_jax.logs import ReadOptions, Sensor, read_log, simulate_log

    path, traj = simulate_log("run.mcap", excitation="multisine", duration=20.0, rate=200.0,
                              model="paper", sensor=Sensor.realistic(), seed=0)
    log = read_log("run.mcap")          # or a rosbag2 bag directory, or a ROS 1 .bag
    log.phi, log.dphi, log.tau, log.dt  # (T, 4) arrays in wheel order 1 FL, 2 FR, 3 RL, 4 RR
    log.hold, log.truth, log.geometry   # from the metadata ('zoh', {'A': ...}, {'R': ...})
    log.pose, log.rate_check            # ground-truth Poses; velocity vs positions check

    # a real robot's units: ticks of a motor encoder (N = 42, gear 5:1), motor rad/min
    opts = ReadOptions(effort="absent", position_unit="ticks", counts_per_rev=42,
                       gear_ratio=5, velocity_unit="rad/min", pose_topic="/robot/pose")
    ```

From the shell: ``mecanum-jax simulate --excitation multisine --out run.mcap`` and
``mecanum-jax log-info run.mcap``.

Writing:

* [`write_log`][mecanum_jax.logs.write_log]: a [`Trajectory`][mecanum_jax.Trajectory], or a
  batch to one file per robot (settings [`WriteOptions`][mecanum_jax.logs.WriteOptions]);
* [`simulate_log`][mecanum_jax.logs.simulate_log]: excite, integrate, write;
* [`Sensor`][mecanum_jax.logs.Sensor]: what the sensors add (the one sensor-noise model);
* [`write_plan`][mecanum_jax.logs.write_plan]: an excitation plan's ``/cmd_vel`` for
  ``ros2 bag play``, with the expected motion on ``/plan/joint_states``.

Reading:

* [`read_log`][mecanum_jax.logs.read_log], [`read_log_segments`][mecanum_jax.logs.read_log_segments]
  (split at gaps), settings [`ReadOptions`][mecanum_jax.logs.ReadOptions];
* [`Poses`][mecanum_jax.logs.Poses]: ground truth;
* [`RateCheck`][mecanum_jax.logs.RateCheck]: the velocity-vs-positions check;
* [`inspect_log`][mecanum_jax.logs.inspect_log]: what ``log-info`` prints;
* [`wheel_of`][mecanum_jax.logs.wheel_of]: joint-name recognition.
"""

from mecanum_jax.internal import lazy_attach as _attach

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing (mypy, pyright read it so)
if TYPE_CHECKING:
    from ._errors import LogError as LogError
    from ._log import Log as Log
    from ._read._consistency import RateCheck as RateCheck
    from ._read._effort import EFFORT_MISSING as EFFORT_MISSING
    from ._read._ground_truth import Poses as Poses
    from ._read._info import LogInfo as LogInfo
    from ._read._info import inspect_log as inspect_log
    from ._read._options import ReadOptions as ReadOptions
    from ._read._pipeline import read_log as read_log
    from ._read._pipeline import read_log_segments as read_log_segments
    from ._read._wheels import wheel_of as wheel_of
    from ._write._plan import CMD_TYPES as CMD_TYPES
    from ._write._plan import write_plan as write_plan
    from ._write._sensor import Sensor as Sensor
    from ._write._simulate import EXCITATIONS as EXCITATIONS
    from ._write._simulate import simulate_log as simulate_log
    from ._write._writer import DEFAULT_JOINTS as DEFAULT_JOINTS
    from ._write._writer import WriteOptions as WriteOptions
    from ._write._writer import batch_paths as batch_paths
    from ._write._writer import write_log as write_log

del TYPE_CHECKING

_LAZY = {  # public name -> its module
    "RateCheck": "_read._consistency",
    "LogError": "_errors",
    "LogInfo": "_read._info",
    "inspect_log": "_read._info",
    "wheel_of": "_read._wheels",
    "Log": "_log",
    "ReadOptions": "_read._options",
    "CMD_TYPES": "_write._plan",
    "write_plan": "_write._plan",
    "Poses": "_read._ground_truth",
    "EFFORT_MISSING": "_read._effort",
    "read_log": "_read._pipeline",
    "read_log_segments": "_read._pipeline",
    "Sensor": "_write._sensor",
    "EXCITATIONS": "_write._simulate",
    "simulate_log": "_write._simulate",
    "DEFAULT_JOINTS": "_write._writer",
    "WriteOptions": "_write._writer",
    "batch_paths": "_write._writer",
    "write_log": "_write._writer",
}

__getattr__, __dir__, _ = _attach(__name__, _LAZY)

__all__ = ["CMD_TYPES", "DEFAULT_JOINTS", "EFFORT_MISSING", "EXCITATIONS", "Log", "LogError", "LogInfo",
           "Poses", "RateCheck", "ReadOptions", "Sensor", "WriteOptions", "batch_paths",
           "inspect_log", "read_log", "read_log_segments", "simulate_log", "wheel_of",
           "write_log", "write_plan"]
