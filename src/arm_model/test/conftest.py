from pathlib import Path

import pytest

MODELS = Path(__file__).resolve().parents[1] / "arm_model" / "models"


@pytest.fixture(scope="session")
def models_dir():
    return MODELS


@pytest.fixture(scope="session")
def planar_text():
    return (MODELS / "planar_manipulator.graph").read_text()


@pytest.fixture(scope="session")
def bio_text():
    return (MODELS / "bio_arm.graph").read_text()
