"""An FMU file is hashed once while it stays the same file, and its modelDescription parsed once per
content: a study's worker describes its three FMUs for every run without reading them again."""
from __future__ import annotations

import hashlib
import os
import shutil

import pytest

from orchestration.master import System, fmu_files
from tiny_fmus import build_tiny_fmus


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_files"))


@pytest.fixture
def counted(monkeypatch):
    """How often the files were hashed and their modelDescriptions parsed, from now on."""
    calls = {"hashed": 0, "parsed": 0}
    monkeypatch.setattr(fmu_files, "_digests", {})
    monkeypatch.setattr(fmu_files, "_descriptions", {})

    def count(name, function):
        def counting(*args, **kwargs):
            calls[name] += 1
            return function(*args, **kwargs)
        return counting

    monkeypatch.setattr(fmu_files.hashlib, "file_digest", count("hashed", hashlib.file_digest))
    monkeypatch.setattr(fmu_files, "read_model_description", count("parsed", fmu_files.read_model_description))
    return calls


def test_a_file_is_hashed_once_and_its_model_description_parsed_once_per_content(fmus, tmp_path, counted):
    for _ in range(3):
        system = System()
        system.add_instance("gain", fmus["gain"])
        system.add_instance("other", fmus["gain"])
    assert counted == {"hashed": 1, "parsed": 1}
    copy = shutil.copy(fmus["gain"], tmp_path / "copy.fmu")
    assert System().add_instance("gain", copy).model_description is system.component("gain").model_description
    assert counted == {"hashed": 2, "parsed": 1}  # another file, the same bytes


def test_a_changed_file_is_hashed_and_parsed_again(fmus, tmp_path, counted):
    path = tmp_path / "changing.fmu"
    shutil.copy(fmus["gain"], path)
    first = fmu_files.model_description(path)
    shutil.copy(fmus["source"], path)
    os.utime(path, ns=(0, os.stat(path).st_mtime_ns + 1))
    assert fmu_files.model_description(path).modelName != first.modelName
    assert counted == {"hashed": 2, "parsed": 2}
    assert fmu_files.file_digest(path) == hashlib.sha256(path.read_bytes()).hexdigest()


def test_an_extracted_folder_is_read_each_time(fmus, tmp_path, counted):
    shutil.unpack_archive(fmus["gain"], tmp_path / "gain", format="zip")
    fmu_files.model_description(tmp_path / "gain")
    fmu_files.model_description(tmp_path / "gain")
    assert counted == {"hashed": 0, "parsed": 2}
