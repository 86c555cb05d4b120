"""identification.calibration: calibrate a robot's kinematics against a ground-truth pose.

``calibrate(logs, nominal=...) -> CalibrationResult`` fits the rolling radius ``k = R + r``,
the half-track sum ``s = s_x + s_y``, encoder scales, the capture body's lever arm and heading
offset and the time offsets by dead reckoning with the forward kinematics (2.16)-(2.18) of
[HR2017] over short windows. ``calibration_log`` makes a synthetic log set up like a real one.
The names are re-exported by [`identification`][identification].
"""

from ._fit import calibrate as calibrate
from ._result import CalibrationResult as CalibrationResult
from ._synthetic import calibration_log as calibration_log
