"""Calibration: construction checked as the loader checks, JSON round trips, files
never overwritten without overwrite=True, the C header."""

import fcntl
import json
import pickle

import numpy as np
import pytest

import magcal
from conftest import SAMPLE


@pytest.fixture(scope="module")
def fit():
    return magcal.fit(magcal.read(SAMPLE), field=48.5, field_units="uT")


def test_json_round_trips_exactly(fit):
    cal = fit.calibration
    again = magcal.Calibration.from_json(cal.to_json())
    assert again == cal
    assert magcal.Calibration.from_json(fit.to_json()) == cal  # the loader ignores "fit"
    assert pickle.loads(pickle.dumps(cal)) == cal


def test_save_and_load(fit, tmp_path):
    path = tmp_path / "cal.json"
    fit.save(path)
    assert json.loads(path.read_text())["fit"]["status"] == "ok"
    assert magcal.Calibration.load(path) == fit.calibration
    fit.calibration.save(tmp_path / "alone.json")
    assert magcal.Calibration.load(str(tmp_path / "alone.json")) == fit.calibration


def test_nothing_is_overwritten_without_overwrite(fit, tmp_path):
    path = tmp_path / "recorded.json"
    path.write_text("a user's file")
    with pytest.raises(FileExistsError):
        fit.calibration.save(path)
    with pytest.raises(FileExistsError):
        fit.save(path)
    assert path.read_text() == "a user's file"
    fit.calibration.save(path, overwrite=True)
    assert magcal.Calibration.load(path) == fit.calibration
    assert sorted(p.name for p in tmp_path.iterdir()) == ["recorded.json"]


def test_a_recording_in_progress_is_never_replaced(fit, tmp_path):
    # save() is the library's save_calibration(): the apps' rule, a file another program
    # writes under a lock (as magcal_log writes its CSV) is never replaced.
    path = tmp_path / "log.csv"
    path.write_text("t_s,x,y,z\n")
    with open(path, "a") as recording:
        fcntl.flock(recording, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(OSError, match="recording in progress"):
            fit.calibration.save(path, overwrite=True)
        with pytest.raises(OSError, match="recording in progress"):
            fit.save(path, overwrite=True)
    assert path.read_text() == "t_s,x,y,z\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


@pytest.mark.parametrize(
    "edit,pattern",
    [
        (lambda j: j.pop("offset"), "missing field 'offset'"),
        (lambda j: j.update(format="magcal-calibration/3"), "written by a newer magcal"),
        (lambda j: j["soft_iron"][0].__setitem__(1, 5.0), "soft_iron is not symmetric"),
        (lambda j: j.update(field_strength=-1), "field 'field_strength' must be positive"),
        (lambda j: j["offset"].__setitem__(2, "x"), r"field 'offset\[2\]' must be a number"),
    ],
)
def test_from_json_names_the_field(fit, edit, pattern):
    data = json.loads(fit.calibration.to_json())
    edit(data)
    with pytest.raises(ValueError, match=pattern):
        magcal.Calibration.from_json(json.dumps(data))


def test_load_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="cannot open '.*missing.json'"):
        magcal.Calibration.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match=r"bad.json: not valid JSON"):
        magcal.Calibration.load(bad)


def test_the_constructor_validates():
    cal = magcal.Calibration([1, 2, 3], np.eye(3) * 2, 48.5, raw_units="uT",
                             field_units="uT")
    np.testing.assert_array_equal(cal.apply([1, 2, 4]), [0, 0, 2])
    assert "Calibration(offset=[1.0, 2.0, 3.0]" in repr(cal)
    with pytest.raises(ValueError, match="not positive definite"):
        magcal.Calibration([0, 0, 0], -np.eye(3), 1.0)
    with pytest.raises(ValueError, match="offset must be 3 numbers"):
        magcal.Calibration([0, 0], np.eye(3), 1.0)
    with pytest.raises(ValueError, match="soft_iron must be a 3 x 3"):
        magcal.Calibration([0, 0, 0], np.eye(2), 1.0)
    with pytest.raises(ValueError, match="field_strength must be"):
        magcal.Calibration([0, 0, 0], np.eye(3), 0.0)


def test_c_header(fit):
    header = fit.to_c_header(date_utc="2026-01-02T03:04:05Z")
    assert "#define MAGCAL_CAL_OFFSET" in header
    assert "2026-01-02T03:04:05Z" in header
    assert "14326" in header  # the fit's sample count
    alone = fit.calibration.to_c_header(date_utc="2026-01-02T03:04:05Z")
    assert "#define MAGCAL_CAL_SOFT_IRON" in alone and "unknown" in alone


def test_c_header_matches_magcal_fit(fit, magcal_fit_tool):
    code, stdout, _ = magcal_fit_tool(SAMPLE, "--format", "c-header", "--field", "48.5uT")
    assert code == 0
    ours = fit.to_c_header()
    # The date differs (both are "now"); every other line is the same.
    differ = [a for a, b in zip(ours.splitlines(), stdout.splitlines()) if a != b]
    assert len(ours.splitlines()) == len(stdout.splitlines())
    assert all("Z" in line for line in differ) and len(differ) <= 1


# The AK8963 -> MPU-9250 accelerometer axes: a rotation with exact entries.
AK8963_TO_ACCEL = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def test_alignment_and_dip(fit, tmp_path):
    cal = fit.calibration
    assert cal.alignment is None and cal.dip_deg is None and cal.dip_source is None
    assert json.loads(cal.to_json())["format"] == "magcal-calibration/1"
    aligned = magcal.Calibration(cal.offset, cal.soft_iron, cal.field_strength,
                                 cal.raw_units, cal.field_units,
                                 alignment=AK8963_TO_ACCEL, dip_deg=64.25,
                                 dip_source="estimated")
    np.testing.assert_array_equal(aligned.alignment, AK8963_TO_ACCEL)
    assert aligned.dip_deg == 64.25 and aligned.dip_source == "estimated"
    assert not aligned.alignment.flags.writeable
    # h = R W (m - b): R times the calibration without it, one sample and a batch.
    raw = magcal.read(SAMPLE).raw[:100]
    np.testing.assert_array_equal(aligned.apply(raw), cal.apply(raw) @ AK8963_TO_ACCEL.T)
    np.testing.assert_array_equal(aligned.apply(raw[7]), AK8963_TO_ACCEL @ cal.apply(raw[7]))
    # Version 2 round trips exactly (JSON, file, pickle); it is not equal to cal.
    text = aligned.to_json()
    assert json.loads(text)["format"] == "magcal-calibration/2"
    assert json.loads(text)["dip_source"] == "estimated"
    assert magcal.Calibration.from_json(text) == aligned
    assert aligned != cal
    assert pickle.loads(pickle.dumps(aligned)) == aligned
    aligned.save(tmp_path / "v2.json")
    assert magcal.Calibration.load(tmp_path / "v2.json") == aligned
    assert "alignment=[[0.0, 1.0, 0.0]" in repr(aligned)
    assert "dip_source='estimated'" in repr(aligned)
    header = aligned.to_c_header(date_utc="2026-01-02T03:04:05Z")
    assert ("#define MAGCAL_CAL_ALIGNMENT {{0.0f, 1.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, "
            "{0.0f, 0.0f, -1.0f}}") in header


def test_alignment_is_validated():
    with pytest.raises(ValueError, match="alignment is not a rotation: its determinant"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, alignment=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="alignment is not a rotation: R.T R differs"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, alignment=np.eye(3) * 1.01)
    with pytest.raises(ValueError, match="alignment must be a 3 x 3"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, alignment=np.eye(2))
    with pytest.raises(ValueError, match="dip_deg and dip_source go together"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, dip_deg=60.0)
    with pytest.raises(ValueError, match="expected 'estimated' or 'given'"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, dip_deg=60.0, dip_source="wmm")
    with pytest.raises(ValueError, match="dip must be"):
        magcal.Calibration([0, 0, 0], np.eye(3), 1.0, dip_deg=95.0, dip_source="given")
    given = magcal.Calibration([0, 0, 0], np.eye(3), 1.0, dip_deg=-30.0, dip_source="given")
    assert given.alignment is None and given.dip_source == "given"


def test_version_1_with_alignment_is_refused(fit):
    data = json.loads(fit.calibration.to_json())
    data["alignment"] = AK8963_TO_ACCEL.tolist()
    with pytest.raises(ValueError, match="'alignment' needs format 'magcal-calibration/2'"):
        magcal.Calibration.from_json(json.dumps(data))
    data["format"] = "magcal-calibration/2"
    assert magcal.Calibration.from_json(json.dumps(data)).alignment is not None
