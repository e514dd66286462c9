# A quick look at another scenario without the classifier:
#   eyeinsky run --config configs/examples/sim_quick.yaml
source:
  spec: sim:M5
  sim_duration_s: 5.0
  sim_width: 640
  sim_height: 512
classifier:
  enabled: false
