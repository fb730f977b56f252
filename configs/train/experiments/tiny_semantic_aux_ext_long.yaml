# Section 21's open question: the extended catalogue (six more seen kinds) cost the core kinds 5.5 IoU
# on validation, most likely because in the same 100 minutes they got 28% fewer training expressions.
# This is the shipped recipe with one change, a 120-minute budget in place of 100, trained on the
# extended-catalogue data, so that the core kinds get back most of their passes while the new kinds
# stay. With the data's 13 minutes `make shipped-checkpoint` would stay inside issue 23's 150.
#
#   geolang train --config configs/train/experiments/tiny_semantic_aux_ext_long.yaml \
#       --data data/synth_ext2k --out runs/semantic-aux-ext-long
#
# What it measured: docs/experiments.md.
loss: {fg_weight: 4.0, dice_weight: 1.0, quality_weight: 10.0, grasp_fg_weight: 20.0, semantic_weight: 0.5}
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
model_overrides:
  backbone.appearance_prior: mobilenet_v2
  text.train_layers: 2
  head.semantic_aux: true
augment: true
val_every: 1000
val_limit: 300
workers: 0            # load in this process: on 2 cores a loader worker stalls torch's threads
threads: 2
time_budget_min: 120   # 100 in the shipped recipe: see the header
log_every: 20
device: cpu
