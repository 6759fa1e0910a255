#!/usr/bin/env bash
# Installs every Debian 12 package STUN Studio needs to build, run and test.
#   scripts/setup.sh          build + run dependencies
#   scripts/setup.sh --test   also the packages the test suite uses
#   scripts/setup.sh --bench  also faiss and OpenCV's Python bindings, the benchmarks' anchors
# Runs as root, or through sudo when not root. A no-op when all is present.
set -euo pipefail

want_test=0
want_bench=0
for arg in "$@"; do
  case "$arg" in
    --test) want_test=1 ;;
    --bench) want_bench=1 ;;
    -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "setup.sh: unknown option '$arg'" >&2; exit 2 ;;
  esac
done

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  # numerics: LibTorch (CPU) on OpenBLAS (OpenMP) instead of the reference BLAS
  libtorch-dev libopenblas0-openmp libblas-dev libeigen3-dev
  # data-parallel jobs on LibTorch's c10d: the Gloo headers its ProcessGroupGloo needs
  libgloo-dev
  # images, data files
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  # local features (SIFT, ORB) and their robust fit (USAC) for geometric verification
  libopencv-features2d-dev libopencv-calib3d-dev
  libhdf5-dev libmatio-dev libnanoflann-dev nlohmann-json3-dev
  # the command line: typed options defined once (CLI11, header-only)
  libcli11-dev
  # Qt 6: widgets, charts, SVG, test
  qt6-base-dev qt6-charts-dev qt6-svg-dev libgl-dev fonts-dejavu-core zlib1g-dev
  # Qt6Charts's CMake package needs Qt6OpenGL's, which Debian ships separately
  libqt6opengl6-dev
  # the user guide's HTML, built from the Markdown of docs/ (scripts/docs_site.py)
  python3 python3-markdown
)
if [ "$want_test" = 1 ]; then
  packages+=(
    libbenchmark-dev poppler-utils clang-format clang-tidy
    python3 python3-numpy python3-scipy python3-h5py python3-torch python3-torchvision
    # the package's checks (tests/package): cpack's dependency reading, the
    # desktop entry's and metainfo's validators, lintian, man
    dpkg-dev file desktop-file-utils appstream lintian man-db
  )
fi
if [ "$want_bench" = 1 ]; then
  packages+=(python3 python3-numpy python3-faiss python3-opencv)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "setup.sh: all ${#packages[@]} packages present"
else
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup.sh: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
    sudo_cmd=(sudo)
  fi
  echo "setup.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# LibTorch must not run on Debian's reference BLAS: make OpenBLAS (OpenMP) the
# alternative that libblas.so.3 / liblapack.so.3 resolve to.
arch_dir=/usr/lib/x86_64-linux-gnu
for lib in libblas.so.3 liblapack.so.3; do
  target=$(ls "$arch_dir"/openblas-openmp/"$lib" 2>/dev/null || true)
  [ -n "$target" ] || continue
  current=$(readlink -f "$arch_dir/$lib" || true)
  if [ "$current" != "$(readlink -f "$target")" ]; then
    sudo_cmd=(); [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
    "${sudo_cmd[@]}" update-alternatives --set "$lib-x86_64-linux-gnu" "$target"
  fi
done
