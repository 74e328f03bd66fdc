"""Result directories of every report kind (short runs, built once per session) and the
browser that loads their pages.

The browser is Debian's ``chromium`` (``/usr/bin/chromium``, or ``HYDROKNEE_CHROMIUM``)
driven by Playwright with ``executable_path``: no browser is downloaded. Where either is
missing the browser tests are skipped with the reason. Screenshots go to
``HYDROKNEE_ARTIFACTS`` (default: a temporary directory of the session).
"""

from __future__ import annotations

import os
import shutil
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from hydroknee.cli import main

#: Chromium's flags for a closed network: without the background-networking ones it
#: waits on refused connections.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]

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
    "run": ["simulate", "--preset", "physical", "--duration", "0.3", "--out", "{out}"],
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


def chromium_path() -> str | None:
    path = os.environ.get("HYDROKNEE_CHROMIUM", "/usr/bin/chromium")
    return path if Path(path).is_file() or shutil.which(path) else None


@pytest.fixture(scope="session")
def browser():
    """One headless Chromium for the session (skipped where there is none)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("the browser tests need playwright (pip install -e '.[test]')")
    exe = chromium_path()
    if exe is None:
        pytest.skip("no Chromium at /usr/bin/chromium (apt-get install chromium; .ci/run "
                    "installs it) or at HYDROKNEE_CHROMIUM")
    pw = sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
    except Exception as exc:  # pragma: no cover - a broken browser install
        pw.stop()
        pytest.skip(f"Chromium at {exe} does not start: {exc}")
    yield b
    b.close()
    pw.stop()
