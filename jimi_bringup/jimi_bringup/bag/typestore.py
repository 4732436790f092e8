"""The rosbags type store of the workspace: standard types plus every .msg of the ament index.

jimi_msgs are always registered from their ``.msg`` text in ``share/jimi_msgs/msg`` (the
single source of truth; no generated copy). Any other type that rosbags' Jazzy store lacks is
looked up the same way (``share/<package>/msg/<Name>.msg``), with its dependencies.
"""

from __future__ import annotations

from pathlib import Path
import re

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from jimi_bringup.cli import ament
from jimi_bringup.cli.errors import UnknownPackageError, UnknownTypeError

ALWAYS_FROM_MSG = ('jimi_msgs',)
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z]\w*/)?([A-Z]\w*)(\[[^\]]*\])?\s+\w+')


def _msg_path(msgtype: str) -> Path:
    pkg, _, name = msgtype.split('/')
    try:
        path = ament.share_dir(pkg) / 'msg' / f'{name}.msg'
    except UnknownPackageError:
        raise UnknownTypeError(f'type {msgtype!r}: package {pkg!r} is not installed') from None
    if not path.is_file():
        raise UnknownTypeError(f'type {msgtype!r}: no {path}') from None
    return path


def _dependencies(pkg: str, text: str) -> set[str]:
    deps = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0]
        match = _FIELD_TYPE.match(line)
        if match is None or '=' in line:
            continue
        dep_pkg = match.group(1)[:-1] if match.group(1) else pkg
        name = match.group(2)
        if dep_pkg == pkg and name == 'Header' and match.group(1) is None:
            dep_pkg = 'std_msgs'
        deps.add(f'{dep_pkg}/msg/{name}')
    return deps


def ensure_type(store: Typestore, msgtype: str) -> None:
    """Register ``msgtype`` (``pkg/msg/Name``) and its dependencies from the ament index."""
    pending = [msgtype]
    while pending:
        current = pending.pop()
        if current in store.fielddefs:
            continue
        path = _msg_path(current)
        text = path.read_text()
        missing = [
            d for d in _dependencies(current.split('/')[0], text) if d not in store.fielddefs
        ]
        store.register(get_types_from_msg(text, current))
        pending.extend(missing)


def workspace_typestore() -> Typestore:
    """A fresh Jazzy type store with jimi_msgs (from their .msg files) registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for pkg in ALWAYS_FROM_MSG:
        try:
            msg_dir = ament.share_dir(pkg) / 'msg'
        except UnknownPackageError:
            continue
        types = {}
        for path in sorted(msg_dir.glob('*.msg')):
            types.update(get_types_from_msg(path.read_text(), f'{pkg}/msg/{path.stem}'))
        store.register(types)
    return store
