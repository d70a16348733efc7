"""QoS profiles of the redelta topics (why each is chosen: docs/readme/nodes.md).

- CONTROL: joint_command, joint_states, external_wrench, /clock.  Reliable, keep-last 10,
  volatile.  Reliable because in lockstep the plant waits for the command of EVERY step (a
  lost sample would stall the loop until the plant re-sends); a small depth because only the
  newest sample matters in real time and old ones must not pile up behind a slow reader.
- STREAM: reference, joint_reference, wrench_feedforward.  Reliable, keep-last 100,
  transient-local.  In lockstep the trajectory runs up to `lookahead` steps ahead of the
  clock, so bursts of several samples are normal and none may be dropped; transient-local
  lets a node that joins late (start order is not guaranteed) still get the samples for the
  steps to come.  Subscribers must request transient-local too (a volatile one also works).
- EVENTS: goal, platform_pose, /diagnostics.  Reliable, keep-last 10, volatile.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CONTROL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
