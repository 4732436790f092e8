"""hyposea_estimator: EKF/UKF per HypoSEA actuator as a ROS 2 node (thin wrapper).

Subscribes actuators/<name>/state (jimi_msgs/ActuatorState) for every configured actuator,
publishes actuators/<name>/estimate (jimi_msgs/HypoSeaEstimate) for every fused sample (the
status rate), and diagnostics (~1 Hz) with fused / rejected / repaired / re-init counts. With
track_resistance the stator resistance is tracked online (online_id) and fed to the filter.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_description.params import PHI_NAMES
from jimi_estimator import warm_up
from jimi_estimator.conversions import (
    fill_estimate,
    fill_estimate_values,
    measurement_from_state,
    stamp_to_seconds,
)
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.filters import FilterConfig
from jimi_estimator.hyposea_ekf import FILTER_BACKENDS, O_PSI, CompiledHypoSeaEkf, make_filter
from jimi_estimator.online_id import CompiledElectricalTracker, ElectricalTracker
from jimi_estimator.params_io import load_actuators
from jimi_estimator.phs import with_parameters
from jimi_msgs.msg import ActuatorState, HypoSeaEstimate  # type: ignore[attr-defined]

_R_M = PHI_NAMES.index('R_m')
_DOUBLES = {  # name: (default, low, high, description)
    'current_std': (0.05, 1e-6, 10.0, 'motor current sensor noise [A]'),
    'tau_ext_rate_std': (1000.0, 1e-3, 1e6, 'random walk of the external torque [N m/sqrt(s)]'),
    'max_gap': (0.05, 1e-4, 10.0, 'a longer gap between samples re-initializes the filter [s]'),
    'load_inertia': (0.0, 0.0, 100.0, 'joint-side link inertia added to I_j [kg m^2]'),
    'tracker_time_constant': (10.0, 0.01, 1e6, 'forgetting time constant of R_m tracking [s]'),
}


class HypoSeaEstimatorNode(Node):
    """One filter (+ optional R_m tracker) per actuator."""

    def __init__(self, **kwargs):
        super().__init__('hyposea_estimator', **kwargs)
        ro = {'read_only': True}
        names = self.declare_parameter(
            'actuators', ['hip', 'knee'], ParameterDescriptor(description='actuator names', **ro)
        ).value
        robot = self.declare_parameter(
            'robot', 'as_built', ParameterDescriptor(description='robot description', **ro)
        ).value
        params_file = self.declare_parameter(
            'params_file', '', ParameterDescriptor(description='`jimi sysid` YAML or ""', **ro)
        ).value
        kind = self.declare_parameter(
            'filter', 'ekf', ParameterDescriptor(description='ekf or ukf', **ro)
        ).value
        backend = self.declare_parameter(
            'backend',
            'compiled',
            ParameterDescriptor(
                description=f'EKF implementation: {" or ".join(FILTER_BACKENDS)} (the '
                'reference; the UKF is always filterpy)',
                **ro,
            ),
        ).value
        self.track = self.declare_parameter(
            'track_resistance', True, ParameterDescriptor(description='track R_m online', **ro)
        ).value
        values = {}
        for key, (default, low, high, text) in _DOUBLES.items():
            rng = FloatingPointRange(from_value=low, to_value=high, step=0.0)
            desc = ParameterDescriptor(description=text, floating_point_range=[rng], **ro)
            values[key] = float(self.declare_parameter(key, default, desc).value)
        tc = values.pop('tracker_time_constant')
        config = FilterConfig(
            kind=str(kind),
            current_std=values['current_std'],
            tau_ext_rate_std=values['tau_ext_rate_std'],
            max_gap=values['max_gap'],
            load_inertia=values['load_inertia'],
        )
        actuators = load_actuators(str(robot), str(params_file))
        self.kind = 0 if config.kind == 'ekf' else 1
        if backend not in FILTER_BACKENDS:
            raise EstimatorParameterError(
                f'backend = {backend!r}: allowed {list(FILTER_BACKENDS)}'
            )
        self.filters: dict[str, Any] = {}
        self._parameter_values: dict[str, tuple[Any, array]] = {}  # name -> (params, values)
        # one message per actuator, refilled (in-process subscribers read it in the callback;
        # the torque loop keeps the newest, which it is)
        self._estimates = {n: HypoSeaEstimate() for n in names}
        self._parameter_std = {n: array('d', [0.0] * len(PHI_NAMES)) for n in names}
        self.trackers: dict[str, ElectricalTracker | CompiledElectricalTracker] = {}
        self.pubs = {}
        for name in names:
            if name not in actuators:
                raise EstimatorParameterError(
                    f'actuators = {list(names)}: {name!r} not in {robot} ({sorted(actuators)})'
                )
            p = actuators[name]
            self.filters[name] = make_filter(p, config, str(backend))
            compiled = isinstance(self.filters[name], CompiledHypoSeaEkf)
            if compiled:
                warm_up.hyposea(p, config)
            tracker = CompiledElectricalTracker if compiled else ElectricalTracker
            self.trackers[name] = tracker(p.R_m, p.K_T, p.L_m, time_constant=tc)
            self.pubs[name] = ipc.create_publisher(
                self, HypoSeaEstimate, topics.actuator_estimate(name), qos.SENSOR
            )
            ipc.create_subscription(
                self,
                ActuatorState,
                topics.actuator_state(name),
                self._callback(name),
                qos.SENSOR,
                lane=ipc.MONITOR,  # composed: after the control chain, newest sample
            )
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        ipc.create_timer(self, 1.0, self._diagnostics)

    def _callback(self, name: str) -> Callable[[ActuatorState], None]:
        def on_state(msg: ActuatorState) -> None:
            self._on_state(name, msg)

        return on_state

    def _on_state(self, name: str, msg: ActuatorState) -> None:
        f = self.filters[name]
        if isinstance(f, CompiledHypoSeaEkf):
            self._on_state_compiled(name, f, msg)
            return
        m = measurement_from_state(msg)
        try:
            est = f.step(m)
        except MeasurementError as exc:  # counted by the filter, reported on diagnostics
            self.get_logger().warn(f'{name}: {exc}', throttle_duration_sec=1.0)
            return
        std: dict[str, float] = {}
        if self.track:
            tracker = self.trackers[name]
            theta = tracker.update(m.t, m.voltage, float(est.psi[0]), float(est.psi[1]))
            if theta is not None and tracker.rls.updates % 100 == 0:
                r_m = min(max(float(theta[0]), 0.5 * tracker_base(f)), 2.0 * tracker_base(f))
                f.set_params(with_parameters(f.base_params, {'R_m': r_m}))
            std['R_m'] = float(tracker.rls.std[0])
        out = fill_estimate(HypoSeaEstimate(), name, self.kind, est, f.params, std, f.counters)
        self.pubs[name].publish(out)

    def _on_state_compiled(self, name: str, f: CompiledHypoSeaEkf, msg: ActuatorState) -> None:
        """_on_state on the compiled EKF's output array (no intermediate Estimate)."""
        t = stamp_to_seconds(msg.header.stamp)
        voltage = msg.applied_voltage
        try:
            out = f.step_values(
                t, msg.motor_current, msg.rotor_angle, msg.spring_deflection, voltage,
                msg.rotor_velocity,
            )  # fmt: skip
        except MeasurementError as exc:  # counted by the filter, reported on diagnostics
            self.get_logger().warn(f'{name}: {exc}', throttle_duration_sec=1.0)
            return
        r_m_std = 0.0
        if self.track:
            tracker = self.trackers[name]
            theta = tracker.update(t, voltage, float(out[O_PSI]), float(out[O_PSI + 1]))
            if theta is not None and tracker.rls.updates % 100 == 0:
                r_m = min(max(float(theta[0]), 0.5 * tracker_base(f)), 2.0 * tracker_base(f))
                f.set_params(with_parameters(f.base_params, {'R_m': r_m}))
            r_m_std = tracker.rls.std_of(0)
        params = f.params
        cached = self._parameter_values.get(name)
        if cached is None or cached[0] is not params:
            values = array('d', [getattr(params, n) for n in PHI_NAMES])
            cached = self._parameter_values[name] = (params, values)
        std = self._parameter_std[name]  # refilled, as the message it goes into
        std[_R_M] = r_m_std
        estimate = fill_estimate_values(
            self._estimates[name], name, t, out, cached[1], std, f.counters
        )
        self.pubs[name].publish(estimate)

    def _diagnostics(self) -> None:
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        for name, f in self.filters.items():
            c = f.counters
            status = DiagnosticStatus(name=f'hyposea_estimator: {name}', hardware_id=name)
            healthy = c.rejected == 0 and c.divergences == 0
            status.level = DiagnosticStatus.OK if healthy else DiagnosticStatus.WARN
            status.message = 'ok' if c.fused else 'no samples yet'
            values = {
                'filter': 'ekf' if self.kind == 0 else 'ukf',
                'samples_fused': c.fused,
                'rejected_nonfinite': c.rejected_nonfinite,
                'rejected_backwards': c.rejected_backwards,
                'covariance_repairs': c.covariance_repairs,
                'reinitializations': c.reinitializations,
                'divergences (restarted)': c.divergences,
                'R_m': f.params.R_m,
            }
            status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
            array.status.append(status)
        self.diag_pub.publish(array)


def tracker_base(f: Any) -> float:
    """The configured (not tracked) R_m of a filter [ohm], the centre of the clamp."""
    return float(f.base_params.R_m)


def main(args: list[str] | None = None) -> int:
    """Run the node (the Jazzy main shape)."""
    return run_node(HypoSeaEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
