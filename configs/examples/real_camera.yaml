# A real camera like the drone-detection dataset's (RGB 640x512, IR 320x256): the detector settings
# its validation numbers were measured with (models/detector/MODEL_CARD.md). Merge it with your source:
#   eyeinsky run --config configs/examples/real_camera.yaml --source flight.mp4 --modality ir
detector:
  model: models/detector/eyeinsky_det.onnx
  input_scale_rgb: 0.5
  input_scale_ir: 1.0
  box_scale_rgb: 0.9        # label-margin calibration on the TRAIN clips (detector_calibrate)
  box_scale_ir: 0.85
  box_pad_rgb: 3.0          # frame pixels per side, after the scale
  box_pad_ir: 1.5
  refine_small_boxes: false # the dataset labels carry a margin; refinement would shrink boxes below it
# Mirrored-frame test-time augmentation on RGB: validation F1 0.833 -> 0.851, AP50 0.804 -> 0.816 for
# ~1.8x the detector's time (640x512: the detect stage goes from ~17 to ~30 ms). IR meets its targets
# without it (0.866; 0.873 with it, for twice the time). Set false for the faster pipeline.
  flip_tta_rgb: true
  flip_tta_ir: false        # configs/default.yaml turns it on for the simulated thermal camera
# Re-find gate (a fraction of the image diagonal) halved from the simulator's: see docs/decisions.md.
tracker:
  refind: {max_dist: 0.1}
