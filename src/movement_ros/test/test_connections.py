"""InputWatch, the nodes' ``~/ready`` and the ReadyWatch that reads it, against real DDS in one process, on a
domain of the test's own (conftest.py, loopback only)."""

import os
import time

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')


@pytest.fixture
def context(ros_env):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    yield ctx
    rclpy.shutdown(context=ctx)


def _spin_until(executor, cond, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end and not cond():
        executor.spin_once(timeout_sec=0.05)
    return cond()


def test_connected_only_once_every_watched_subscription_has_a_publisher(context):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Bool, String

    from movement_ros.connections import InputWatch

    topic_a, topic_b = f'watch_a_{os.getpid()}', f'watch_b_{os.getpid()}'
    watcher = rclpy.create_node('watcher', context=context)
    talker = rclpy.create_node('talker', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(watcher)
    executor.add_node(talker)
    try:
        subs = [watcher.create_subscription(String, topic_a, lambda m: None, 10),
                watcher.create_subscription(Bool, topic_b, lambda m: None, 10)]
        watch = InputWatch(watcher, subs, period_s=0.02)
        talker.create_publisher(String, topic_a, 10)
        assert _spin_until(executor, lambda: watch.unmatched() == [f'/{topic_b}'], 10.0), watch.unmatched()
        _spin_until(executor, lambda: watch.connected, 0.5)
        assert not watch.connected  # one of two inputs is not enough
        talker.create_publisher(Bool, topic_b, 10)
        assert _spin_until(executor, lambda: watch.connected, 10.0), watch.unmatched()
    finally:
        executor.shutdown()
        watcher.destroy_node()
        talker.destroy_node()


def test_nothing_to_watch_is_connected_at_once(context):
    from movement_ros.connections import InputWatch

    node = rclpy.create_node('lonely', context=context)
    try:
        assert InputWatch(node, []).connected
    finally:
        node.destroy_node()


def test_ready_watch_sees_a_node_turn_ready_and_only_then(context, ros_env):
    """A node's ``~/ready`` is latched: a watch that starts late still gets it; false until the node sets it."""
    from movement_ros.connections import ReadyFlag, ReadyWatch, ensure_ready_flag

    late = rclpy.create_node('late_node', context=context)
    built = rclpy.create_node('built_node', context=context)
    try:
        late.ready_flag = ReadyFlag(late)        # a node that says when it is ready (a recognizer: once connected)
        assert ensure_ready_flag(late) is late.ready_flag and not late.ready_flag.value
        assert ensure_ready_flag(built).value    # any other node: ready once built
        with ReadyWatch(ros_env) as watch:
            assert watch.wait(['built_node', 'late_node'], 5.0) == ['late_node']   # latched, seen though late
            assert watch.wait(['late_node'], 1.0) == ['late_node']
            late.ready_flag.set()
            assert watch.wait(['late_node'], 30.0) == []
            assert watch.wait(['nobody'], 0.2) == ['nobody']
    finally:
        late.destroy_node()
        built.destroy_node()
