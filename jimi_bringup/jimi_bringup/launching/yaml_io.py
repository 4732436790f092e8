"""YAML reading for the launcher: libyaml's C loader when present (10x faster), same results."""

from typing import Any

import yaml

_Loader: Any = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def load_yaml(text: str) -> Any:
    """``yaml.safe_load`` semantics (safe tags only), with the C loader when available."""
    return yaml.load(text, Loader=_Loader)
