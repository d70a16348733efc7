"""redelta_nodes: rclpy adapters around redelta_core (one node per module)."""
