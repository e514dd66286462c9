"""Embeddings of every ground-truth crop the runtime would classify, per real clip, cached on disk.

The crop encoders are fixed, so embedding a clip's crops is done once: each clip's labelled boxes are
linked into tracks (``evaluation.real_footage.link_tracks``) and each track is cropped on the frames a
:class:`~perception.classification.voting.TrackClassifier` would vote on (its first frame and every
``every_n_frames``-th frame it is seen after), cut and embedded as the runtime does (``square_crop``,
the shipped encoder, mirrored-crop TTA). One ``.npz`` per clip under the cache folder, written
atomically, so an interrupted run resumes and a rerun is instant.
"""

from __future__ import annotations

import hashlib
import logging
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation.real_footage import ClipInfo, iter_frames, link_tracks, read_labels
from perception.classification.config import ClassifierConfig
from perception.classification.crops import square_crop
from perception.classification.encoder import OnnxEncoder
from perception.types import CLASS_NAMES

log = logging.getLogger(__name__)


@dataclass
class ClipEmbeddings:
    """The vote crops of one clip: embedding, class index, track id, frame and longest box side (px)."""

    clip: str
    emb: np.ndarray  # N x D float32, unit norm
    y: np.ndarray  # N int
    track: np.ndarray  # N int
    frame: np.ndarray  # N int
    size_px: np.ndarray  # N float: longest side of the labelled box
    track_frames: dict[int, int]  # frames each track is labelled in (all, not only the vote frames)

    def __len__(self) -> int:
        return int(self.y.shape[0])


def vote_frames(clip: ClipInfo, every: int) -> tuple[dict[int, list], dict[int, int]]:
    """``{frame: [GTObject, ...]}`` of the crops a track classifier votes on, and frames per track."""
    objs = [o for o in link_tracks(read_labels(clip)) if o.class_name in CLASS_NAMES]
    by_track: dict[int, list] = defaultdict(list)
    for o in objs:
        by_track[o.track_id].append(o)
    due: dict[int, list] = defaultdict(list)
    for track in by_track.values():
        for o in sorted(track, key=lambda o: o.frame)[::every]:
            due[o.frame].append(o)
    return due, {t: len(v) for t, v in by_track.items()}


def embed_clip(clip: ClipInfo, encoder: OnnxEncoder, cfg: ClassifierConfig) -> ClipEmbeddings:
    """Embed the vote crops of ``clip`` (decodes the video once)."""
    due, counts = vote_frames(clip, cfg.every_n_frames)
    embs, ys, tracks, frames, sizes = [], [], [], [], []
    last = max(due) if due else -1
    for idx, img in iter_frames(clip):
        if idx > last:
            break
        objs = due.get(idx)
        if not objs:
            continue
        crops = [square_crop(img, o.box, encoder.input_size, cfg.padding, cfg.min_crop_px) for o in objs]
        embs.append(encoder.embed(crops))
        for o in objs:
            ys.append(CLASS_NAMES.index(o.class_name))
            tracks.append(o.track_id)
            frames.append(o.frame)
            sizes.append(max(o.box[2] - o.box[0], o.box[3] - o.box[1]))
    dim = encoder.dim
    return ClipEmbeddings(
        clip.name,
        np.concatenate(embs).astype(np.float32) if embs else np.zeros((0, dim), np.float32),
        np.array(ys, np.int64),
        np.array(tracks, np.int64),
        np.array(frames, np.int64),
        np.array(sizes, np.float32),
        counts,
    )


def cache_key(encoder_path: Path, cfg: ClassifierConfig, flip_tta: bool) -> str:
    """Folder name that changes with the encoder file and every setting the crops depend on."""
    h = hashlib.sha256(Path(encoder_path).read_bytes()).hexdigest()[:10]
    crop = f"e{cfg.every_n_frames}-p{cfg.padding:g}-m{cfg.min_crop_px:g}"
    return f"{Path(encoder_path).stem}-{h}-{crop}-tta{int(flip_tta)}"


def _save(path: Path, e: ClipEmbeddings) -> None:
    tmp = path.with_name(path.stem + ".tmp.npz")
    tf = np.array(sorted(e.track_frames.items()), np.int64).reshape(-1, 2)
    np.savez(tmp, emb=e.emb, y=e.y, track=e.track, frame=e.frame, size_px=e.size_px, track_frames=tf)
    tmp.replace(path)


def _load(path: Path, clip: str) -> ClipEmbeddings:
    z = np.load(path)
    tf = {int(a): int(b) for a, b in z["track_frames"]}
    return ClipEmbeddings(clip, z["emb"], z["y"], z["track"], z["frame"], z["size_px"], tf)


def clip_embeddings(
    clips: list[ClipInfo],
    modality: str,
    cfg: ClassifierConfig,
    cache_dir: Path,
    threads: int = 1,
) -> dict[str, ClipEmbeddings]:
    """Embeddings of every clip, from the cache where present (computed and stored otherwise)."""
    enc_path = Path(cfg.rgb_encoder if modality == "rgb" else cfg.ir_encoder)
    tta = cfg.flip_tta_rgb if modality == "rgb" else cfg.flip_tta_ir
    folder = cache_dir / cache_key(enc_path, cfg, tta)
    folder.mkdir(parents=True, exist_ok=True)
    encoder: OnnxEncoder | None = None
    out = {}
    for n, clip in enumerate(clips):
        path = folder / f"{clip.name}.npz"
        if path.is_file():
            out[clip.name] = _load(path, clip.name)
            continue
        if encoder is None:
            encoder = OnnxEncoder(enc_path, threads=threads, flip_tta=tta)
        e = embed_clip(clip, encoder, cfg)
        _save(path, e)
        out[clip.name] = e
        log.info("embedded %s (%d crops), %d/%d clips", clip.name, len(e), n + 1, len(clips))
    return out
