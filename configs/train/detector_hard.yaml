# Tried as a successor of models/detector/eyeinsky_det.onnx, not shipped (docs/decisions.md, "#30 —
# real-camera detector, hard-example fine-tune"): a hard-example fine-tune of the shipped real-camera
# detector. Warm start from its ONNX (training/detector_from_onnx.py: folded weights, every BatchNorm
# frozen), a low-learning-rate warm restart on a short cosine, real clips only (this model serves real
# cameras; the simulator has its own), with the weak subsets oversampled by clip distance bin and
# class (sample_weights). Same architecture and runtime input scales, so latency and size are unchanged.
#   cp models/detector/eyeinsky_det.onnx work/det4/init.onnx
#   nice -n 10 eyeinsky train detector --config configs/train/detector_hard.yaml
#   python -m training.onnx_export work/det4/ckpt_last.pt work/det4/cand.onnx
# Detector training (training/detector_train.py: DetectorTrainConfig).
out_dir: work/det4
cache_dir: work/det4
init_onnx: work/det4/init.onnx
train_step_ir: 6        # every 6th frame of each IR train clip
train_step_rgb: 8       # every 8th frame of each RGB train clip (RGB cached at 0.5x = 320x256)
val_step: 10
crop: 128
batch: 24
freeze_blocks: 3
# A warm restart: about a third of the original peaks, so the first steps do not undo the start.
lr_head: 0.0006
lr_backbone: 0.0002
weight_decay: 0.0001
warmup_steps: 50
max_steps: 20000
time_budget_min: 74
threads: 2
p_ir: 0.5
sim_fraction: 0.0
p_copy_paste: 0.3
# RGB distant targets are 2-4 px at the half-resolution input and the weakest subset; close targets
# and helicopters are the next weakest in both sensors.
sample_weights:
  RGB: {DISTANT: 2.0, CLOSE: 1.5, helicopter: 1.5}
  IR: {CLOSE: 2.0, helicopter: 1.5}
giou_weight: 2.0
cls_weight: 0.2
ckpt_every_min: 3
torch_eval: false
seed: 0
