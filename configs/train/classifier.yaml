# Made: models/classifier/rgb_encoder.onnx + prototypes_rgb.* (the RGB encoder, and the teacher that
# distill_flip.yaml and distill_supervised_flip.yaml read). `eyeinsky train classifier`.
# EfficientNet-Lite0 (ImageNet) + LoRA (r=8, alpha=32 as thesis table 3.2) on the 1x1
# expand/project convs of blocks 8-15 + a 1280->128 embedding head. Real RGB clips, split by clip.
out_dir: work/classifier/teacher
cache: work/classifier/cache_96_s5.npz
crop_size: 96
frame_step: 5
padding: 1.5
min_crop_px: 32.0
dim: 128
lora_r: 8
lora_alpha: 32
lora_dropout: 0.0
lr: 0.0005
weight_decay: 0.01
batch_size: 128
epochs: 4
focal_gamma: 2.0
logit_scale: 14.0
supcon_weight: 0.5
supcon_temperature: 0.2
unknown_percentile: 2.0
threads: 1
seed: 0
export_encoder: models/classifier/rgb_encoder.onnx
export_prototypes: models/classifier/prototypes_rgb.npz
