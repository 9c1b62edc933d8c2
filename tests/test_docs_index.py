"""``docs/README.md`` links every page under ``docs/`` (and every link of it resolves)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
INDEX = DOCS / "README.md"


def _links() -> set[Path]:
    targets = re.findall(r"\]\(([^)#]+)\)", INDEX.read_text())
    return {(DOCS / t).resolve() for t in targets}


def test_every_docs_page_is_linked_from_the_index():
    linked = _links()
    pages = {p.resolve() for p in DOCS.rglob("*.md") if p != INDEX}
    missing = sorted(str(p.relative_to(ROOT)) for p in pages if p not in linked)
    assert not missing, f"docs/README.md links none of {missing}"


def test_every_link_of_the_index_exists():
    broken = sorted(str(p) for p in _links() if not p.exists())
    assert not broken, broken
