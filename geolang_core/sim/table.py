"""Summaries of trial results: the paper's Table 4 as text, and the same figures as a dict."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from geolang_core.data.synth.objects import TRIAL_GROUPS
from geolang_core.data.synth.scene import SETTINGS
from geolang_core.sim.trial import UNSEEN_GROUPS, TrialResult

GROUP_LABELS = {
    'toothbrush': 'toothbrush-like stick',
    'mug': 'mug',
    'fruit': 'fruit-like sphere',
    'bottle': 'bottle',
    'spray_bottle': 'spray-like bottle',
    'medicine_box': 'medicine box',
    'snack_box': 'snack box',
}


def _rates(results: Sequence[TrialResult]) -> dict[str, Any]:
    n = len(results)
    seg = sum(r.segmentation_success for r in results)
    grasp = sum(r.grasp_success for r in results)
    return {
        'n': n,
        'segmentation_success': seg,
        'grasp_success': grasp,
        'segmentation_rate': seg / n if n else None,
        'grasp_rate': grasp / n if n else None,
        'mean_iou': round(sum(r.mask_iou for r in results) / n, 4) if n else None,
    }


def summarise(results: Sequence[TrialResult]) -> dict[str, Any]:
    """n, segmentation_rate, grasp_rate, mean_iou, by_setting, and by_category (each with by_setting)."""
    if not results:
        raise ValueError('no trial results to summarise')
    settings = [s for s in SETTINGS if any(r.setting == s for r in results)]
    summary = _rates(results)
    summary['by_setting'] = {s: _rates([r for r in results if r.setting == s]) for s in settings}
    summary['by_category'] = {}
    for group in TRIAL_GROUPS:
        rows = [r for r in results if r.group == group]
        if not rows:
            continue
        entry = _rates(rows)
        entry['seen'] = group not in UNSEEN_GROUPS
        entry['by_setting'] = {s: _rates([r for r in rows if r.setting == s]) for s in settings}
        summary['by_category'][group] = entry
    return summary


def _cell(count: int, n: int) -> str:
    return f'{count}/{n} {100.0 * count / n:5.1f}%' if n else '-'


def format_table(summary: dict[str, Any], title: str = '') -> str:
    """Table 4's layout: per category a segmentation and a grasping row, one column per setting."""
    settings = list(summary['by_setting'])
    head = f'{"category":<22} {"split":<7} {"metric":<13}' + ''.join(f'{s:>16}' for s in settings)
    lines = [title] if title else []
    lines += [head, '-' * len(head)]

    def block(label: str, split: str, entry: dict[str, Any]) -> None:
        for metric, key in (('segmentation', 'segmentation_success'), ('grasping', 'grasp_success')):
            cells = ''.join(
                f'{_cell(entry["by_setting"][s][key], entry["by_setting"][s]["n"]):>16}' for s in settings
            )
            lines.append(f'{label:<22} {split:<7} {metric:<13}{cells}')
            label, split = '', ''

    for group, entry in summary['by_category'].items():
        block(GROUP_LABELS.get(group, group), 'seen' if entry['seen'] else 'unseen', entry)
    lines.append('-' * len(head))
    block('all', '', summary)
    return '\n'.join(lines)
