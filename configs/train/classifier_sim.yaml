# Made: models/classifier/sim_encoder.onnx + prototypes_{rgb,ir}_sim.* (the simulated camera's encoder
# and prototypes, loaded by configs/profiles/sim.yaml). `eyeinsky train classifier_sim` or
# `python -m training.sim_encoder_train`. The ImageNet EfficientNet-Lite0 with its last two MBConv
# blocks and head convolution fine-tuned (the frozen front's output cached once per crop) and an
# embedding head trained with the RGB teacher's loss (classifier.yaml) on simulator crops of both
# cameras: the suite rendered with tuning seeds plus random simulator samples; another tuning seed
# calibrates. Held-out seeds are never rendered here.
out_dir: work/classifier/sim_tail2
cache: work/classifier/sim
suite_seeds: [1, 2, 3, 4]
suite_step: 4
suite_duration_s: 8.0
whole_mixed_class: true
full_step: 3
samples: 3000
samples_seed: 30
max_suite_crops_per_class: 1500
max_sample_crops_per_class: 800
jitter_shift: 0.08
jitter_scale: 0.12
calibration_seeds: [0]
calibration_step: 6
crop_size: 96
padding: 1.5
min_crop_px: 32.0
dim: 128
# The last two blocks (stage 6's last, stage 7) and the 1x1 head convolution train at 0.3 x the
# head's learning rate; every BatchNorm keeps its ImageNet statistics.
tail_blocks: 2
tail_lr_scale: 0.3
hidden: 256
head_dropout: 0.2
lr: 0.001
weight_decay: 0.01
batch_size: 128
epochs: 6
focal_gamma: 2.0
logit_scale: 14.0
supcon_weight: 0.5
supcon_temperature: 0.2
prototype_k: 8
crops_per_prototype: 200
unknown_percentile: 2.0
threads: 1
seed: 0
modalities: [rgb, ir]
export_encoder: models/classifier/sim_encoder.onnx
export_prototypes: models/classifier/prototypes_rgb_sim.npz
export_prototypes_ir: models/classifier/prototypes_ir_sim.npz
