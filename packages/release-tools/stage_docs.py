"""Stages the pages of the documentation site from where they live into
MkDocs' docs_dir, with their links rewritten for the site:

    python stage_docs.py ROOT OUT_DIR

Each page is a whole file or some level-2 sections of one (PAGES below), so
no text is kept in two places. Links are rewritten relative to the page's
source file: a link to another staged file becomes a link to its page (the
#anchor kept); an image or other file under docs/ is copied beside it; a
link to any other file of the repository becomes its path in code (the
site does not carry the repository); a link that leaves the repository is
an error. MkDocs then checks every link and anchor (strict mode).

Exit 1, with the page and the reason, when a source file or section is
missing or a link leaves the repository. docs/model.md (written apart) is
optional for now: when it is absent the model page says so and a warning is
printed. A docs/*.md that PAGES does not list is built too (with a warning).
"""

import re
import shutil
import unicodedata
import sys
from pathlib import Path, PurePosixPath

# (page in the site, title (None: the source's own; a page of one section
#  is titled by it), source file, the level-2 sections to take (None: the
#  whole file), text appended)
PAGES = [
    ("index.md", None, "docs/getting-started.md", None, ""),
    ("model.md", None, "docs/model.md", None, ""),
    ("extensions.md", None, "docs/extensions.md", None, ""),
    ("cli.md", None, "docs/cli.md", None, ""),
    ("scenario-keys.md", None, "docs/scenario-keys.md", None, ""),
    ("csv-columns.md", None, "docs/csv-columns.md", None, ""),
    ("metrics.md", None, "docs/metrics.md", None, ""),
    ("study-files.md", None, "docs/study-files.md", None, ""),
    ("exit-codes.md", None, "docs/exit-codes.md", None, ""),
    ("editors.md", None, "docs/editors.md", None, ""),
    (
        "python.md",
        None,
        "crates/snake-py/README.md",
        None,
        "\n## API reference\n\nFrom the package's docstrings.\n\n::: snake_rs\n",
    ),
    ("javascript.md", "JavaScript API: snake-rs-wasm", "packages/snake-wasm/README.md", None, ""),
    ("javascript-reference.md", None, "web/README.md", ["The JS API"], ""),
    ("browser.md", None, "docs/browser.md", None, ""),
    ("integrator.md", None, "docs/integrator.md", None, ""),
    ("architecture.md", None, "docs/architecture.md", None, ""),
    ("testing.md", None, "docs/testing.md", None, ""),
    ("performance.md", None, "docs/performance.md", None, ""),
    ("scaling.md", None, "docs/scaling.md", None, ""),
    ("optimization-python.md", None, "docs/optimization-python.md", None, ""),
    ("rl.md", None, "docs/rl.md", None, ""),
    ("optimization.md", None, "docs/optimization.md", None, ""),
    ("fitting.md", None, "docs/fitting.md", None, ""),
    ("reproduction.md", None, "docs/reproduction.md", None, ""),
    ("changelog.md", None, "CHANGELOG.md", None, ""),
]
OPTIONAL = {
    "docs/model.md",
    "docs/extensions.md",
    "docs/architecture.md",
    "docs/scaling.md",
    "docs/optimization.md",
}

LINK = re.compile(r"(!?\[(?:[^\[\]]|\[[^\]]*\])*\])\(([^)\s]+)((?:\s+\"[^\"]*\")?)\)")
FENCE = re.compile(r"^(```|~~~)")


class StageError(Exception):
    pass


def slugify(heading: str) -> str:
    """The anchor MkDocs (Python-Markdown's toc) gives a heading."""
    value = unicodedata.normalize("NFKD", heading).encode("ascii", "ignore").decode()
    value = re.sub(r"[^\w\s-]", "", value).strip().lower()
    return re.sub(r"[-\s]+", "-", value)


def heading_slugs(text: str) -> set[str]:
    slugs, in_fence = set(), False
    for line in text.splitlines():
        if FENCE.match(line):
            in_fence = not in_fence
        m = None if in_fence else re.match(r"^#{1,6} (.*)$", line)
        if m:
            slugs.add(slugify(m.group(1).strip()))
    return slugs


def sections(text: str, names: list[str], source: str) -> str:
    """The level-2 sections `## NAME` of `text`, in the order asked."""
    parts: dict[str, str] = {}
    current = None
    in_fence = False
    for line in text.splitlines(keepends=True):
        if FENCE.match(line):
            in_fence = not in_fence
        if not in_fence and line.startswith("## "):
            current = line[3:].strip()
            parts[current] = ""
        elif not in_fence and line.startswith("# "):
            current = None
        if current is not None:
            parts[current] += line
    missing = [n for n in names if n not in parts]
    if missing:
        raise StageError(f"{source}: no section '## {missing[0]}' (has: {', '.join(parts)})")
    return "\n".join(parts[n].rstrip() + "\n" for n in names)


def main() -> int:
    root, out = Path(sys.argv[1]).resolve(), Path(sys.argv[2])
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    pages = list(PAGES)
    # A page added to docs/ but not yet to PAGES (and mkdocs.yml's nav) is
    # still built, under its own name, with a warning: the site never
    # misses a page of docs/.
    listed = {src for _, _, src, _, _ in pages}
    unlisted = [
        f"docs/{f.name}" for f in sorted((root / "docs").glob("*.md")) if f"docs/{f.name}" not in listed
    ]
    pages += [(src[len("docs/"):], None, src, None, "") for src in unlisted]
    # Whole files that are pages: links to them go to the page.
    page_of = {src: page for page, _, src, secs, _ in pages if secs is None}
    # Sections taken from a file: a link to FILE#anchor goes to their page.
    section_page: dict[tuple[str, str], str] = {}
    for page, _, src, secs, _ in pages:
        if secs is not None and (root / src).is_file():
            text = sections((root / src).read_text(encoding="utf-8"), secs, src)
            for slug in heading_slugs(text):
                section_page[(src, slug)] = page
    copied: set[str] = set()

    def rewrite(text: str, source: str) -> str:
        src_dir = PurePosixPath(source).parent

        def one(m: re.Match) -> str:
            label, target, title = m.group(1), m.group(2), m.group(3)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                return m.group(0)
            path, _, frag = target.partition("#")
            parts: list[str] = []
            for p in (src_dir / path).parts:
                if p == "..":
                    if not parts:
                        raise StageError(f"{source}: link '{target}' leaves the repository")
                    parts.pop()
                elif p != ".":
                    parts.append(p)
            rel = "/".join(parts)
            anchor = f"#{frag}" if frag else ""
            if rel in page_of:
                return f"{label}({page_of[rel]}{anchor}{title})"
            if (rel, frag) in section_page:
                return f"{label}({section_page[(rel, frag)]}{anchor}{title})"
            if rel.startswith("docs/") and not rel.endswith(".md") and (root / rel).is_file():
                dest = rel[len("docs/"):]
                if dest not in copied:
                    (out / dest).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(root / rel, out / dest)
                    copied.add(dest)
                return f"{label}({dest}{title})"
            if not (root / rel).exists():
                raise StageError(f"{source}: link '{target}' names {rel}, which does not exist")
            # Another file of the repository: name it, without a link.
            if label.startswith("!"):
                raise StageError(f"{source}: image '{target}' is outside docs/")
            text_of = label[1:-1]
            return text_of if f"`{rel}`" in text_of or text_of == f"`{rel}`" else f"{text_of} (`{rel}`)"

        # Outside fenced code, in chunks (a link's text may span lines).
        out_text, chunk, in_fence = [], [], False
        for line in text.splitlines(keepends=True):
            if FENCE.match(line.lstrip()):
                if not in_fence:
                    out_text.append(LINK.sub(one, "".join(chunk)))
                    chunk = []
                in_fence = not in_fence
                out_text.append(line)
            elif in_fence:
                out_text.append(line)
            else:
                chunk.append(line)
        out_text.append(LINK.sub(one, "".join(chunk)))
        return "".join(out_text)

    warnings = [f"{src} is not in PAGES and mkdocs.yml's nav: built, but not in the menu" for src in unlisted]
    for page, title, source, secs, extra in pages:
        path = root / source
        if not path.is_file():
            if source in OPTIONAL:
                warnings.append(f"{source} is missing: its page says so")
                (out / page).write_text(
                    f"# {Path(source).stem.capitalize()}\n\n`{source}` is not in this checkout yet.\n",
                    encoding="utf-8",
                )
                continue
            raise StageError(f"{source} is missing (page {page})")
        text = path.read_text(encoding="utf-8")
        body = sections(text, secs, source) if secs else text
        if secs is not None and len(secs) == 1:
            body = body[1:]  # one section: its `## X` heading becomes the page's `# X`
        elif title:
            body = f"# {title}\n\n{body}"
        (out / page).write_text(rewrite(body, source).rstrip() + "\n" + extra, encoding="utf-8")
    for w in warnings:
        print(f"stage_docs: warning: {w}", file=sys.stderr)
    print(f"stage_docs: {len(pages)} pages, {len(copied)} files into {out}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except StageError as e:
        print(f"stage_docs: error: {e}", file=sys.stderr)
        sys.exit(1)
