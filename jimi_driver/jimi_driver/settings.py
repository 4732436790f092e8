"""The driver's settings: validated values of the node's parameters (node_params.py)."""

from __future__ import annotations

from dataclasses import dataclass, fields

from jimi_driver.errors import ConfigError
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import BOARD_RATED_VOLTAGE
from jimi_hardware.codec import DEFAULT_CODEC


@dataclass(frozen=True)
class DriverSettings:
    """Driver-wide settings (the node's parameters; units beside each field)."""

    host_address: str = '0.0.0.0'  # IPv4 the driver binds
    host_port: int = proto.DEFAULT_HOST_PORT  # UDP port the driver binds (0 = any)
    discovery_address: str = '255.255.255.255'  # where DISCOVER goes for boards without address
    command_timeout: float = 0.05  # [s] a command older than this -> safe output
    # [V] bus over-voltage trip (regeneration, 4.6.4): 2 V under the boards' 48 V rating, 4 V
    # over the 42 V bus
    overvoltage: float = 46.0
    overvoltage_hysteresis: float = 2.0  # [V] re-arm only below overvoltage - this
    allow_uncalibrated: bool = False  # allow arming a board without calibration
    limit_policy: str = 'zero'  # 'zero': refuse over-limit setpoints; 'clamp': clamp them
    silence_timeout: float = 0.05  # [s] no STATUS for this long -> FAULT_COMMS
    resession_timeout: float = 1.0  # [s] silence after which SESSION_START is sent again
    heartbeat_period: float = 0.1  # [s]
    configure_timeout: float = 3.0  # [s] to discover and open every session
    retry_period: float = 0.2  # [s] between DISCOVER / SESSION_START retries
    realtime_priority: int = 0  # SCHED_FIFO priority of the I/O thread (1..99), 0 = normal
    # The boards' clock is the node clock (emulated boards on sim time, source:=sim_udp with
    # lockstep): stamp each sample with its board time, not through the host-clock mapping.
    stamp_board_time: bool = False
    # Send each controller command to its board on arrival (push_command), not only with the
    # decision at the next STATUS: one STATUS period less from the torque loop to the motor.
    # Every COMMAND then names in status_sequence the STATUS its controller command answers.
    command_push: bool = False
    codec: str = DEFAULT_CODEC  # the boards' wire format, by name (codec.py)

    def __post_init__(self) -> None:
        """Validate every value; the message names the parameter, value and range."""
        ranges = {
            'host_port': (self.host_port, 0, 65535),
            'command_timeout': (self.command_timeout, 1e-3, 5.0),
            'overvoltage': (self.overvoltage, 5.0, 100.0),
            'overvoltage_hysteresis': (self.overvoltage_hysteresis, 0.0, 20.0),
            'silence_timeout': (self.silence_timeout, 1e-3, 10.0),
            'resession_timeout': (self.resession_timeout, 0.01, 60.0),
            'heartbeat_period': (self.heartbeat_period, 1e-3, 10.0),
            'configure_timeout': (self.configure_timeout, 0.05, 120.0),
            'retry_period': (self.retry_period, 1e-3, 10.0),
            'realtime_priority': (self.realtime_priority, 0, 99),
        }
        for name, (value, low, high) in ranges.items():
            if not low <= value <= high:
                raise ConfigError(f'{name} = {value} is out of range: allowed [{low:g}, {high:g}]')
        if self.overvoltage > BOARD_RATED_VOLTAGE:
            raise ConfigError(
                f"overvoltage = {self.overvoltage} V is above the boards' rating: allowed "
                f'[5, {BOARD_RATED_VOLTAGE:g}] V (the bus must trip before it harms them)'
            )
        if self.limit_policy not in ('zero', 'clamp'):
            raise ConfigError(f"limit_policy = {self.limit_policy!r}: allowed 'zero', 'clamp'")


_PARAMETER_NAMES = {'overvoltage': 'overvoltage_threshold'}


def settings_from_parameters(values: dict[str, object]) -> DriverSettings:
    """DriverSettings from the node's parameter values (names as in node_params.py)."""
    kwargs = {
        f.name: values[_PARAMETER_NAMES.get(f.name, f.name)]
        for f in fields(DriverSettings)
        if _PARAMETER_NAMES.get(f.name, f.name) in values
    }
    return DriverSettings(**kwargs)  # type: ignore[arg-type]
