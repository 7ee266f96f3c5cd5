#!/usr/bin/env bash
# CTest's Serve.PageInHeadlessChromium: installs the pinned puppeteer-core
# (package-lock.json; it downloads no browser) into the build tree with
# `npm ci`, then drives Debian's chromium through serve_page.test.js.
# Exit 77 (skipped) when chromium, node or npm is missing, or npm cannot
# install the lock here.
# Usage: run.sh PIVOTAL SERVE_SESSION_SERVER ARTIFACT_DIR SERVE_GUIDANCE_PAGE
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
pivotal="$1" session="$2" artifacts="$3" guidance="$4"
chromium="${PIVOTAL_CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}"
for need in node npm; do
  if ! command -v "$need" >/dev/null 2>&1; then
    echo "skipped: $need not installed (Debian packages nodejs and npm; scripts/install-deps.sh installs them)"
    exit 77
  fi
done
if [ -z "$chromium" ]; then
  echo "skipped: chromium not installed (Debian package chromium; scripts/install-deps.sh installs it)"
  exit 77
fi
modules="$(dirname "$artifacts")/browser-node"
mkdir -p "$modules" "$artifacts"
if ! cmp -s "$here/package-lock.json" "$modules/package-lock.json" || [ ! -d "$modules/node_modules/puppeteer-core" ]; then
  cp "$here/package.json" "$here/package-lock.json" "$modules/"
  if ! (cd "$modules" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --ignore-scripts --no-audit --no-fund --loglevel=error); then
    rm -f "$modules/package-lock.json"
    echo "skipped: npm ci could not install puppeteer-core (tests/browser/package-lock.json)"
    exit 77
  fi
fi
NODE_PATH="$modules/node_modules" exec node "$here/serve_page.test.js" "$pivotal" "$session" "$artifacts" "$chromium" "$guidance"
