# A seconds-long smoke run on a very small model (the tests use it): checks the loop, not the model.
# geolang train --config configs/train/smoke_tiny.yaml --data DIR --out runs/smoke
version: multiple
preset: geolang-tiny
model_overrides:
  input_size: 64
  backbone.dims: [8, 16, 32, 64]
  backbone.depths: [1, 1, 1, 1]
  dggm.heads: [2, 4, 8]
  adci.channels: 16
  adci.gate_hidden: 8
  head.fpn_out: [16, 32, 64]
  head.word_dim: 32
  head.vis_dim: 32
  head.decoder_ffn: 64
  head.projector_dims: [16, 8]
steps: 2
batch_size: 1
milestones: [0.5]
val_every: 1
workers: 0
threads: 1
log_every: 1
