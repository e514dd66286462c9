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

    enabled: bool = Field(True, description="classify confirmed tracks (off: every track stays 'unknown')")
    rgb_encoder: str = Field(
        "models/classifier/rgb_encoder.onnx", description="ONNX crop encoder for the RGB camera"
    )
    ir_encoder: str = Field(
        "models/classifier/ir_encoder.onnx", description="ONNX crop encoder for the thermal camera"
    )
    rgb_prototypes: str = Field(
        "models/classifier/prototypes_rgb.npz",
        description="class prototypes (.npz, with its calibration .json beside it) for the RGB encoder",
    )
    ir_prototypes: str = Field(
        "models/classifier/prototypes_ir.npz",
        description="class prototypes (.npz, with its calibration .json beside it) for the thermal encoder",
    )
    crop_size: int = Field(96, ge=16, le=512, description="side of the square crop the encoder sees, px")
    padding: float = Field(
        1.5, ge=1.0, le=8.0, description="crop side in frame pixels as a multiple of the box's longer side"
    )
    min_crop_px: float = Field(32.0, ge=1.0, description="smallest crop side in frame pixels")
    every_n_frames: int = Field(3, ge=1, description="classify each confirmed track every this many frames")
    # At most this many tracks go through the encoder in one frame (0: no limit); the longest-waiting
    # first, the rest on the following frames. Tracks confirmed together (a flock) otherwise all fall
    # due on the same frames and that frame's classify stage grows with their number.
    max_tracks_per_frame: int = Field(
        8, ge=0, description="most tracks through the encoder in one frame (0: no limit)"
    )
    lock_after_votes: int = Field(
        5, ge=1, description="confident votes for one class after which the track's class is locked"
    )
    min_confidence: float = Field(
        0.6,
        ge=0.0,
        le=1.0,
        description="a vote counts toward locking when its class probability is above this",
    )
    unknown_threshold: float | None = Field(
        None,
        ge=-1.0,
        le=1.0,
        description="cosine to the best prototype below which a crop is 'unknown' (null: the calibrated "
        "value in the prototype file)",
    )
    # Votes of a track unseen this long are dropped. In seconds, not frames, so the memory is the same
    # at 10 fps as at 30 (90 frames had kept it 9 s at 10 fps). A track the tracker removes is dropped
    # at once; an heir that takes an ID back later than this votes afresh.
    forget_after_s: float = Field(
        3.0, gt=0.0, allow_inf_nan=False, description="votes of a track unseen this long are dropped, s"
    )
    # Mirrored-crop test-time augmentation: each crop and its mirror in one encoder batch, embeddings
    # averaged. It raised real validation macro-F1 in both cameras and doubles the encoder's work, which
    # stays small because a track is classified every few frames, confirmed tracks only
    # (docs/decisions.md, "House — config descriptions").
    flip_tta_rgb: bool = Field(True, description="RGB: average each crop's embedding with its mirror's")
    flip_tta_ir: bool = Field(True, description="thermal: average each crop's embedding with its mirror's")
