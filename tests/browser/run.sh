#!/usr/bin/env bash
# The operator's page in a real browser: installs Debian's chromium and playwright-core (from
# the committed lockfile) when missing, starts the release binary on loopback, and runs
# operator_page.test.mjs against it. The screenshot goes to $SCREENSHOT
# (target/browser/operator-page.png by default; `SCREENSHOT=docs/operator-page.png` refreshes
# the one the README shows).
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18210}
SCREENSHOT=${SCREENSHOT:-target/browser/operator-page.png}
if [ ! -x /usr/bin/chromium ]; then
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
fi
(cd tests/browser && { [ -d node_modules/playwright-core ] || npm ci --no-audit --no-fund --silent; })
mkdir -p "$(dirname "$SCREENSHOT")"
data=$(mktemp -d)
# The board posts readings with a key of role ingest, as a control room's operator would.
BOARD_KEY=board-key-$(python3 -c 'import secrets; print(secrets.token_hex(24))')
SHA=$(printf %s "$BOARD_KEY" | sha256sum | cut -d' ' -f1)
GUSTLIMIT_SERVER__BIND=127.0.0.1 GUSTLIMIT_SERVER__PORT=$PORT GUSTLIMIT_LOG__LEVEL=warn \
  GUSTLIMIT_STORE__PATH="$data/store.sqlite3" \
  GUSTLIMIT_AUTH__KEYS="[{name=\"board\",role=\"ingest\",sha256=\"$SHA\"}]" \
  target/release/gustlimit serve &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true; rm -rf "$data"' EXIT
# Ready once its sites' tables are computed (a few seconds after start-up).
for _ in $(seq 600); do curl -fs "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1 && break; sleep 0.1; done
BOARD_KEY="$BOARD_KEY" BASE_URL="http://127.0.0.1:$PORT" SCREENSHOT="$(pwd)/$SCREENSHOT" node tests/browser/operator_page.test.mjs
