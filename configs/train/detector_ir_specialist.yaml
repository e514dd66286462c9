# One model or two (issue: 'RGB and IR: one model ... or two models - measure which is better'): the
# phase-1 checkpoint continued on IR only (real IR train clips + the simulator's grey renders) for the
# same 30 min / ~3000 steps on 1 thread as detector_shared_control.yaml, which continues it on both
# sensors. Real IR val (step 10, shipped box calibration): IR specialist F1 0.863 / AP50 0.828, shared
# 0.872 / 0.841 (RGB 0.830 / 0.793): one model for both is at least as good on IR, so one ships.
# Needs work/detector/ckpt_phase1_final.pt (configs/train/detector.yaml's first 78 min).
out_dir: work/detector_ir_specialist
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
time_budget_min: 108
threads: 1
p_ir: 1.0
sim_fraction: 0.1
p_copy_paste: 0.3
giou_weight: 2.0
cls_weight: 0.2
ckpt_every_min: 5
eval_every_min: 15
eval_stride: 4
torch_eval: false
seed: 0
init_from: work/detector/ckpt_phase1_final.pt
sim_grey_only: true
