"""Training-curve plot: loss (and its parts) per step, validation IoU / J@1 / J@N, learning rate."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')  # headless: no display on training machines
import matplotlib.pyplot as plt


def plot_curves(history: dict, path: str | Path) -> Path:
    """Write a PNG of ``history`` ({'train': [{step, loss, lr, parts}], 'val': [{step, iou, j1, jn}]})."""
    path = Path(path)
    train, val = history.get('train', []), history.get('val', [])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    ax_loss, ax_val, ax_lr = axes
    if train:
        steps = [r['step'] for r in train]
        ax_loss.plot(steps, [r['loss'] for r in train], label='total', color='black')
        for name in sorted(train[-1].get('parts', {})):
            ax_loss.plot(
                steps, [r.get('parts', {}).get(name, float('nan')) for r in train], label=name, lw=0.8
            )
        ax_lr.plot(steps, [r['lr'] for r in train], color='tab:purple')
    ax_loss.set(title='training loss', xlabel='step', yscale='log' if _positive(train) else 'linear')
    ax_loss.legend(fontsize=7)
    if val:
        steps = [r['step'] for r in val]
        for key, label in (('iou', 'IoU'), ('j1', 'J@1'), ('jn', 'J@N'), ('pr50', 'Pr@50')):
            if key in val[0]:
                ax_val.plot(steps, [r[key] for r in val], marker='o', label=label)
        ax_val.legend(fontsize=7)
    ax_val.set(title='validation', xlabel='step', ylim=(0, 1))
    ax_lr.set(title='learning rate (head)', xlabel='step')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _positive(train: list[dict]) -> bool:
    return bool(train) and all(r['loss'] > 0 for r in train)
