"""The streaming detection chain: synchronizer to diagnosis (DESIGN.md, data flow).

Every module here imports only the shared records (:mod:`rudder_fd.vehicle`,
:mod:`rudder_fd.fins`, :mod:`rudder_fd.samples`, :mod:`rudder_fd.errors`) and each other:
no rclpy, no ROS message packages, nothing of the simulator (``test/test_boundaries.py``).
"""
