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

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_description.params import PHI_NAMES, actuator_summary
from jimi_estimator import warm_up
from jimi_estimator.conversions import (
    fill_estimate,
    fill_estimate_values,
    measurement_from_state,
    stamp_to_seconds,
)
from jimi_estimator.errors import MeasurementError
from jimi_estimator.hyposea_ekf import O_PSI, CompiledHypoSeaEkf, make_filter
from jimi_estimator.node_diagnostics import diagnostic_array, hyposea_statuses
from jimi_estimator.node_params import hyposea_settings
from jimi_estimator.online_id import (
    CompiledElectricalTracker,
    ElectricalTracker,
    track_resistance,
)
from jimi_msgs.msg import ActuatorState, HypoSeaEstimate  # type: ignore[attr-defined]

_R_M = PHI_NAMES.index('R_m')


class HypoSeaEstimatorNode(Node):
    """One filter (+ optional R_m tracker) per actuator."""

    def __init__(self, **kwargs):
        super().__init__('hyposea_estimator', **kwargs)
        settings = hyposea_settings(self)
        names, config, self.track = settings.names, settings.config, settings.track
        ekf = config.kind == 'ekf'
        self.kind = HypoSeaEstimate.FILTER_EKF if ekf else HypoSeaEstimate.FILTER_UKF
        self.filters: dict[str, Any] = {}
        self._parameter_values: dict[str, tuple[Any, array]] = {}  # name -> (params, values)
        # one message per actuator, refilled (in-process subscribers read it in the callback;
        # the torque loop keeps the newest, which it is)
        self._estimates = {n: HypoSeaEstimate() for n in names}
        self._parameter_std = {n: array('d', [0.0] * len(PHI_NAMES)) for n in names}
        self.trackers: dict[str, ElectricalTracker | CompiledElectricalTracker] = {}
        self.pubs = {}
        self.actuator_params = {n: actuator_summary(settings.actuators[n]) for n in names}
        for name in names:
            p = settings.actuators[name]
            self.filters[name] = make_filter(p, config, settings.backend)
            compiled = isinstance(self.filters[name], CompiledHypoSeaEkf)
            if compiled:
                warm_up.hyposea(p, config)
            tracker = CompiledElectricalTracker if compiled else ElectricalTracker
            self.trackers[name] = tracker(
                p.R_m, p.K_T, p.L_m, time_constant=settings.tracker_time_constant
            )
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
            track_resistance(tracker, f, m.t, m.voltage, float(est.psi[0]), float(est.psi[1]))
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
            track_resistance(tracker, f, t, voltage, float(out[O_PSI]), float(out[O_PSI + 1]))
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
        statuses = hyposea_statuses(self.filters, self.kind, self.actuator_params)
        self.diag_pub.publish(diagnostic_array(self, statuses))


def main(args: list[str] | None = None) -> int:
    """Run the node (the Jazzy main shape)."""
    return run_node(HypoSeaEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
