"""Detection stage: ONNX detectors (shipped centre-heatmap model, RF-DETR exports) run with onnxruntime."""

from perception.detection.config import DetectorConfig
from perception.detection.onnx_detector import (
    CenterNetOnnxDetector,
    Detector,
    RFDETROnnxDetector,
    build_detector,
)

__all__ = ["CenterNetOnnxDetector", "Detector", "DetectorConfig", "RFDETROnnxDetector", "build_detector"]
