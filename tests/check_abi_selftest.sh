#!/bin/sh
# Usage: sh check_abi_selftest.sh LIBFILE SOURCE_DIR
#
# The abidiff guard (check_abi.sh abidiff) decides right on this library:
# it is run against doctored copies of abi/flame3d-0.1.abi, each describing a
# "released" ABI that differs from the library in one known way:
#   addition   the baseline lacks flame_state_hash -> the library adds it: PASS
#   growth     the baseline's flame_stats ends before `time` -> the library
#              appended a field, allowed by abi/flame3d.abignore:        PASS
#   removal    the baseline has a function the library lacks:             FAIL
#   retype     the baseline's flame_step takes float dt, the library's
#              double (abidiff only flags this "4", a change):            FAIL
# The cases hold whether or not the library versions its symbols
# (src/flame3d.map): check_abi.sh compares both sides as an unversioned 0.1
# binary binds, which is what makes 'retype' fail against a versioned library.
# Exit 0 when all four are decided as above, 1 otherwise, 77 when the library
# has no debug info (as check_abi.sh), 2 on bad usage.
set -u

if [ $# -ne 2 ]; then
    echo "usage: sh $0 LIBFILE SOURCE_DIR" >&2
    exit 2
fi
lib=$1 src=$2
check="$src/tests/check_abi.sh"
base="$src/abi/flame3d-0.1.abi"
suppr="$src/abi/flame3d.abignore"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/check_abi_selftest.XXXXXX") || exit 2
trap 'rm -rf "$tmp"' EXIT HUP INT TERM

# Type ids of double and float in the baseline (hash ids: stable).
id_of() { sed -n "s/.*<type-decl name='$1' size-in-bits='[0-9]*' id='\([^']*\)'.*/\1/p" "$base" | head -n 1; }
double_id=$(id_of double)
float_id=$(id_of float)
if [ -z "$double_id" ] || [ -z "$float_id" ]; then
    echo "check_abi_selftest: no double/float type ids in $base" >&2
    exit 1
fi

# addition: drop flame_state_hash's symbol and declaration.
awk '/<elf-symbol name=.flame_state_hash./ { next }
     /<function-decl name=.flame_state_hash./ { skip = 1 }
     skip { if (/<\/function-decl>/) skip = 0; next }
     { print }' "$base" >"$tmp/addition.abi"

# growth: flame_stats as if `time` were not there yet (40 bytes).
awk '/<class-decl name=.flame_stats./ { in_stats = 1; sub(/size-in-bits=.384./, "size-in-bits='"'"'320'"'"'") }
     in_stats && /<data-member .*layout-offset-in-bits=.320./ { drop = 1 }
     drop { if (/<\/data-member>/) drop = 0; next }
     in_stats && /<\/class-decl>/ { in_stats = 0 }
     { print }' "$base" >"$tmp/growth.abi"

# removal: a copy of flame_step, renamed, that the library does not have.
awk '/<elf-symbol name=.flame_step./ { print; gsub(/flame_step/, "flame_removed_in_selftest") }
     /<function-decl name=.flame_step./ { grab = 1 }
     grab { block = block $0 "\n" }
     grab && /<\/function-decl>/ { grab = 0; print block; gsub(/flame_step/, "flame_removed_in_selftest", block); printf "%s", block; block = ""; next }
     grab { next }
     { print }' "$base" >"$tmp/removal.abi"

# retype: flame_step's dt as float.
awk -v d="$double_id" -v f="$float_id" '
     /<function-decl name=.flame_step./ { in_step = 1 }
     in_step && /name=.dt./ { sub("type-id=." d ".", "type-id='"'"'" f "'"'"'") }
     in_step && /<\/function-decl>/ { in_step = 0 }
     { print }' "$base" >"$tmp/retype.abi"

# The four abidiff runs at once (each takes a second or two).
cases="addition:0 growth:0 removal:1 retype:1"
for case in $cases; do
    name=${case%%:*}
    if cmp -s "$base" "$tmp/$name.abi"; then
        echo "check_abi_selftest: could not doctor the baseline for '$name'" >&2
        exit 1
    fi
    ( sh "$check" abidiff "$lib" "$tmp/$name.abi" "$src/include" "$suppr" >"$tmp/$name.out" 2>&1
      echo $? >"$tmp/$name.rc" ) &
done
wait

status=0
for case in $cases; do
    name=${case%%:*}
    want=${case#*:}
    rc=$(cat "$tmp/$name.rc")
    if [ "$rc" -eq 77 ]; then
        cat "$tmp/$name.out"
        exit 77
    fi
    if [ "$rc" -ne "$want" ]; then
        echo "check_abi_selftest: '$name' gave exit $rc, expected $want:" >&2
        sed 's/^/    /' "$tmp/$name.out" >&2
        status=1
    else
        echo "check_abi_selftest: '$name' -> exit $rc as expected ($(head -n 1 "$tmp/$name.out"))"
    fi
done
grep -q "flame_state_hash" "$tmp/addition.out" ||
    { echo "check_abi_selftest: the addition was not listed" >&2; status=1; }
exit $status
