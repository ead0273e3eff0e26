#!/usr/bin/env bash
# Builds the page (scripts/build-web.sh) and runs the web tests:
#   - format:  web/test/format.test.mjs  (the page's number formatting)
#   - node:    web/test/node.test.mjs    (nodejs build vs the native CLI's CSV)
#   - remote:  web/test/remote.test.mjs  (the page's handle on the worker, in Node)
#   - browser: web/test/browser.test.mjs (headless Chromium via playwright-core)
#   - honest:  web/test/honest.test.mjs  (controls in force, frame budget, phone)
#   - export:  web/test/export.test.mjs  (CSV = CLI bytes, link, TOML load, WebM)
#   - features: web/test/features.test.mjs (every scenario feature's control)
#   - worker:  web/test/worker.test.mjs  (the solver's Web Worker, wall drags)
#
#   scripts/test-web.sh
#
# Installs what is missing on a fresh Debian machine: apt chromium (and
# nodejs/npm when there is no node), npm playwright-core (never
# `npx playwright install`: the browser is Debian's /usr/bin/chromium).
# Builds the native CLI (cargo build --release -p snake-cli) for the node
# test. Output (screenshot, CSV, TAP logs) in target/web-test/. Exits
# non-zero when anything fails; the last line counts passes and failures.
#
# Environment: SKIP_BUILD=1 to reuse web/dist, SKIP_APT=1 to never call
# apt-get, SNAKE_CLI to use a given snake-cli binary, CHROMIUM for another
# browser binary.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="$root/target/web-test"
mkdir -p "$out"
export WEB_TEST_OUT="$out"

log() { printf '\033[1mtest-web:\033[0m %s\n' "$*" >&2; }
die() { printf 'test-web: error: %s\n' "$*" >&2; exit 1; }
now() { date +%s; }

apt_install() {
  [[ "${SKIP_APT:-0}" == 1 ]] && die "missing: $* (SKIP_APT=1 set)"
  local sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || die "missing $*; run as root or install sudo"
    sudo=(sudo)
  fi
  log "installing $* (apt)"
  "${sudo[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -q "$@"
}

# ------------------------------------------------------------------ build
if [[ "${SKIP_BUILD:-0}" != 1 ]]; then
  t=$(now)
  scripts/build-web.sh
  log "build-web.sh: $(($(now) - t)) s"
fi
[[ -f web/dist/node/snake_wasm.js && -f web/dist/index.html ]] || die "web/dist is incomplete: run scripts/build-web.sh"

# ----------------------------------------------------------- prerequisites
need=()
command -v node >/dev/null && command -v npm >/dev/null || need+=(nodejs npm)
browser="${CHROMIUM:-/usr/bin/chromium}"
[[ -x "$browser" ]] || need+=(chromium)
((${#need[@]})) && apt_install "${need[@]}"
# playwright-core needs Node >= 20 (Debian 12's own nodejs is 18: use
# NodeSource's, as on the project's machines).
node_major=$(node -p 'process.versions.node.split(".")[0]')
((node_major >= 20)) || die "Node $(node --version) is too old: playwright-core needs Node >= 20"

if [[ ! -f web/node_modules/playwright-core/package.json ]]; then
  log "npm install (playwright-core)"
  (cd web && if [[ -f package-lock.json ]]; then npm ci --no-audit --no-fund; else npm install --no-audit --no-fund; fi)
fi

if [[ -z "${SNAKE_CLI:-}" ]]; then
  log "cargo build --release -p snake-cli (for the node test)"
  t=$(now)
  cargo build --release -p snake-cli
  log "snake-cli: $(($(now) - t)) s"
  export SNAKE_CLI="$root/target/release/snake-cli"
fi

# ------------------------------------------------------------------ tests
pass=0
fail=0
status=0
run_suite() {
  local name=$1 file=$2
  local tap="$out/$name.tap"
  log "$name tests ($file)"
  local t
  t=$(now)
  set +e
  (cd web && node --test --test-reporter=spec --test-reporter-destination=stdout \
    --test-reporter=tap --test-reporter-destination="$tap" "$file")
  local rc=$?
  set -e
  local p f
  p=$(sed -n 's/^# pass \([0-9]*\)$/\1/p' "$tap" | tail -1)
  f=$(sed -n 's/^# fail \([0-9]*\)$/\1/p' "$tap" | tail -1)
  p=${p:-0}
  f=${f:-0}
  # A crash before any test ran still counts as a failure.
  if ((rc != 0 && f == 0)); then f=1; fi
  pass=$((pass + p))
  fail=$((fail + f))
  ((rc == 0)) || status=1
  log "$name: $p passed, $f failed ($(($(now) - t)) s)"
}
run_suite format test/format.test.mjs
run_suite node test/node.test.mjs
run_suite remote test/remote.test.mjs
run_suite browser test/browser.test.mjs
run_suite honest test/honest.test.mjs
run_suite export test/export.test.mjs
run_suite features test/features.test.mjs
run_suite worker test/worker.test.mjs

log "screenshots: $out/page.png (1440×900), $out/page-phone.png (390×844)"
echo "web tests: $pass passed, $fail failed"
exit $status
