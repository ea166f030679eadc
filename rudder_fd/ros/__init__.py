"""Everything that imports rclpy: the monitor node, replay and echo. The detection core does not import this package."""
