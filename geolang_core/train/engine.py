"""The training loop: data, model, optimiser, validation, checkpoints, resume, curves.

One process or many (``torchrun`` sets RANK/WORLD_SIZE; DDP with gloo on CPU, nccl on CUDA). Rank 0
validates, writes checkpoints and draws the progress bar; the others wait at a barrier.

Files in ``out``:
  last.safetensors/.json        the latest weights (geolang_core.model checkpoint format)
  best_iou.*, best_j1.*         the best validation IoU and J@1 so far
  train_state.json/.safetensors optimiser state, progress, RNG and history, for ``--resume``
                                (no pickle: geolang_core.train.state)
  history.json, curves.png      the loss and validation curves
  config.yaml                   the run's TrainConfig
"""

from __future__ import annotations

import json
import math
import random
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Sampler
from torch.utils.data.distributed import DistributedSampler
from tqdm import tqdm

from geolang_core.data import OCIDVLGDataset, collate
from geolang_core.data.grouping import ImageGroups, collate_groups
from geolang_core.evaluate import evaluate_model
from geolang_core.train.config import TrainConfig, cpu_has_native_bf16, resolve_bf16
from geolang_core.train.distributed import (
    DistInfo,
    any_across,
    barrier,
    init_distributed,
    mean_across,
    shutdown_distributed,
)
from geolang_core.train.plots import plot_curves
from geolang_core.train.schedule import build_optimizer, milestones_passed, set_learning_rate
from geolang_core.train.state import load_train_state, resolve_state_path, save_train_state


def train(config: TrainConfig) -> dict[str, Any]:
    """Run (or resume) training as configured; returns a summary with the best metrics and file paths."""
    config.validate()
    info = init_distributed(config.device)
    try:
        return Trainer(config, info).run()
    finally:
        shutdown_distributed(info)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


class SkipSampler(Sampler):
    """A sampler that drops the first ``skip`` indices of its base once (resuming mid-epoch)."""

    def __init__(self, base: DistributedSampler, skip: int = 0) -> None:
        self.base, self.skip = base, int(skip)

    def set_epoch(self, epoch: int) -> None:
        self.base.set_epoch(epoch)

    def __iter__(self):
        indices = list(self.base)[self.skip :]
        self.skip = 0
        return iter(indices)

    def __len__(self) -> int:
        return max(len(self.base) - self.skip, 0)


class Trainer:
    def __init__(self, config: TrainConfig, info: DistInfo) -> None:
        self.config, self.info = config, info
        self.t_start = time.monotonic()
        self.out = Path(config.out)
        if config.threads:
            torch.set_num_threads(config.threads)
        if config.device.startswith('cuda'):
            if not torch.cuda.is_available():
                raise RuntimeError('train: --device cuda requested but CUDA is not available')
            self.device = (
                torch.device('cuda', info.local_rank) if info.enabled else torch.device(config.device)
            )
        else:
            self.device = torch.device('cpu')
        seed_everything(config.seed + info.rank)
        self.bf16 = self.device.type == 'cpu' and resolve_bf16(config.bf16)
        if info.is_main and self.device.type == 'cpu':
            native = cpu_has_native_bf16()
            if config.bf16 is True and not native:
                tqdm.write(
                    '[train] bf16 is on but this CPU has no AMX or AVX512-BF16: autocast is emulated and '
                    'much slower than fp32 here (set bf16: auto or false)'
                )
            elif config.bf16 == 'auto':
                tqdm.write(f'[train] bf16 auto: {"on (native bf16)" if native else "off (no native bf16)"}')
        self.state = self._load_state() if config.resume else None
        self.channels_last = config.channels_last and self.device.type == 'cpu'
        self.model = self._build_model()
        self.core = self.model  # the unwrapped module (tokenize, config, checkpoints)
        self.train_set = OCIDVLGDataset(
            config.data,
            config.version,
            config.train_split,
            self.core.config.input_size,
            max_items=config.train_limit or None,
            augment=config.augment,
            mirror=config.mirror,
            semantic=config.semantic_weight > 0 or config.distractor_weight > 0,
        )
        self.loader_batch = config.batch_size
        if config.images_per_batch:
            # Samples become image groups; a batch is images_per_batch of them.
            self.train_set = ImageGroups(self.train_set, config.max_per_image)
            self.loader_batch = config.images_per_batch
        unit = 'image groups' if config.images_per_batch else 'training samples'
        if len(self.train_set) < self.loader_batch * info.world_size:
            raise ValueError(
                f'train: {len(self.train_set)} {unit} cannot fill one batch of {self.loader_batch} '
                f'on {info.world_size} process(es); lower the batch size or generate more scenes'
            )
        self.val_set = self._val_set()
        self.sampler = DistributedSampler(
            self.train_set,
            num_replicas=info.world_size,
            rank=info.rank,
            shuffle=True,
            seed=config.seed,
            drop_last=True,
        )
        self.steps_per_epoch = len(self.sampler) // self.loader_batch
        self.total_steps = config.steps or config.epochs * self.steps_per_epoch
        if info.enabled:
            if self.device.type == 'cuda' and config.sync_bn:
                self.model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(self.model)
                self.core = self.model
            self.model = DistributedDataParallel(
                self.model,
                device_ids=[self.device.index] if self.device.type == 'cuda' else None,
                find_unused_parameters=True,  # ablations switch modules off
            )
        self.optimizer = build_optimizer(
            self.core,
            config.lr,
            config.backbone_lr_mult,
            config.weight_decay,
            config.text_lr_mult,
            config.prior_lr_mult,
        )
        from geolang_core.model import GeoLanGLoss

        self.criterion = GeoLanGLoss(**config.loss)
        self.scaler = torch.amp.GradScaler('cuda', enabled=config.amp and self.device.type == 'cuda')
        self.step, self.epoch, self.batch_in_epoch = 0, 0, 0
        self.history: dict[str, list[dict[str, Any]]] = {'train': [], 'val': []}
        self.best = {'iou': -1.0, 'j1': -1.0}
        self.elapsed_before = 0.0  # wall time of earlier runs of a resumed job
        self.last_val_s = 0.0
        self._validated_at = -1
        self._running: list[tuple[float, dict[str, float]]] = []
        if self.state is not None:
            self._restore(self.state)

    # -- setup ----------------------------------------------------------------------------------------
    def _build_model(self) -> torch.nn.Module:
        from geolang_core.model import apply_overrides, build_model, get_preset, load_checkpoint

        if self.state is not None:
            weights = Path(self.state['weights'])
            if not weights.is_absolute():
                weights = resolve_state_path(self.config.resume).parent / weights
            model = load_checkpoint(weights)
        elif self.config.init_from:
            model = load_checkpoint(self.config.init_from)
        else:
            model_config = get_preset(self.config.preset)
            if self.config.model_overrides:
                model_config = apply_overrides(model_config, self.config.model_overrides)
            model = build_model(model_config)
        model = model.to(self.device).train()
        return model.to(memory_format=torch.channels_last) if self.channels_last else model

    def _val_set(self) -> OCIDVLGDataset | None:
        path = (
            Path(self.config.data)
            / 'refer'
            / self.config.version
            / f'{self.config.val_split}_expressions.json'
        )
        if not path.is_file():
            if self.info.is_main:
                tqdm.write(f'[train] no {path}: validation is skipped, best checkpoints follow the last one')
            return None
        limit = self.config.val_limit or None
        return OCIDVLGDataset(
            self.config.data, self.config.version, self.config.val_split, self.core.config.input_size, limit
        )

    def _load_state(self) -> dict[str, Any]:
        return load_train_state(resolve_state_path(self.config.resume))

    def _restore(self, state: dict[str, Any]) -> None:
        self.optimizer.load_state_dict(state['optimizer'])
        if state.get('scaler') and self.scaler.is_enabled():
            self.scaler.load_state_dict(state['scaler'])
        self.step, self.epoch, self.batch_in_epoch = state['step'], state['epoch'], state['batch_in_epoch']
        self.history, self.best = state['history'], state['best']
        self.elapsed_before = float(state.get('elapsed_s', 0.0))
        rng = state.get('rng', {}).get(self.info.rank)
        if rng is not None:
            random.setstate(rng['python'])
            np.random.set_state(rng['numpy'])
            torch.set_rng_state(rng['torch'])

    # -- the loop -------------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        config, main = self.config, self.info.is_main
        if main:
            self.out.mkdir(parents=True, exist_ok=True)
            (self.out / 'config.yaml').write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
        barrier(self.info)
        self.bar = tqdm(
            total=self.total_steps, initial=self.step, desc='train', unit='step', disable=not main
        )
        stop_reason = 'done' if self.step < self.total_steps else 'already complete'
        while self.step < self.total_steps and (config.steps or self.epoch < config.epochs):
            outcome = self._run_epoch()
            if outcome == 'time':
                stop_reason = 'time budget'
                break
            if outcome == 'epoch':
                self.epoch, self.batch_in_epoch = self.epoch + 1, 0
                if not config.val_every:
                    self._validate_and_save()
        self.bar.close()
        self._flush_log()
        if self._validated_at != self.step:
            self._validate_and_save()
        return self._summary(stop_reason)

    def _run_epoch(self) -> str:
        """Train until the epoch ends ('epoch'), the step limit ('steps') or the time budget ('time')."""
        config = self.config
        sampler = SkipSampler(self.sampler, self.batch_in_epoch * self.loader_batch)
        sampler.set_epoch(self.epoch)
        for batch in self._loader(sampler):
            loss, parts = self._train_step(batch)
            self.step += 1
            self.batch_in_epoch += 1
            self._running.append((loss, parts))
            self.bar.update(1)
            self.bar.set_postfix(
                loss=f'{loss:.4f}', lr=f'{self.optimizer.param_groups[0]["lr"]:.2e}', ep=self.epoch
            )
            if self.step % config.log_every == 0:
                self._flush_log()
            if config.val_every and self.step % config.val_every == 0:
                self._validate_and_save()
            if self.step >= self.total_steps:
                return 'steps' if self.batch_in_epoch < self.steps_per_epoch else 'epoch'
            if self._out_of_time():
                return 'time'
        return 'epoch'

    def _loader(self, sampler: Sampler) -> DataLoader:
        generator = torch.Generator()
        generator.manual_seed(self.config.seed * 1000 + self.epoch)
        return DataLoader(
            self.train_set,
            batch_size=self.loader_batch,
            sampler=sampler,
            num_workers=self.config.workers,
            collate_fn=collate_groups if self.config.images_per_batch else collate,
            drop_last=True,
            worker_init_fn=_seed_worker,
            generator=generator,
            pin_memory=self.device.type == 'cuda',
        )

    def _train_step(self, batch: dict[str, Any]) -> tuple[float, dict[str, float]]:
        self._set_lr()
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')  # long sentences are truncated to max_tokens, as in CROG
            tokens = self.core.tokenize(list(batch['sentence']))
        dev = self.device
        targets = {'mask': batch['mask'].to(dev), **{k: v.to(dev) for k, v in batch['targets'].items()}}
        if 'semantic' in batch:
            targets['semantic'] = batch['semantic'].to(dev)
        image_index = batch.get('image_index')
        if image_index is not None:
            targets['image_index'] = image_index.to(dev)
        layout = torch.channels_last if self.channels_last else torch.contiguous_format
        with self._autocast():
            outputs = self.model(
                batch['rgb'].to(dev, memory_format=layout),
                batch['depth'].to(dev, memory_format=layout),
                tokens['input_ids'].to(dev),
                tokens['attention_mask'].to(dev),
                None if image_index is None else image_index.to(dev),
            )
            total, parts = self.criterion({k: v.float() for k, v in outputs.items()}, targets)
        if not torch.isfinite(total):
            raise FloatingPointError(f'train: loss became {total.item()} at step {self.step} (parts {parts})')
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(total).backward()
        if self.config.grad_clip > 0:
            self.scaler.unscale_(self.optimizer)
            torch.nn.utils.clip_grad_norm_(self.core.parameters(), self.config.grad_clip)
        self.scaler.step(self.optimizer)
        self.scaler.update()
        return float(total.detach()), {k: float(v.detach()) for k, v in parts.items()}

    def _autocast(self) -> torch.autocast:
        # CUDA: fp16 with the grad scaler (amp). CPU: bfloat16 (bf16), ~1.2x faster where AMX/AVX512-BF16
        # exist; the loss is computed in fp32 either way.
        if self.device.type == 'cuda':
            return torch.autocast('cuda', enabled=self.scaler.is_enabled())
        return torch.autocast('cpu', dtype=torch.bfloat16, enabled=self.bf16)

    def _set_lr(self) -> None:
        epoch_progress = self.step / max(self.steps_per_epoch, 1)
        fraction = self.step / max(self.total_steps, 1)
        if self.config.time_budget_min > 0:
            fraction = max(fraction, self._elapsed() / (60.0 * self.config.time_budget_min))
        passed = milestones_passed(self.config.milestones, epoch_progress, fraction)
        set_learning_rate(self.optimizer, self.config.lr, self.config.gamma**passed)

    def _elapsed(self) -> float:
        return self.elapsed_before + time.monotonic() - self.t_start

    def _out_of_time(self) -> bool:
        budget = 60.0 * self.config.time_budget_min
        if budget <= 0:
            return False
        per_step = (time.monotonic() - self.t_start) / max(self.step - self._start_step, 1)
        # Leave room for one more step, the final validation and the checkpoint writes. Before the first
        # validation, price it at a training step per batch (a forward alone costs about a third).
        val_s = self.last_val_s
        if not val_s and self.val_set is not None:
            val_s = per_step * math.ceil(len(self.val_set) / self.config.batch_size)
        reserve = per_step + 1.2 * val_s + 15.0
        return any_across(self.info, self._elapsed() + reserve >= budget)

    @property
    def _start_step(self) -> int:
        return self.state['step'] if self.state is not None else 0

    def _flush_log(self) -> None:
        """Append the mean loss (over steps since the last record, and over processes) to the history."""
        if not self._running:
            return
        losses = [loss for loss, _ in self._running]
        names = sorted(self._running[0][1])
        parts = {k: mean_across(self.info, float(np.mean([p[k] for _, p in self._running]))) for k in names}
        self._running = []
        record = {
            'step': self.step,
            'epoch': self.epoch,
            'loss': mean_across(self.info, float(np.mean(losses))),
            'parts': parts,
            'lr': self.optimizer.param_groups[0]['lr'],
            'time_s': round(self._elapsed(), 2),
        }
        self.history['train'].append(record)

    # -- validation and checkpoints --------------------------------------------------------------------
    def _validate_and_save(self) -> None:
        self._validated_at = self.step
        if self.info.is_main:
            t0 = time.monotonic()
            metrics = None
            if self.val_set is not None and len(self.val_set):
                metrics = evaluate_model(
                    self.core, self.val_set, batch_size=self.config.batch_size, device=self.device
                )
                record = {
                    'step': self.step,
                    'epoch': self.epoch,
                    **{k: v for k, v in metrics.items() if k != 'by_type'},
                }
                self.history['val'].append(record)
                misses = ', '.join(
                    f'{k.replace("_", " ")} {v}' for k, v in metrics['top1'].items() if k != 'hit'
                )
                tqdm.write(
                    f'[val step {self.step}] n={metrics["n"]} IoU {100 * metrics["iou"]:.1f} Pr@50 '
                    f'{100 * metrics["pr50"]:.1f} J@1 {100 * metrics["j1"]:.1f} J@N {100 * metrics["jn"]:.1f}'
                    f' (J@1 misses: {misses})'
                )
            self.last_val_s = time.monotonic() - t0
            self._save(metrics)
        barrier(self.info)
        self.model.train()

    def _save(self, metrics: dict[str, Any] | None) -> None:
        from geolang_core.model import save_checkpoint

        extra = {
            'step': self.step,
            'epoch': self.epoch,
            'data': str(self.config.data),
            'version': self.config.version,
            'world_size': self.info.world_size,
            'metrics': _scalars(metrics),
            'train_config': self.config.to_dict(),
        }
        save_checkpoint(self.core, self.out / 'last', extra=extra)
        for key in ('iou', 'j1'):
            value = metrics[key] if metrics is not None else 0.0
            if metrics is None or value > self.best[key]:
                self.best[key] = value
                save_checkpoint(self.core, self.out / f'best_{key}', extra={**extra, 'best_by': key})
        state = {
            'weights': 'last.safetensors',
            'optimizer': self.optimizer.state_dict(),
            'scaler': self.scaler.state_dict() if self.scaler.is_enabled() else None,
            'step': self.step,
            'epoch': self.epoch,
            'batch_in_epoch': self.batch_in_epoch,
            'history': self.history,
            'best': self.best,
            'elapsed_s': self._elapsed(),
            'rng': {
                0: {
                    'python': random.getstate(),
                    'numpy': np.random.get_state(),
                    'torch': torch.get_rng_state(),
                }
            },
            'config': self.config.to_dict(),
        }
        save_train_state(self.out, state)  # written aside and renamed: never half a state
        (self.out / 'history.json').write_text(json.dumps(self.history, indent=1))
        plot_curves(self.history, self.out / 'curves.png')

    def _summary(self, stop_reason: str) -> dict[str, Any]:
        last_val = self.history['val'][-1] if self.history['val'] else {}
        return {
            'out': str(self.out),
            'steps': self.step,
            'epochs_done': self.epoch,
            'stopped': stop_reason,
            'world_size': self.info.world_size,
            'elapsed_s': round(self._elapsed(), 1),
            'final_loss': self.history['train'][-1]['loss'] if self.history['train'] else math.nan,
            'first_loss': self.history['train'][0]['loss'] if self.history['train'] else math.nan,
            'best_iou': self.best['iou'],
            'best_j1': self.best['j1'],
            'last_val': {k: v for k, v in last_val.items() if k != 'by_clutter'},
        }


def _seed_worker(worker_id: int) -> None:
    # Each worker's numpy/random follow torch's per-worker seed, so augmentation is reproducible.
    seed = torch.initial_seed() % 2**32
    np.random.seed(seed)
    random.seed(seed)


def _scalars(metrics: dict[str, Any] | None) -> dict[str, float]:
    if not metrics:
        return {}
    return {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))}
