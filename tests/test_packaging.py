"""One installed name: a wheel holds one top-level package, ``baroinv``, with the checkout's
folders inside it; the checkout and a script beside a clone folder import the same package."""

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"baroinv": "baroinv", "baroreflex": "baroinv.baroreflex",
           "inverse_ocp": "baroinv.inverse_ocp", "neural": "baroinv.neural",
           "comparisons": "baroinv.comparisons"}


def test_every_package_folder_is_installed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = set()
    for folder, name in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed


def test_the_wheel_has_one_top_level_package(tmp_path):
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split("\n")
    src = tmp_path / "src"  # a copy, so that no build folder is left in the checkout
    for f in filter(None, files):
        if (ROOT / f).is_file():
            (src / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / f, src / f)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "--disable-pip-version-check", "-w", str(tmp_path),
                    str(src)], check=True, capture_output=True, cwd=tmp_path)
    (wheel,) = tmp_path.glob("baroinv-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"baroinv"}
    for must in ("baroinv/baroreflex/model/equations.py", "baroinv/inverse_ocp/solve.py",
                 "baroinv/neural/weights/amortized.pt", "baroinv/comparisons/bench/ocp.py",
                 "baroinv/cli/__init__.py"):
        assert must in names, must
    entry = zipfile.ZipFile(wheel).read(
        next(n for n in names if n.endswith("entry_points.txt"))).decode()
    assert "[baroinv.methods]" in entry and "ocp = baroinv.inverse_ocp.method:OCP" in entry


def test_a_script_beside_a_clone_folder_named_baroinv_imports_the_package(tmp_path):
    (tmp_path / "baroinv").symlink_to(ROOT, target_is_directory=True)  # the clone itself
    script = tmp_path / "script.py"
    script.write_text("import baroinv\nprint(baroinv.__file__)\n"
                      "print(callable(baroinv.simulate))\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    file, ok = out.stdout.split()
    assert Path(file).resolve() == ROOT / "baroinv" / "__init__.py" and ok == "True"


def test_the_checkout_runs_as_itself():
    from baroinv.baroreflex.model import equations

    import baroinv

    assert Path(baroinv.__file__).resolve().parent == ROOT / "baroinv"
    assert Path(equations.__file__).resolve().is_relative_to(ROOT / "baroreflex")
