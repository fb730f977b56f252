"""Session-wide test isolation.

* Every test session gets a ROS_DOMAIN_ID of its own and loopback-only discovery, set before
  rclpy is imported anywhere, and inherited by the subprocesses tests start.
* The project's Fast DDS profile (big shared-memory segments) is used, as the launcher uses it.
* Python-level sockets may only reach loopback: a test that tries anything else fails loudly.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


_DOMAIN_LOCK = None


def _pick_domain_id() -> int:
    """Claim a ROS domain no other concurrent test session on this machine holds.

    Domains 1..101 are inside Fast DDS's valid range on Linux and away from the default 0. The claim
    is an flock held for the life of this process, so parallel sessions (and CI beside a developer)
    never share a graph; it goes away by itself when the process ends.
    """
    global _DOMAIN_LOCK
    import fcntl

    start = os.getpid() % 101
    for offset in range(101):
        domain = 1 + (start + offset) % 101
        handle = open(f'/tmp/geolang-ros-domain-{domain}.lock', 'w')  # noqa: SIM115 - held on purpose
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _DOMAIN_LOCK = handle
        return domain
    msg = 'no free ROS_DOMAIN_ID in 1..101 for this test session'
    raise RuntimeError(msg)


os.environ['GEOLANG_TEST_DOMAIN_ID'] = str(_pick_domain_id())
os.environ['ROS_DOMAIN_ID'] = os.environ['GEOLANG_TEST_DOMAIN_ID']
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(REPO_ROOT / 'config' / 'fastdds.xml')
os.environ.setdefault('HF_HUB_OFFLINE', '1')
os.environ.setdefault('TRANSFORMERS_OFFLINE', '1')
os.environ['PYTHONUNBUFFERED'] = '1'


def _is_loopback(address: object) -> bool:
    if isinstance(address, (str, bytes)):  # AF_UNIX path
        return True
    if not isinstance(address, tuple) or not address:
        return True
    host = address[0]
    if host in ('localhost', ''):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return all(ipaddress.ip_address(a[4][0]).is_loopback for a in socket.getaddrinfo(host, None))
        except OSError:
            return False


_real_connect = socket.socket.connect
_real_connect_ex = socket.socket.connect_ex
_real_sendto = socket.socket.sendto


def _guarded_connect(self: socket.socket, address: object) -> None:
    if not _is_loopback(address):
        raise AssertionError(f'test tried to reach a non-loopback address: {address!r}')
    return _real_connect(self, address)


def _guarded_connect_ex(self: socket.socket, address: object) -> int:
    if not _is_loopback(address):
        raise AssertionError(f'test tried to reach a non-loopback address: {address!r}')
    return _real_connect_ex(self, address)


def _guarded_sendto(self: socket.socket, data: bytes, *args: object) -> int:
    address = args[-1]
    if not _is_loopback(address):
        raise AssertionError(f'test tried to send to a non-loopback address: {address!r}')
    return _real_sendto(self, data, *args)


socket.socket.connect = _guarded_connect  # type: ignore[method-assign]
socket.socket.connect_ex = _guarded_connect_ex  # type: ignore[method-assign]
socket.socket.sendto = _guarded_sendto  # type: ignore[method-assign]


@pytest.fixture(scope='session')
def ros_env() -> dict[str, str]:
    """Environment for subprocesses that take part in this session's ROS graph."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(REPO_ROOT), env.get('PYTHONPATH', '')]).rstrip(os.pathsep)
    return env


@pytest.fixture(scope='session')
def python_exe() -> str:
    """The interpreter running the tests (the venv's python)."""
    return sys.executable


@pytest.fixture(scope='session')
def tiny_checkpoint(tmp_path_factory) -> Path:
    """A real, untrained geolang-tiny checkpoint with the smoke config's overrides (64 px input)."""
    import torch

    from geolang_core.model import apply_overrides, build_model, get_preset, save_checkpoint
    from geolang_core.train.config import read_yaml

    torch.manual_seed(0)
    overrides = read_yaml(REPO_ROOT / 'configs' / 'train' / 'smoke_tiny.yaml')['model_overrides']
    return save_checkpoint(
        build_model(apply_overrides(get_preset('geolang-tiny'), overrides)),
        tmp_path_factory.mktemp('ckpt') / 'tiny',
    )


@pytest.fixture()
def rclpy_context():
    """A fresh rclpy Context for one test, shut down afterwards (Jazzy: no `with rclpy.init()`)."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()
