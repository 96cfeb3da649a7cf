"""Packaging: every package is listed in pyproject.toml, and an installed (non-editable)
hapticbed carries its MJCF models and finds them (issue 2, item 1)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

from _cli_helpers import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]


def _source_packages() -> set[str]:
    """Every folder under hapticbed/ holding Python files, as a dotted package name."""
    found = set()
    for py in (ROOT / "hapticbed").rglob("*.py"):
        if "__pycache__" not in py.parts:
            found.add(".".join(py.parent.relative_to(ROOT).parts))
    return found


def test_every_package_is_listed():
    listed = set(SETUPTOOLS["packages"])
    missing = _source_packages() - listed
    assert not missing, f"add {sorted(missing)} to [tool.setuptools] packages in pyproject.toml"
    for pkg in listed:  # and nothing listed is stale
        folder = ROOT / SETUPTOOLS.get("package-dir", {}).get(pkg, pkg.replace(".", "/"))
        assert folder.is_dir(), pkg


def test_models_mapped_into_the_package():
    assert SETUPTOOLS["package-dir"]["hapticbed.models"] == "models"
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["hapticbed.models"]
    for f in (ROOT / "models").iterdir():
        if f.is_file():
            assert any(f.match(p) for p in patterns), f"{f.name} would not be in the wheel"


def test_wheel_build_includes_code_and_models(monkeypatch, tmp_path):
    """The files setuptools' build_py (what bdist_wheel packs for a pure package) would put
    into the wheel, computed from pyproject.toml without building one (a real `pip wheel`
    takes ~13 s here)."""
    from setuptools.config.pyprojecttoml import apply_configuration
    from setuptools.dist import Distribution

    monkeypatch.chdir(ROOT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "[tool.setuptools] is beta"
        dist = Distribution({"script_name": "setup.py"})
        apply_configuration(dist, "pyproject.toml")
        cmd = dist.get_command_obj("build_py")
        cmd.build_lib = str(tmp_path)
        cmd.ensure_finalized()
        outputs = {Path(o).relative_to(tmp_path).as_posix() for o in cmd.get_outputs(include_bytecode=False)}
    code = {p.relative_to(ROOT).as_posix() for p in (ROOT / "hapticbed").rglob("*.py")
            if "__pycache__" not in p.parts}
    assert code <= outputs, sorted(code - outputs)
    models = {f"hapticbed/models/{f.name}" for f in (ROOT / "models").glob("*.xml")}
    assert {"hapticbed/models/fivebar.xml", "hapticbed/models/onedof.xml"} <= models <= outputs


def test_installed_layout_finds_packaged_models(tmp_path):
    """A wheel's layout (hapticbed/ with hapticbed/models/*.xml, no source tree) next to a
    decoy top-level `models/` folder as another distribution could install into
    site-packages: the packaged models are found and a device compiles from them."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "hapticbed", site / "hapticbed", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "models", site / "hapticbed" / "models")
    (site / "models").mkdir()  # the decoy: empty, so compiling from it would fail
    code = ("import hapticbed, hapticbed.devices.base as b; from hapticbed import scenario as s; "
            "from hapticbed.loop import Loop; "
            "Loop(s.Scenario.model_validate({'name': 'x', 'device': {'model': 'fivebar'}})); "
            "print(hapticbed.__file__); print(b.models_dir())")
    env = {**os.environ, "PYTHONPATH": str(site)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    pkg_file, models = proc.stdout.splitlines()
    assert Path(pkg_file) == site / "hapticbed" / "__init__.py"  # the copy, not the editable source
    assert Path(models) == site / "hapticbed" / "models"
