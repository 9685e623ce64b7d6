#!/usr/bin/env bash
# Installs what a job needs and is missing (run as root):
#   install.sh run        Debian packages to build and serve, the viewer's npm packages
#   install.sh test       everything every test needs, the container test's packages included
#   install.sh container  the container test's packages only
# Debian packages come from scripts/debian-packages.txt; npm packages exactly as the lockfiles
# (web/package-lock.json, protocol/node/package-lock.json) record them.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode="${1:-}"
case "$mode" in
  run) sections=(run) ;;
  test) sections=(run test container) ;;
  container) sections=(container) ;;
  *)
    echo "usage: install.sh run|test|container" >&2
    exit 64
    ;;
esac
if [ "$mode" != container ] && ! command -v npm > /dev/null; then sections+=(node); fi

# The packages of the given sections of debian-packages.txt.
packages_of() {
  awk -v wanted=" $* " '
    /^\s*(#|$)/ { next }
    /^\[/ { section = substr($1, 2, length($1) - 2); next }
    index(wanted, " " section " ") { print $1 }
  ' "$root/scripts/debian-packages.txt"
}

install_debian() {
  mapfile -t packages < <(packages_of "${sections[@]}")
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2> /dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "install: the ${#packages[@]} Debian packages of [${sections[*]}] are present"
    return
  fi
  echo "install: Debian packages ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# npm ci in directory $1 with the extra flags $3..., unless node_modules already holds what its
# lockfile records for install kind $2 (a marker written after the last successful install).
npm_install() {
  local dir="$root/$1" kind="$2"
  shift 2
  local marker="$dir/node_modules/.drape-install"
  if [ -f "$marker" ] && [ "$marker" -nt "$dir/package-lock.json" ] && grep -qx "$kind" "$marker"; then
    echo "install: $1/node_modules is up to date"
    return
  fi
  (cd "$dir" && npm ci --no-audit --no-fund "$@")
  echo "$kind" > "$marker"
}

require_node() {
  local major
  major="$(node -p 'process.versions.node.split(".")[0]')"
  if [ "$major" -lt "$1" ]; then
    echo "install: Node.js $(node --version) is too old for this job; $1 or later is needed" >&2
    exit 1
  fi
}

install_debian
case "$mode" in
  run)
    require_node 18
    npm_install web run --omit=dev
    ;;
  test)
    require_node 20
    npm_install web test
    npm_install protocol/node test
    ;;
esac
