import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
KEYPOINTS = REPO / "data" / "real" / "pose2sim_demo" / "keypoints"


@pytest.fixture(scope="session")
def cli():
    """The command-line binary the same results are compared with (built by scripts/setup.sh)."""
    b = os.environ.get("VIEWSYNC_BIN") or str(REPO / "target" / "release" / "viewsync")
    if not os.path.exists(b):
        b = shutil.which("viewsync")
    assert b and os.path.exists(b), "the viewsync binary is needed: run scripts/setup.sh (cargo build --release -p viewsync)"
    return b


@pytest.fixture(scope="session")
def cams():
    return [KEYPOINTS / f"cam0{k}.csv" for k in range(1, 5)]
