# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The plant's real-time mode (``lockstep: false``): the wall-clock ticks that step the
simulation, the commands it takes between them, and what it measures of the loop.

Each tick integrates every step that is due with the command that is fresh, or with the safe
stop's torque when none is (:class:`redelta_core.simulation.SafeStop`), then publishes the
state.  A command stamped with a state's stamp answers that state: the time from the state's
publish to the command's arrival is the state-to-command latency (``command_latency_*``),
and whether it came before the next tick is ``answered_before_next_step_fraction``.
"""

import time

from .common import WARN
from .conversions import stamp_problem

NS = 1_000_000_000
MAX_CATCH_UP = 20       # steps a late tick may integrate
PUBLISHED_KEPT = 64     # publish times kept to match the commands that answer them


class RealTimeTicks:
    """Mixin of :class:`redelta_nodes.plant_node.PlantNode` for real time.  The node provides
    the simulator ``sim``, ``safe`` (SafeStop), ``params``, ``dt_ns``, ``rt_origin`` (system
    clock ns of simulated time 0, set by the first tick), ``published_at`` (PUBLISHED_KEPT
    entries of (stamp ns, time.time_ns() of its publish)), the counters and windows it
    updates, and ``_step`` / ``_publish_state`` / ``_values``.
    """

    def _on_real_time_command(self, ns, tau, unstamped):
        """Take the command ``tau`` (n,) N m stamped ``ns`` (``unstamped``: ros2_control's,
        which holds as the newest, fresh by its arrival) if its stamp is fresh, and count the
        latency of the state it answers.
        """
        now = time.time_ns()
        if unstamped:
            # as an effort controller: the newest command holds; fresh by its arrival
            ns = None if self.rt_origin is None else self.rt_origin + \
                self.sim.steps * self.dt_ns
        else:
            reason = stamp_problem(ns, now, self.newest_command_ns,
                                   int(self.params['command_timeout'] * NS),
                                   int(self.params['stamp_tolerance'] * NS))
            if reason is not None:
                self.rejected_commands += 1
                self.drops.drop(self.command_topic, reason)
                return
        stamp, published = self.published_at[
            ((ns - self.rt_origin) // self.dt_ns) % PUBLISHED_KEPT] \
            if ns is not None and self.rt_origin is not None else (None, 0)
        if stamp == ns and ns != self.newest_command_ns:
            latency = (now - published) * 1e-9
            self.latencies.add(latency)
            self.latency_max = max(self.latency_max, latency)
        self.newest_command_ns = ns
        self.safe.accept(tau, time.monotonic())

    def _on_tick(self):
        """Real time: the simulated time follows the wall clock.  A late tick integrates
        every step that is due (the same command, zero-order hold), so physics never slows
        down with a loaded machine; beyond MAX_CATCH_UP steps the simulation slips instead
        (counted in ``time_slips``).
        """
        now_ns = time.time_ns()
        if self.rt_origin is None:
            self.rt_origin = now_ns - self.sim.steps * self.dt_ns
        due = (now_ns - self.rt_origin) // self.dt_ns - self.sim.steps
        if due <= 0:
            return
        # how late this tick is for the first step it integrates, and whether the state
        # published last got its command before now
        self.tick_lateness.add(
            (now_ns - self.rt_origin - (self.sim.steps + 1) * self.dt_ns) * 1e-9)
        if self.sim.steps and self.published_at[self.sim.steps % PUBLISHED_KEPT][0] is not None:
            if self.newest_command_ns == self.rt_origin + self.sim.steps * self.dt_ns:
                self.answered_states += 1
            else:
                self.unanswered_states += 1
        if due > 1:
            self.missed_deadlines += 1
        if due > MAX_CATCH_UP:
            self.time_slips += 1
            self.log('slip', f'{due} steps due at once (more than {MAX_CATCH_UP}): the '
                     'simulation slips behind the wall clock', 'error')
            self.rt_origin = now_ns - (self.sim.steps + 1) * self.dt_ns
            due = 1
        safe = self.safe
        tau, event = safe.select(time.monotonic(), self.sim.position, self.sim.velocity,
                                 self.sim.failed)
        if event == 'engaged':
            why = 'no command yet' if safe.received is None else (
                f'newest command {safe.last_age * 1e3:.1f} ms old (timeout '
                f'{safe.timeout * 1e3:g} ms), {safe.last_ticks} ticks after the last fresh one')
            self.get_logger().warning(f'safe stop engaged: {why}')
            self.diagnostics.publish(WARN, f'safe stop: {why}', self._values(), force=True)
        elif event == 'released':
            self.get_logger().info('commands fresh again: leaving the safe stop')
        wall = time.perf_counter()
        cpu = time.thread_time()
        if self.first_wall is None:
            self.first_wall, self.first_step = wall, self.sim.steps
        for _ in range(due):
            self._step(tau)
        self._publish_state()
        self.last_step_wall = time.perf_counter()
        self.step_cpu_times.add(time.thread_time() - cpu)
