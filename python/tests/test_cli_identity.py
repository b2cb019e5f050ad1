"""magcal.fit(magcal.read(path)) gives magcal_fit --format json byte for byte, and a
refusal carries magcal_fit's status and message."""

import warnings

import pytest

import magcal
from conftest import SAMPLE, real_file

# Recordings magcal_fit calibrates (exit 0), by path under ../shared/data/real.
REAL_FITTED = [
    "hmc5883l_sensor_fusion/full-sphere_hmc5883l.csv",
    "qmc5883l_gy273/filtered_raw_data.csv",
    "qmc5883l_gy273/noisy_raw_data.csv",
    "hmc5843_magcal/mag.txt",
    "counts_ellipsoid_fit_python/mag_out.txt",
    "broad_trial21/21_undisturbed_fast_combined_mag.csv",
    # Partial coverage, accepted for its predicted heading error (real_data_test checks
    # it against the same sensor's full-sphere fit).
    "hmc5883l_sensor_fusion/roll-and-tilt-at-45-90_hmc5883l.csv",
]
# Recordings it refuses (exit 2): single-axis sweeps.
REAL_REFUSED = [
    "hmc5883l_sensor_fusion/pan-along-z-pointing-up_hmc5883l.csv",
    "hmc5883l_sensor_fusion/rotate-ccw-around-x-pointing-forward_hmc5883l.csv",
]

# The same options as command-line flags and as keywords.
OPTION_SETS = [
    ([], {}, {}),
    (["--model", "auto"], {}, {"model": "auto"}),
    (["--loss", "cauchy", "--field", "48.5uT"], {},
     {"loss": "cauchy", "field": 48.5, "field_units": "uT"}),
    (["--max-samples", "2000", "--max-heading-error", "0.5"], {"max_samples": 2000},
     {"max_heading_error": 0.5}),
    (["--model", "diagonal", "--loss", "none", "--strict", "--max-heading-error", "5"],
     {"strict": True},
     {"model": "diagonal", "loss": "none", "max_heading_error": 5}),
    (["--no-gyro", "--gyro-pair-seconds", "2", "--max-gyro-shift", "4"], {},
     {"use_gyro": False, "gyro_pair_seconds": 2.0, "max_gyro_shift": 4.0}),
]


def expect_same_json(run, path, flags=(), read_options=None, fit_options=None):
    code, stdout, stderr = run(path, "--format", "json", *flags)
    assert code == 0, stderr
    with warnings.catch_warnings():  # max_samples: "kept 2000 of 14326 samples"
        warnings.simplefilter("ignore")
        samples = magcal.read(path, **(read_options or {}))
    fit = magcal.fit(samples, **(fit_options or {}))
    assert fit.ok, fit.message
    assert fit.to_json() == stdout


@pytest.mark.parametrize("flags,read_options,fit_options", OPTION_SETS)
def test_bundled_sample_is_bit_identical(magcal_fit_tool, flags, read_options, fit_options):
    expect_same_json(magcal_fit_tool, SAMPLE, flags, read_options, fit_options)


@pytest.mark.parametrize("relative", REAL_FITTED)
def test_real_recordings_are_bit_identical(magcal_fit_tool, relative):
    expect_same_json(magcal_fit_tool, real_file(relative))


def test_real_recording_with_options_is_bit_identical(magcal_fit_tool):
    path = real_file("qmc5883l_gy273/noisy_raw_data.csv")
    expect_same_json(magcal_fit_tool, path, ["--model", "auto", "--max-samples", "5000"],
                     {"max_samples": 5000}, {"model": "auto"})


def test_fit_of_the_array_matches_the_fit_of_the_samples():
    samples = magcal.read(SAMPLE)
    from_samples = magcal.fit(samples)
    from_array = magcal.fit(samples.raw.copy())
    assert from_array.calibration.offset.tolist() == from_samples.calibration.offset.tolist()
    assert (from_array.covariance == from_samples.covariance).all()
    assert from_array.message == from_samples.message


@pytest.mark.parametrize("relative", REAL_REFUSED)
def test_refusals_carry_the_status_and_message(magcal_fit_tool, relative):
    path = real_file(relative)
    code, stdout, stderr = magcal_fit_tool(path)
    assert code == 2 and stdout == ""
    fit = magcal.fit(magcal.read(path))
    assert not fit.ok
    assert fit.calibration is None
    assert f"cannot calibrate ({fit.status}): {fit.message}\n" in stderr


def test_refusal_of_too_few_samples(magcal_fit_tool, tmp_path):
    log = tmp_path / "short.csv"
    log.write_text("mx,my,mz\n" + "".join(f"{i},{2 * i},{i % 3}\n" for i in range(5)))
    code, _, stderr = magcal_fit_tool(log)
    fit = magcal.fit(magcal.read(log))
    assert code == 2
    assert fit.status == magcal.FitStatus.TOO_FEW_SAMPLES
    assert f"cannot calibrate ({fit.status}): {fit.message}\n" in stderr
    with pytest.raises(ValueError, match="refused"):
        fit.to_json()
