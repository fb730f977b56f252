# GeoLanG as the paper trains it, on the real OCID-VLG (`multiple`), 4 GPUs with DDP:
#
#   torchrun --nproc_per_node 4 -m geolang_core.cli train --config configs/train/paper_ocid_vlg.yaml \
#       --data /path/to/OCID-VLG --out runs/geolang-paper-ocid
#
# Batch 6 per GPU = 24 in total (CROG's); Adam at 10**-4.5, backbone at 0.1x, 50 epochs, decay at 35.
# For novel-instances: --version novel-instances --epochs 200 --milestones 50 100 150.
version: multiple
preset: geolang-paper
epochs: 50
batch_size: 6
lr: 3.1622776601683795e-05   # 10**-4.5
backbone_lr_mult: 0.1
milestones: [35]
gamma: 0.1
seed: 0
augment: false        # CROG trains OCID-VLG without augmentation
val_every: 0          # validate at every epoch end
workers: 6
device: cuda
amp: true
sync_bn: true
log_every: 50
