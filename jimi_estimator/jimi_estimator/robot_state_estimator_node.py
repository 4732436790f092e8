"""robot_state_estimator: planar robot state from Vicon + joint angles (thin wrapper).

Subscribes vicon/<body>/pose (geometry_msgs/PoseStamped, world, stamp = capture time) for
body, thigh, shank and the joint angles from joint_states (sensor_msgs/JointState) or, with
joint_source = actuators, from actuators/<name>/state (then it also publishes joint_states).
Publishes robot_state (jimi_msgs/RobotState) after each joint sample, at most at `rate` (a timer
covers silent joints), and diagnostics (~1 Hz) with rejected inputs and body switches.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from jimi_common import intra_process as ipc
from jimi_common import io_loop, qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_description.params import load_robot
from jimi_estimator import warm_up
from jimi_estimator.conversions import (
    fill_robot_state,
    joint_efforts_from_joint_state,
    joints_from_joint_state,
    pose_from_msg,
    seconds_to_stamp,
    stamp_to_seconds,
)
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.robot_state import BODIES, RobotStateEstimator, StateConfig
from jimi_msgs.msg import ActuatorState, RobotState  # type: ignore[attr-defined]

_DOUBLES = {  # name: (default, low, high, description)
    'rate': (500.0, 1.0, 5000.0, 'robot_state publication rate [Hz]'),
    'pose_timeout': (0.03, 1e-4, 10.0, 'a body pose older than this is stale [s]'),
    'joints_timeout': (0.02, 1e-4, 10.0, 'joint angles older than this are stale [s]'),
    'switch_time_constant': (0.1, 1e-4, 10.0, 'decay of the body-switch offset [s]'),
    'position_std': (5e-4, 1e-7, 1.0, 'Vicon position noise [m]'),
    'angle_std': (2e-3, 1e-7, 1.0, 'Vicon angle noise [rad]'),
    'accel_std': (
        2.0,
        1e-3,
        1e5,
        'kinematic model: base white-acceleration noise [m/s^2, rad/s^2]',
    ),
    'contact_height': (0.002, 0.0, 1.0, 'touchdown: foot height below [m]'),
    'contact_speed': (0.3, 0.0, 100.0, 'touchdown: the foot does not rise faster than [m/s]'),
    'touchdown_speed': (
        0.1,
        0.0,
        100.0,
        'touchdown: foot coming down faster than, or pushing [m/s]',
    ),
    'liftoff_height': (0.008, 0.0, 1.0, 'lift-off: Vicon foot height above (no torques) [m]'),
    'liftoff_force': (1.0, -1e4, 1e4, 'lift-off: torque-implied vertical contact force below [N]'),
    'contact_force': (20.0, -1e4, 1e4, 'lift-off by force only once above this in the stance [N]'),
    'momentum_std': (0.5, 1e-6, 1e4, 'flight model error of the centroidal momentum [N, N m]'),
    'grf_std': (300.0, 1e-3, 1e6, 'stance: unknown ground force as white noise [N]'),
    'impulse_std': (5.0, 0.0, 1e4, 'touchdown impulse through the foot [N s]'),
    'foot_speed_std': (0.01, 1e-5, 10.0, 'stance: zero foot velocity pseudo-measurement [m/s]'),
    'pose_std': (0.02, 0.0, 100.0, 'base pose random walk beside the momentum [m/sqrt(s)]'),
    'external_force_std': (20.0, 0.0, 1e5, 'random walk of a force besides the foot [N/sqrt(s)]'),
    'joint_accel_std': (
        10.0,  # the driver's joint rates differentiate 8192-count encoders (StateConfig)
        0.0,
        1e6,
        'joint rates from a Kalman filter of the angles with this white acceleration '
        '[rad/s^2/sqrt(Hz)]; 0 = the rates of joint_states',
    ),
    'min_flight': (0.02, 0.0, 1.0, 'no touchdown this soon after a lift-off (foot not below) [s]'),
}
_INTEGERS = {  # name: (default, low, high, description)
    'contact_samples': (2, 1, 1000, 'joint samples that confirm a contact change [-]'),
}


class RobotStateEstimatorNode(Node):
    """Wires RobotStateEstimator to the Vicon, joint and robot_state topics."""

    def __init__(self, **kwargs: Any):
        super().__init__('robot_state_estimator', **kwargs)
        ro = {'read_only': True}
        robot = self.declare_parameter(
            'robot', 'as_built', ParameterDescriptor(description='robot description', **ro)
        ).value
        self.joint_source = self.declare_parameter(
            'joint_source',
            topics.JOINT_STATES,
            ParameterDescriptor(description='joint_states or actuators', **ro),
        ).value
        values: dict[str, Any] = {}
        for key, (default, low, high, text) in _DOUBLES.items():
            rng = FloatingPointRange(from_value=low, to_value=high, step=0.0)
            desc = ParameterDescriptor(description=text, floating_point_range=[rng], **ro)
            values[key] = float(self.declare_parameter(key, default, desc).value)
        for key, (idefault, ilow, ihigh, text) in _INTEGERS.items():
            irng = IntegerRange(from_value=ilow, to_value=ihigh, step=1)
            desc = ParameterDescriptor(description=text, integer_range=[irng], **ro)
            values[key] = int(self.declare_parameter(key, idefault, desc).value)
        base_model = self.declare_parameter(
            'base_model',
            'momentum',
            ParameterDescriptor(
                description='momentum (centroidal EKF with the foot constraint) or kinematic '
                '(constant-velocity filter per base coordinate)',
                **ro,
            ),
        ).value
        backend = self.declare_parameter(
            'backend',
            'compiled',
            ParameterDescriptor(
                description='rigid-body and EKF evaluation: compiled (numba) or pinocchio '
                '(the reference)',
                **ro,
            ),
        ).value
        if self.joint_source not in ('joint_states', 'actuators'):
            raise EstimatorParameterError(
                f'joint_source = {self.joint_source!r}: allowed joint_states, actuators'
            )
        rate = values.pop('rate')
        params = load_robot(robot)
        config = StateConfig(base_model=str(base_model), backend=str(backend), **values)
        if config.backend == 'compiled':
            warm_up.robot_state(params, config)
        self.core = RobotStateEstimator(params, config)
        self.rejected = 0
        sensor = qos.SENSOR
        for body in BODIES:
            ipc.create_subscription(
                self,
                PoseStamped,
                topics.vicon_pose(body),
                self._on_pose(body),
                sensor,
                lane=ipc.CONTROL,
            )
        self.joint_pub = None
        self._actuator_angles: dict[str, tuple[float, float]] = {}
        if self.joint_source == 'joint_states':
            ipc.create_subscription(
                self, JointState, topics.JOINT_STATES, self._on_joints, sensor, lane=ipc.CONTROL
            )
        else:
            self.joint_pub = ipc.create_publisher(self, JointState, topics.JOINT_STATES, sensor)
            for name in ('hip', 'knee'):
                ipc.create_subscription(
                    self,
                    ActuatorState,
                    topics.actuator_state(name),
                    self._on_actuator(name),
                    sensor,
                    lane=ipc.CONTROL,
                )
        self.pub = ipc.create_publisher(self, RobotState, topics.ROBOT_STATE, sensor)
        self._state_msg = (
            RobotState()
        )  # refilled: in-process subscribers read it in their callback
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        # Published right after a joint sample (lowest latency, and independent of how the
        # executor schedules timers under load), at most `rate`; the timer only publishes
        # while the joints are silent (then STATUS_JOINTS_STALE).
        self._period = 1.0 / rate
        self._last_pub = -float('inf')
        self._last_joints = -float('inf')  # node time of the newest joint sample [s]
        # the timer publishes once the joints are silent for half their staleness limit
        self._silent_after = max(self._period, 0.5 * values['joints_timeout'])
        loop = self._loop = io_loop.loop_for(self.context)
        self._silent_check: io_loop.Periodic | None = None
        if loop is not None and not self.get_parameter('use_sim_time').value:
            # composed on wall time: checked on the container's I/O loop, which runs the
            # joint callbacks anyway; an executor timer at `rate` would wake a second thread
            # 500 times a second to fight the loop for the interpreter
            lock = ipc.node_lock(self)

            def check(_now: float) -> None:
                with lock:
                    self._publish_if_silent()

            self._silent_check = loop.add_periodic(self._period, check)
        else:  # the node's default (mutually exclusive) group: the core is not thread-safe
            ipc.create_timer(self, self._period, self._publish_if_silent)
        ipc.create_timer(self, 1.0, self._diagnostics)

    def destroy_node(self) -> None:
        """Stop the silence check on the container's I/O loop, then destroy."""
        if self._loop is not None and self._silent_check is not None:
            self._loop.remove_periodic(self._silent_check)
        super().destroy_node()

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self.get_logger().warn(f'{what} rejected: {exc}', throttle_duration_sec=1.0)

    def _on_pose(self, body: str) -> Callable[[PoseStamped], None]:
        def callback(msg: PoseStamped) -> None:
            try:
                self.core.add_pose(pose_from_msg(body, msg))
            except MeasurementError as exc:
                self._reject(topics.vicon_pose(body), exc)

        return callback

    def _on_joints(self, msg: JointState) -> None:
        try:
            t, hip, knee, rates = joints_from_joint_state(msg)
            # measured joint torques (effort) give the contact force that ends a stance
            efforts = joint_efforts_from_joint_state(msg)
            self.core.add_joints(t, hip, knee, rates, efforts)
        except MeasurementError as exc:
            self._reject('joint_states', exc)
            return
        self._after_joints()

    def _on_actuator(self, name: str) -> Callable[[ActuatorState], None]:
        def callback(msg: ActuatorState) -> None:
            t = stamp_to_seconds(msg.header.stamp)
            self._actuator_angles[name] = (t, float(msg.joint_angle))
            if name != 'knee' or 'hip' not in self._actuator_angles:
                return
            hip = self._actuator_angles['hip'][1]
            try:
                self.core.add_joints(t, hip, float(msg.joint_angle))
            except MeasurementError as exc:
                self._reject('actuators/*/state', exc)
                return
            if self.joint_pub is not None:
                js = JointState(name=['hip', 'knee'], position=[hip, float(msg.joint_angle)])
                seconds_to_stamp(t, js.header.stamp)
                self.joint_pub.publish(js)
            self._after_joints()

        return callback

    def _publish_if_silent(self) -> None:
        """Timer: on sim time at the rate; on wall time only while the joints are silent.

        Joint samples publish (at most `rate`). Under sim time (lockstep) the rate check reads
        a /clock that can lag the samples, and a lockstep simulation waits for robot_state
        before it steps: the timer keeps it published each period. On wall time it would only
        compete with the composed I/O loop for the interpreter.
        """
        t = now_seconds(self)
        if getattr(self.get_clock(), 'ros_time_is_active', False):  # a ROSClock on /clock
            self._publish()
        elif t - self._last_joints > self._silent_after or t < self._last_joints:
            self._publish()

    def _after_joints(self) -> None:
        self._last_joints = now_seconds(self)
        self._publish()

    def _publish(self) -> None:
        t = now_seconds(self)
        if t - self._last_pub < 0.9 * self._period and t >= self._last_pub:
            return  # published recently (a sim clock reset makes t go back: publish)
        est = self.core.estimate(t)
        if est is not None:
            self._last_pub = t
            self.pub.publish(fill_robot_state(self._state_msg, est))

    def _diagnostics(self) -> None:
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        status = DiagnosticStatus(name='robot_state_estimator', hardware_id='robot')
        status.level = DiagnosticStatus.OK if self.rejected == 0 else DiagnosticStatus.WARN
        status.message = f'source {self.core.source or "none"}'
        values = {
            'rejected_inputs': self.rejected + self.core.rejected,
            'body_switches': self.core.switches,
            'source_body': self.core.source,
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array.status.append(status)
        self.diag_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """Run the node (the Jazzy main shape)."""
    return run_node(RobotStateEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
