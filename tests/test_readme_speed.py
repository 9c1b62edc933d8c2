"""README.md's Speed section is the rendering of the committed benchmark files (``benchmarks/speed_section.py``):
every figure in it is read from ``benchmarks/results/*.json`` (with their machine and commit), ``bench_echo.json`` or
``bench_warp_cpu.json``, and an edited figure fails here."""

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import speed_section  # noqa: E402


def test_the_speed_section_is_its_files():
    text = (ROOT / "README.md").read_text()
    assert speed_section.current(text) == speed_section.render(), (
        "README.md's speed section differs from benchmarks/results/*.json: run `python benchmarks/speed_section.py "
        "--write` after `make bench`, never edit its figures by hand")


def test_an_edited_figure_is_caught():
    section = speed_section.render()
    digits = [m.start() for m in re.finditer(r"\d", section.split("\n", 2)[2])]
    assert digits
    at = len(section.split("\n", 2)[0]) + len(section.split("\n", 2)[1]) + 2 + digits[len(digits) // 2]
    edited = section[:at] + str((int(section[at]) + 1) % 10) + section[at + 1:]
    text = speed_section.replace((ROOT / "README.md").read_text(), edited)
    assert speed_section.current(text) != speed_section.render()


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "benchmarks" / "results").glob("*.json")))
def test_every_result_names_its_machine_and_commit(name):
    meta = json.loads((ROOT / "benchmarks" / "results" / f"{name}.json").read_text())["meta"]
    assert meta["cpu"] and meta["cores"] >= 1 and re.fullmatch(r"[0-9a-f]{40}(\+modified)?", meta["commit"]), meta


def test_a_readme_without_the_markers_is_refused():
    with pytest.raises(ValueError, match="no speed section markers"):
        speed_section.replace("# a README\n", "x")
