"""The result topic's late-join contract (geolang_ros.qos): a caller gets an answer the node sent
before the two had matched; a listener (the driver) never gets an old result; and a stale answer to
a reused id is not taken for the new one."""

from __future__ import annotations

import time

import rclpy
from geolang_msgs.msg import GraspResult
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from geolang_ros.qos import QUERY_QOS, RESULT_CALLER_QOS, RESULT_PUBLISHER_QOS, RESULT_QOS
from geolang_ros.query_client import QUERY_TOPIC, RESULT_TOPIC, QueryClient, QueryTimeoutError, first_fresh


def _spin_until(executor, condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def test_a_caller_joining_after_the_answer_still_gets_it_and_a_listener_does_not(rclpy_context):
    node = rclpy.create_node('result_history_test', context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        publisher = node.create_publisher(GraspResult, RESULT_TOPIC, RESULT_PUBLISHER_QOS)
        publisher.publish(GraspResult(query='the red mug', query_id='early-1'))  # nobody matched yet
        caller, listener = [], []
        node.create_subscription(GraspResult, RESULT_TOPIC, caller.append, RESULT_CALLER_QOS)
        node.create_subscription(GraspResult, RESULT_TOPIC, listener.append, RESULT_QOS)
        assert _spin_until(executor, lambda: caller, 10), 'the caller never got the earlier answer'
        assert [r.query_id for r in caller] == ['early-1']
        publisher.publish(GraspResult(query='the bowl', query_id='later-2'))
        assert _spin_until(executor, lambda: len(caller) == 2 and listener, 10)
        assert [r.query_id for r in listener] == ['later-2']  # no history for listeners
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_stale_answer_to_a_reused_id_is_not_the_answer(rclpy_context):
    node = rclpy.create_node('stale_answer_test', context=rclpy_context)
    try:
        publisher = node.create_publisher(GraspResult, RESULT_TOPIC, RESULT_PUBLISHER_QOS)
        node.create_subscription(String, QUERY_TOPIC, lambda _msg: None, QUERY_QOS)  # hears, never answers
        publisher.publish(GraspResult(query='the red mug', query_id='job-7', success=True))
        time.sleep(1.5)  # older than CLOCK_SKEW_TOLERANCE_S when the new query goes out
        client = QueryClient(node)
        try:
            start = time.monotonic()
            try:
                client.query('the red mug', timeout=3.0, query_id='job-7')
            except QueryTimeoutError as err:
                assert "no result for query id 'job-7'" in str(err)
            else:
                raise AssertionError('the stale answer in the history was taken for the new query')
            assert time.monotonic() - start >= 2.5
            publisher.publish(GraspResult(query='the red mug', query_id='job-8', success=True))
            assert client.query('the red mug', timeout=5.0, query_id='job-8').success  # fresh one arrives
        finally:
            client.destroy()
    finally:
        node.destroy_node()


def test_first_fresh_skips_answers_older_than_the_query():
    old, new = GraspResult(query_id='job-7', message='old'), GraspResult(query_id='job-7', message='new')
    sent = 100_000_000_000
    assert first_fresh([(sent - 5_000_000_000, old)], sent) is None
    assert first_fresh([(sent - 5_000_000_000, old), (sent + 1_000, new)], sent) is new
    # the node's clock may lag the caller's a little: still the answer
    assert first_fresh([(sent - 400_000_000, new)], sent) is new
    assert first_fresh([], sent) is None
