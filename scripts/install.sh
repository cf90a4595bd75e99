#!/usr/bin/env bash
# Installs the Debian 12 packages declash needs (only those missing), builds a release binary in
# build/, installs the Python module `declash` for Debian's /usr/bin/python3 (as root: into
# /usr/local/lib/python3.X/dist-packages/declash, on Debian's sys.path), and, unless --no-run is
# given, builds the default vesicle (vesicle.cif, vesicle.json).
# Safe to run again: installed packages are skipped and the build is incremental.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake g++ make pkg-config
  gemmi-dev tao-pegtl-dev libstb-dev zlib1g-dev
  libglm-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  libassimp-dev            # Assimp 5.2: the OBJ/PLY/STL meshes of pack's `inside|outside surface FILE` (io only)
  libgtest-dev libbenchmark-dev
  python3-simtk            # the POPC conformers: /usr/lib/python3/dist-packages/openmm/app/data
  libopenmm-plugins        # OpenMM's CPU platform, for the bilayer's MD-readiness test
  python3-gemmi python3-scipy python3-numpy   # the independent checker used by the tests
  packmol                  # Packmol 20.14: cli_pack_restart reads its restart files back (part c)
  gromacs                  # GROMACS 2022 (and gromacs-data's charmm27.ff): the -o .gro/.top tests run
                           # gmx grompp, pdb2gmx and mdrun (its own preprocessor: cpp, only
                           # recommended, is not needed; the thread-MPI gmx needs no mpirun)
  gnuplot-nox              # declash bench --plot
  libopenmpi-dev openmpi-bin  # mpirun -np N declash vesicle (runs/distributed_solver.hpp) and its tests
  pybind11-dev python3-pybind11 python3-pytest  # the Python module (python/) and its tests
  libglfw3-dev libimgui-dev libepoxy-dev      # declash-view (GLFW, Dear ImGui 1.86, OpenGL loader)
  xvfb xauth libgl1-mesa-dri libx11-dev       # its tests: X server, Mesa llvmpipe, Xlib (key presses)
  libegl-dev libegl-mesa0                     # --backend gpu: headless EGL contexts (llvmpipe in CI)
  # scripts/test.sh's ThreadSanitizer stage: clang, its TSan runtime (only recommended by clang-14,
  # so named here), and LLVM's libomp with Archer (libarcher.so), which tells TSan about OpenMP's
  # barriers (GCC's libgomp is not instrumented: TSan reports false races at its barriers)
  clang-14 libclang-rt-14-dev libomp-14-dev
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

# The Python package as built in build/python/declash (the extension and the .py/.pyi files).
# /usr/local/lib/python3/dist-packages is not on Debian 12's sys.path; the versioned
# /usr/local/lib/python3.11/dist-packages is, and is what site.getsitepackages() lists first.
if [[ -d build/python/declash ]]; then
  site=$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])')
  if [[ $(id -u) -eq 0 ]]; then
    rm -rf "$site/declash"
    mkdir -p "$site"
    cp -r build/python/declash "$site/declash"
    (cd / && /usr/bin/python3 -c 'import declash') && echo "installed the Python module in $site/declash"
  else
    echo "not root: the Python module is not installed; use PYTHONPATH=$PWD/build/python" \
         "or, as root, cp -r build/python/declash $site/" >&2
  fi
fi

if [[ "${1:-}" != "--no-run" ]]; then
  ./build/declash vesicle -o vesicle.cif --report vesicle.json --overwrite
fi
