"""magcal.simulate(): magcal_sim's scenarios, with the truth."""

import numpy as np
import pytest

import magcal
from conftest import SAMPLE


def test_the_defaults_draw_the_bundled_sample():
    # magcal_sim -o sample.csv, with its two decimals, is the bundled sample.
    sim = magcal.simulate()
    text = "MagX,MagY,MagZ\n" + "".join("%.2f,%.2f,%.2f\n" % tuple(row) for row in sim.raw)
    assert text == SAMPLE.read_text()
    assert sim.truth == magcal.thesis_truth()


def test_the_truth_is_recovered():
    truth = magcal.make_distortion(offset=[10, -20, 30], semi_axes=[1.1, 0.9, 1.0],
                                   rotation_deg=[10, 0, 5], field_strength=50)
    sim = magcal.simulate(samples=5000, trajectory="tumble", truth=truth, seed=3)
    assert sim.truth == truth and truth.raw_units == "uT"
    assert sim.raw.shape == sim.directions.shape == (5000, 3)
    assert sim.orientations.shape == (5000, 4) and sim.time_s.shape == (5000,)
    np.testing.assert_allclose(np.linalg.norm(sim.directions, axis=1), 1, atol=1e-12)
    fit = magcal.fit(sim.raw, field=50)
    # 0.3 uT noise on 5000 samples of a 50 uT field: the offset is known to ~0.01 uT.
    np.testing.assert_allclose(fit.calibration.offset, truth.offset, atol=0.05)
    np.testing.assert_allclose(fit.calibration.soft_iron, truth.soft_iron, atol=2e-3)


@pytest.mark.parametrize(
    "keywords,pattern",
    [
        ({"samples": 0}, r"^samples must be in \[1"),
        ({"trajectory": "loop"}, r"^trajectory: unknown trajectory 'loop'"),
        ({"noise_sigma": -1}, r"^noise_sigma must be in"),
        ({"outlier_fraction": 2}, r"^outlier_fraction must be in"),
        ({"inclination_deg": 100}, r"^inclination_deg must be in"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(keywords, pattern):
    with pytest.raises(ValueError, match=pattern):
        magcal.simulate(**keywords)


def rotate(quaternions, vectors, inverse=False):
    """Rows of `vectors` turned by the rows of (w, x, y, z) unit `quaternions`."""
    w, q = quaternions[:, :1], quaternions[:, 1:]
    if inverse:
        q = -q
    t = 2 * np.cross(q, vectors)
    return vectors + w * t + np.cross(q, t)


def test_the_scenarios_have_their_truth():
    angle = np.radians(3.0)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    misalignment = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    sim = magcal.simulate(samples=3000, trajectory="smooth-tumble", noise_sigma=0,
                          quantisation=0, gradient_spread=0.02, dwell_fraction=0.5,
                          inertial=True, body_R_mag=misalignment)
    n = len(sim)
    assert sim.field_world.shape == sim.positions_m.shape == sim.accel_mps2.shape == (n, 3)
    assert sim.gyro_radps.shape == (n, 3) and sim.dwell.shape == (n,)
    np.testing.assert_allclose(sim.body_R_mag, misalignment, atol=1e-15)
    # The field's magnitude spreads by the fraction asked for.
    magnitude = np.linalg.norm(sim.field_world, axis=1)
    field = sim.truth.field_strength
    assert abs((magnitude.max() - magnitude.min()) / field - 0.02) < 1e-9
    # h = body_R_mag^T R^T f: the truth's calibrated samples, in the magnetometer's frame.
    h = rotate(sim.orientations, sim.field_world, inverse=True) @ misalignment
    np.testing.assert_allclose(sim.truth.apply(sim.raw), h, atol=1e-9 * field)
    assert sim.dwell.sum() == round(0.5 * n)
    # Default: no inertial columns, the field uniform.
    plain = magcal.simulate(samples=10)
    assert plain.accel_mps2.shape == (0, 3)
    np.testing.assert_array_equal(plain.field_gradient, np.zeros((3, 3)))


def test_magcal_sim_writes_the_inertial_columns_it_simulates(magcal_sim_tool):
    code, out, err = magcal_sim_tool("--trajectory", "level-vehicle", "--inertial",
                                     "--max-tilt", "25", "-n", "500", "--seed", "4")
    assert code == 0, err
    lines = [line for line in out.splitlines() if not line.startswith("#")]
    assert lines[0] == ("t_s,mag_x_uT,mag_y_uT,mag_z_uT,acc_x_mps2,acc_y_mps2,acc_z_mps2,"
                        "gyr_x_radps,gyr_y_radps,gyr_z_radps,outlier")
    table = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    sim = magcal.simulate(samples=500, trajectory="level-vehicle", max_tilt_deg=25, seed=4,
                          inertial=True)
    # Written with 4 decimals (m/s^2) and 5 (rad/s): within half a step.
    np.testing.assert_allclose(table[:, 4:7], sim.accel_mps2, atol=0.5e-4 + 1e-12)
    np.testing.assert_allclose(table[:, 7:10], sim.gyro_radps, atol=0.5e-5 + 1e-12)
    np.testing.assert_allclose(table[:, 1:4], sim.raw, atol=0.5e-4 + 1e-12)


def test_a_magnetometer_delay_holds_the_field_of_a_later_time(magcal_sim_tool):
    # 20 ms at 100 Hz: the magnetometer's sample i is the undelayed log's sample i + 2;
    # the accelerometer and the gyroscope stay at the stamps.
    keywords = dict(samples=1000, trajectory="smooth-tumble", noise_sigma=0,
                    quantisation=0, inertial=True, seed=2)
    plain = magcal.simulate(**keywords)
    delayed = magcal.simulate(mag_delay_s=0.02, **keywords)
    assert plain.mag_delay_s == 0 and delayed.mag_delay_s == 0.02
    np.testing.assert_array_equal(plain.mag_orientations, plain.orientations)
    np.testing.assert_array_equal(delayed.orientations, plain.orientations)
    np.testing.assert_array_equal(delayed.mag_orientations[:-2], plain.orientations[2:])
    np.testing.assert_array_equal(delayed.gyro_radps, plain.gyro_radps)
    np.testing.assert_array_equal(delayed.accel_mps2, plain.accel_mps2)
    np.testing.assert_allclose(delayed.raw[:-2], plain.raw[2:], atol=1e-12)
    # magcal_sim --mag-delay-ms writes the same samples, and the delay as truth.
    code, out, err = magcal_sim_tool("--trajectory", "smooth-tumble", "--mag-delay-ms",
                                     "-10.7", "--style", "full", "-n", "300",
                                     "--seed", "2")
    assert code == 0, err
    assert "# truth mag_delay_s -0.0107\n" in out
    table = np.array([[float(v) for v in line.split(",")]
                      for line in out.splitlines()[1:] if not line.startswith(("#", "t"))])
    sim = magcal.simulate(samples=300, trajectory="smooth-tumble", seed=2,
                          mag_delay_s=-0.0107)
    np.testing.assert_allclose(table[:, 1:4], sim.raw, atol=0.5e-4 + 1e-12)
    code, out, err = magcal_sim_tool("--mag-delay-ms", "5")  # figure-eight
    assert code == 3 and "mag_delay_s needs a motion between the samples" in err


@pytest.mark.parametrize(
    "keywords,pattern",
    [
        ({"dwell_fraction": 1.0}, r"^dwell_fraction must be in \[0, 0.99\]"),
        ({"trajectory": "smooth-tumble", "mag_delay_s": 1.0},
         r"^mag_delay_s must be finite and within \(-1, 1\) s"),
        ({"mag_delay_s": 0.01}, r"^mag_delay_s needs a motion between the samples"),
        ({"gradient_spread": -0.1}, r"^gradient_spread must be in"),
        ({"inertial": True}, r"^inertial: the figure-eight"),
        ({"body_R_mag": 2 * np.eye(3)}, r"^body_R_mag must be a rotation"),
        ({"lever_arm_m": [1, 2]}, r"lever_arm_m"),
        ({"trajectory": "tumble", "gradient_spread": 0.02, "lever_arm_m": [0, 0, 0],
          "wander_m": 0}, r"^gradient_spread needs a moving sensor"),
    ],
)
def test_bad_scenarios_raise_value_error_naming_them(keywords, pattern):
    with pytest.raises(ValueError, match=pattern):
        magcal.simulate(**keywords)
