#!/bin/sh
# tests/chaos/chaos.sh BIN - `make chaos`: tests/chaos/chaos.py against the binary (a few
# minutes; not part of `make test`). Needs python3 (standard library only); the disk-full
# phase needs root (a tmpfs mount) and is skipped otherwise.
command -v python3 >/dev/null 2>&1 || { [ "$(id -u)" = 0 ] && apt-get install -y -qq python3 >/dev/null; }
exec python3 "$(dirname "$0")/chaos.py" "${1:-build/aerotether}"
