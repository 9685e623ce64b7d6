#!/usr/bin/env bash
# The Drape container test: builds docker/Dockerfile with podman on a locally made Debian 12
# base image, serves from it and checks health, the user, the viewer's files, the WebSocket
# session, a headless run and a clean stop on SIGTERM.
#
# usage: test_container.sh WORK_DIR
#   WORK_DIR holds the podman settings file and, while it is made, the base image's root tree.
# Runs as root. Reruns reuse the base image (localhost/drape-bookworm-base) and podman's layer
# cache; `podman rmi localhost/drape-bookworm-base` makes the next run debootstrap it again.
# Any failure prints "container test FAILED: reason" and exits non-zero.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
here="$root/tests/container"
base_image=localhost/drape-bookworm-base
image=localhost/drape:test
python=/usr/bin/python3 # Debian's, which sees python3-websockets
name="drape-container-test-$$"
container_made=false
failed_already=false
phase_name=""
phase_start=0
timings=()

fail() {
  echo "container test FAILED: $*" >&2
  failed_already=true
  exit 1
}

now() { date +%s.%N; }

# Ends the running phase (printing its duration) and starts the next one.
phase() {
  if [ -n "$phase_name" ]; then
    local took
    took="$(awk -v a="$phase_start" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }')"
    timings+=("$(printf '%-12s %7s s' "$phase_name" "$took")")
    echo "-- $phase_name: $took s"
  fi
  phase_name="${1:-}"
  phase_start="$(now)"
  if [ -n "$phase_name" ]; then echo "== $phase_name"; fi
}

# The HTTP status of a GET of URL $1 (curl may be missing; Python is here anyway).
http_status() {
  "$python" - "$1" << 'EOF'
import sys, urllib.error, urllib.request
try:
    with urllib.request.urlopen(sys.argv[1], timeout=10) as r:
        print(r.status)
except urllib.error.HTTPError as e:
    print(e.code)
except OSError as e:
    print(f"no answer ({e})")
EOF
}

on_exit() {
  local code=$?
  if $container_made; then
    if [ "$code" -ne 0 ]; then
      echo "-- the server's log:" >&2
      podman logs "$name" >&2 || true
    fi
    podman rm -f -t 0 "$name" > /dev/null 2>&1 || true
  fi
  if [ "$code" -ne 0 ] && ! $failed_already; then
    echo "container test FAILED: in phase ${phase_name:-setup}, a command exited with $code (see above)" >&2
  fi
  if [ "$code" -ne 0 ] && [ ${#timings[@]} -gt 0 ]; then
    echo "phase timings until the failure:" >&2
    printf '  %s\n' "${timings[@]}" >&2
  fi
}
trap on_exit EXIT

[ $# -eq 1 ] || fail "usage: test_container.sh WORK_DIR"
mkdir -p "$1" || fail "cannot make the work directory $1"
work="$(cd "$1" && pwd)"

phase install
[ "$(id -u)" -eq 0 ] || fail "this test runs as root (it installs packages, debootstraps and runs podman)"
bash "$root/scripts/install.sh" container ||
  fail "scripts/install.sh container could not install podman, runc, debootstrap and the Python client's packages"
"$python" -c "import websockets, numpy" 2> /dev/null || fail "$python cannot import websockets and numpy"

# podman works here with runc and explicit ulimits, set in a file of our own (nothing under /etc).
cat > "$work/containers.conf" << 'EOF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=4096:4096"]

[engine]
runtime = "runc"
EOF
export CONTAINERS_CONF="$work/containers.conf"

phase base-image
if podman image exists "$base_image"; then
  echo "reusing $base_image (podman rmi it to make it again)"
else
  echo "making $base_image: debootstrap of Debian 12 (minbase), then podman import"
  rootfs="$work/rootfs"
  rm -rf "$rootfs"
  debootstrap --variant=minbase bookworm "$rootfs" > "$work/debootstrap.log" 2>&1 ||
    { tail -n 20 "$work/debootstrap.log" >&2; fail "debootstrap of Debian 12 failed (log: $work/debootstrap.log)"; }
  # A machine whose HTTPS goes through an inspecting proxy trusts extra certificate authorities
  # (Debian keeps them in /usr/local/share/ca-certificates). The base image trusts the same
  # ones: the build stage's ca-certificates adds them to the system bundle, and npm is told to
  # use that bundle, as on such a machine.
  local_cas=(/usr/local/share/ca-certificates/*.crt)
  if [ -e "${local_cas[0]}" ]; then
    echo "the base image trusts this machine's ${#local_cas[@]} local certificate authorities"
    mkdir -p "$rootfs/usr/local/share/ca-certificates"
    cp "${local_cas[@]}" "$rootfs/usr/local/share/ca-certificates/"
    echo "cafile=/etc/ssl/certs/ca-certificates.crt" > "$rootfs/etc/npmrc"
  fi
  tar -C "$rootfs" -c . | podman import - "$base_image" || fail "podman import of the Debian 12 tree failed"
  rm -rf "$rootfs"
fi

phase build
# The docker format keeps HEALTHCHECK (the OCI format has no field for it and drops it).
# The whole output goes to build.log; the steps (and which came from the cache) are shown.
if ! podman build --network host --format docker --build-arg BASE="$base_image" \
  -f "$root/docker/Dockerfile" -t "$image" "$root" 2>&1 |
  tee "$work/build.log" | { grep --line-buffered -E 'STEP [0-9]+/|Using cache|^Successfully' || true; }; then
  tail -n 40 "$work/build.log" >&2
  fail "podman build of docker/Dockerfile failed (log: $work/build.log)"
fi
[ -n "$(podman image inspect --format '{{.Config.Healthcheck}}' "$image")" ] ||
  fail "the image has no HEALTHCHECK"
libs="$(podman run --rm --network host --no-healthcheck --entrypoint ldd "$image" /usr/local/bin/drape)" ||
  fail "ldd cannot read drape in the image"
! grep 'not found' <<< "$libs" || fail "drape needs libraries the image lacks"
echo "drape links $(awk '/=>/ { printf "%s ", $1 }' <<< "$libs")"

phase serve
port="$("$python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
echo "container $name on port $port"
# podman prints "unable to get systemd connection to add healthchecks" here: with no systemd,
# nothing runs the periodic check, so the loop below runs it.
podman run -d --name "$name" --network host -e DRAPE_PORT="$port" "$image" > /dev/null ||
  fail "podman run of $image failed"
container_made=true
deadline=$((SECONDS + 60))
until podman healthcheck run "$name" > /dev/null 2>&1; do
  [ "$(podman inspect --format '{{.State.Running}}' "$name")" = true ] || fail "the server exited before it was healthy"
  [ "$SECONDS" -lt "$deadline" ] || fail "the server was not healthy within 60 s"
  sleep 0.5
done
health="$(podman inspect --format '{{.State.Health.Status}}' "$name")"
[ "$health" = healthy ] || fail "podman inspect reports health \"$health\", not healthy"
uid="$(podman exec "$name" id -u)"
[ "$uid" != 0 ] || fail "the server runs as root"
echo "healthy, running as uid $uid"

phase http
for path in / /node_modules/three/build/three.module.js /node_modules/lil-gui/dist/lil-gui.esm.js; do
  status="$(http_status "http://127.0.0.1:$port$path")"
  [ "$status" = 200 ] || fail "GET $path answered $status, not 200"
  echo "GET $path: 200"
done

phase websocket
"$python" "$here/talk_to_server.py" "ws://127.0.0.1:$port/ws" || fail "the WebSocket session with the server failed"

phase headless
podman run --rm --network host --no-healthcheck "$image" run --seconds 0.5 --quiet ||
  fail "a headless drape run in the image failed"
podman run --rm --network host --no-healthcheck "$image" run --scene /usr/share/drape/scenes/flag.json --seconds 0.5 --quiet ||
  fail "a headless drape run of the image's flag scene failed"

phase stop
podman stop -t 10 "$name" > /dev/null || fail "podman stop failed"
code="$(podman inspect --format '{{.State.ExitCode}}' "$name")"
[ "$code" = 0 ] || fail "the server exited with $code on SIGTERM, not 0"
grep -q "drape serve: stopped" <<< "$(podman logs "$name" 2>&1)" || fail "the server's log has no clean stop"
echo "stopped on SIGTERM with exit code 0"

phase
echo "phase timings:"
printf '  %s\n' "${timings[@]}"
echo "container test passed"
