# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""redelta_nodes: rclpy adapters around redelta_core (one node per module)."""
