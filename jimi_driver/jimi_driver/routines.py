"""The duty routines a disarmed board runs through the driver (calibration, checks, sweeps).

A routine (calibration.py, direction_check.py, limit_sweep.py) is a pure state machine; here it
is started on the boards it may run on (session open, disarmed, no e-stop, no routine
running), stepped by the I/O thread on every STATUS in place of the controller's command
(`routine_duty`), waited for by the caller's thread, and its result installed on the board. An
e-stop, a bus over-voltage or a lost session fails it; the caller then gets the routine's
CalibrationError.
"""

from __future__ import annotations

from collections.abc import Callable
import time
from typing import Any

from jimi_driver.board_link import BoardLink, BoardSample
from jimi_driver.calibration import CalibrationRoutine, CalibrationSettings
from jimi_driver.core_state import CoreState
from jimi_driver.direction_check import DirectionCheck, DirectionCheckSettings, DirectionReport
from jimi_driver.errors import CalibrationError, ConfigError, SessionError
from jimi_driver.limit_sweep import LimitSweep, SweepResult, SweepSettings
from jimi_hardware.board_config import Calibration


def routine_duty(
    link: BoardLink,
    sample: BoardSample,
    rotor_raw: float,
    hypo_raw: float,
    overvoltage: float,
) -> float | None:
    """The duty the board's routine sends for this sample, None when no routine drives it.

    Called by the I/O thread with the lock held. A routine that finished (or failed, here or
    between two samples) wakes its waiter.
    """
    routine = link.routine
    if routine is not None and not routine.finished:
        if link.safety.estop:
            routine.fail(f'e-stop during {routine.NAME}')
        elif sample.bus_voltage > overvoltage:
            routine.fail(f'bus over-voltage {sample.bus_voltage:.2f} V during {routine.NAME}')
        else:
            duty = routine.step(sample.board_time, rotor_raw, hypo_raw, sample.applied_duty)
            if routine.finished:
                link.routine_done.set()
            return duty
    if routine is not None and routine.finished:  # failed between two samples
        link.routine_done.set()
    return None


class Routines:
    """Starts, waits for and collects the routines of the boards (any thread)."""

    def __init__(self, state: CoreState) -> None:
        """Work on the core's shared state (its links, under its lock)."""
        self.state = state

    def targets(self, verb: str, names: list[str]) -> list[str]:
        """The boards a duty routine runs on ([] = all), the lock held.

        Refused: ConfigError for an unknown name, SessionError for an e-stopped, armed,
        unconnected or busy board.
        """
        links = self.state.links
        targets = names or list(links)
        unknown = [n for n in targets if n not in links]
        if unknown:
            raise ConfigError(f'{verb}: unknown actuator(s) {unknown}; known {list(links)}')
        for name in targets:
            link = links[name]
            if link.safety.estop:
                raise SessionError(f'{verb} {name}: refused, e-stop is active')
            if link.safety.armed:
                raise SessionError(f'{verb} {name}: refused, disarm first')
            if not link.session_open:
                raise SessionError(f'{verb} {name}: no session with the board')
            if link.routine_running:
                raise SessionError(f'{verb} {name}: refused, a routine is running')
        return targets

    def start_calibration(self, names: list[str], settings: CalibrationSettings) -> list[str]:
        """Start the calibration on the named boards ([] = all); returns the names started."""
        with self.state.lock:
            targets = self.targets('calibrate', names)
            for name in targets:
                link = self.state.links[name]
                cfg = link.config
                link.routine_done.clear()
                link.routine = CalibrationRoutine(
                    link.actuator.G_er,
                    link.actuator.G_je,
                    cfg.reference_angle,
                    cfg.reference_direction,
                    cfg.rotor_direction,
                    settings,
                )
            return targets

    def wait_calibration(self, names: list[str], timeout: float) -> dict[str, Calibration]:
        """Block until the routines finish; install and return the calibrations.

        Raises CalibrationError (from the routine) for the first board that failed.
        """
        deadline = time.monotonic() + timeout
        for name in names:
            link = self.state.links[name]
            if not link.routine_done.wait(max(0.0, deadline - time.monotonic())):
                if link.routine is not None:
                    link.routine.fail(f'no result within {timeout:g} s')
        results: dict[str, Calibration] = {}
        with self.state.lock:
            for name in names:
                link = self.state.links[name]
                routine = link.routine
                link.routine = None
                if not isinstance(routine, CalibrationRoutine):
                    continue
                routine.raise_if_failed()
                if routine.result is None:
                    routine.fail('finished without a result')
                    routine.raise_if_failed()
                assert routine.result is not None
                cal = Calibration(
                    board_id=link.config.board_id,
                    spring_zero=routine.result.spring_zero,
                    joint_offset=routine.result.joint_offset,
                    board_time=routine.result.board_time,
                    created=time.time(),
                )
                link.calibration = cal
                results[name] = cal
        return results

    def install_calibrations(self, calibrations: dict[str, Calibration]) -> list[str]:
        """Use these calibrations (a file's); returns the boards they apply to.

        An entry for an unknown board, or one whose board_id differs from the boards file's, is
        not used (a calibration file of another robot).
        """
        installed = []
        with self.state.lock:
            for name, cal in calibrations.items():
                link = self.state.links.get(name)
                if link is not None and cal.board_id == link.config.board_id:
                    link.calibration = cal
                    installed.append(name)
        return installed

    def check_directions(
        self, names: list[str], timeout: float, settings: DirectionCheckSettings | None = None
    ) -> dict[str, DirectionReport]:
        """Move each named motor ([] = all) a little and report its encoder signs.

        The boards run one after the other, so only one joint moves at a time.
        """
        with self.state.lock:
            targets = self.targets('check_directions', names)
        return self._one_after_the_other(
            'check_directions',
            targets,
            lambda link: DirectionCheck(link.config.rotor_direction, settings),
            timeout,
        )

    def sweep_limits(
        self, names: list[str], timeout: float, settings: SweepSettings | None = None
    ) -> dict[str, SweepResult]:
        """Drive each named joint ([] = all) to both stops, one after the other; the stops.

        Refused as the other routines, and for a board without a calibration (the stops are
        read as calibrated joint angles). Raises CalibrationError with the first failure.
        """
        with self.state.lock:
            targets = self.targets('sweep_limits', names)
            uncalibrated = [n for n in targets if self.state.links[n].calibration is None]
            if uncalibrated:
                raise SessionError(
                    f'sweep_limits {uncalibrated}: refused, not calibrated (run ~/calibrate '
                    'first: the stops are read as calibrated joint angles)'
                )

        def sweep(link: BoardLink) -> LimitSweep:
            cfg, cal = link.config, link.calibration
            assert cal is not None
            return LimitSweep(
                link.actuator.G_er, link.actuator.G_je, cal, cfg.rotor_direction,
                cfg.reference_angle, cfg.reference_direction, cfg.wiring_limit, settings,
            )  # fmt: skip

        return self._one_after_the_other('sweep_limits', targets, sweep, timeout)

    def _one_after_the_other(
        self,
        verb: str,
        targets: list[str],
        make: Callable[[BoardLink], DirectionCheck | LimitSweep],
        timeout: float,
    ) -> dict[str, Any]:
        """Run the routine `make` builds for each board in turn, waiting for each; results.

        Raises CalibrationError (naming the board) for the first that fails or times out.
        """
        results = {}
        for name in targets:
            link = self.state.links[name]
            with self.state.lock:
                link.routine_done.clear()
                routine = make(link)
                link.routine = routine
            if not link.routine_done.wait(timeout):
                routine.fail(f'no result within {timeout:g} s')
            with self.state.lock:
                link.routine = None
            if routine.result is None:
                raise CalibrationError(f'{verb} {name}: {routine.error or "no result"}')
            results[name] = routine.result
        return results
