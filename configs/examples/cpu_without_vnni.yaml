# The simulated 360x360 camera on a CPU without 8-bit dot-product instructions (no VNNI/AMX: an older
# Xeon, many cloud VMs), where the int8 detector is several times slower than with VNNI:
#   eyeinsky run --config configs/examples/cpu_without_vnni.yaml
#   eyeinsky bench stages --sizes 360x360 --config configs/examples/cpu_without_vnni.yaml
# What each setting trades (the measurements: docs/decisions.md, "CPU without VNNI"):
# - The detector sees the frame at 0.75 scale, shrunk bilinearly (area averaging costs more at a
#   ratio that is not a whole number): a faster detect stage for a little accuracy on small targets.
# - spin_wait: false lets onnxruntime's worker threads sleep between parallel sections instead of
#   busy-waiting on the two cores the other stages need (the default now does the same).
# - Flow at 0.4 scale and the classifier without its mirrored-crop TTA shorten the median frame and
#   halve the classify spike every third frame.
# Both cameras load the detector's 7-bit int8 twin on such a CPU (models/detector/precision.json:
# its 16-bit sums cannot saturate); the thermal camera keeps its mirrored-frame TTA; set
# flip_tta_ir: false where speed matters more than the last point of thermal accuracy.
detector:
  spin_wait: false
  input_scale_rgb: 0.75
  resize: linear
  flip_tta_ir: true
egomotion:
  flow_scale: 0.4
classifier:
  flip_tta_rgb: false
