#!/usr/bin/env bash
# Scaling out, shown: two instances of the release binary behind a real load balancer (Debian's
# nginx, round robin, on loopback), a live posting sequence driven through it with the state
# passed from answer to call, and the same sequence sent to one instance alone. Every call must
# alternate instances through the balancer, and both runs must give the same answers, byte for
# byte but for nothing: the state travels with the calls, so any replica can answer any call.
# Then replicas sharing one PostgreSQL database behind the same balancer (tests/scaling/replicas.py):
# readings alternated between them, one killed mid-stream, both restarted in a gale. Installs
# nginx-light when missing; runs itself under tests/store/postgres.sh (Debian's server on a
# loopback port) when no database is given.
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ -z "${GUSTLIMIT_TEST_POSTGRES_URL:-}" ]; then
  exec bash tests/store/postgres.sh bash tests/scaling/load_balancer.sh
fi
# Not for the instances: they would read a GUSTLIMIT_ variable as configuration and refuse it.
PG_URL=$GUSTLIMIT_TEST_POSTGRES_URL
unset GUSTLIMIT_TEST_POSTGRES_URL
A=${PORT_A:-18221}; B=${PORT_B:-18222}; LB=${PORT_LB:-18220}; R=${PORT_REF:-18223}
if ! command -v nginx >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends nginx-light >/dev/null
fi
NGINX=$(command -v nginx || echo /usr/sbin/nginx)
work=$(mktemp -d)
pids=()
cleanup() {
  [ -f "$work/nginx.pid" ] && kill -TERM "$(cat "$work/nginx.pid")" 2>/dev/null || true
  kill -TERM "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
# The replicas share the key of the live states (a token issued by one is taken by the other);
# behind the balancer every connection is nginx's, so the per-client bound is nginx's own
# (limit_conn below) and the service's is off.
key=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
for port in $A $B; do
  GUSTLIMIT_SERVER__BIND=127.0.0.1 GUSTLIMIT_SERVER__PORT=$port GUSTLIMIT_LOG__LEVEL=warn \
    GUSTLIMIT_SITES__STATE_KEY=$key GUSTLIMIT_SERVER__MAX_CONNECTIONS_PER_CLIENT=0 \
    GUSTLIMIT_STORE__PATH="$work/store.sqlite3" \
    target/release/gustlimit serve &
  pids+=($!)
done
cat >"$work/nginx.conf" <<CONF
worker_processes 1;
pid $work/nginx.pid;
error_log $work/error.log warn;
events { worker_connections 64; }
http {
  access_log off;
  client_body_temp_path $work/body;
  proxy_temp_path $work/proxy;
  fastcgi_temp_path $work/fastcgi;
  uwsgi_temp_path $work/uwsgi;
  scgi_temp_path $work/scgi;
  upstream gustlimit { server 127.0.0.1:$A; server 127.0.0.1:$B; }
  # One client address holds at most 64 connections through the balancer, as the service's own
  # server.max_connections_per_client would without it.
  limit_conn_zone \$binary_remote_addr zone=perclient:1m;
  server {
    listen 127.0.0.1:$LB;
    limit_conn perclient 64;
    location / {
      proxy_pass http://gustlimit;
      proxy_http_version 1.1;
      proxy_set_header Connection "";
      add_header X-Upstream \$upstream_addr always;
    }
  }
}
CONF
"$NGINX" -p "$work" -c "$work/nginx.conf"
# Ready once the sites' tables are computed (a few seconds after start-up).
for port in $A $B $LB; do
  for _ in $(seq 600); do curl -fs "http://127.0.0.1:$port/readyz" >/dev/null 2>&1 && break; sleep 0.1; done
done
python3 tests/scaling/live_sequence.py "http://127.0.0.1:$LB" "http://127.0.0.1:$A" "127.0.0.1:$A" "127.0.0.1:$B"
# The replicas of the live sequence stop; replicas.py starts its own on the same ports.
kill -TERM "${pids[@]}"
wait "${pids[@]}" 2>/dev/null || true
pids=()
python3 tests/scaling/replicas.py target/release/gustlimit "http://127.0.0.1:$LB" $A $B $R \
  "$PG_URL" "$work"
