"""Drift checks of a fleet of PTZ cameras: one job per camera preset, run in-process, on a process pool or on
a Dask cluster, each result reported as it arrives.

A job (:class:`ptzcal.io.fleet_files.FleetJob`) compares tonight's frame of a preset with its reference
frame: the rotation between them (:func:`ptzcal.features.estimate_rotation`, the camera turning about its
centre) is the preset's drift. :func:`check_job` never raises for a bad file or a failed estimate: it
returns a ``failed`` row with the one-line reason, so one broken camera never stops the batch.

Engines (one code path, :func:`run_checks`): ``inprocess``; ``pool``, a local process pool
(``concurrent.futures``, no extra dependency); ``dask``, a Dask distributed cluster (``Client(address)``, or a
``LocalCluster`` of processes when no address is given; ``pip install 'ptzcal[fleet]'``). Every engine
runs at most a small window of jobs at once; a job whose worker process dies is run again (up to
:data:`MAX_ATTEMPTS` times), so a lost worker costs time, not results.

>>> from ptzcal.io.fleet_files import FleetJob
>>> row = check_job(FleetJob("cam1", "1", "missing_ref.png", "missing_cur.png"), CheckSettings(focal_px=1000))
>>> row["status"], row["message"]
('failed', 'missing_ref.png: image file not found')
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import warnings
from collections.abc import Iterator
from concurrent import futures as cf
from dataclasses import dataclass

from .errors import InputError, PtzcalError
from .io.camera_files import load_model
from .io.fleet_files import FleetJob, is_url

MAX_ATTEMPTS = 3  # a job is run at most this many times when its worker process dies
ENGINES = ("auto", "inprocess", "pool", "dask")
URL_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class CheckSettings:
    """How each job is estimated and judged: ``threshold_deg``, the drift beyond which a preset has
    ``drifted`` (the angle between the two optical axes, degrees); ``focal_px`` for jobs without a model
    (square pixels, principal point at the image centre); ``features`` and ``fast`` as for ``ptzcal pan`` (the
    default here is SIFT at full resolution, the accuracy-first detector; ``lk`` is pan's faster default)."""

    threshold_deg: float = 0.1
    focal_px: float | None = None
    features: str = "sift"
    fast: bool = False

    def __post_init__(self):
        from .geometry.validate import as_choice, as_positive

        as_positive(self.threshold_deg, "threshold_deg", "degrees")
        if self.focal_px is not None:
            as_positive(self.focal_px, "focal_px", "pixels")
        from .features import MATCHERS

        as_choice(self.features, MATCHERS, "features")


# ------------------------------------------------------------------------------------------------- one job
def check_job(job: FleetJob, settings: CheckSettings) -> dict:
    """The report row of one job (a mapping of :data:`ptzcal.io.fleet_files.REPORT_COLUMNS`); never raises
    for bad data: a failure is a row with ``status: failed`` and the reason in ``message``."""
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the same arithmetic in every engine (and workers do not fight over the cores)
    cv2.setRNGSeed(0)  # a reproducible RANSAC: the same manifest gives the same report on any engine
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fit = _estimate(job, settings)
        said = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        return _row(job, fit.as_dict(), said, settings.threshold_deg)
    except Exception as exc:  # noqa: BLE001 - one job's failure, whatever it is, must not end the batch
        return failed_row(job, _reason(exc))
    finally:
        cv2.setNumThreads(threads)


def _estimate(job: FleetJob, settings: CheckSettings):
    from .features import estimate_rotation

    intrinsics = _model_intrinsics(job) if job.model else None
    if intrinsics is None and settings.focal_px is None:
        raise InputError("no model for this camera: give a model column in the manifest (a camera or PTZ model "
                         "file) or --focal", source=job.where or None)
    with tempfile.TemporaryDirectory(prefix="ptzcal-fleet-") as tmp:
        ref, cur = (_local(ref, tmp, k) for k, ref in enumerate((job.reference, job.current)))
        try:
            return estimate_rotation(ref, cur, intrinsics=intrinsics,
                                     focal_px=None if intrinsics is not None else settings.focal_px,
                                     tilt1=math.radians(job.preset_tilt_deg), features=settings.features,
                                     fast=settings.fast)
        except PtzcalError as exc:
            raise _renamed(exc, {ref: job.reference, cur: job.current}) from None


def _model_intrinsics(job: FleetJob):
    """The job's camera from its model; a model with a zoom table needs the preset's zoom (the reference
    intrinsics would be taken at any zoom without a word, and the drift scaled by the focal ratio)."""
    model = load_model(job.model)
    if model.zoom_table and job.zoom is None:
        raise InputError(f"{job.model} has a zoom table: give the preset's zoom in the manifest's zoom column",
                         source=job.where or None)
    return model.intrinsics_at(job.zoom)


def _local(ref: str, folder: str, k: int) -> str:
    """A path the image readers can open: ``ref`` itself, or a URL downloaded into ``folder``."""
    if not is_url(ref):
        return ref
    import urllib.error
    import urllib.request

    name = os.path.join(folder, f"{k}_{os.path.basename(ref.split('?')[0]) or 'image'}")
    try:
        with urllib.request.urlopen(ref, timeout=URL_TIMEOUT_S) as resp, open(name, "wb") as fh:  # noqa: S310
            while chunk := resp.read(1 << 20):
                fh.write(chunk)
    except (urllib.error.URLError, OSError, ValueError) as exc:
        raise InputError(f"cannot download: {getattr(exc, 'reason', None) or exc}", source=ref) from None
    return name


def _renamed(exc: PtzcalError, names: dict[str, str]) -> PtzcalError:
    """The error naming the URL instead of the temporary file it was downloaded to."""
    if exc.source in names:
        exc.source = names[exc.source]
        exc.args = (exc._format(),)
    return exc


def _reason(exc: BaseException) -> str:
    if isinstance(exc, PtzcalError):
        return str(exc)
    if isinstance(exc, MemoryError):
        return "out of memory"
    return f"internal error ({type(exc).__name__}: {exc}): this is a bug, please report it"


def _row(job: FleetJob, d: dict, said: list[str], threshold_deg: float) -> dict:
    se = d.get("standard_errors") or {}
    drift = math.hypot(d["pan_deg"], d["tilt_deg"])
    drifted = drift > threshold_deg
    message = [f"drift {drift:.4f} deg {'>' if drifted else '<='} threshold {threshold_deg:g} deg"]
    return {"camera": job.camera, "preset": job.preset, "status": "drifted" if drifted else "ok",
            "pan_deg": d["pan_deg"], "tilt_deg": d["tilt_deg"], "zoom_ratio": d.get("zoom_ratio"),
            "pan_se_deg": se.get("pan_deg"), "tilt_se_deg": se.get("tilt_deg"), "inliers": d.get("inliers"),
            "coverage": _coverage(d.get("coverage")), "message": "; ".join(message + said)}


def _coverage(value):
    if isinstance(value, dict):
        value = value.get("fraction", value.get("cells"))
    return float(value) if isinstance(value, (int, float)) else None


def failed_row(job: FleetJob, reason: str) -> dict:
    """The report row of a job that produced no estimate."""
    return {"camera": job.camera, "preset": job.preset, "status": "failed", "message": reason}


# ------------------------------------------------------------------------------------------------- engines
class _InProcess:
    """Runs each job when it is submitted (the future is already done): for one job, and for debugging."""

    window = 1

    def submit(self, job, settings):
        f = cf.Future()
        f.set_result(check_job(job, settings))
        return f

    def wait(self, pending):
        return set(pending)

    def outcome(self, fut):
        return "row", fut.result()

    def close(self):
        pass


def _init_pool_worker():
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # ^C is the parent's: it stops the pool


class _Pool:
    """A local process pool (spawned workers: no OpenCV threads inherited through fork)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.window = 2 * workers
        self._pool = self._new()
        self._broken = False

    def _new(self):
        import multiprocessing

        return cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_init_pool_worker)

    def submit(self, job, settings):
        if self._broken:  # a worker died: every job it had in flight is run again on a new pool
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool, self._broken = self._new(), False
        return self._pool.submit(check_job, job, settings)

    def wait(self, pending):
        return cf.wait(pending, return_when=cf.FIRST_COMPLETED).done

    def outcome(self, fut):
        from concurrent.futures.process import BrokenProcessPool

        try:
            return "row", fut.result()
        except BrokenProcessPool:
            self._broken = True
            return "lost", "the worker process running it died"

    def close(self):
        for p in list(getattr(self._pool, "_processes", {}).values()):  # ^C: do not wait for running jobs
            p.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """A Dask distributed cluster: ``Client(scheduler)``, or a LocalCluster of ``workers`` processes."""

    def __init__(self, scheduler: str | None, workers: int):
        try:
            import distributed
        except ImportError:
            raise InputError("the dask engine needs dask's distributed: pip install 'ptzcal[fleet]'") from None
        self._d = distributed
        self._cluster = None
        try:
            if scheduler is None:
                self._cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                         dashboard_address=None, silence_logs=40)
                self.client = distributed.Client(self._cluster)
            else:
                self.client = distributed.Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        threads = sum(w.get("nthreads", 1) for w in self.client.scheduler_info().get("workers", {}).values())
        self.window = 2 * max(threads, 1)

    def submit(self, job, settings):
        from .io.fleet_files import absolute

        return self.client.submit(check_job, absolute(job), settings, pure=False)  # workers run elsewhere

    def wait(self, pending):
        return self._d.wait(list(pending), return_when="FIRST_COMPLETED").done

    def outcome(self, fut):
        try:
            return "row", fut.result()
        except self._d.KilledWorker:  # the scheduler already ran it on other workers
            return "failed", "every Dask worker that ran it died"
        except (self._d.client.FutureCancelledError, OSError, TimeoutError) as exc:
            return "lost", f"lost by the Dask cluster ({type(exc).__name__})"

    def close(self):
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def open_engine(engine: str = "auto", workers: int | None = None, scheduler: str | None = None, n_jobs: int = 2):
    """The engine that runs the jobs: ``auto`` is ``dask`` with a scheduler address, ``inprocess`` for one
    job, else ``pool``. ``workers``: processes of the pool or the LocalCluster (default: the CPU count)."""
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if scheduler is not None and engine not in ("auto", "dask"):
        raise InputError(f"a scheduler address goes with the dask engine, not {engine!r}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a whole number >= 1, got {workers!r}")
    if engine == "auto":
        engine = "dask" if scheduler is not None else "inprocess" if n_jobs <= 1 else "pool"
    workers = workers or os.cpu_count() or 1
    if engine == "dask":
        return _Dask(scheduler, workers)
    return _Pool(workers) if engine == "pool" else _InProcess()


# ---------------------------------------------------------------------------------------------- the batch
def run_checks(jobs: list[FleetJob], settings: CheckSettings, engine="auto", workers: int | None = None,
               scheduler: str | None = None) -> Iterator[dict]:
    """Yield the report row of every job as it finishes (in completion order), on the chosen engine.

    ``engine``: a name for :func:`open_engine`, or an engine it returned (left open). A job whose worker
    died is run again, at most :data:`MAX_ATTEMPTS` times in all, then reported failed.
    """
    own = isinstance(engine, str)
    eng = open_engine(engine, workers, scheduler, len(jobs)) if own else engine
    try:
        yield from _drive(eng, list(jobs), settings)
    finally:
        if own:
            eng.close()


def _drive(eng, jobs: list[FleetJob], settings: CheckSettings) -> Iterator[dict]:
    queue = [(job, 1) for job in reversed(jobs)]  # popped from the end: manifest order
    pending: dict = {}
    while queue or pending:
        while queue and len(pending) < eng.window:
            job, attempt = queue.pop()
            pending[eng.submit(job, settings)] = (job, attempt)
        for fut in eng.wait(pending):
            job, attempt = pending.pop(fut)
            kind, value = eng.outcome(fut)
            if kind == "row":
                yield value
            elif kind == "lost" and attempt < MAX_ATTEMPTS:
                queue.append((job, attempt + 1))
            else:
                yield failed_row(job, f"{value} ({attempt} attempt{'s' if attempt > 1 else ''})")


def check_fleet(jobs: list[FleetJob], settings: CheckSettings, writer=None, skip=(), progress=None, **engine_kw):
    """Run the jobs not in ``skip`` (keys (camera, preset)), passing each row to ``writer.write`` as it
    arrives and ``progress(row)`` after it; returns the counts of each status and the seconds taken."""
    todo = [j for j in jobs if j.key not in set(skip)]
    counts = {"ok": 0, "drifted": 0, "failed": 0, "skipped": len(jobs) - len(todo)}
    t0 = time.perf_counter()
    for row in run_checks(todo, settings, **engine_kw):
        counts[row["status"]] += 1
        if writer is not None:
            writer.write(row)
        if progress is not None:
            progress(row)
    counts["seconds"] = time.perf_counter() - t0
    return counts


# ------------------------------------------------------------------------------------------------ summary
def summarize(reports: list[list[dict]], threshold_deg: float | None = None) -> list[dict]:
    """One mapping per camera (and report, with several: ``night`` 1, 2, ...): presets checked, counts of
    ok / drifted / failed, the largest drift (degrees) and the preset it was seen at.

    ``threshold_deg`` re-judges ok/drifted rows against another threshold (the reports keep theirs).
    """
    out = []
    for night, rows in enumerate(reports, start=1):
        by_camera: dict[str, list[dict]] = {}
        for r in rows:
            by_camera.setdefault(r["camera"], []).append(r)
        for camera, rs in by_camera.items():
            out.append(_camera_summary(camera, rs, threshold_deg, night if len(reports) > 1 else None))
    return out


def _camera_summary(camera: str, rows: list[dict], threshold_deg: float | None, night: int | None) -> dict:
    measured = [r for r in rows if r["status"] != "failed" and r["pan_deg"] is not None]
    drifts = [math.hypot(r["pan_deg"], r["tilt_deg"] or 0.0) for r in measured]
    if threshold_deg is None:
        n_drifted = sum(r["status"] == "drifted" for r in measured)
    else:
        n_drifted = sum(d > threshold_deg for d in drifts)
    worst = max(range(len(drifts)), key=drifts.__getitem__) if drifts else None
    row = {"camera": camera} if night is None else {"night": night, "camera": camera}
    row.update(presets=len(rows), ok=len(measured) - n_drifted, drifted=n_drifted,
               failed=len(rows) - len(measured), max_drift_deg=drifts[worst] if drifts else None,
               worst_preset=measured[worst]["preset"] if drifts else None)
    return row


__all__ = ["ENGINES", "MAX_ATTEMPTS", "CheckSettings", "check_fleet", "check_job", "failed_row", "open_engine",
           "run_checks", "summarize"]
