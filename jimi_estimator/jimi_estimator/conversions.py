"""Message <-> core conversions of jimi_estimator (the one place that knows both sides)."""

from __future__ import annotations

from typing import Any

import numpy as np

from jimi_description.params import PHI_NAMES, HypoSeaParams
from jimi_estimator.filters import Counters, Estimate, Measurement


def stamp_to_seconds(stamp: Any) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t: float, stamp: Any) -> Any:
    """Fill a builtin_interfaces/Time from float seconds (t >= 0); returns it."""
    sec = int(np.floor(t))
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    stamp.sec, stamp.nanosec = sec, nsec
    return stamp


def measurement_from_state(msg: Any) -> Measurement:
    """jimi_msgs/ActuatorState -> filter Measurement (stamp from the header)."""
    return Measurement(
        t=stamp_to_seconds(msg.header.stamp),
        current=float(msg.motor_current),
        rotor_angle=float(msg.rotor_angle),
        deflection=float(msg.spring_deflection),
        voltage=float(msg.applied_voltage),
        rotor_velocity=float(msg.rotor_velocity),
    )


def fill_estimate(
    msg: Any,
    name: str,
    kind: int,
    est: Estimate,
    params: HypoSeaParams,
    std: dict[str, float],
    counters: Counters,
) -> Any:
    """Fill a jimi_msgs/HypoSeaEstimate from a filter Estimate; returns msg."""
    seconds_to_stamp(est.t, msg.header.stamp)
    msg.name = name
    msg.filter = kind
    msg.state = [float(v) for v in est.x]
    msg.state_covariance = [float(v) for v in np.asarray(est.P).reshape(16)]
    msg.effort = [float(v) for v in est.psi]
    msg.effort_variance = [float(v) for v in est.psi_var]
    msg.joint_torque = float(est.joint_torque)
    msg.joint_torque_variance = float(est.joint_torque_var)
    msg.parameter_names = list(PHI_NAMES)
    msg.parameters = [float(getattr(params, n)) for n in PHI_NAMES]
    msg.parameter_std = [float(std.get(n, 0.0)) for n in PHI_NAMES]
    nan = float('nan')
    pw = est.power
    fields = (
        ('power_electrical', 'electrical'),
        ('power_resistance', 'resistance'),
        ('power_inductance', 'inductance'),
        ('power_electromechanical', 'electromechanical'),
        ('power_rotor_kinetic', 'rotor_kinetic'),
        ('power_rotor_friction', 'rotor_friction'),
        ('power_spring', 'spring'),
        ('power_differential_friction', 'differential_friction'),
        ('power_joint_kinetic', 'joint_kinetic'),
        ('power_joint_friction', 'joint_friction'),
        ('power_external', 'external'),
    )
    for msg_field, attr in fields:
        setattr(msg, msg_field, nan if pw is None else float(getattr(pw, attr)))
    msg.power_unmodelled = nan if pw is None else float(pw.unmodelled)
    msg.energy_unmodelled = float(est.energy_unmodelled)
    msg.samples_fused = counters.fused % (1 << 32)
    msg.samples_rejected = counters.rejected % (1 << 32)
    msg.covariance_repairs = counters.covariance_repairs % (1 << 32)
    msg.reinitializations = counters.reinitializations % (1 << 32)
    return msg
