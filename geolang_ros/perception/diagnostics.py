"""The perception node's /diagnostics status: input rates, queue, latency and error counts."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geolang_msgs.msg import GraspResult

ERROR_NAMES = {v: k for k, v in vars(GraspResult).items() if k.startswith('ERROR_') and isinstance(v, int)}


@dataclass
class InputCounters:
    """Messages received per input, counted in the subscription callbacks (frame-loss checks use these)."""

    color: int = 0
    depth: int = 0
    camera_info: int = 0
    queries: int = 0
    tool_poses: int = 0
    started: float = field(default_factory=time.monotonic)


def build_diagnostics(
    node_name: str,
    stamp: object,
    counters: InputCounters,
    *,
    frames_synced: int,
    queue_length: int,
    queue_capacity: int,
    busy: bool,
    served: int,
    errors_by_code: dict[int, int],
    last_inference_ms: float,
    last_total_ms: float,
    newest_frame_age_s: float | None,
    max_frame_age_s: float,
    camera_info_seen: bool,
) -> DiagnosticArray:
    status = DiagnosticStatus(name=f'{node_name}: perception', hardware_id='geolang')
    problems = []
    if not camera_info_seen:
        problems.append('no camera_info')
    if newest_frame_age_s is None:
        problems.append('no synced frame')
    elif newest_frame_age_s > max_frame_age_s:
        problems.append(f'frames stale ({newest_frame_age_s:.1f} s)')
    if queue_length >= queue_capacity:
        problems.append('query queue full')
    status.level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
    status.message = ', '.join(problems) or 'ok'
    elapsed = max(time.monotonic() - counters.started, 1e-9)
    values = {
        'color_received': counters.color,
        'depth_received': counters.depth,
        'camera_info_received': counters.camera_info,
        'frames_synced': frames_synced,
        'color_rate_hz': f'{counters.color / elapsed:.2f}',
        'queries_received': counters.queries,
        'tool_poses_received': counters.tool_poses,
        'results_published': served,
        'queue_length': queue_length,
        'queue_capacity': queue_capacity,
        'inference_running': busy,
        'last_inference_ms': f'{last_inference_ms:.1f}',
        'last_total_ms': f'{last_total_ms:.1f}',
        'newest_frame_age_s': '' if newest_frame_age_s is None else f'{newest_frame_age_s:.3f}',
    }
    for code, count in sorted(errors_by_code.items()):
        values[f'errors_{ERROR_NAMES.get(code, code)}'] = count
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array
