# Control for detector_ir_specialist.yaml: the phase-1 checkpoint continued on both sensors (the
# detector_long.yaml recipe) for the same 30 min / ~3000 steps on 1 thread. Real val (step 10): IR F1
# 0.872 / AP50 0.841, RGB 0.830 / 0.793 (the shipped 145-min model: IR 0.866 / 0.841, RGB 0.833 / 0.804).
# Needs work/detector/ckpt_phase1_final.pt (configs/train/detector.yaml's first 78 min).
out_dir: work/detector_shared_control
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
p_ir: 0.5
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
