"""DistributedDataParallel plumbing for runs started by ``torchrun`` (gloo on CPU, nccl on CUDA)."""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class DistInfo:
    """Where this process sits in the job; ``world_size`` 1 means a plain single-process run."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    backend: str = ''

    @property
    def enabled(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_distributed(device: str) -> DistInfo:
    """Join the process group described by torchrun's environment (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_*)."""
    world_size = int(os.environ.get('WORLD_SIZE', '1'))
    if world_size <= 1:
        return DistInfo()
    rank = int(os.environ['RANK'])
    local_rank = int(os.environ.get('LOCAL_RANK', '0'))
    use_cuda = device.startswith('cuda')
    if use_cuda:
        torch.cuda.set_device(local_rank)
    elif _is_loopback(os.environ.get('MASTER_ADDR', '127.0.0.1')):
        # gloo otherwise binds the interface of the host name, which may not be loopback.
        os.environ.setdefault('GLOO_SOCKET_IFNAME', 'lo')
    if not dist.is_initialized():
        dist.init_process_group(backend='nccl' if use_cuda else 'gloo')
    return DistInfo(rank=rank, world_size=world_size, local_rank=local_rank, backend=dist.get_backend())


def shutdown_distributed(info: DistInfo) -> None:
    if info.enabled and dist.is_initialized():
        dist.destroy_process_group()


def barrier(info: DistInfo) -> None:
    if info.enabled:
        dist.barrier()


def mean_across(info: DistInfo, value: float) -> float:
    """The mean of a scalar over all processes (the logged loss)."""
    if not info.enabled:
        return value
    t = torch.tensor([value], dtype=torch.float64, device=_comm_device(info))
    dist.all_reduce(t)
    return float(t.item()) / info.world_size


def any_across(info: DistInfo, flag: bool) -> bool:
    """True when any process raises ``flag`` (so all stop together on a time budget)."""
    if not info.enabled:
        return flag
    t = torch.tensor([1 if flag else 0], dtype=torch.int64, device=_comm_device(info))
    dist.all_reduce(t)
    return bool(t.item())


def _comm_device(info: DistInfo) -> torch.device:
    # nccl only reduces CUDA tensors.
    return torch.device('cuda', info.local_rank) if info.backend == 'nccl' else torch.device('cpu')


def _is_loopback(host: str) -> bool:
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
