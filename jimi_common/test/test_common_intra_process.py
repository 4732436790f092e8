"""The intra-process bus: in-process delivery, DDS only for outside subscribers, error contract."""

import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Int32

from jimi_common import intra_process as ipc


@pytest.fixture
def context(ros_domain_id):
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _node(context, name):
    return rclpy.create_node(name, context=context, start_parameter_services=False)


def test_a_composed_publish_runs_the_subscribers_chain_in_the_publishing_call(context):
    ipc.install(context)
    a, b, c = _node(context, 'a'), _node(context, 'b'), _node(context, 'c')
    order = []
    pub_ab = ipc.create_publisher(a, Int32, 'ab', 10)
    pub_bc = ipc.create_publisher(b, Int32, 'bc', 10)

    def on_ab(msg):
        order.append(('b', msg.data))
        pub_bc.publish(Int32(data=msg.data + 1))  # b publishes in turn: depth first
        order.append(('b done', msg.data))

    ipc.create_subscription(b, Int32, 'ab', on_ab, 10)
    ipc.create_subscription(c, Int32, 'bc', lambda m: order.append(('c', m.data)), 10)
    ipc.finalize(context)
    pub_ab.publish(Int32(data=1))
    assert order == [('b', 1), ('c', 2), ('b done', 1)]
    # no DDS reader was made for a topic a co-located node publishes
    assert a.count_subscribers('/ab') == 0 and pub_ab.get_subscription_count() == 1


def test_outside_subscribers_get_the_messages_over_dds(context):
    bus = ipc.install(context)
    node = _node(context, 'inside')
    pub = ipc.create_publisher(node, Int32, 'out', 10)
    ipc.finalize(context)
    outside_ctx = Context()
    rclpy.init(context=outside_ctx)
    try:
        outside = _node(outside_ctx, 'outside')
        got = []
        outside.create_subscription(Int32, 'out', lambda m: got.append(m.data), 10)
        deadline = time.monotonic() + 20.0
        while pub.dds.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        pub._checked = -1e9  # re-read the DDS subscriber count now
        for k in range(5):
            pub.publish(Int32(data=k))
        executor = SingleThreadedExecutor(context=outside_ctx)
        executor.add_node(outside)
        deadline = time.monotonic() + 20.0
        while len(got) < 5 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert got == [0, 1, 2, 3, 4]
    finally:
        rclpy.shutdown(context=outside_ctx)
    assert bus.subscriptions('/out') == []


def test_a_topic_nobody_here_publishes_stays_a_dds_subscription(context):
    ipc.install(context)
    node = _node(context, 'listener')
    sub = ipc.create_subscription(node, Int32, 'from_outside', lambda m: None, 10)
    assert sub.dds is None
    ipc.finalize(context)
    assert sub.dds is not None and node.count_subscribers('/from_outside') == 1
    # a publisher made later here (a lifecycle node configuring) takes over: no DDS reader
    late_node = _node(context, 'late')
    late = ipc.create_publisher(late_node, Int32, 'from_outside', 10)
    assert sub.dds is None and node.count_subscribers('/from_outside') == 0
    ipc.destroy_publisher(late_node, late)
    assert sub.dds is not None  # back to DDS once the local publisher is gone


def test_a_raising_callback_is_counted_and_does_not_reach_the_publisher(context):
    bus = ipc.install(context)
    node = _node(context, 'faulty')
    seen = []

    def bad(msg):
        if msg.data == 2:
            raise ValueError('bad sample')
        seen.append(msg.data)

    sub = ipc.create_subscription(node, Int32, 'x', bad, 10)
    pub = ipc.create_publisher(node, Int32, 'x', 10)
    ipc.finalize(context)
    for k in range(4):
        pub.publish(Int32(data=k))  # does not raise
    assert seen == [0, 1, 3]
    assert (sub.errors, sub.delivered) == (1, 3) and 'ValueError: bad sample' in sub.last_error
    assert bus.report()['/x'] == {
        'subscriptions': 1,
        'delivered': 3,
        'superseded': 0,
        'errors': 1,
        'dds': 0,
    }
    bus.close()
    pub.publish(Int32(data=9))
    assert seen == [0, 1, 3]  # a closing container delivers nothing more


def test_alone_the_helpers_are_rclpys_own(context):
    node = _node(context, 'alone')
    pub = ipc.create_publisher(node, Int32, 'plain', 10)
    assert type(pub).__name__ == 'Publisher'
    sub = ipc.create_subscription(node, Int32, 'plain', lambda m: None, 10)
    assert type(sub).__name__ == 'Subscription'


def _lanes_graph(context, runner):
    """One publisher and a subscriber in each lane; returns (bus, pub, subs, order)."""
    bus = ipc.install(context)
    if runner is not None:
        bus.set_runner(runner)
    node = _node(context, 'lanes')
    order = []

    def record(lane):
        return lambda m: order.append((lane, m.data))

    subs = {
        lane: ipc.create_subscription(node, Int32, 'x', record(lane), 10, lane=value)
        for lane, value in (('in_call', ipc.IN_CALL), ('monitor', ipc.MONITOR),
                            ('control', ipc.CONTROL))
    }  # fmt: skip
    pub = ipc.create_publisher(node, Int32, 'x', 10)
    ipc.finalize(context)
    return bus, pub, subs, order


def test_heavy_lanes_wait_for_the_runner_newest_message_control_before_monitor(context):
    wakes = []
    bus, pub, subs, order = _lanes_graph(context, lambda: wakes.append(1))
    for k in range(3):
        pub.publish(Int32(data=k))
    # the publishing call ran only the in-call subscriber; each fill woke the runner
    assert order == [('in_call', 0), ('in_call', 1), ('in_call', 2)]
    assert len(wakes) == 6
    assert bus.run_pending() is True  # the monitor slot still waits
    pub.publish(Int32(data=3))  # refills the control slot: it runs before the older monitor
    assert bus.run_pending() is True
    assert bus.run_pending() is False
    assert bus.run_pending() is False  # nothing left
    assert order[3:] == [('control', 2), ('in_call', 3), ('control', 3), ('monitor', 3)]
    # KEEP_LAST 1: the replaced messages are counted, never run
    assert (subs['control'].superseded, subs['monitor'].superseded) == (2, 3)
    assert bus.report()['/x']['superseded'] == 5


def test_without_a_runner_every_lane_is_delivered_in_the_call(context):
    bus, pub, _, order = _lanes_graph(context, None)
    pub.publish(Int32(data=7))
    assert sorted(order) == [('control', 7), ('in_call', 7), ('monitor', 7)]
    assert bus.run_pending() is False


def test_nothing_reaches_a_node_before_the_container_finalized_it(context):
    bus = ipc.install(context)
    node = _node(context, 'early')
    got = []
    ipc.create_subscription(node, Int32, 'x', lambda m: got.append(m.data), 10)
    pub = ipc.create_publisher(node, Int32, 'x', 10)
    pub.publish(Int32(data=1))  # e.g. a driver streaming while the estimator is being built
    assert got == [] and bus.unready == 1
    ipc.finalize(context)
    pub.publish(Int32(data=2))
    assert got == [2]


def test_an_unknown_lane_is_refused_with_the_allowed_ones(context):
    node = _node(context, 'bad_lane')
    with pytest.raises(ValueError, match=r'lane = 5: allowed IN_CALL \(0\), CONTROL \(1\)'):
        ipc.create_subscription(node, Int32, 'x', lambda m: None, 10, lane=5)
