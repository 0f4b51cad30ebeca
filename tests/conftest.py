from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
POLYLAPLACE = SHARED / "data" / "polylaplace"


def _shared(path: Path) -> Path:
    """A folder of ../shared beside the project; the test is skipped when it is absent."""
    if not path.is_dir():
        pytest.skip(f"../shared/{path.relative_to(SHARED)} is not available")
    return path


@pytest.fixture
def polylaplace():
    """The benchmark meshes beside the project (skip when ../shared is absent)."""
    return _shared(POLYLAPLACE)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


MODELS = SHARED / "data" / "models"


@pytest.fixture
def models():
    """The real surface models beside the project (skip when ../shared is absent)."""
    return _shared(MODELS)
