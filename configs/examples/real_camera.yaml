# A real camera like the drone-detection dataset's (RGB 640x512, IR 320x256) is what
# configs/default.yaml now configures: every source that is not `sim:` gets it with no --config.
#   eyeinsky run --source flight.mp4 --modality ir
# This file is kept, empty, so that older command lines with `--config` still run; to run the
# real-camera settings on simulated frames, pass `--profile real`.
{}
