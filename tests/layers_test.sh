#!/usr/bin/env bash
# The layers are enforced by the build (CMakeLists.txt: each layer compiles against a view of its
# own and the lower layers' headers). For every ordered pair of layers, a header of the higher
# layer must compile in its own view and must fail to compile in the lower layer's view.
# Usage: layers_test.sh CXX BUILD_DIR SOURCE_DIR
set -euo pipefail
CXX=$1 BUILD=$2 SRC=$3
layers=(engine io builders runs)
fails=0
for ((lo = 0; lo < ${#layers[@]}; ++lo)); do
    for ((hi = lo + 1; hi < ${#layers[@]}; ++hi)); do
        low=${layers[lo]} high=${layers[hi]}
        header=$(cd "$SRC/include" && ls declash/$high/*.hpp | head -n 1)
        tu="#include \"$header\""
        if ! echo "$tu" | "$CXX" -std=c++20 -fsyntax-only -I "$BUILD/layers/$high" -x c++ - 2> /dev/null; then
            echo "FAIL: $header does not compile in its own layer's view ($high)"; fails=1
        fi
        if echo "$tu" | "$CXX" -std=c++20 -fsyntax-only -I "$BUILD/layers/$low" -x c++ - 2> /dev/null; then
            echo "FAIL: $header ($high) compiles in the $low layer's view: the layers are not enforced"; fails=1
        else
            echo "ok: $low cannot include $header"
        fi
    done
done
exit $fails
