#!/usr/bin/env bash
# Builds the container image with podman from local base images (made here by debootstrap, so
# no registry image is needed), runs it, and smoke-tests every endpoint of the service. Needs
# root (run it with sudo), podman and debootstrap (Debian packages) and the Rust toolchain of
# the user who called sudo, which the build stage mounts. Slow the first time (two
# debootstraps); it stays out of CI.
set -euo pipefail
cd "$(dirname "$0")/.."

# Under sudo, $HOME is root's: the toolchain is the calling user's (rustup's defaults there).
caller_home=$(getent passwd "${SUDO_USER:-$(id -un)}" | cut -d: -f6)
RUSTUP_HOME=${RUSTUP_HOME:-$caller_home/.rustup}
CARGO_HOME=${CARGO_HOME:-$caller_home/.cargo}
[ -d "$RUSTUP_HOME/toolchains" ] || { echo "no Rust toolchain in $RUSTUP_HOME (set RUSTUP_HOME and CARGO_HOME)"; exit 1; }

BUILD_BASE=localhost/gustlimit-build-base:bookworm
RUNTIME_BASE=localhost/gustlimit-runtime-base:bookworm
IMAGE=localhost/gustlimit:smoke
PORT=${PORT:-18181}

base_image() { # name, extra packages
  if ! podman image exists "$1"; then
    local rootfs
    rootfs=$(mktemp -d)
    debootstrap --variant=minbase ${2:+--include="$2"} bookworm "$rootfs" >/dev/null
    tar -C "$rootfs" -c . | podman import - "$1" >/dev/null
    rm -rf "$rootfs"
  fi
}
base_image "$BUILD_BASE" gcc,libc6-dev,ca-certificates
base_image "$RUNTIME_BASE" ""

podman build --format docker --isolation chroot --network host \
  --volume "$RUSTUP_HOME:/usr/local/rustup:ro" \
  --volume "$CARGO_HOME:/usr/local/cargo" \
  --build-arg RUST_IMAGE="$BUILD_BASE" --build-arg RUNTIME_IMAGE="$RUNTIME_BASE" \
  --tag "$IMAGE" .

podman rm -f gustlimit-smoke >/dev/null 2>&1 || true
# Some sandboxes forbid the OCI runtime's setrlimit calls; there, run the image's own
# filesystem (binary, libraries, config, user) under chroot instead of `podman run`.
if podman run --detach --cgroups=disabled --ulimit host --name gustlimit-smoke --network host \
    -e GUSTLIMIT_SERVER__PORT="$PORT" "$IMAGE" >/dev/null 2>/tmp/gustlimit-smoke.err; then
  mode=podman
  trap 'podman rm -f gustlimit-smoke >/dev/null 2>&1 || true' EXIT
  in_image() { podman exec gustlimit-smoke "$@"; }
else
  echo "podman run is not possible here ($(tail -1 /tmp/gustlimit-smoke.err)); running the image's filesystem under chroot"
  mode=chroot
  rootfs=$(mktemp -d)
  chmod 755 "$rootfs"
  cid=$(podman create "$IMAGE")
  podman export "$cid" | tar -C "$rootfs" -x
  podman rm "$cid" >/dev/null
  # The image's ENV, which chroot does not apply.
  GUSTLIMIT_SERVER__PORT="$PORT" GUSTLIMIT_LOG__FORMAT=json GUSTLIMIT_FLEET__DIR=/etc/gustlimit/vehicles \
    chroot --userspec=10001:10001 "$rootfs" /usr/local/bin/gustlimit serve --config /etc/gustlimit/config.toml &
  pid=$!
  trap 'kill -TERM $pid 2>/dev/null || true; rm -rf "$rootfs"' EXIT
  in_image() { GUSTLIMIT_SERVER__PORT="$PORT" chroot --userspec=10001:10001 "$rootfs" "$@"; }
fi

base="http://127.0.0.1:$PORT"
for _ in $(seq 50); do curl -fs "$base/healthz" >/dev/null && break; sleep 0.2; done

check() { # method path body expected-status
  local code
  code=$(curl -s -o /tmp/gustlimit-smoke.out -w '%{http_code}' -X "$1" "$base$2" ${3:+-H 'content-type: application/json' -d "$3"})
  if [ "$code" != "$4" ]; then echo "FAIL $1 $2: $code (expected $4)"; cat /tmp/gustlimit-smoke.out; exit 1; fi
  echo "ok   $1 $2 -> $code"
}
check GET /healthz "" 200
check GET /readyz "" 200
check GET /vehicles "" 200
grep -q '"name":"xu-guo-truck"' /tmp/gustlimit-smoke.out   # loaded from /etc/gustlimit/vehicles
check GET / "" 200
check GET /openapi.json "" 200
check GET /docs/ "" 200
check POST /accident-speed '{"gust_speed_ms": 20}' 200
grep -q '"accident_speed_kmh":80.0' /tmp/gustlimit-smoke.out
check POST /simulate '{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 50}}' 200
check POST /sweep '{"gust_speeds_ms": [15, 25]}' 200
check POST '/sweep?format=svg' '{"gust_speeds_ms": [15, 25]}' 200
check POST /speed-limits '{"gust_ladder": [10, 20, 30]}' 200
grep -q '"status":"closed"' /tmp/gustlimit-smoke.out
check POST /accident-probability '{"gust_speed_ms": 25, "seeds": 4, "road": {"class": "good"}}' 200
check POST /crossing-probability '{"gust_speed_ms": 20, "road": {"class": "good"}, "speeds": {"min_speed_kmh": 60, "count": 9}}' 200
check POST /characteristic-wind '{"vehicle_speeds_kmh": [40, 80]}' 200
check POST /accident-speed '{"gust_speed_ms": -1}' 422
check GET /metrics "" 200
in_image /usr/local/bin/gustlimit healthcheck --config /etc/gustlimit/config.toml && echo "ok   healthcheck through the binary"
if [ "$mode" = podman ]; then
  [ "$(podman exec gustlimit-smoke id -u)" != 0 ] && echo "ok   runs as a non-root user"
  podman stop --time 10 gustlimit-smoke >/dev/null
  echo "exit code after SIGTERM: $(podman inspect gustlimit-smoke --format '{{.State.ExitCode}}')"
else
  [ "$(ps -o uid= -p "$pid" | tr -d ' ')" = 10001 ] && echo "ok   runs as user 10001"
  kill -TERM "$pid"
  status=0
  wait "$pid" || status=$?
  echo "exit code after SIGTERM: $status"
  [ "$status" = 0 ]
fi
# The binary is stripped: no symbol table left.
cid=$(podman create "$IMAGE")
podman cp "$cid:/usr/local/bin/gustlimit" /tmp/gustlimit-image-bin
podman rm "$cid" >/dev/null
if readelf -S /tmp/gustlimit-image-bin | grep -q '\.symtab'; then echo "FAIL the image's binary is not stripped"; exit 1; fi
echo "ok   the binary is stripped ($(stat -c %s /tmp/gustlimit-image-bin) bytes)"
podman image inspect "$IMAGE" --format '{{.Config.Healthcheck.Test}}' | grep -q healthcheck \
  && echo "ok   the image keeps its HEALTHCHECK (built with --format docker)"
echo "image size: $(podman image inspect "$IMAGE" --format '{{.Size}}') bytes"
echo "container smoke test passed ($mode)"
