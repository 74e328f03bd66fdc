"""Screenshots of each kind of report.html for docs/html-report.md.

Run ``python tools/report_screenshots.py`` (``--out DIR``, default
``docs/figures/html``). It runs each command that writes a result directory with
``--html`` on a short horizon in a temporary directory, opens the page in the browser of
the tests (Debian's Chromium through Playwright, :mod:`hydroknee.report_html.browser`),
and writes one PNG per kind, ``KIND.png``: the window at the page's first interactive
figure (for the comparison, its small multiples), 1100 x 760 pixels, reduced to a
palette of 128 colours to keep it small.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SWEEP = """\
preset = "retuned"
controllers = ["sf", "of"]
seeds = "0-3"
duration = 0.3

[grid]
"controller.kb" = [0.04, 0.05]

[random]
samples = 4
seed = 7
"plant.mass" = { dist = "uniform", relative = 0.2 }
"""

#: The command of each kind, ``{out}`` its result directory, ``{store}`` the sweep's.
COMMANDS = {
    "simulate": ["simulate", "--preset", "physical-2026a", "--duration", "1.5", "--out", "{out}"],
    "reproduce": ["reproduce", "--preset", "retuned", "--set", "simulation.duration=1.5",
                  "--no-compare", "--out", "{out}"],
    "ladder": ["ladder", "--preset", "physical-2026a", "--duration", "1.2", "--out", "{out}"],
    "compare": ["compare", "--preset", "retuned", "--controllers", "sf,pid,ladrc",
                "--seeds", "0-2", "--duration", "2", "--out", "{out}"],
    "bode": ["bode", "--preset", "physical-2026a", "--out", "{out}"],
    "sweep-report": ["sweep", "report", "{store}", "--out", "{out}"],
}

#: The figure each screenshot starts at (``data-name`` of its plot element).
FOCUS = {"simulate": "tracking", "reproduce": "tracking", "ladder": "settled-error",
         "compare": "error-panels", "bode": "bode", "sweep-report": "violation"}


def hydroknee(*args: str) -> None:
    subprocess.run([sys.executable, "-c", "from hydroknee.cli import main; main()", *args],
                   check=True, stdout=subprocess.DEVNULL)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures" / "html"),
                    help="directory of the PNGs (default: docs/figures/html)")
    args = ap.parse_args()
    from PIL import Image

    from hydroknee.report_html.browser import chromium, open_page

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, chromium() as browser:
        tmp = Path(tmp)
        (tmp / "sweep.toml").write_text(SWEEP)
        hydroknee("sweep", "run", str(tmp / "sweep.toml"), "--out", str(tmp / "s.zarr"),
                  "--quiet")
        for kind, cmd in COMMANDS.items():
            d = tmp / kind
            hydroknee(*[a.format(out=d, store=tmp / "s.zarr") for a in cmd], "--html",
                      *([] if kind == "sweep-report" else ["--quiet"]))
            page, messages, _ = open_page(browser, d / "report.html", 1100, 760)
            errors = [m for m in messages if m[0] in ("error", "pageerror")]
            if errors:
                raise SystemExit(f"{kind}: the page logged {errors}")
            page.evaluate("(name) => document.querySelector(`.hk-plot[data-name=\"${name}\"]`)"
                          ".parentElement.scrollIntoView()", FOCUS[kind])
            png = out / f"{kind}.png"
            page.screenshot(path=str(png))
            page.close()
            Image.open(png).convert("RGB").quantize(128).save(png, optimize=True)
            print(f"wrote {png} ({png.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
