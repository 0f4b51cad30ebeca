from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
POLYLAPLACE = SHARED / "data" / "polylaplace"


@pytest.fixture
def polylaplace():
    """The benchmark meshes beside the project (skip when ../shared is absent)."""
    if not POLYLAPLACE.is_dir():
        pytest.skip("../shared/data/polylaplace is not available")
    return POLYLAPLACE


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


MODELS = SHARED / "data" / "models"


@pytest.fixture
def models():
    """The real surface models beside the project (skip when ../shared is absent)."""
    if not MODELS.is_dir():
        pytest.skip("../shared/data/models is not available")
    return MODELS
