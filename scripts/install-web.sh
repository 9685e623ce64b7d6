#!/usr/bin/env bash
# Installs the viewer's npm packages (three.js, lil-gui; playwright-core and ws for the tests)
# exactly as web/package-lock.json records them. Needs Node.js 20 or later and npm.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../web"
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  echo "install-web: Node.js and npm are needed (Node.js 20 or later)" >&2
  exit 1
fi
major="$(node -p 'process.versions.node.split(".")[0]')"
if [ "$major" -lt 20 ]; then
  echo "install-web: Node.js $(node --version) is too old; 20 or later is needed" >&2
  exit 1
fi
if [ -d node_modules ] && [ node_modules/.package-lock.json -nt package-lock.json ]; then
  echo "install-web: web/node_modules is up to date"
  exit 0
fi
npm ci --no-audit --no-fund
