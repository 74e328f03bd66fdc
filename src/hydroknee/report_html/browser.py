"""The browser that the page's tests and ``tools/report_screenshots.py`` drive: Debian's
``chromium`` (``/usr/bin/chromium``, or the ``HYDROKNEE_CHROMIUM`` environment variable),
headless, through Playwright with ``executable_path``; no browser is downloaded.

Playwright is a test dependency (``pip install -e '.[test]'``); nothing here is imported
by the commands.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

#: Chromium's flags for a machine without network: without the background-networking
#: ones it waits on refused connections.
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync")


def chromium_path() -> str | None:
    """The Chromium executable (``HYDROKNEE_CHROMIUM``, default ``/usr/bin/chromium``),
    or ``None`` where there is none."""
    path = os.environ.get("HYDROKNEE_CHROMIUM", "/usr/bin/chromium")
    if Path(path).is_file():
        return path
    return shutil.which(path)


def why_no_browser() -> str | None:
    """Why the browser cannot be driven here (``None``: it can)."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the browser tests need playwright (pip install -e '.[test]')"
    if chromium_path() is None:
        return ("no Chromium at /usr/bin/chromium (apt-get install chromium; .ci/run "
                "installs it) or at HYDROKNEE_CHROMIUM")
    return None


@contextlib.contextmanager
def chromium():
    """A headless Chromium (a Playwright ``Browser``), closed on exit.

    Raises
    ------
    RuntimeError
        Where :func:`why_no_browser` gives a reason.
    """
    reason = why_no_browser()
    if reason:
        raise RuntimeError(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), args=list(CHROMIUM_ARGS))
        try:
            yield browser
        finally:
            browser.close()


#: A page has drawn when every plot element has its layout.
DRAWN = "() => [...document.querySelectorAll('.hk-plot')].every(d => d._fullLayout)"


def open_page(browser, path: str | os.PathLike, width: int = 1200, height: int = 900):
    """Load ``path`` (a report.html) in a new tab and wait until every plot is drawn;
    returns ``(page, console messages, requested URLs)``, the messages as ``(type,
    text)`` and uncaught exceptions as ``("pageerror", text)``."""
    page = browser.new_page(viewport={"width": width, "height": height})
    messages, requests = [], []
    page.on("console", lambda m: messages.append((m.type, m.text)))
    page.on("pageerror", lambda e: messages.append(("pageerror", str(e))))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(Path(path).resolve().as_uri())
    page.wait_for_function(DRAWN, timeout=60_000)
    return page, messages, requests


__all__ = ["CHROMIUM_ARGS", "chromium_path", "why_no_browser", "chromium", "open_page",
           "DRAWN"]
