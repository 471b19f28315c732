#!/bin/sh
# The ABI guard of libflame3d (issue 6). Three modes:
#
#   sh check_abi.sh symbols LIBFILE LISTFILE [--update]
#       The dynamic symbols LIBFILE defines (nm -D --defined-only: each name
#       with its symbol version, name@@DEFAULT or name@OLD, and the version
#       nodes of src/flame3d.map; sorted in the C locale) must equal LISTFILE
#       (abi/flame3d.symbols), line for line. Any difference fails: an added
#       symbol is a decision to record, a removed one (or a removed old
#       version) breaks every binary that uses it. --update rewrites LISTFILE
#       from LIBFILE instead of checking.
#
#   sh check_abi.sh abidiff LIBFILE BASELINE HEADERS_DIR SUPPRESSIONS
#       abidiff (libabigail) of BASELINE (abi/flame3d-0.1.abi, the released
#       ABI as abidw wrote it) against LIBFILE, which must have DWARF debug
#       info (a RelWithDebInfo or Debug build; make test builds RelWithDebInfo).
#       Types not defined in HEADERS_DIR (the library's internals behind the
#       opaque flame_t) are private and ignored; SUPPRESSIONS
#       (abi/flame3d.abignore) allows flame_config and flame_stats to grow at
#       the end. The library is read with abidw and compared as a binary
#       linked against the baseline binds to it (each name's oldest symbol
#       version). Passes when nothing changed or when the only changes are
#       additions (printed: that is the record of what this build adds to the
#       released ABI). Fails on abidiff's error bits (1, 2), on its
#       ABI_INCOMPATIBLE_CHANGE bit (8: a removed function or variable) and
#       also on any changed function or variable that survives the
#       suppressions: abidiff only sets bit 4 for a parameter retyped from
#       double to float or a member of flame_camera moved, and those break old
#       binaries just as surely.
#
#   sh check_abi.sh baseline LIBFILE HEADERS_DIR OUTFILE
#       Write OUTFILE with abidw using the options the baseline was made with.
#       Run it on a RelWithDebInfo build of a release's tag, once per release.
#
# Exit: 0 pass, 1 fail, 2 usage or a missing tool, 77 skipped (no debug info).
set -u

usage() {
    sed -n '2,/^# Exit:/p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

need() {
    if ! command -v "$1" >/dev/null 2>&1; then
        echo "check_abi: $1 not found; install the Debian package $2 (make deps does)" >&2
        exit 2
    fi
}

# unversion IN.abi OUT.abi: each symbol name's oldest version (sort -V)
# renamed to the bare name, in the symbol table and in elf-symbol-id; the
# other versions left as they are. A file without versions is copied as is.
unversion() {
    sed -n "s/.*<elf-symbol name='\([^']*\)' version='\([^']*\)'.*/\1 \2/p" "$1" |
        sort -k1,1 -k2,2V | awk '!seen[$1]++' >"$2.oldest"
    awk 'FILENAME == ARGV[1] { oldest[$1] = $2; next }
         /<elf-symbol name=/ {
             n = $0; sub(/.*<elf-symbol name=./, "", n); sub(/[^A-Za-z0-9_].*/, "", n)
             v = $0
             if (sub(/.* version=./, "", v)) {
                 sub(/[^A-Za-z0-9_.].*/, "", v)
                 if (oldest[n] == v) sub(/ version=.[^ ]* is-default-version=.[a-z]*./, "")
             }
         }
         /elf-symbol-id=/ {
             id = $0; sub(/.*elf-symbol-id=./, "", id); sub(/[^A-Za-z0-9_@.].*/, "", id)
             n = id; sub(/@.*/, "", n); v = id; sub(/^[^@]*@+/, "", v)
             if (n != id && oldest[n] == v)
                 sub("elf-symbol-id=." id ".", "elf-symbol-id='"'"'" n "'"'"'")
         }
         { print }' "$2.oldest" "$1" >"$2"
    rm -f "$2.oldest"
}

[ $# -ge 1 ] || usage
mode=$1
shift

# The exact abidw options of abi/flame3d-*.abi: no build paths, short source
# locations, type ids by hash (so a regenerated file differs only where the
# ABI does), only what the exported functions reach, private types dropped.
ABIDW_OPTS="--no-corpus-path --no-comp-dir-path --short-locs --type-id-style hash \
--exported-interfaces-only --drop-private-types"

case $mode in
symbols)
    [ $# -eq 2 ] || [ $# -eq 3 ] || usage
    lib=$1 list=$2 update=${3:-}
    [ -z "$update" ] || [ "$update" = "--update" ] || usage
    need nm binutils
    [ -f "$lib" ] || { echo "check_abi: no library file $lib" >&2; exit 2; }
    tmp=$(mktemp "${TMPDIR:-/tmp}/check_abi.XXXXXX") || exit 2
    trap 'rm -f "$tmp"' EXIT HUP INT TERM
    if ! nm -D --defined-only "$lib" >"$tmp.nm" 2>&1; then
        echo "check_abi: nm -D --defined-only $lib failed:" >&2
        cat "$tmp.nm" >&2
        rm -f "$tmp.nm"
        exit 1
    fi
    # "ADDRESS TYPE NAME[@VERSION|@@VERSION]": keep NAME with its version, as
    # the version is part of what a binary binds to (flame_config_init@FLAME_0.1
    # and flame_config_init@@FLAME_0.2 are two symbols); the version nodes
    # themselves ("A FLAME_0.1") are listed too.
    awk 'NF >= 2 { print $NF }' "$tmp.nm" | LC_ALL=C sort -u >"$tmp"
    rm -f "$tmp.nm"
    if [ "$update" = "--update" ]; then
        cp "$tmp" "$list" || exit 1
        echo "check_abi: wrote $(wc -l <"$list") symbols of $lib to $list"
        exit 0
    fi
    [ -f "$list" ] || { echo "check_abi: no symbol list $list" >&2; exit 2; }
    if diff -u "$list" "$tmp" >"$tmp.diff"; then
        echo "check_abi: the $(wc -l <"$list") exported symbols match $list"
        rm -f "$tmp.diff"
        exit 0
    fi
    echo "check_abi: the symbols $lib exports differ from $list" >&2
    echo "(- only in the committed list: removed, which breaks binaries using them;" >&2
    echo " + only in the library: added):" >&2
    tail -n +3 "$tmp.diff" | grep '^[-+]' >&2
    rm -f "$tmp.diff"
    cat >&2 <<EOF

If this change of the ABI is on purpose (a new FLAME_API function, say), record
it by updating the committed list and commit that with the change:
    sh $0 symbols $lib $list --update
(or: nm -D --defined-only LIB | awk 'NF >= 2 {print \$NF}' | LC_ALL=C sort -u > $list).
Removing or renaming an exported function needs a new major version (SOVERSION).
EOF
    exit 1
    ;;

abidiff)
    [ $# -eq 4 ] || usage
    lib=$1 baseline=$2 headers=$3 suppr=$4
    need abidiff abigail-tools
    need readelf binutils
    for f in "$lib" "$baseline" "$suppr"; do
        [ -f "$f" ] || { echo "check_abi: no file $f" >&2; exit 2; }
    done
    [ -d "$headers" ] || { echo "check_abi: no headers directory $headers" >&2; exit 2; }
    if ! readelf -S "$lib" 2>/dev/null | grep -q '\.debug_info'; then
        echo "check_abi: SKIP: $lib has no DWARF debug info, which abidiff needs;" \
            "build with -DCMAKE_BUILD_TYPE=RelWithDebInfo (make test does)" >&2
        exit 77
    fi
    need abidw abigail-tools
    tmp=$(mktemp "${TMPDIR:-/tmp}/check_abi.XXXXXX") || exit 2
    trap 'rm -f "$tmp" "$tmp.abi" "$tmp.seen.abi" "$tmp.base.abi"' EXIT HUP INT TERM
    # The library's ABI as abidw writes it (the baseline's options). Both it
    # and the baseline are then put in the terms of a binary linked before
    # symbol versioning: such a binary's references carry no version and the
    # dynamic linker binds each to the name's oldest version (src/flame3d.map:
    # FLAME_0.1, so that flame_config_init is 0.1's). abidiff matches
    # functions by symbol id, and an unversioned 'flame_step' (0.1's baseline)
    # against 'flame_step@@FLAME_0.1' is neither reported removed nor its
    # types compared; so in both files the oldest version of each name
    # becomes the bare name, and newer versions keep theirs (additions).
    # shellcheck disable=SC2086
    if ! abidw $ABIDW_OPTS --headers-dir "$headers" "$lib" >"$tmp.abi" 2>"$tmp"; then
        echo "check_abi: abidw $lib failed:" >&2
        cat "$tmp" >&2
        exit 1
    fi
    unversion "$tmp.abi" "$tmp.seen.abi"
    unversion "$baseline" "$tmp.base.abi"
    abidiff --no-default-suppression --suppressions "$suppr" \
        --headers-dir1 "$headers" --headers-dir2 "$headers" \
        "$tmp.base.abi" "$tmp.seen.abi" >"$tmp" 2>&1
    rc=$?
    base=$(basename "$baseline")
    if [ $rc -eq 0 ]; then
        echo "check_abi: no ABI change against $base"
        exit 0
    fi
    if [ $((rc & 3)) -ne 0 ]; then
        echo "check_abi: abidiff failed (exit $rc: error or usage):" >&2
        cat "$tmp" >&2
        exit 1
    fi
    if [ $((rc & 8)) -ne 0 ]; then
        echo "check_abi: INCOMPATIBLE ABI change against $base (abidiff exit $rc):" >&2
        cat "$tmp" >&2
        echo "Old binaries would fail to load or misbehave. Restore the removed or" \
            "changed interface, or make it a new major version with a new baseline." >&2
        exit 1
    fi
    # Bit 4 alone: additions, or changes abidiff cannot prove incompatible.
    # Count removed and changed entries in its summaries, e.g.
    #   Functions changes summary: 0 Removed, 1 Changed (3 filtered out), 2 Added functions
    #   Function symbols changes summary: 0 Removed, 1 Added function symbol not referenced ...
    bad=$(awk '/changes summary:/ {
                   for (i = 1; i < NF; ++i)
                       if ($(i + 1) ~ /^(Removed|Changed)/) n += $i
               }
               END { print n + 0 }' "$tmp")
    if [ "$bad" -ne 0 ]; then
        echo "check_abi: ABI change against $base that is not an addition" \
            "(abidiff exit $rc, $bad removed or changed):" >&2
        cat "$tmp" >&2
        cat >&2 <<EOF
A changed parameter, return type or struct layout breaks binaries built
against the released header. Add a new function or append a field to
flame_config / flame_stats instead (abi/flame3d.abignore allows that), or, for
a deliberate break, bump the major version and write a new baseline:
    sh $0 baseline LIB $headers abi/flame3d-MAJOR.MINOR.abi
EOF
        exit 1
    fi
    echo "check_abi: compatible with $base; additions since that release:"
    cat "$tmp"
    exit 0
    ;;

baseline)
    [ $# -eq 3 ] || usage
    lib=$1 headers=$2 out=$3
    need abidw abigail-tools
    # shellcheck disable=SC2086
    abidw $ABIDW_OPTS --headers-dir "$headers" "$lib" >"$out" || exit 1
    echo "check_abi: wrote $out"
    exit 0
    ;;

*)
    usage
    ;;
esac
