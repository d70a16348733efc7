# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The distributor's feed-forward inputs: ``reference`` (p_ref, v_ref of the trajectory node)
and ``wrench_feedforward`` (W_ff of the kinematics node), stamped, each kept in a
:class:`redelta_nodes.stamp_buffer.StampBuffer` until the state of their time comes.

They come in bursts (lockstep: up to ``lookahead`` steps on each /clock; real time:
``publish_period_steps`` of the trajectory), so the callback of one sample also takes what
waits behind it in both readers (``feedforward_batches``, at most BACKLOG_LIMIT per topic),
and in lockstep then commands the state that waited for them: the steps of a burst run back
to back rather than one executor dispatch per sample and step.
"""

import time

from .conversions import MessageError, stamp_problem

NS = 1_000_000_000
# samples taken per feed-forward topic in one catch-up, past the sample that woke it: a
# lockstep burst is lookahead + 1 samples (51 by default); a flood waits for later dispatches
BACKLOG_LIMIT = 200


class FeedforwardInputs:
    """Mixin of :class:`redelta_nodes.distributor_node.DistributorNode`: the callbacks of its
    ``reference`` and ``wrench_feedforward`` subscriptions.  The node provides
    ``reference_input`` / ``wrench_input`` (the wire decoders), ``references`` /
    ``wrenches`` (StampBuffers), ``reference_sub`` / ``wrench_sub``, ``drops``, ``params``,
    ``lockstep``, ``pending_state`` and ``_try(ns)`` (command a lockstep step once its inputs
    are in).
    """

    def _real_time_input(self, topic, ns):
        """Whether a real-time reference or feedforward stamped ``ns`` can be taken: not older
        than reference_timeout, not more than max_lead ahead (they come ahead of their time).
        """
        reason = stamp_problem(ns, time.time_ns(), None,
                               int(self.params['reference_timeout'] * NS),
                               int(self.params['max_lead'] * NS), 'reference_timeout',
                               'max_lead')
        if reason is not None:
            self.drops.drop(topic, reason)
        return reason is None

    def _on_reference(self, data):
        self._store_reference(data)
        self._catch_up()

    def _on_wrench(self, data):
        self._store_wrench(data)
        self._catch_up()

    def _store_reference(self, data):
        try:
            ns, p, v, _ = self.reference_input.read(data)
        except MessageError as exc:
            self.drops.drop('reference', str(exc))
            return
        if not self.lockstep and not self._real_time_input('reference', ns):
            return
        reason = self.references.put(ns, (p, v))
        if reason is not None:
            self.drops.drop('reference', reason)

    def _store_wrench(self, data):
        try:
            ns, wrench = self.wrench_input.read(data)
        except MessageError as exc:
            self.drops.drop('wrench_feedforward', str(exc))
            return
        if not self.lockstep and not self._real_time_input('wrench_feedforward', ns):
            return
        reason = self.wrenches.put(ns, wrench)
        if reason is not None:
            self.drops.drop('wrench_feedforward', reason)

    def _catch_up(self):
        """Take the references and feedforwards that wait behind the sample just taken too
        (``feedforward_batches``), then, in lockstep, command the pending state if its inputs
        are in.  They come in bursts (lockstep: up to ``lookahead`` steps on each /clock; real
        time: ``publish_period_steps`` of the trajectory): the steps of a burst then run back
        to back in this process rather than one executor dispatch per sample and step.
        """
        if self.params['feedforward_batches']:
            self.take_backlog(self.reference_sub, self._store_reference, BACKLOG_LIMIT)
            self.take_backlog(self.wrench_sub, self._store_wrench, BACKLOG_LIMIT)
        if self.lockstep and self.pending_state is not None:
            self._try(self.pending_state[0])
