"""Actuator parameters for the estimator: the robot description plus an identified YAML."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from jimi_description.errors import DescriptionError
from jimi_description.params import HypoSeaParams, config_path, robot_from_dict
from jimi_estimator.errors import EstimatorParameterError


def load_actuators(robot: str, params_file: str | Path = '') -> dict[str, HypoSeaParams]:
    """Actuators of `robot` (name or YAML path) with `params_file` merged over them.

    params_file: a YAML with an `actuators:` section (e.g. written by `jimi sysid`); the merged
    description is validated with jimi_description's ranges.
    """
    try:
        path = config_path(robot)
        raw: Any = yaml.safe_load(path.read_text())
        if params_file:
            extra = yaml.safe_load(Path(params_file).read_text()) or {}
            section = extra.get('actuators') if isinstance(extra, dict) else None
            if not isinstance(section, dict):
                raise EstimatorParameterError(
                    f'params_file = {str(params_file)!r}: no "actuators:" mapping'
                )
            merged = dict(raw.get('actuators') or {})
            for name, values in section.items():
                base = dict(merged.get(name) or {})
                base.update(values or {})
                merged[name] = base
            raw['actuators'] = merged
        return dict(robot_from_dict(raw, str(path)).actuators)
    except (OSError, yaml.YAMLError, DescriptionError) as exc:
        raise EstimatorParameterError(
            f'robot = {robot!r}, params_file = {str(params_file)!r}: {exc}'
        ) from None
