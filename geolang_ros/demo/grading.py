"""Did the pick land? The simulator's command log, the descend target, and its distance to the truth.

The driver's pick sequence sends MovJ (pre-grasp), ToolDO (open), **MovL (descend)**, ToolDO (close),
MovL (lift), MovJ + ToolDO (drop off), MovJ (home). The descend MovL's pose, mm in the base frame
(user 0, tool 0 = flange; the demo's tcp_offset is 0, so the flange goes to the grasp centre), is the
commanded grasp.

Tolerance (stated in the demo output): a top-down grasp closes on the object at any height between the
fingertips' depth and the object's top, so each true grasp of the target is a vertical segment, from
its centre (fingertip height, the generator's annotation) up to the target's top. The pick error is the
3D distance from the commanded grasp point to the nearest such segment; it splits into a horizontal
(xy) part and a vertical (z) part, 0 when z lies between fingertip height and top. The pick lands when
the error is at most 2 cm.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TOLERANCE_M = 0.02
_POSE_ARG = re.compile(r'pose=\{([^}]*)\}')


@dataclass(frozen=True)
class LoggedCommand:
    """One command the simulator received: wall time (s), connection number, text and reply."""

    time: float
    connection: int
    text: str
    reply: str

    @property
    def name(self) -> str:
        return self.text.split('(', 1)[0].strip()


@dataclass(frozen=True)
class PickError:
    commanded_m: np.ndarray  # descend target, base frame
    nearest_m: np.ndarray  # nearest point of the target's true grasp segments
    xy_m: float
    z_m: float

    @property
    def distance_m(self) -> float:
        return float(np.hypot(self.xy_m, self.z_m))

    @property
    def within_tolerance(self) -> bool:
        return self.distance_m <= TOLERANCE_M


def read_command_log(path: str | Path) -> list[LoggedCommand]:
    """The simulator's ``--record`` file (JSON lines); a missing file is an empty log."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            item = json.loads(line)
            out.append(LoggedCommand(float(item['time']), int(item['connection']), str(item['command']),
                                     str(item['reply'])))  # fmt: skip
        except (ValueError, KeyError, TypeError) as err:
            msg = f'{path}:{number}: not a simulator command record ({err})'
            raise ValueError(msg) from None
    return out


def pose_of(command: LoggedCommand) -> tuple[float, ...]:
    """The ``pose={x,y,z,rx,ry,rz}`` argument (mm, deg) of a MovJ/MovL command."""
    match = _POSE_ARG.search(command.text)
    if match is None:
        msg = f'no pose={{...}} argument in {command.text!r}'
        raise ValueError(msg)
    values = tuple(float(v) for v in match.group(1).split(','))
    if len(values) != 6:
        msg = f'pose argument of {command.text!r} has {len(values)} values, expected 6'
        raise ValueError(msg)
    return values


def descend_command(commands: list[LoggedCommand], after: float = 0.0) -> LoggedCommand | None:
    """The first MovL received at or after wall time ``after`` (the descend of the pick), if any."""
    return next((c for c in commands if c.time >= after and c.name.lower() == 'movl'), None)


def pick_error(commanded_m: np.ndarray, grasp_centres_m: np.ndarray, top_z_m: float) -> PickError:
    """Distance of the commanded grasp to the nearest vertical grasp segment (see the module docstring)."""
    commanded_m = np.asarray(commanded_m, dtype=float)
    centres = np.asarray(grasp_centres_m, dtype=float).reshape(-1, 3)
    if not len(centres):
        msg = 'the target has no ground-truth grasps'
        raise ValueError(msg)
    best: PickError | None = None
    for centre in centres:
        z = float(np.clip(commanded_m[2], centre[2], max(centre[2], top_z_m)))
        nearest = np.array([centre[0], centre[1], z])
        candidate = PickError(
            commanded_m,
            nearest,
            float(np.hypot(*(commanded_m[:2] - centre[:2]))),
            float(abs(commanded_m[2] - z)),
        )
        if best is None or candidate.distance_m < best.distance_m:
            best = candidate
    assert best is not None
    return best
