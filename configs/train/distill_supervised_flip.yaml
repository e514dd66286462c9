# Made: models/classifier/ir_encoder_undistilled.onnx + prototypes_ir_undistilled.* (the undistilled
# baseline): the same student as distill_flip.yaml, same data, trained with the supervised terms only
# (focal + SupCon), no teacher, at its best schedule (6 epochs; models/classifier/MODEL_CARD.md has the
# comparison with the distilled student).
mode: supervised
out_dir: work/classifier/student_supervised_flip6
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
epochs: 6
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
export_encoder: models/classifier/ir_encoder_undistilled.onnx
export_prototypes: models/classifier/prototypes_ir_undistilled.npz
