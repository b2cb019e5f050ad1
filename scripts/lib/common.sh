# Shared by scripts/demo and scripts/test: install what is missing, configure, build.
# Sourced, not run. Idempotent: quick when everything is already there.

MAGCAL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
MAGCAL_JOBS="${MAGCAL_JOBS:-$(nproc 2>/dev/null || echo 2)}"

# Debian packages the project needs. Host build, tests and benchmarks:
MAGCAL_PACKAGES_HOST=(
  cmake ninja-build g++ ccache pkg-config
  libeigen3-dev libceres-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcpp-httplib-dev  # magcal_log --web
  python3-dev python3-pybind11 pybind11-dev python3-numpy python3-pytest  # python/
)
# Firmware cross-build and its run under an emulated Cortex-M3 (qemu-system-arm's
# mps2-an385), fuzzing (libFuzzer from clang) and the XML check of SVG output:
MAGCAL_PACKAGES_TEST=(
  gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi qemu-system-arm
  clang libclang-rt-14-dev python3
  chromium chromium-driver python3-selenium python3-pil  # magcal_log --web's browser test
  tmux  # magcal_log's live status on a terminal of 80 x 24 (tests/magcal_log_tty_test.py)
)

log() { printf '\033[1m==> %s\033[0m\n' "$*" >&2; }

# ensure_packages PKG...: apt-get install whichever are not installed.
ensure_packages() {
  local missing=() pkg
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$pkg")
  done
  [ "${#missing[@]}" -eq 0 ] && return 0
  log "installing missing packages: ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "need root or sudo to install: ${missing[*]}" >&2; return 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  # Update the lists only when an install from the current ones fails.
  "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}" ||
    { "${sudo[@]}" apt-get update -q && "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"; }
}

# configure_and_build PRESET [TARGET...]: cmake --preset PRESET, then build.
configure_and_build() {
  local preset="$1"; shift
  # Relative paths and no working-directory hash, so a fresh clone elsewhere (CI) hits
  # the cache that earlier builds on this machine filled, debug info included.
  export CCACHE_BASEDIR="$MAGCAL_ROOT" CCACHE_NOHASHDIR=1
  log "configuring ($preset)"
  cmake --preset "$preset" -S "$MAGCAL_ROOT" >/dev/null
  log "building ($preset, $MAGCAL_JOBS jobs)"
  local targets=()
  [ "$#" -gt 0 ] && targets=(--target "$@")
  cmake --build "$MAGCAL_ROOT/build/$preset" -j "$MAGCAL_JOBS" "${targets[@]}"
}
