"""Reading a log: the options, the pipeline, and each of its stages.

* ``_options``: ``ReadOptions`` and their check (no NumPy: ``--help`` reads the fields).
* ``_pipeline``: ``read_log``, ``read_log_segments``, the stages in order.
* ``_wheels``: joint names to wheel order, joint states merged.
* ``_time``: the clock and the uniform grid.
* ``_effort``: what the effort holds and where it comes from.
* ``_units``: units, wraps and rollovers.
* ``_checks``: plausibility and signs.
* ``_consistency``: velocity against positions, the options against the metadata, the digest.
* ``_odometry``: ``Log.odom`` on the grid.
* ``_ground_truth``, ``_pose_checks``: ``Log.pose`` and its checks.
* ``_metadata``: the ``robot`` and ``simulation`` records.
* ``_info``: ``inspect_log`` (what ``log-info`` prints).
"""
