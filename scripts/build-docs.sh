#!/usr/bin/env bash
# Builds the documentation site of snake-rs (MkDocs, mkdocs.yml) and checks
# its links:
#
#   scripts/build-docs.sh          # -> target/docs-site/index.html
#   scripts/build-docs.sh serve    # the same, served on http://127.0.0.1:8001/
#
# 1. installs MkDocs, Material and mkdocstrings from PyPI into
#    target/dist-tools/ (scripts/release-tools.sh; skipped when present);
# 2. stages the pages into target/docs-src/ from where they live
#    (packages/release-tools/stage_docs.py: docs/*.md, with the reference
#    pages `snake-cli reference docs` generates, the Python and JS READMEs,
#    CHANGELOG.md), links
#    rewritten for the site;
# 3. `mkdocs build --strict`: a broken link or anchor in a page fails it;
#    the Python API page is rendered from the package's docstrings (its
#    stubs, crates/snake-py/python/snake_rs/__init__.pyi), without building;
# 4. checks every link of the built HTML (check_links.py, with a self-test
#    that it catches a broken file and a broken anchor).
# Exits non-zero on any failure.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
log() { printf '\033[1mbuild-docs:\033[0m %s\n' "$*" >&2; }

log "release tools (target/dist-tools)"
# shellcheck source=scripts/release-tools.sh
. "$ROOT/scripts/release-tools.sh"

log "staging the pages (target/docs-src)"
"$TOOLS_BIN/python" packages/release-tools/stage_docs.py "$ROOT" "$ROOT/target/docs-src"

log "mkdocs build --strict"
# NO_MKDOCS_2_WARNING: Material's notice about a future MkDocs, not about this site.
NO_MKDOCS_2_WARNING=1 "$TOOLS_BIN/mkdocs" build --strict --quiet -f mkdocs.yml

log "checking the links of the built site"
"$TOOLS_BIN/python" packages/release-tools/check_links.py --self-test "$ROOT/target/docs-site"
log "site: $ROOT/target/docs-site/index.html"

if [[ "${1:-}" == serve ]]; then
  log "serving on http://127.0.0.1:8001/ (Ctrl-C to stop)"
  exec "$TOOLS_BIN/python" -m http.server -d "$ROOT/target/docs-site" -b 127.0.0.1 8001
fi
