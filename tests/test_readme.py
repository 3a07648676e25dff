"""README is a front page: at most 15 KB, the two commands on its first screen, and its links resolve."""

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"


def test_readme_is_a_front_page():
    text = README.read_text()
    assert len(text.encode()) <= 15_000
    first_screen = "\n".join(text.splitlines()[:30])
    assert "bash scripts/quickstart.sh" in first_screen and "bash scripts/test.sh" in first_screen


def test_readme_and_results_links_point_at_files_that_exist():
    for page in (README, ROOT / "docs" / "results.md", ROOT / "docs" / "design.md"):
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" not in target:
                assert (page.parent / target).exists(), f"{page.name}: {target}"
