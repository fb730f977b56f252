"""Grading the demo's pick: the simulator's command log, the descend MovL and the 2 cm rule."""

from __future__ import annotations

import json

import numpy as np
import pytest

from geolang_ros.demo.grading import (
    TOLERANCE_M,
    LoggedCommand,
    descend_command,
    pick_error,
    pose_of,
    read_command_log,
)


def _log(tmp_path, lines):
    path = tmp_path / 'commands.jsonl'
    path.write_text(''.join(json.dumps(line) + '\n' for line in lines))
    return path


def test_the_descend_is_the_first_movl_after_the_query(tmp_path):
    sent = [
        (1.0, 'MovL(pose={1,2,3,180,0,0})'),  # before the query
        (5.0, 'MovJ(pose={400,0,200,180,0,10},user=0)'),
        (6.0, 'movl(pose={412.5,-20,35.25,180,0,10},a=50)'),  # names are case-insensitive on the wire
        (7.0, 'MovL(pose={412.5,-20,185.25,180,0,10})'),
    ]
    path = _log(tmp_path, [{'time': t, 'connection': 1, 'command': c, 'reply': '0,{},'} for t, c in sent])
    commands = read_command_log(path)
    assert [c.name for c in commands] == ['MovL', 'MovJ', 'movl', 'MovL']
    descend = descend_command(commands, after=4.0)
    assert descend is commands[2]
    assert pose_of(descend) == (412.5, -20.0, 35.25, 180.0, 0.0, 10.0)
    assert descend_command(commands, after=8.0) is None


def test_a_broken_log_line_names_the_file_and_line(tmp_path):
    path = tmp_path / 'commands.jsonl'
    path.write_text('{"time": 1, "connection": 1, "command": "EnableRobot()", "reply": "0,{},"}\nnot json\n')
    with pytest.raises(ValueError, match=r'commands\.jsonl:2'):
        read_command_log(path)
    assert read_command_log(tmp_path / 'missing.jsonl') == []
    with pytest.raises(ValueError, match='no pose'):
        pose_of(LoggedCommand(0.0, 1, 'MovJ(joint={0,0,0,0,0,0})', ''))


def test_pick_error_is_the_distance_to_the_nearest_vertical_grasp_segment():
    centres = np.array([[0.40, 0.00, 0.02], [0.45, 0.05, 0.02]])
    top = 0.06
    inside = pick_error([0.405, 0.0, 0.05], centres, top)  # 5 mm off, at a height between tips and top
    assert inside.z_m == 0.0 and inside.xy_m == pytest.approx(0.005)
    assert inside.within_tolerance
    above = pick_error([0.45, 0.05, 0.09], centres, top)  # over the second grasp, 3 cm above the top
    assert above.xy_m == pytest.approx(0.0, abs=1e-12) and above.z_m == pytest.approx(0.03)
    assert not above.within_tolerance
    below = pick_error([0.40, 0.012, 0.005], centres, top)  # under the fingertips
    assert below.distance_m == pytest.approx(np.hypot(0.012, 0.015))
    assert below.distance_m <= TOLERANCE_M
    far = pick_error([0.30, 0.0, 0.03], centres, top)
    assert far.distance_m == pytest.approx(0.10) and not far.within_tolerance
    with pytest.raises(ValueError, match='no ground-truth grasps'):
        pick_error([0, 0, 0], np.zeros((0, 3)), top)
