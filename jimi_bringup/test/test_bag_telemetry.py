"""Intra-process telemetry into a bag: a container's batches recorded as the original topics.

A container-like process (a context with the intra-process bus, a publisher on it and the
container's Telemetry) publishes actuator states in-process; the recorder, in its own context,
takes them from the telemetry batches. The bag holds each message once, under its own topic
and type, equal to what was published, and nothing is lost or written twice.
"""

from pathlib import Path
import threading

import pytest
import rclpy
from rclpy.context import Context
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader

from jimi_bringup.bag.recorder import BagRecorder
from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli.testing import wait_until
from jimi_bringup.launching.telemetry import Telemetry
from jimi_common import intra_process as ipc
from jimi_common.executor import make_executor, spin_executor
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]


@pytest.mark.e2e
def test_recorder_writes_the_containers_batches_as_their_topics(
    ros_domain_id: int, tmp_path: Path
) -> None:
    context = Context()
    rclpy.init(context=context)
    bus = ipc.install(context)
    publisher_node = rclpy.create_node('telemetry_source', context=context)
    pub = ipc.create_publisher(
        publisher_node, ActuatorState, '/tele/actuators/hip/state', qos_profile_sensor_data
    )
    local: list[int] = []
    reader_node = rclpy.create_node('telemetry_reader', context=context)
    ipc.create_subscription(
        reader_node, ActuatorState, '/tele/actuators/hip/state',
        lambda m: local.append(m.sequence), qos_profile_sensor_data,
    )  # fmt: skip
    ipc.finalize(context)
    container = rclpy.create_node('tele_container', context=context)
    telemetry = Telemetry(container, bus)
    executor = make_executor('events', context=context)
    executor.add_node(container)
    stop = threading.Event()
    spinner = threading.Thread(target=spin_executor, args=(executor, context, stop), daemon=True)
    spinner.start()
    recorder = BagRecorder(tmp_path / 'bag', ['/tele/actuators/hip/state'], rescan_period=0.05)
    recorder.start()
    sent = [ActuatorState(name='hip', sequence=k + 1, motor_current=0.01 * k) for k in range(300)]
    try:
        assert wait_until(lambda: telemetry.active, timeout=60.0)
        for msg in sent:
            pub.publish(msg)
        assert wait_until(
            lambda: (
                getattr(recorder.summary.topics.get('/tele/actuators/hip/state'), 'written', 0)
                == len(sent)
            ),
            timeout=30.0,
        )
        assert pub.dds.get_subscription_count() == 0  # batches were read, not the topic
    finally:
        summary = recorder.stop()
        stop.set()
        spinner.join(timeout=5.0)
        executor.shutdown()
        telemetry.close()
        for node in (container, reader_node, publisher_node):
            node.destroy_node()
        rclpy.shutdown(context=context)
    assert local == [m.sequence for m in sent]  # in-process delivery, in order
    assert summary.lost == 0 and summary.topics['/tele/actuators/hip/state'].written == len(sent)
    with AnyReader([tmp_path / 'bag'], default_typestore=workspace_typestore()) as reader:
        rows = [
            (conn.topic, conn.msgtype, raw)
            for conn, _, raw in reader.messages()
            if conn.topic == '/tele/actuators/hip/state'
        ]
    assert [r[:2] for r in rows] == [
        ('/tele/actuators/hip/state', 'jimi_msgs/msg/ActuatorState')
    ] * len(sent)
    # (CDR padding bytes are not defined: compare the messages, not the bytes)
    assert [deserialize_message(r[2], ActuatorState) for r in rows] == sent


def test_batch_cdr_is_rclpys_serialization_of_the_message() -> None:
    from rclpy.serialization import serialize_message

    from jimi_bringup.launching import batch_cdr
    from jimi_msgs.msg import MessageBatch  # type: ignore[attr-defined]

    payloads = [b'abc', b'', b'defgh', bytes(range(256))]
    ends, total = [], 0
    for p in payloads:
        total += len(p)
        ends.append(total)
    fields = {
        'sequence': 7, 'dropped': 2, 'topics': ['/a', '/bb/c'], 'types': ['x/msg/A', 'y/msg/B'],
        'topic_index': [0, 1, 1, 0], 'stamps': [1, -2, 3_000_000_000_123, 4], 'ends': ends,
    }  # fmt: skip
    raw = batch_cdr.encode(12_345_678_901, data=b''.join(payloads), **fields)
    msg = deserialize_message(raw, MessageBatch)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    for name, value in fields.items():
        got = getattr(msg, name)
        assert (list(got) if isinstance(value, list) else got) == value, name
    assert bytes(msg.data) == b''.join(payloads)
    decoded = batch_cdr.decode(serialize_message(msg))
    assert decoded.stamp_ns == 12_345_678_901 and decoded.topics == fields['topics']
    assert decoded.topic_index.tolist() == fields['topic_index']
    assert decoded.stamps.tolist() == fields['stamps'] and bytes(decoded.data) == b''.join(
        payloads
    )
    empty = batch_cdr.decode(batch_cdr.encode(0, 0, 0, [], [], [], [], [], b''))
    assert empty.topics == [] and len(empty.ends) == 0
    with pytest.raises(ValueError, match='MessageBatch CDR is malformed'):
        batch_cdr.decode(raw[:-10])
    with pytest.raises(ValueError, match='not little-endian CDR'):
        batch_cdr.decode(b'\x00\x00' + raw[2:])
