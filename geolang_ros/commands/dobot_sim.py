"""``geolang dobot-sim``: run the DOBOT Nova 2 controller simulator until Ctrl-C.

Binds 127.0.0.1 unless ``--host`` says otherwise, on the real controller's ports by default
(29999 dashboard, 30004 and 30005 feedback).
"""

from __future__ import annotations

import argparse
import signal
import threading

from geolang_ros.dobot.simulator import CORRUPTION_MODES, ControllerSimulator


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--host', default='127.0.0.1', help='address to bind (default: loopback only)')
    parser.add_argument(
        '--ports',
        type=int,
        nargs=3,
        default=(29999, 30004, 30005),
        metavar=('DASHBOARD', 'FEEDBACK', 'SLOW'),
        help='dashboard, 8 ms feedback and 200 ms feedback ports (0 = any free port)',
    )
    parser.add_argument('--time-scale', type=float, default=1.0, help='controller seconds per real second')
    parser.add_argument(
        '--not-tcp', action='store_true', help='start outside TCP mode (needs RequestControl())'
    )
    parser.add_argument('--powered-off', action='store_true', help='start powered off (needs PowerOn())')
    parser.add_argument('--enabled', action='store_true', help='start enabled (RobotMode 5)')
    parser.add_argument('--power-on-s', type=float, default=10.0, help='how long PowerOn() takes')
    parser.add_argument('--table-z', type=float, default=0.0, help='table height in the base frame, mm')
    parser.add_argument('--error-id-format', choices=('nested', 'flat'), default='nested')
    parser.add_argument('--record', metavar='FILE', help='append every received command to FILE (JSON lines)')
    faults = parser.add_argument_group('fault injection')
    faults.add_argument('--reply-delay', type=float, default=0.0, help='delay every reply by SECONDS')
    faults.add_argument('--drop-after', type=int, help='drop the connection instead of replying to command N')
    faults.add_argument(
        '--inject-error',
        action='append',
        default=[],
        metavar='NAME=ID',
        help='answer the next command NAME with ErrorID ID (repeatable), e.g. MovJ=-2',
    )
    faults.add_argument(
        '--alarm-mid-motion', type=float, metavar='PROGRESS', help='alarm at this fraction (0-1)'
    )
    faults.add_argument('--corrupt-every', type=int, metavar='N', help='damage one feedback packet in N')
    faults.add_argument('--corrupt-mode', choices=CORRUPTION_MODES, default='flip')


def build_simulator(args: argparse.Namespace) -> ControllerSimulator:
    """The simulator the arguments describe (not started)."""
    sim = ControllerSimulator(
        args.host,
        args.ports[0],
        tuple(args.ports[1:]),
        time_scale=args.time_scale,
        tcp_mode=not args.not_tcp,
        powered=not args.powered_off,
        enabled=args.enabled,
        table_z_mm=args.table_z,
        error_id_format=args.error_id_format,
        power_on_s=args.power_on_s,
        record_path=args.record,
    )
    sim.set_reply_delay(args.reply_delay)
    if args.drop_after:
        sim.drop_after(args.drop_after)
    for item in args.inject_error:
        name, sep, error_id = item.partition('=')
        try:
            sim.inject_error(name.strip(), int(error_id))
        except ValueError:
            sep = ''
        if not sep or not name.strip():
            msg = f'--inject-error expects NAME=ID with an integer ID, got {item!r}'
            raise SystemExit(msg)
    if args.alarm_mid_motion is not None:
        sim.alarm_mid_motion(args.alarm_mid_motion)
    if args.corrupt_every:
        sim.corrupt_every(args.corrupt_every, args.corrupt_mode)
    return sim


def run(args: argparse.Namespace) -> int:
    sim = build_simulator(args)
    done = threading.Event()
    # Before the ports open: a client may answer our banner and SIGTERM us at once.
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        sim.start()
    except OSError as err:
        print(f'geolang dobot-sim: {err}')
        return 1
    print(
        f'DOBOT Nova 2 simulator on {args.host}: dashboard {sim.ports.dashboard}, '
        f'feedback {", ".join(str(p) for p in sim.ports.feedback)}',
        flush=True,
    )
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0
