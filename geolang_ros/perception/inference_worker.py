"""The inference thread: takes queries first in, first out, so the executor keeps receiving frames."""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable

from geolang_msgs.msg import GraspResult

from geolang_ros.perception.query_processor import QueryOutcome, QueryProcessor
from geolang_ros.perception.query_queue import PendingQuery, QueryQueue, QueueFullError
from geolang_ros.perception.result_building import error_result

log = logging.getLogger(__name__)


class InferenceWorker:
    """Owns the bounded queue and one daemon thread. Every submitted query gets exactly one reply."""

    def __init__(self, processor: QueryProcessor, queue_size: int) -> None:
        self.processor = processor
        self.queue = QueryQueue(queue_size)
        self.errors_by_code: collections.Counter[int] = collections.Counter()
        self.served = 0
        self.last_inference_ms = 0.0
        self.last_total_ms = 0.0
        self.busy = False
        self._thread = threading.Thread(target=self._loop, name='geolang-inference', daemon=True)
        self._stopping = False

    def start(self) -> None:
        self._thread.start()

    def submit(
        self, text: str, query_id: str, timeout_s: float, reply: Callable[[QueryOutcome], None]
    ) -> None:
        """Queue a query; empty queries and a full queue are answered at once, on the caller's thread."""
        query = PendingQuery(text=text, query_id=query_id, timeout_s=timeout_s, reply=reply)
        if not text.strip():
            self._reply_error(
                query, GraspResult.ERROR_EMPTY_QUERY, 'empty query: send a description of the object'
            )
            return
        try:
            self.queue.put(query)
        except QueueFullError as err:
            self._reply_error(
                query, GraspResult.ERROR_QUEUE_FULL, f'{err}; query rejected, send it again later'
            )

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop after the query in progress; queries still waiting get an error result."""
        self._stopping = True
        self.queue.close()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        for query in self.queue.drain():
            self._reply_error(query, GraspResult.ERROR_INFERENCE, 'perception node shutting down')

    def _loop(self) -> None:
        while not self._stopping:
            query = self.queue.get(timeout=0.5)
            if query is None:
                continue
            self.busy = True
            try:
                outcome = self.processor.process(query)
            except Exception as err:  # a bug must not leave a query unanswered
                log.exception('query %s failed', query.query_id)
                outcome = QueryOutcome(
                    error_result(
                        query.text,
                        query.query_id,
                        GraspResult.ERROR_INFERENCE,
                        f'{type(err).__name__}: {err}',
                    )
                )
            finally:
                self.busy = False
            self.last_inference_ms = outcome.result.inference_time_ms or self.last_inference_ms
            self._deliver(query, outcome)

    def _reply_error(self, query: PendingQuery, code: int, message: str) -> None:
        result = error_result(query.text, query.query_id, code, message)
        result.total_time_ms = (time.monotonic() - query.received_monotonic) * 1e3
        self._deliver(query, QueryOutcome(result))

    def _deliver(self, query: PendingQuery, outcome: QueryOutcome) -> None:
        self.served += 1
        self.last_total_ms = outcome.result.total_time_ms
        if not outcome.result.success:
            self.errors_by_code[outcome.result.error_code] += 1
        try:
            query.reply(outcome)
        except Exception:  # publishing can fail during shutdown
            log.exception('could not deliver the result of query %s', query.query_id)
