"""The overlay drawn on every picture a person sees: annotated.mp4, the live stream, Foxglove.

Each shown track gets its box in its class colour and a caption with ID, class, class confidence,
detection confidence and range; a one-line header names the frame, modality, ego-motion cue and
track count. One module, so the recorded video and the live stream can never disagree.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.sinks.files_sink import reportable
from perception.types import FrameResult, Track, TrackState

# BGR colours by class label; unknown is grey so an unclassified track is visibly so.
CLASS_COLOURS = {
    "drone": (0, 0, 255),
    "bird": (0, 200, 0),
    "airplane": (255, 128, 0),
    "helicopter": (0, 200, 255),
}
UNKNOWN_COLOUR = (200, 200, 200)


def track_caption(t: Track) -> str:
    """``#7 drone 0.91 | det 0.84`` (+ ``r=120m`` when a range estimate exists)."""
    cap = f"#{t.track_id} {t.label} {t.label_confidence:.2f} | det {t.score:.2f}"
    if t.range is not None and np.isfinite(t.range.range_m):
        cap += f" r={t.range.range_m:.0f}m"
    return cap


def annotate(result: FrameResult, draw_tentative: bool = False) -> np.ndarray:
    """A copy of the frame with every shown track drawn on it and a one-line status header."""
    img = result.frame.image.copy()
    h, w = img.shape[:2]
    scale = max(0.35, min(1.0, w / 1280.0 * 0.9))
    thick = 1 if w < 800 else 2
    for t in result.tracks:
        if t.state == TrackState.TENTATIVE and not draw_tentative:
            continue
        if t.state not in (TrackState.CONFIRMED, TrackState.TENTATIVE) or t.time_since_update > 0:
            continue
        colour = CLASS_COLOURS.get(t.label, UNKNOWN_COLOUR)
        x1, y1, x2, y2 = (int(round(float(v))) for v in t.box)
        cv2.rectangle(img, (x1, y1), (x2, y2), colour, thick if t.state == TrackState.CONFIRMED else 1)
        cap = track_caption(t)
        (tw, th), base = cv2.getTextSize(cap, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
        ty = y1 - 3 if y1 - th - base - 3 >= 0 else min(h - 1, y2 + th + 3)
        tx = max(0, min(x1, w - tw - 1))
        cv2.rectangle(img, (tx, ty - th - 2), (tx + tw + 1, ty + base - 1), (0, 0, 0), -1)
        cv2.putText(img, cap, (tx, ty), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
    total = result.timings_ms.get("total")
    n_shown = sum(1 for t in result.tracks if reportable(t))
    head = f"frame {result.frame.seq} {result.frame.modality} ego:{result.homography.source} tracks:{n_shown}"
    if total is not None:
        head += f" {total:.1f}ms"
    (tw, th), base = cv2.getTextSize(head, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.rectangle(img, (0, 0), (tw + 6, th + base + 5), (0, 0, 0), -1)
    cv2.putText(img, head, (3, th + 3), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return img
