#!/usr/bin/env bash
# Debian packages the tests need beyond Python: libtbb12 for the ecos co-simulation engine
# (the ecospy wheel's native library and command line link it), valgrind (the reliability
# tests check the FMU binaries for memory errors up to the exit of the process), a C compiler
# (the FMUs' C, and the master is tested against FMUs written in C), mingw-w64 (the standalone
# FMUs' Windows binaries) and wine64 (which runs them, headless, under a host built by mingw).
# Installed when missing and running as root; otherwise a warning (those tests then skip locally,
# and fail in CI).
set -euo pipefail
missing=()
ldconfig -p 2>/dev/null | grep -q 'libtbb\.so\.12 ' || missing+=(libtbb12)
command -v valgrind >/dev/null || missing+=(valgrind)
command -v "${CC:-gcc}" >/dev/null || command -v cc >/dev/null || missing+=(gcc libc6-dev)
command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
[ -x /usr/lib/wine/wine64 ] || command -v wine64 >/dev/null || missing+=(wine64)
if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
else
    echo "warning: missing Debian packages: ${missing[*]} (apt-get install ${missing[*]}); the tests that need them will be skipped" >&2
fi
