"""The published results pages quote only stored numbers: each table in ``docs/results`` against the files it was
made from (the page's JSON record and the releases' evaluation files)."""

import json
from pathlib import Path

from test_reproduce import check_paper001_table2, check_paper002_page

ROOT = Path(__file__).resolve().parents[1]
DOCS, POLICIES = ROOT / "docs" / "results", ROOT / "experiments" / "policies"


def test_paper002_page_matches_its_record_and_the_released_evaluations():
    check_paper002_page((DOCS / "paper002.md").read_text(), json.loads((DOCS / "paper002.json").read_text()),
                        POLICIES)


def test_paper001_table2_matches_its_record_and_the_releases():
    data = json.loads((DOCS / "paper001_table2.json").read_text())
    releases = {p.name: json.loads(next(p.glob("table2_*.json")).read_text())
                for p in POLICIES.iterdir() if p.name.startswith("paper001-ddpg-") and "-fast-" not in p.name}
    assert len(releases) == 12
    check_paper001_table2((DOCS / "paper001.md").read_text(), data, releases)
