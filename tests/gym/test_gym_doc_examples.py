"""The Python examples of docs/gym.md (and the README's gym section) run as written: the
page's ```python blocks, in their order, in one namespace, as a reader types them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not installed")

REPO = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"^[ \t]*```python\n(.*?)^[ \t]*```", re.S | re.M)


def _blocks(page: Path) -> list[str]:
    import textwrap

    return [textwrap.dedent(b) for b in BLOCK.findall(page.read_text())]


def test_the_pages_python_blocks_are_found():
    assert len(_blocks(REPO / "docs" / "gym.md")) == 3
    assert any("hydroknee/KneeExo-v0" in b for b in _blocks(REPO / "README.md"))


def test_the_python_blocks_of_docs_gym_md_run_in_order():
    namespace: dict = {}
    for block in _blocks(REPO / "docs" / "gym.md"):
        exec(compile(block, "docs/gym.md", "exec"), namespace)
    # the last block ran the paper's sf to the horizon of the physical preset's 10 s
    assert namespace["truncated"] and not namespace["terminated"]
    assert namespace["info"]["t"] == pytest.approx(10.0)
    assert namespace["env"].unwrapped.config.plant.load == "leg"


def test_the_readme_gym_block_runs():
    for block in _blocks(REPO / "README.md"):
        if "hydroknee/KneeExo-v0" in block:
            namespace: dict = {}
            exec(compile(block, "README.md", "exec"), namespace)
            config = namespace["env"].unwrapped.config
            assert config.plant.command_limit == 10.0 and config.plant.load == "leg"
