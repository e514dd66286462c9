"""``eyeinsky bench report``: docs/RESULTS.md and its plots, generated from the benchmarks' JSON.

The benchmarks write ``<out>/<name>.json`` (``bench/common.py: write_result``); copy the ones to publish
into ``docs/results/`` and run this. The output depends on the JSON only: the same inputs give the
same bytes (tables are formatted with fixed decimals, PNGs carry no software/date metadata), so a
regeneration without new inputs changes nothing in git. The README's results table is the block
between its ``results:begin`` / ``results:end`` markers, rewritten from the same data.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
RESULTS_DIR = REPO / "docs" / "results"
REPORT = REPO / "docs" / "RESULTS.md"
README = REPO / "README.md"
KNOWN = ("accuracy", "real", "stages")  # the JSON files this report renders, in section order
MODALITY_NAMES = {"rgb": "RGB", "thermal": "thermal", "pseudo_ir": "pseudo-IR"}
STAGES = ("egomotion", "detect", "track", "classify", "geometry", "sinks")
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"


def load_results(folder: Path) -> dict[str, dict[str, Any]]:
    """The known result files of ``folder`` by name (missing ones are left out).

    ``accuracy-<anything>.json`` files (one accuracy run per modality, say) are merged into
    ``accuracy``'s modalities, each modality keeping the machine and date it was measured on.
    """
    out = {}
    for name in KNOWN:
        path = folder / f"{name}.json"
        if path.is_file():
            out[name] = json.loads(path.read_text(encoding="utf-8"))
    for path in sorted(folder.glob("accuracy-*.json")):
        part = json.loads(path.read_text(encoding="utf-8"))
        base = out.setdefault("accuracy", {**part, "results": {}})
        for m, r in part["results"].items():
            base["results"][m] = {**r, "_from": {k: part.get(k) for k in ("machine", "load", "date")}}
    if "accuracy" in out:
        acc = out["accuracy"]
        for r in acc["results"].values():
            r.setdefault("_from", {k: acc.get(k) for k in ("machine", "load", "date")})
    return out


def _f(value: Any, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool | int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _table(head: list[str], rows: list[list[Any]], digits: int = 2) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_f(v, digits) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def _provenance(data: dict[str, Any], command: str) -> str:
    load = f"; {data['load']} at the end of the run" if data.get("load") else ""
    return f"`{command}` — {data.get('machine', 'unknown machine')}; {data.get('date', 'undated')}{load}."


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Same bytes for the same data: no hash salt, fixed fonts and sizes.
    matplotlib.rcParams.update({"svg.hashsalt": "eyeinsky", "font.family": "DejaVu Sans", "font.size": 9})
    return plt


def _save(fig, path: Path) -> None:
    # PNG text chunks would carry the matplotlib version; without them the file is the pixels alone.
    fig.savefig(path, dpi=100, metadata={"Software": None})
    fig.clf()


def _machine(data: dict[str, Any]) -> str:
    """The machine, with the load average it ran under (timings on a busy host are not the CPU's)."""
    m = re.search(r"load average ([0-9.]+)", str(data.get("load", "")))
    return data.get("machine", "?") + (f", load {m.group(1)}" if m else "")


def headline_rows(results: dict[str, dict[str, Any]]) -> list[list[str]]:
    """The README's table: one row per headline figure, with its machine and date."""
    rows = []
    acc = results.get("accuracy")
    if acc:
        dur = acc.get("duration_s")
        span = "full length" if dur is None else f"{dur:g} s each"
        for m, r in acc["results"].items():
            o = r["overall"]
            rows.append(
                [
                    f"sim suite, {MODALITY_NAMES.get(m, m)} ({len(acc['scenarios'])} scenarios, {span})",
                    f"HOTA {o['HOTA']:.2f}, IDSW {o['IDSW']}, AP50 {o['AP50']:.2f}",
                    _machine(r["_from"]),
                    r["_from"].get("date") or "?",
                ]
            )
    real = results.get("real")
    if real:
        for r in real["rows"]:
            if r.get("class") == "all":
                rows.append(
                    [
                        f"real validation clips, {r['sensor']} ({r['clips']} clips)",
                        f"HOTA {r['HOTA']:.2f}, IDF1 {r['IDF1']:.2f}, "
                        f"class accuracy per track {_f(r.get('cls acc/track'))}",
                        _machine(real),
                        real.get("date", "?"),
                    ]
                )
    st = results.get("stages")
    if st:
        for r in st["results"]:
            rows.append(
                [
                    f"latency {r['size']}, {st.get('modality', 'rgb')}",
                    f"{r['fps_median']:.1f} fps median, p99 {r['latency_p99_ms']:.1f} ms",
                    _machine(st),
                    st.get("date", "?"),
                ]
            )
    return rows


def headline_table(results: dict[str, dict[str, Any]]) -> str:
    return _table(["what", "result", "machine", "date"], headline_rows(results))


def _accuracy(acc: dict[str, Any], plot_dir: Path, plt) -> list[str]:
    mods = list(acc["results"])
    head = ["modality", "HOTA", "DetA", "AssA", "IDSW", "IDs", "Recall", "Precision", "F1", "AP50"]
    rows = []
    for m in mods:
        o = acc["results"][m]["overall"]
        rows.append([MODALITY_NAMES.get(m, m)] + [o[k] for k in head[1:]])
    scen = acc["scenarios"]
    per = [[s] + [acc["results"][m]["per_sequence"].get(s) for m in mods] for s in scen]
    dur = acc.get("duration_s")
    out = [
        "## Simulated suite",
        "",
        *sorted(
            {
                f"- {MODALITY_NAMES.get(m, m)}: "
                + _provenance(
                    r["_from"],
                    f"eyeinsky bench accuracy --duration {dur:g}" if dur else "eyeinsky bench accuracy",
                )
                for m, r in acc["results"].items()
            }
        ),
        "",
        f"Seed {acc.get('seed', 0)}; {len(scen)} scenarios "
        f"({'full length' if dur is None else f'{dur:g} s each'}). HOTA/DetA/AssA in percent;",
        "Recall/Precision/F1 by the thesis's 3-px centre rule over every detection; AP50 at IoU 0.5.",
        "",
        _table(head, rows),
        "",
        "HOTA per scenario:",
        "",
        _table(["scenario"] + [MODALITY_NAMES.get(m, m) for m in mods], per),
        "",
        "![HOTA per scenario](results/hota_per_scenario.png)",
        "",
    ]
    fig, ax = plt.subplots(figsize=(9, 3.2))
    width = 0.8 / max(1, len(mods))
    for i, m in enumerate(mods):
        xs = [j + (i - (len(mods) - 1) / 2) * width for j in range(len(scen))]
        ax.bar(
            xs,
            [acc["results"][m]["per_sequence"].get(s) or 0.0 for s in scen],
            width,
            label=MODALITY_NAMES.get(m, m),
        )
    ax.set_xticks(range(len(scen)), scen)
    ax.set_ylabel("HOTA (%)")
    ax.set_ylim(0, 100)
    ax.legend(loc="upper right", ncol=len(mods), frameon=False)
    ax.set_title("HOTA per scenario")
    fig.tight_layout()
    _save(fig, plot_dir / "hota_per_scenario.png")
    plt.close(fig)
    curves = {m: r.get("pr_curve") for m, r in acc["results"].items() if r.get("pr_curve")}
    if curves:
        fig, ax = plt.subplots(figsize=(4.5, 3.6))
        for m, c in curves.items():
            ap = acc["results"][m]["overall"].get("AP50")
            ax.plot(c["recall"], c["precision"], label=f"{MODALITY_NAMES.get(m, m)} (AP50 {_f(ap)})")
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.legend(loc="lower left", frameon=False)
        ax.set_title("Detection PR at IoU 0.5")
        fig.tight_layout()
        _save(fig, plot_dir / "pr_curves.png")
        plt.close(fig)
        out += ["![PR curves](results/pr_curves.png)", ""]
    return out


def _real(real: dict[str, Any]) -> list[str]:
    rows = real["rows"]
    head = [k for k in rows[0] if k not in ("frames",)] if rows else []
    dur = real.get("duration_s")
    return [
        "## Real validation clips",
        "",
        _provenance(real, f"eyeinsky bench real --duration {dur:g}" if dur else "eyeinsky bench real"),
        "The held-out clips of the drone-detection-dataset (split by clip), with",
        "`configs/examples/real_camera.yaml`; classification: the last label each predicted track reported.",
        "",
        _table(head, [[r[k] for k in head] for r in rows]),
        "",
    ]


def _stages(st: dict[str, Any], plot_dir: Path, plt) -> list[str]:
    res = st["results"]
    rows = []
    for r in res:
        for k, v in r["stages_ms"].items():
            rows.append([r["size"], k, v["mean"], v["p50"], v["p99"]])
    ends = [
        [
            r["size"],
            r["fps_median"],
            r["fps_wall"],
            r["latency_p50_ms"],
            r["latency_p99_ms"],
            r["cpu_ms_per_frame"],
        ]
        for r in res
    ]
    out = [
        "## Latency per stage",
        "",
        _provenance(st, "eyeinsky bench stages"),
        f"sim:{st.get('scenario', 'M2')} frames, {st.get('modality', 'rgb')}; stages in ms (ego-motion runs "
        "beside the detector, so the total is less than the stages' sum).",
        "",
        _table(["size", "stage", "mean ms", "p50 ms", "p99 ms"], rows),
        "",
        _table(["size", "fps median", "fps wall", "p50 ms", "p99 ms", "CPU ms/frame"], ends, 1),
        "",
        "![Latency per stage](results/latency_per_stage.png)",
        "",
    ]
    fig, ax = plt.subplots(figsize=(6, 1.5 + 0.45 * len(res)))
    for i, r in enumerate(res):
        left = 0.0
        for k in STAGES:
            if k in r["stages_ms"]:
                v = r["stages_ms"][k]["mean"]
                ax.barh(i, v, left=left, label=k if i == 0 else None, color=f"C{STAGES.index(k)}")
                left += v
    ax.set_yticks(range(len(res)), [r["size"] for r in res])
    ax.set_xlabel("mean ms per frame")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(STAGES), frameon=False, fontsize=8)
    fig.tight_layout()
    _save(fig, plot_dir / "latency_per_stage.png")
    plt.close(fig)
    return out


def render(
    results_dir: Path = RESULTS_DIR, report: Path = REPORT, readme: Path | None = README
) -> list[Path]:
    """Write ``report`` (and its PNGs in ``results_dir``) from ``results_dir``'s JSON; update ``readme``'s
    results block when it has one. Returns the files written."""
    results = load_results(results_dir)
    plt = _pyplot()
    parts = [
        "# Measured results",
        "",
        "<!-- Generated by `eyeinsky bench report` from docs/results/*.json: do not edit by hand. -->",
        "Every number below comes from a benchmark's JSON in `docs/results/` (re-run the command named in a",
        "section, copy its `runs/bench/<name>.json` there, run `eyeinsky bench report`). How each setting",
        "was chosen and what was tried is in [decisions.md](decisions.md).",
        "",
        "## Headline",
        "",
        headline_table(results),
        "",
    ]
    if "accuracy" in results:
        parts += _accuracy(results["accuracy"], results_dir, plt)
    if "real" in results:
        parts += _real(results["real"])
    if "stages" in results:
        parts += _stages(results["stages"], results_dir, plt)
    report.write_text("\n".join(parts).rstrip("\n") + "\n", encoding="utf-8")
    written = [report] + sorted(results_dir.glob("*.png"))
    if readme is not None and readme.is_file():
        text = readme.read_text(encoding="utf-8")
        pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
        if pattern.search(text):
            block = f"{BEGIN}\n{headline_table(results)}\n{END}"
            new = pattern.sub(lambda _: block, text)
            if new != text:
                readme.write_text(new, encoding="utf-8")
                written.append(readme)
    return written
