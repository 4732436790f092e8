"""sysid_exciter: the guarded multisine of excitation.py as joint torque commands.

Run it instead of the centroidal controller with the robot hung in its harness (docs/HARDWARE.md,
identification): it reads actuators/<name>/state (joint angle, spring deflection; the joint
velocity differentiated from the angle) and the latched estop, and publishes
joint_torque_command at `rate` for `duration` s, which the torque loops turn into motor
voltages; then zero torque. An e-stop ends it for good. Diagnostics: progress, and every
torque the guard cut, by reason.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import Bool

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_control.excitation import JOINTS, Excitation, ExcitationSettings, JointSample
from jimi_control.ros_helpers import diagnostics, float_descriptor
from jimi_msgs.msg import ActuatorState, JointTorqueCommand  # type: ignore[attr-defined]

DOUBLES = {  # name: (default, low, high, description with unit)
    'duration': (30.0, 1.0, 3600.0, 'excitation time, fades included [s]'),
    'f_min': (0.5, 0.01, 50.0, 'lowest tone [Hz]'),
    'f_max': (6.0, 0.01, 100.0, 'highest tone [Hz]'),
    'fade': (2.0, 0.0, 1800.0, 'fade in and out [s]'),
    'joint_margin': (0.2, 0.0, 1.0, 'no torque pushing out this far inside the range [rad]'),
    'range_stiffness': (60.0, 0.0, 1e4, 'beyond the margin, pulled back in [N m/rad]'),
    'range_damping': (6.0, 0.0, 1e3, 'and damped [N m s/rad]'),
    'max_velocity': (6.0, 0.1, 50.0, 'no torque accelerating a joint beyond [rad/s]'),
    'max_deflection': (1.5, 0.01, 3.0, 'no torque beyond this spring deflection [rad]'),
    'state_timeout': (0.05, 1e-3, 1.0, 'zero torque without an actuator state this long [s]'),
    'rate': (500.0, 10.0, 2000.0, 'command rate [Hz]'),
}
LISTS = {  # name: (default, description): one value per joint, hip then knee
    'amplitude': ([20.0, 20.0], 'peak joint torque of hip, knee [N m]'),
    'joint_min': ([-1.0, -0.2], 'lower end of the excited range of hip, knee [rad]'),
    'joint_max': ([1.0, 2.2], 'upper end of the excited range of hip, knee [rad]'),
}
VELOCITY_FILTER = 0.2  # [-] first-order smoothing of the differentiated joint velocity


class SysIdExciterNode(Node):
    """Publishes the guarded excitation; counts what it cut on diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('sysid_exciter', **kwargs)
        values = {
            name: float(
                self.declare_parameter(
                    name, default, float_descriptor(text, low, high, True)
                ).value
            )
            for name, (default, low, high, text) in DOUBLES.items()
        }
        lists = {
            name: [
                float(v)
                for v in self.declare_parameter(
                    name, default, ParameterDescriptor(description=text, read_only=True)
                ).value
            ]
            for name, (default, text) in LISTS.items()
        }
        tones = int(
            self.declare_parameter(
                'tones', 12, ParameterDescriptor(description='tones per joint', read_only=True)
            ).value
        )
        for name, v in lists.items():
            if len(v) != 2:
                raise ValueError(f'{name} = {v}: give 2 values, hip then knee')
        rate = values.pop('rate')
        self.excitation = Excitation(
            ExcitationSettings(
                tones=tones,
                amplitude=(lists['amplitude'][0], lists['amplitude'][1]),
                joint_min=(lists['joint_min'][0], lists['joint_min'][1]),
                joint_max=(lists['joint_max'][0], lists['joint_max'][1]),
                **values,
            )
        )
        self.samples: dict[str, JointSample] = {}
        self.stamps: dict[str, float] = {}
        self.received = 0
        self.published = 0
        self.pub = ipc.create_publisher(
            self, JointTorqueCommand, topics.JOINT_TORQUE_COMMAND, qos.SENSOR
        )
        for name in JOINTS:
            ipc.create_subscription(
                self, ActuatorState, topics.actuator_state(name), self._state_cb(name),
                qos.SENSOR,
            )  # fmt: skip
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, qos.LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        self._msg = JointTorqueCommand(name=list(JOINTS), torque=[0.0, 0.0])
        ipc.create_timer(self, 1.0 / rate, self._step)
        ipc.create_timer(self, 1.0, self._diagnostics)
        self._done_logged = False

    def _state_cb(self, name: str):
        def on_state(msg: ActuatorState) -> None:
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            old, t_old = self.samples.get(name), self.stamps.get(name)
            velocity = 0.0
            if old is not None and t_old is not None and t > t_old:
                raw = (msg.joint_angle - old.angle) / (t - t_old)
                velocity = old.velocity + VELOCITY_FILTER * (raw - old.velocity)
            self.samples[name] = JointSample(msg.joint_angle, velocity, msg.spring_deflection)
            self.stamps[name] = t
            self.received += 1

        return on_state

    def _on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.excitation.estop()
            self.get_logger().warn('e-stop: excitation stopped (zero torque from now on)')

    def _step(self) -> None:
        now = now_seconds(self)
        joints = None
        if all(n in self.samples for n in JOINTS):
            joints = (self.samples['hip'], self.samples['knee'])
        oldest = min(self.stamps.values()) if len(self.stamps) == 2 else -math.inf
        tau = self.excitation.torques(now, joints, oldest)
        if self.excitation.finished(now):
            tau = (0.0, 0.0)
            if not self._done_logged:
                self._done_logged = True
                why = self.excitation.stopped or 'done'
                self.get_logger().info(f'excitation {why}: zero torque from now on')
        msg = self._msg
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.torque[0], msg.torque[1] = tau
        self.pub.publish(msg)
        self.published += 1

    def _diagnostics(self) -> None:
        ex, now = self.excitation, now_seconds(self)
        running = ex.start is not None and not ex.finished(now)
        values: dict[str, object] = {
            'elapsed_s': f'{now - ex.start:.1f}' if ex.start is not None else '0',
            'duration_s': ex.settings.duration,
            'states_received': self.received,
            'commands_published': self.published,
            'stopped': ex.stopped or ('done' if ex.finished(now) else ''),
        }
        values.update({f'cut: {k}': v for k, v in sorted(ex.cuts.items())})
        level = DiagnosticStatus.OK if running or ex.finished(now) else DiagnosticStatus.WARN
        message = (
            'exciting' if running else str(values['stopped'] or 'waiting for actuator states')
        )
        self.diag_pub.publish(diagnostics(self, [(level, 'excitation', message, 'jimi', values)]))


def main(args: list[str] | None = None) -> int:
    """Run the node (Jazzy shape)."""
    return run_node(SysIdExciterNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
