"""Every shell and Python example of README.md and docs/*.md runs as written, or is marked an excerpt.

The HTML comment on the last non-blank line before a fenced block says how the block is tested:
- `<!-- excerpt ... -->`: it is not run (a synopsis, a command CI runs itself, an example that needs an extra
  which CI does not install);
- `<!-- test: --OPTION VALUE ... -->`: each `python -m experiments.*` command in it runs with those options after
  its own (argparse keeps the last value, e.g. a short `--sim-time`), as the text beside it says;
- no comment, or a `<!-- test: ... -->` in words: it runs as written.
The set-up steps of a `&&` chain (`python3 -m venv`, activating it, `pip install`) are skipped: the tests run in the
installed environment. Every block runs in one scratch folder with this checkout on PYTHONPATH. The folder's
`results/` holds copies of the committed models and CSVs and a link to the committed records, which a sweep that
only redraws reads and never writes.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\s*$")
DIRECTIVE = re.compile(r"^<!--\s*(excerpt|test:)\s*(.*?)\s*-->$")
SET_UP = ("python3 -m venv", ". .venv/bin/activate", "pip install")
README_LINES_MAX = 250


@dataclass(frozen=True)
class Block:
    """One fenced block: where it is, its language, its text and the directive before it ("" for none)."""

    page: Path
    line: int
    language: str
    text: str
    directive: str
    directive_text: str

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of a Markdown page, each with the comment (if any) on its last non-blank line before."""
    found, lines, k = [], page.read_text().splitlines(), 0
    while k < len(lines):
        opening = FENCE.match(lines[k])
        if not opening:
            k += 1
            continue
        end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
        before = next((lines[j].strip() for j in range(k - 1, -1, -1) if lines[j].strip()), "")
        directive = DIRECTIVE.match(before)
        found.append(Block(page, k + 1, opening[1], "\n".join(lines[k + 1:end]),
                           directive[1] if directive else "", directive[2] if directive else ""))
        k = end + 1
    return found


ALL = [block for page in PAGES for block in blocks(page)]
RUN = [block for block in ALL if block.directive != "excerpt"]


def commands(block: Block) -> list[list[str]]:
    """The shell block's commands as argument lists: set-up steps dropped, the test's options appended to each
    `python -m experiments.*`, `python` this interpreter."""
    extra = shlex.split(block.directive_text) if block.directive == "test:" and \
        block.directive_text.startswith("-") else []
    found = []
    for line in block.text.splitlines():
        for part in line.split("&&"):
            words = shlex.split(part, comments=True)
            if not words or part.strip().startswith(SET_UP):
                continue
            if words[0] == "python":
                words = [sys.executable, *words[1:], *(extra if words[1:3] and words[2].startswith("experiments.")
                                                      else [])]
            found.append(words)
    return found


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder to run the examples in, with the committed models, CSVs and (linked) records under results/."""
    folder = tmp_path_factory.mktemp("docs")
    results = folder / "results"
    shutil.copytree(ROOT / "results" / "models", results / "models")
    (results / "runs").symlink_to(ROOT / "results" / "runs", target_is_directory=True)
    for csv in (ROOT / "results").glob("*.csv"):
        shutil.copy(csv, results / csv.name)
    return folder


def _run(argv: list[str], cwd: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, f"{shlex.join(argv)} exited {done.returncode}:\n{done.stderr[-2000:]}"


def test_every_block_is_a_shell_or_python_example_or_an_excerpt():
    unmarked = [b.name for b in RUN if b.language not in ("sh", "python")]
    assert not unmarked, f"neither sh nor python, and not marked <!-- excerpt -->: {unmarked}"
    assert RUN, "no example found"


@pytest.mark.parametrize("block", RUN, ids=[b.name for b in RUN])
def test_the_example_runs(block: Block, scratch: Path):
    if block.language == "python":
        script = scratch / f"example_{block.page.stem}_{block.line}.py"
        script.write_text(block.text + "\n")
        _run([sys.executable, str(script)], scratch)
        return
    argvs = commands(block)
    assert argvs, f"{block.name}: no command to run"
    for argv in argvs:
        _run(argv, scratch)


def test_the_readmes_test_command_is_the_one_ci_runs():
    readme = [b for b in blocks(ROOT / "README.md") if "pytest -q" in b.text and "pip install" in b.text]
    assert len(readme) == 1
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]

    def steps(chain: str) -> list[str]:  # pip's -q (quiet) aside, the same steps in the same order
        return [" ".join(w for w in shlex.split(step) if w != "-q") for step in chain.split("&&")]

    assert steps(readme[0].text.strip()) == steps(ci)


def test_the_readme_stays_short_and_names_the_paper():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= README_LINES_MAX
    title = ("A Cooperative Federated Learning Mechanism for Collision Avoidance using Cellular and 802.11p based "
             "Radios Opportunistically")
    assert title in " ".join(text.split())


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_link_and_figure_of_a_page_is_there(page: Path):
    targets = {m[1] for m in LINK.finditer(page.read_text()) if "://" not in m[1]}
    missing = sorted(t for t in targets if not (page.parent / t).exists())
    assert not missing, f"{page.relative_to(ROOT)} links to what is not there: {missing}"
