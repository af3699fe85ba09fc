# Shared set-up for scripts/run, scripts/test and .ci/run (source it; idempotent).
# Installs what a fresh machine lacks: the Rust components, Debian packages the
# build needs, and the Python virtual environment in .venv.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROOT

log() { printf '[setup] %s\n' "$*" >&2; }

ensure_rust() {
    if ! command -v cargo >/dev/null 2>&1; then
        if [ -x "$HOME/.cargo/bin/cargo" ]; then
            export PATH="$HOME/.cargo/bin:$PATH"
        else
            log "cargo not found: this project needs the machine's Rust toolchain (rustup)"
            exit 1
        fi
    fi
    if command -v rustup >/dev/null 2>&1; then
        for c in rustfmt clippy; do
            if ! rustup component list --installed 2>/dev/null | grep -q "^$c"; then
                log "installing rust component $c"
                rustup component add "$c"
            fi
        done
    fi
}

# Debian packages: APT_PACKAGES="pkg ..." ensure_apt
ensure_apt() {
    local missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ ${#missing[@]} -gt 0 ]; then
        log "installing Debian packages: ${missing[*]}"
        local sudo=""
        [ "$(id -u)" -ne 0 ] && sudo="sudo"
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
    fi
}

# Debian packages the Rust build and the FMU tests need:
# * libclang-dev: bindgen (build dependency of the `fmi` crate's fmi-sys, the
#   dev-dependency of tests/fmi_crate_import.rs) loads libclang and clang's
#   builtin headers (stddef.h, from libclang-common-*-dev, a dependency);
# * libc6-dev, gcc: the C headers bindgen parses and the linker cargo calls;
# * binutils: `nm -D` and `readelf -S` in tests/fmu/test_fmu.py and
#   tests/fmu/test_checklist.py;
# * libtbb12: the runtime of the `ecospy` wheel (Ecos, the SSP engine of
#   scripts/cosim_engines.py and tests/fmu/test_engines.py);
# * valgrind: the memory check of the C master, `scripts/valgrind --quick`
#   (HARDENING.md).
ensure_build_deps() {
    ensure_apt libclang-dev libc6-dev gcc binutils libtbb12 valgrind
}

# Python venv in .venv with the packages of scripts/requirements.txt.
ensure_venv() {
    local venv="$ROOT/.venv"
    local req="$ROOT/scripts/requirements.txt"
    if [ ! -x "$venv/bin/python" ]; then
        log "creating Python virtual environment in .venv"
        python3 -m venv "$venv" || { ensure_apt python3-venv; python3 -m venv "$venv"; }
    fi
    local stamp="$venv/.requirements.sha"
    local want
    want="$(sha256sum "$req" | cut -d' ' -f1)"
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
        log "installing Python packages from scripts/requirements.txt"
        "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$req"
        echo "$want" >"$stamp"
    fi
    export PATH="$venv/bin:$PATH"
}
