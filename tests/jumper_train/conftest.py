import os
import sys
import pathlib

import pytest
import torch

_ROOT = pathlib.Path(__file__).resolve().parents[2]
for sub in ("jumper_train", "jumper_sim", "jumper_policy"):
    p = str(_ROOT / sub)
    if p not in sys.path:
        sys.path.insert(0, p)

torch.set_num_threads(1)
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture
def repo_root() -> pathlib.Path:
    return _ROOT
