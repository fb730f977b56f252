# The shipped checkpoint geolang_core/checkpoints/geolang-tiny-synth: geolang-tiny on synthetic scenes,
# one 2-core CPU, at most 95 min of training (+ a final validation and the writes).
#
#   geolang synth --out data/synth_train --scenes 600 --seed 1000 --workers 2
#   geolang train --config configs/train/shipped_tiny.yaml --data data/synth_train --out runs/shipped-tiny
#   cp runs/shipped-tiny/best_j1.safetensors geolang_core/checkpoints/geolang-tiny-synth.safetensors
#   cp runs/shipped-tiny/best_j1.json        geolang_core/checkpoints/geolang-tiny-synth.json
#
# Deviations from the paper's recipe, and why: the image backbone is randomly initialised here (no
# pretrained VMamba weights can be fetched), so it trains at the full lr (backbone_lr_mult 1.0, not 0.1)
# and the lr is 10x the paper's 10**-4.5; with a wall-clock budget instead of 50 epochs, the single
# decay comes at 80% of the run.
# Loss: with ~5% foreground and sparse grasp-quality targets, the CROG weights (BCE fg 0.5, all tasks 1)
# left the mask near "all background" after 25 min here (val IoU 0.004 at step 900); stronger foreground
# weighting, a soft-Dice term and a 5x quality weight learn much faster (overfit check: IoU 0.43 vs ~0
# on 16 samples in 200 steps).
# The grasp maps also need their grasp regions weighted up (1 + 20 x quality target): without it the
# quality peaks stay under 0.15 (no grasp passes the 0.4 threshold) and widths collapse to ~0 (J@1 = 0).
loss: {fg_weight: 4.0, dice_weight: 1.0, quality_weight: 10.0, grasp_fg_weight: 20.0}
version: multiple
preset: geolang-tiny
epochs: 1000          # the time budget ends the run first
batch_size: 8
lr: 3.0e-4
backbone_lr_mult: 1.0
milestones: [0.8]
gamma: 0.1
seed: 0
augment: true
val_every: 300
val_limit: 200
workers: 1
threads: 2
time_budget_min: 95
log_every: 20
device: cpu
