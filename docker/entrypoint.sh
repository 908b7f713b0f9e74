#!/bin/sh
# Entry point of the navsafe image: runs its arguments (a navsafe binary or
# fast-discovery-server) after deriving the DDS address from the environment.
#
# Fast DDS wants the Discovery Server as an IPv4 "address:port"
# (NAVSAFE_DISCOVERY_SERVER), but a compose service is known by its name: when
# NAVSAFE_DISCOVERY_HOST=name[:port] is set and NAVSAFE_DISCOVERY_SERVER is
# not, the name is resolved here (retrying for up to
# NAVSAFE_RESOLVE_TIMEOUT_S seconds, default 30, while the discovery
# container starts) and NAVSAFE_DISCOVERY_SERVER=ip:port is exported.
# Port defaults to 11811. Everything else (NAVSAFE_TRANSPORT,
# NAVSAFE_DOMAIN_ID, NAVSAFE_PARTITION, NAVSAFE_QOS_FILE) is read by the
# binaries themselves; see docs/deployment.md.
set -eu

if [ "$#" -eq 0 ]; then
  set -- navsafe-server --help
fi

if [ -n "${NAVSAFE_DISCOVERY_HOST:-}" ] && [ -z "${NAVSAFE_DISCOVERY_SERVER:-}" ]; then
  host="${NAVSAFE_DISCOVERY_HOST%%:*}"
  port="11811"
  case "$NAVSAFE_DISCOVERY_HOST" in
    *:*) port="${NAVSAFE_DISCOVERY_HOST##*:}" ;;
  esac
  deadline=$(( $(date +%s) + ${NAVSAFE_RESOLVE_TIMEOUT_S:-30} ))
  ip=""
  while :; do
    ip="$(getent ahostsv4 "$host" 2>/dev/null | awk 'NR == 1 { print $1 }')"
    [ -n "$ip" ] && break
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "navsafe-entrypoint: cannot resolve NAVSAFE_DISCOVERY_HOST '$host' to an IPv4 address" >&2
      exit 1
    fi
    sleep 1
  done
  NAVSAFE_DISCOVERY_SERVER="$ip:$port"
  export NAVSAFE_DISCOVERY_SERVER
  echo "navsafe-entrypoint: discovery server $host -> $NAVSAFE_DISCOVERY_SERVER" >&2
fi

exec "$@"
