import importlib
import sys

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels


def compile_shipped(name):
    """(MjModel, warnings MuJoCo raised while compiling) for the shipped model `name`."""
    warnings = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        m = mujoco.MjModel.from_xml_path(str(mjmodels.path(name)))
    finally:
        mujoco.set_mju_user_warning(previous)
    return m, warnings


@pytest.fixture
def wrist_xml(tmp_path):
    """A copy of the shipped wrist MJCF in a temporary folder, for tests that edit it."""
    path = tmp_path / "wrist.xml"
    path.write_text(mjmodels.path("wrist").read_text())
    return path


@pytest.fixture
def model_package(tmp_path, monkeypatch):
    """An importable package `fake_models` (a folder put on sys.path) holding models/slider.xml, a
    copy of the shipped slider: a model named `fake_models:models/slider.xml`. Returns that file."""
    folder = tmp_path / "site" / "fake_models"
    (folder / "models").mkdir(parents=True)
    (folder / "__init__.py").write_text("")
    model = folder / "models" / "slider.xml"
    model.write_text(mjmodels.path("slider").read_text())
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    importlib.invalidate_caches()
    yield model
    sys.modules.pop("fake_models", None)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
