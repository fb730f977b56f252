"""Training configuration: one dataclass, filled from defaults, then a YAML file, then the command line."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

# The paper's learning rate (GeoLanG, Adam).
PAPER_LR = 10**-4.5


@dataclass
class TrainConfig:
    """Everything a training run depends on. ``milestones`` ≥ 1 are epochs; values in (0, 1) are fractions
    of the run (of ``steps``/``epochs``, or of ``time_budget_min`` when that ends the run first)."""

    data: str = ''
    version: str = 'multiple'
    train_split: str = 'train'
    val_split: str = 'val'
    preset: str = 'geolang-tiny'
    model_overrides: dict[str, Any] = field(default_factory=dict)
    # GeoLanGLoss keyword arguments (task weights, fg_weight, dice_weight); {} = the CROG-like defaults.
    loss: dict[str, float] = field(default_factory=dict)
    out: str = 'runs/geolang'
    epochs: int = 50
    steps: int = 0  # > 0: stop after this many optimiser steps (whatever the epoch)
    batch_size: int = 8  # per process (expressions; validation always uses it)
    # > 0: train on batches of this many images, each with all its expressions (up to max_per_image),
    # the image encoded once per group (geolang_core.data.grouping); 0: batches of batch_size expressions
    images_per_batch: int = 0
    max_per_image: int = 4
    lr: float = PAPER_LR
    backbone_lr_mult: float = 0.1
    text_lr_mult: float = 0.1  # fine-tuned BERT layers (text.train_layers or text.freeze false)
    # Fine-tuned ImageNet blocks of the appearance prior (backbone.appearance_train_blocks): a
    # reduced lr, as CROG gives its pretrained backbone, so synthetic frames adjust the features
    # learnt from real photographs rather than overwrite them.
    prior_lr_mult: float = 0.1
    weight_decay: float = 0.0
    milestones: list[float] = field(default_factory=lambda: [35])
    gamma: float = 0.1
    grad_clip: float = 0.0  # 0: no clipping (CROG)
    seed: int = 0
    resume: str = ''
    # A checkpoint to start from (its architecture and weights; a fresh optimiser, step 0): how much
    # further training buys. preset and model_overrides are then not used.
    init_from: str = ''
    val_every: int = 0  # optimiser steps between validations; 0: at the end of every epoch
    val_limit: int = 0  # > 0: validate on the first N samples only
    workers: int = 2
    device: str = 'cpu'
    amp: bool = False  # CUDA only
    # CPU only: bfloat16 autocast. 'auto': only where the CPU has native bf16 (AMX or AVX512-BF16);
    # elsewhere it is emulated and about ten times slower than fp32 (docs/experiments.md).
    bf16: bool | str = False
    sync_bn: bool = True  # CUDA DDP only (SyncBatchNorm has no CPU kernel)
    # CPU runs: channels-last (NHWC) weights and images, on which oneDNN's convolutions are faster (a
    # step x0.95 on a 2-core AVX2 CPU, docs/experiments.md); the values, and so checkpoints, are the
    # same. Not applied on CUDA, where it was never measured.
    channels_last: bool = True
    time_budget_min: float = 0.0  # > 0: stop (and save) before this much wall time has passed
    augment: bool = False  # light photometric jitter and zoom; never flips (see mirror)
    # Probability of mirroring a training image group left-right, left/right words swapped in its
    # sentences (OCIDVLGDataset(mirror=)); needs images_per_batch (image groups). 0 = never.
    mirror: float = 0.0
    train_limit: int = 0  # > 0: train on the first N samples only (smoke runs)
    log_every: int = 10
    threads: int = 0  # > 0: torch.set_num_threads per process

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        if not self.data:
            raise ValueError('train: --data is required (an OCID-VLG-layout root)')
        if not Path(self.data).is_dir():
            raise ValueError(f'train: data root {self.data!r} is not a directory')
        if self.init_from and not Path(self.init_from).is_file():
            raise ValueError(f'train: init_from checkpoint {self.init_from!r} is not a file')
        if self.init_from and self.resume:
            raise ValueError(
                'train: give init_from (new run from weights) or resume (continue a run), not both'
            )
        for name in ('epochs', 'batch_size', 'log_every'):
            if getattr(self, name) < 1:
                raise ValueError(f'train: {name} must be >= 1, got {getattr(self, name)}')
        if self.max_per_image < 1:
            raise ValueError(f'train: max_per_image must be >= 1, got {self.max_per_image}')
        counts = ('steps', 'val_every', 'val_limit', 'workers', 'train_limit', 'threads', 'images_per_batch')
        for name in counts:
            if getattr(self, name) < 0:
                raise ValueError(f'train: {name} must be >= 0, got {getattr(self, name)}')
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f'train: lr must be a positive number, got {self.lr}')
        if min(self.backbone_lr_mult, self.text_lr_mult, self.prior_lr_mult) < 0 or self.gamma <= 0:
            raise ValueError(
                'train: backbone_lr_mult, text_lr_mult and prior_lr_mult must be >= 0 and gamma > 0'
            )
        if any(m <= 0 for m in self.milestones):
            raise ValueError(f'train: milestones must be positive, got {self.milestones}')
        if self.device not in ('cpu', 'cuda') and not self.device.startswith('cuda:'):
            raise ValueError(f'train: device must be cpu or cuda, got {self.device!r}')
        if self.bf16 not in (True, False, 'auto'):
            raise ValueError(f"train: bf16 must be true, false or 'auto', got {self.bf16!r}")
        if self.time_budget_min < 0:
            raise ValueError('train: time_budget_min must be >= 0')
        if not 0.0 <= self.mirror <= 1.0:
            raise ValueError(f'train: mirror is a probability in [0, 1], got {self.mirror}')
        if self.mirror > 0 and not self.images_per_batch:
            raise ValueError('train: mirror needs image-group batches (images_per_batch >= 1)')
        if self.distractor_weight > 0 and not self.images_per_batch:
            raise ValueError(
                'train: loss.distractor_weight needs image-group batches (images_per_batch >= 1)'
            )
        if self.semantic_weight > 0:
            if not self.images_per_batch:
                raise ValueError(
                    'train: loss.semantic_weight needs image-group batches (images_per_batch >= 1)'
                )
            if not self.model_overrides.get('head.semantic_aux') and not self.resume:
                raise ValueError(
                    'train: loss.semantic_weight needs the semantic head: add '
                    'model_overrides: {head.semantic_aux: true}'
                )

    @property
    def distractor_weight(self) -> float:
        """Extra mask weight on the other objects' pixels (``loss.distractor_weight``; 0 = off)."""
        return float((self.loss or {}).get('distractor_weight', 0.0))

    @property
    def semantic_weight(self) -> float:
        """The auxiliary semantic loss weight (``loss.semantic_weight``; 0 = off)."""
        return float((self.loss or {}).get('semantic_weight', 0.0))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def cpu_has_native_bf16() -> bool:
    """AMX or AVX512-BF16: where bfloat16 autocast is faster than fp32 on the CPU."""
    import torch

    return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())


def resolve_bf16(bf16: bool | str) -> bool:
    """``bf16`` as a bool: 'auto' follows :func:`cpu_has_native_bf16`."""
    return cpu_has_native_bf16() if bf16 == 'auto' else bool(bf16)


def load_config(path: str | Path | None = None, **overrides: Any) -> TrainConfig:
    """Defaults, updated from the YAML file at ``path`` (if any), then from the non-None ``overrides``."""
    values: dict[str, Any] = {}
    if path:
        values.update(read_yaml(path))
    values.update({k: v for k, v in overrides.items() if v is not None})
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(
            f'train config: unknown field(s) {", ".join(unknown)} (known: {", ".join(sorted(known))})'
        )
    config = TrainConfig(**values)
    config.milestones = [float(m) for m in config.milestones]
    return config


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML mapping from ``path``; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'train config {path} not found')
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f'train config {path}: expected a mapping at the top level')
    return data
