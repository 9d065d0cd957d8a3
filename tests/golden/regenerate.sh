#!/bin/sh
# Regenerates the golden images of tests/evaluate_cli_test.cpp from the cases
# in cases.txt (the commands the test runs), with the given shbake binary:
#   tests/golden/regenerate.sh [SHBAKE]        (default: build/tools/shbake)
# or `cmake --build BUILD --target golden`. Look at the images before
# committing them: a golden image is only as good as the review it had.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
samples=$(cd "$here/../../samples" && pwd)
shbake=${1:-"$here/../../build/tools/shbake"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM

prt_args=$(sed -n 's/^prt: //p' "$here/cases.txt")
common_args=$(sed -n 's/^common: //p' "$here/cases.txt")
# shellcheck disable=SC2086  # the argument lists are meant to be split
"$shbake" -q prt "$samples/suzanne-draco.glb" $prt_args -o "$tmp/suzanne_shadowed.glb"

grep -v -e '^#' -e '^prt:' -e '^common:' -e '^[[:space:]]*$' "$here/cases.txt" |
while read -r name mesh light args; do
    case $mesh in
        prt) m="$tmp/suzanne_shadowed.glb" ;;
        plain) m="$samples/suzanne-draco.glb" ;;
        *) echo "regenerate.sh: unknown mesh '$mesh' in case $name" >&2; exit 1 ;;
    esac
    # shellcheck disable=SC2086
    "$shbake" -q evaluate "$m" --light "$samples/$light" $common_args $args -o "$here/$name.exr"
    echo "$here/$name.exr"
done
