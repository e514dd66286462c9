"""Real-clip benchmark on a fake copy of the dataset layout with real MP4 videos: a blob detector that
reads the decoded frames must score highly against the clips' label files, per sensor and class."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.build import NoClassifier
from app.runtime.pipeline import Pipeline
from bench import real_clips
from evaluation import real_footage as rf
from perception.egomotion import EgoMotionEstimator
from perception.geometry import TargetGeometry
from perception.tracking import ByteTracker
from perception.types import Detection

W, H, N = 320, 256, 24


def _box(f: int, k: int) -> tuple[int, int, int, int]:
    return 40 + 4 * f + 30 * k, 60 + 2 * f, 12, 8  # x, y, w, h


@pytest.fixture
def fake_root(tmp_path, manifest_header):
    root = tmp_path / "ds"
    rows = []
    for cls in ("DRONE", "BIRD"):
        for k in range(1, 4):
            name = f"IR_{cls}_{k:03d}"
            rows.append(f"{name},IR,{cls},{W},{H},30.0,{N},{N},1,0,0,0,0,DISTANT,\n")
            (root / "labels" / "IR").mkdir(parents=True, exist_ok=True)
            (root / "videos" / "IR").mkdir(parents=True, exist_ok=True)
            vw = cv2.VideoWriter(
                str(root / "videos" / "IR" / f"{name}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (W, H)
            )
            lines = ["frame,class,x,y,w,h,uid"]
            rng = np.random.default_rng(k)
            for f in range(N):
                img = np.full((H, W, 3), 40, np.uint8) + rng.integers(0, 6, (H, W, 1), dtype=np.uint8)
                x, y, w, h = _box(f, k)
                img[y : y + h, x : x + w] = 230
                vw.write(img)
                lines.append(f"{f + 1},{cls},{x},{y},{w},{h},")
            vw.release()
            (root / "labels" / "IR" / f"{name}.csv").write_text("\n".join(lines) + "\n")
    (root / "manifest.csv").write_text(manifest_header + "".join(rows))
    return root


class BlobDetector:
    """Bright connected regions of the decoded frame: detections come from the video's pixels."""

    def detect(self, frame):
        grey = frame.image if frame.image.ndim == 2 else frame.image[..., 0]
        n, _, stats, _ = cv2.connectedComponentsWithStats((grey > 150).astype(np.uint8))
        return [Detection(np.array([x, y, x + w, y + h], float), 0.9) for x, y, w, h, _ in stats[1:n]]


@pytest.fixture
def blob_pipeline(monkeypatch):
    def pipeline(cfg, modality, warnings=None):
        return Pipeline(
            EgoMotionEstimator(cfg.egomotion),
            BlobDetector(),
            ByteTracker(cfg.tracker),
            NoClassifier(),
            TargetGeometry(cfg.geometry),
        )

    monkeypatch.setattr(real_clips, "build_pipeline", pipeline)


def test_real_clip_benchmark_scores_val_clips_per_sensor_and_class(fake_root, blob_pipeline):
    root = fake_root
    _, val = rf.split_clips(rf.read_manifest(root))
    cfg = load_app_config(None, {"runtime": {"progress": False}, "outputs": {"video": False}}, profile="real")
    data, md = real_clips.run(cfg, duration_s=None, sensors=("IR", "RGB"), root=root)
    rows = {(r["sensor"], r["class"]): r for r in data["rows"]}
    assert set(rows) == {("IR", "all"), ("IR", "bird"), ("IR", "drone")}  # no RGB clips: no RGB rows
    allr = rows[("IR", "all")]
    assert allr["clips"] == len(val) == 2 and allr["frames"] == 2 * N
    assert allr["Recall"] > 0.95 and allr["Precision"] > 0.95 and allr["AP50"] > 0.95
    # Tracks are confirmed after min_hits frames, so HOTA is high but not perfect; one ID per target.
    assert allr["HOTA"] > 80 and allr["IDSW"] == 0 and allr["IDs"] == allr["GT IDs"] == 2
    assert "| IR | drone | 1 |" in md and "held out by clip" in md


def test_real_clip_benchmark_cuts_each_clip_to_the_duration(fake_root, blob_pipeline):
    root = fake_root
    cfg = load_app_config(None, {"runtime": {"progress": False}, "outputs": {"video": False}}, profile="real")
    data, _ = real_clips.run(cfg, duration_s=0.5, sensors=("IR",), root=root, limit=1)
    r = data["rows"][0]
    assert r["clips"] == 1 and r["frames"] == 15  # 0.5 s at 30 fps
    assert r["Recall"] > 0.95  # the GT was cut to the same frames: no unmatched GT after frame 15


def test_bench_real_command_prints_the_table_and_writes_files(
    fake_root, tmp_path, blob_pipeline, monkeypatch, capsys
):
    from app.cli import main

    monkeypatch.setenv("EYEINSKY_REAL_DATA", str(fake_root))
    out = tmp_path / "bench"
    assert main(["bench", "real", "--duration", "0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "whole clips" in text and "| IR | all | 2 | 48 |" in text
    assert (out / "real.md").is_file() and (out / "real.json").is_file()


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["--jpeg-quality", "60"], "every frame JPEG-compressed at quality 60"),
        (["--h264-kbps", "300"], "every frame through a live H.264 encoder at 300 kbit/s"),
    ],
)
def test_bench_real_runs_the_clips_through_the_codec_asked_for(
    fake_root, tmp_path, blob_pipeline, monkeypatch, capsys, flags, says
):
    """The codec flags reach the clips: the pipeline sees the codec's frames, and the table says so."""
    from app.cli import main
    from bench import compressed_source

    seen: list[str] = []
    for cls in (compressed_source.JpegSource, compressed_source.H264Source):
        orig = cls.__iter__

        def spy(self, orig=orig, name=cls.__name__):
            seen.append(name)
            return orig(self)

        monkeypatch.setattr(cls, "__iter__", spy)
    monkeypatch.setenv("EYEINSKY_REAL_DATA", str(fake_root))
    assert main(["bench", "real", "--duration", "0", "--out", str(tmp_path / "b"), *flags]) == 0
    assert says in capsys.readouterr().out
    assert seen and set(seen) == {"JpegSource" if "--jpeg-quality" in flags else "H264Source"}
