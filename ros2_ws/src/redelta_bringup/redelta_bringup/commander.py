"""A small Python API that drives a running redelta chain, as nav2_simple_commander does for
Nav2: goals, waiting for arrival, the resume service, parameters and the nodes' status.

    from redelta_bringup.commander import DeltaCommander

    with DeltaCommander() as delta:                   # namespace '/delta'
        delta.wait_until_ready()
        delta.go_to([0.05, 0.0, -0.80])               # GoalRejected if out of reach
        p = delta.wait_until_arrived(tolerance=1e-3)  # platform position, m
        delta.set_parameters('distributor', disabled_actuators=[1])
        print(delta.status('distributor')['disabled_actuators'])

Everything goes over the nodes' own interfaces (docs/nodes.md): a goal is a
geometry_msgs/PointStamped on ``goal`` (frame ``base``), acceptance and arrival are read from
the trajectory's /diagnostics status (``goals_accepted``, ``goals_rejected``,
``last_rejection``, ``finished``, ``holding``), the position from ``platform_pose`` (the
simulated plant's ground truth) or, with ``robot`` given, from the forward kinematics of
``joint_states`` (a real robot).  The commander has its own ROS context, node and executor,
and spins only inside its calls, so it works from a script, a notebook or a test that runs
other rclpy nodes.  Every wait has a timeout and raises TimeoutError naming what it waited
for.
"""

import time
from typing import Dict, Optional, Sequence

import numpy as np

NS = 1_000_000_000
NODES = ('trajectory', 'kinematics', 'distributor', 'plant')


class GoalRejected(RuntimeError):
    """The trajectory node refused the goal; the message is its reason."""


class DeltaCommander:
    """A client of the chain in ``namespace``.  ``robot``: the robot YAML (path or topology
    name) whose forward kinematics turn ``joint_states`` into the platform position when no
    ``platform_pose`` comes (a real robot); ``state_topic``: where the joint states are
    (``joint_states`` in the namespace, or ``/joint_states`` over ros2_control)."""

    def __init__(self, namespace: str = '/delta', node_name: str = 'redelta_commander',
                 robot: Optional[str] = None, state_topic: str = 'joint_states'):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from redelta_nodes import qos
        self.namespace = '/' + namespace.strip('/')
        self.context = rclpy.Context()
        self.context.init()
        self.node = rclpy.create_node(node_name, namespace=self.namespace,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.RELIABLE)
        self.statuses: Dict[str, dict] = {}
        self._pose = None
        self._state = None
        self.robot = None
        if robot is not None:
            from redelta_nodes.parameters import load_robot_parameter
            self.robot = load_robot_parameter(robot)
        self._goal_pub = self.node.create_publisher(PointStamped, 'goal', qos.EVENTS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      qos.EVENTS)
        self.node.create_subscription(PoseStamped, 'platform_pose', self._on_pose, latest)
        if self.robot is not None:
            self.node.create_subscription(JointState, state_topic, self._on_state, latest)
        self._clients = {}

    # ------------------------------------------------------------------ lifetime
    def destroy(self):
        """Destroy the node and shut the commander's context down (idempotent)."""
        if self.context.ok():
            self.executor.shutdown()
            self.node.destroy_node()
            self.context.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.destroy()

    # ------------------------------------------------------------------ inputs
    def _on_diagnostics(self, msg):
        for status in msg.status:
            name = status.name.rsplit('/', 1)[-1]
            values = {kv.key: kv.value for kv in status.values}
            self.statuses[name] = {'message': status.message, 'values': values,
                                   'received': time.monotonic()}

    def _on_pose(self, msg):
        p = msg.pose.position
        self._pose = np.array([p.x, p.y, p.z])

    def _on_state(self, msg):
        self._state = msg

    def spin_until(self, predicate, timeout: float, what: str):
        """Spin until ``predicate()`` gives something other than None or False; TimeoutError
        naming ``what`` after ``timeout`` s.  Returns that value."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value is not None and value is not False:
                return value
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f'no {what} within {timeout:g} s')
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    # ------------------------------------------------------------------ status
    def status(self, node: str, timeout: float = 5.0) -> dict:
        """The newest /diagnostics values of ``node`` ('trajectory', 'distributor', 'plant',
        'kinematics', ...), as strings keyed by name (docs/nodes.md)."""
        self.spin_until(lambda: node in self.statuses or None, timeout, f'status of {node}')
        return dict(self.statuses[node]['values'])

    def wait_until_ready(self, timeout: float = 30.0, nodes: Sequence[str] = NODES):
        """Until every node of ``nodes`` has reported and the trajectory has started (it
        knows the measured pose, so it takes goals)."""
        for node in nodes:
            self.status(node, timeout)
        self.spin_until(lambda: self.statuses['trajectory']['values'].get('started')
                        == 'True' or None, timeout, 'trajectory started')

    def position(self, timeout: float = 5.0) -> np.ndarray:
        """The platform position (3,) m, base frame, from a sample that arrives after the
        call: the plant's ``platform_pose`` or, with ``robot``, the forward kinematics of the
        joint state."""
        if self.robot is not None:
            self._state = None
            msg = self.spin_until(lambda: self._state, timeout, 'joint_states')
            from redelta_nodes.conversions import JointStateReader
            (q,) = JointStateReader(self.robot.joint_names, ('position',),
                                    ignore_unknown=True).read(msg)
            return self.robot.forward_kinematics(q)
        self._pose = None
        return self.spin_until(lambda: self._pose, timeout, 'platform_pose').copy()

    # ------------------------------------------------------------------ goals
    def go_to(self, point: Sequence[float], timeout: float = 10.0):
        """Send ``point`` (3,) m, base frame, as a goal, and wait for the trajectory's
        answer: returns once it is accepted; GoalRejected with the node's reason if not."""
        from geometry_msgs.msg import PointStamped
        point = np.asarray(point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f'point: expected 3 finite numbers, got {point.tolist()}')
        before = self._goal_counts(timeout)
        msg = PointStamped()
        msg.header.frame_id = 'base'
        msg.point.x, msg.point.y, msg.point.z = map(float, point)
        self.spin_until(lambda: self._goal_pub.get_subscription_count() > 0 or None, timeout,
                        'subscriber of goal')
        self._goal_pub.publish(msg)

        def answered():
            counts = self._goal_counts(timeout)
            return counts if counts != before else None
        after = self.spin_until(answered, timeout, 'answer to the goal')
        if after[1] > before[1]:
            reason = self.statuses['trajectory']['values'].get('last_rejection', '')
            raise GoalRejected(reason or 'goal rejected')

    def _goal_counts(self, timeout):
        values = self.status('trajectory', timeout)
        return int(values['goals_accepted']), int(values['goals_rejected'])

    def wait_until_arrived(self, point: Optional[Sequence[float]] = None,
                           tolerance: float = 1e-3, timeout: float = 30.0) -> np.ndarray:
        """Until the trajectory reports its plan finished and (given ``point``) the platform
        is within ``tolerance`` m of it; returns the platform position."""
        target = None if point is None else np.asarray(point, dtype=float)

        def arrived():
            values = self.statuses.get('trajectory', {}).get('values', {})
            if values.get('finished') != 'True':
                return None
            p = self.position(timeout)
            if p is None or (target is not None and np.linalg.norm(p - target) > tolerance):
                return None
            return p
        return self.spin_until(arrived, timeout, f'arrival within {tolerance:g} m').copy()

    def resume(self, timeout: float = 10.0) -> str:
        """Call the trajectory's ``resume`` service (the task from where a hold interrupted
        it); returns its message, RuntimeError with it when the node refused."""
        from std_srvs.srv import Trigger
        response = self._call(Trigger, 'resume', Trigger.Request(), timeout)
        if not response.success:
            raise RuntimeError(f'resume refused: {response.message}')
        return response.message

    # ------------------------------------------------------------------ parameters
    def set_parameters(self, node: str, timeout: float = 10.0, **values):
        """Set parameters of ``node`` at run time, all or none (the nodes apply a request
        atomically); ValueError with the node's reasons when refused."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter
        request = SetParametersAtomically.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        result = self._call(SetParametersAtomically, f'{node}/set_parameters_atomically',
                            request, timeout).result
        if not result.successful:
            raise ValueError(f'{node}: {result.reason}')

    def get_parameters(self, node: str, *names: str, timeout: float = 10.0) -> dict:
        """The current values of ``names`` of ``node`` (Python values)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        response = self._call(GetParameters, f'{node}/get_parameters',
                              GetParameters.Request(names=list(names)), timeout)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def _call(self, srv_type, name, request, timeout):
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        self.spin_until(lambda: client.service_is_ready() or None, timeout, f'service {name}')
        future = client.call_async(request)
        self.spin_until(lambda: future.done() or None, timeout, f'answer of {name}')
        return future.result()


__all__ = ['DeltaCommander', 'GoalRejected']
