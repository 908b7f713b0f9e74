# Shared fixtures of the Python package's tests (run by ctest: see
# tests/python/CMakeLists.txt for the environment it sets).
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("NAVSAFE_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
BINARY_DIR = pathlib.Path(os.environ.get("NAVSAFE_BINARY_DIR", SOURCE_DIR / "build"))


@pytest.fixture
def source_dir():
    return SOURCE_DIR


@pytest.fixture
def binary_dir():
    return BINARY_DIR
