"""diagnostic_msgs of the jimi_estimator nodes (~1 Hz), from their cores' counters."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from jimi_estimator.robot_state import RobotStateEstimator
from jimi_msgs.msg import HypoSeaEstimate  # type: ignore[attr-defined]


def diagnostic_array(node: Node, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    """The statuses in a DiagnosticArray stamped with the node's clock now."""
    array = DiagnosticArray()
    array.header.stamp = node.get_clock().now().to_msg()
    array.status.extend(statuses)
    return array


def _status(
    name: str, hardware_id: str, healthy: bool, message: str, values: dict[str, Any]
) -> DiagnosticStatus:
    status = DiagnosticStatus(name=name, hardware_id=hardware_id)
    status.level = DiagnosticStatus.OK if healthy else DiagnosticStatus.WARN
    status.message = message
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return status


def robot_state_status(
    core: RobotStateEstimator, node_rejected: int, link_params: str = ''
) -> DiagnosticStatus:
    """robot_state_estimator: source body, rejected inputs (node's and core's), switches.

    link_params: the link values in use (jimi_description.link_summary).
    """
    values = {
        'rejected_inputs': node_rejected + core.rejected,
        'body_switches': core.switches,
        'source_body': core.source,
        'link_params': link_params,
    }
    message = f'source {core.source or "none"}'
    return _status('robot_state_estimator', 'robot', node_rejected == 0, message, values)


def hyposea_statuses(
    filters: dict[str, Any], kind: int, actuator_params: dict[str, str] | None = None
) -> list[DiagnosticStatus]:
    """hyposea_estimator: one status per actuator's filter (HypoSeaEstimate FILTER_* kind).

    actuator_params: per actuator, the loaded values (jimi_description.actuator_summary).
    """
    statuses = []
    for name, f in filters.items():
        c = f.counters
        values = {
            'filter': 'ekf' if kind == HypoSeaEstimate.FILTER_EKF else 'ukf',
            'samples_fused': c.fused,
            'rejected_nonfinite': c.rejected_nonfinite,
            'rejected_backwards': c.rejected_backwards,
            'covariance_repairs': c.covariance_repairs,
            'reinitializations': c.reinitializations,
            'divergences (restarted)': c.divergences,
            'R_m': f.params.R_m,
        }
        if actuator_params and name in actuator_params:
            values['actuator_params'] = actuator_params[name]
        healthy = c.rejected == 0 and c.divergences == 0
        message = 'ok' if c.fused else 'no samples yet'
        statuses.append(_status(f'hyposea_estimator: {name}', name, healthy, message, values))
    return statuses
