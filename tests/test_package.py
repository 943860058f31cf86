"""The wheel ships what an installed run reads: the models and the LCM types.

Builds the wheel from a copy of the source (so the checkout gets no ``build/``)
and lists it; a fresh-venv install and run is too slow for the suite.
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# What pyproject.toml packages: the beobot_drake tree and the package-dir mappings.
SOURCES = ("pyproject.toml", "beobot_drake", "systems", "diagrams", "models")


def _build_wheel(tmp: Path) -> zipfile.ZipFile:
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(path, src / name)
    out = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
                    "-w", str(out)], check=True, capture_output=True)
    (wheel,) = out.glob("beobot_drake-*.whl")
    return zipfile.ZipFile(wheel)


def test_wheel_holds_the_models_and_the_lcm_types(tmp_path) -> None:
    wheel = _build_wheel(tmp_path)
    names = set(wheel.namelist())
    models = ROOT / "models"
    shipped = [p for p in models.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    missing = [str(p.relative_to(ROOT)) for p in shipped
               if f"beobot_drake/models/{p.relative_to(models).as_posix()}" not in names]
    assert not missing, f"models not in the wheel: {missing}"
    assert "beobot_drake/models/campus/campus.yaml" in names
    assert "beobot_drake/models/beobot2.sdf" in names
    # Every LCM type the hardware station speaks, as its generated Python module.
    for lcm in sorted((ROOT / "lcmtypes").glob("*.lcm")):
        assert f"beobot_drake/hardware/beobot_lcm/{lcm.stem}.py" in names, lcm.name
    assert {"beobot_drake/systems/timed.py", "beobot_drake/diagrams/loop.py",
            "beobot_drake/cli.py"} <= names
    entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    assert "beobot = beobot_drake.cli:main" in wheel.read(entry_points).decode()
