# The simulated 360x360 camera on a CPU without 8-bit dot-product instructions (no VNNI/AMX: an older
# Xeon, many cloud VMs), where the int8 detector takes ~37 ms a frame instead of ~9:
#   eyeinsky run --config configs/examples/cpu_without_vnni.yaml
#   eyeinsky bench stages --sizes 360x360 --config configs/examples/cpu_without_vnni.yaml
# Measured on a 2-vCPU Xeon @ 2.0 GHz without VNNI (2026-12-18, docs/RESULTS.md "The same code on a
# second machine" and "What the CPU-only knobs buy"):
# - The detector sees the frame at 0.75 scale (272x272 instead of 352x352), shrunk bilinearly (area
#   averaging costs ~3 ms at a ratio that is not a whole number): detect stage 42 -> 26 ms. The losses
#   sit in a few scenarios (M2 59.3 -> 51.4, X1 38.3 -> 34.2, S4 68.2 -> 64.7); the default keeps
#   full resolution where the CPU allows it.
# - spin_wait: false lets onnxruntime's worker threads sleep between parallel sections instead of
#   busy-waiting on the two cores the other stages need (default pipeline: 18.8 -> 20.0 fps, CPU
#   98-108 -> 86-88 ms a frame; thermal p99 131-137 -> 147-150 ms, so weigh it for an IR camera).
# - Flow at 0.4 scale (144 px instead of 180) and the classifier without its mirrored-crop TTA take
#   ~1 ms off the median and half the every-3rd-frame classify spike off p99 (RGB crop macro-F1 on the
#   real validation crops 0.886 -> 0.882).
# Together: 8-s sim suite RGB HOTA 61.46 -> 60.31 (IDSW at most 1 per scenario); 30.8-33.9 fps median,
# p99 40-44 ms in three runs with CPU steal under 0.3 % (the same runs without the last two changes:
# 29.0-31.8 fps, p99 48-52 ms). A busy host (steal ~40 %) halves that.
# The thermal camera loads the fp32 twin on such a CPU and keeps its mirrored-frame TTA: 8.2 fps there
# (detect ~109 ms). flip_tta_ir: false runs at 14.6 fps (detect ~57 ms) but scored 49.96 instead of
# 50.91 on the 8-s thermal suite, just under its bar of 50; set it where speed matters more.
detector:
  spin_wait: false
  input_scale_rgb: 0.75
  resize: linear
  flip_tta_ir: true
egomotion:
  flow_scale: 0.4
classifier:
  flip_tta_rgb: false
