"""Result directories of every report kind (short runs, built once per session) and the
browser that loads their pages.

The browser is Debian's ``chromium`` (``/usr/bin/chromium``, or ``HYDROKNEE_CHROMIUM``)
driven by Playwright with ``executable_path`` (:mod:`hydroknee.report_html.browser`): no
browser is downloaded. Where either is missing the browser tests are skipped with the
reason. Screenshots go to
``HYDROKNEE_ARTIFACTS`` (default: a temporary directory of the session).
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from hydroknee.cli import main

SWEEP = textwrap.dedent("""\
    preset = "retuned"
    controllers = ["sf", "of"]
    seeds = "0-1"
    duration = 0.02
    chunk = 6

    [grid]
    "controller.kb" = [0.04, 0.05]

    [random]
    samples = 3
    seed = 7
    "plant.mass" = { dist = "uniform", relative = 0.2 }
    """)


def cli(*args: str) -> str:
    res = CliRunner().invoke(main, list(args), catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return res.output


#: The command of each report kind, with ``{out}`` for the result directory (short runs).
COMMANDS = {
    "run": ["simulate", "--preset", "physical-2026a", "--duration", "0.3", "--out", "{out}"],
    "study": ["reproduce", "--preset", "paper", "--set", "simulation.duration=0.2",
              "--no-compare", "--out", "{out}"],
    "ladder": ["ladder", "--duration", "0.2", "--controllers", "sf,pid", "--out", "{out}"],
    "compare": ["compare", "--duration", "1.1", "--seeds", "0-1", "--controllers",
                "sf,pid,ladrc", "--out", "{out}"],
    "bode": ["bode", "--duration", "0.5", "--out", "{out}"],
}


@pytest.fixture(scope="session")
def result_dirs(tmp_path_factory) -> dict[str, Path]:
    """``{kind: result directory with report.html}``, each written by its command with
    ``--html`` (the sweep's by ``sweep report --html``)."""
    root = tmp_path_factory.mktemp("report-html")
    out = {}
    for kind, args in COMMANDS.items():
        out[kind] = root / kind
        cli(*[a.format(out=out[kind]) for a in args], "--html", "--quiet")
    spec = root / "sweep.toml"
    spec.write_text(SWEEP)
    cli("sweep", "run", str(spec), "--out", str(root / "s.zarr"), "--quiet")
    out["sweep"] = root / "sweep"
    cli("sweep", "report", str(root / "s.zarr"), "--out", str(out["sweep"]), "--html")
    return out


@pytest.fixture(scope="session")
def artifacts(tmp_path_factory) -> Path:
    """Where the screenshots go: ``HYDROKNEE_ARTIFACTS`` or a session directory."""
    env = os.environ.get("HYDROKNEE_ARTIFACTS")
    path = Path(env) if env else tmp_path_factory.mktemp("artifacts")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="session")
def browser():
    """One headless Chromium for the session (:mod:`hydroknee.report_html.browser`;
    skipped, with the reason, where there is none)."""
    from hydroknee.report_html.browser import chromium, why_no_browser

    reason = why_no_browser()
    if reason:
        pytest.skip(reason)
    with chromium() as b:
        yield b
