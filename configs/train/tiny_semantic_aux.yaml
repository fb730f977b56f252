# The SHIPPED checkpoint's recipe (since 2026-12-18; make shipped-checkpoint copies its best_iou):
# tiny_text_tuned_twostep.yaml plus one change, the auxiliary
# semantic loss: a small head on the stride-16 ADCI embedding predicts every visible object's category
# and colour per pixel (labels from the generator's meta sidecars; geolang_core/data/semantic.py),
# cross-entropy weighted 0.5. Why: a referring batch supervises one object per sentence, so the randomly
# initialised image encoder learns what a mug or a green thing looks like only through the sentences
# that name them; the sidecars label all of them in every frame.
#
#   geolang train --config configs/train/tiny_semantic_aux.yaml --data data/synth_train2k --out runs/semantic-aux
#
# Measured (2026-12-18, a 2-core AVX2-only AMD EPYC, fp32, machine otherwise idle): 7000 steps in 95 min;
# validation IoU / J@1 every 1000 steps 25/24, 34/28, 42/38, 53/45, 63/56, 66/60, 66/59 at the end. On the
# fresh seed-777 set, --single-object, best_iou (the last step): multiple/test 65.7 IoU / 59.7 J@1,
# novel-instances 67.0 / 62.5; simtrial grasps 34+24 (seed 2024) and 33+25 (seed 7) of 80.
# Shipped again on 2026-12-19 with the budget raised to the allowed 100 min, on a 2-core EPYC with AVX512-BF16
# (native bfloat16 autocast, ~2 steps/s), machine idle: 11886 steps; validation IoU / J@1 every 1000 steps
# 24/23, 34/27, 45/39, 58/48, 59/49, 69/61, 70/64, 70/65, 72/65, 73/69, 75/72 (best_iou, step 11000), 74/71 at the end.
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
model_overrides: {backbone.appearance_prior: mobilenet_v2, text.train_layers: 2, head.semantic_aux: true}
augment: true
val_every: 1000
val_limit: 300
workers: 1
threads: 2
time_budget_min: 100
log_every: 20
device: cpu
