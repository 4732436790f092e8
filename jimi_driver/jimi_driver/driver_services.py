"""The driver node's services: ~/arm, ~/calibrate, ~/check_directions, ~/sweep_limits.

Each turns its request into a core call and the result, or the refusal (not configured, or
the core's HardwareError), into its response (conversions.py). They run synchronously: the
EventsExecutor the node spins on cannot run an async service, so a calibration holds the
node's executor until it ends; the e-stop stays live meanwhile (estop_listener.py).
"""

from __future__ import annotations

from collections.abc import Callable
import time
from typing import Any

from rclpy.node import Node
from std_srvs.srv import SetBool

from jimi_driver import conversions as conv
from jimi_driver.driver_core import DriverCore
from jimi_driver.errors import HardwareError
from jimi_driver.limit_sweep import SweepSettings
from jimi_hardware.board_config import save_calibrations
from jimi_hardware.boards_file_edit import set_board_values
from jimi_msgs.srv import (  # type: ignore[attr-defined]
    Calibrate,
    CheckDirections,
    SweepLimits,
)

DIRECTION_CHECK_TIMEOUT = 10.0  # [s] per board
SWEEP_TIMEOUT = 40.0  # [s] per board: two travels of at most SweepSettings.travel_timeout


class DriverServices:
    """The services of the driver node, on the core it has at each call (None: refused)."""

    def __init__(
        self,
        node: Node,
        core: Callable[[], DriverCore | None],
        calibration_timeout: float,
        calibration_file: str,
        boards_file: str = '',
    ) -> None:
        """Create the services on `node`.

        Calibrations are written to `calibration_file`, swept joint ranges to `boards_file`.
        """
        self._core = core
        self._timeout = calibration_timeout
        self._file = calibration_file
        self._boards_file = boards_file
        self.services = [
            node.create_service(SetBool, '~/arm', self._on_arm),
            node.create_service(Calibrate, '~/calibrate', self._on_calibrate),
            node.create_service(CheckDirections, '~/check_directions', self._on_check),
            node.create_service(SweepLimits, '~/sweep_limits', self._on_sweep),
        ]

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        core = self._core()
        response.success, response.message = (
            core.arm(bool(request.data)) if core else (False, 'not configured')
        )
        return response

    def _on_calibrate(self, request: Calibrate.Request, response: Calibrate.Response) -> Any:
        """Run the routine, holding the node's executor until it ends (calibration_timeout)."""
        core = self._core()
        if core is None:
            return conv.refused(response, 'not configured')
        try:
            names, results = core.calibrate(list(request.actuators), self._timeout)
        except HardwareError as exc:
            return conv.refused(response, str(exc))
        if request.write_file:
            response.calibration_file = str(save_calibrations(self._file, results))
        return conv.fill_calibrate_response(response, names, results)

    def _on_check(
        self, request: CheckDirections.Request, response: CheckDirections.Response
    ) -> Any:
        """Run the encoder direction check, synchronously like ~/calibrate."""
        core = self._core()
        if core is None:
            return conv.refused(response, 'not configured')
        try:
            reports = core.check_directions(list(request.actuators), DIRECTION_CHECK_TIMEOUT)
        except HardwareError as exc:
            return conv.refused(response, str(exc))
        return conv.fill_check_directions_response(response, reports)

    def _on_sweep(self, request: SweepLimits.Request, response: SweepLimits.Response) -> Any:
        """Sweep the joints to their stops, synchronously like ~/calibrate.

        write_file: the ranges go into the boards file (used from the driver's next configure).
        """
        core = self._core()
        if core is None:
            return conv.refused(response, 'not configured')
        try:
            settings = SweepSettings(margin=request.margin) if request.margin > 0.0 else None
            names = list(request.actuators)
            timeout = SWEEP_TIMEOUT * (len(names) or len(core.state.links))
            results = core.sweep_limits(names, timeout, settings)
        except HardwareError as exc:
            return conv.refused(response, str(exc))
        conv.fill_sweep_limits_response(response, results)
        if request.write_file:
            if not self._boards_file:
                return conv.refused(response, 'write_file: the driver has no boards_file')
            values = {n: {'joint_min': r.joint_min, 'joint_max': r.joint_max}
                      for n, r in results.items()}  # fmt: skip
            stamp = time.strftime('%Y-%m-%d')
            try:
                written = set_board_values(
                    self._boards_file, values, f'[rad] ~/sweep_limits {stamp}'
                )
            except HardwareError as exc:
                return conv.refused(response, f'swept, not written: {exc}')
            response.boards_file = str(written)
            response.message += f'\nwritten to {written} (used from the next configure)'
        return response
