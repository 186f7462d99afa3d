#!/usr/bin/env bash
# Debian packages the tests need beyond Python: libtbb12 for the ecos co-simulation engine
# (the ecospy wheel's native library and command line link it) and valgrind (the reliability
# tests check the FMU binaries for memory errors up to the exit of the process) and a C compiler
# (the master is tested against an FMU written in C, compiled in the tests). Installed when
# missing and running as root; otherwise a warning (those tests then skip locally, and fail in CI).
set -euo pipefail
missing=()
ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12 ' || missing+=(libtbb12)
command -v valgrind >/dev/null || missing+=(valgrind)
command -v "${CC:-gcc}" >/dev/null || command -v cc >/dev/null || missing+=(gcc libc6-dev)
if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
else
    echo "warning: missing Debian packages: ${missing[*]} (apt-get install ${missing[*]}); the tests that need them will be skipped" >&2
fi
