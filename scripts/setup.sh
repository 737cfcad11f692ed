#!/usr/bin/env bash
# Set up afford in ./.venv on Debian/Ubuntu with nothing but Python 3 installed.
#
#   bash scripts/setup.sh && .venv/bin/afford demo
#   bash scripts/setup.sh && .venv/bin/python -m pytest -q
#
# 1. System libraries open3d needs (libusb-1.0-0, libgl1, libegl1, libx11-6, libgomp1) and the
#    venv module (python3-venv): installed with apt-get when run as root, otherwise named in a
#    message (exit 1).
# 2. .venv created if missing (or broken).
#    A C compiler (gcc) and the Python headers (python3-dev) too: pip builds afford's compiled
#    kernels (geometry/**/_*_kernels.pyx, Cython) at install time.
# 3. pip install -e '.[test]', skipped when pyproject.toml and the kernels' .pyx sources are
#    unchanged since the last run and every kernel is built (a stamp file .venv/.afford-setup
#    holds their hash). AFFORD_SETUP_FORCE=1 reinstalls.
# 4. build/typing: the package laid out as links for mypy and editors (scripts/typing_tree.py).
# 5. afford's own modules byte-compiled (compileall), as pip does for a regular install: an
#    editable install leaves it to the first import, and with PYTHONDONTWRITEBYTECODE=1 set
#    (as on some CI images) every fresh process would recompile them (about 0.45 s CPU).
#
# Environment: PYTHON (default python3), VENV (default .venv), AFFORD_SETUP_FORCE.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
PYTHON="${PYTHON:-python3}"
VENV="${VENV:-.venv}"
STAMP="$VENV/.afford-setup"

say() { printf 'setup: %s\n' "$*" >&2; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

# -- Python -----------------------------------------------------------------------------------
command -v "$PYTHON" >/dev/null 2>&1 \
    || die "$PYTHON not found; install Python >= 3.10 (Debian/Ubuntu: apt-get install -y python3)"
"$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 10))' \
    || die "afford needs Python >= 3.10, $PYTHON is $("$PYTHON" -V 2>&1)"

# -- system packages --------------------------------------------------------------------------
APT_UPDATED=0
install_system() {  # install_system PACKAGE... (root only; caller checked)
    if [ "$APT_UPDATED" = 0 ]; then
        say "apt-get update"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq >&2
        APT_UPDATED=1
    fi
    say "apt-get install -y $*"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >&2
}

need_system() {  # need_system "why" PACKAGE...: install as root, else name them and stop
    local why="$1"; shift
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        install_system "$@"
    else
        die "missing system package(s) $* ($why); install them with:  sudo apt-get install -y $*  (then re-run this script)"
    fi
}

LDCONFIG="$(command -v ldconfig || true)"
for candidate in /sbin/ldconfig /usr/sbin/ldconfig; do
    [ -n "$LDCONFIG" ] && break
    [ -x "$candidate" ] && LDCONFIG="$candidate"
done
have_lib() {  # have_lib SONAME
    if [ -n "$LDCONFIG" ]; then
        "$LDCONFIG" -p 2>/dev/null | grep -q -F "$1 "
    else
        compgen -G "/usr/lib/*/$1" >/dev/null || compgen -G "/lib/*/$1" >/dev/null
    fi
}

# shared libraries open3d's Python module links against, and their Debian/Ubuntu packages
missing=()
for pair in libusb-1.0.so.0:libusb-1.0-0 libGL.so.1:libgl1 libEGL.so.1:libegl1 \
            libX11.so.6:libx11-6 libgomp.so.1:libgomp1; do
    have_lib "${pair%%:*}" || missing+=("${pair##*:}")
done
if [ "${#missing[@]}" -gt 0 ]; then
    need_system "shared libraries open3d needs" "${missing[@]}"
fi

# the compiled kernels: a C compiler and Python.h for this interpreter
pyver="$("$PYTHON" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
missing=()
command -v "${CC:-cc}" >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || missing+=(gcc)
"$PYTHON" -c 'import os, sys, sysconfig; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
    || missing+=(python3-dev)
if [ "${#missing[@]}" -gt 0 ]; then
    need_system "a C compiler and the Python headers, to build afford's compiled kernels" "${missing[@]}"
fi

if ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        install_system python3-venv || install_system "python${pyver}-venv"
        "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1 \
            || install_system "python${pyver}-venv"
    else
        die "'$PYTHON -m venv' is unavailable (missing system package python3-venv); install it with:  sudo apt-get install -y python3-venv  (then re-run this script)"
    fi
fi

# -- virtual environment ----------------------------------------------------------------------
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    [ -e "$VENV" ] && say "$VENV is broken; recreating it"
    rm -rf "$VENV"
    say "creating $VENV"
    "$PYTHON" -m venv "$VENV"
    rm -f "$STAMP"
fi

# the kernels' sources, and whether each has its extension module built beside it
mapfile -t KERNELS < <(find geometry -name '*.pyx' | LC_ALL=C sort)
hash_of() { "$VENV/bin/python" -c 'import hashlib, sys; h = hashlib.sha256(); [h.update(open(f, "rb").read()) for f in sys.argv[1:]]; print(h.hexdigest())' "$@"; }
kernels_built() {
    local pyx
    for pyx in "${KERNELS[@]}"; do
        compgen -G "${pyx%.pyx}.*.so" >/dev/null || return 1
    done
}
want="$(hash_of pyproject.toml) $(hash_of "${KERNELS[@]}") $("$VENV/bin/python" -V 2>&1)"
have="$(cat "$STAMP" 2>/dev/null || true)"
if [ "${AFFORD_SETUP_FORCE:-0}" != 1 ] && [ "$want" = "$have" ] && [ -x "$VENV/bin/afford" ] && kernels_built; then
    say "$VENV is up to date (pyproject.toml and the kernels' sources unchanged)"
else
    say "installing afford and its test dependencies into $VENV (pip install -e '.[test]')"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -e '.[test]' >&2 \
        || die "pip install -e '.[test]' failed (see above); the compiled kernels need gcc and python3-dev (python${pyver}-dev)"
    "$VENV/bin/python" -c 'import open3d, afford, afford.geometry.cluster, afford.geometry.fit.ransac' \
        || die "the installed packages do not import (see the message above)"
    printf '%s\n' "$want" > "$STAMP"
    say "done: $VENV/bin/afford"
fi

# -- editor and type-checker support ----------------------------------------------------------
# build/typing/afford: links laying out the installed package for mypy and pyright/Pylance,
# which cannot follow the editable install's import hook (scripts/typing_tree.py explains).
"$VENV/bin/python" scripts/typing_tree.py || say "warning: could not write build/typing (editor support only)"

# -- byte-compiled modules --------------------------------------------------------------------
# Python reads these even under PYTHONDONTWRITEBYTECODE (it only stops writing them); a stale
# .pyc is ignored (its source's mtime is checked), so re-running after an edit is enough.
"$VENV/bin/python" -m compileall -q -j 0 afford api engine experiment geometry rules validation >/dev/null \
    || say "warning: could not byte-compile afford's modules (start-up only)"
