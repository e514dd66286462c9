# A recorded thermal clip with its telemetry (layout of `eyeinsky sim render`):
#   eyeinsky run --config configs/examples/recorded_ir.yaml
# Paths are relative to the working directory; --source / --telemetry on the command line win.
source:
  spec: runs/sim/M2/thermal.mp4
  telemetry: runs/sim/M2/telemetry.csv
  modality: ir
outputs:
  draw_tentative: true
