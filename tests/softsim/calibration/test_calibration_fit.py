"""Calibration fits (softsim.calibration.fit): known parameters recovered from synthetic marker
measurements made by the simulator with sensor noise, honest uncertainties, and the Jacobian of the
whole residual checked against finite differences."""
import numpy as np
import pytest

from softsim.calibration.fit import _residuals, calibrate, synthesize
from softsim.calibration.model import MarkerModel
from softsim.calibration.parameters import parse_parameter
from softsim.apps.inchworm.calibration_setup import inchworm_setup
from softsim.calibration.setups import finger_setup


@pytest.fixture
def finger():
    return finger_setup()


def fit(setup, specs, initial, noise_mm, seed=0, **kw):
    params = [parse_parameter(s, setup.region_groups) for s in specs]
    truth = np.array([p.value(setup.scene.body) for p in params])
    data = synthesize(setup, params, truth, noise_mm=noise_mm, seed=seed, **kw)
    return calibrate(setup, data, params, initial=initial, truth=truth), truth


def test_residual_jacobian_matches_finite_differences(finger):
    """The analytic ∂r/∂θ (E and ν, through the sensitivities, the markers and the log/logit
    coordinates) against central differences of the full residual."""
    params = [parse_parameter(s, finger.region_groups) for s in ("finger.E", "finger.nu")]
    truth = [p.value(finger.scene.body) for p in params]
    data = synthesize(finger, params, truth, actuations=[(0.2,), (0.5,)])
    model = MarkerModel(finger, params, data.markers, [data.actuation_settings(i) for i in range(2)])
    values = np.array([500e3, 0.43])
    model.scene.solve_static()
    _, J = _residuals(model, data, values)
    for k, p in enumerate(params):
        theta = np.array([q.to_theta(v) for q, v in zip(params, values)])
        h = 1e-5
        rows = []
        for s in (+1, -1):
            t = theta.copy()
            t[k] += s * h
            rows.append(_residuals(model, data, [q.from_theta(x) for q, x in zip(params, t)], jacobian=False)[0])
        fd = (rows[0] - rows[1]) / (2 * h)
        assert np.abs(fd).max() > 1e-3, p.name                      # mm per unit θ: a real signal
        assert np.abs(J[:, k] - fd).max() <= 1e-4 * np.abs(fd).max(), p.name


def test_finger_modulus_without_noise_is_recovered_to_round_off(finger):
    result, truth = fit(finger, ["finger.E"], [400e3], 0.0)
    assert result.converged and result.iterations <= 8
    assert abs(result.values[0] / truth[0] - 1) < 1e-6
    assert result.rms_mm < 1e-4


def test_finger_modulus_at_0p1_mm_noise_within_one_percent_and_covered(finger):
    result, truth = fit(finger, ["finger.E"], [400e3], 0.1, seed=3)
    assert abs(result.values[0] / truth[0] - 1) < 0.01
    lo, hi = result.interval95[0]
    assert lo < truth[0] < hi and lo < result.values[0] < hi
    assert 0.08 < result.sigma_mm < 0.12                              # the noise estimate is the noise
    assert set(result.per_marker_rms_mm) == set(finger.markers)
    d = result.to_dict()
    assert d["parameters"][0]["name"] == "finger.E" and abs(d["parameters"][0]["error_percent"]) < 1


def test_stroke_only_data_cannot_fix_the_modulus_and_say_so(finger):
    """With the cable pulled by strokes and no gravity, the equilibrium does not depend on E: the
    fit must say the modulus is not identifiable rather than report a confident value."""
    param = parse_parameter("finger.E", finger.region_groups)
    stroke = synthesize(finger, [param], [600e3], actuations=[(5.0,), (10.0,)],
                        actuation_columns=["cable.shortening_mm"])
    result = calibrate(finger, stroke, [param], initial=[400e3])
    assert not result.identifiable
    assert not np.isfinite(result.std[0])
    assert "NOT identifiable" in result.table()


def test_inchworm_two_moduli_on_a_small_mesh_within_one_percent():
    setup = inchworm_setup(target_tets=600)
    result, truth = fit(setup, ["grid.E", "ends.E"], [400e3, 300e3], 0.1, seed=1)
    err = np.abs(result.values / truth - 1)
    assert np.all(err < 0.01), err
    assert np.all(err < 3 * result.std / result.values)              # and consistent with its own uncertainty
    assert np.all((result.interval95[:, 0] < truth) & (truth < result.interval95[:, 1]))


def _coverage(setup, specs, initial, seeds):
    params = [parse_parameter(s, setup.region_groups) for s in specs]
    truth = np.array([p.value(setup.scene.body) for p in params])
    covered, z = [], []
    for seed in seeds:
        data = synthesize(setup, params, truth, noise_mm=0.5, seed=seed)
        r = calibrate(setup, data, params, initial=initial, truth=truth)
        covered.append((r.interval95[:, 0] <= truth) & (truth <= r.interval95[:, 1]))
        z.append((r.values - truth) / r.std)
    return np.array(covered), np.array(z)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["inchworm", "finger"])
def test_uncertainty_at_0p5_mm_noise_covers_the_truth(name):
    """Over 10 noise seeds at 0.5 mm, the 95 % intervals cover the truth (at least 8 of 10 per
    parameter: 8 or more happen with probability 0.99 for an honest interval) and the errors in
    units of the reported standard deviation have a spread near 1."""
    setup = inchworm_setup() if name == "inchworm" else finger_setup()
    specs = setup.default_parameters
    initial = [400e3, 300e3] if name == "inchworm" else [400e3]
    covered, z = _coverage(setup, specs, initial, range(10))
    assert np.all(covered.sum(axis=0) >= 8), covered
    assert 0.4 < np.sqrt(np.mean(z ** 2)) < 1.6, z


@pytest.mark.slow
def test_inchworm_default_mesh_within_one_percent_at_0p1_mm_over_seeds():
    setup = inchworm_setup()
    for seed in range(4):
        result, truth = fit(setup, ["grid.E", "ends.E"], [400e3, 300e3], 0.1, seed=seed)
        assert np.all(np.abs(result.values / truth - 1) < 0.01), (seed, result.values)
