"""distributor node: task-space feedback plus feedforward, then the redundancy-resolving QP.

Inputs: ``joint_states`` (measured q, qdot and the effort the plant applied), ``reference``
(the platform p_ref, v_ref of the trajectory node; taken directly rather than through FK of
joint_reference, which would cost a second FK per step for the same numbers) and
``wrench_feedforward`` (W_ff of the kinematics node).  For each step:

    p = FK(q), v from qdot = J v (least squares, warm-started Gauss-Newton FK)
    W = W_ff + M(p) (kp (p_ref - p) + kd (v_ref - v))       N, base frame
    tau = TorqueDistributor.solve(p, W)                        N m -> ``joint_command`` (effort)

One wrench, split by the distributor: the arms never fight each other in joint space.
Lockstep: the command for step k is computed once the state, joint reference and
feedforward stamped t_k have all arrived (so runs are deterministic).  Real time: computed
when the reference of a stamp is complete, with the newest measured state.

Failed actuators: the applied effort reported by the plant is compared with the previous
command (:class:`redelta_core.control.ActuatorFailureDetector`); a flagged actuator is
disabled (latched) and the load redistributed over the other arms.  Setting the
``disabled_actuators`` parameter replaces the disabled set and clears detected failures.
Status on /diagnostics: QP status, solve time p50/p99, saturation, disabled actuators, copper
loss.
"""

import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from redelta_core.control import ActuatorFailureDetector, StateEstimator, TaskSpaceController
from redelta_core.distribution import DistributionStatus, TorqueDistributor

from . import qos
from .common import (ERROR, OK, STEADY, WARN, Diagnostics, DropCounter, ThrottledLog,
                     executor_spec, run_node)
from .conversions import JointStateReader, MessageError, read_reference, read_wrench, stamp_ns
from .parameters import ParameterSet, Spec, StartupError, load_robot_parameter, one_of

WINDOW = 20000   # solve times kept for the percentiles


def parameter_specs():
    return [
        Spec('robot', '', "the controller's robot YAML (path or topology name)",
             read_only=True),
        Spec('payload_mass', 0.0, 'payload the controller assumes, kg', (0.0, 100.0),
             read_only=True),
        Spec('lockstep', True, 'wait for state, joint reference and feedforward of the same '
             'stamp (true) or use the newest state (false)', read_only=True),
        Spec('kp', 15000.0, 'task-space stiffness gain, 1/s^2 (scaled by M(p))',
             (0.0, 1.0e6)),
        Spec('kd', 250.0, 'task-space damping gain, 1/s (scaled by M(p))', (0.0, 1.0e4)),
        Spec('method', 'qp', "torque distribution: 'qp' or 'pinv'",
             check=one_of('qp', 'pinv')),
        Spec('weighting', 'energy', "QP weighting: 'energy' (R/k^2) or 'capacity' "
             "(1/tau_max^2)", check=one_of('energy', 'capacity')),
        Spec('disabled_actuators', None, 'actuator indices (0-based) forced to zero torque; '
             'setting it clears detected failures', kind='int_array'),
        Spec('failure_detection', True, 'detect failed actuators from the applied effort'),
        Spec('failure_samples', 10, 'consecutive mismatching samples that flag a failure',
             (1, 10000)),
        Spec('failure_tolerance', 0.5, 'mismatch threshold, fraction of |commanded torque|',
             (0.01, 10.0)),
        Spec('failure_min_effort', 1.0, 'commands below this |torque| (N m) say nothing about '
             'a failure', (0.001, 1000.0)),
        Spec('wait_for_subscribers', 0, 'lockstep: publish no joint_command before it has this '
             'many subscribers (e.g. 2: the plant and a recorder; the plant re-sends its state '
             'meanwhile), so a recorder loses no command to discovery', (0, 100),
             read_only=True),
        executor_spec(),
    ]


class DistributorNode(Node):
    def __init__(self):
        super().__init__('distributor', namespace='delta')
        self.params = ParameterSet(self, parameter_specs(), self._on_change)
        prm = self.params
        self.robot = load_robot_parameter(prm['robot'], prm['payload_mass'])
        n = self.robot.n
        bad = [i for i in prm['disabled_actuators'] if not 0 <= i < n]
        if bad:
            raise StartupError(f"parameter 'disabled_actuators': indices {bad} outside "
                               f'0..{n - 1}')
        try:
            self.distributor = TorqueDistributor(self.robot, method=prm['method'],
                                                 weighting=prm['weighting'],
                                                 disabled=tuple(prm['disabled_actuators']))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.state_estimator = StateEstimator(self.robot)
        self.controller = TaskSpaceController(self.robot, prm['kp'], prm['kd'])
        # Real time: the applied effort may belong to an older command or to the plant's safe
        # stop; a sample where more than n - 3 actuators disagree at once is no evidence.
        self.detector = ActuatorFailureDetector(
            n, prm['failure_samples'], prm['failure_tolerance'], prm['failure_min_effort'],
            max_simultaneous=None if prm['lockstep'] else max(1, n - 3))
        self.manual_disabled = set(prm['disabled_actuators'])
        self.lockstep = prm['lockstep']
        self.diagnostics = Diagnostics(self, self.robot.name)
        self.drops = DropCounter(self, self.diagnostics)
        self.log = ThrottledLog(self.get_logger())
        self.state_reader = JointStateReader(self.robot.joint_names,
                                             ('position', 'velocity', 'effort'))
        self.states, self.references, self.wrenches = {}, {}, {}
        self.latest_state = None
        self.last_command = None        # (stamp ns, tau)
        self.command = JointState(name=list(self.robot.joint_names))
        self.pub = self.create_publisher(JointState, 'joint_command', qos.control(self.lockstep))
        self.subscribers_ready = False
        self.create_subscription(JointState, 'joint_states', self._on_state,
                                 qos.control(self.lockstep))
        self.create_subscription(MultiDOFJointTrajectory, 'reference', self._on_reference,
                                 qos.stream(self.lockstep))
        self.create_subscription(WrenchStamped, 'wrench_feedforward', self._on_wrench,
                                 qos.stream(self.lockstep))
        self.solve_times = np.zeros(WINDOW)
        self.compute_times = np.zeros(WINDOW)
        self.steps = 0
        self.status_counts = {s.value: 0 for s in DistributionStatus}
        self.last_result = None
        self.copper_energy = 0.0
        self.last_stamp = None
        self.events = []
        self.create_timer(0.5, self._report, clock=STEADY)

    # ------------------------------------------------------------------ parameters
    def _on_change(self, changes, values):
        n = self.robot.n
        if 'disabled_actuators' in changes:
            bad = [i for i in values['disabled_actuators'] if not 0 <= i < n]
            if bad:
                return f'disabled_actuators: indices {bad} outside 0..{n - 1}'
            if n - len(set(values['disabled_actuators'])) < 3:
                return (f'disabled_actuators: {values["disabled_actuators"]} leaves fewer '
                        f'than 3 working arms')
        if 'method' in changes:
            self.distributor.set_method(values['method'])
        if 'weighting' in changes:
            self.distributor.set_weighting(values['weighting'])
        if 'kp' in changes or 'kd' in changes:
            self.controller.set_gains(values['kp'], values['kd'])
        if {'failure_samples', 'failure_tolerance', 'failure_min_effort'} & changes.keys():
            det = self.detector
            det.samples, det.tolerance = values['failure_samples'], values['failure_tolerance']
            det.min_effort = values['failure_min_effort']
        if 'disabled_actuators' in changes:
            self.manual_disabled = set(values['disabled_actuators'])
            self.detector.reset()
            self.distributor.set_disabled(sorted(self.manual_disabled))
            self.events.append(f'disabled set to {sorted(self.manual_disabled)}')
        return None

    def disabled(self):
        return sorted(self.manual_disabled | set(np.flatnonzero(self.detector.failed).tolist()))

    # ------------------------------------------------------------------ inputs
    def _on_state(self, msg):
        try:
            q, qd, effort = self.state_reader.read(msg)
        except MessageError as exc:
            self.drops.drop('joint_states', str(exc))
            return
        ns = stamp_ns(msg.header.stamp)
        if self.last_command is not None and ns == self.last_command[0]:
            if self._subscribers_ready():
                self.pub.publish(self.command)  # the plant re-sent this step: answer again
            return
        if self.last_stamp is not None and ns <= self.last_stamp and self.lockstep:
            return                              # an old step
        if self.latest_state is not None and ns == self.latest_state[0]:
            return                              # a re-sent state still waiting for its inputs
        self._check_failures(effort)
        self.latest_state = (ns, q, qd)
        if self.lockstep:
            self.states[ns] = (q, qd)
            self._try(ns)

    def _on_reference(self, msg):
        try:
            p, v, _ = read_reference(msg)
        except MessageError as exc:
            self.drops.drop('reference', str(exc))
            return
        ns = stamp_ns(msg.header.stamp)
        self.references[ns] = (p, v)
        self._try(ns)

    def _on_wrench(self, msg):
        try:
            wrench = read_wrench(msg)
        except MessageError as exc:
            self.drops.drop('wrench_feedforward', str(exc))
            return
        ns = stamp_ns(msg.header.stamp)
        self.wrenches[ns] = wrench
        self._try(ns)

    def _check_failures(self, effort):
        if self.last_command is None or not self.params['failure_detection']:
            return
        new = self.detector.update(self.last_command[1], effort)
        if new.size:
            disabled = self.disabled()
            if self.robot.n - len(disabled) < 3:
                self.get_logger().error(f'actuators {new.tolist()} failed: fewer than 3 working '
                                        'arms left, cannot redistribute')
            self.distributor.set_disabled(disabled)
            text = (f'actuator(s) {new.tolist()} failed (applied '
                    f'{np.round(effort[new], 3).tolist()} N m vs commanded '
                    f'{np.round(self.last_command[1][new], 3).tolist()} N m): redistributing '
                    f'over the others; disabled {disabled}')
            self.events.append(text)
            self.get_logger().error(text)
            self.diagnostics.publish(WARN, text, self._values(), force=True)

    # ------------------------------------------------------------------ control
    def _try(self, ns):
        if ns not in self.references or ns not in self.wrenches:
            return
        if self.lockstep:
            if ns not in self.states:
                return
            q, qd = self.states.pop(ns)
        else:
            if self.latest_state is None:
                return
            _, q, qd = self.latest_state
        p_ref, v_ref = self.references.pop(ns)
        w_ff = self.wrenches.pop(ns)
        self._compute(ns, q, qd, p_ref, v_ref, w_ff)
        # forget everything older than this step (lost or superseded samples)
        for buf in (self.states, self.references, self.wrenches):
            if len(buf) > 0 and min(buf) < ns:
                for key in [k for k in buf if k < ns]:
                    del buf[key]

    def _compute(self, ns, q, qd, p_ref, v_ref, w_ff):
        started = time.perf_counter()
        try:
            state = self.state_estimator.estimate(q, qd)
            wrench = self.controller.wrench(state, p_ref, v_ref, w_ff)
        except (ValueError, np.linalg.LinAlgError) as exc:
            # unreachable estimate (an inconsistent measurement): hold with the feedforward
            self.drops.drop('joint_states', f'state estimate failed: {exc}')
            return
        result = self.distributor.solve(state.position, wrench, state.jacobian)
        tau = result.tau
        self.last_result = result
        self.solve_times[self.steps % WINDOW] = result.solve_time
        self.steps += 1
        self.status_counts[result.status.value] += 1
        dt = 0.0 if self.last_stamp is None else (ns - self.last_stamp) * 1e-9
        self.copper_energy += result.copper_loss * dt
        self.last_stamp = ns
        cmd = self.command
        cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        cmd.effort = tau.tolist()
        if self._subscribers_ready():
            self.pub.publish(cmd)
        self.last_command = (ns, tau)
        self.compute_times[(self.steps - 1) % WINDOW] = time.perf_counter() - started
        if result.status in (DistributionStatus.INFEASIBLE, DistributionStatus.INVALID_INPUT):
            self.log('distribution', f'distribution {result.status.value}: {result.message}')

    def _subscribers_ready(self):
        """Whether joint_command has its ``wait_for_subscribers`` readers (checked until it
        first has them: later departures do not stop the loop)."""
        if not self.subscribers_ready:
            self.subscribers_ready = (not self.lockstep or self.pub.get_subscription_count()
                                      >= self.params['wait_for_subscribers'])
        return self.subscribers_ready

    # ------------------------------------------------------------------ status
    def _values(self):
        k = min(self.steps, WINDOW)
        times = self.solve_times[:k] * 1e6
        res = self.last_result
        values = {
            'method': self.params['method'], 'weighting': self.params['weighting'],
            'steps': self.steps,
            'status': res.status.value if res else 'none',
            'message': res.message if res else '',
            'solve_time_p50_us': f'{np.percentile(times, 50):.1f}' if k else 'nan',
            'solve_time_p99_us': f'{np.percentile(times, 99):.1f}' if k else 'nan',
            'compute_time_p50_us': f'{np.percentile(self.compute_times[:k], 50) * 1e6:.1f}'
            if k else 'nan',
            'saturated_steps': self.status_counts['saturated'],
            'infeasible_steps': self.status_counts['infeasible'],
            'invalid_input_steps': self.status_counts['invalid_input'],
            'disabled_actuators': self.disabled(),
            'detected_failures': np.flatnonzero(self.detector.failed).tolist(),
            'copper_loss_w': f'{res.copper_loss:.4f}' if res else 'nan',
            'copper_energy_j': f'{self.copper_energy:.6f}',
            'last_event': self.events[-1] if self.events else '',
        }
        values.update(self.drops.values())
        return values

    def _report(self):
        values = self._values()
        res = self.last_result
        if self.detector.failed.any():
            level, text = WARN, f'failed actuators {values["detected_failures"]} disabled'
        elif res is not None and res.status != DistributionStatus.OK:
            level = ERROR if res.status == DistributionStatus.INFEASIBLE else WARN
            text = f'{res.status.value}: {res.message}'
        elif self.drops.counts:
            level, text = WARN, self.drops.last_reason
        else:
            level, text = OK, 'running'
        self.diagnostics.publish(level, text, values, force=True)


def main(args=None):
    return run_node(DistributorNode, args, 'distributor')


if __name__ == '__main__':
    raise SystemExit(main())
