"""Shared fixtures: the paper's plant and a stand-in SPD design until synthesis is used."""

import numpy as np
import pytest

import nlhinf

Q_D = np.array(nlhinf.PAPER_Q_DESIRED)


def spd_matrix(seed: int, size: int = 6, scale: float = 1.0) -> np.ndarray:
    """A random symmetric positive definite matrix (well conditioned)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(size, size))
    return scale * (A @ A.T / size + np.eye(size))


@pytest.fixture
def plant():
    return nlhinf.PlantParams()


@pytest.fixture
def spd_pair():
    return spd_matrix(1, scale=3.0), spd_matrix(2, scale=2.0)
