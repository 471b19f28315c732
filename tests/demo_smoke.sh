#!/bin/sh
# The demo runs with both renderers and both presets, writes PNG frames and a
# contact sheet, and refuses bad options with exit 2 and a message naming them.
#
#   sh demo_smoke.sh DEMO_BINARY OUTDIR
set -eu

if [ $# -ne 2 ]; then
    echo "usage: sh demo_smoke.sh DEMO_BINARY OUTDIR" >&2
    exit 2
fi
demo=$1
out=$2
failures=0

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# The 8-byte PNG signature: 89 50 4e 47 0d 0a 1a 0a.
is_png() {
    [ -f "$1" ] && [ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = "89504e470d0a1a0a" ]
}

rm -rf "$out"
mkdir -p "$out"

# run NAME ARGS...: a good run writes frames 0 and 30 and the sheet.
run() {
    name=$1
    shift
    log=$out/$(echo "$name" | tr / _)
    rc=0
    "$demo" --frames 31 --size 96x64 --out "$out/$name" "$@" \
        >"$log.stdout" 2>"$log.stderr" || rc=$?
    if [ "$rc" -ne 0 ]; then
        fail "$name: exit $rc, expected 0"
        cat "$log.stderr" >&2 || true
        return 0
    fi
    for f in frame_0000.png frame_0030.png sheet.png; do
        is_png "$out/$name/$f" || fail "$name: $f missing or not a PNG"
    done
    [ ! -e "$out/$name/frame_0031.png" ] || fail "$name: wrote more than 31 frames"
    grep -q "^frame 0030 " "$log.stdout" || fail "$name: no progress line for frame 30"
    echo "ok: $name"
}

run gl --renderer gl
run cpu --renderer cpu
run bonfire --preset bonfire
# --out makes missing parents, like mkdir -p.
run nested/deeper --renderer cpu --fps 48 --seed 3
# --threads: the same frames as one thread, byte for byte.
run threads --renderer cpu --fps 48 --seed 3 --threads 3
cmp "$out/nested/deeper/frame_0030.png" "$out/threads/frame_0030.png" ||
    fail "--threads 3: frame 30 differs from one thread's"

# --scene FILE: a scene file instead of a preset; a bad one is refused with
# the parser's line and column, exit 1; a missing file names it, exit 1.
printf 'base = "candle"\neffects = ["buoyancy", "wind"]\n[params]\nwind.x = 0.5\n' >"$out/good.toml"
run scene --scene "$out/good.toml"
printf 'base = "candle"\n\nbogus = 1\n' >"$out/bad.toml"
rc=0
"$demo" --frames 2 --size 16x16 --scene "$out/bad.toml" --out "$out/badscene" >/dev/null 2>"$out/badscene.err" || rc=$?
[ "$rc" -eq 1 ] || fail "--scene bad.toml: exit $rc, expected 1"
grep -q "line 3, column 1" "$out/badscene.err" || fail "--scene bad.toml: no line and column in: $(cat "$out/badscene.err")"
rc=0
"$demo" --frames 2 --scene "$out/none.toml" --out "$out/nofile" >/dev/null 2>"$out/nofile.err" || rc=$?
[ "$rc" -eq 1 ] || fail "--scene none.toml: exit $rc, expected 1"
grep -q "none.toml" "$out/nofile.err" || fail "--scene none.toml: the message does not name the file"

# --help: usage on stdout, exit 0.
rc=0
"$demo" --help >"$out/help.stdout" 2>"$out/help.stderr" || rc=$?
[ "$rc" -eq 0 ] || fail "--help: exit $rc, expected 0"
grep -q "usage" "$out/help.stdout" || fail "--help: no usage on stdout"

# bad NAME_IN_MESSAGE ARGS...: exit 2, a message naming the option on stderr.
bad() {
    what=$1
    shift
    rc=0
    "$demo" --out "$out/bad" "$@" >"$out/bad.stdout" 2>"$out/bad.stderr" || rc=$?
    if [ "$rc" -ne 2 ]; then
        fail "$*: exit $rc, expected 2"
    elif ! grep -q -e "$what" "$out/bad.stderr"; then
        fail "$*: stderr does not name $what"
    else
        echo "ok: refused $*"
    fi
}

bad --frames --frames -3
bad --frames --frames 0
bad --frames --frames 12x
bad --bogus --bogus
bad --size --size 0x10
bad --size --size 64
bad --fps --fps 0
bad --fps --fps nan
bad --seed --seed -1
bad --threads --threads 0
bad --threads --threads 65
bad --renderer --renderer vulkan
bad --preset --preset nonesuch
bad --frames --frames
bad stray stray

if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)" >&2
    exit 1
fi
echo "demo_smoke: all passed"
