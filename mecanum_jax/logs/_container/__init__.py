"""The container: MCAP files, rosbag2 bag directories, ROS 1 bags, and ROS 2 serialisation.

* ``_records``: MCAP opcodes, the field cursor, and the records a scan returns.
* ``_mcap``: the validating MCAP scanner (``scan``).
* ``_bag``: what a path points at (a file, a split bag directory, a ROS 1 bag).
* ``_ros1``: ROS 1 bags converted to an in-memory MCAP.
* ``_cdr``: CDR message templates for writing, and the quaternion helpers.
* ``_msgdefs``: the ``ros2msg`` schema texts of the messages written.
"""
