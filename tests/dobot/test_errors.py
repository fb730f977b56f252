"""ErrorID -> typed exception, with the documented meanings (spec §3.4)."""

from __future__ import annotations

import pytest

from geolang_ros.dobot import errors as e


@pytest.mark.parametrize(
    ('error_id', 'cls', 'words'),
    [
        (-1, e.ExecutionFailedError, 'execution failed'),
        (-2, e.AlarmActiveError, 'alarm'),
        (-3, e.EmergencyStopError, 'emergency-stop'),
        (-4, e.PoweredOffError, 'powered off'),
        (-5, e.ScriptRunningError, 'script is running'),
        (-7, e.ScriptPausedError, 'paused'),
        (-10000, e.UnknownCommandError, 'does not exist'),
        (-20000, e.ParameterCountError, 'number of parameters'),
        (-30001, e.ParameterError, 'required parameter 1 has the wrong type'),
        (-40002, e.ParameterError, 'required parameter 2 is out of range'),
        (-50001, e.ParameterError, 'optional parameter 1 has the wrong type'),
        (-60003, e.ParameterError, 'optional parameter 3 is out of range'),
        (-99, e.ControllerError, 'undocumented'),
    ],
)
def test_error_ids_map_to_typed_exceptions_with_their_meaning(error_id, cls, words):
    err = e.controller_error(error_id, 'MovJ(pose={1,2,3,4,5,6})', 'reply')
    assert type(err) is cls
    assert err.error_id == error_id and err.command.startswith('MovJ')
    assert words in str(err) and str(error_id) in str(err)


def test_parameter_errors_say_which_parameter_and_kind():
    err = e.controller_error(-60002)
    assert (err.index, err.optional, err.kind) == (2, True, 'range')
    err = e.controller_error(-30001)
    assert (err.index, err.optional, err.kind) == (1, False, 'type')
