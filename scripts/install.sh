#!/usr/bin/env bash
# Installs the Debian 12 packages declash needs (only those missing), builds a release binary in
# build/, and, unless --no-run is given, builds the default vesicle (vesicle.cif, vesicle.json).
# Safe to run again: installed packages are skipped and the build is incremental.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake g++ make pkg-config
  gemmi-dev tao-pegtl-dev libstb-dev zlib1g-dev
  libglm-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  libgtest-dev libbenchmark-dev
  python3-simtk            # the POPC conformers: /usr/lib/python3/dist-packages/openmm/app/data
  python3-gemmi python3-scipy python3-numpy   # the independent checker used by the tests
  gnuplot-nox              # declash bench --plot
  libglfw3-dev libimgui-dev libepoxy-dev      # declash-view (GLFW, Dear ImGui 1.86, OpenGL loader)
  xvfb xauth libgl1-mesa-dri libx11-dev       # its tests: X server, Mesa llvmpipe, Xlib (key presses)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]]; then
    echo "declash: these Debian packages are missing: ${missing[*]}" >&2
    echo "Run this script as root (sudo $0) or install them with:" >&2
    echo "  sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "all Debian packages present"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"

if [[ "${1:-}" != "--no-run" ]]; then
  ./build/declash vesicle -o vesicle.cif --report vesicle.json --overwrite
fi
