"""ptzcal.fleet: drift found against synthetic truth, broken jobs isolated, identical results on every engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.fleet import CheckSettings, check_fleet, check_job, open_engine, run_checks, summarize
from ptzcal.io.fleet_files import FleetJob, ReportWriter, read_manifest, read_report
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
    from ptzcal.fleet import _row

    d = {"pan_deg": 0.06, "tilt_deg": 0.08, "standard_errors": {"pan_deg": 0.001, "tilt_deg": 0.001}}
    assert _row(job, d, [], 0.1)["status"] == "ok"  # hypot(0.06, 0.08) = 0.1: not beyond
    assert _row(job, d, [], 0.0999)["status"] == "drifted"
    assert "warning text" in _row(job, d, ["warning text"], 0.1)["message"]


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
