"""Configuration of the track classifier (encoder + prototypes + voting)."""

from __future__ import annotations

from pydantic import Field

from common.config_loading import StrictModel


class ClassifierConfig(StrictModel):
    """Track classification: embed padded crops, nearest prototype by cosine, vote per track.

    Paths are relative to the working directory (the repository root when run from there).
    ``unknown_threshold`` None uses the threshold calibrated on validation and stored in the
    prototype file; a number overrides it (cosine similarity to the best prototype).
    """

    enabled: bool = True
    rgb_encoder: str = "models/classifier/rgb_encoder.onnx"
    ir_encoder: str = "models/classifier/ir_encoder.onnx"
    rgb_prototypes: str = "models/classifier/prototypes_rgb.npz"
    ir_prototypes: str = "models/classifier/prototypes_ir.npz"
    crop_size: int = Field(96, ge=16, le=512)
    padding: float = Field(1.5, ge=1.0, le=8.0)  # crop side / longer box side
    min_crop_px: float = Field(32.0, ge=1.0)  # smallest crop side in frame pixels
    every_n_frames: int = Field(3, ge=1)
    # At most this many tracks go through the encoder in one frame (0: no limit); the longest-waiting
    # first, the rest on the following frames. Tracks confirmed together (a flock) otherwise all fall
    # due on the same frames and that frame's classify stage grows with their number.
    max_tracks_per_frame: int = Field(8, ge=0)
    lock_after_votes: int = Field(5, ge=1)
    min_confidence: float = Field(0.6, ge=0.0, le=1.0)  # a vote counts toward locking above this
    unknown_threshold: float | None = Field(None, ge=-1.0, le=1.0)
    # Votes of a track unseen this long are dropped. In seconds, not frames, so the memory is the same
    # at 10 fps as at 30 (90 frames had kept it 9 s at 10 fps). A track the tracker removes is dropped
    # at once; an heir that takes an ID back later than this votes afresh.
    forget_after_s: float = Field(3.0, gt=0.0, allow_inf_nan=False)
    # Mirrored-crop test-time augmentation: each crop and its mirror in one encoder batch, embeddings
    # averaged. Real validation crops, macro-F1: IR 0.859 -> 0.868 (the previous 6-epoch student 0.844 ->
    # 0.860, the undistilled encoder 0.833 -> 0.853), RGB 0.882 -> 0.886. It doubles the encoder's work
    # (~2.7 -> 4.9 ms per crop, `eyeinsky bench models`); the classify stage stays under 1 ms mean at
    # 360x360 because it runs every 3rd frame on confirmed tracks only.
    flip_tta_rgb: bool = True
    flip_tta_ir: bool = True
