#!/bin/sh
# Usage: sh install_test.sh BUILD_DIR SOURCE_DIR [CMAKE] [CC] [CXX]
#
# `cmake --install BUILD_DIR` into a temporary prefix, then build and run, against
# that prefix only, the consumers in SOURCE_DIR/tests/consumers:
#   c/main.c      with pkg-config (flame3d.pc): shared, and static (--static)
#   cpp/          with CMake's find_package(flame3d): flame3d::flame3d and
#                 flame3d::flame3d_static, using the C++ wrapper flame3d.hpp
# and check what was installed: both libraries, the SONAME link, both headers,
# flame3d.pc and the CMake package with its version file.
# Exit 0 when all of it works, 1 otherwise, 2 on bad usage.
set -eu

if [ $# -lt 2 ] || [ $# -gt 5 ]; then
    echo "usage: sh $0 BUILD_DIR SOURCE_DIR [CMAKE] [CC] [CXX]" >&2
    exit 2
fi
build=$1 src=$2 cmake=${3:-cmake} cc=${4:-cc} cxx=${5:-c++}
command -v pkg-config >/dev/null 2>&1 || { echo "install_test: pkg-config not found" >&2; exit 2; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/flame3d_install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT HUP INT TERM
prefix=$tmp/prefix

fail() {
    echo "install_test: FAIL: $*" >&2
    exit 1
}

echo "== cmake --install $build --prefix $prefix"
"$cmake" --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
    { cat "$tmp/install.log" >&2; fail "cmake --install failed"; }

# What must be there. The library directory is whatever GNUInstallDirs chose.
pc=$(find "$prefix" -name flame3d.pc -path '*/pkgconfig/*' | head -n 1)
[ -n "$pc" ] || fail "no flame3d.pc installed"
libdir=$(dirname "$(dirname "$pc")")
for f in "$prefix/include/flame3d.h" "$prefix/include/flame3d.hpp" \
         "$libdir/libflame3d.a" "$libdir/libflame3d.so" \
         "$libdir/cmake/flame3d/flame3d-config.cmake" \
         "$libdir/cmake/flame3d/flame3d-config-version.cmake"; do
    [ -e "$f" ] || fail "not installed: ${f#"$prefix"/}"
done
soname=$(readelf -d "$libdir/libflame3d.so" | sed -n 's/.*(SONAME).*\[\(.*\)\].*/\1/p')
[ -n "$soname" ] && [ -e "$libdir/$soname" ] || fail "no SONAME link ($soname) in $libdir"
echo "installed: $(cd "$prefix" && find . -type f -o -type l | sort | tr '\n' ' ')"

# pkg-config sees only this prefix.
export PKG_CONFIG_PATH="$libdir/pkgconfig"
export PKG_CONFIG_LIBDIR="$libdir/pkgconfig"
header_version=$(sed -n 's/^#define FLAME_VERSION_\(MAJOR\|MINOR\|PATCH\) \([0-9]*\)$/\2/p' \
    "$prefix/include/flame3d.h" | paste -sd. -)
pc_version=$(pkg-config --modversion flame3d) || fail "pkg-config cannot read flame3d.pc"
[ "$pc_version" = "$header_version" ] ||
    fail "flame3d.pc says version $pc_version, flame3d.h says $header_version"
pc_prefix=$(pkg-config --variable=prefix flame3d)
[ "$pc_prefix" = "$prefix" ] || fail "flame3d.pc has prefix=$pc_prefix, installed to $prefix"

echo "== C consumer via pkg-config (shared)"
# shellcheck disable=SC2046
"$cc" -std=c99 -Wall -Wextra -Werror $(pkg-config --cflags flame3d) \
    "$src/tests/consumers/c/main.c" -o "$tmp/c_shared" $(pkg-config --libs flame3d) ||
    fail "the C consumer does not build with pkg-config --cflags/--libs flame3d"
LD_LIBRARY_PATH="$(pkg-config --variable=libdir flame3d)" "$tmp/c_shared" ||
    fail "the C consumer (shared) failed"
readelf -d "$tmp/c_shared" | grep -q "NEEDED.*\[$soname\]" ||
    fail "the C consumer does not depend on $soname"

echo "== C consumer via pkg-config (static)"
# The archive by path; pkg-config --static adds the C++ runtime it needs.
# shellcheck disable=SC2046
"$cc" -std=c99 -Wall -Wextra -Werror $(pkg-config --cflags flame3d) \
    "$src/tests/consumers/c/main.c" -o "$tmp/c_static" \
    "$(pkg-config --variable=libdir flame3d)/libflame3d.a" \
    $(pkg-config --static --libs-only-l flame3d | sed 's/-lflame3d//') ||
    fail "the C consumer does not link the static library with pkg-config --static"
"$tmp/c_static" || fail "the C consumer (static) failed"
if readelf -d "$tmp/c_static" | grep -q 'NEEDED.*libflame3d'; then
    fail "the static C consumer still needs libflame3d.so"
fi

echo "== C++ consumer via CMake find_package"
"$cmake" -S "$src/tests/consumers/cpp" -B "$tmp/cpp" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF >"$tmp/cpp.log" 2>&1 ||
    { cat "$tmp/cpp.log" >&2; fail "find_package(flame3d) failed"; }
grep -q "flame3d_DIR:PATH=$libdir/cmake/flame3d" "$tmp/cpp/CMakeCache.txt" ||
    fail "find_package found flame3d somewhere else than $prefix: $(grep flame3d_DIR "$tmp/cpp/CMakeCache.txt")"
"$cmake" --build "$tmp/cpp" >"$tmp/cpp_build.log" 2>&1 ||
    { cat "$tmp/cpp_build.log" >&2; fail "the C++ consumer does not build"; }
"$tmp/cpp/consumer" || fail "the C++ consumer (flame3d::flame3d) failed"
"$tmp/cpp/consumer_static" || fail "the C++ consumer (flame3d::flame3d_static) failed"
if readelf -d "$tmp/cpp/consumer_static" | grep -q 'NEEDED.*libflame3d'; then
    fail "the consumer of flame3d::flame3d_static still needs libflame3d.so"
fi

# The version file, as find_package uses it: a request for 0.1 is compatible,
# one for the next major is not.
for want in 0.1.0 99.0.0; do
    cat >"$tmp/version.cmake" <<EOF
set(PACKAGE_FIND_VERSION "$want")
string(REGEX MATCH "^[0-9]+" PACKAGE_FIND_VERSION_MAJOR "$want")
include("$libdir/cmake/flame3d/flame3d-config-version.cmake")
message("\${PACKAGE_VERSION_COMPATIBLE}")
EOF
    compatible=$("$cmake" -P "$tmp/version.cmake" 2>&1)
    case $want:$compatible in
    0.1.0:TRUE | 99.0.0:FALSE | 99.0.0:) ;;
    *) fail "flame3d-config-version.cmake answers '$compatible' to a request for $want" ;;
    esac
done

echo "install_test: all consumers built and ran against $prefix"
