"""The documentation site (``mkdocs.yml``, ``docs/``): it builds in strict mode, and strict mode fails on what it is
there to catch (a link to a missing page, a missing anchor, a page left out of the nav). The README's links
resolve too. Needs the ``docs`` extra; skipped without it."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SKIP_REASON = 'mkdocs is not installed: pip install ".[docs]" (CI installs it)'


def mkdocs_build(root: Path, site: Path) -> subprocess.CompletedProcess:
    """``mkdocs build --strict`` of the site whose ``mkdocs.yml`` is in ``root``, into ``site``; the API pages read
    ``fpgym`` from ``root`` (the mkdocstrings handler's ``paths: [.]``)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
        "NO_MKDOCS_2_WARNING": "1",
    }
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(root / "mkdocs.yml"), "-d", str(site)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=str(root),
    )


@pytest.fixture(scope="module")
def mkdocs_installed() -> None:
    """Skips the module's site builds without the docs extra."""
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        pytest.importorskip(module, reason=SKIP_REASON)


@pytest.mark.slow
def test_the_site_builds_strictly(mkdocs_installed: None, tmp_path: Path) -> None:
    result = mkdocs_build(REPO, tmp_path / "site")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "WARNING" not in result.stderr
    api = (tmp_path / "site" / "api" / "env" / "index.html").read_text(encoding="utf-8")
    assert "ContactEnv" in api  # the API reference is generated from the docstrings
    assert (tmp_path / "site" / "glossary" / "index.html").is_file()


def copy_site(tmp_path: Path) -> Path:
    """A copy of the site's sources (``mkdocs.yml``, ``docs/``; ``fpgym/`` linked) to break."""
    root = tmp_path / "src"
    root.mkdir()
    shutil.copy(REPO / "mkdocs.yml", root / "mkdocs.yml")
    shutil.copytree(REPO / "docs", root / "docs")
    (root / "fpgym").symlink_to(REPO / "fpgym", target_is_directory=True)
    return root


def replace_once(path: Path, old: str, new: str) -> None:
    """``old`` → ``new`` in ``path``; fails if ``old`` is not there (the breakage would test nothing)."""
    text = path.read_text(encoding="utf-8")
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


BREAKAGES = {
    "missing page": ("docs/glossary.md", "(randomisation.md)", "(randomisations.md)", "randomisations.md"),
    "missing anchor": (
        "docs/glossary.md",
        "(benchmark.md#splits-seeds-statistics)",
        "(benchmark.md#splits-and-seeds)",
        "splits-and-seeds",
    ),
    "page not in the nav": ("mkdocs.yml", "      - Speed: speed.md\n", "", "speed.md"),
}


@pytest.mark.slow
@pytest.mark.parametrize("what", list(BREAKAGES))
def test_a_broken_site_fails_the_strict_build(mkdocs_installed: None, tmp_path: Path, what: str) -> None:
    file, old, new, named = BREAKAGES[what]
    root = copy_site(tmp_path)
    replace_once(root / file, old, new)
    result = mkdocs_build(root, tmp_path / "site")
    assert result.returncode != 0, f"strict build passed with a {what}"
    assert named in result.stderr, result.stderr[-3000:]


def anchors(page: Path) -> set[str]:
    """The anchors of a Markdown page as the site renders them: heading slugs and explicit ``id``s."""
    from markdown.extensions.toc import slugify

    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    headings = {slugify(re.sub(r"[`*]", "", h), "-") for h in re.findall(r"^#{1,6} (.+)$", text, re.M)}
    return headings | set(re.findall(r'id="([^"]+)"', text))


def test_the_readmes_links_resolve(mkdocs_installed: None) -> None:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", readme)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert any("#" in link for link in local)  # anchors are checked, not only files
    broken = []
    for link in local:
        path, _, anchor = link.partition("#")
        target = REPO / path
        if not target.exists():
            broken.append(link)
        elif anchor and anchor not in anchors(target):
            broken.append(link)
    assert not broken, f"README links to what does not exist: {broken}"
