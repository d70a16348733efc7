# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Intra-process delivery between the nodes of one process (the role of rclcpp's
``use_intra_process_comms`` in a component container, for rclpy nodes).

A node marks the publishers and subscriptions of its per-step path ``intra_process=True``
(:meth:`redelta_nodes.node_base.ControlNode.create_publisher` / ``create_subscription``): the
plant's joint_states and the distributor's joint_command, each read by the other, and the
trajectory's reference, read by the kinematics node in lockstep.  Alone in a process nothing
changes.  When :func:`connect` is called on the nodes of one process
(``container --intra-process``), each such subscription whose topic (fully qualified name) and
type a publisher of another node of the process has is fed by that publisher directly:

- the publisher still publishes every sample over DDS (recorders, monitors and other
  processes see the same topic as before), and also posts the same serialized bytes to the
  process's :data:`BUS`;
- the subscription's DDS reader is destroyed, so the reader gets each sample once, and only
  from the node it is wired to: a writer elsewhere on the domain no longer reaches it
  (``PublisherWatch`` still reports a second writer of the topic);
- the publisher's ``get_subscription_count()`` counts the wired readers too, so the plant's
  ``wait_for_subscribers`` and the distributor's readiness mean what they meant.

The bus runs what was posted after the callback that posted it has returned, in the order
posted (:func:`redelta_nodes.common.spin` drains it between executor callbacks): a callback
never runs inside another's publish, and in lockstep a chain of steps runs back to back,
without a DDS hop, while each step's inputs are there.  The callbacks get exactly the bytes
a DDS reader would have taken, so what they compute is the same bit for bit
(tests/integration/test_layouts.py).
"""

from collections import deque


class IntraProcessBus:
    """Samples posted for wired subscriptions, run oldest first by :meth:`drain`."""

    def __init__(self):
        self._queue = deque()
        self._draining = False

    @property
    def pending(self):
        """Whether samples wait for :meth:`drain`."""
        return bool(self._queue)

    def post(self, callback, data):
        """Queue ``callback(data)`` for the next :meth:`drain`."""
        self._queue.append((callback, data))

    def drain(self):
        """Run every queued callback, those they post included; returns how many ran.  A call
        from inside a drained callback returns 0 at once (the outer drain goes on).
        """
        if self._draining:
            return 0
        self._draining = True
        ran = 0
        try:
            queue = self._queue
            while queue:
                callback, data = queue.popleft()
                ran += 1
                callback(data)      # guarded by its node: an input never escapes
        finally:
            self._draining = False
        return ran


# One per process: the nodes of a process share one executor, which drains it.
BUS = IntraProcessBus()


class LoopPublisher:
    """An rclpy publisher of serialized samples that also posts each one to the subscriptions
    :func:`connect` wired to it.  Anything else is the rclpy publisher's.
    """

    def __init__(self, publisher, bus=BUS):
        self.publisher = publisher
        self.msg_type = publisher.msg_type
        self.topic_name = publisher.topic_name
        self.bus = bus
        self.wired = []         # guarded callbacks of the wired subscriptions

    def publish(self, data):
        """Publish ``data`` (bytes) over DDS and post it to every wired subscription."""
        self.publisher.publish(data)
        for callback in self.wired:
            self.bus.post(callback, data)

    def get_subscription_count(self):
        """DDS readers matched, plus the wired subscriptions."""
        return self.publisher.get_subscription_count() + len(self.wired)

    def __getattr__(self, name):
        return getattr(self.publisher, name)


def connect(nodes):
    """Wire every intra-process subscription of ``nodes`` (ControlNodes) to the first
    intra-process publisher of another of ``nodes`` with the same topic and type, and destroy
    its DDS reader.  Returns [(topic, publishing node, subscribing node)].
    """
    publishers = {}
    for node in nodes:
        for publisher in node.loop_publishers:
            publishers.setdefault((publisher.topic_name, publisher.msg_type), []).append(
                (node, publisher))
    wired = []
    for subscribing in nodes:
        for endpoint in list(subscribing.loop_subscriptions):
            subscription, callback = endpoint
            candidates = publishers.get((subscription.topic_name, subscription.msg_type), ())
            found = next(((node, publisher) for node, publisher in candidates
                          if node is not subscribing), None)
            if found is None:
                continue
            publishing, publisher = found
            publisher.wired.append(callback)
            subscribing.loop_subscriptions.remove(endpoint)
            subscribing.destroy_subscription(subscription)
            wired.append((publisher.topic_name, publishing.get_name(), subscribing.get_name()))
    return wired
