"""Eccentric unwind roll (e_u > 0) on Case 4: the tension ripple has the roll's rotation frequency."""

import numpy as np
import pytest

from webtension_cosim.scenarios import ECCENTRIC
from webtension_cosim.simulation import simulate, window


@pytest.fixture(scope="module")
def runs(fmus):
    return simulate(ECCENTRIC, *fmus), simulate(ECCENTRIC.with_(plant=()), *fmus)


def test_ripple_frequency_is_rotation_frequency(runs):
    ecc, round_roll = runs
    a, b = window(ecc, 7.5, 10.0), window(round_roll, 7.5, 10.0)
    ripple = a["plant.tension"] - b["plant.tension"]  # the eccentricity's contribution alone
    ripple = ripple - ripple.mean()
    dt = a["time"][1] - a["time"][0]
    spectrum = np.abs(np.fft.rfft(ripple * np.hanning(len(ripple))))
    freqs = np.fft.rfftfreq(len(ripple), dt)
    peak = freqs[np.argmax(spectrum[1:]) + 1]
    rotation = np.mean(a["plant.omega_u"]) / (2 * np.pi)
    resolution = 1.0 / (a["time"][-1] - a["time"][0])
    assert abs(peak - rotation) <= resolution, (peak, rotation)
    # and the ripple is locked to the roll angle: one period per revolution
    theta = a["plant.theta_u"]
    basis = np.column_stack([np.sin(theta), np.cos(theta), np.ones_like(theta)])
    coef, *_ = np.linalg.lstsq(basis, ripple, rcond=None)
    explained = 1 - np.var(ripple - basis @ coef) / np.var(ripple)
    assert explained >= 0.9, explained


def test_ripple_is_visible(runs):
    ecc, round_roll = runs
    a, b = window(ecc, 7.5, 10.0), window(round_roll, 7.5, 10.0)
    ripple = a["plant.tension"] - b["plant.tension"]
    assert np.ptp(ripple) > 0.01  # N: the disturbance shows in the tension
    # before the rolls move there is no ripple (the roll angle stays put)
    rest_a = window(ecc, 0.0, 1.9)
    assert np.max(np.abs(rest_a["plant.theta_u"])) < 1e-6
