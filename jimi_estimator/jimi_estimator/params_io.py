"""Actuator parameters for the estimator: the robot description plus an identified YAML."""

from __future__ import annotations

from pathlib import Path

from jimi_description.errors import DescriptionError
from jimi_description.params import HypoSeaParams, load_robot
from jimi_estimator.errors import EstimatorParameterError


def load_actuators(robot: str, params_file: str | Path = '') -> dict[str, HypoSeaParams]:
    """Actuators of `robot` (name or YAML path) with `params_file` merged over them.

    params_file: a YAML with an `actuators:` section (e.g. written by `jimi sysid`); the merged
    description is validated with jimi_description's ranges (jimi_description.load_robot).
    """
    try:
        return dict(load_robot(robot, params_file).actuators)
    except DescriptionError as exc:
        raise EstimatorParameterError(
            f'robot = {robot!r}, params_file = {str(params_file)!r}: {exc}'
        ) from None
