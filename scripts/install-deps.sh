#!/bin/sh
# Installs the Debian 12 packages shbake builds, tests and runs with.
# Run as root; installs only what is missing.
set -eu
packages="cmake ninja-build g++ pkg-config make
  libopenimageio-dev openimageio-tools libopenexr-dev libopencolorio-dev libpng-dev
  libtinygltf-dev libdraco-dev libmeshoptimizer-dev libstb-dev libembree-dev libtbb-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libopenvdb-dev libboost-dev libboost-iostreams-dev
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri
  mandoc clang libclang-rt-14-dev locales glslang-tools
  chromium"
# The Khronos glTF validator (tests validate every glTF shbake writes) runs
# on Node.js; use the machine's node if it has one.
# chromium: the web client's test (tests/web) renders samples/web in it,
# headless, WebGL on SwiftShader.
# (Debian 12's libopenvdb-dev uses Boost's headers and FindOpenVDB Boost's
# iostreams without depending on them: both are listed here.)
command -v node >/dev/null 2>&1 || packages="$packages nodejs npm"
missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  # shellcheck disable=SC2086
  apt-get install -y -q --no-install-recommends $missing
fi
if ! npm ls -g gltf-validator >/dev/null 2>&1; then
  npm install -g --no-fund --no-audit gltf-validator
fi
# The engines' and optimisers' own code that the pipeline tests run (three,
# gltfpack, glTF-Transform) and puppeteer-core, which drives Chromium for
# the web client's test: pinned in tests/npm/package-lock.json, installed
# into tests/npm/node_modules (nothing global). Only those tests use them.
npm_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/npm"
if ! (cd "$npm_dir" && npm ls --omit=dev >/dev/null 2>&1); then
  npm ci --prefix "$npm_dir" --no-fund --no-audit
fi
