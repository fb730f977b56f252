"""Query ids, the node's half of the rule in :mod:`geolang_ros.query_client`.

A String query's id is the caller's (``"[id=XYZ] text"``) or ``q<N>``, where N counts the String
queries received, from 1, in order of arrival. Service calls without an id get ``s<N>``.
"""

from __future__ import annotations

import itertools
import threading

from geolang_ros.query_client import parse_query


class QueryIdAssigner:
    def __init__(self) -> None:
        self._topic = itertools.count(1)
        self._service = itertools.count(1)
        self._lock = threading.Lock()

    def for_topic(self, raw: str) -> tuple[str, str]:
        """(query text, query id) of one std_msgs/String payload."""
        text, caller_id = parse_query(raw)
        with self._lock:
            number = next(self._topic)
        return text, caller_id or f'q{number}'

    def for_service(self, caller_id: str) -> str:
        if caller_id.strip():
            return caller_id
        with self._lock:
            return f's{next(self._service)}'
