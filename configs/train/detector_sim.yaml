# Made: models/detector/eyeinsky_det_sim.onnx (+ _int8), the simulated camera's detector.
# Warm start from the simulator ONNX it replaces (training/detector_from_onnx.py: its folded weights,
# every BatchNorm frozen), fine-tuned on simulator frames only: frames of every scenario of the table
# rendered at training seeds 100-999, RGB and thermal (training.detector_simpool --suite). Real
# footage does not use this model, so no real frames are mixed in. Steps (models/detector/MODEL_CARD.md):
#   git show 88104dd:models/detector/eyeinsky_det_sim.onnx > work/detector_sim/init.onnx
#   nice -n 10 python -m training.detector_simpool --suite --out work/detector_sim/pool --seeds 100-110
#   nice -n 10 eyeinsky train detector --config configs/train/detector_sim.yaml
# Detector training (training/detector_train.py: DetectorTrainConfig).
out_dir: work/detector_sim
cache_dir: work/detector_sim
init_onnx: work/detector_sim/init.onnx
sim_fraction: 1.0
sim_pool_glob: work/detector_sim/pool/*.npz
# The runtime sees the simulator's frames at scale 1: a milder zoom than the real crops get.
sim_scale_range: [0.75, 1.33]
crop: 128
batch: 24
freeze_blocks: 3
# A warm start: lower peaks than a training from ImageNet weights, so the first steps do not undo it.
lr_head: 0.0006
lr_backbone: 0.0002
weight_decay: 0.0001
warmup_steps: 50
max_steps: 20000
time_budget_min: 42
threads: 2
ckpt_every_min: 3
torch_eval: false
seed: 0
