# A live camera on the companion computer, attitude from the autopilot over MAVLink, results on
# MAVLink and Zenoh (loopback only unless you add endpoints):
#   eyeinsky run --config configs/examples/live_camera.yaml
source:
  spec: "0"                 # camera index; or rtsp://..., or a GStreamer pipeline ending in appsink
  modality: rgb
  hfov_rad: 1.2             # the lens, for bearings and the IMU homography
  live_queue_size: 1        # always process the newest frame
detector:                   # a 640x512-class camera: see configs/default.yaml
  model: models/detector/eyeinsky_det.onnx
  input_scale_rgb: 0.5
  box_scale_rgb: 1.0        # tight boxes (the calibrated scale/pad only reproduce the dataset's label margin)
  box_pad_rgb: 0.0
mavlink:
  url: udpin:127.0.0.1:14551
zenoh:
  enabled: true
outputs:
  video: false              # long live runs: keep disk use down
runtime:
  progress: false
