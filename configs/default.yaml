# Defaults of `eyeinsky run`. A file given with --config is deep-merged over this one, and
# command-line flags over both. Unknown keys are errors. Relative model paths are relative to the
# repository root.

source:
  spec: "sim:M2"          # video file | camera index | rtsp://... | gstreamer pipeline | sim:<scenario>
  modality: rgb           # rgb | ir
  telemetry: null         # telemetry.csv (layout: docs/INTERFACES.md) or the flight's .tlog beside a recorded video
  telemetry_offset_s: 0.0 # telemetry time at the video's first frame (a .tlog counts from its first ATTITUDE)
  hfov_rad: 0.6           # used when the video has no camera.json beside it
  fps: null               # override what the video file reports; sim: render at this rate
  sim_duration_s: 12.0
  sim_width: 360
  sim_height: 360
  sim_seed: 0
  sim_ir_image: thermal   # thermal | pseudo_ir: which simulated image an `ir` run sees
  live_queue_size: 1      # capture thread keeps only the latest frame(s); older ones are dropped and counted
  live_read_timeout_s: 2.0
  live_reconnect_s: 10.0  # a lost camera/stream is reopened for this long (growing pauses) before the run stops

# Stage sections: the stages' own defaults apply (see `eyeinsky run --print-config` for every
# value); set only what you change, e.g. `tracker: {min_hits: 2}`.
egomotion: {}
# The built-in source is the simulated 360x360 camera, whose ground truth is the tight visible
# extent: full-resolution input and raw boxes. The dataset's 640x512 RGB / 320x256 IR cameras use
# 0.5 / 1.0 input scale and the label-margin box calibration (scale 0.9 / 0.85, then +3 / +1.5 px
# per side: the stage defaults, see models/detector/MODEL_CARD.md); configs/examples/real_camera.yaml
# sets them back.
# The simulated camera also uses the detector's second training phase (35 % simulator samples,
# configs/train/detector_finetune.yaml): better on rendered frames, worse on real footage.
detector:
  model: models/detector/eyeinsky_det_sim_int8.onnx   # static int8 QDQ; simulator F1 0.542 vs fp32 0.539
  input_scale_rgb: 1.0
  box_scale_rgb: 1.0
  box_scale_ir: 1.0
  box_pad_rgb: 0.0
  box_pad_ir: 0.0
  refine_small_boxes: true   # simulator ground truth is the tight visible extent (see box_refine.py)
  # Mirrored-frame test-time augmentation on the thermal camera: sim suite (8 s, 18 scenarios) thermal
  # HOTA 49.33 -> 50.26, and 45.39 -> 46.17 on a second rendering (seed 1) not used to choose it; the
  # detect stage costs ~1.8x (docs/RESULTS.md, Latency). RGB passes its bar without it and stays faster.
  flip_tta_ir: true
tracker: {}
classifier: {}
geometry: {}
mavlink: {}
zenoh: {}
stream: {}    # live annotated H.264 over RTP/UDP to 127.0.0.1:5600 (live and sim sources; --no-stream)
foxglove: {}  # run.mcap every run (--no-mcap); WebSocket live view with --foxglove

outputs:
  dir: runs               # parent of runs/<time>/ when --out is not given
  video: true
  video_name: annotated.mp4
  video_fourcc: mp4v
  draw_tentative: false
  jsonl: true
  mot: true
  async_queue: 64

runtime:
  max_frames: null
  progress: true
  evaluate: true          # score against ground truth when there is some (sim, or gt/gt.txt beside a video)
  attitude_max_age_s: 0.2
  vehicle: uav1
