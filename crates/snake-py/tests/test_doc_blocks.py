"""Every code block of README.md and docs/*.md runs (docs/testing.md, "Code
blocks in the documentation"): shell blocks with bash in a scratch
directory (copies of configs/ and examples/, the release snake-cli first
on PATH), each page's Python blocks in order in one interpreter, TOML
blocks parsed and checked against their JSON Schema. A block preceded by
``<!-- doc-test: skip: REASON -->`` is not run; the reason is required."""

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
SHELL = {"sh", "bash", "shell", "console"}
SKIP = re.compile(r"^\s*<!--\s*doc-test:\s*skip:\s*(\S.*?)\s*-->\s*$")
SKIP_WITHOUT_REASON = re.compile(r"<!--\s*doc-test:\s*skip\s*:?\s*-->")
#: First words that make an indented block a shell block.
COMMANDS = {
    "snake-cli", "python", "python3", "pip", "cargo", "bash", "node", "npm",
    "npx", "maturin", "perf", "export", "cp", "mkdir", "cd", "scripts/build-web.sh",
    "scripts/build-docs.sh", "scripts/build-dist.sh", "scripts/test.sh",
}


@dataclass
class Block:
    page: Path
    line: int  # 1-based line of the opening fence (or first indented line)
    lang: str
    text: str
    skip: str  # the reason, or ""

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path):
    """The code blocks of a Markdown page."""
    lines = page.read_text(encoding="utf-8").split("\n")
    found = []
    i = 0
    prev_nonblank = ""
    in_list_text = False
    while i < len(lines):
        line = lines[i]
        fence = re.match(r"^(\s*)(```+|~~~+)\s*([\w+-]*)", line)
        if fence:
            indent, mark, lang = fence.group(1), fence.group(2), fence.group(3).lower()
            body = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith(mark):
                body.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
                i += 1
            skip = SKIP.match(prev_nonblank)
            found.append(Block(page, i - len(body), lang or "text", "\n".join(body) + "\n", skip.group(1) if skip else ""))
            prev_nonblank = ""
            i += 1
            continue
        # An indented block: four spaces (beyond a list item's own) after a
        # blank line, outside a fence.
        if line.startswith("    ") and line.strip() and i > 0 and lines[i - 1].strip() == "" and not in_list_text:
            start = i
            body = []
            while i < len(lines) and (lines[i].startswith("    ") or lines[i].strip() == ""):
                body.append(lines[i][4:])
                i += 1
            text = textwrap.dedent("\n".join(body)).strip("\n") + "\n"
            first = text.split()[0] if text.split() else ""
            lang = "sh" if first in COMMANDS else "text"
            skip = SKIP.match(prev_nonblank)
            found.append(Block(page, start + 1, lang, text, skip.group(1) if skip else ""))
            prev_nonblank = ""
            continue
        if line.strip():
            prev_nonblank = line
            # A list item's continuation lines are indented: not code.
            in_list_text = bool(re.match(r"^\s*([-*+]|\d+\.)\s", line)) or (in_list_text and line.startswith(" "))
        i += 1
    return found


ALL = [b for p in PAGES for b in blocks(p)]


def test_the_pages_have_runnable_blocks_and_skips_have_reasons():
    assert len([b for b in ALL if b.lang in SHELL | {"python", "toml"} and not b.skip]) > 20
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        assert not SKIP_WITHOUT_REASON.search(text), f"{page}: a doc-test skip needs a reason"


def scratch(tmp_path: Path) -> Path:
    work = tmp_path / "work"
    work.mkdir()
    for d in ["configs", "examples"]:
        shutil.copytree(ROOT / d, work / d)
    (work / "docs" / "figures").mkdir(parents=True)
    return work


def env_with_cli(tmp_path: Path) -> dict:
    env = dict(os.environ)
    cli = os.environ.get("SNAKE_CLI") or shutil.which("snake-cli")
    if not cli:
        pytest.skip("SNAKE_CLI not set (scripts/test-python.sh sets it)")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    link = bin_dir / "snake-cli"
    if not link.exists():
        link.symlink_to(Path(cli).resolve())
    env["PATH"] = f"{bin_dir}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


SHELL_BLOCKS = [b for b in ALL if b.lang in SHELL]


@pytest.mark.parametrize("block", SHELL_BLOCKS, ids=[b.where for b in SHELL_BLOCKS])
def test_shell_block(block, tmp_path):
    if block.skip:
        pytest.skip(block.skip)
    work = scratch(tmp_path)
    env = env_with_cli(tmp_path)
    # `console` blocks may show prompts: run the `$ ` lines.
    text = block.text
    if block.lang == "console":
        text = "\n".join(l[2:] for l in text.splitlines() if l.startswith("$ "))
    done = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", text], cwd=work, env=env,
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, f"{block.where} failed ({done.returncode}):\n{block.text}\n{done.stderr[-3000:]}"


PY_PAGES = sorted({b.page for b in ALL if b.lang == "python"})

DRIVER = r"""
import json, sys, traceback, warnings
warnings.simplefilter("ignore")
blocks = json.load(open(sys.argv[1]))
scope = {"__name__": "__main__"}
for where, text in blocks:
    try:
        exec(compile(text, where, "exec"), scope)
    except SystemExit:
        raise
    except BaseException:
        print(f"FAILED {where}", file=sys.stderr)
        traceback.print_exc()
        sys.exit(1)
"""


@pytest.mark.parametrize("page", PY_PAGES, ids=[str(p.relative_to(ROOT)) for p in PY_PAGES])
def test_python_blocks(page, tmp_path):
    pytest.importorskip("snake_rs")
    chosen = [b for b in ALL if b.page == page and b.lang == "python"]
    runnable = [(b.where, b.text) for b in chosen if not b.skip]
    if not runnable:
        pytest.skip("every Python block of the page is marked skip")
    work = scratch(tmp_path)
    env = env_with_cli(tmp_path)
    (tmp_path / "blocks.json").write_text(json.dumps(runnable), encoding="utf-8")
    (tmp_path / "driver.py").write_text(DRIVER, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, str(tmp_path / "driver.py"), str(tmp_path / "blocks.json")],
        cwd=work, env=env, capture_output=True, text=True, timeout=900,
    )
    assert done.returncode == 0, done.stderr[-4000:]


TOML_BLOCKS = [b for b in ALL if b.lang == "toml"]


@pytest.mark.parametrize("block", TOML_BLOCKS, ids=[b.where for b in TOML_BLOCKS])
def test_toml_block(block):
    if block.skip:
        pytest.skip(block.skip)
    if sys.version_info < (3, 11):
        pytest.skip("tomllib needs Python 3.11")
    import tomllib

    text = block.text
    doc = tomllib.loads(text)
    keys = set(doc)
    if keys & {"rule"}:
        return  # a Taplo configuration, not a snake-rs file
    kind = "scenario" if "base" not in doc else ("optimize" if keys & {"maximize", "minimize"} else "sweep")
    fragment = kind != "scenario" and "parameter" not in doc
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "docs" / "schema" / f"{kind}.schema.json").read_text(encoding="utf-8"))
    if not fragment:
        errors = [e.message for e in jsonschema.Draft7Validator(schema).iter_errors(doc)]
        assert errors == [], f"{block.where}: {errors}"
    if kind == "scenario":
        snake_rs = pytest.importorskip("snake_rs")
        lines = [l for l in text.splitlines() if not l.startswith("#:schema")]
        snake_rs.Scenario.from_str("\n".join(lines), block.where)
