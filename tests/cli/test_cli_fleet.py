"""``ptzcal fleet check`` / ``summary`` and ``ptzcal synth fleet`` end to end: exit codes, reports reread,
--resume, a worker killed mid-run, a real Dask cluster of separate processes, images over HTTP."""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ptzcal.cli.main import cli
from ptzcal.io.fleet_files import REPORT_COLUMNS

from ..fleet_helpers import PHOTO, by_key, make_fleet_dir, read_csv

ROOT = Path(__file__).resolve().parents[2]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli-fleet")
    paths = make_fleet_dir(d)
    from click.testing import CliRunner

    r = CliRunner().invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(d / "report.csv"), "--engine",
                                 "inprocess"])
    assert r.exit_code == 0, r.output
    return d, paths, by_key(read_csv(d / "report.csv"))


def _strip(rows):
    return {k: {c: v for c, v in r.items()} for k, r in rows.items()}


def test_check_writes_the_report_and_a_summary(fleet, runner, tmp_path):
    d, paths, reference = fleet
    out = tmp_path / "report.csv"
    r = runner.invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(out), "--workers", "2"])
    assert r.exit_code == 0, r.output
    assert "jobs: 10" in r.stdout and "failed: 3" in r.stdout
    assert "3 of 10 jobs failed" in r.stderr
    assert list(read_csv(out)[0]) == list(REPORT_COLUMNS)
    assert _strip(by_key(read_csv(out))) == _strip(reference)


def test_synth_fleet_writes_manifest_truth_and_frames(runner, tmp_path):
    out = tmp_path / "f"
    r = runner.invoke(cli, ["synth", "fleet", "3", "--photo", str(PHOTO), "-o", str(out), "--size", "160x120",
                            "--focal", "170", "--broken", "1", "--seed", "5"])
    assert r.exit_code == 0, r.output
    manifest, truth = read_csv(out / "manifest.csv"), read_csv(out / "truth.csv")
    assert len(manifest) == len(truth) == 6
    present = sum((out / m["current"]).exists() for m in manifest)
    assert present == 6 - sum(t["broken"] == "missing" for t in truth)


def test_the_report_has_zoom_ratio_and_coverage(fleet):
    """Every measured row has its zoom ratio (this fleet did not zoom: within 3e-4 of 1) and its inliers' coverage
    of the image (fraction of the 8x8 cells); failed rows leave both empty."""
    _, _, rows = fleet
    for key, r in rows.items():
        if r["status"] == "failed":
            assert r["zoom_ratio"] == r["coverage"] == "", key
            continue
        assert abs(float(r["zoom_ratio"]) - 1.0) < 3e-4, (key, r["zoom_ratio"])
        assert 0.5 <= float(r["coverage"]) <= 1.0, (key, r["coverage"])
        assert "zoom threshold 0.5 %" in r["message"]


def _blanked(src: Path, dst: Path, keep_from: float) -> str:
    """A copy of a frame whose columns left of ``keep_from`` (a fraction of the width) are flat grey."""
    import cv2

    img = cv2.imread(str(src), cv2.IMREAD_UNCHANGED)
    img[:, : int(keep_from * img.shape[1])] = 128
    cv2.imwrite(str(dst), img)
    return str(dst)


def test_matches_on_part_of_the_image_report_a_lower_coverage(fleet, runner, tmp_path):
    """The same pair, and the same pair with the left 60 % of both frames featureless: the coverage column drops
    from most of the image to at most the 4 of 8 cell columns that keep texture."""
    d, paths, rows = fleet
    jobs = read_csv(paths["manifest"])
    job = next(j for j in jobs if rows[(j["camera"], j["preset"])]["status"] != "failed")
    part = [_blanked(d / job[k], tmp_path / f"part_{k}.png", 0.6) for k in ("reference", "current")]
    model = str(d / job["model"])
    lines = ["camera,preset,reference,current,model,preset_tilt_deg",
             f"full,1,{d / job['reference']},{d / job['current']},{model},{job['preset_tilt_deg']}",
             f"part,1,{part[0]},{part[1]},{model},{job['preset_tilt_deg']}"]
    manifest = tmp_path / "m.csv"
    manifest.write_text("\n".join(lines) + "\n")
    out = tmp_path / "report.csv"
    r = runner.invoke(cli, ["fleet", "check", str(manifest), "-o", str(out), "--engine", "inprocess"])
    assert r.exit_code == 0, r.output
    got = {row["camera"]: row for row in read_csv(out)}
    assert got["part"]["status"] != "failed", got["part"]["message"]
    full, part_cover = float(got["full"]["coverage"]), float(got["part"]["coverage"])
    assert full >= 0.75 and part_cover <= 0.5, (full, part_cover)


def test_a_zoomed_synthetic_fleet_end_to_end(runner, tmp_path):
    """synth fleet --zoomed writes the true zoom ratio; check finds every ratio within 3e-4 of it and judges the
    zoomed presets drifted; --resume with another --zoom-threshold is refused."""
    out = tmp_path / "f"
    r = runner.invoke(cli, ["synth", "fleet", "3", "--photo", str(PHOTO), "-o", str(out), "--size", "320x240",
                            "--focal", "330", "--zoomed", "0.67", "--drifted", "0", "--seed", "2"])
    assert r.exit_code == 0, r.output
    truth = by_key(read_csv(out / "truth.csv"))
    assert sum(float(t["zoom_ratio"]) != 1.0 for t in truth.values()) == 4
    report = tmp_path / "report.csv"
    r = runner.invoke(cli, ["fleet", "check", str(out / "manifest.csv"), "-o", str(report), "--engine", "inprocess"])
    assert r.exit_code == 0, r.output
    rows = by_key(read_csv(report))
    assert rows.keys() == truth.keys()
    for key, t in truth.items():
        ratio = float(t["zoom_ratio"])
        assert abs(float(rows[key]["zoom_ratio"]) - ratio) < 3e-4, (key, rows[key])
        assert rows[key]["status"] == ("drifted" if ratio != 1.0 else "ok"), rows[key]
    r = runner.invoke(cli, ["fleet", "check", str(out / "manifest.csv"), "-o", str(report), "--resume",
                            "--zoom-threshold", "2"])
    assert r.exit_code == 1 and "--zoom-threshold 0.5" in r.stderr and "--zoom-threshold 2" in r.stderr


def test_fast_with_lk_is_a_usage_error(fleet, runner, tmp_path):
    _, paths, _ = fleet
    r = runner.invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(tmp_path / "r.csv"), "--features", "lk",
                            "--fast"])
    assert r.exit_code == 2 and "--fast" in r.stderr and not (tmp_path / "r.csv").exists()


def test_an_existing_report_is_refused_and_kept(fleet, runner):
    d, paths, _ = fleet
    before = (d / "report.csv").read_bytes()
    r = runner.invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(d / "report.csv")])
    assert r.exit_code == 1 and "--resume" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (d / "report.csv").read_bytes() == before


def test_resume_finishes_a_cut_report(fleet, runner, tmp_path):
    d, paths, reference = fleet
    lines = (d / "report.csv").read_text().splitlines(keepends=True)
    out = tmp_path / "report.csv"
    out.write_text("".join(lines[:4]) + lines[4][:20])  # 3 rows and a row cut by a crash
    r = runner.invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(out), "--resume", "--engine", "inprocess"])
    assert r.exit_code == 0, r.output
    assert "skipped: 3" in r.stdout
    assert _strip(by_key(read_csv(out))) == _strip(reference)


def test_resume_refuses_the_report_of_another_manifest(fleet, runner, tmp_path):
    d, paths, _ = fleet
    other = tmp_path / "m.csv"
    other.write_text("camera,preset,reference,current\nzz,1,a.png,b.png\n")
    r = runner.invoke(cli, ["fleet", "check", str(other), "-o", str(d / "report.csv"), "--resume"])
    assert r.exit_code == 1 and "another manifest" in r.stderr


def test_bad_manifest_exit_1_and_no_report(runner, tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("camera,preset,reference\nc,1,a.png\n")
    r = runner.invoke(cli, ["fleet", "check", str(m), "-o", str(tmp_path / "r.csv")])
    assert r.exit_code == 1 and "missing column 'current'" in r.stderr and str(m) in r.stderr
    assert not (tmp_path / "r.csv").exists()


def test_scheduler_with_the_pool_engine_is_a_usage_error(runner, tmp_path, fleet):
    _, paths, _ = fleet
    r = runner.invoke(cli, ["fleet", "check", paths["manifest"], "-o", str(tmp_path / "r.csv"), "--engine", "pool",
                            "--scheduler", "tcp://127.0.0.1:1"])
    assert r.exit_code == 2 and "--scheduler" in r.stderr
    assert not (tmp_path / "r.csv").exists()


def test_summary_table_csv_and_plot(fleet, runner, tmp_path):
    import cv2

    d, _, reference = fleet
    report = str(d / "report.csv")
    r = runner.invoke(cli, ["fleet", "summary", report, report, "--plot", str(tmp_path / "drift.png"), "--format",
                            "csv", "--threshold", "0.1"])
    assert r.exit_code == 0, r.output
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    assert rows[0][:3] == ["night", "camera", "presets"] and len(rows) == 1 + 2 * 5
    img = cv2.imread(str(tmp_path / "drift.png"))
    assert img is not None and img.shape == (500, 900, 3)
    drifted = {k[0] for k, v in reference.items() if v["status"] == "drifted"}
    r = runner.invoke(cli, ["fleet", "summary", report])
    import yaml

    table = yaml.safe_load(r.stdout)["cameras"]
    assert {t["camera"] for t in table if t["drifted"]} == drifted


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text(errors="replace")
    except OSError:
        return ""


def _pool_run_with_rows(manifest, out, rows: int = 2):
    """Start ``fleet check`` on a pool of 2 workers; return the process once ``rows`` report rows are on disk
    and both workers are up (their pids), or when it ended first."""
    proc = subprocess.Popen([sys.executable, "-m", "ptzcal", "fleet", "check", manifest, "-o", str(out), "--workers",
                             "2", "--no-progress"], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        workers = [c for c in _children(proc.pid) if "spawn_main" in _cmdline(c)]  # not the resource tracker
        if out.exists() and len(out.read_text().splitlines()) > rows and len(workers) >= 2:
            return proc, workers
        time.sleep(0.05)
    return proc, []


def test_a_worker_killed_mid_run_loses_nothing(fleet, tmp_path):
    """SIGKILL one pool worker once the first rows are in: its jobs run again, the report is complete and right."""
    d, paths, reference = fleet
    out = tmp_path / "report.csv"
    proc, workers = _pool_run_with_rows(paths["manifest"], out)
    assert workers, "the run ended before a worker could be killed"
    os.kill(workers[-1], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr.decode()
    assert _strip(by_key(read_csv(out))) == _strip(reference)


def test_interrupt_keeps_finished_rows_and_resume_completes(fleet, tmp_path):
    """^C mid-run: exit 130 soon, every row written so far is whole, and --resume finishes the report."""
    d, paths, reference = fleet
    out = tmp_path / "report.csv"
    proc, _ = _pool_run_with_rows(paths["manifest"], out)
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr.decode()
    assert time.monotonic() - t0 < 10
    assert stderr.decode().count("\n") == 1 and "ptzcal:" in stderr.decode()
    partial = by_key(read_csv(out))
    assert 2 <= len(partial) < len(reference)
    assert _strip(partial) == {k: _strip(reference)[k] for k in partial}
    r = subprocess.run([sys.executable, "-m", "ptzcal", "fleet", "check", paths["manifest"], "-o", str(out),
                        "--resume", "--no-progress"], env=_env(), capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr.decode()
    assert _strip(by_key(read_csv(out))) == _strip(reference)


def _scheduler_address(sched_file: Path, timeout_s: float = 60.0) -> str:
    """The address in the scheduler's file, once the file is there and whole (it is written, not renamed)."""
    import json

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return json.loads(sched_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


@contextlib.contextmanager
def _dask_cluster(tmp_path, n_workers=2):
    """A real Dask cluster of separate processes: ``dask scheduler`` and ``dask worker``."""
    pytest.importorskip("distributed")
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)], env=_env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        address = _scheduler_address(sched_file)
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                       str(sched_file), "--nworkers", str(n_workers), "--nthreads", "1",
                                       "--no-dashboard"], env=_env(), stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(n_workers, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=20)


def test_a_dask_cluster_of_separate_processes_gives_the_same_report(fleet, tmp_path):
    d, paths, reference = fleet
    out = tmp_path / "report.csv"
    with _dask_cluster(tmp_path) as address:
        r = subprocess.run([sys.executable, "-m", "ptzcal", "fleet", "check", paths["manifest"], "-o", str(out),
                            "--scheduler", address, "--no-progress"], env=_env(), capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr.decode()
    assert _strip(by_key(read_csv(out))) == _strip(reference)


def test_images_read_over_http(fleet, runner, tmp_path):
    d, paths, reference = fleet
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(d))
    handler.log_message = lambda *a, **k: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        base = f"http://127.0.0.1:{server.server_address[1]}"
        rows = read_csv(paths["manifest"])[:3]
        m = tmp_path / "m.csv"
        m.write_text("camera,preset,reference,current,model,preset_tilt_deg\n" + "".join(
            f"{r['camera']},{r['preset']},{base}/{r['reference']},{base}/{r['current']},{d / r['model']},"
            f"{r['preset_tilt_deg']}\n" for r in rows))
        r = runner.invoke(cli, ["fleet", "check", str(m), "-o", str(tmp_path / "r.csv"), "--engine", "inprocess"])
    finally:
        server.shutdown()
    assert r.exit_code == 0, r.output
    got = by_key(read_csv(tmp_path / "r.csv"))
    for key, row in got.items():
        want = reference[key]
        if want["status"] == "failed":  # the URL is named, not a temporary file
            assert row["status"] == "failed" and base in row["message"], row
        else:
            assert _strip({key: row}) == _strip({key: want})
