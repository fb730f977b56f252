"""Multi-task loss, and the decoding convention shared by training, evaluation and the predictor.

Decoding a model output ``out`` (all maps (B, 1, S/4, S/4)):

* mask probability = sigmoid(out['mask'])
* grasp quality    = sigmoid(out['quality'])
* width_norm       = sigmoid(out['width'])       (in [0, 1]; the data pipeline sets the scale)
* angle            = 0.5 * atan2(out['sin'], out['cos'])   (sin 2θ, cos 2θ are raw, not squashed)

The loss matches this: foreground-weighted BCE on the mask logits (weight 1 + fg_weight * mask,
CROG uses 0.5) and smooth-L1 on sigmoid(quality), sin, cos and sigmoid(width). CROG applies its
smooth-L1 to raw quality/width but decodes with a sigmoid; here training and decoding agree.
Targets can come at any resolution: they are resized to the prediction grid (bilinear, antialiased
when shrinking), so a soft mask target stays in [0, 1].
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .projector import TASKS


def decode_outputs(out: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Model outputs -> mask/quality/width probabilities and angle in radians, same shapes."""
    return {
        'mask': torch.sigmoid(out['mask']),
        'quality': torch.sigmoid(out['quality']),
        'width': torch.sigmoid(out['width']),
        'angle': 0.5 * torch.atan2(out['sin'], out['cos']),
    }


def resize_target(target: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """(B, 1, H, W) float target resized bilinearly to ``size``."""
    if target.shape[-2:] == tuple(size):
        return target
    shrink = target.shape[-2] > size[0] or target.shape[-1] > size[1]
    return F.interpolate(target, size=size, mode='bilinear', align_corners=False, antialias=shrink)


class GeoLanGLoss(nn.Module):
    def __init__(
        self,
        mask_weight: float = 1.0,
        quality_weight: float = 1.0,
        sin_weight: float = 1.0,
        cos_weight: float = 1.0,
        width_weight: float = 1.0,
        fg_weight: float = 0.5,
        dice_weight: float = 0.0,
        grasp_fg_weight: float = 0.0,
        semantic_weight: float = 0.0,
        distractor_weight: float = 0.0,
    ) -> None:
        super().__init__()
        self.weights = {
            'mask': mask_weight,
            'quality': quality_weight,
            'sin': sin_weight,
            'cos': cos_weight,
            'width': width_weight,
        }
        self.fg_weight = fg_weight
        # Optional soft-Dice term on the mask: with ~5% foreground and a randomly initialised backbone,
        # BCE alone sits in the "all background" regime for a long time on a CPU budget.
        self.dice_weight = dice_weight
        # Optional per-pixel weight 1 + grasp_fg_weight * quality target on the four grasp maps: grasp
        # regions cover ~1% of the map, so a plain mean barely pulls quality peaks up or teaches the
        # width and angle where they are read out.
        self.grasp_fg_weight = grasp_fg_weight
        # Optional cross-entropy of the per-pixel category and colour logits (model head.semantic_aux)
        # against targets['semantic'] (B_images, 2, h, w) long, -1 = ignore (geolang_core.data.semantic).
        self.semantic_weight = semantic_weight
        # Optional extra mask-BCE weight on the pixels of the *other* objects in the sentence's image
        # (weight 1 + fg_weight * target + distractor_weight * other object): a wrong-object mask is
        # what fails cluttered picks, and on a plain table the distractors are a small share of the
        # background the plain weight averages over. Needs targets['semantic'] (every object's pixels).
        self.distractor_weight = distractor_weight

    def forward(
        self, outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """-> (weighted total, {task: unweighted loss}); targets float (B, 1, H, W) at any H, W."""
        missing = [t for t in TASKS if t not in outputs or t not in targets]
        if missing:
            raise KeyError(f'loss needs outputs and targets for {list(TASKS)}; missing {missing}')
        size = outputs['mask'].shape[-2:]
        tgt = {}
        for task in TASKS:
            t = targets[task]
            if t.dim() != 4 or t.shape[1] != 1 or t.shape[0] != outputs[task].shape[0]:
                batch = outputs[task].shape[0]
                raise ValueError(f'target {task!r} must be (B, 1, H, W) with B={batch}; got {tuple(t.shape)}')
            tgt[task] = resize_target(t.to(outputs[task].dtype), size)
        mask_t = tgt['mask'].clamp(0.0, 1.0)
        grasp_w = 1.0 + self.grasp_fg_weight * tgt['quality'].clamp(0.0, 1.0)
        mask_w = 1.0 + self.fg_weight * mask_t
        if self.distractor_weight > 0:
            mask_w = mask_w + self.distractor_weight * other_objects(targets, mask_t)
        parts = {
            'mask': F.binary_cross_entropy_with_logits(outputs['mask'], mask_t, weight=mask_w),
            'quality': _weighted_smooth_l1(torch.sigmoid(outputs['quality']), tgt['quality'], grasp_w),
            'sin': _weighted_smooth_l1(outputs['sin'], tgt['sin'], grasp_w),
            'cos': _weighted_smooth_l1(outputs['cos'], tgt['cos'], grasp_w),
            'width': _weighted_smooth_l1(torch.sigmoid(outputs['width']), tgt['width'], grasp_w),
        }
        total = sum(self.weights[k] * v for k, v in parts.items())
        if self.dice_weight > 0:
            parts['dice'] = soft_dice_loss(outputs['mask'], mask_t)
            total = total + self.dice_weight * parts['dice']
        if self.semantic_weight > 0:
            parts['semantic'] = semantic_loss(outputs, targets)
            total = total + self.semantic_weight * parts['semantic']
        return total, parts


def other_objects(targets: dict[str, torch.Tensor], mask_t: torch.Tensor) -> torch.Tensor:
    """(B, 1, h, w) in [0, 1]: pixels of any object in expression b's image that are not its target.

    Objects come from the semantic category labels (> 0), taken per expression through
    ``targets['image_index']`` (identity when absent) and resized (nearest) to the mask grid.
    """
    if 'semantic' not in targets:
        raise KeyError(
            "distractor_weight > 0 needs 'semantic' in the targets: load the data with semantic labels"
        )
    labels = _semantic_labels(targets)
    index = targets.get('image_index')
    if index is None:
        if labels.shape[0] != mask_t.shape[0]:
            raise ValueError(
                f'distractor_weight: {labels.shape[0]} label images for {mask_t.shape[0]} expressions '
                "and no targets['image_index']"
            )
        index = torch.arange(mask_t.shape[0], device=labels.device)
    objects = (labels[:, :1] > 0).to(mask_t.dtype)[index.to(labels.device)]
    objects = F.interpolate(objects, size=mask_t.shape[-2:], mode='nearest').to(mask_t.device)
    return objects * (1.0 - mask_t)


SEMANTIC_OUTPUTS = ('semantic_category', 'semantic_colour')  # label channels 0 and 1


def semantic_loss(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]) -> torch.Tensor:
    """Mean of the category and colour cross-entropies; the logits are upsampled to the label grid."""
    missing = [f'{key!r} in the outputs' for key in SEMANTIC_OUTPUTS if key not in outputs]
    missing += ["'semantic' in the targets"] if 'semantic' not in targets else []
    if missing:
        raise KeyError(
            f'semantic_weight > 0 needs {" and ".join(missing)}: build the model with head.semantic_aux '
            'and load the data with semantic labels'
        )
    labels = _semantic_labels(targets)
    losses = []
    for channel, key in enumerate(SEMANTIC_OUTPUTS):
        logits = outputs[key].float()
        if logits.shape[0] != labels.shape[0]:
            raise ValueError(f'{key}: {logits.shape[0]} images of logits for {labels.shape[0]} of labels')
        if logits.shape[-2:] != labels.shape[-2:]:
            logits = F.interpolate(logits, size=labels.shape[-2:], mode='bilinear', align_corners=False)
        target = labels[:, channel].long()
        if bool((target >= 0).any()):
            losses.append(F.cross_entropy(logits, target, ignore_index=-1))
        else:  # no labelled pixel (no sidecars): a zero that keeps the graph
            losses.append(logits.sum() * 0.0)
    return 0.5 * (losses[0] + losses[1])


def _semantic_labels(targets: dict[str, torch.Tensor]) -> torch.Tensor:
    labels = targets['semantic']
    if labels.dim() != 4 or labels.shape[1] != 2:
        raise ValueError(f'targets["semantic"] must be (B, 2, h, w) labels; got {tuple(labels.shape)}')
    return labels


def _weighted_smooth_l1(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    return (weight * F.smooth_l1_loss(pred, target, reduction='none')).mean()


def soft_dice_loss(logits: torch.Tensor, target: torch.Tensor, eps: float = 1.0) -> torch.Tensor:
    """1 - soft Dice per sample, averaged over the batch; logits and target (B, 1, H, W)."""
    prob = torch.sigmoid(logits).flatten(1)
    target = target.flatten(1)
    inter = (prob * target).sum(1)
    return (1.0 - (2.0 * inter + eps) / (prob.sum(1) + target.sum(1) + eps)).mean()
