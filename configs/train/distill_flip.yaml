# Made: models/classifier/ir_encoder.onnx + prototypes_ir.* (the shipped IR encoder, the runtime
# default). `eyeinsky train distill`. The IR student by cross-modal distillation from the RGB teacher
# (thesis eq. 3.12), loss weights from thesis table 3.2 "LoRA + CMKD (IR)": lambda_clip 0.5, lambda_kl 1,
# lambda_cross (focal) 0.3, focal gamma 0, KD temperature 4, LoRA r 8 / alpha 32; SupCon 0.1 (T 0.2).
# Crops and their mirror images (flip_augment), 10 epochs; ~45 min on 2 cores. Its scores and the
# schedules tried are in models/classifier/MODEL_CARD.md.
mode: distill
out_dir: work/classifier/student_flip10
teacher_config: configs/train/classifier.yaml
teacher_dir: work/classifier/teacher
cache: work/classifier/cache_96_s5.npz
feature_dir: work/classifier/ir_features
flip_augment: true
crop_size: 96
dim: 128
lora_r: 8
lora_alpha: 32
lora_dropout: 0.0
lr: 0.0005
weight_decay: 0.01
paired_batch: 64
ir_batch: 64
epochs: 10
lambda_clip: 0.5
lambda_kl: 1.0
lambda_focal: 0.3
lambda_supcon: 0.1
focal_gamma: 0.0
focal_logit_scale: 14.0
kd_temperature: 4.0
supcon_temperature: 0.2
unknown_percentile: 2.0
threads: 1
seed: 0
export_encoder: models/classifier/ir_encoder.onnx
export_prototypes: models/classifier/prototypes_ir.npz
