"""Manifests and reports of ``ptzcal fleet``: every column used or refused, reports that survive a crash."""

from __future__ import annotations

import os

import pytest

from ptzcal.errors import InputError
from ptzcal.io.fleet_files import REPORT_COLUMNS, ReportWriter, read_manifest, read_report


def _manifest(tmp_path, text, name="m.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_csv_manifest_paths_relative_to_the_manifest(tmp_path, monkeypatch):
    sub = tmp_path / "night"
    sub.mkdir()
    p = _manifest(sub, "camera,preset,reference,current,model,zoom\n"
                       "c1,home,ref/a.png,/abs/b.png,cam.yaml,0.5\n"
                       "c2,1,http://host/r.jpg,https://host/c.jpg?x=1,,\n")
    a, b = read_manifest(p)
    assert a.reference == str(sub / "ref" / "a.png") and a.current == "/abs/b.png"
    monkeypatch.chdir(tmp_path)  # a relative manifest keeps its paths relative (messages name them as the user does)
    assert read_manifest("night/m.csv")[0].reference == os.path.join("night", "ref", "a.png")
    assert a.model == str(sub / "cam.yaml") and a.zoom == 0.5 and a.where == f"{p}:2" and a.preset_tilt_deg == 0
    assert b.reference == "http://host/r.jpg" and b.model is None and b.zoom is None


def test_yaml_manifest(tmp_path):
    p = _manifest(tmp_path, "- {camera: c1, preset: 1, reference: a.png, current: b.png}\n"
                            "- {camera: c1, preset: 2, reference: c.png, current: d.png, model: m.yaml}\n", "m.yaml")
    jobs = read_manifest(p)
    assert [j.preset for j in jobs] == ["1", "2"] and jobs[1].model == str(tmp_path / "m.yaml")
    p = _manifest(tmp_path, "jobs:\n  - {camera: c1, preset: 1, reference: a.png, current: b.png}\n", "j.yaml")
    assert len(read_manifest(p)) == 1


@pytest.mark.parametrize("text, match", [
    ("camera,preset,reference\nc,1,a\n", "missing column 'current'"),
    ("camera,preset,reference,current,tilt\nc,1,a,b,3\n", "unknown column 'tilt'"),
    ("camera,preset,reference,current,preset_tilt_deg\nc,1,a,b,95\n", "within \\[-90, 90\\]"),
    ("camera,preset,reference,current,preset_tilt_deg\nc,1,a,b,down\n", "preset_tilt_deg must be a number"),
    ("camera,preset,reference,current\nc,1,a\n", ":2: expected 4 cells"),
    ("camera,preset,reference,current\nc,1,,b\n", "empty 'reference'"),
    ("camera,preset,reference,current\nc,1,a,b\nc,1,x,y\n", "listed twice"),
    ("camera,preset,reference,current,zoom\nc,1,a,b,0.5\n", "needs a model"),
    ("camera,preset,reference,current,model,zoom\nc,1,a,b,m,wide\n", "zoom must be a number"),
    ("camera,preset,reference,current,model,zoom\nc,1,a,b,m,nan\n", "zoom must be finite"),
    ("camera,preset,reference,current\n", "lists no jobs"),
    ("", "empty"),
    ("- {camera: c, preset: 1, reference: a}\n", "job 1: missing column 'current'"),
    ("- 3\n", "job 1: expected a mapping"),
    ("camera: c\n", "expected a list of jobs"),
])
def test_bad_manifests_name_the_problem(tmp_path, text, match):
    p = _manifest(tmp_path, text, "m.yaml" if text.startswith(("-", "camera:")) else "m.csv")
    with pytest.raises(InputError, match=match) as exc:
        read_manifest(p)
    assert str(p) in str(exc.value)


def test_report_round_trip_and_a_cut_last_line(tmp_path):
    path = tmp_path / "r.csv"
    row = {"camera": "c, with comma", "preset": "1", "status": "ok", "pan_deg": 0.125, "tilt_deg": -1e-5,
           "zoom_ratio": None, "pan_se_deg": 0.001, "tilt_se_deg": 0.002, "inliers": 812, "coverage": 0.5,
           "message": "line one\nline two"}
    with ReportWriter(path) as w:
        w.write(row)
        w.write({"camera": "d", "preset": "2", "status": "failed", "message": "x.png: image file not found"})
    rows = read_report(path)
    assert rows[0] == {**row, "message": "line one line two"}
    assert rows[1]["status"] == "failed" and rows[1]["pan_deg"] is None and rows[1]["inliers"] is None
    with open(path, "a") as fh:  # a crash while writing a row
        fh.write("e,3,ok,0.1")
    assert len(read_report(path)) == 2
    with ReportWriter(path, resume=True) as w:  # the cut line goes, the next row is whole
        w.write({"camera": "e", "preset": "3", "status": "ok", "pan_deg": 0.0, "tilt_deg": 0.0})
    assert [r["camera"] for r in read_report(path)] == ["c, with comma", "d", "e"]


def test_an_existing_report_is_kept_without_resume(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text(",".join(REPORT_COLUMNS) + "\n")
    before = path.read_bytes()
    with pytest.raises(InputError, match="--resume"):
        ReportWriter(path)
    assert path.read_bytes() == before


@pytest.mark.parametrize("text, match", [
    ("camera,preset\n", "not a ptzcal fleet report"),
    (",".join(REPORT_COLUMNS) + "\nc,1,great,,,,,,,,\n", "status must be one of"),
    (",".join(REPORT_COLUMNS) + "\nc,1,ok,abc,,,,,,,\n", "not a number"),
    (",".join(REPORT_COLUMNS) + "\nc,1,ok\n", "expected 11 cells"),
])
def test_bad_reports(tmp_path, text, match):
    p = tmp_path / "r.csv"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        read_report(p)
    assert os.path.exists(p)
