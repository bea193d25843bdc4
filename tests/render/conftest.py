"""Fixtures of the replay tests: paper_lab and a solved plan of it (``data/``, made by
``envmanip solve domains/envmanip.pddl scenes/paper_lab.yaml --walking none``), a headless
Debian Chromium driven by playwright, and the folder test artifacts (screenshots) go to."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from envmanip_tamp.plan.reader import read_plan
from tests.conftest import DOMAIN, REPO, SCENES

DATA = Path(__file__).resolve().parent / "data"
ARTIFACTS = REPO / "build" / "test-artifacts" / "render"
"""Where the browser tests keep their screenshots (besides pytest's tmp_path)."""
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="session")
def paper_lab():
    from envmanip_tamp.inputs import load_inputs

    return load_inputs(DOMAIN, SCENES / "paper_lab.yaml").scene


@pytest.fixture(scope="session")
def paper_lab_plan():
    return read_plan(DATA / "paper_lab_plan.json")


@pytest.fixture(scope="session")
def paper_lab_page(paper_lab, paper_lab_plan, tmp_path_factory) -> Path:
    """The HTML replay of paper_lab with its plan, written once for the session."""
    from envmanip_tamp.render.html_replay import render_html

    out = tmp_path_factory.mktemp("html") / "paper_lab.html"
    render_html(paper_lab, out, plan=paper_lab_plan)
    return out


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def browser():
    """Debian's Chromium, headless, through playwright (never `playwright install`); the
    tests are skipped, saying why, where either is missing (``.ci/run`` installs both)."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed "
                                   "(pip install -e '.[test]')")
    if not CHROMIUM.is_file() and shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed (apt-get install -y chromium)")
    executable = str(CHROMIUM) if CHROMIUM.is_file() else shutil.which("chromium")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()
