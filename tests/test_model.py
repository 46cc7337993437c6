"""PTZModel: unit mappings (signs, round trips), zoom-table interpolation (PCHIP), refusal to extrapolate."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.model import PTZModel, UnitMapping, ZoomStep
from tests.strategies import unit_mappings


def _table(zooms, focal):
    return tuple(ZoomStep(float(z), float(f), float(f), 639.5, 359.5) for z, f in zip(zooms, focal, strict=True))


def basketball_range(shared_data):
    """Focal range (px) of the real PTZ broadcast camera in ../shared/data/ptz-basketball (about 1436..4137)."""
    f = np.concatenate([np.loadtxt(shared_data("ptz-basketball", f"seq{i}.txt"), skiprows=2, usecols=3)
                        for i in range(1, 5)])
    return float(f.min()), float(f.max())


# --- device units -----------------------------------------------------------------------------------

def test_sign_direction_minus_one_turns_left():
    # direction -1: increasing the device value turns the camera left (negative ptzcal pan)
    m = UnitMapping(scale_deg_per_unit=170.0, offset_deg=0.0, direction=-1)
    assert m.deg_from_device(0.5) == pytest.approx(-85.0)
    assert m.device_from_deg(-85.0) == pytest.approx(0.5)
    assert m.slope_deg_per_unit == -170.0


def test_sign_direction_plus_one_turns_right_with_offset():
    m = UnitMapping(scale_deg_per_unit=2.0, offset_deg=10.0)
    assert m.deg_from_device(1.0) == pytest.approx(12.0)  # pan +12 deg = turned right
    assert m.deg_delta_from_device(1.0) == pytest.approx(2.0)
    assert m.device_delta_from_deg(4.0) == pytest.approx(2.0)


@settings(deadline=None)
@given(unit_mappings(), st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=20))
def test_unit_mapping_round_trip_vectorized(mapping, values):
    x = np.array(values)
    a = mapping.deg_from_device(x)
    assert a.shape == x.shape
    np.testing.assert_allclose(mapping.device_from_deg(a), x, rtol=1e-9, atol=1e-9 * (1 + np.abs(x).max()))


def test_unit_range_in_degrees_and_in_range():
    m = UnitMapping(scale_deg_per_unit=45.0, offset_deg=-45.0, direction=-1, range=(-1.0, 1.0))
    assert m.range_deg == (-90.0, 0.0)
    np.testing.assert_array_equal(m.in_range([-1.5, -1.0, 0.3, 1.0, 1.01]), [False, True, True, True, False])


@pytest.mark.parametrize("kw, key", [({"scale_deg_per_unit": -1.0}, "scale_deg_per_unit"),
                                     ({"scale_deg_per_unit": 0.0}, "scale_deg_per_unit"),
                                     ({"direction": 2}, "direction"),
                                     ({"range": (1.0, -1.0)}, "range"),
                                     ({"offset_deg": float("nan")}, "offset_deg")])
def test_unit_mapping_rejects_bad_values(kw, key):
    with pytest.raises(InputError) as exc:
        UnitMapping(**kw)
    assert exc.value.key == key


# --- zoom table ---------------------------------------------------------------------------------------

def test_pchip_against_smooth_focal_curve_of_real_ptz_range(shared_data):
    lo, hi = basketball_range(shared_data)
    assert 1400 < lo < 1450 and 4100 < hi < 4150  # the README's 1436..4137 px

    def truth(z):  # a smooth, monotone focal curve over zoom 0..1 spanning the real range
        return lo * (hi / lo) ** z

    zz = np.linspace(0, 1, 2001)
    errors = []
    for n in (5, 9, 17):
        z = np.linspace(0, 1, n)
        m = PTZModel(image_width=1280, image_height=720, zoom_table=_table(z, truth(z)))
        v = m.evaluate(zz)["fx"]
        np.testing.assert_allclose(m.evaluate(z)["fx"], truth(z), rtol=1e-12)  # through the steps
        assert np.all(np.diff(v) > 0)  # monotone
        errors.append(np.abs(v - truth(zz)).max())
    # 9 steps (zoom step 0.125): PCHIP within 0.5 px of the curve (0.02 % of f); third order: halving the
    # step shrinks the error about 8x (at least 6x asserted)
    assert errors[1] < 0.5
    assert errors[0] / errors[1] > 6 and errors[1] / errors[2] > 6


def test_pchip_stays_monotone_where_a_spline_overshoots():
    # a plateau: a cubic spline overshoots here; PCHIP must stay within neighbouring values
    z = np.array([0, 1, 2, 3, 4.0])
    f = np.array([1000, 1000, 1000, 3000, 3000.0])
    m = PTZModel(image_width=640, image_height=480, zoom_table=_table(z, f))
    v = m.evaluate(np.linspace(0, 4, 801))["fx"]
    assert np.all(np.diff(v) >= -1e-9)
    assert v.min() >= 1000 - 1e-9 and v.max() <= 3000 + 1e-9


def test_refuses_extrapolation_unless_asked():
    m = PTZModel(image_width=640, image_height=480, zoom_table=_table([1, 2, 3], [1000, 2000, 2500]), source="m.yaml")
    with pytest.raises(InputError, match=r"zoom 3.5 is outside the zoom table 1..3.*extrapolate") as exc:
        m.intrinsics_at(3.5)
    assert "m.yaml" in str(exc.value)
    with pytest.raises(InputError):
        m.evaluate([1.5, 0.5])
    assert m.intrinsics_at(3.5, extrapolate=True).fx > 2500
    assert m.intrinsics_at(3.0).fx == pytest.approx(2500)  # the end points are inside


def test_one_step_is_constant_and_needs_zoom_for_longer_tables():
    one = PTZModel(image_width=640, image_height=480, zoom_table=_table([2.0], [1500.0]))
    assert one.intrinsics_at().fx == 1500.0
    assert one.intrinsics_at(2.0).fx == 1500.0
    assert one.intrinsics_at(5.0, extrapolate=True).fx == 1500.0
    with pytest.raises(InputError, match="outside"):
        one.intrinsics_at(5.0)
    two = PTZModel(image_width=640, image_height=480, zoom_table=_table([1, 2], [1000, 2000]))
    with pytest.raises(InputError, match="give a zoom value"):
        two.intrinsics_at()


def test_distortion_is_interpolated_and_padded():
    steps = (ZoomStep(0, 1000, 1000, 320, 240, distortion_model="plumb_bob", distortion=(-0.2, 0.1, 0, 0, 0)),
             ZoomStep(1, 2000, 2000, 320, 240, distortion_model="none", distortion=()))
    m = PTZModel(image_width=640, image_height=480, zoom_table=steps)
    i = m.intrinsics_at(0.5)
    assert i.distortion_model == "plumb_bob" and len(i.distortion) == 5
    assert -0.2 < i.distortion[0] < 0  # between the steps (no distortion = zeros)
    assert i.image_size == (640, 480)


def test_reference_intrinsics_without_zoom_and_zoom_without_table():
    intr = Intrinsics(fx=800, fy=801, ox=320, oy=240, image_width=640, image_height=480)
    m = PTZModel(intrinsics=intr, source="cam.yml")
    assert m.intrinsics_at() is intr and m.image_width == 640
    with pytest.raises(InputError, match="no zoom table") as exc:
        m.intrinsics_at(2.0)
    assert exc.value.key == "ptz.zoom"


def test_duplicate_zoom_and_add_step():
    m = PTZModel(image_width=640, image_height=480, zoom_table=_table([1, 2], [1000, 2000]))
    with pytest.raises(InputError, match="already has a zoom step at 2"):
        m.with_zoom_step(ZoomStep(2, 2100, 2100, 320, 240))
    m2 = m.with_zoom_step(ZoomStep(1.5, 1400, 1400, 320, 240))
    assert [s.zoom for s in m2.zoom_table] == [1, 1.5, 2]  # kept sorted
    assert m.with_zoom_step(ZoomStep(2, 2100, 2100, 320, 240), replace_existing=True).zoom_table[-1].fx == 2100
    with pytest.raises(InputError, match="twice"):
        PTZModel(zoom_table=_table([1, 1], [1000, 2000]))


def test_warns_when_fx_rises_and_falls_with_zoom():
    import warnings

    from ptzcal.errors import PtzcalWarning

    with pytest.warns(PtzcalWarning, match=r"fx rises and falls with zoom \(1000, 2000, 1500 px at zoom 0, 1, 2\)"):
        PTZModel(image_width=1280, image_height=720, zoom_table=_table([0, 1, 2], [1000, 2000, 1500]),
                 source="m.yaml")
    with warnings.catch_warnings():  # monotone either way, or flat steps: silent
        warnings.simplefilter("error", PtzcalWarning)
        for f in ([1000, 2000, 3000], [3000, 2000, 1000], [1000, 1000, 3000]):
            PTZModel(image_width=1280, image_height=720, zoom_table=_table([0, 1, 2], f))


@pytest.mark.parametrize("size", [(0, 480), (640, -1), (640.5, 480), (True, 480)])
def test_model_image_size_must_be_positive_integers(size):
    with pytest.raises(InputError, match="must be a positive integer"):
        PTZModel(image_width=size[0], image_height=size[1], zoom_table=_table([0.0], [1000.0]))


def test_a_focal_length_that_changes_sign_along_the_zoom_table_is_refused():
    steps = (ZoomStep(0, 300, 300, 100, 100), ZoomStep(1, -5, 300, 100, 100))
    with pytest.raises(InputError, match=r"m.yaml: key 'ptz.zoom\[1\].fx': fx changes sign along the zoom table "
                                         r"\(300 px at zoom 0, -5 px at zoom 1\)"):
        PTZModel(zoom_table=steps, source="m.yaml")
    left = (ZoomStep(0, 300, -300, 100, 100), ZoomStep(1, 600, -600, 100, 100))  # left-handed at every zoom: fine
    assert PTZModel(zoom_table=left).intrinsics_at(0.5).fy == pytest.approx(-450)


def test_zoom_steps_too_close_to_interpolate_are_refused():
    steps = (ZoomStep(0, 300, 300, 100, 100), ZoomStep(1e-310, 900, 900, 100, 100), ZoomStep(1, 1000, 1000, 100, 100))
    with pytest.raises(InputError, match=r"key 'ptz.zoom\[1\].zoom': zoom values 0 and 1e-310 are too close together"):
        PTZModel(zoom_table=steps, source="m.yaml")


# ---------------------------------------------------------------------------------------------------
# continuous pan (issue 11 item 4): device values wrap modulo one turn inside the range

def _continuous(**kw):
    return UnitMapping(**{"scale_deg_per_unit": 0.01, "range": (0.0, 35999.0), "continuous": True, **kw})


def test_continuous_pan_wraps_device_values_into_the_range():
    # the head: device 0..35999 at 0.01 deg per unit, aimed from 359 deg at a target 31.42 deg to its right
    m = _continuous()
    assert float(m.device_from_deg(359.0 + 31.42)) == pytest.approx(3042.0, abs=1e-9)
    assert float(m.device_from_deg(-1.0)) == pytest.approx(35900.0, abs=1e-9)
    assert float(m.shortest_device_delta(35900.0, 3042.0)) == pytest.approx(3142.0, abs=1e-9)  # not -32858
    assert float(m.shortest_device_delta(3042.0, 35900.0)) == pytest.approx(-3142.0, abs=1e-9)
    # every angle lands in [0, 36000) and maps back to itself modulo 360
    a = np.linspace(-1000.0, 1000.0, 2001)
    x = m.device_from_deg(a)
    assert np.all((x >= 0.0) & (x < 36000.0)) and m.in_range(x).all()
    np.testing.assert_allclose(np.mod(m.deg_from_device(x) - a + 180.0, 360.0) - 180.0, 0.0, atol=1e-9)


def test_continuous_pan_without_range_wraps_into_one_turn_and_a_plain_axis_does_not():
    m = UnitMapping(scale_deg_per_unit=0.01, offset_deg=0.0, continuous=True)
    assert float(m.device_from_deg(-31.069)) == pytest.approx(36000.0 - 3106.9, abs=1e-6)  # not -3106.9
    plain = UnitMapping(scale_deg_per_unit=0.01)
    assert float(plain.device_from_deg(-31.069)) == pytest.approx(-3106.9, abs=1e-6)
    assert float(plain.shortest_device_delta(35900.0, 3042.0)) == pytest.approx(-32858.0)


def test_continuous_direction_and_offset_and_symmetric_range():
    m = UnitMapping(scale_deg_per_unit=180.0, offset_deg=10.0, direction=-1, range=(-1.0, 1.0), continuous=True)
    a = np.array([10.0, 100.0, -80.0, 190.0, 370.0, -350.0])
    x = m.device_from_deg(a)
    assert np.all((x >= -1.0) & (x < 1.0))
    np.testing.assert_allclose(np.mod(m.deg_from_device(x) - a + 180.0, 360.0) - 180.0, 0.0, atol=1e-12)


@pytest.mark.parametrize("rng_units", [(0.0, 18000.0), (0.0, 72000.0)])
def test_continuous_range_must_span_one_turn(rng_units):
    with pytest.raises(InputError, match="wraps after one turn") as exc:
        _continuous(range=rng_units)
    assert exc.value.key == "range"


def test_continuous_must_be_a_bool_and_round_trips_in_as_dict():
    with pytest.raises(InputError, match="true or false"):
        _continuous(continuous="yes")
    assert _continuous().as_dict()["continuous"] is True
    assert "continuous" not in UnitMapping(scale_deg_per_unit=0.01).as_dict()


def test_unit_mapping_from_fit_keeps_the_fit():
    from ptzcal.geometry.fit_units import fit_units

    x = np.array([0.0, 1.0, 2.0, 3.0])
    fit = fit_units(x, 5.0 - 2.0 * x + np.array([0.01, -0.01, -0.01, 0.01]))
    m = UnitMapping.from_fit(fit, range=(0.0, 3.0))
    assert (m.direction, m.range) == (-1, (0.0, 3.0))
    assert m.scale_deg_per_unit == pytest.approx(2.0, abs=0.05) and m.standard_errors["offset_deg"] > 0


def test_continuous_axis_has_no_angle_limits():
    assert _continuous().range_deg is None  # every angle is reachable: center must not refuse -1 deg
    assert UnitMapping(scale_deg_per_unit=0.01, range=(0.0, 35999.0)).range_deg == pytest.approx((0.0, 359.99))


# ---------------------------------------------------------------------------------------------------
# extrapolation that drives a focal length through zero or far beyond the table is refused (issue 12)

def test_extrapolation_through_zero_is_refused():
    # a table whose end cubic bends down: continued far past the table, fx goes through zero
    m = PTZModel(image_width=1280, image_height=720, zoom_table=_table([0, 1, 2, 3], [1400, 3000, 4000, 4100]))
    assert 2050 < m.intrinsics_at(3.2, extrapolate=True).fx < 8200  # a little past the end: fine
    with pytest.raises(InputError, match="through zero|far beyond") as exc:
        m.intrinsics_at(60.0, extrapolate=True)
    assert exc.value.key == "ptz.zoom"


def test_extrapolation_far_beyond_the_table_is_refused():
    m = PTZModel(image_width=1280, image_height=720, zoom_table=_table([0, 1], [1400, 4000]))
    assert m.intrinsics_at(1.5, extrapolate=True).fx == pytest.approx(5300.0)  # linear: within twice the range
    with pytest.raises(InputError, match="far beyond the table's range"):
        m.intrinsics_at(10.0, extrapolate=True)
    with pytest.raises(InputError, match="through zero|far beyond"):  # the other end
        m.evaluate(np.array([0.5, -1.0]), extrapolate=True)


def test_zoom_value_limit_and_far_step_blamed_on_its_zoom():
    with pytest.raises(InputError, match="at most") as exc:
        ZoomStep(1e300, 1000, 1000, 320, 240)
    assert exc.value.key == "zoom"
    m = PTZModel(image_width=1280, image_height=720, zoom_table=_table([0, 1], [1400, 4000]))
    with pytest.raises(InputError, match="so far from the table") as exc:
        m.with_zoom_step(ZoomStep(1e9, 5000, 5000, 639.5, 359.5))
    assert exc.value.key == "zoom"


def test_selfcal_head_errors_reach_the_head_and_bad_ones_are_refused():
    import numpy as np
    import pytest

    from ptzcal.errors import InputError
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.model import model_from_intrinsics

    m = model_from_intrinsics(Intrinsics(fx=800, fy=800, ox=320, oy=240, image_width=640, image_height=480))
    assert m.head_at().head_errors == (0.0, 0.0)
    errs = {"tilt_axis_error_deg": 0.3, "tilt_axis_error_deg_se": 0.01, "base_roll_deg": -0.2,
            "base_roll_deg_se": 0.01}
    m2 = m.replace(extra={"selfcal": {"head_errors": errs}})
    assert np.allclose(m2.head_at().head_errors, np.radians([0.3, -0.2]))
    with pytest.raises(InputError, match="selfcal.head_errors.base_roll_deg"):
        m.replace(extra={"selfcal": {"head_errors": {"base_roll_deg": "a lot"}}}).head_at()


def test_a_misspelled_or_malformed_head_errors_block_is_refused_naming_the_key_and_the_file():
    """A misspelled key or a block that is not a mapping was read as an ideal head (0, 0), silently; the note
    ptzcal selfcal writes stays accepted."""
    import pytest

    from ptzcal.errors import InputError

    good = _selfcal_model()
    assert good.head_errors_rad() != (0.0, 0.0) and "note" in good.extra["selfcal"]["head_errors"]
    for block, key, what in [({"tilt_axis_eror_deg": 0.3}, "selfcal.head_errors.tilt_axis_eror_deg",
                              "unknown key 'tilt_axis_eror_deg'"),
                             ([1, 2], "selfcal.head_errors", "must be a mapping"),
                             ("0.3", "selfcal.head_errors", "must be a mapping")]:
        with pytest.raises(InputError, match=what) as exc:
            good.replace(extra={**good.extra, "selfcal": {"head_errors": block}}).head_errors_to_apply(True, "x", "y")
        assert exc.value.key == key and exc.value.source == good.source
    with pytest.raises(InputError, match="must be a mapping") as exc:
        good.replace(extra={"selfcal": [1]}).head_errors_rad()
    assert exc.value.key == "selfcal"


def test_pan_refuses_a_misspelled_head_error(runner, cli, tmp_path):
    (tmp_path / "m.yaml").write_text("intrinsics: {fx: 1000, fy: 1000, ox: 639.5, oy: 479.5, skew: 0}\n"
                                     "image_width: 1280\nimage_height: 960\n"
                                     "selfcal:\n  head_errors: {tilt_axis_eror_deg: 0.3}\n")
    (tmp_path / "x.txt").write_text("0 0 1 1\n")
    res = runner.invoke(cli, ["pan", "--matches", str(tmp_path / "x.txt"), "--intrinsics", str(tmp_path / "m.yaml"),
                              "--tilt", "35"])
    assert res.exit_code == 1, res.output
    assert f"{tmp_path / 'm.yaml'}: key 'selfcal.head_errors.tilt_axis_eror_deg': unknown key" in res.stderr


def _selfcal_model(**head_errors):
    from dataclasses import replace

    from ptzcal.io.camera_files import load_model

    model = load_model("tests/regression/inputs/selfcal_model.yaml")
    if not head_errors:
        return model
    extra = dict(model.extra)
    extra["selfcal"] = {**extra["selfcal"], "head_errors": head_errors}
    return replace(model, extra=extra)


def test_a_command_that_reads_rotations_as_an_ideal_head_warns_about_significant_head_errors():
    """pan and track read a selfcal model's intrinsics but model the ideal head: its head errors (beyond 3 SE) are
    named with their values instead of being dropped without a word; within 3 SE, or without the block, nothing."""
    import warnings

    from ptzcal.errors import PtzcalWarning

    with pytest.warns(PtzcalWarning, match=r"tilt-axis error 0\.297 deg \(\+-0\.012\) and base roll -0\.203 deg "
                                           r"\(\+-0\.011\) not applied: track does not know the head's "
                                           r"readings, .* give --start-tilt to apply them"):
        _selfcal_model().warn_ideal_head("track", "--start-tilt")
    with pytest.warns(PtzcalWarning, match=r"head_errors: base roll 0\.05 deg \(\+-0\.01\) not applied: pan") as seen:
        _selfcal_model(tilt_axis_error_deg=0.02, tilt_axis_error_deg_se=0.01, base_roll_deg=0.05,
                       base_roll_deg_se=0.01).warn_ideal_head("pan", "--tilt")
    assert "tilt-axis error 0.02" not in str(seen[0].message)  # 2 SE: not significant
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _selfcal_model(tilt_axis_error_deg=0.02, tilt_axis_error_deg_se=0.01).warn_ideal_head("pan", "--tilt")
        plain = PTZModel(camera_name="c", intrinsics=Intrinsics(fx=500.0, fy=500.0, ox=320.0, oy=240.0))
        plain.warn_ideal_head("pan", "--tilt")
