#!/usr/bin/env bash
# Debian packages the tests need beyond Python: libtbb12 for the ecos co-simulation engine
# (the ecospy wheel's native library and command line link it). Installed when missing and
# running as root; otherwise a warning (the interop tests then skip locally, and fail in CI).
set -euo pipefail
if ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12 '; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libtbb12
else
    echo "warning: libtbb12 is missing (Debian: apt-get install libtbb12); the ecos interop tests will be skipped" >&2
fi
