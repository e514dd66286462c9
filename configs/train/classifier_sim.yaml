# Made: models/classifier/sim_encoder.onnx + prototypes_rgb_sim.* (the simulated RGB camera's encoder
# and prototypes, loaded by configs/profiles/sim.yaml; the thermal camera's are classifier_sim_ir.yaml's). `eyeinsky train classifier_sim` or
# `python -m training.sim_encoder_train`. The ImageNet EfficientNet-Lite0 frozen (its pooled features
# cached once per crop) and an embedding head trained with the RGB teacher's loss (classifier.yaml) on
# simulator crops of both cameras: the suite rendered with tuning seeds plus random simulator samples;
# another tuning seed calibrates. Held-out seeds are never rendered here.
out_dir: work/classifier/sim_encoder
cache: work/classifier/sim
suite_seeds: [1, 2, 3, 4]
suite_step: 4
suite_duration_s: 8.0
whole_mixed_class: true
full_step: 3
samples: 6000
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
hidden: 256
head_dropout: 0.2
lr: 0.001
weight_decay: 0.01
batch_size: 128
epochs: 30
focal_gamma: 2.0
logit_scale: 14.0
supcon_weight: 0.5
supcon_temperature: 0.2
prototype_k: 8
crops_per_prototype: 200
unknown_percentile: 2.0
threads: 2
seed: 0
modalities: [rgb, ir]
export_encoder: models/classifier/sim_encoder.onnx
export_prototypes: models/classifier/prototypes_rgb_sim.npz
# This encoder's thermal prototypes are not shipped (the thermal camera uses the fine-tuned tail).
export_prototypes_ir: work/classifier/sim_encoder/prototypes_ir_headonly.npz
