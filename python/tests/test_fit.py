"""magcal.fit(): options as keywords with magcal_fit's defaults, refusals as Fits, bad
arguments as ValueError naming the keyword, and fits in parallel threads."""

import concurrent.futures
import io
import json
import threading
import time

import numpy as np
import pytest

import magcal
from conftest import SAMPLE


@pytest.fixture(scope="module")
def samples():
    return magcal.read(SAMPLE)


def test_the_summary_figures(samples):
    fit = magcal.fit(samples)
    assert fit.ok and fit.status == magcal.FitStatus.OK and str(fit.status) == "ok"
    assert fit.model == "symmetric"
    assert fit.samples_used == 14326
    assert fit.rms_after < fit.rms_before
    assert 0 < fit.predicted_heading_error_deg < 1
    assert fit.covariance.shape == (9, 9)
    np.testing.assert_array_equal(fit.covariance, fit.covariance.T)
    assert magcal.Fit.covariance_parameters[3] == "W_xx"
    assert 0.5 < fit.coverage.fraction <= 1 and fit.coverage.cells == 100
    assert fit.coverage.counts.sum() == 14326
    assert fit.outliers.dtype == np.int64
    assert fit.samples is samples
    assert "status: ok" in str(fit)


def test_outliers_are_row_indices():
    sim = magcal.simulate(samples=5000, trajectory="tumble", outlier_fraction=0.02, seed=4)
    fit = magcal.fit(sim.raw)
    assert fit.ok
    flagged = set(fit.outliers.tolist())
    truth = set(np.flatnonzero(sim.outlier).tolist())
    assert len(flagged) > 0
    assert len(flagged & truth) >= 0.9 * len(flagged)


def test_a_refusal_is_a_fit_not_an_exception():
    # A 60 degree cap covers a small part of the sphere.
    sim = magcal.simulate(samples=3000, trajectory="cap", cap_half_angle_deg=40, seed=2)
    fit = magcal.fit(sim.raw)
    assert not fit.ok
    assert fit.status in (magcal.FitStatus.ILL_CONDITIONED,
                          magcal.FitStatus.HEADING_ERROR_TOO_LARGE)
    assert fit.calibration is None
    assert fit.message
    with pytest.raises(ValueError, match="refused"):
        fit.to_c_header()


def test_too_few_samples():
    fit = magcal.fit(np.zeros((0, 3)))
    assert fit.status == magcal.FitStatus.TOO_FEW_SAMPLES
    assert fit.message.startswith("only 0 samples")


@pytest.mark.parametrize(
    "keywords,pattern",
    [
        ({"model": "ellipse"}, r"^model: unknown model 'ellipse'"),
        ({"loss": "l1"}, r"^loss: unknown loss 'l1'"),
        ({"max_heading_error": -1.0}, r"^max_heading_error must be a positive"),
        ({"max_heading_error": float("nan")}, r"^max_heading_error must be"),
        ({"field": 0.0}, r"^field must be a positive number"),
        ({"field_units": "uT"}, r"^field_units: given without field"),
        ({"min_samples": 3}, r"^min_samples must be at least 10"),
        ({"min_coverage": 2.0}, r"^min_coverage must be a fraction"),
        ({"max_iterations": 0}, r"^max_iterations must be at least 1"),
        ({"loss_scale": float("inf")}, r"^loss_scale must be finite"),
        ({"gyro_pair_seconds": 0.0}, r"^gyro_pair_seconds must be a positive"),
        ({"gyro_pair_seconds": float("nan")}, r"^gyro_pair_seconds must be a positive"),
        ({"max_gyro_shift": -1.0}, r"^max_gyro_shift must be positive"),
    ],
)
def test_bad_arguments_raise_value_error_naming_the_keyword(samples, keywords, pattern):
    with pytest.raises(ValueError, match=pattern):
        magcal.fit(samples, **keywords)


def test_the_json_has_the_gyroscope_section():
    # A log with a gyroscope and a time column; the gyroscope-aided fit is attempted
    # unless use_gyro=False, and the JSON's fit.gyroscope says so, as magcal_fit's does.
    sim = magcal.simulate(samples=3000, trajectory="tumble", inertial=True, seed=3)
    lines = ["t_s,mx,my,mz,gyr_x_radps,gyr_y_radps,gyr_z_radps"]
    for t, m, w in zip(sim.time_s, sim.raw, sim.gyro_radps):
        lines.append(",".join(f"{v:.6f}" for v in (t, *m, *w)))
    samples = magcal.read(io.StringIO("\n".join(lines) + "\n"))
    assert samples.gyro is not None and samples.time_s is not None
    off = magcal.fit(samples, use_gyro=False)
    assert off.ok, off.message
    gyroscope = json.loads(off.to_json())["fit"]["gyroscope"]
    assert gyroscope["attempted"] is False and gyroscope["used"] is False
    assert len(gyroscope["bias_radps"]) == 3
    assert set(gyroscope) == {"attempted", "used", "status", "reason", "pairs", "delay_ms",
                              "delay_sigma_ms", "bias_radps", "pair_residual_percent",
                              "shift_deg", "shift_limit_deg"}
    on = magcal.fit(samples, gyro_pair_seconds=0.5, max_gyro_shift=5.0)
    assert "gyroscope" in json.loads(on.to_json())["fit"]
    # The Fit's brief report has the gyroscope-aided fit's line exactly when attempted.
    attempted = json.loads(on.to_json())["fit"]["gyroscope"]["attempted"]
    assert ("gyroscope-aided fit:" in str(on)) == attempted
    assert "gyroscope-aided fit:" not in str(off)


def test_options_are_keyword_only(samples):
    with pytest.raises(TypeError):
        magcal.fit(samples, "auto")  # pylint: disable=too-many-function-args


def test_units_follow_the_input_and_the_field(samples):
    assert magcal.fit(samples).calibration.raw_units == ""  # MagX,MagY,MagZ: unknown
    fit = magcal.fit(samples.raw, raw_units="uT", field=48.5, field_units="uT")
    assert (fit.calibration.raw_units, fit.calibration.field_units) == ("uT", "uT")
    assert fit.calibration.field_strength == 48.5
    assert magcal.fit(samples.raw, raw_units="counts").calibration.field_units == "counts"


def test_help_reads_like_the_command_line_help():
    doc = magcal.fit.__doc__
    for keyword in ["samples", "model", "loss", "field", "max_heading_error",
                    "min_coverage", "refine"]:
        assert f"\n{keyword} " in doc or f"{keyword}:" in doc, keyword
    assert "max_heading_error: float = 2.0" in doc  # the default, from FitOptions
    for name in ["read", "simulate", "Calibration", "Fit", "Samples", "ReadReport"]:
        assert getattr(magcal, name).__doc__, name


def test_parallel_threads_give_the_serial_answers():
    logs = [magcal.simulate(samples=4000, trajectory="tumble", seed=seed).raw
            for seed in range(6)]
    serial = [magcal.fit(raw).to_json() for raw in logs]
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(lambda raw: magcal.fit(raw).to_json(), logs * 2))
    assert parallel == serial * 2


def test_the_gil_is_released_during_a_fit():
    # While one thread fits, another runs Python code. With the GIL held for the whole
    # fit, no tick could fall between the fit's start and its end.
    raw = magcal.simulate(samples=200_000, trajectory="tumble", seed=5).raw
    done = threading.Event()
    ticks = []

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0)

    counter = threading.Thread(target=count)
    counter.start()
    while not ticks:
        time.sleep(0.001)
    start = time.perf_counter()
    fit = magcal.fit(raw)
    end = time.perf_counter()
    done.set()
    counter.join()
    assert fit.ok
    during = sum(start < t < end for t in ticks)
    assert during > 100, f"{during} ticks in {end - start:.3f} s of fitting"


def test_no_solver_lines_on_stderr(capfd):
    # Ten samples within 2 degrees of +Z: with the sphere model and the Cauchy loss,
    # Ceres meets steps it cannot factorise and warns through glog
    # (tests/solver_logging_test.cc); the module keeps that off stderr during its fits.
    samples = np.array([
        [-0.202553033, -0.597729194, 50.001117], [-0.174683907, -0.00952432519, 50.0660716],
        [0.85694413, -0.313260255, 50.2044686], [0.184028085, -0.928566552, 49.795693],
        [0.119917804, -0.838734293, 50.0648118], [-0.98061428, 1.68164491, 50.1985565],
        [1.30175713, 1.10290506, 50.0034217], [-1.51255283, -0.547465229, 50.0250683],
        [-0.260231932, 0.663134985, 50.1586977], [-4.40758265, -2.25985509, 49.6754916]])
    result = magcal.fit(samples, model="sphere", loss="cauchy")
    assert not result.ok
    err = capfd.readouterr().err
    assert "Linear solver failure" not in err and "InitGoogleLogging" not in err, err
