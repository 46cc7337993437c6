"""ptzcal.fleet: drift found against synthetic truth, broken jobs isolated, identical results on every engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.fleet import CheckSettings, check_fleet, check_job, open_engine, run_checks, summarize
from ptzcal.io.fleet_files import FleetJob, ReportWriter, read_manifest, read_report, write_synth_fleet
from ptzcal.synth.fleet import BROKEN_KINDS, make_fleet

from .fleet_helpers import by_key, make_fleet_dir, read_csv

# what each broken kind's reason says (the image reader's own words)
REASONS = {"missing": "not found", "corrupt": "cannot read as an image", "blank": "featureless"}


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    return d, make_fleet_dir(d)


@pytest.fixture(scope="module")
def inprocess_rows(fleet_dir):
    _, paths = fleet_dir
    return list(run_checks(read_manifest(paths["manifest"]), CheckSettings(), engine="inprocess"))


def test_every_drift_found_within_001_deg_and_3_se(fleet_dir, inprocess_rows):
    """Every drift within 0.01 deg; the errors in units of their standard errors look like N(0, 1): RMS 0.5..1.5,
    at most 1 in 10 beyond 3 (14 values here; on 120 values of bench_fleet-like fleets RMS was 0.96, max 2.6)."""
    _, paths = fleet_dir
    truth = by_key(read_csv(paths["truth"]))
    rows = by_key(inprocess_rows)
    assert rows.keys() == truth.keys()
    measured, zs = 0, []
    for key, t in truth.items():
        r = rows[key]
        if t["broken"]:
            assert r["status"] == "failed", key
            assert REASONS[t["broken"]] in r["message"], (key, r["message"])
            continue
        measured += 1
        assert r["status"] == ("drifted" if t["drifted"] == "True" else "ok"), (key, r)
        for axis in ("pan", "tilt"):
            err = r[f"{axis}_deg"] - float(t[f"{axis}_deg"])
            assert abs(err) < 0.01, (key, axis, err)
            zs.append(err / r[f"{axis}_se_deg"])
    assert measured == 7
    zs = np.asarray(zs)
    assert 0.5 <= np.sqrt(np.mean(zs**2)) <= 1.5, zs
    assert np.mean(np.abs(zs) > 3) <= 0.1 and np.all(np.abs(zs) < 5), zs
    assert {t["broken"] for t in truth.values()} - {""} == set(BROKEN_KINDS)


def test_identical_results_on_the_process_pool(fleet_dir, inprocess_rows):
    _, paths = fleet_dir
    pool_rows = list(run_checks(read_manifest(paths["manifest"]), CheckSettings(), engine="pool", workers=2))
    assert by_key(pool_rows) == by_key(inprocess_rows)


def test_identical_results_on_a_dask_local_cluster(fleet_dir, inprocess_rows):
    pytest.importorskip("distributed")
    _, paths = fleet_dir
    rows = list(run_checks(read_manifest(paths["manifest"]), CheckSettings(), engine="dask", workers=2))
    assert by_key(rows) == by_key(inprocess_rows)


def test_a_job_never_raises(tmp_path):
    bad_model = tmp_path / "model.yaml"
    bad_model.write_text("fx: [1, 2\n")
    job = FleetJob("c", "1", "a.png", "b.png", model=str(bad_model))
    row = check_job(job, CheckSettings())
    assert row["status"] == "failed" and "model.yaml" in row["message"]
    row = check_job(FleetJob("c", "1", "a.png", "b.png"), CheckSettings())
    assert row["status"] == "failed" and "--focal" in row["message"]


def test_a_model_with_a_zoom_table_needs_the_zoom(fleet_dir, inprocess_rows, tmp_path):
    # the reference intrinsics were taken without a word for a preset at any zoom; the same camera at zoom 0 of
    # a table whose zoom 0 is the camera gives the same row
    import dataclasses

    import yaml

    _, paths = fleet_dir
    rows = by_key(inprocess_rows)
    job = next(j for j in read_manifest(paths["manifest"]) if j.model and rows[j.key]["status"] != "failed")
    ref = rows[job.key]
    data = yaml.safe_load(open(job.model).read())
    i = data["intrinsics"]
    data["ptz"] = {"zoom": [{"zoom": 0.0, **i}, {"zoom": 1.0, **i, "fx": 2 * i["fx"], "fy": 2 * i["fy"]}]}
    zoomed = tmp_path / "zoomed.yaml"
    zoomed.write_text(yaml.safe_dump(data))
    row = check_job(dataclasses.replace(job, model=str(zoomed)), CheckSettings())
    assert row["status"] == "failed" and "has a zoom table" in row["message"] and "zoom column" in row["message"]
    row = check_job(dataclasses.replace(job, model=str(zoomed), zoom=0.0), CheckSettings())
    assert row["status"] == ref["status"] and row["pan_deg"] == pytest.approx(ref["pan_deg"], abs=1e-9)


def test_threshold_judges_drift():
    job = FleetJob("c", "1", "r", "c")
    from ptzcal.fleet import _Measured, _row

    def measured(ratio=None):
        return _Measured(0.06, 0.08, 0.001, 0.001, ratio, None if ratio is None else 1e-5, 100, 0.9, [])

    assert _row(job, measured(), [], CheckSettings(threshold_deg=0.1))["status"] == "ok"  # hypot = 0.1: not beyond
    assert _row(job, measured(), [], CheckSettings(threshold_deg=0.0999))["status"] == "drifted"
    assert "warning text" in _row(job, measured(), ["warning text"], CheckSettings())["message"]
    # the zoom judged against its own threshold (per cent of the reference focal length), both ways
    row = _row(job, measured(1.004), [], CheckSettings(threshold_deg=0.2))
    assert row["status"] == "ok" and row["zoom_ratio"] == 1.004 and "zoom +0.40 %" in row["message"]
    row = _row(job, measured(0.994), [], CheckSettings(threshold_deg=0.2))
    assert row["status"] == "drifted" and "zoom -0.60 % (ratio 0.994000 +- 1e-05) > zoom threshold 0.5 %" in \
        row["message"]
    assert _row(job, measured(0.994), [], CheckSettings(threshold_deg=0.2, zoom_threshold_percent=1))["status"] == "ok"


class _Dying:
    """An engine whose first submission of every job is lost, as when a worker process dies."""

    window = 2

    def __init__(self):
        from ptzcal.fleet import _InProcess

        self.inner, self.seen, self.lost = _InProcess(), set(), 0

    def submit(self, job, settings):
        fut = self.inner.submit(job, settings)
        fut.first = job.key not in self.seen
        self.seen.add(job.key)
        return fut

    def wait(self, pending):
        return set(pending)

    def outcome(self, fut):
        if fut.first:
            self.lost += 1
            return "lost", "the worker process running it died"
        return self.inner.outcome(fut)

    def close(self):
        pass


def test_lost_jobs_are_run_again(fleet_dir, inprocess_rows):
    _, paths = fleet_dir
    eng = _Dying()
    rows = list(run_checks(read_manifest(paths["manifest"]), CheckSettings(), engine=eng))
    assert eng.lost == len(inprocess_rows)
    assert by_key(rows) == by_key(inprocess_rows)


def test_a_job_lost_every_time_is_failed_after_max_attempts(fleet_dir):
    from ptzcal.fleet import MAX_ATTEMPTS

    class AlwaysLost(_Dying):
        def outcome(self, fut):
            self.lost += 1
            return "lost", "the worker process running it died"

    _, paths = fleet_dir
    jobs = read_manifest(paths["manifest"])[:2]
    eng = AlwaysLost()
    rows = list(run_checks(jobs, CheckSettings(), engine=eng))
    assert eng.lost == MAX_ATTEMPTS * 2
    assert all(r["status"] == "failed" and f"({MAX_ATTEMPTS} attempts)" in r["message"] for r in rows)


def test_check_fleet_writes_rows_as_they_arrive_and_skips(fleet_dir, tmp_path, inprocess_rows):
    _, paths = fleet_dir
    jobs = read_manifest(paths["manifest"])
    report = tmp_path / "report.csv"
    seen = []
    with ReportWriter(report) as w:
        def progress(row):
            seen.append(len(read_report(report)))  # the row is on disk when progress hears of it
        counts = check_fleet(jobs, CheckSettings(), writer=w, skip={jobs[0].key}, progress=progress,
                             engine="inprocess")
    assert seen == list(range(1, len(jobs)))
    assert counts["skipped"] == 1 and counts["ok"] + counts["drifted"] + counts["failed"] == len(jobs) - 1
    assert len(read_report(report)) == len(jobs) - 1


def test_summary_counts_and_nights(inprocess_rows):
    rows = [{**r, **{k: r.get(k) for k in ("pan_deg", "tilt_deg")}} for r in inprocess_rows]
    table = summarize([rows])
    assert sum(t["presets"] for t in table) == len(rows)
    for t in table:
        mine = [r for r in rows if r["camera"] == t["camera"]]
        drifts = [math.hypot(r["pan_deg"], r["tilt_deg"]) for r in mine if r["status"] != "failed"]
        assert t["failed"] == sum(r["status"] == "failed" for r in mine)
        assert t["drifted"] == sum(r["status"] == "drifted" for r in mine)
        assert t["max_drift_deg"] == (max(drifts) if drifts else None)
    two = summarize([rows, rows], threshold_deg=10.0)
    assert [t["night"] for t in two] == [1] * len(table) + [2] * len(table)
    assert all(t["drifted"] == 0 for t in two)  # re-judged against 10 deg


def test_engine_arguments_refused():
    with pytest.raises(InputError, match="engine must be one of"):
        open_engine("threads")
    with pytest.raises(InputError, match="goes with the dask engine"):
        open_engine("pool", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(InputError, match="workers"):
        open_engine("pool", workers=0)
    with pytest.raises(InputError, match="threshold_deg"):
        CheckSettings(threshold_deg=-1)


def test_make_fleet_truth_and_arguments():
    photo = np.random.default_rng(0).integers(0, 255, (200, 260), dtype=np.uint8)
    f = make_fleet(photo, 10, seed=4, size=(120, 90), focal_px=100.0, drifted_fraction=0.5, broken=3, presets=1)
    truth = f.truth()
    assert sum(t["drifted"] for t in truth) == 5
    assert sorted(t["broken"] for t in truth if t["broken"]) == sorted(BROKEN_KINDS)
    drifts = [math.hypot(t["pan_deg"], t["tilt_deg"]) for t in truth if t["drifted"]]
    assert all(0.2 <= d <= 2.0 for d in drifts)
    again = make_fleet(photo, 10, seed=4, size=(120, 90), focal_px=100.0, drifted_fraction=0.5, broken=3, presets=1)
    assert again.truth() == truth and all(np.array_equal(a.reference, b.reference)
                                          for a, b in zip(f.presets, again.presets, strict=True))
    with pytest.raises(InputError, match="broken"):
        make_fleet(photo, 2, broken=3)
    with pytest.raises(InputError, match="drifted_fraction"):
        make_fleet(photo, 2, drifted_fraction=1.5)


# ------------------------------------------------------------------------------------------------ zoom ratio
@pytest.fixture(scope="module")
def zoomed_fleet(tmp_path_factory):
    """4 cameras x 2 presets (320x240, f 330 px): 2 cameras drifted (0.2..2 deg), 2 others zoomed by 1..3 %."""
    from ptzcal.io.fleet_files import write_synth_fleet
    from ptzcal.io.images import read_image

    from .fleet_helpers import PHOTO

    fleet = make_fleet(read_image(PHOTO, gray=False), 4, seed=11, size=(320, 240), focal_px=330.0,
                       drifted_fraction=0.5, zoomed_fraction=0.5)
    paths = write_synth_fleet(tmp_path_factory.mktemp("zoomed"), fleet)
    return read_manifest(paths["manifest"]), {(t["camera"], t["preset"]): t for t in fleet.truth()}


def test_zoom_ratio_and_drift_found_within_tolerance_and_3_se(zoomed_fleet):
    """Every zoom ratio within 3e-4 (0.03 % of the focal length; 1.5e-4 measured) and 3 SE of the truth, zoomed
    or not; every drift within 0.01 deg and 3 SE, also of the zoomed cameras (their angles come from the fit with
    the ratio free); a zoom change of 1 % or more is judged drifted against the 0.5 % zoom threshold."""
    from ptzcal.fleet import _estimate, _row

    jobs, truth = zoomed_fleet
    settings = CheckSettings()
    zoomed = 0
    for job in jobs:
        t, m = truth[job.key], _estimate(job, settings)
        assert m.zoom_ratio is not None, (job.key, m.notes)
        err = m.zoom_ratio - t["zoom_ratio"]
        assert abs(err) < 3e-4 and abs(err) < 3 * m.zoom_ratio_se, (job.key, err, m.zoom_ratio_se)
        for axis in ("pan", "tilt"):
            e = getattr(m, f"{axis}_deg") - t[f"{axis}_deg"]
            assert abs(e) < 0.01 and abs(e) < 3 * getattr(m, f"{axis}_se_deg"), (job.key, axis, e)
        row = _row(job, m, [], settings)
        if t["zoom_ratio"] != 1.0:
            zoomed += 1
            assert row["status"] == "drifted" and "> zoom threshold 0.5 %" in row["message"], row
            assert "the angles come from the fit with the zoom ratio free" in row["message"]
        else:
            assert row["status"] == ("drifted" if t["drifted"] else "ok")
            assert "<= zoom threshold 0.5 %" in row["message"]
    assert zoomed == 4


def test_the_zoom_ratio_without_a_model_and_a_wrong_focal(zoomed_fleet):
    """No model and --focal 10 % too long: the ratio (a magnification) is still found within 3e-4."""
    import dataclasses

    from ptzcal.fleet import _estimate

    jobs, truth = zoomed_fleet
    job = next(j for j in jobs if truth[j.key]["zoom_ratio"] != 1.0)
    m = _estimate(dataclasses.replace(job, model=None), CheckSettings(focal_px=363.0))
    assert m.zoom_ratio == pytest.approx(truth[job.key]["zoom_ratio"], abs=3e-4)


def test_an_undetermined_zoom_ratio_is_left_empty_with_the_reason(zoomed_fleet, monkeypatch):
    """With the bar for a determined ratio below any standard error, the ratio cell is empty, the message says
    why, and the angles come from the fixed-focal fit (as for a camera whose matches do not fix the zoom)."""
    import ptzcal.geometry.zoom_ratio as zoom_ratio

    jobs, truth = zoomed_fleet
    job = next(j for j in jobs if truth[j.key]["zoom_ratio"] == 1.0)
    monkeypatch.setattr(zoom_ratio, "MAX_RATIO_SE", 1e-12)
    row = check_job(job, CheckSettings())
    assert row["status"] != "failed" and row["zoom_ratio"] is None
    assert "zoom ratio not determined: the matches determine it only to +-" in row["message"]
    assert abs(row["pan_deg"] - truth[job.key]["pan_deg"]) < 0.01


def test_make_fleet_zoom_truth():
    photo = np.random.default_rng(0).integers(0, 255, (200, 260), dtype=np.uint8)
    f = make_fleet(photo, 10, seed=4, size=(120, 90), focal_px=100.0, zoomed_fraction=0.4, max_zoom_change=0.02,
                   presets=1)
    ratios = np.array([t["zoom_ratio"] for t in f.truth()])
    changed = np.abs(ratios - 1.0)
    assert np.sum(changed > 0) == 4 and np.all((changed == 0) | ((changed >= 0.01) & (changed <= 0.02)))
    plain = make_fleet(photo, 10, seed=4, size=(120, 90), focal_px=100.0, presets=1)
    assert all(t["zoom_ratio"] == 1.0 for t in plain.truth())
    with pytest.raises(InputError, match="max_zoom_change"):
        make_fleet(photo, 2, zoomed_fraction=0.5, max_zoom_change=0.9)
    with pytest.raises(InputError, match="zoomed_fraction"):
        make_fleet(photo, 2, zoomed_fraction=-0.1)


def test_pool_workers_run_their_libraries_on_one_thread():
    """Each pool worker sets the thread variables of OpenBLAS / OpenMP / MKL to 1 (docs/fleet.md "Throughput")."""
    from ptzcal.fleet import _Pool
    from ptzcal.fleet_worker import THREAD_VARIABLES, worker_threads

    pool = _Pool(1)
    try:
        got = pool._pool.submit(worker_threads).result(timeout=120)
    finally:
        pool.close()
    assert got["variables"] == {name: "1" for name in THREAD_VARIABLES}


def test_the_worker_start_module_imports_no_numeric_library():
    """ptzcal.fleet_worker is what a spawned pool worker imports first: it must not load numpy or OpenCV (their
    thread counts are read when they load)."""
    import subprocess
    import sys

    code = "import sys, ptzcal.fleet_worker; print(sorted({'numpy', 'cv2', 'scipy'} & set(sys.modules)))"
    from .fleet_helpers import ROOT

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_dask_workers_run_their_libraries_on_one_thread():
    """Dask's nanny sets OMP / MKL / OPENBLAS threads to 1 in every worker it starts (its default
    ``distributed.nanny.pre-spawn-environ``): what the fleet relies on there (docs/fleet.md "Throughput")."""
    pytest.importorskip("distributed")
    from ptzcal.fleet import _Dask
    from ptzcal.fleet_worker import worker_threads

    eng = _Dask(None, 1)
    try:
        got = list(eng.client.run(worker_threads).values())
    finally:
        eng.close()
    assert len(got) == 1
    assert {k: got[0]["variables"][k] for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")} == \
        {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def test_openblas_threads_set_at_run_time_when_numpy_loaded_first():
    """In a process that loaded numpy before the pool's initializer ran, the initializer sets OpenBLAS's thread
    count through its own setter: read back through its getter (Linux with numpy's OpenBLAS only)."""
    import subprocess
    import sys

    from .fleet_helpers import ROOT

    code = """
import ctypes, os, numpy
from ptzcal.fleet_worker import init_pool_worker, limit_openblas_threads
maps = {l.split()[-1] for l in open('/proc/self/maps') if len(l.split()) >= 6}
libs = [p for p in maps if 'openblas' in os.path.basename(p).lower() and '.so' in os.path.basename(p)]
if not libs:
    print('no openblas'); raise SystemExit
lib = ctypes.CDLL(libs[0])
get = next(getattr(lib, n) for n in ('scipy_openblas_get_num_threads64_', 'scipy_openblas_get_num_threads',
                                      'openblas_get_num_threads64_', 'openblas_get_num_threads') if hasattr(lib, n))
limit_openblas_threads(2)
before = get()
init_pool_worker()
print(before, get())
"""
    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc/self/maps")
    env = {k: v for k, v in __import__("os").environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env, check=True)
    if out.stdout.strip() == "no openblas":
        pytest.skip("numpy is not linked to OpenBLAS here")
    assert out.stdout.split() == ["2", "1"], out.stdout


@pytest.fixture(scope="module")
def large_fleet(tmp_path_factory):
    """8 cameras x 2 presets of 1280x960 frames (f 1100 px, noise and JPEG) rendered from a real photograph, every
    camera drifted by 0.2..3 deg: frames larger than the 640 px coarse step, so lk ends with the debiased pass."""
    import cv2

    from ptzcal.io.fleet_files import write_synth_fleet

    from .conftest import data_path

    photo = cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))
    fleet = make_fleet(photo, 8, seed=2026, size=(1280, 960), focal_px=1100.0, drifted_fraction=1.0,
                       max_drift_deg=3.0)
    paths = write_synth_fleet(tmp_path_factory.mktemp("large"), fleet)
    return read_manifest(paths["manifest"]), {(t["camera"], t["preset"]): t for t in fleet.truth()}


def test_lk_standard_errors_match_the_scatter_and_pans(large_fleet):
    """fleet --features lk carries the floor of the matches it fits (the debiased Lucas-Kanade pass's, as ptzcal pan
    does): the errors in units of the standard errors have RMS 0.5..1.5 and stay within 3.5 (32 values; measured
    RMS 0.81, max 1.7), and each job's standard errors are pan's on the same pair. With the fit's default 0.01 px
    floor, chosen by a label compare that fleet's path missed, the RMS was 0.32 (standard errors 3-5x pan's)."""
    from ptzcal.features import estimate_rotation

    jobs, truth = large_fleet
    settings = CheckSettings(features="lk", focal_px=1100.0)
    rows = by_key(run_checks(jobs, settings, engine="inprocess"))
    zs = []
    for job in jobs:
        r, t = rows[job.key], truth[job.key]
        assert r["status"] == "drifted", (job.key, r["message"])
        zs += [(r[f"{a}_deg"] - t[f"{a}_deg"]) / r[f"{a}_se_deg"] for a in ("pan", "tilt")]
    zs = np.asarray(zs)
    assert 0.5 <= np.sqrt(np.mean(zs**2)) <= 1.5 and np.max(np.abs(zs)) < 3.5, zs
    for job in jobs[:2]:
        pan = estimate_rotation(job.reference, job.current, focal_px=1100.0,
                                tilt1=math.radians(job.preset_tilt_deg))
        assert pan.features == "lk"
        for a in ("pan", "tilt"):
            se = math.degrees(getattr(pan.images[1], f"{a}_se"))
            assert rows[job.key][f"{a}_se_deg"] == pytest.approx(se, rel=0.02), (job.key, a)


def _still_fleet_z(tmp_path, presets: int) -> np.ndarray:
    """fleet --features lk on ``presets`` presets that did not move (two 1280x960 frames of one pose, each with its
    own sensor noise and JPEG, from a real photograph; seed 2027, another set than the ones the floor was
    calibrated and checked on): each drift (pan, tilt) in units of its standard error, (2 presets,) values."""
    import cv2

    from .conftest import data_path

    photo = cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))
    fleet = make_fleet(photo, presets, seed=2027, presets=1, size=(1280, 960), focal_px=1100.0, drifted_fraction=0.0)
    jobs = read_manifest(write_synth_fleet(tmp_path, fleet)["manifest"])
    rows = by_key(run_checks(jobs, CheckSettings(features="lk", focal_px=1100.0), engine="inprocess"))
    assert all(rows[j.key]["status"] == "ok" for j in jobs), [rows[j.key]["message"] for j in jobs]
    return np.array([rows[j.key][f"{a}_deg"] / rows[j.key][f"{a}_se_deg"] for j in jobs for a in ("pan", "tilt")])


@pytest.mark.slow
def test_lk_standard_errors_of_presets_that_did_not_move(tmp_path):
    # the common case of a drift check. Before the debiased pass's warps moved off whole pixels, the 8-bit warp by a
    # homography a few thousandths of a pixel from the identity rounded back to the frame itself, the previous
    # pass's error (shared by every match, invisible in the residuals) came back as the answer. Measured on these
    # 24 presets: RMS 1.07, max 3.0 (the old warps and floor: RMS 1.88, max 4.8, 6 of 48 beyond 3 SE)
    z = _still_fleet_z(tmp_path, 24)
    assert 0.5 <= np.sqrt(np.mean(z ** 2)) <= 1.3 and np.max(np.abs(z)) < 3.5, z


def test_lk_standard_errors_of_presets_that_did_not_move_short(tmp_path):
    # the first 12 presets of the test above (24 values). Measured: RMS 0.89, max 2.2 (old: 1.48, max 3.7)
    z = _still_fleet_z(tmp_path, 12)
    assert 0.4 <= np.sqrt(np.mean(z ** 2)) <= 1.25 and np.max(np.abs(z)) < 3.0, z

