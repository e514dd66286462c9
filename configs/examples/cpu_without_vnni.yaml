# The simulated 360x360 camera on a CPU without 8-bit dot-product instructions (no VNNI/AMX: an older
# Xeon, many cloud VMs), where the int8 detector takes ~37 ms a frame instead of ~9:
#   eyeinsky run --config configs/examples/cpu_without_vnni.yaml
#   eyeinsky bench stages --sizes 360x360 --config configs/examples/cpu_without_vnni.yaml
# The detector sees the frame at 0.75 scale (272x272 instead of 352x352), shrunk bilinearly (area
# averaging costs ~3 ms at a ratio that is not a whole number). Measured on a 2-vCPU Xeon @ 2.0 GHz
# without VNNI (2026-12-18, docs/RESULTS.md "The same code on a second machine"):
#   8-s sim suite RGB HOTA 61.46 -> 60.29 (IDSW at most 1 per scenario), detect stage 42 -> 26 ms,
#   26-27 fps median instead of 18-19, p99 57-64 ms: faster, still short of 30 fps / p99 50 ms there.
# The losses sit in a few scenarios (M2 59.3 -> 51.4, X1 38.3 -> 34.2, S4 68.2 -> 64.7); the default
# keeps full resolution where the CPU allows it.
# The thermal camera loads the fp32 twin on such a CPU and keeps its mirrored-frame TTA: 8.2 fps there
# (detect ~109 ms). flip_tta_ir: false runs at 14.6 fps (detect ~57 ms) but scored 49.96 instead of
# 50.91 on the 8-s thermal suite, just under its bar of 50; set it where speed matters more.
# spin_wait: false lets onnxruntime's worker threads sleep between parallel sections instead of
# busy-waiting on the two cores the other stages need (default pipeline there: 18.8 -> 20.0 fps, CPU
# 98-108 -> 86-88 ms a frame; thermal p99 131-137 -> 147-150 ms, so weigh it for an IR camera).
detector:
  spin_wait: false
  input_scale_rgb: 0.75
  resize: linear
  flip_tta_ir: true
