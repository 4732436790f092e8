"""The driver node's services: ~/arm, ~/calibrate, ~/check_directions.

Each turns its request into a core call and the result, or the refusal (not configured, or
the core's HardwareError), into its response (conversions.py). They run synchronously: the
EventsExecutor the node spins on cannot run an async service, so a calibration holds the
node's executor until it ends; the e-stop stays live meanwhile (estop_listener.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from std_srvs.srv import SetBool

from jimi_driver import conversions as conv
from jimi_driver.driver_core import DriverCore
from jimi_driver.errors import HardwareError
from jimi_hardware.board_config import save_calibrations
from jimi_msgs.srv import Calibrate, CheckDirections  # type: ignore[attr-defined]

DIRECTION_CHECK_TIMEOUT = 10.0  # [s] per board


class DriverServices:
    """The services of the driver node, on the core it has at each call (None: refused)."""

    def __init__(
        self,
        node: Node,
        core: Callable[[], DriverCore | None],
        calibration_timeout: float,
        calibration_file: str,
    ) -> None:
        """Create the services on `node`; calibrations are written to `calibration_file`."""
        self._core = core
        self._timeout = calibration_timeout
        self._file = calibration_file
        self.services = [
            node.create_service(SetBool, '~/arm', self._on_arm),
            node.create_service(Calibrate, '~/calibrate', self._on_calibrate),
            node.create_service(CheckDirections, '~/check_directions', self._on_check),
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
