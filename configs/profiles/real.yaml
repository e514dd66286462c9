# A real camera: configs/default.yaml as it is. Chosen for every source that is not `sim:`, or with
# `--profile real` (e.g. to run the real-camera models on simulated frames).
{}
