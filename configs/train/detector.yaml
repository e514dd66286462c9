# Made: the phase-1 checkpoint (work/detector) that models/detector/eyeinsky_det.onnx continues
# (detector_long.yaml) and eyeinsky_det_sim.onnx fine-tunes (detector_finetune.yaml). `eyeinsky train detector`.
# Detector training (training/detector_train.py: DetectorTrainConfig).
# CPU budget: 2 shared cores; the schedule ends at time_budget_min even if max_steps is not reached.
out_dir: work/detector
cache_dir: work/detector
train_step_ir: 6        # every 6th frame of each IR train clip
train_step_rgb: 8       # every 8th frame of each RGB train clip (RGB cached at 0.5x = 320x256)
val_step: 10
crop: 128
batch: 24
freeze_blocks: 3
lr_head: 0.002
lr_backbone: 0.0005
weight_decay: 0.0001
warmup_steps: 50
max_steps: 20000
time_budget_min: 78
threads: 2
p_ir: 0.5
sim_fraction: 0.1
p_copy_paste: 0.3
giou_weight: 2.0
cls_weight: 0.2
ckpt_every_min: 3
eval_every_min: 15
eval_stride: 4
torch_eval: false
seed: 0
