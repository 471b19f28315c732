#!/bin/sh
# Usage: sh check_symbols.sh LIBFILE [HEADER]
#
# The shared library exports the C API and nothing else: every defined dynamic
# symbol of LIBFILE is flame_*, and every function HEADER declares with
# FLAME_API is among them. HEADER defaults to ../include/flame3d.h next to
# this script. Needs nm from binutils. Exits 1 on a failure, 2 on bad usage.
#
# What nm -D --defined-only shows, and why nothing else is allowed: with GCC
# and GNU ld on Linux, the linker's own _init/_fini are not dynamic symbols
# (they are reached through DT_INIT/DT_FINI). src/flame3d.map names a version
# node per release (FLAME_0.1, FLAME_0.2, ...), and each node shows up as an
# absolute symbol "A FLAME_x.y": those, and only those, are allowed besides
# flame_*. Any other symbol appearing would be a change of the ABI, to be
# looked at, not ignored: it fails here. What is stripped is only nm's
# display of a symbol's version, "name@VER" or "name@@VER", which is part of
# how nm prints the one symbol, not another symbol.
set -u

if [ $# -lt 1 ] || [ $# -gt 2 ]; then
    echo "usage: sh $0 LIBFILE [HEADER]" >&2
    exit 2
fi
lib=$1
if [ $# -eq 2 ]; then
    header=$2
else
    header=$(dirname "$0")/../include/flame3d.h
fi
if [ ! -f "$lib" ]; then
    echo "check_symbols: no library file $lib" >&2
    exit 2
fi
if [ ! -f "$header" ]; then
    echo "check_symbols: no header $header" >&2
    exit 2
fi
if ! command -v nm >/dev/null 2>&1; then
    echo "check_symbols: nm (binutils) not found" >&2
    exit 2
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/check_symbols.XXXXXX") || exit 2
trap 'rm -rf "$tmp"' EXIT HUP INT TERM

# "ADDRESS TYPE NAME" (undefined and weak-undefined ones are not listed with
# --defined-only). Keep the name, less a version suffix.
if ! nm -D --defined-only "$lib" >"$tmp/nm.out" 2>"$tmp/nm.err"; then
    echo "check_symbols: nm -D --defined-only $lib failed:" >&2
    cat "$tmp/nm.err" >&2
    exit 1
fi
awk 'NF >= 2 { name = $NF; sub(/@.*/, "", name);
              if ($(NF-1) == "A" && name ~ /^FLAME_[0-9]+\.[0-9]+$/) next;  # version nodes
              print name }' "$tmp/nm.out" |
    sort -u >"$tmp/exported"

# The API: the function name on each line that starts with FLAME_API (the
# #define lines start with #define and are not matched).
sed -n 's/^FLAME_API[^(]*[^A-Za-z0-9_]\([A-Za-z_][A-Za-z0-9_]*\)[[:space:]]*(.*/\1/p' "$header" |
    sort -u >"$tmp/expected"

status=0
if [ ! -s "$tmp/expected" ]; then
    echo "check_symbols: no FLAME_API declarations found in $header" >&2
    status=1
fi
if [ ! -s "$tmp/exported" ]; then
    echo "check_symbols: $lib exports no symbols" >&2
    status=1
fi

offenders=$(grep -v '^flame_' "$tmp/exported" || true)
if [ -n "$offenders" ]; then
    echo "check_symbols: $lib exports symbols that are not flame_*:" >&2
    printf '  %s\n' $offenders >&2
    status=1
fi

missing=$(comm -23 "$tmp/expected" "$tmp/exported")
if [ -n "$missing" ]; then
    echo "check_symbols: $lib does not export these functions of $header:" >&2
    printf '  %s\n' $missing >&2
    status=1
fi

# flame_* symbols the header does not declare: exported by the map's pattern
# but not part of the API.
extra=$(comm -13 "$tmp/expected" "$tmp/exported" | grep '^flame_' || true)
if [ -n "$extra" ]; then
    echo "check_symbols: $lib exports flame_* symbols that $header does not declare:" >&2
    printf '  %s\n' $extra >&2
    status=1
fi

if [ $status -eq 0 ]; then
    n_exported=$(wc -l <"$tmp/exported")
    n_expected=$(wc -l <"$tmp/expected")
    echo "check_symbols: $n_exported symbols, all flame_*;" \
        "all $n_expected FLAME_API functions present"
fi
exit $status
