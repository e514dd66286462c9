"""One way to open an onnxruntime session, for every model the pipeline runs (detector, encoders)."""

from __future__ import annotations

from pathlib import Path

from common.errors import InputError


def open_session(
    path: str | Path,
    what: str,
    providers: list[str] | None = None,
    threads: int = 1,
    spin_wait: bool = True,
):
    """An onnxruntime session for ``path`` on the first available of ``providers`` (CPU otherwise).

    Args:
        path: the ONNX file.
        what: what the model is ("detector model", "classifier encoder model"), for messages.
        providers: onnxruntime execution providers in order of preference.
        threads: intra-op threads (one runs on the calling thread: nothing spins).
        spin_wait: let intra-op worker threads busy-wait between runs (lower latency, burns a core
            while idle; see ``detector.spin_wait``).

    Raises:
        InputError: naming the file, when it is missing, truncated or not a loadable model.
    """
    import onnxruntime as ort

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: {what} not found")
    if p.stat().st_size < 64:
        raise InputError(f"{p}: {what} is truncated ({p.stat().st_size} bytes)")
    avail = set(ort.get_available_providers())
    chosen = [x for x in providers or [] if x in avail] or ["CPUExecutionProvider"]
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin_wait else "0")
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    try:
        return ort.InferenceSession(str(p), sess_options=opts, providers=chosen)
    except Exception as exc:  # noqa: BLE001 - onnxruntime raises several unrelated types for bad files
        first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{p}: not a loadable ONNX model ({first})") from None
