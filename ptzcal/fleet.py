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
from .io.fleet_files import FleetJob, is_url

MAX_ATTEMPTS = 3  # a job is run at most this many times when its worker process dies
ENGINES = ("auto", "inprocess", "pool", "dask")
URL_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class CheckSettings:
    """How each job is estimated and judged: ``threshold_deg``, the drift beyond which a preset has
    ``drifted`` (the angle between the two optical axes, degrees); ``zoom_threshold_percent``, the change of
    focal length (per cent of the reference's) beyond which it has drifted too; ``focal_px`` for jobs without a
    model (square pixels, principal point at the image centre); ``features`` and ``fast`` as for ``ptzcal pan``
    (the default here is SIFT at full resolution: pan's faster ``lk`` gave standard errors too small by up to 2x
    on some scenes, docs/fleet.md "Which features")."""

    threshold_deg: float = 0.1
    focal_px: float | None = None
    features: str = "sift"
    fast: bool = False
    zoom_threshold_percent: float = 0.5

    def __post_init__(self):
        from .geometry.validate import as_choice, as_positive

        as_positive(self.threshold_deg, "threshold_deg", "degrees")
        as_positive(self.zoom_threshold_percent, "zoom_threshold_percent", "per cent")
        if self.focal_px is not None:
            as_positive(self.focal_px, "focal_px", "pixels")
        from .features import MATCHERS

        as_choice(self.features, MATCHERS, "features")
        if self.fast and self.features == "lk":
            raise InputError("fast applies to the full-resolution detectors (sift, orb, akaze); the lk pipeline "
                             "already detects at reduced resolution")


# ------------------------------------------------------------------------------------------------- one job
def check_job(job: FleetJob, settings: CheckSettings, threads: int = 1) -> dict:
    """The report row of one job (a mapping of :data:`ptzcal.io.fleet_files.REPORT_COLUMNS`); never raises
    for bad data: a failure is a row with ``status: failed`` and the reason in ``message``.

    ``threads``: images of the pair detected at once (the in-process engine uses 2; a pool or Dask worker 1, its
    neighbours using the other cores). OpenCV runs on one thread with a fixed RANSAC seed either way: the row is
    the same whatever the engine.
    """
    import cv2

    cv_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the same arithmetic in every engine (and workers do not fight over the cores)
    cv2.setRNGSeed(0)  # a reproducible RANSAC: the same manifest gives the same report on any engine
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            measured = _estimate(job, settings, threads)
        said = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        return _row(job, measured, said, settings)
    except Exception as exc:  # noqa: BLE001 - one job's failure, whatever it is, must not end the batch
        return failed_row(job, _reason(exc))
    finally:
        cv2.setNumThreads(cv_threads)


@dataclass
class _Measured:
    """What one job measured: angles and standard errors (degrees), the zoom ratio (None: not determined, and
    why), the inliers and their coverage of the image (fraction of its 8x8 cells), and notes for the message."""

    pan_deg: float
    tilt_deg: float
    pan_se_deg: float
    tilt_se_deg: float
    zoom_ratio: float | None
    zoom_ratio_se: float | None
    inliers: int
    coverage: float | None
    notes: list


def _estimate(job: FleetJob, settings: CheckSettings, threads: int = 1) -> _Measured:
    from .features import load_images
    from .geometry.rotation_fit import resolve_intrinsics

    intrinsics = _model_intrinsics(job) if job.model else None
    if intrinsics is None and settings.focal_px is None:
        raise InputError("no model for this camera: give a model column in the manifest (a camera or PTZ model "
                         "file) or --focal", source=job.where or None)
    with tempfile.TemporaryDirectory(prefix="ptzcal-fleet-") as tmp:
        ref, cur = (_local(ref, tmp, k) for k, ref in enumerate((job.reference, job.current)))
        try:
            grays, names = load_images([ref, cur])
            size = (grays[0].shape[1], grays[0].shape[0])
            intrinsics, _ = resolve_intrinsics(intrinsics, None if intrinsics is not None else settings.focal_px,
                                               size)
            return _measure(grays, names, intrinsics, math.radians(job.preset_tilt_deg), settings, threads)
        except PtzcalError as exc:
            raise _renamed(exc, {ref: job.reference, cur: job.current}) from None


def _measure(grays, names, intrinsics, tilt1: float, settings: CheckSettings, threads: int) -> _Measured:
    """Matches, then the rotation with the zoom ratio free (reference focal length fixed); when the zoom did not
    change measurably (the ratio within 3 standard errors of 1, or not determined) the angles come from the
    fixed-focal rotation fit on the same inliers (one parameter fewer), as ``ptzcal pan`` would give them."""
    import cv2

    from .errors import DegenerateDataError, EstimationError
    from .features import match_images
    from .geometry.rotation_fit import fit_rotations, prepare_pairs
    from .geometry.zoom_ratio import fit_zoom_ratio

    matched = match_images(grays, names, settings.features, None, settings.fast, threads=threads)
    notes = ["matched by full-resolution SIFT (the coarse-to-fine step found too little)"] if matched.fell_back else []
    pairs, floor_px = matched.pairs, matched.systematic_px  # pan's floor for the same matches (lk: debiased pass)
    source = names[0]
    pinhole = intrinsics.replace(distortion_model="none", distortion=())
    cv2.setRNGSeed(0)  # the same inliers for both fits
    prepared = prepare_pairs(pairs, intrinsics, source)[0]
    try:
        zoom = fit_zoom_ratio(prepared, pinhole, tilt1=tilt1, systematic_px=floor_px, source=source)
    except (EstimationError, DegenerateDataError) as exc:
        zoom, why = None, f"{exc}"
    else:
        why = None if zoom.determined else (f"the matches determine it only to +-{zoom.ratio_se:.3g} (they cover "
                                            f"{zoom.coverage['cells_fraction']:.0%} of the image)")
    if zoom is not None and zoom.determined and abs(zoom.ratio - 1.0) > 3.0 * zoom.ratio_se:
        return _from_zoom_fit(zoom, notes)
    cv2.setRNGSeed(0)
    fit = fit_rotations(pairs, 2, intrinsics, motion="pan-tilt", tilt1=tilt1, estimate_focal=False,
                        systematic_px=floor_px, source=source)
    ok = zoom is not None and zoom.determined
    if not ok:
        notes.append(f"zoom ratio not determined: {why}")
    se = fit.images[1]
    return _Measured(fit.pan_deg, fit.tilt_deg, math.degrees(se.pan_se), math.degrees(se.tilt_se),
                     zoom.ratio if ok else None, zoom.ratio_se if ok else None, fit.inliers,
                     fit.coverage["cells_fraction"] if fit.coverage else None, notes)


def _from_zoom_fit(zoom, notes: list) -> _Measured:
    from .geometry.rotation_fit import POOR_CELLS_FRACTION, POOR_HULL_FRACTION

    notes.append("the zoom ratio differs from 1 by more than 3 standard errors: the angles come from the fit with the "
                 "zoom ratio free")
    cells, hull = zoom.coverage["cells_fraction"], zoom.coverage["hull_fraction"]
    if cells < POOR_CELLS_FRACTION or hull < POOR_HULL_FRACTION:
        notes.append(f"the inliers cover {cells:.0%} of the image's cells and {hull:.0%} of its area: the standard "
                     "errors come from the scatter between image cells")
    return _Measured(zoom.pan_deg, zoom.tilt_deg, math.degrees(zoom.pan_se), math.degrees(zoom.tilt_se), zoom.ratio,
                     zoom.ratio_se, zoom.inliers, cells, notes)


def _model_intrinsics(job: FleetJob):
    """The job's camera from its model; a model with a zoom table needs the preset's zoom (the reference
    intrinsics would be taken at any zoom without a word, and the drift scaled by the focal ratio)."""
    from .io.camera_files import load_model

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


def _row(job: FleetJob, m: _Measured, said: list[str], settings: CheckSettings) -> dict:
    """The report row: drifted when the angle between the optical axes is beyond ``threshold_deg`` or the zoom
    changed by more than ``zoom_threshold_percent``; the message says both judgements."""
    drift = math.hypot(m.pan_deg, m.tilt_deg)
    turned = drift > settings.threshold_deg
    message = [f"drift {drift:.4f} deg {'>' if turned else '<='} threshold {settings.threshold_deg:g} deg"]
    zoomed = False
    if m.zoom_ratio is not None:
        change = 100.0 * (m.zoom_ratio - 1.0)
        zoomed = abs(change) > settings.zoom_threshold_percent
        message.append(f"zoom {change:+.2f} % (ratio {m.zoom_ratio:.6f} +- {m.zoom_ratio_se:.2g}) "
                       f"{'>' if zoomed else '<='} zoom threshold {settings.zoom_threshold_percent:g} %")
    return {"camera": job.camera, "preset": job.preset, "status": "drifted" if turned or zoomed else "ok",
            "pan_deg": m.pan_deg, "tilt_deg": m.tilt_deg, "zoom_ratio": m.zoom_ratio, "pan_se_deg": m.pan_se_deg,
            "tilt_se_deg": m.tilt_se_deg, "inliers": m.inliers, "coverage": m.coverage,
            "message": "; ".join(message + m.notes + said)}


def failed_row(job: FleetJob, reason: str) -> dict:
    """The report row of a job that produced no estimate."""
    return {"camera": job.camera, "preset": job.preset, "status": "failed", "message": reason}


# ------------------------------------------------------------------------------------------------- engines
class _InProcess:
    """Runs each job when it is submitted (the future is already done): for one job, and for debugging. The two
    images of a pair are detected at once (on a pool, each worker detects one after the other)."""

    window = 1

    def submit(self, job, settings):
        f = cf.Future()
        f.set_result(check_job(job, settings, threads=2))
        return f

    def wait(self, pending):
        return set(pending)

    def outcome(self, fut):
        return "row", fut.result()

    def close(self):
        pass


class _Pool:
    """A local process pool (spawned workers: no OpenCV threads inherited through fork), each worker on one thread
    (:mod:`ptzcal.fleet_worker`)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.window = 2 * workers
        self._pool = self._new()
        self._broken = False

    def _new(self):
        import multiprocessing

        from .fleet_worker import init_pool_worker

        return cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=init_pool_worker)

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
