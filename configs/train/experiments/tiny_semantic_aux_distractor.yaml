# Target selection on the shipped recipe: tiny_semantic_aux.yaml plus one change, an extra mask-BCE
# weight on the pixels of the other objects in the sentence's image (loss.distractor_weight 4.0, the
# same as the target's fg_weight, so a distractor pixel counts as much as a target pixel). Why: the
# cluttered simtrial misses are masks on the wrong object, and the plain weight lets the few distractor
# pixels vanish among the table's.
#
#   geolang train --config configs/train/experiments/tiny_semantic_aux_distractor.yaml \
#       --data data/synth_train2k --out runs/semantic-aux-distractor
#
# What it measured: docs/experiments.md.
loss: {fg_weight: 4.0, dice_weight: 1.0, quality_weight: 10.0, grasp_fg_weight: 20.0, semantic_weight: 0.5, distractor_weight: 4.0}
version: multiple
preset: geolang-tiny
epochs: 1000          # the time budget ends the run first
batch_size: 8         # validation batches
images_per_batch: 3
max_per_image: 4
bf16: auto            # bfloat16 autocast where the CPU has AMX or AVX512-BF16, else fp32
lr: 3.0e-4
backbone_lr_mult: 1.0
text_lr_mult: 0.1
milestones: [0.45, 0.75]
gamma: 0.3
seed: 0
model_overrides: {backbone.appearance_prior: mobilenet_v2, text.train_layers: 2, head.semantic_aux: true}
augment: true
val_every: 1000
val_limit: 300
workers: 0            # load in this process: on 2 cores a loader worker stalls torch's threads
threads: 2
time_budget_min: 100
log_every: 20
device: cpu
