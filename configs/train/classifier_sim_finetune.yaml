# The runtime-crop fine-tune of the sim encoder (`python -m training.sim_encoder_finetune --config
# configs/train/classifier_sim_finetune.yaml`). Not shipped (docs/decisions.md, "simulator classes,
# third pass"), so it writes under work/ and no profile loads it. It starts from the shipped sim encoder (sim_encoder.onnx, made by
# classifier_sim.yaml) and trains its tail and head again on the runtime's crops (the tracker's
# boxes) of training-seed recordings, random samples of every class and random samples of
# helicopters. The recordings are `bench.class_replay record` runs of the mixed-class scenarios at
# training seeds (100-999); their commands are in models/classifier/MODEL_CARD.md.
out_dir: work/classifier/sim_runtime
cache: work/classifier/sim_runtime_parts
init_encoder: models/classifier/sim_encoder.onnx
runtime_train: ["work/clsrec/train/s1[0-9][0-9].pkl"]
runtime_calibration: ["work/clsrec/train/s10[0-2].pkl"]
runtime_step: 1
max_runtime_crops_per_class: 1500
suite_seeds: []
samples: 1500
samples_seed: 60
max_sample_crops_per_class: 700
helicopter_samples: 600
helicopter_samples_seed: 61
helicopter_sample_px: [8.0, 40.0]
jitter_shift: 0.08
jitter_scale: 0.12
crop_size: 96
padding: 1.5
min_crop_px: 32.0
dim: 128
tail_blocks: 2
tail_lr_scale: 0.3
hidden: 256
head_dropout: 0.2
lr: 0.0005
weight_decay: 0.01
batch_size: 128
epochs: 4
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
export_encoder: work/classifier/sim_runtime/sim_encoder_runtime.onnx
export_prototypes: work/classifier/sim_runtime/prototypes_rgb_sim_runtime.npz
export_prototypes_ir: work/classifier/sim_runtime/prototypes_ir_sim_runtime.npz
