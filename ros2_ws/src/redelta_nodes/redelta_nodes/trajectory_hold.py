# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The real-time supervision of the trajectory node: the hold at the measured pose when the
platform does not follow its reference (``following_error_limit``) or joint_states stop
(``state_timeout``), the latch of the hold position, and the end of a hold (a controller
commanding with every reader of reference there, a goal, the ``resume`` service).

A mixin of :class:`redelta_nodes.trajectory_node.TrajectoryNode`, whose state it uses: the
plan and its origin, ``hold`` (None or {reason, position, stale, since, task}), the latest
state, the references published ahead.
"""

import numpy as np

from redelta_core.motion.trajectory import TrajectoryError

from .common import STEADY, WARN

NS = 1_000_000_000
HOLD_SPEED = 0.005       # m/s: the hold position is latched below this platform speed ...
HOLD_LATCH_S = 0.25      # ... or after this long (a model error may keep it creeping)


class HoldSupervision:
    """Holds of a real-time trajectory node (module docstring)."""

    def _supervise(self, now_ns):
        """Real time: enter the hold when the platform does not follow or states stopped."""
        if self.latest_state is None:
            return
        stamp, q, qd, received = self.latest_state
        age = STEADY.now().nanoseconds - received
        stale = age > self.params['state_timeout'] * NS
        # ticks since the last one whose newest state was fresh: 1 when a stale hold engages
        # on the first tick after the timeout (as the plant's safe stop counts its ticks)
        self.stale_ticks = self.stale_ticks + 1 if stale else 0
        if self.hold is not None:
            self._update_hold(stale, q, qd)
            return
        limit = self.params['following_error_limit']
        if not limit:
            return
        if stale:
            self.last_stale_hold = (age / NS, self.stale_ticks, STEADY.now().nanoseconds)
            self._enter_hold(f'no joint_states for more than {self.params["state_timeout"]} s')
            return
        if stamp == self.checked_stamp:
            return
        self.checked_stamp = stamp
        p = self.estimator.forward_kinematics(q)
        if self._no_pose(p):
            return
        self.measured = p
        plan_time = (stamp - self.origin_ns) / NS
        reference, _, _ = self.plan.sample(plan_time)
        error = float(np.linalg.norm(reference - p))
        if error > limit:
            self._enter_hold(f'following error {error * 1e3:.2f} mm > '
                             f'{limit * 1e3:g} mm', plan_time=plan_time)

    def _enter_hold(self, reason, fault=True, plan_time=None):
        """Hold at the measured pose; ``fault``: the motion was interrupted (counted, warned;
        a goal or the resume service goes on), else the start waiting for a controller.
        ``plan_time``: where in the plan the platform was (default: now), which the resume
        service goes on from.
        """
        now = self.get_clock().now().nanoseconds
        if plan_time is None:
            plan_time = 0.0 if self.origin_ns is None else (now - self.origin_ns) / NS
        self.hold = {'reason': reason, 'position': None, 'stale': True,
                     'since': STEADY.now().nanoseconds,
                     'task': self.plan.task_position(plan_time)}
        if fault:
            self.holds += 1
            text = (f'holding at the measured pose: {reason}; a goal or the resume service '
                    'goes on')
            if self.hold['task'] is not None:
                text += ' from cycle {} waypoint {}'.format(*self.hold['task'])
            self.get_logger().warning(text)
        else:
            text = f'holding at the measured pose: {reason}'
            self.get_logger().info(text)
        for stamp in self.ahead:        # the references already out for the coming times
            if stamp >= now:
                self._publish_hold(stamp)
        self.diagnostics.publish(WARN, text, self._values(), force=True)
        if fault:
            self._abort_goal(f'fault hold: {reason}')
        self._publish_state()

    def _update_hold(self, stale, q, qd):
        """Follow the measured platform until it is slow, then keep that position; a state
        stream that comes back after a gap (a restarted plant) is followed anew.
        """
        hold = self.hold
        if stale:
            hold['stale'] = True
            return
        now = STEADY.now().nanoseconds
        if hold['stale']:
            hold['stale'] = False
            hold['position'] = None
            hold['since'] = now
        if hold['position'] is None:
            try:
                state = self.estimator.estimate(q, qd)
            except (ValueError, np.linalg.LinAlgError):
                return
            if self._no_pose(state.position):
                return
            self.measured = state.position
            if (float(np.linalg.norm(state.velocity)) < HOLD_SPEED
                    or now - hold['since'] >= HOLD_LATCH_S * NS):
                hold['position'] = state.position.copy()

    def _hold_position(self):
        return self.hold['position'] if self.hold['position'] is not None else self.measured

    def _leave_hold(self, plan, now_ns, what):
        """Play ``plan`` from where the hold references already published end."""
        self.plan = plan
        self.origin_ns = now_ns + self.lookahead * self.dt_ns
        self.checked_stamp = None
        self.hold = None
        self.finished_reported = False
        self.get_logger().info(f'hold ended: {what}')
        self._publish_state()

    def _readers_ready(self):
        """Whether reference has its ``wait_for_subscribers`` readers; says once what the
        start waits for while it does not.
        """
        readers = self.pub.get_subscription_count()
        wanted = self.params['wait_for_subscribers']
        if readers >= wanted:
            return True
        if not self.waiting_for_readers:
            self.waiting_for_readers = True
            self.get_logger().info(f'a controller commands; the plan starts once reference has '
                                   f'{wanted} subscribers (now {readers})')
        return False

    def _on_resume(self, request, response):
        if self.hold is None:
            response.success, response.message = False, 'not holding: nothing to resume'
            return response
        where = self.hold['task']
        if where is None:
            response.success = False
            response.message = 'the hold interrupted no task (a goal or the end): send a goal'
            return response
        cycle, waypoint = where
        if waypoint >= len(self.task.waypoints):
            cycle, waypoint = cycle + 1, 0
        try:
            plan = self._task_plan(self._hold_position(), cycle, waypoint)
        except TrajectoryError as exc:
            response.success, response.message = False, f'cannot resume: {exc}'
            return response
        self._leave_hold(plan, self.get_clock().now().nanoseconds,
                         f'resumed at cycle {cycle} waypoint {waypoint}')
        response.success = True
        response.message = f'resumed at cycle {cycle} waypoint {waypoint}'
        return response
