#!/usr/bin/env bash
# Run a command against LeRobot 0.6.x on Python 3.13, in a Debian 13 root built once with debootstrap.
#
#   .ci/lerobot-0.6.sh python -m pytest -q          # from the repo root; the command runs in /src
#
# The root and its venv are cached outside the checkout, in $LEROBOT06_CACHE (default
# ~/.cache/lerobot_lfp/lerobot-0.6, ~6 GB), so a clean clone (CI) reuses them: built on the first call (about
# 1 min for the root, a few for the pip install), reused after. The source tree is bind-mounted at /src and
# installed into the venv in editable mode, so the command sees this checkout. Needs root (debootstrap, chroot,
# mount). Two calls at once would share one /src mount: they are serialised with a lock.
set -euo pipefail
cd "$(dirname "$0")/.."
HERE=$PWD
CACHE=${LEROBOT06_CACHE:-$HOME/.cache/lerobot_lfp/lerobot-0.6}
ROOT=$CACHE/root
LEROBOT_VERSION=${LEROBOT_VERSION:-0.6.1}
VENV=/opt/lerobot-$LEROBOT_VERSION
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}

if [[ ! -x $ROOT/usr/bin/python3.13 ]]; then
  command -v debootstrap >/dev/null || apt-get install -y -q debootstrap >/dev/null
  rm -rf "$ROOT.partial"
  mkdir -p "$CACHE"
  debootstrap --variant=minbase --include=python3,python3-venv,libegl1,libgl1,ca-certificates trixie \
    "$ROOT.partial" "$MIRROR" >"$CACHE/debootstrap.log"
  mv "$ROOT.partial" "$ROOT"
fi

# What the chroot needs from the host: name resolution, the CA bundle and pip's settings (registry, cert).
cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"
if [[ -f /etc/ssl/certs/ca-certificates.crt ]]; then cp /etc/ssl/certs/ca-certificates.crt "$ROOT/etc/ssl/certs/"; fi
if [[ -f /etc/pip.conf ]]; then cp /etc/pip.conf "$ROOT/etc/pip.conf"; fi

mkdir -p "$ROOT/src" "$ROOT/proc" "$ROOT/dev"
exec 9>"$CACHE/.lock"
flock 9
mounted=()
cleanup() { for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -l "${mounted[i]}" 2>/dev/null || true; done; }
trap cleanup EXIT
bind() { mountpoint -q "$2" || { mount --bind "$1" "$2"; mounted+=("$2"); }; }
bind /proc "$ROOT/proc"
bind /dev "$ROOT/dev"
bind "$HERE" "$ROOT/src"

in_root() { chroot "$ROOT" /usr/bin/env -i HOME=/root PATH="$VENV/bin:/usr/bin:/bin" LANG=C.UTF-8 \
  HF_HUB_OFFLINE="${HF_HUB_OFFLINE:-1}" MUJOCO_GL=egl PYOPENGL_PLATFORM=egl OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" \
  /bin/bash -c "$1"; }

STAMP=$VENV/.installed-$(sha256sum pyproject.toml | cut -c1-16)
if ! in_root "test -f $STAMP"; then
  in_root "test -x $VENV/bin/python || python3 -m venv $VENV"
  in_root "HF_HUB_OFFLINE=0 $VENV/bin/python -m pip install -q --upgrade pip"
  in_root "HF_HUB_OFFLINE=0 $VENV/bin/python -m pip install -q 'lerobot[dataset,training]==$LEROBOT_VERSION'"
  # The package itself, editable from /src, with its dev extras (its *.egg-info in /src is git-ignored).
  in_root "cd /src && HF_HUB_OFFLINE=0 $VENV/bin/python -m pip install -q -e '.[dev]' && touch $STAMP"
fi
# Each argument is quoted for the inner shell, so `-c "a; b"` arrives as one argument.
in_root "cd /src && $(printf '%q ' "$@")"
