"""Board codecs by name: the entry-point group, and the driver unchanged on a different codec."""

from collections.abc import Iterator
import dataclasses
from pathlib import Path
import socket
import time

import pytest

from jimi_description.params import load_robot
from jimi_driver.driver_core import BoardSample, DriverCore, DriverSettings
from jimi_driver.errors import ConfigError, DecodeError
from jimi_hardware import codec as codecs
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import default_path, load_boards
from jimi_hardware.board_emulator_core import EmulatedBoard, FaultConfig
from jimi_hardware.safety import CommandRequest

HERE = Path(__file__).parent
CONFIG = default_path('boards_sim.yaml')
ENTRY_POINTS = """[jimi_hardware.board_codecs]
json_test = json_board_codec:CODEC
not_a_codec = json_board_codec:PREFIX
"""
PACKETS = [
    proto.Discover(0xFFFF, 7),
    proto.Announce(2, (1, 2, 3), 1, 8192, 4096, 1000, 7),
    proto.SessionStart(2, 9, 1000, 50, 20.0, 0.875, 42.0, 46.0, 500),
    proto.SessionAck(2, 9, 0),
    proto.Status(2, 9, 11, 123456, -5, 17, 1.5, 42.0, 0.25, -3.0, 3, 1, 0, 10),
    proto.Command(2, 9, 12, 3, 0.125, 20.0, 0.875, 42.0, 11),
    proto.Heartbeat(2, 9, 13, 99),
    proto.SessionEnd(2, 9),
]


@pytest.fixture
def json_codec(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    """The test codec installed as a package would install it: an entry point in metadata."""
    dist = tmp_path / 'jimi_json_codec-0.1.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: jimi-json-codec\nVersion: 0.1\n')
    (dist / 'entry_points.txt').write_text(ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.syspath_prepend(str(HERE))  # json_board_codec.py
    return codecs.load_codec('json_test')


def test_codecs_are_found_by_name_and_round_trip_every_packet(json_codec: object) -> None:
    assert {'jimi_v1', 'json_test'} <= set(codecs.available())
    v1 = codecs.load_codec('jimi_v1')
    for packet in PACKETS:
        for codec in (v1, json_codec):
            assert codec.decode(codec.encode(packet)) == packet  # type: ignore[attr-defined]
        assert json_codec.encode(packet) != v1.encode(packet)  # type: ignore[attr-defined]
    status = json_codec.encode(PACKETS[4])  # type: ignore[attr-defined]
    for bad, reason in (
        (status[:-1] + b'0', DecodeError.CRC),
        (b'XSONB' + status[5:], DecodeError.MAGIC),
        (v1.encode(PACKETS[4]), DecodeError.MAGIC),
        (b'JSON', DecodeError.SHORT),
    ):
        with pytest.raises(DecodeError) as err:
            json_codec.decode(bad)  # type: ignore[attr-defined]
        assert err.value.reason == reason


def test_an_unknown_or_broken_codec_is_refused_naming_what_is_there(json_codec: object) -> None:
    with pytest.raises(ConfigError, match=r"codec = 'iit'.*available: \['jimi_v1', 'json_test'"):
        codecs.load_codec('iit')
    with pytest.raises(ConfigError, match='lacks encode, max_packet_size'):  # bytes: no encode
        codecs.load_codec('not_a_codec')
    with pytest.raises(ConfigError, match="codec = 'iit'"):
        DriverCore({}, load_robot('as_built'), DriverSettings(codec='iit'))


@pytest.fixture
def json_rig(json_codec: object) -> Iterator[tuple[DriverCore, dict, dict]]:
    """Two emulated boards speaking the test codec, and the driver told to speak it too."""
    boards = {
        name: EmulatedBoard(k + 1, codec=json_codec, status_log=5000)  # type: ignore[arg-type]
        for k, name in enumerate(('hip', 'knee'))
    }
    configs = {
        name: dataclasses.replace(cfg, port=boards[name].address[1])
        for name, cfg in load_boards(CONFIG).items()
    }
    samples: dict[str, list[BoardSample]] = {'hip': [], 'knee': []}
    settings = DriverSettings(
        host_address='127.0.0.1', host_port=0, allow_uncalibrated=True, codec='json_test'
    )
    core = DriverCore(
        configs, load_robot('as_built'), settings, on_sample=lambda s: samples[s.name].append(s)
    )
    for board in boards.values():
        board.start()
    core.open()
    core.activate()
    yield core, boards, samples
    core.close()
    for board in boards.values():
        board.stop()


def test_the_driver_runs_unchanged_on_a_different_codec(json_rig) -> None:
    core, boards, samples = json_rig
    assert core.codec.name == 'json_test'
    ok, message = core.arm(True)
    assert ok, message
    end = time.monotonic() + 5.0
    while time.monotonic() < end and min(len(s) for s in samples.values()) < 300:
        core.set_command('hip', CommandRequest(proto.Mode.DUTY, 0.2, received=core.clock()))
        time.sleep(0.01)
    for name, board in boards.items():
        assert len(samples[name]) >= 300, name  # sessions opened, statuses decoded, published
        assert board.counters.decode_errors == 0
        sequences = [s.sequence for s in samples[name]]
        assert sequences == sorted(set(sequences))
    duty = [
        r.packet for r in boards['hip'].received(proto.Command) if r.packet.mode == proto.Mode.DUTY
    ]
    assert duty and all(c.setpoint == pytest.approx(0.2) for c in duty)
    assert boards['hip'].status_log()[-1].applied_duty == pytest.approx(0.2)
    core.set_estop(True)  # the safety path is the driver's, whatever the wire format
    time.sleep(0.1)
    assert boards['hip'].status_log()[-1].applied_duty == 0.0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:  # a jimi_v1 datagram
        stranger.sendto(proto.encode(PACKETS[0]), core.address)
        time.sleep(0.1)
    assert core.unknown_senders['127.0.0.1'] >= 1  # counted, not decoded, nothing broke


def test_wrong_version_faults_are_refused_on_another_codec(json_codec: object) -> None:
    with pytest.raises(ValueError, match='wrong_version is a jimi_v1 packet'):
        EmulatedBoard(1, codec=json_codec, faults=FaultConfig(wrong_version=0.1))  # type: ignore[arg-type]
