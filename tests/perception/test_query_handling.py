"""Query queue, query ids and the worker's exactly-one-result guarantee (no ROS graph needed)."""

from __future__ import annotations

import threading
import time

import pytest
from geolang_msgs.msg import GraspResult

from geolang_ros.perception.inference_worker import InferenceWorker
from geolang_ros.perception.query_ids import QueryIdAssigner
from geolang_ros.perception.query_processor import QueryOutcome
from geolang_ros.perception.query_queue import PendingQuery, QueryQueue, QueueFullError


def _pending(text: str) -> PendingQuery:
    return PendingQuery(text=text, query_id=text, timeout_s=0.1, reply=lambda _outcome: None)


def test_queue_is_fifo_and_bounded():
    queue = QueryQueue(2)
    queue.put(_pending('a'))
    queue.put(_pending('b'))
    with pytest.raises(QueueFullError, match='full'):
        queue.put(_pending('c'))
    assert [queue.get(0).text, queue.get(0).text] == ['a', 'b']
    assert queue.get(0.01) is None


def test_queue_rejects_a_zero_capacity():
    with pytest.raises(ValueError, match='queue_size'):
        QueryQueue(0)


def test_ids_follow_the_query_client_rule():
    ids = QueryIdAssigner()
    assert ids.for_topic('the red mug') == ('the red mug', 'q1')
    assert ids.for_topic('[id=cli-7.a] the blue bowl') == ('the blue bowl', 'cli-7.a')
    assert ids.for_topic('  the cup ') == ('the cup', 'q3')  # N counts every String received
    assert ids.for_service('') == 's1'
    assert ids.for_service('mine') == 'mine'


class _BlockingProcessor:
    """Holds each query until released, to fill the queue deterministically."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.started = threading.Event()

    def process(self, query: PendingQuery) -> QueryOutcome:
        self.started.set()
        self.release.wait(5)
        if query.text == 'explode':
            raise RuntimeError('boom')
        result = GraspResult(query=query.text, query_id=query.query_id, success=True)
        return QueryOutcome(result)


def test_worker_answers_every_query_once_including_overflow_and_failures():
    processor = _BlockingProcessor()
    worker = InferenceWorker(processor, queue_size=1)
    results: list[GraspResult] = []
    lock = threading.Lock()

    def reply(outcome: QueryOutcome) -> None:
        with lock:
            results.append(outcome.result)

    worker.start()
    try:
        worker.submit('explode', 'q1', 1.0, reply)
        assert processor.started.wait(5)
        worker.submit('second', 'q2', 1.0, reply)  # waits in the queue
        worker.submit('third', 'q3', 1.0, reply)  # overflows
        worker.submit('   ', 'q4', 1.0, reply)  # empty
        processor.release.set()
        deadline = time.monotonic() + 5
        while len(results) < 4 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        worker.stop()
    by_id = {r.query_id: r for r in results}
    assert sorted(by_id) == ['q1', 'q2', 'q3', 'q4'] and len(results) == 4
    assert by_id['q1'].error_code == GraspResult.ERROR_INFERENCE and 'boom' in by_id['q1'].message
    assert by_id['q2'].success
    assert by_id['q3'].error_code == GraspResult.ERROR_QUEUE_FULL and 'full' in by_id['q3'].message
    assert by_id['q4'].error_code == GraspResult.ERROR_EMPTY_QUERY


def test_stop_answers_queries_still_waiting():
    processor = _BlockingProcessor()
    worker = InferenceWorker(processor, queue_size=3)
    results: list[GraspResult] = []
    worker.start()
    worker.submit('first', 'q1', 1.0, lambda o: results.append(o.result))
    assert processor.started.wait(5)
    worker.submit('second', 'q2', 1.0, lambda o: results.append(o.result))
    threading.Timer(0.2, processor.release.set).start()
    worker.stop()
    assert sorted(r.query_id for r in results) == ['q1', 'q2']
    assert next(r for r in results if r.query_id == 'q2').message == 'perception node shutting down'
