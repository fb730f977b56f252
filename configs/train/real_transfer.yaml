# A checkpoint meant to find named objects on real RealSense frames, trained from what can be made
# offline: `make real-transfer-checkpoint` generates the data and trains, at most 150 min on a 2-core
# CPU in all, and writes runs/real-transfer/ only. The shipped checkpoint stays as it is until the
# new one is copied over by hand, after it has been scored (geolang eval-boxes, geolang eval, simtrial):
#
#   geolang synth --out data/synth_real2k --scenes 2000 --seed 1000 --look realistic --grasp-labels physics --workers 2
#   geolang train --config configs/train/real_transfer.yaml --data data/synth_real2k --out runs/real-transfer
#   cp runs/real-transfer/best_iou.safetensors geolang_core/checkpoints/geolang-tiny-synth.safetensors
#   cp runs/real-transfer/best_iou.json        geolang_core/checkpoints/geolang-tiny-synth.json
#
# It is the shipped recipe (tiny_semantic_aux.yaml) with what is meant to carry over to real frames:
# - the realistic look (textured and two-tone objects, real table materials, floor, walls and
#   furniture beyond the table, unnamed distractors, lights, sensor and D4xx stereo-depth effects),
#   with grasp labels from simulated pick trials (--grasp-labels physics) rather than geometric rules;
# - ADCI on the geometry-enhanced features, as the paper wires it (adci.inputs: geometry);
# - the ImageNet MobileNetV2 as a full appearance stream, fused at strides 8, 16 and 32 from the first
#   step (backbone.appearance_fusion: stream), and kept frozen. Why the stream and not fine-tuning:
#   the real-frame failures are about appearance (bowls taken for mugs, floor and chairs taken for
#   objects, printed packaging never chosen), and ImageNet's features are the only ones here learnt on
#   real photographs. Zero-initialised side inputs let the randomly initialised VMamba fit the
#   synthetic look first and admit the prior only as far as synthetic frames reward it; the stream
#   makes the pretrained features shape the fused maps from the start. Fine-tuning its blocks on
#   rendered frames with three-image batches would move exactly those features towards the renderer,
#   costs backward passes through them, and adds 5 MB per checkpoint; the frozen stream keeps them
#   as they are on real frames and costs 0.26 M parameters and about 1 MB.
# With a wall-clock budget the run ends by time; make real-transfer-checkpoint shortens the budget
# when the data took longer than planned, so that the whole target stays within 150 min.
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
  backbone.appearance_fusion: stream
  adci.inputs: geometry
  text.train_layers: 2
  head.semantic_aux: true
augment: true
val_every: 1000
val_limit: 300
workers: 0            # load in this process: on 2 cores a loader worker stalls torch's threads
threads: 2
time_budget_min: 110
log_every: 20
device: cpu
