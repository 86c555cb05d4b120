"""Writing logs: trajectories as MCAP, excitation plans, and simulated runs.

* ``_writer``: ``write_log``, ``WriteOptions``, ``batch_paths``.
* ``_sensor``: ``Sensor``, the sensor realism of simulated logs.
* ``_simulate``: ``simulate_log`` (excite, integrate, write).
* ``_plan``: ``write_plan`` (``/cmd_vel`` to play, the expected motion).
"""
