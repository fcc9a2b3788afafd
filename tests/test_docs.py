"""The user documentation names only what exists, and `make bench`'s report runs what it lists."""

import importlib.util
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from baroinv.comparisons.bench import report

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def code_text(markdown: str) -> str:
    """Inline code spans, fenced blocks and indented blocks of a markdown text, one per line."""
    fenced = re.findall(r"```[^\n]*\n(.*?)```", markdown, re.S)
    rest = re.sub(r"```.*?```", "", markdown, flags=re.S)
    indented = [line for line in rest.splitlines() if line.startswith("    ")]
    spans = re.findall(r"`([^`\n]+)`", rest)
    return "\n".join([*fenced, *indented, *spans])


def cli_commands() -> set[str]:
    out = subprocess.run([sys.executable, "-m", "baroinv", "--help"], capture_output=True,
                         text=True, check=True, cwd=ROOT).stdout
    listing = out.split("positional arguments:")[1].split("options:")[0]
    return set(re.findall(r"^ {4}([a-z][a-z-]*)", listing, re.M))


def runnable(module: str) -> bool:
    """``python -m module`` finds something to run: a module, or a package with __main__."""
    try:
        spec = importlib.util.find_spec(module)
    except ModuleNotFoundError:
        return False
    if spec is None:
        return False
    if spec.submodule_search_locations is not None:
        return importlib.util.find_spec(module + ".__main__") is not None
    return True


def test_readme_is_short():
    assert len(README.splitlines()) <= 300


def test_every_module_the_readme_runs_exists():
    modules = set(re.findall(r"python -m (baroinv(?:\.\w+)*)", code_text(README)))
    assert "baroinv.comparisons.bench.report" in modules  # the finder finds something
    assert [m for m in sorted(modules) if not runnable(m)] == []


def test_every_command_the_readme_names_exists():
    named = set(re.findall(r"(?:^|[\s(/])baroinv ([a-z][a-z-]*)", code_text(README), re.M))
    assert {"solve", "ingest", "compare"} <= named
    assert sorted(named - cli_commands()) == []


def test_the_finders_see_a_wrong_name():
    text = "run `baroinv solvee x` or `python -m baroinv.comparisons.bench.nope`"
    assert re.findall(r"(?:^|[\s(/])baroinv ([a-z][a-z-]*)", code_text(text), re.M) == ["solvee"]
    assert not runnable("baroinv.comparisons.bench.nope")


def test_readme_links_the_benchmarks_and_the_measurements():
    assert "docs/benchmarks.md" in README and (ROOT / "docs" / "measurements.md").exists()


@pytest.mark.parametrize("sec", report.SECTIONS, ids=lambda s: s.key)
def test_report_sections_name_existing_scripts_and_options(sec):
    assert runnable(sec.module), sec.module
    if sec.module == "baroinv":
        assert sec.args[0] in cli_commands()
        assert sec.quick is None or sec.quick[0] == sec.args[0]
        return
    assert sec.module.startswith("baroinv.comparisons.bench.")
    script = ROOT / "comparisons" / "bench" / (sec.module.rsplit(".", 1)[1] + ".py")
    source = script.read_text(encoding="utf-8")
    for option in {a for a in sec.args + (sec.quick or ()) if a.startswith("--")}:
        assert f'"{option}"' in source, f"{sec.key}: {script.name} has no {option}"


def test_report_keys_are_unique():
    keys = [s.key for s in report.SECTIONS]
    assert len(keys) == len(set(keys))


def test_report_writes_every_section_and_reports_a_failure(tmp_path, monkeypatch):
    ok = report.Section("ok", "A working script", "platform", ("--terse",), ("--terse",),
                        "none", "Prints the platform.", limit_s=60)
    bad = report.Section("bad", "A missing script", "baroinv.comparisons.bench.no_such_script",
                         ("--n", "1"), ("--n", "1"), "none", "Fails.", limit_s=60)
    monkeypatch.setattr(report, "SECTIONS", (bad, ok))
    out = tmp_path / "bench.md"
    assert report.main(["--out", str(out)]) == 1
    text = out.read_text(encoding="utf-8")
    assert "## A missing script" in text and "FAILED: exit 1" in text
    assert "No module named" in text  # the failure's stderr tail
    assert "## A working script" in text and "- status: ok" in text
    assert "python -m platform --terse" in text and "git commit:" in text
    assert not list(tmp_path.glob(".*.part"))


def test_quick_report_leaves_out_sections_without_a_quick_configuration(tmp_path, monkeypatch):
    ok = report.Section("ok", "A working script", "platform", (), ("--terse",), "none", "-")
    full_only = report.Section("full", "A long script", "platform", (), None, "none", "-")
    monkeypatch.setattr(report, "SECTIONS", (ok, full_only))
    out = tmp_path / "bench.md"
    assert report.main(["--quick", "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "## A working script" in text and "A long script" not in text
    assert "Quick run" in text


def test_report_kills_a_section_at_its_time_limit(tmp_path, monkeypatch):
    slow = report.Section("slow", "A slow script", "timeit",
                          ("-n", "1", "import time; time.sleep(60)"), (), "none", "Sleeps.",
                          limit_s=2)
    monkeypatch.setattr(report, "SECTIONS", (slow,))
    out = tmp_path / "bench.md"
    t0 = time.perf_counter()
    assert report.main(["--out", str(out)]) == 1
    assert time.perf_counter() - t0 < 30
    assert "FAILED: time limit" in out.read_text(encoding="utf-8")
