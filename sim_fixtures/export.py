"""Write a rendered scenario to disk in the layout of docs/INTERFACES.md (videos, MOT gt, telemetry)."""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2

from perception.types import CLASS_NAMES
from sim_fixtures.scenario import Scenario

TELEMETRY_HEADER = [
    "t",
    "roll",
    "pitch",
    "yaw",
    "rollspeed",
    "pitchspeed",
    "yawspeed",
    "gq_w",
    "gq_x",
    "gq_y",
    "gq_z",
    "lat",
    "lon",
    "alt",
    "vn",
    "ve",
    "vd",
]


def write_telemetry(sc: Scenario, path: Path, rate_hz: float = 50.0) -> int:
    """telemetry.csv at ``rate_hz``; returns the number of rows."""
    rows = sc.telemetry(rate_hz)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TELEMETRY_HEADER)
        for att, pos in rows:
            q = att.gimbal_q or (1.0, 0.0, 0.0, 0.0)
            w.writerow(
                [
                    f"{att.timestamp:.4f}",
                    f"{att.roll:.7f}",
                    f"{att.pitch:.7f}",
                    f"{att.yaw:.7f}",
                    f"{att.rollspeed:.6f}",
                    f"{att.pitchspeed:.6f}",
                    f"{att.yawspeed:.6f}",
                    *(f"{v:.8f}" for v in q),
                    f"{pos.lat_deg:.8f}",
                    f"{pos.lon_deg:.8f}",
                    f"{pos.alt_m:.3f}",
                    f"{pos.vn:.4f}",
                    f"{pos.ve:.4f}",
                    f"{pos.vd:.4f}",
                ]
            )
    return len(rows)


def render_to_dir(
    sc: Scenario,
    out_dir: str | Path,
    modalities: Sequence[str] = ("rgb", "thermal", "pseudo_ir"),
    telemetry_hz: float = 50.0,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Render every frame of ``sc`` into ``out_dir`` and return a small summary.

    Every file is written under a hidden temporary name in ``out_dir`` and renamed only once all of
    them are complete, so an interrupted render (Ctrl-C, a crash) never leaves a truncated gt.txt
    or an unplayable mp4 under its final name; the temporary files are removed on the way out.
    """
    out = Path(out_dir)
    (out / "gt").mkdir(parents=True, exist_ok=True)
    pending: dict[Path, Path] = {}  # temporary path -> final path

    def tmp_for(final: Path) -> Path:
        # Same folder (rename stays atomic) and same extension (cv2 picks the container from it).
        tmp = final.with_name(f".{final.stem}.partial{final.suffix}")
        pending[tmp] = final
        return tmp

    i = sc.intrinsics
    fourcc = cv2.VideoWriter_fourcc(*"mp4v")
    writers = {}
    try:
        for m in modalities:
            w = cv2.VideoWriter(str(tmp_for(out / f"{m}.mp4")), fourcc, sc.fps, (i.width, i.height))
            if not w.isOpened():
                raise OSError(f"cannot open a video writer for {out / f'{m}.mp4'}")
            writers[m] = w
        per_frame = []
        t0 = time.perf_counter()
        n_obj = 0
        with open(tmp_for(out / "gt" / "gt.txt"), "w") as gt_fh:
            for f in sc.frames(modalities):
                for m, w in writers.items():
                    w.write(f.images[m])
                objs = []
                for g in f.gt:
                    x1, y1, x2, y2 = g.box
                    cid = CLASS_NAMES.index(g.class_name) + 1
                    gt_fh.write(
                        f"{f.index + 1},{g.track_id},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},1,{cid},"
                        f"{g.visibility:.3f}\n"
                    )
                    objs.append(
                        {
                            "id": g.track_id,
                            "class": g.class_name,
                            "box": [round(v, 2) for v in g.box],
                            "distance_m": None if g.distance_m is None else round(g.distance_m, 3),
                            "visibility": round(g.visibility, 4),
                        }
                    )
                    n_obj += 1
                per_frame.append({"frame": f.index + 1, "t": round(f.timestamp, 5), "objects": objs})
                if progress is not None:
                    progress(f.index + 1, sc.num_frames)
        elapsed = time.perf_counter() - t0
        for w in writers.values():
            w.release()
        writers.clear()
        classes = {}
        for tg in sc.spec.scene.targets:
            classes[str(tg.track_id)] = {"class": tg.model.class_name, "size_m": round(tg.model.size_m, 3)}
        meta = sc.meta()
        with open(tmp_for(out / "gt.json"), "w") as fh:
            json.dump({"scenario": meta, "objects": classes, "frames": per_frame}, fh)
        with open(tmp_for(out / "camera.json"), "w") as fh:
            json.dump(
                {
                    "width": i.width,
                    "height": i.height,
                    "fx": i.fx,
                    "fy": i.fy,
                    "cx": i.cx,
                    "cy": i.cy,
                    "fps": sc.fps,
                    "hfov": sc.hfov,
                },
                fh,
                indent=1,
            )
        with open(tmp_for(out / "seqinfo.ini"), "w") as fh:
            fh.write(
                f"[Sequence]\nname={sc.name}\nimDir=img1\nframeRate={sc.fps:g}\nseqLength={sc.num_frames}\n"
                f"imWidth={i.width}\nimHeight={i.height}\nimExt=.jpg\n"
            )
        rows = write_telemetry(sc, tmp_for(out / "telemetry.csv"), telemetry_hz)
        for tmp, final in list(pending.items()):
            tmp.replace(final)
            del pending[tmp]
    finally:
        for w in writers.values():
            w.release()
        for tmp in pending:  # only left when something failed or was interrupted
            tmp.unlink(missing_ok=True)
    return {
        "name": sc.name,
        "frames": sc.num_frames,
        "objects": n_obj,
        "telemetry_rows": rows,
        "render_s": round(elapsed, 2),
        "fps_rendered": round(sc.num_frames / max(elapsed, 1e-9), 1),
    }
